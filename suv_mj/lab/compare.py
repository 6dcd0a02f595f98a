"""Differences between two run folders: levels, modes by id, FRFs where both have one, the model keys that differ.

A run folder is read for what it holds, whichever command wrote it: ``summary.json`` (``idle``: levels, the mode
table, every model value), ``whatif.json``, a study's ``<study>.json`` (levels, its modes), ``hammer.json``
(identified modes), ``compare_test.json`` (test modes); ``frf.csv`` / ``<study>_frf.csv`` (the magnitude of the run's own
curve: the variant, or a study's optimum). Levels are compared by key, modes by mode id (never by position), FRFs by
frequency on their common band (either file may be in any order and sampled differently: both are sorted and
interpolated in log-magnitude at the first run's frequencies in the band), model values key by key (numbers to 1e-12
relative). Every file is validated before anything is compared, as the model file is (:func:`read_run`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import ModelError
from ..util.numbers import fixed, signed, significant

__all__ = ["FRF_MAGNITUDE", "MAX_FREQUENCY_HZ", "MAX_LEVEL_DB", "RunComparison", "RunContents", "align_frfs", "compare", "read_run"]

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


#: Plausible magnitudes of what a run folder holds: a level (dB re the model's reference) and a frequency (Hz).
MAX_LEVEL_DB = 400.0
MAX_FREQUENCY_HZ = 1e6
#: Magnitudes an FRF table may hold (m/s² per N·m or N): their ratio stays a finite number of dB.
FRF_MAGNITUDE = (1e-30, 1e20)


def _shown(path: Path) -> str:
    from ..util.io import printable

    return printable(str(path))


def _json(path: Path):
    """The JSON document of ``path`` (a run folder's file, at most :data:`~suv_mj.util.io.MAX_RUN_FILE_BYTES`).

    NaN and ±Infinity, which Python's reader would accept, are refused: they are not JSON and not a result.
    """
    from ..util.io import MAX_RUN_FILE_BYTES, read_text

    text = read_text(path, str(path), ModelError, MAX_RUN_FILE_BYTES)

    def not_finite(token: str):
        raise ModelError(f"{_shown(path)}: holds {token}, which is not a number (a run folder's JSON holds "
                         "finite numbers only)")

    try:
        return json.loads(text, parse_constant=not_finite)
    except ModelError:
        raise
    except ValueError as exc:
        raise ModelError(f"{_shown(path)}: not readable as JSON ({exc.__class__.__name__}: "
                         f"{str(exc).splitlines()[0][:80]})") from None


def _number(value, where: str, what: str, lo: float, hi: float, *, positive: bool = False) -> float | None:
    """``value`` as a float checked like a model file's number; None where the run did not record it (null)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelError(f"{where}: expected {what}, got {json.dumps(value)[:40]}")
    v = float(value)
    if not math.isfinite(v):
        raise ModelError(f"{where}: {v} is not a finite number")
    if positive and v <= 0:
        raise ModelError(f"{where}: {v:g} Hz; a natural frequency is above 0 Hz")
    if not lo <= v <= hi:
        raise ModelError(f"{where}: {v:g} is beyond the plausible range ({lo:g} to {hi:g})")
    return v


def _contents(d, where: str, name: str, levels: dict, modes: dict) -> tuple[str | None, dict]:
    """Levels and modes of one run file ``d`` into ``levels``/``modes``; returns (digest, model values)."""
    if not isinstance(d, dict):
        raise ModelError(f"{where}: expected a JSON object (what suv-mj writes), got "
                         f"{'null' if d is None else type(d).__name__}")
    for k in _LEVEL_KEYS:
        v = d.get(k)
        if isinstance(v, (dict, list)):  # a study's per-design table (optimize: time_domain_db per design)
            continue
        v = _number(v, f"{where}: {k}", "a level in dB", -MAX_LEVEL_DB, MAX_LEVEL_DB)
        if v is not None and k not in levels:
            levels[k] = v
    rows = d.get("modes")
    if rows is not None and not isinstance(rows, list):
        raise ModelError(f"{where}: modes: expected a list of mode rows, got {type(rows).__name__}")
    for i, row in enumerate(rows or []):
        at = f"{where}: modes[{i}]"
        if not isinstance(row, dict):
            raise ModelError(f"{at}: expected an object (id, frequency_hz, ...), got {type(row).__name__}")
        mid = row.get("id") or row.get("matched_id")
        if mid is not None and not isinstance(mid, str):
            raise ModelError(f"{at}: id: expected a mode id (text), got {json.dumps(mid)[:40]}")
        key = "optimum_hz" if name == "optimize.json" else next(
            (k for k in ("frequency_hz", "present_hz", "test_frequency_hz") if k in row), "frequency_hz")
        f = _number(row.get(key), f"{at}: {key}", "a frequency in Hz", 0.0, MAX_FREQUENCY_HZ, positive=True)
        if mid and f is not None and mid not in modes:
            modes[mid] = f
    model = d.get("model")
    if model is None:
        return None, {}
    if not isinstance(model, dict):
        raise ModelError(f"{where}: model: expected an object (digest, values), got {type(model).__name__}")
    digest, values = model.get("digest"), model.get("values")
    if digest is not None and not isinstance(digest, str):
        raise ModelError(f"{where}: model.digest: expected text, got {json.dumps(digest)[:40]}")
    if values is not None and not isinstance(values, dict):
        raise ModelError(f"{where}: model.values: expected an object (key: value), got {type(values).__name__}")
    return digest, dict(values or {})


def _frf_csv(path: Path):
    """(Hz, |H|) of the run's own curve, sorted by frequency: ``variant`` if the table has one, else ``optimum``,
    else the first magnitude column. Validated as a model file is: a header and at least two rows of finite
    numbers, frequencies 0 Hz or above and each once, magnitudes above 0 (they are compared in dB)."""
    from ..util.io import MAX_RUN_FILE_BYTES, read_text

    shown = _shown(path)
    lines = read_text(path, str(path), ModelError, MAX_RUN_FILE_BYTES).splitlines()
    if not lines or not lines[0].strip():
        raise ModelError(f"{shown}: empty; an FRF table has a header and a row per frequency")
    head = [h.strip() for h in lines[0].split(",")]
    if len(head) < 2:
        raise ModelError(f"{shown}: one column ({head[0][:30]!r}); an FRF table has frequency_hz and a magnitude column")
    col = 1
    for name in ("variant", "optimum"):
        hits = [i for i, h in enumerate(head) if h.startswith(f"{name}_abs")]
        if hits:
            col = hits[0]
            break
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != len(head):
            raise ModelError(f"{shown}: line {n}: {len(cells)} cells for {len(head)} columns")
        row = []
        for c, cell in enumerate(cells):
            try:
                v = float(cell)
            except ValueError:
                raise ModelError(f"{shown}: line {n}, column {head[c][:30]!r}: {cell.strip()[:20]!r} is not a number") from None
            if not math.isfinite(v):
                raise ModelError(f"{shown}: line {n}, column {head[c][:30]!r}: {v} is not a finite number")
            row.append(v)
        rows.append(row)
    if len(rows) < 2:
        raise ModelError(f"{shown}: {'only a header' if not rows else 'one frequency'}; an FRF needs at least two rows")
    data = np.array(rows)
    f, h = data[:, 0], data[:, col]
    where = f"{shown}: {head[0][:30]!r}"
    if np.any(f < 0) or np.any(f > MAX_FREQUENCY_HZ):
        raise ModelError(f"{where}: {f[(f < 0) | (f > MAX_FREQUENCY_HZ)][0]:g} Hz is outside 0-{MAX_FREQUENCY_HZ:g} Hz")
    if np.any(h <= 0):
        raise ModelError(f"{shown}: {head[col][:30]!r}: {h[h <= 0][0]:g} at {f[h <= 0][0]:g} Hz; a magnitude "
                         "must be above 0 (the FRFs are compared in dB)")
    odd = (h < FRF_MAGNITUDE[0]) | (h > FRF_MAGNITUDE[1])
    if odd.any():
        raise ModelError(f"{shown}: {head[col][:30]!r}: {h[odd][0]:g} at {f[odd][0]:g} Hz is beyond the plausible "
                         f"range ({FRF_MAGNITUDE[0]:g} to {FRF_MAGNITUDE[1]:g})")
    order = np.argsort(f, kind="stable")
    f, h = f[order], h[order]
    if np.any(np.diff(f) == 0):
        raise ModelError(f"{where}: {f[1:][np.diff(f) == 0][0]:g} Hz appears twice")
    return f, h


def read_run(path) -> RunContents:
    """Read a run folder (see the module docstring), validating every file it reads as the model file is.

    Raises
    ------
    ModelError
        The folder does not exist or holds none of the files above; a file is not what suv-mj writes (not a
        JSON object, a level that is not a finite number of dB, a mode at or below 0 Hz, an FRF table with no
        rows, one column or a cell that is not a finite number), with one line naming the file and the field.
    """
    path = Path(path)
    if not path.is_dir():
        raise ModelError(f"{_shown(path)}: no such run folder")
    levels, modes, values, files = {}, {}, {}, []
    digest, frf = None, None
    names = ["summary.json", "whatif.json", *[f"{s}.json" for s in _STUDIES], "hammer.json", "compare_test.json"]
    for name in names:
        p = path / name
        if not (p.exists() or p.is_symlink()):
            continue
        d = _json(p)
        files.append(name)
        dg, vals = _contents(d, _shown(p), name, levels, modes)
        digest = digest or dg
        values = values or vals
    for name in ("frf.csv", *[f"{s}_frf.csv" for s in _STUDIES]):
        if (path / name).exists() or (path / name).is_symlink():
            frf = _frf_csv(path / name)
            files.append(name)
            break
    if not files:
        raise ModelError(f"{_shown(path)}: no run results found (summary.json, whatif.json, a study's JSON, "
                         "hammer.json, compare_test.json, frf.csv)")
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
    ``frf`` (Hz, |H_A|, |H_B|) on the common band or None, ``model`` {key: (A, B)} of the values that differ,
    ``frf_note`` why there is no FRF difference although both runs hold an FRF ("" otherwise)."""

    a: RunContents
    b: RunContents
    levels: dict
    modes: dict
    frf: tuple | None
    model: dict
    frf_note: str = ""

    def frf_difference_db(self) -> dict | None:
        """Max and median |20 log10(|H_B| / |H_A|)| (dB) over the common band's frequencies."""
        if self.frf is None:
            return None
        _, ha, hb = self.frf
        d = np.abs(20 * np.log10(hb / ha))
        return {"max_db": float(d.max()), "median_db": float(np.median(d))}

    def to_dict(self) -> dict:
        def val(x):
            return x.tolist() if isinstance(x, np.ndarray) else x

        out = {"run_a": self.a.path, "run_b": self.b.path,
               "levels": {k: {"a": a, "b": b, "delta_db": b - a} for k, (a, b) in self.levels.items()},
               "modes": {k: {"a_hz": a, "b_hz": b, "delta_hz": None if a is None or b is None else b - a,
                             "delta_percent": None if a is None or b is None else 100 * (b / a - 1)}
                         for k, (a, b) in self.modes.items()},
               "frf": self.frf_difference_db(),
               "model": {"digest_a": self.a.digest, "digest_b": self.b.digest,
                         "differs": {k: {"a": val(a), "b": val(b)} for k, (a, b) in self.model.items()}}}
        if self.frf_note:
            out["frf_note"] = self.frf_note
        return out

    def table(self) -> str:
        from ..util.io import printable

        lines = [f"compare {printable(self.a.path)} -> {printable(self.b.path)}"]
        for k, (a, b) in self.levels.items():
            lines.append(f"  {k:22s} {fixed(a, 3):>9s} -> {fixed(b, 3):>9s} dB ({signed(b - a, 3)} dB)")
        if self.modes:
            lines.append(f"  {'mode':20s} {'A Hz':>8s} {'B Hz':>8s} {'diff %':>7s}")
            for k, (a, b) in self.modes.items():
                d = signed(100 * (b / a - 1)) if a is not None and b is not None else "-"
                fa = fixed(a, 3) if a is not None else "-"
                fb = fixed(b, 3) if b is not None else "-"
                lines.append(f"  {printable(k)[:20]:20s} {fa:>8s} {fb:>8s} {d:>7s}")
        fd = self.frf_difference_db()
        if fd is not None:
            f = self.frf[0]
            lines.append(f"  FRF: |difference| max {fixed(fd['max_db'], 3)} dB, median {fixed(fd['median_db'], 3)} dB "
                         f"over {significant(f[0])}-{significant(f[-1])} Hz ({len(f)} lines)")
        elif self.frf_note:
            lines.append(f"  FRF: {self.frf_note}")
        if self.a.digest and self.b.digest and self.a.digest == self.b.digest:
            lines.append("  model: the same (digest)")
        elif self.model:
            lines.append(f"  model: {len(self.model)} values differ")
            for k, (a, b) in list(self.model.items())[:40]:
                lines.append(f"    {printable(k)}: {printable(str(a))[:60]} -> {printable(str(b))[:60]}")
        else:
            lines.append("  model: " + ("digests differ; values not recorded in both runs" if self.a.digest != self.b.digest
                                        else "values not recorded"))
        return "\n".join(lines)

    def plot(self, ax=None):
        """FRFs of both runs (if both have one) and the mode frequency shifts by id; into ``ax``: the FRFs only."""
        from ..util.figures import subplots

        if ax is None:
            fig, (ax, shifts) = subplots(nrows=1, ncols=2, figsize=(12, 4.5))
        else:
            fig, ax = subplots(ax)
            shifts = None
        if self.frf is not None:
            f, ha, hb = self.frf
            ax.semilogy(f, ha, label="A")
            ax.semilogy(f, hb, "--", label="B")
            ax.set(xlabel="frequency (Hz)", ylabel="|FRF|", title="FRF")
            ax.legend()
        else:
            ax.text(0.5, 0.5, self.frf_note or "no FRF in both runs", ha="center", va="center", transform=ax.transAxes)
            ax.set_axis_off()
        if shifts is not None:
            both = [(k, a, b) for k, (a, b) in self.modes.items() if a is not None and b is not None]
            if both:
                shifts.barh([k for k, _, _ in both], [100 * (b / a - 1) for _, a, b in both])
                shifts.set(xlabel="B vs A (%)", title="natural frequency change by mode id")
                shifts.tick_params(axis="y", labelsize=7)
            else:
                shifts.set_axis_off()
        fig.tight_layout()
        return fig

    def save(self, folder) -> Path:
        """Write ``compare.json``, ``compare.txt`` and ``compare.png`` into ``folder`` (a path or a run folder;
        :func:`suv_mj.util.results.save_result`), each atomically. Returns the folder."""
        from ..util.results import save_result

        return save_result(self, folder, "compare", dpi=110)


def align_frfs(a: tuple, b: tuple) -> tuple[tuple | None, str]:
    """Two FRFs (Hz, |H|), each sorted by frequency, on their common band: ((Hz, |H_A|, |H_B|), "") or (None, why).

    The lines are A's inside the band (B's where none of A's is): each curve interpolated there in log-magnitude,
    so the answer does not depend on either file's order or sampling beyond the interpolation.
    """
    (fa, ha), (fb, hb) = a, b
    lo, hi = max(fa[0], fb[0]), min(fa[-1], fb[-1])
    band = f"A {significant(fa[0])}-{significant(fa[-1])} Hz, B {significant(fb[0])}-{significant(fb[-1])} Hz"
    if lo > hi:
        return None, f"no common frequency band ({band})"
    grid = fa[(fa >= lo) & (fa <= hi)]
    if not len(grid):
        grid = fb[(fb >= lo) & (fb <= hi)]
    return (grid, np.exp(np.interp(grid, fa, np.log(ha))), np.exp(np.interp(grid, fb, np.log(hb)))), ""


def compare(run_a, run_b) -> RunComparison:
    """Compare two run folders (paths); see :func:`read_run` for what is read."""
    a, b = read_run(run_a), read_run(run_b)
    levels = {k: (a.levels[k], b.levels[k]) for k in a.levels if k in b.levels}
    ids = list(a.modes) + [k for k in b.modes if k not in a.modes]
    modes = {k: (a.modes.get(k), b.modes.get(k)) for k in ids}
    frf, note = (None, "")
    if a.frf is not None and b.frf is not None:
        frf, note = align_frfs(a.frf, b.frf)
    model = {}
    for k in list(a.values) + [k for k in b.values if k not in a.values]:
        if k in a.values and k in b.values and _same(a.values[k], b.values[k]):
            continue
        if a.values and b.values:
            model[k] = (a.values.get(k), b.values.get(k))
    return RunComparison(a, b, levels, modes, frf, model, note)
