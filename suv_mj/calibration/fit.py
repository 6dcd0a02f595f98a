"""The fit: a bounded, seeded, multi-start least squares toward the caller's targets, and what the data pin down.

Residuals are the targets' (:class:`~suv_mj.calibration.targets.Targets`: frequency errors in units of their
tolerance, an extra target times its weight) and a weak pull toward the prior, which keeps the parameters the
targets leave free where the prior put them. The Jacobian's singular vectors at the best fit then say which
parameters the targets pin down and which they leave free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..model import Model, ModelError
from .checkpoint import Checkpoint, key
from .geometry import apply
from .pool import ResidualPool
from .spec import Calibration, Parameter
from .targets import Targets

__all__ = ["CalibrationResult", "assess", "calibrate", "check_moves", "feasibility", "jacobian", "least_squares_fit",
           "residuals", "start_key", "start_points"]


def residuals(model: Model, calib: Calibration, x: np.ndarray, *, targets: Targets,
              params: Sequence[Parameter] | None = None) -> np.ndarray:
    """Least-squares residuals of the geometry ``x`` (``params`` order, default ``calib.fitted``): the targets'
    residuals, then the pull to the prior (``calib.regularization`` per whole range)."""
    params = calib.fitted if params is None else params
    lo, hi = calib.bounds(params)
    prior = calib.regularization * (np.asarray(x) - calib.prior(params)) / (hi - lo)
    return np.concatenate([targets.residuals(apply(model, params, x)), prior])


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """A fitted (or assessed) geometry: parameter values, per-mode errors per table (fractions), the extra
    target's measures, bound hits and identifiability. Follows the result contract (``util/results.py``)."""

    calibration: Calibration
    targets: Targets
    x: np.ndarray
    cost: float
    errors: tuple[dict, ...]
    on_bound: tuple[str, ...]
    singular_values: np.ndarray
    pinned: tuple[str, ...]
    free: tuple[str, ...]
    starts: tuple[float, ...] = field(default=())
    extra: dict = field(default_factory=dict)

    def error(self, table: str) -> dict:
        """The errors (f/f_target − 1 by mode id) of the table named ``table``."""
        return self.errors[[t.name for t in self.targets.tables].index(table)]

    def _verdicts(self) -> dict[str, list[str]]:
        from .reproducibility import verdict

        out: dict[str, list[str]] = {"MISSED": [], "at the limit": []}
        for t, err in zip(self.targets.tables, self.errors):
            for k, fitted in zip(t.hz, t.fitted):
                v = verdict(err[k], t.tolerance)
                if fitted and v in out and k not in out[v]:
                    out[v].append(k)
        return out

    def missed(self) -> tuple[str, ...]:
        """Fitted modes outside their tolerance in a table by more than the reproduction tolerance."""
        return tuple(self._verdicts()["MISSED"])

    def at_limit(self) -> tuple[str, ...]:
        """Fitted modes whose margin to their tolerance is within the reproduction tolerance (either side)."""
        return tuple(self._verdicts()["at the limit"])

    def report(self) -> str:
        """The calibration report (Markdown; the first part of CALIBRATION.md)."""
        from .report import render

        return render(self)

    def table(self) -> str:
        return self.report()

    def to_dict(self) -> dict:
        """JSON-ready: cost, missed and limit modes, errors per table (``<name>_error``), parameters, identifiability."""
        out = {"cost": self.cost, "missed": list(self.missed()), "at_limit": list(self.at_limit()),
               "excluded": list(self.targets.tables[0].excluded) if self.targets.tables else []}
        for t, err in zip(self.targets.tables, self.errors):
            out[f"{t.name}_error"] = dict(err)
        out.update({"on_bound": list(self.on_bound), "pinned": list(self.pinned), "free": list(self.free),
                    "parameters": {p.name: float(v) for p, v in zip(self.calibration.fitted, self.x)},
                    "starts": list(self.starts), **({self.targets.extra.name: self.extra} if self.extra else {})})
        return out

    def plot(self, ax=None):
        """Figure: each table's error per mode against its tolerance band (excluded modes hollow)."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(7.0, 3.6), constrained_layout=True)
        modes = self.targets.modes
        width = 0.8 / max(1, len(self.targets.tables))
        for i, (t, err) in enumerate(zip(self.targets.tables, self.errors)):
            pos = [modes.index(k) + (i - (len(self.targets.tables) - 1) / 2) * width for k in t.hz]
            vals = [100 * err[k] for k in t.hz]
            colors = [f"C{i}" if f else "none" for f in t.fitted]
            ax.bar(pos, vals, width, color=colors, edgecolor=f"C{i}", label=f"{t.label} (band ±{100 * t.tolerance:g} %)")
            ax.hlines([-100 * t.tolerance, 100 * t.tolerance], -0.5, len(modes) - 0.5, colors=f"C{i}", lw=0.7, ls=":")
        ax.set_xticks(range(len(modes)), modes, rotation=60, ha="right", fontsize=7)
        ax.set_ylabel("frequency error (%)")
        ax.legend(fontsize=7)
        return fig

    def save(self, folder) -> Path:
        """Write ``calibration_report.md`` and ``calibration.json`` into ``folder`` (a new folder or a run folder,
        :class:`~suv_mj.util.results.Output`); returns the folder."""
        from ..util.io import atomic_write_json, atomic_write_text
        from ..util.results import Output

        out = Output(folder)
        with out as path:
            atomic_write_text(path / "calibration_report.md", self.report())
            atomic_write_json(path / "calibration.json", self.to_dict())
        return out.target


def jacobian(fun: Callable, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, rel: float = 0.005,
             pool: ResidualPool | None = None) -> np.ndarray:
    """Central-difference Jacobian with steps of ``rel`` × each range (one-sided at a bound); the points are
    evaluated through ``pool`` where one is given."""
    pairs = []
    for i in range(len(x)):
        h = rel * (hi[i] - lo[i])
        a, b = x.copy(), x.copy()
        a[i], b[i] = max(lo[i], x[i] - h), min(hi[i], x[i] + h)
        pairs += [b, a]
    r = pool.map(fun, pairs) if pool is not None else [fun(y) for y in pairs]
    return np.array([(r[2 * i] - r[2 * i + 1]) / (pairs[2 * i][i] - pairs[2 * i + 1][i]) for i in range(len(x))]).T


def assess(model: Model, calib: Calibration, x: Sequence[float], *, targets: Targets, cost: float | None = None,
           starts: Sequence[float] = (), identifiability: bool = True, workers: int = 1) -> CalibrationResult:
    """The result the geometry ``x`` (``calib.fitted`` order) gives: errors, extra measures, bound hits, and (with
    ``identifiability``) the Jacobian's singular values (frequency rows in tolerance units, columns per whole
    range: a value above 1 is a combination the targets confine to less than its range); ``workers`` processes
    evaluate the Jacobian's points."""
    params = calib.fitted
    x = np.asarray(x, dtype=float)
    lo, hi = calib.bounds()
    fun = lambda y: residuals(model, calib, y, targets=targets)  # noqa: E731
    if cost is None:
        r = fun(x)
        cost = 0.5 * float(r @ r)
    fitted = apply(model, params, x)
    ev = targets.evaluate(fitted)
    on_bound = tuple(p.name for p, v, a, b in zip(params, x, lo, hi) if min(v - a, b - v) < 1e-3 * (b - a))
    sv, pinned, free = np.zeros(0), (), ()
    if identifiability:
        with ResidualPool(fun, workers) as pool:
            J = jacobian(fun, x, lo, hi, pool=pool)
        J = J[: J.shape[0] - len(params)] * (hi - lo)[None, :]
        _, sv, vt = np.linalg.svd(J, full_matrices=False)
        weight = np.sqrt(np.sum((vt[sv > 1.0] ** 2), axis=0))
        pinned = tuple(p.name for p, w in zip(params, weight) if w > 0.5)
        free = tuple(p.name for p, w in zip(params, weight) if w <= 0.5)
    errors = tuple({k: float(v) for k, v in zip(t.hz, e)} for t, e in zip(targets.tables, ev.errors()))
    extra = targets.extra.summary(fitted, ev.system) if targets.extra is not None else {}
    return CalibrationResult(calib, targets, x, float(cost), errors, on_bound, sv, pinned, free, tuple(starts), extra)


