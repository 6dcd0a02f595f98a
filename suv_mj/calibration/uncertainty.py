"""The geometries the targets admit: a bounded random walk from the calibrated model, and the spread it predicts.

The walk's steps are correlated and its acceptance is a hard tolerance, not a likelihood: its samples are
alternative geometries that fit the targets as well, not draws from a posterior. So the spread is stated as their
range (lowest to highest) beside the calibrated model's own value and how many of them lie below it, never as
percentiles or a credible interval (issue 33).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from ..analyses import modeid
from ..dynamics import linear
from ..model import Model, ModelError
from ..util.numbers import fixed
from .geometry import apply, current
from .spec import Calibration
from .targets import Targets

__all__ = ["UncertaintyResult", "uncertainty", "within"]


@dataclass(frozen=True, eq=False)
class UncertaintyResult:
    """Predictions over the admitted geometries: one row per accepted sample.

    ``predictions``: key → values (the caller's, e.g. the seat level), labelled by ``labels`` (key → (row label,
    unit)); ``untabulated_hz``: the modes no target table names (Hz). Follows the result contract.
    """

    names: tuple[str, ...]
    samples: np.ndarray
    predictions: Mapping[str, np.ndarray]
    labels: Mapping[str, tuple[str, str]]
    untabulated_hz: dict
    acceptance: float
    #: The calibrated model's own value of each prediction and untabulated mode (the walk's start), by key.
    start: Mapping[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.samples)

    def _rows(self) -> list[tuple[str, np.ndarray, str]]:
        rows = [(self.labels.get(k, (k, ""))[0], v, self.labels.get(k, (k, ""))[1])
                for k, v in self.predictions.items() if len(v)]
        return rows + [(f"{k} (not in the tables)", v, "Hz") for k, v in self.untabulated_hz.items()]

    def rows(self) -> list[dict]:
        """One row per prediction: ``key``, ``label``, ``unit``, the model's value (``model``, None if unknown),
        the alternatives' ``lowest`` and ``highest``, how many lie ``below`` the model's value, and whether the
        model lies ``inside`` their range."""
        keys = [k for k, v in self.predictions.items() if len(v)] + list(self.untabulated_hz)
        out = []
        for key, (label, v, unit) in zip(keys, self._rows()):
            own = self.start.get(key)
            out.append({"key": key, "label": label, "unit": unit, "model": own, "lowest": float(np.min(v)),
                        "highest": float(np.max(v)), "samples": len(v),
                        "below": None if own is None else int(np.sum(np.asarray(v) < own)),
                        "inside": None if own is None else bool(np.min(v) <= own <= np.max(v))})
        return out

    def table(self) -> str:
        def cell(x):
            return "–" if x is None else fixed(x, 3)

        lines = [f"{len(self)} alternative geometries that fit the tables as well: a bounded random walk from the "
                 f"model (acceptance {fixed(100 * self.acceptance, 0)} %), whose steps are correlated, so their range "
                 "is stated, not percentiles", "",
                 "| prediction | the model | lowest | highest | alternatives below the model | unit |",
                 "|---|---|---|---|---|---|"]
        for r in self.rows():
            below = "–" if r["below"] is None else f"{r['below']} of {r['samples']}"
            lines.append(f"| {r['label']} | {cell(r['model'])} | {fixed(r['lowest'], 3)} | {fixed(r['highest'], 3)} | "
                         f"{below} | {r['unit']} |")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        """JSON-ready: the count, the acceptance and each prediction's spread (median, 5 %, 95 %, min, max: order
        statistics of correlated samples, not a credible interval), the model's own value and how many lie below."""
        own = {k: {"model": v, "below_model": int(np.sum(np.asarray(vals) < v))}
               for k, vals in {**self.predictions, **self.untabulated_hz}.items()
               if (v := self.start.get(k)) is not None and len(vals)}
        return {"samples": len(self), "acceptance": self.acceptance,
                **{k: {**_spread(v), **own.get(k, {})} for k, v in self.predictions.items()},
                "untabulated_hz": {k: {**_spread(v), **own.get(k, {})} for k, v in self.untabulated_hz.items()}}

    def csv(self) -> str:
        """One row per admitted geometry: the predictions, the untabulated modes, then the parameters."""
        cols = [*self.predictions, *self.untabulated_hz, *self.names]
        data = np.column_stack([*self.predictions.values(), *self.untabulated_hz.values(), self.samples])
        return ",".join(cols) + "\n" + "\n".join(",".join(f"{v:.8g}" for v in row) for row in data) + "\n"

    def plot(self, ax=None):
        """Histograms of the predictions over the admitted geometries (one panel each; ``ax``: the first only)."""
        from matplotlib.ticker import MaxNLocator

        from ..util.figures import pyplot, subplots

        panels = [(f"{label} ({unit})", v) for label, v, unit in self._rows()]
        if ax is not None:
            fig, axes = subplots(ax)
            panels = panels[:1]
        else:
            fig, axes = pyplot().subplots(1, len(panels), figsize=(3.2 * len(panels), 3.2), constrained_layout=True)
        starts = [r["model"] for r in self.rows()]
        for a, (label, v), own in zip(np.atleast_1d(axes), panels, starts):
            a.hist(v, bins=max(5, min(30, len(v) // 4)), color="0.45")
            if own is not None:  # the calibrated model, where the walk started
                a.axvline(own, color="C3", lw=1.4, ls="--")
            a.set_xlabel(label)
            a.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts of geometries
        np.atleast_1d(axes)[0].set_ylabel("admitted geometries")
        fig.suptitle(f"{len(self)} alternative geometries that fit the targets as well (dashed: the model)")
        return fig

    def save(self, folder) -> Path:
        """Write ``uncertainty.md``, ``uncertainty.csv``, ``uncertainty.json`` and ``uncertainty.png`` into ``folder``
        (a new folder or a run folder, :class:`~suv_mj.util.results.Output`); returns the folder."""
        from ..util.figures import save_figure
        from ..util.io import atomic_write_json, atomic_write_text
        from ..util.results import Output

        out = Output(folder)
        with out as path:
            atomic_write_text(path / "uncertainty.md", self.table())
            atomic_write_text(path / "uncertainty.csv", self.csv())
            atomic_write_json(path / "uncertainty.json", self.to_dict())
            save_figure(self.plot(), path / "uncertainty.png", dpi=110)
        return out.target


def _spread(v) -> dict:
    return {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)), "p95": float(np.percentile(v, 95)),
            "min": float(np.min(v)), "max": float(np.max(v))}


def within(model: Model, targets: Targets, reference: tuple[np.ndarray, ...] | None = None) -> bool:
    """Every fitted mode within its table's tolerance; a mode the calibration could not meet may not get worse
    than it is in ``reference`` (its |errors| at the calibrated point, per table) plus half the tolerance."""
    ev = targets.evaluate(model, extra=False)
    for i, (t, e) in enumerate(zip(targets.tables, ev.errors())):
        err = np.abs(e)
        lim = np.full(len(err), t.tolerance)
        if reference is not None:
            lim = np.maximum(lim, reference[i] + t.tolerance / 2)
        if not np.all(err[t.fitted] <= lim[t.fitted]):
            return False
    return True


def uncertainty(model: Model, calib: Calibration, n: int, *, targets: Targets, step: float = 0.02,
                seed: int | None = None, progress: Callable[[int, int], None] | None = None,
                thin: int = 1) -> UncertaintyResult:
    """Bounded random walk over every listed parameter (fitted and unfitted), from the calibrated model.

    A step moves each parameter by a normal draw of ``step`` × its range (reflected at the bounds; the step
    adapts to keep about a quarter of the proposals) and is accepted when every fitted mode stays within
    its tolerance (a mode the calibration could not meet may not get worse by more than half its tolerance);
    ``n`` accepted samples are returned, each with ``targets.predict``'s predictions and the frequencies of the
    modes no table names. ``model`` must already hold the calibrated values (the walk starts from it); its own
    values are kept as ``start``. ``thin`` keeps every ``thin``-th accepted step only (``n`` of ``n × thin``), so
    that the samples are less alike: the walk goes farther for the same number.
    """
    from ..dynamics.assembly import assemble

    params = calib.parameters
    lo, hi = calib.bounds(params)
    x = np.array([current(model, p) for p in params])
    rng = np.random.default_rng(calib.seed if seed is None else seed)
    start = apply(model, params, x)
    reference = tuple(np.abs(e) for e in targets.evaluate(start, extra=False).errors())
    if not within(start, targets, reference):  # pragma: no cover - cannot fail by construction
        raise ModelError("the starting model is not admitted")
    rows: list[np.ndarray] = []
    predictions: dict[str, list[float]] = {}
    start_sys = assemble(start)
    start_modes = linear.modes(start_sys)
    start_ids = modeid.identify(start, start_sys, start_modes)
    # The names the starting model's modes have (in the candidates' order), each followed through the walk.
    untabulated = [k for k in modeid.names(model) if k in start_ids and k not in targets.modes]
    own = {k: float(v) for k, v in (targets.predict(start, start_sys) if targets.predict is not None else {}).items()}
    own |= {k: float(start_modes.frequency_hz[start_ids.index(k)]) for k in untabulated}
    extra: dict[str, list[float]] = {k: [] for k in untabulated}
    tried = accepted_recent = accepted = 0
    while len(rows) < n and tried < 50 * n * thin:
        tried += 1
        if tried % 20 == 0:  # keep the acceptance near a quarter: smaller steps when most are refused
            step *= 0.6 if accepted_recent < 3 else (1.4 if accepted_recent > 10 else 1.0)
            accepted_recent = 0
        y = x + rng.normal(0.0, step, len(x)) * (hi - lo)
        y = np.where(y < lo, 2 * lo - y, y)
        y = np.where(y > hi, 2 * hi - y, y)
        y = np.clip(y, lo, hi)
        m = apply(model, params, y)
        if not within(m, targets, reference):
            continue
        x = y
        accepted_recent += 1
        accepted += 1
        if accepted % thin:
            continue
        sys_ = assemble(m)  # the numpy assembly: MuJoCo's linearisation to 1e-10, without a compile
        md = linear.modes(sys_)
        ids = modeid.identify(m, sys_, md)
        if set(ids) != set(start_ids):  # a mode named anew by its energy: keep the start's names on its shapes
            ids = modeid.track(m, sys_, start_modes.shapes, start_ids, md)
        rows.append(y)
        for k, v in (targets.predict(m, sys_) if targets.predict is not None else {}).items():
            predictions.setdefault(k, []).append(float(v))
        for k in extra:
            if k in ids:  # a sample may name its modes otherwise: its frequency of this one is not known
                extra[k].append(md.frequency_hz[ids.index(k)])
        if progress:
            progress(len(rows), n)
    return UncertaintyResult(tuple(p.name for p in params), np.array(rows),
                             {k: np.array(v) for k, v in predictions.items()}, dict(targets.labels),
                             {k: np.array(v) for k, v in extra.items()}, accepted / max(tried, 1), own)
