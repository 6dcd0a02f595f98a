"""Minimise the seat level over the design box (the paper's sec. 5, Tables 4 and 5, Fig. 21), on any vehicle.

The paper used a commercial progressive quadratic response-surface method; here a global search
(scipy's differential evolution, fixed seed, each generation one batched evaluation through the store)
is followed by a local polish (L-BFGS-B with a central-difference gradient evaluated as one batch). The
variables are scaled to the unit cube between their bounds, so masses (80–120 %) and stiffnesses
(50–200 %) weigh alike. The optimum is confirmed by a MuJoCo time-domain run of the compiled model with the
optimum patched in, and set beside a reference design where one is given (the command line gives the paper's own
optimum, Table 4's ratios applied to this model, for the paper's vehicle: :func:`suv_mj.paper.vehicle.paper_optimum`)
and beside reference frequency columns (Table 5's for the paper's vehicle).

With ``probe`` (``--point``) the objective is that point's level: every line then names the point, and the
driver seat's level at the present design, the optimum and the reference design is reported beside it
(``seat``), since a design that quiets one point may make the seat louder.
"""

from __future__ import annotations

import contextlib
import hashlib
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..dynamics import mjcf, simulate
from ..analyses import points
from ..analyses.context import AnalysisContext
from ..analyses.reference import ReferenceColumn
from ..model import Model
from ..dynamics.parametric import ParametricSystem
from . import StudyError, sizes
from ._common import SEAT, evaluator, level_key, level_name, objective_label, save_result
from .design import DesignSpace, ReferenceDesign, named_modes
from .guide import design_guide
from .runner import progress_bar
from .store import Store
from ..util.numbers import fixed, signed, significant

__all__ = ["BoxMinimum", "OptimizeResult", "minimize_box", "run", "shared_searches"]

FRF_HZ = (0.5, 50.0, 2000)  #: Fig. 21's frequency axis: start, stop (Hz), points
TD_TOLERANCE_DB = 0.1  #: the time-domain run must confirm the frequency-domain optimum within this


@dataclass(frozen=True)
class BoxMinimum:
    """Result of :func:`minimize_box`: ``x`` (p,), ``fun``, evaluations, generations, wall time (s)."""

    x: np.ndarray
    fun: float
    nfev: int
    generations: int
    wall_s: float
    message: str


_SHARED: list[dict] = []  #: the searches of each open :func:`shared_searches` block


@contextlib.contextmanager
def shared_searches(searches: dict | None = None):
    """Within the block, :func:`run` searches an objective once: a second search of the same objective (the same
    parametric system, bit for bit, and probe), box, seed, budget and search function takes the first one's
    :class:`BoxMinimum`.

    The search is deterministic (fixed seed), so the second would find the same optimum by the same evaluations;
    the reproduction report searches the shipped model's Table 4 box twice (its Table 4 and its calibration
    summary). The evaluation counts of the second result (``evaluations``) then leave out the search. ``searches``
    keeps them beyond the block (a later block given the same dict finds them); blocks nest, and a search run in
    one is kept by every open block.
    """
    _SHARED.append({} if searches is None else searches)
    try:
        yield
    finally:
        _SHARED.pop()


def _search_key(ps: ParametricSystem, space: DesignSpace, probe, budget: tuple) -> str:
    """SHA-256 of everything a search's outcome depends on: the model, the parametric system's matrices (a
    MuJoCo linearisation and the numpy assembly differ in their last digits), the box, the probe, the budget."""
    where = None if probe is None else (probe[0], *np.ravel(probe[1:]).astype(float).tolist())  # exact floats
    h = hashlib.sha256(repr((ps.model.digest, space.keys, where, budget)).encode())
    b = ps.base
    for a in (b.M, b.K, b.C, b.B, b.Jz_seat, space.lower, space.upper, space.present):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    for parts in (ps.mass_parts, ps.stiffness_parts, ps.damping_parts):
        for k in sorted(parts):
            h.update(k.encode() + np.ascontiguousarray(parts[k], dtype=float).tobytes())
    h.update(repr(sorted(ps.present.items())).encode())
    return h.hexdigest()