def start_points(calib: Calibration, n: int, x0: np.ndarray | None = None) -> list[np.ndarray]:
    """The ``n`` initial points of a multi-start: ``x0`` (default the prior), then uniform draws inside the
    bounds seeded by ``calib.seed``."""
    lo, hi = calib.bounds()
    rng = np.random.default_rng(calib.seed)
    first = calib.prior() if x0 is None else np.clip(np.asarray(x0, dtype=float), lo, hi)
    return [first] + [lo + rng.random(len(lo)) * (hi - lo) for _ in range(n - 1)]


def start_key(model: Model, calib: Calibration, targets: Targets, x0: np.ndarray, max_nfev: int) -> str:
    """What a start's result depends on: the model, the parameters and the prior's pull, the targets, its
    evaluation budget and initial point."""
    return key(model.digest, repr(calib.parameters), calib.regularization, targets.key(), max_nfev, x0.tolist())


def least_squares_fit(fun: Callable, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_nfev: int,
                      pool: ResidualPool | None = None):
    """One bounded fit (scipy ``least_squares``, trust-region reflective) from ``x0``: the scipy result; the
    finite differences go through ``pool`` where one is given (the same numbers, side by side)."""
    from scipy.optimize import least_squares

    return least_squares(fun, x0, bounds=(lo, hi), x_scale=hi - lo, diff_step=1e-4, max_nfev=max_nfev,
                         workers=pool.map if pool is not None else None)


