"""Differences between two run folders: levels, modes by id, FRFs where both have one, the model keys that differ.

A run folder is read for what it holds, whichever command wrote it: ``summary.json`` (``idle``: levels, the mode
table, every model value), ``whatif.json``, a study's ``<study>.json`` (levels, its modes), ``hammer.json``
(identified modes), ``compare_test.json`` (test modes); ``frf.csv`` / ``<study>_frf.csv`` (the magnitude of the run's own
curve: the variant, or a study's optimum). Levels are compared by key, modes by mode id (never by position), FRFs on the first run's frequencies
(the second interpolated, log-magnitude), model values key by key (numbers to 1e-12 relative).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import ModelError
from ..util.numbers import fixed, signed

__all__ = ["RunComparison", "RunContents", "compare", "read_run"]

_LEVEL_KEYS = ("seat_level_db", "time_domain_db", "frequency_domain_db", "baseline_db", "optimum_db", "variant_db",
               "delta_db")
_STUDIES = ("optimize", "doe", "parametric", "sensitivity", "added_mass", "paths")


@dataclass(frozen=True, eq=False)
class RunContents:
    """What :func:`read_run` found: ``levels`` {key: dB}, ``modes`` {id: Hz}, ``frf`` (Hz, |H|) or None,
    ``values`` {model key: value} (only ``idle`` records them), ``digest``, ``files`` read."""

    path: str
    levels: dict = field(default_factory=dict)
    modes: dict = field(default_factory=dict)
    frf: tuple | None = None
    values: dict = field(default_factory=dict)
    digest: str | None = None
    files: tuple = ()


def _json(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ModelError(f"{path}: not readable as JSON ({exc.__class__.__name__})") from None


def _frf_csv(path: Path):
    """(Hz, |H|) of the run's own curve: ``variant`` if the table has one, else ``optimum``, else the first."""
    try:
        head = path.read_text(encoding="utf-8").split("\n", 1)[0].split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ModelError(f"{path}: not a readable FRF table ({exc.__class__.__name__})") from None
    col = 1
    for name in ("variant", "optimum"):
        hits = [i for i, h in enumerate(head) if h.startswith(f"{name}_abs")]
        if hits:
            col = hits[0]
            break
    return data[:, 0], data[:, col]


def read_run(path) -> RunContents:
    """Read a run folder (see the module docstring).

    Raises
    ------
    ModelError
        The folder does not exist or holds none of the files above.
    """
    path = Path(path)
    if not path.is_dir():
        raise ModelError(f"{path}: no such run folder")
    levels, modes, values, files = {}, {}, {}, []
    digest, frf = None, None
    names = ["summary.json", "whatif.json", *[f"{s}.json" for s in _STUDIES], "hammer.json", "compare_test.json"]
    for name in names:
        p = path / name
        if not p.is_file():
            continue
        d = _json(p)
        files.append(name)
        for k in _LEVEL_KEYS:
            if isinstance(d.get(k), (int, float)) and k not in levels:
                levels[k] = float(d[k])
        model = d.get("model") or {}
        digest = digest or model.get("digest")
        values = values or dict(model.get("values") or {})
        for row in d.get("modes") or []:
            if not isinstance(row, dict):
                continue
            mid = row.get("id") or row.get("matched_id")
            f = row.get("frequency_hz", row.get("present_hz", row.get("test_frequency_hz")))
            if name == "optimize.json":
                f = row.get("optimum_hz")
            if mid and isinstance(f, (int, float)) and mid not in modes:
                modes[mid] = float(f)
    for name in ("frf.csv", *[f"{s}_frf.csv" for s in _STUDIES]):
        if (path / name).is_file():
            frf = _frf_csv(path / name)
            files.append(name)
            break
    if not files:
        raise ModelError(f"{path}: no run results found (summary.json, whatif.json, a study's JSON, hammer.json, "
                         "compare_test.json, frf.csv)")
    return RunContents(str(path), levels, modes, frf, values, digest, tuple(files))


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    try:
        return bool(np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-12, atol=0.0)) and \
            np.shape(a) == np.shape(b)
    except (TypeError, ValueError):
        return a == b