def _quiet(callback: Callable[[], object]) -> Callable:
    """DE stops when its callback returns True; a progress bar's update() may return True, so swallow it."""

    def cb(*args, **kwargs) -> bool:
        callback()
        return False

    return cb


def minimize_box(
    fun: Callable[[np.ndarray], np.ndarray],
    lower,
    upper,
    *,
    seed: int = 0,
    popsize: int = 15,
    maxiter: int = 400,
    tol: float = 1e-7,
    polish: bool = True,
    callback: Callable[[], None] | None = None,
) -> BoxMinimum:
    """Global minimum of a vectorised ``fun`` ((m, p) → (m,)) in the box [lower, upper].

    Differential evolution (``scipy.optimize.differential_evolution``, ``vectorized=True``, deferred
    updating, fixed ``seed``) on the unit cube, then L-BFGS-B from its best point with a batched
    central-difference gradient; the better of the two is returned.
    """
    from scipy.optimize import differential_evolution, minimize

    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    p = len(lo)
    t0 = time.perf_counter()
    count = {"n": 0}

    def on_cube(U: np.ndarray) -> np.ndarray:  # (m, p) in [0, 1] → values
        U = np.clip(np.atleast_2d(U), 0.0, 1.0)
        count["n"] += len(U)
        return np.asarray(fun(lo + U * (hi - lo)), dtype=float)

    de = differential_evolution(
        lambda U: on_cube(U.T),
        [(0.0, 1.0)] * p,
        seed=seed,
        popsize=popsize,
        maxiter=maxiter,
        tol=tol,
        atol=0.0,
        vectorized=True,
        updating="deferred",
        polish=False,
        callback=_quiet(callback) if callback else None,
    )
    best_u, best_f, msg = np.asarray(de.x), float(de.fun), str(de.message)
    if polish:
        h = 1e-6

        def f_and_grad(u):
            up, dn = np.clip(u + h * np.eye(p), 0, 1), np.clip(u - h * np.eye(p), 0, 1)
            y = on_cube(np.vstack([u, up, dn]))
            step = np.diag(up - dn)
            return y[0], (y[1 : 1 + p] - y[1 + p :]) / np.where(step > 0, step, 1.0)

        loc = minimize(
            f_and_grad,
            best_u,
            jac=True,
            method="L-BFGS-B",
            bounds=[(0.0, 1.0)] * p,
            options={"ftol": 1e-12, "gtol": 1e-9, "maxiter": 200},
        )
        if loc.fun < best_f:
            best_u, best_f = np.clip(loc.x, 0, 1), float(loc.fun)
            msg += "; polished by L-BFGS-B"
    return BoxMinimum(lo + best_u * (hi - lo), best_f, count["n"], int(de.nit), time.perf_counter() - t0, msg)


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """The optimum beside the present design and a reference design (the paper's optimum, in this model).

    Attributes
    ----------
    keys, present (p,) SI; lower, upper (p,) bounds as ratios
    baseline_db, optimum_db, reference_db : seat levels (dB) of present, our optimum, the reference design (None
    without one)
    optimum_ratios, reference_ratios : (p,) ratios to present (Table 4 style)
    time_domain_db : {"optimum": dB, <reference name>: dB} from MuJoCo runs with the designs patched in
    modes_hz : {"present"|"optimum"|<reference name>: {mode id: Hz}} (Table 5 style)
    frf_hz (n,), frf : {"present"|"optimum"|<reference name>: (n,) complex (m/s²)/(N·m)} (Fig. 21)
    search : :class:`BoxMinimum`
    objective : "seat", or the label of the ``--point`` whose level ``baseline_db``, ``optimum_db``,
    ``reference_db``, ``time_domain_db`` and ``frf`` are
    seat_db : {"present"|"optimum"|<reference name>: dB} the driver seat's level at each design when the
    objective is a point (None at the seat)
    reference : the :class:`~suv_mj.studies.design.ReferenceDesign`, or None
    columns : reference frequency columns beside the Table 5 style table (the paper's Table 3 and 5)
    box : what the design box is called (:attr:`DesignSpace.label`)
    """

    frequency_hz: float
    keys: tuple[str, ...]
    present: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    baseline_db: float
    optimum_ratios: np.ndarray
    optimum_db: float
    reference_ratios: np.ndarray | None
    reference_db: float | None
    time_domain_db: dict
    modes_hz: dict
    frf_hz: np.ndarray
    frf: dict
    search: BoxMinimum
    evaluations: dict
    objective: str = SEAT
    seat_db: dict | None = None
    reference: ReferenceDesign | None = None
    columns: tuple[ReferenceColumn, ...] = ()
    box: str = "the design box"
    guide: str = ""
    guide_anova: object = None
    guide_note: str = ""

    @property
    def delta_db(self) -> float:
        return self.optimum_db - self.baseline_db

    @property
    def designs(self) -> tuple[str, ...]:
        """The designs reported: present, optimum and the reference's name where there is one."""
        return ("present", "optimum") + ((self.reference.name,) if self.reference else ())

    def seat(self) -> dict | None:
        """The driver seat at the present design, the optimum and the reference, when the objective is a point:
        ``{baseline_db, optimum_db, delta_db, <reference>_db, <reference>_delta_db}`` (dB)."""
        if self.seat_db is None:
            return None
        s = self.seat_db
        out = {"baseline_db": s["present"], "optimum_db": s["optimum"], "delta_db": s["optimum"] - s["present"]}
        if self.reference:
            n = self.reference.name
            out.update({f"{n}_db": s[n], f"{n}_delta_db": s[n] - s["present"]})
        return out

    @property
    def confirmed(self) -> bool:
        """The time-domain level of the optimum agrees with the frequency-domain one within 0.1 dB."""
        return abs(self.time_domain_db["optimum"] - self.optimum_db) <= TD_TOLERANCE_DB

    def values(self, which: str = "optimum") -> dict[str, float]:
        r = self.optimum_ratios if which == "optimum" else self.reference_ratios
        return {k: float(v) for k, v in zip(self.keys, r * self.present)}

    def rows(self) -> list[dict]:
        """Table 4 style: per variable present / bounds / our optimum / the reference design, SI and ratio."""
        n = self.reference.name if self.reference else None
        return [
            {
                "variable": k,
                "present_si": float(self.present[j]),
                "lower_si": float(self.lower[j] * self.present[j]),
                "upper_si": float(self.upper[j] * self.present[j]),
                "optimum_si": float(self.optimum_ratios[j] * self.present[j]),
                "optimum_ratio": float(self.optimum_ratios[j]),
                **({f"{n}_optimum_si": float(self.reference_ratios[j] * self.present[j]),
                    f"{n}_optimum_ratio": float(self.reference_ratios[j])} if n else {}),
            }
            for j, k in enumerate(self.keys)
        ]

    def mode_rows(self) -> list[dict]:
        """Table 5 style: natural frequencies (Hz) of present / optimum / the reference design, with the reference
        columns."""
        m, n = self.modes_hz, self.reference.name if self.reference else None
        return [
            {
                "id": i,
                "present_hz": m["present"][i],
                "optimum_hz": m["optimum"][i],
                **({f"{n}_optimum_hz": m[n][i]} if n else {}),
                **{c.key: c.get(i) for c in self.columns},
            }
            for i in sorted(m["present"], key=m["present"].get)
        ]

    def to_dict(self) -> dict:
        ref = self.reference
        return {
            "baseline_db": self.baseline_db,
            "optimum_db": self.optimum_db,
            "delta_db": self.delta_db,
            "variables": {
                k: {"value": v, "ratio": float(r)} for (k, v), r in zip(self.values().items(), self.optimum_ratios)
            },
            **({"seat": self.seat()} if self.seat_db is not None else {}),
            **({f"{ref.name}_optimum": {
                level_key(self.objective): self.reference_db,
                "delta_db": self.reference_db - self.baseline_db,
                "variables": {
                    k: {"value": v, "ratio": float(r)}
                    for (k, v), r in zip(self.values(ref.name).items(), self.reference_ratios)
                },
            }} if ref else {}),
            # without the confirmation (confirm=False) there is no time-domain level: null, never NaN
            "time_domain_db": {k: (float(v) if np.isfinite(v) else None) for k, v in self.time_domain_db.items()},
            "confirmed_in_time_domain": self.confirmed,
            "frequency_hz": self.frequency_hz,
            "modes": self.mode_rows(),
            "table4": self.rows(),
            "search": {
                "evaluations": self.search.nfev,
                "generations": self.search.generations,
                "wall_s": self.search.wall_s,
                "message": self.search.message,
            },
            "evaluations": self.evaluations,
            **({"guide": self.guide} if self.guide else {}),
        }

    def table(self) -> str:
        unit = lambda k: "kg" if k.endswith(".mass") else "N/m"  # noqa: E731
        what = level_name(self.objective)
        ref = self.reference
        n = ref.name if ref else None
        lines = [
            f"Optimum of the {what} in {self.box} at {self.frequency_hz:g} Hz: {fixed(self.optimum_db)} dB, "
            f"{signed(self.delta_db)} dB from the present {fixed(self.baseline_db)} dB "
            + (f"(time domain {fixed(self.time_domain_db['optimum'], 3)} dB: "
               + ("confirmed" if self.confirmed else "NOT confirmed") + f" within {TD_TOLERANCE_DB} dB)"
               if np.isfinite(self.time_domain_db["optimum"]) else "(not run in the time domain)"),
        ]
        if ref:
            lines.append(
                f"  {ref.label} in this model: {what} {fixed(self.reference_db)} dB, "
                f"{signed(self.reference_db - self.baseline_db)} dB"
                + (f" (time domain {fixed(self.time_domain_db[n], 3)} dB)" if np.isfinite(self.time_domain_db[n])
                   else ""))
        seat = self.seat()
        if seat is not None:
            lines.append(
                f"  the driver seat (not the objective): {fixed(seat['optimum_db'])} dB at the optimum, "
                f"{signed(seat['delta_db'])} dB from the present {fixed(seat['baseline_db'])} dB"
                + (f"; {ref.short} {fixed(seat[f'{n}_db'])} dB ({signed(seat[f'{n}_delta_db'])} dB)" if ref else ""))
        width = max([34, *(len(k) for k in self.keys)])
        lines += [
            f"  search: {self.search.nfev} evaluations, {self.search.generations} generations, {fixed(self.search.wall_s)} s",
            "",
            "Table 4 style (SI; ratio to present in brackets)",
            (f"{'variable':{width}s} {'present':>11s} {'lower':>11s} {'upper':>11s} {'optimum':>19s}"
             + (f" {ref.title:>19s}" if ref else "")),
        ]
        for r in self.rows():
            k = r["variable"]
            lines.append(
                f"{k:{width}s} {significant(r['present_si'], 5):>11s} {significant(r['lower_si'], 5):>11s} "
                f"{significant(r['upper_si'], 5):>11s} {significant(r['optimum_si'], 5):>11s} "
                f"({fixed(r['optimum_ratio'])}) "
                + (f"{significant(r[f'{n}_optimum_si'], 5):>11s} ({fixed(r[f'{n}_optimum_ratio'])})  " if ref else " ")
                + unit(k)
            )
        wid = max([20, *(len(r["id"]) for r in self.mode_rows())])
        lines += [
            "",
            "Table 5 style: natural frequencies (Hz)",
            f"{'mode':{wid}s} {'present':>8s} {'optimum':>8s}" + (f" {f'{n} opt':>9s}" if ref else "")
            + "".join(f" {c.title:>10s}" for c in self.columns),
        ]
        for r in self.mode_rows():
            lines.append(
                f"{r['id']:{wid}s} {fixed(r['present_hz']):>8s} {fixed(r['optimum_hz']):>8s}"
                + (f" {fixed(r[f'{n}_optimum_hz']):>9s}" if ref else "")
                + "".join(f" {r[c.key] if r[c.key] is not None else '':>10}" for c in self.columns)
            )
        return "\n".join(lines)

    def plot(self, ax=None):
        from .figures import optimize_figure

        return optimize_figure(self, ax)

    def save(self, folder, extra=None):
        """``optimize.csv`` (Table 4), ``optimize_modes.csv`` (Table 5), ``optimize_frf.csv``, ``optimize.json``,
        ``optimize.txt``, ``optimize.png`` (Fig. 21) into ``folder``."""
        return save_result(self, folder, "optimize", extra)