def calibrate(model: Model, calib: Calibration, *, targets: Targets, starts: int | None = None,
              max_nfev: int = 200, progress: Callable[[str], None] | None = None,
              checkpoint: str | Path | None = None, x0: np.ndarray | None = None, bar: bool = False,
              workers: int = 1) -> CalibrationResult:
    """Bounded multi-start least squares toward ``targets``, seeded; the best start is assessed.

    The first start is the prior; the others are drawn uniformly inside the bounds with ``calib.seed``.

    Parameters
    ----------
    model : Model
        The model whose unpublished quantities are fitted (its fitted values are replaced, not used).
    calib : Calibration
        Parameters, priors, bounds and the prior's pull.
    targets : Targets
        What the fit aims at (the caller's: frequency tables, an extra target).
    starts : int, optional
        Number of starts (default ``calib.starts``).
    max_nfev : int
        Residual evaluations per start.
    progress : callable, optional
        Called with one line per finished start.
    checkpoint : path, optional
        A JSON-lines file that gets each start's result as it completes; starts already in it (same model,
        settings, targets and initial point) are not run again, so an interrupted calibration resumes.
    x0 : array, optional
        The first start (default: the prior); the others are drawn as always.
    bar : bool
        Show a tqdm progress bar on stderr (starts, the evaluations of the running one, the time left).
    workers : int
        Processes that evaluate the finite differences (:class:`~suv_mj.calibration.pool.ResidualPool`): the
        same result as one, sooner where the CPUs are free.
    """
    lo, hi = calib.bounds()
    x0s = start_points(calib, calib.starts if starts is None else starts, x0)
    evals = [0]
    pbar = None
    if bar:
        from tqdm import tqdm

        pbar = tqdm(total=len(x0s), unit="start", desc="calibrate", leave=False, dynamic_ncols=True)

    def raw(x):
        return residuals(model, calib, x, targets=targets)

    def fun(x):
        evals[0] += 1
        if pbar is not None:  # once per iteration: the finite differences go through the pool
            pbar.set_postfix_str(f"{evals[0] + pool.evaluations} evaluations", refresh=True)
        return raw(x)

    done = Checkpoint(checkpoint)
    best_x, best_cost, costs = None, math.inf, []
    with ResidualPool(raw, workers) as pool:
        costs = _starts(x0s, done, model, calib, targets, fun, lo, hi, max_nfev, pool, pbar, progress)
    if pbar is not None:
        pbar.close()
    for x_i, cost in costs:
        if cost < best_cost:
            best_x, best_cost = x_i, cost
    if best_x is None:
        raise ModelError(f"{calib.source}: no start of the calibration converged")
    return assess(model, calib, best_x, targets=targets, cost=best_cost, starts=[c for _, c in costs], workers=workers)