@dataclass(frozen=True, eq=False)
class RunComparison:
    """Run B against run A: ``levels`` {key: (A, B)}, ``modes`` {id: (A Hz | None, B Hz | None)},
    ``frf`` (Hz, |H_A|, |H_B|) or None, ``model`` {key: (A, B)} of the values that differ."""

    a: RunContents
    b: RunContents
    levels: dict
    modes: dict
    frf: tuple | None
    model: dict

    def frf_difference_db(self) -> dict | None:
        """Max and median |20 log10(|H_B| / |H_A|)| (dB) over the first run's frequencies."""
        if self.frf is None:
            return None
        _, ha, hb = self.frf
        ok = (ha > 0) & (hb > 0)
        d = np.abs(20 * np.log10(hb[ok] / ha[ok]))
        return {"max_db": float(d.max()), "median_db": float(np.median(d))} if ok.any() else None

    def to_json(self) -> dict:
        def num(x):
            return x if not isinstance(x, float) or math.isfinite(x) else None

        def val(x):
            return x.tolist() if isinstance(x, np.ndarray) else x

        return {"run_a": self.a.path, "run_b": self.b.path,
                "levels": {k: {"a": num(a), "b": num(b), "delta_db": num(b - a)} for k, (a, b) in self.levels.items()},
                "modes": {k: {"a_hz": a, "b_hz": b, "delta_hz": None if a is None or b is None else b - a,
                              "delta_percent": None if a is None or b is None else 100 * (b / a - 1)}
                          for k, (a, b) in self.modes.items()},
                "frf": self.frf_difference_db(),
                "model": {"digest_a": self.a.digest, "digest_b": self.b.digest,
                          "differs": {k: {"a": val(a), "b": val(b)} for k, (a, b) in self.model.items()}}}

    def table(self) -> str:
        lines = [f"compare {self.a.path} -> {self.b.path}"]
        for k, (a, b) in self.levels.items():
            lines.append(f"  {k:22s} {a:9.3f} -> {b:9.3f} dB ({signed(b - a, 3)} dB)")
        if self.modes:
            lines.append(f"  {'mode':20s} {'A Hz':>8s} {'B Hz':>8s} {'diff %':>7s}")
            for k, (a, b) in self.modes.items():
                d = f"{100 * (b / a - 1):+7.2f}" if a is not None and b is not None else "      -"
                fa = f"{a:8.3f}" if a is not None else "       -"
                fb = f"{b:8.3f}" if b is not None else "       -"
                lines.append(f"  {k:20s} {fa} {fb} {d}")
        fd = self.frf_difference_db()
        if fd is not None:
            lines.append(f"  FRF: |difference| max {fixed(fd['max_db'], 3)} dB, median {fixed(fd['median_db'], 3)} dB")
        if self.a.digest and self.b.digest and self.a.digest == self.b.digest:
            lines.append("  model: the same (digest)")
        elif self.model:
            lines.append(f"  model: {len(self.model)} values differ")
            for k, (a, b) in list(self.model.items())[:40]:
                lines.append(f"    {k}: {a} -> {b}")
        else:
            lines.append("  model: " + ("digests differ; values not recorded in both runs" if self.a.digest != self.b.digest
                                        else "values not recorded"))
        return "\n".join(lines)

    def plot(self):
        """FRFs of both runs (if both have one) and the mode frequency shifts by id."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
        ax = axes[0]
        if self.frf is not None:
            f, ha, hb = self.frf
            ax.semilogy(f, ha, label="A")
            ax.semilogy(f, hb, "--", label="B")
            ax.set(xlabel="frequency (Hz)", ylabel="|FRF|", title="FRF")
            ax.legend()
        else:
            ax.text(0.5, 0.5, "no FRF in both runs", ha="center", va="center", transform=ax.transAxes)
            ax.set_axis_off()
        ax = axes[1]
        both = [(k, a, b) for k, (a, b) in self.modes.items() if a is not None and b is not None]
        if both:
            ax.barh([k for k, _, _ in both], [100 * (b / a - 1) for _, a, b in both])
            ax.set(xlabel="B vs A (%)", title="natural frequency change by mode id")
            ax.tick_params(axis="y", labelsize=7)
        else:
            ax.set_axis_off()
        fig.tight_layout()
        return fig


def compare(run_a, run_b) -> RunComparison:
    """Compare two run folders (paths); see :func:`read_run` for what is read."""
    a, b = read_run(run_a), read_run(run_b)
    levels = {k: (a.levels[k], b.levels[k]) for k in a.levels if k in b.levels}
    ids = list(a.modes) + [k for k in b.modes if k not in a.modes]
    modes = {k: (a.modes.get(k), b.modes.get(k)) for k in ids}
    frf = None
    if a.frf is not None and b.frf is not None:
        fa, ha = a.frf
        fb, hb = b.frf
        inside = (fa >= fb.min()) & (fa <= fb.max())
        if inside.any():
            with np.errstate(divide="ignore"):
                hb_i = np.exp(np.interp(fa[inside], fb, np.log(np.where(hb > 0, hb, np.nan))))
            frf = (fa[inside], ha[inside], hb_i)
    model = {}
    for k in list(a.values) + [k for k in b.values if k not in a.values]:
        if k in a.values and k in b.values and _same(a.values[k], b.values[k]):
            continue
        if a.values and b.values:
            model[k] = (a.values.get(k), b.values.get(k))
    return RunComparison(a, b, levels, modes, frf, model)