def run(
    model: Model,
    *,
    store: Store | str | Path | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    seed: int = 0,
    popsize: int = 15,
    maxiter: int = 400,
    tol: float = 1e-7,
    confirm: bool = True,
    ps: ParametricSystem | None = None,
    context=None,
    space: DesignSpace | None = None,
    probe=None,
    reference: ReferenceDesign | None = None,
    columns=(),
    guide: bool = True,
    quantity=None,
) -> OptimizeResult:
    """Minimise the seat level in the design box; report Tables 4 and 5 and Fig. 21 beside the reference design,
    and the design guide.

    Parameters
    ----------
    model, store, workers, scheduler, progress, ps
        The studies' common call shape (see :mod:`suv_mj.studies`).
    seed, popsize, maxiter, tol
        Of the differential evolution (fixed seed: the same optimum every run).
    confirm : bool
        Run the optimum and the reference design in MuJoCo's time domain (about 0.1 s each).
    context : AnalysisContext, optional
        ``model``'s analyses (:class:`suv_mj.analyses.context.AnalysisContext`): its parametric system (when ``ps`` is
        not given) and a copy of its compiled model for the confirmation.
    space : DesignSpace, optional
        The design variables and their bounds (default the model file's, :meth:`DesignSpace.declared`).
    probe : Point or (body, position, direction), optional
        The objective point when it is not the seat (``ps`` must be retargeted to it,
        :func:`suv_mj.analyses.points.retarget`): the time-domain runs measure there along ``direction``, the
        labels name it (a :class:`~suv_mj.analyses.points.Point`'s label), and the seat's level at each design is
        reported beside it.
    reference : ReferenceDesign, optional
        A design to set beside the optimum (the paper's optimum for the paper's vehicle,
        :func:`suv_mj.paper.vehicle.paper_optimum`); none by default.
    columns : sequence of ReferenceColumn
        Reference frequencies beside the Table 5 style table (the paper's Table 3 and 5 for its vehicle).
    guide : bool
        Write the design guide (:attr:`OptimizeResult.guide`), with the full factorial's ANOVA beside the search where
        its 3^p designs fit (:func:`suv_mj.studies.doe.factorial_for_guide`, through the same store).
    quantity : Objective, optional
        Minimise an order's level or the weighted r.m.s. (:mod:`suv_mj.studies.objectives`) instead of the seat
        level; the confirmation then runs every order in batched rollouts, as it does on an engine model.

    Raises
    ------
    StudyError
        A search of more designs (at most) than :data:`~suv_mj.studies.sizes.MAX_DESIGNS`, before any evaluation;
        no design variables (the model declares none and no ``space`` is given).
    """
    if ps is None:
        ps = context.parametric if context is not None else ParametricSystem.build(model)
    space = DesignSpace.declared(ps, study="study optimize") if space is None else space
    p = len(space.keys)
    sizes.check_designs([("search (at most)", sizes.search_designs(p, popsize, maxiter))], p,
                        option=f"study optimize with {p} --vars", advice="use fewer --vars")
    objective = objective_label(probe) if quantity is None else quantity.label
    if probe is not None:
        probe = (probe.body, probe.position, probe.direction) if hasattr(probe, "body") else tuple(probe)
    # One bar of generations (no total: the search stops when it converges), none per generation's batch.
    with (
        evaluator(
            model, store=store, workers=workers, scheduler=scheduler, progress=False, study="optimize", ps=ps,
            keys=space.keys, quantity=quantity,
        ) as ev,
        progress_bar(None, "optimize", progress, unit="gen") as bar,
    ):
        # keyed by the search function too: a test's smaller budget (a stand-in minimize_box) is another search
        key = (_search_key(ps, space, probe, (seed, popsize, maxiter, tol)), minimize_box) if _SHARED else None
        best = next((found[key] for found in reversed(_SHARED) if key in found), None)
        if best is None:
            best = minimize_box(
                ev.levels,
                space.lower * space.present,
                space.upper * space.present,
                seed=seed,
                popsize=popsize,
                maxiter=maxiter,
                tol=tol,
                callback=lambda: bar.update(1),
            )
            for found in _SHARED:
                found[key] = best
        ref_r = space.reference_ratios(reference) if reference else None
        y = ev.levels(space.values(np.vstack([np.ones(len(space.keys))] + ([ref_r] if reference else []))))
        base_db, ref_db = y[0], (y[1] if reference else None)
        stats = ev.stats.to_dict()
    opt_r = best.x / space.present
    designs = {"present": {}, "optimum": space.as_dict(best.x)}
    if reference:
        designs[reference.name] = space.as_dict(space.values(ref_r))
    modes, prev = {}, None
    for name, values in designs.items():
        nm, shapes = named_modes(ps, values, prev)
        prev = prev or shapes  # name every design against the present one's shapes
        modes[name] = dict(nm.frequency_hz)
    f = np.linspace(*FRF_HZ[:2], FRF_HZ[2])
    frf = {name: ps.system(values).frf(f) for name, values in designs.items()}
    seat_db = None
    if probe is not None:  # the seat beside the point: its own fast path (the model's, not retargeted)
        seat_ps = context.parametric if context is not None else ParametricSystem.build(model)
        y = seat_ps.seat_levels(space.keys, space.values(np.vstack([np.ones(p), opt_r] + ([ref_r] if reference else []))))
        seat_db = dict(zip(designs, map(float, y)))
    td = {}
    if confirm and (model.excitation.has_orders or quantity is not None):  # every order in batched rollouts
        if probe is not None:
            raise StudyError("study optimize --point: the time-domain confirmation of an engine's orders or of an "
                             "--objective reads the seat's accelerometer; drop --point (or --objective)")
        from .time_kernel import time_kernel

        names = list(designs)[1:]
        rows = np.vstack([best.x] + ([space.values(ref_r)] if reference else []))
        y, _ = time_kernel(model, ps, space.keys, quantity=quantity, context=context)(rows)
        td = dict(zip(names, map(float, y)))
    elif confirm:
        import copy

        if probe is None:
            mjm = copy.copy(context.mj_model) if context is not None else mjcf.compile_model(model)
        else:
            mjm = mjcf.compile_model(model, probe=probe[:2])
        for name in list(designs)[1:]:
            variant = model.with_params(designs[name])
            mjcf.patch_model(mjm, variant)
            if probe is None:
                td[name] = simulate.idle(variant, context=AnalysisContext(variant, ps.system(designs[name]), mjm)).level_db
            else:
                td[name] = points.run_level(variant, simulate.idle(variant, context=AnalysisContext(variant, None, mjm)),
                                            probe[2])
    else:
        td = {name: float("nan") for name in list(designs)[1:]}
    result = OptimizeResult(
        model.excitation.frequency,
        space.keys,
        space.present,
        space.lower,
        space.upper,
        float(base_db),
        opt_r,
        float(best.fun),
        ref_r,
        None if ref_db is None else float(ref_db),
        td,
        modes,
        f,
        frf,
        best,
        stats,
        objective,
        seat_db,
        reference,
        tuple(columns),
        space.label,
    )
    if not guide:
        return result
    from dataclasses import replace

    from .doe import factorial_for_guide

    anova, why = factorial_for_guide(model, space, store=store, workers=workers, scheduler=scheduler,
                                     progress=progress, ps=ps, **({} if quantity is None else {"quantity": quantity}))
    return replace(result, guide=design_guide(anova=anova, optimum=result, objective=objective, no_anova=why),
                   guide_anova=anova, guide_note=why)