def _starts(x0s, done, model, calib, targets, fun, lo, hi, max_nfev, pool, pbar, progress) -> list:
    """(x, cost) of each start that converged, in order: from the checkpoint, or fitted and kept there."""
    out = []
    for i, start in enumerate(x0s):
        k = start_key(model, calib, targets, start, max_nfev)
        rec = done.get(k)
        if rec is not None:
            x_i, cost, note = np.array(rec["x"], dtype=float), float(rec["cost"]), " (from the checkpoint)"
        else:
            try:
                sol = least_squares_fit(fun, start, lo, hi, max_nfev, pool)
            except (ValueError, np.linalg.LinAlgError) as exc:  # a start in a degenerate corner: skip it
                if pbar is not None:
                    pbar.clear()
                if progress:
                    progress(f"start {i + 1}/{len(x0s)}: failed ({exc})")
                continue
            x_i, cost, note = sol.x, float(sol.cost), ""
            done.add(k, {"start": i, "x": x_i.tolist(), "cost": cost, "evaluations": int(sol.nfev),
                         "status": int(sol.status)})
        out.append((x_i, cost))
        if pbar is not None:
            pbar.update(1)
            pbar.clear()  # the line above the bar, not through it
        if progress:
            progress(f"start {i + 1}/{len(x0s)}: cost {cost:.4g}{note}")
        if pbar is not None:
            pbar.refresh()
    return out


def feasibility(model: Model, calib: Calibration, *, targets: Targets, starts: int = 2,
                max_nfev: int = 150, workers: int = 1) -> CalibrationResult:
    """The same fit with the excluded modes put back in: the evidence behind an exclusion.

    If the best compromise over all modes still misses the excluded ones badly, or drives parameters to
    their bounds, no plausible geometry meets them together with the rest.
    """
    return calibrate(model, replace(calib, exclude=(), exclude_table5=()), targets=targets.all_fitted(),
                     starts=starts, max_nfev=max_nfev, workers=workers)


def check_moves(model: Model, calib: Calibration, *, targets: Targets) -> None:
    """Refuse, before the fit, a fitted parameter that moves no target: the targets' residuals stay the same when
    it goes to its farther bound, at the prior and at a random geometry inside the bounds (a point moved along
    its own line of action, a mass centre of a body that only bounces, a key no target depends on). A parameter
    declared ``inert`` must move nothing (the declaration is checked too).

    Raises
    ------
    CalibrationFileError
        Naming the calibration file and the parameter.
    """
    from .spec import CalibrationFileError

    params = calib.fitted
    lo, hi = calib.bounds(params)
    rng = np.random.default_rng(calib.seed)
    moved = np.zeros(len(params), dtype=bool)
    for x in (calib.prior(params), lo + rng.random(len(lo)) * (hi - lo)):
        base = targets.residuals(apply(model, params, x))
        scale = 1e-9 * max(1.0, float(np.max(np.abs(base))))
        for i, p in enumerate(params):
            if moved[i]:
                continue
            y = x.copy()
            y[i] = lo[i] if x[i] - lo[i] > hi[i] - x[i] else hi[i]
            moved[i] = np.max(np.abs(targets.residuals(apply(model, params, y)) - base)) > scale
    for p, m in zip(params, moved):
        where = f"{calib.source}: parameter[{calib.parameters.index(p)}] ({p.name})"
        if not m and not p.inert:
            raise CalibrationFileError(f"{where}: moving {p.key} between its bounds changes no target (set fit = "
                                       "false, or choose another key)")
        if m and p.inert:
            raise CalibrationFileError(f"{where}.inert: declared inert, but moving {p.key} changes the targets")
