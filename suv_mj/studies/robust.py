"""Robust design over the idle-speed band: minimise the worst case (or the mean) of the seat level over a band.

Idle speed wanders with load by ±50–100 rpm, and a design tuned at 27.7 Hz may lose its gain a few rpm away.
The band objective takes the seat level at every speed of the band (1 rpm steps, frequency f = order × N / 60,
the gas torque amplitude of eq. 6 held constant) and minimises its maximum (default) or its arithmetic mean
over the design box, with the same search as the nominal optimum (:func:`suv_mj.studies.optimize.minimize_box`).
Each design's FRF over the band comes from one batched eigen-decomposition of its state matrix (2n × 2n, n coordinates), so the
whole band costs about as much as one frequency. The nominal optimum (at the idle frequency) and the reference
design (the paper's optimum, where the nominal optimum carries one) are evaluated over the same band beside the
present design.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..model import Model
from ..dynamics import linear
from ..dynamics.parametric import ParametricSystem
from ..model.speed import order_frequency
from . import optimize
from . import sizes
from ._common import level_name, save_result
from .design import DesignSpace
from .runner import progress_bar
from ..util.numbers import fixed

__all__ = ["BAND_POINTS", "SWEEP_RPM", "RobustResult", "band_kernel", "band_markdown", "run"]

BAND_POINTS = 101  #: speeds over the band (1 rpm steps over 780–880 rpm)
SWEEP_RPM = (650.0, 1100.0, 451)  #: the wider range over which "beats the present design by 3 dB" is measured
DESIGNS = ("present", "nominal", "robust")  #: the designs of every robust result; the reference design follows them


def band_kernel(ps: ParametricSystem, keys: Sequence[str], band: Sequence[float]):
    """What one evaluation of the band objective costs, for :func:`suv_mj.studies.sizes.estimate`: the levels of
    designs over the band's :data:`BAND_POINTS` speeds."""
    rpm = np.linspace(float(band[0]), float(band[1]), BAND_POINTS)
    return lambda X: linear.seat_level(ps.model, ps.stacked_system(keys, X), rpm=rpm)[0]


def _summary(rpm: np.ndarray, y: np.ndarray, idle_db: float) -> dict:
    k = int(np.argmax(y))
    return {"idle_db": idle_db, "low_edge_db": float(y[0]), "high_edge_db": float(y[-1]), "worst_db": float(y[k]),
            "worst_rpm": float(rpm[k]), "mean_db": float(y.mean())}


@dataclass(frozen=True, eq=False)
class RobustResult:
    """The nominal optimum, the band optimum and the present and reference designs over an idle-speed band.

    Attributes
    ----------
    nominal : OptimizeResult
        The idle-frequency optimum (with the reference design and the time-domain confirmation).
    objective : str
        ``"max"`` (worst case over the band) or ``"mean"`` (arithmetic mean of the dB levels).
    band_rpm : (low, high); rpm : (n,) the band's speeds (rpm)
    ratios : {design: (p,) ratios to present} for ``present``, ``nominal``, ``robust`` and the reference's name
    levels : {design: (n,) dB over ``rpm``}; sweep_rpm, sweep_levels : the same over 650–1100 rpm
    idle_db : {design: dB at the model's idle frequency}
    search : BoxMinimum of the band search; ``kept_nominal``: the nominal optimum scored better on the band
    objective than the search's best and is kept as the robust design
    """

    nominal: optimize.OptimizeResult
    objective: str
    band_rpm: tuple[float, float]
    rpm: np.ndarray
    ratios: dict
    levels: dict
    sweep_rpm: np.ndarray
    sweep_levels: dict
    idle_db: dict
    search: optimize.BoxMinimum
    kept_nominal: bool
    idle_rpm: float
    guide: str = ""

    @property
    def designs(self) -> tuple[str, ...]:
        """The designs compared: :data:`DESIGNS` and the nominal optimum's reference design, where it has one."""
        ref = self.nominal.reference
        return DESIGNS + ((ref.name,) if ref else ())

    # What the study writer reads from an optimize result, delegated to the nominal one.
    @property
    def frf_hz(self):
        return self.nominal.frf_hz

    @property
    def frf(self):
        return self.nominal.frf

    def mode_rows(self) -> list[dict]:
        return self.nominal.mode_rows()

    def design(self, name: str) -> dict:
        """Levels of one design: at idle, the band edges, the worst point, the mean, and where it beats present."""
        from ..analyses.sweep import beats_width

        out = _summary(self.rpm, self.levels[name], self.idle_db[name])
        delta = self.sweep_levels[name] - self.sweep_levels["present"]
        lo, hi, width = beats_width(self.sweep_rpm, delta, self.idle_rpm)
        step = float(self.sweep_rpm[1] - self.sweep_rpm[0])
        out["beats_present_by_3db"] = {"low_rpm": None if np.isnan(lo) else lo, "high_rpm": None if np.isnan(hi) else hi,
                                       "width_rpm": width, "total_rpm": float(np.count_nonzero(delta <= -3.0) * step)}
        return out

    def rows(self) -> list[dict]:
        """Table 4 style rows of the nominal optimum, with the robust optimum beside them."""
        return [{**r, "robust_optimum_si": float(self.ratios["robust"][j] * self.nominal.present[j]),
                 "robust_optimum_ratio": float(self.ratios["robust"][j])}
                for j, r in enumerate(self.nominal.rows())]

    def band_rows(self) -> list[dict]:
        """The level of each design at each speed of the band (dB)."""
        return [{"rpm": float(r), **{f"{d}_db": float(self.levels[d][i]) for d in self.designs}}
                for i, r in enumerate(self.rpm)]

    def to_dict(self) -> dict:
        keys, present = self.nominal.keys, self.nominal.present
        robust = {k: {"value": float(r * p), "ratio": float(r)} for k, r, p in zip(keys, self.ratios["robust"], present)}
        band = {
            "rpm": self.rpm.tolist(),
            "objective": self.objective,
            "present_max_db": float(self.levels["present"].max()),
            "optimum_max_db": float(self.levels["robust"].max()),
            "present_mean_db": float(self.levels["present"].mean()),
            "optimum_mean_db": float(self.levels["robust"].mean()),
            "nominal_max_db": float(self.levels["nominal"].max()),
            "nominal_mean_db": float(self.levels["nominal"].mean()),
            **{f"{d}_{k}_db": float(f(self.levels[d])) for d in self.designs[len(DESIGNS):]
               for k, f in (("max", np.max), ("mean", np.mean))},
            "designs": {d: self.design(d) for d in self.designs},
            "levels": {d: self.levels[d].tolist() for d in self.designs},
            "robust_optimum": {"variables": robust, "kept_nominal": self.kept_nominal,
                               "search": {"evaluations": self.search.nfev, "generations": self.search.generations,
                                          "wall_s": self.search.wall_s, "message": self.search.message}},
        }
        return {**self.nominal.to_dict(), "band": band}

    def band_table(self) -> str:
        lo, hi = self.band_rpm
        lines = [f"Over the idle-speed band {lo:g}-{hi:g} rpm ({level_name(self.nominal.objective)}s in dB; band "
                 f"objective: {self.objective})",
                 f"{'design':10s} {'idle':>7s} {f'{lo:g} rpm':>9s} {f'{hi:g} rpm':>9s} {'worst':>7s} {'at rpm':>7s} "
                 f"{'mean':>7s}  beats present by >= 3 dB"]
        for d in self.designs:
            s = self.design(d)
            b = s["beats_present_by_3db"]
            beat = "-" if d == "present" else (
                (f"{b['low_rpm']:g}-{b['high_rpm']:g} rpm ({b['width_rpm']:g} rpm wide)" if b["low_rpm"] is not None
                 else "not at idle") + f"; {b['total_rpm']:g} rpm of {self.sweep_rpm[0]:g}-{self.sweep_rpm[-1]:g} in all")
            lines.append(f"{d:10s} {fixed(s['idle_db']):>7s} {fixed(s['low_edge_db']):>9s} {fixed(s['high_edge_db']):>9s} "
                         f"{fixed(s['worst_db']):>7s} {fixed(s['worst_rpm'], 0):>7s} {fixed(s['mean_db']):>7s}  {beat}")
        if self.kept_nominal:
            lines.append("  the nominal optimum scored best on the band objective: kept as the robust design")
        return "\n".join(lines)

    def table(self) -> str:
        return self.nominal.table() + "\n\n" + self.band_table()

    def plot(self, ax=None):
        """Level against engine speed of the four designs, the band shaded."""
        from .figures import robust_figure

        return robust_figure(self, ax)

    def save(self, folder, extra=None):
        """``optimize.csv`` and the nominal optimum's tables, ``optimize_band.csv``, ``optimize.json``, ``optimize.txt``,
        ``optimize.png`` (level against engine speed) into ``folder``."""
        return save_result(self, folder, "optimize", extra)


def run(
    model: Model,
    *,
    band: Sequence[float] = (780.0, 880.0),
    objective: str = "max",
    store=None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    seed: int = 0,
    popsize: int = 15,
    maxiter: int = 400,
    tol: float = 1e-7,
    confirm: bool = True,
    ps: ParametricSystem | None = None,
    nominal: optimize.OptimizeResult | None = None,
    space: DesignSpace | None = None,
    probe=None,
    reference=None,
    columns=(),
    guide: bool = True,
) -> RobustResult:
    """Nominal optimum at idle and robust optimum over ``band``, compared over the band.

    Parameters
    ----------
    model, store, workers, scheduler, progress, ps
        The studies' common call shape (see :mod:`suv_mj.studies`); the store serves the nominal search.
    band : (low, high)
        The idle-speed band (rpm).
    objective : {"max", "mean"}
        Minimise the worst case (default) or the arithmetic mean of the dB levels over the band.
    seed, popsize, maxiter, tol
        Of the differential evolution (as :func:`suv_mj.studies.optimize.run`).
    confirm : bool
        Confirm the nominal optimum in MuJoCo's time domain.
    nominal : OptimizeResult, optional
        The nominal optimum, if already found.
    space : DesignSpace, optional
        The design variables and their bounds (default the model file's; ``--vars``).
    probe : (body, position, direction), optional
        The objective point when it is not the seat (``ps`` retargeted to it), for the nominal optimum's
        time-domain confirmation (see :func:`suv_mj.studies.optimize.run`).
    reference, columns
        The reference design and frequency columns of the nominal optimum (:func:`suv_mj.studies.optimize.run`).
    guide : bool
        Write the design guide (the nominal optimum's, :attr:`suv_mj.studies.optimize.OptimizeResult.guide`).
    """
    if objective not in ("max", "mean"):
        raise ValueError(f"objective {objective!r}: max or mean")
    ps = ParametricSystem.build(model) if ps is None else ps
    space = DesignSpace.declared(ps, study="study optimize --rpm-band") if space is None else space
    p = len(space.keys)
    sizes.check_designs([("nominal search (at most)", sizes.search_designs(p, popsize, maxiter)),
                         (f"band search over {BAND_POINTS} speeds (at most)", sizes.search_designs(p, popsize, maxiter))],
                        p, option=f"study optimize --rpm-band with {p} --vars", advice="use fewer --vars")
    if nominal is None:
        nominal = optimize.run(model, store=store, workers=workers, scheduler=scheduler, progress=progress, seed=seed,
                               popsize=popsize, maxiter=maxiter, tol=tol, confirm=confirm, ps=ps, space=space,
                               probe=probe, reference=reference, columns=columns, guide=guide)
    keys = space.keys
    rpm = np.linspace(float(band[0]), float(band[1]), BAND_POINTS)
    reduce = np.max if objective == "max" else np.mean

    def fun(X):
        return reduce(linear.seat_level(ps.model, ps.stacked_system(keys, X), rpm=rpm)[0], axis=1)

    with progress_bar(None, f"robust optimize ({objective} over {band[0]:g}-{band[1]:g} rpm)", progress,
                      unit="gen") as bar:
        best = optimize.minimize_box(fun, space.lower * space.present, space.upper * space.present, seed=seed,
                                     popsize=popsize, maxiter=maxiter, tol=tol, callback=lambda: bar.update(1))
    ratios = {"present": np.ones(len(keys)), "nominal": np.asarray(nominal.optimum_ratios),
              "robust": best.x / space.present}
    if nominal.reference is not None:
        ratios[nominal.reference.name] = space.reference_ratios(nominal.reference)
    designs = tuple(ratios)
    kept = float(fun(space.values(ratios["nominal"]))[0]) < best.fun
    if kept:  # the search is global but not exact: never report a robust design worse than one we have
        ratios["robust"] = ratios["nominal"].copy()
    X = space.values(np.vstack([ratios[d] for d in designs]))
    y = linear.seat_level(ps.model, ps.stacked_system(keys, X), rpm=rpm)[0]
    srpm = np.linspace(*SWEEP_RPM[:2], SWEEP_RPM[2])
    ys = linear.seat_level(ps.model, ps.stacked_system(keys, X), rpm=srpm)[0]
    idle = ps.seat_levels(keys, X)
    return RobustResult(nominal, objective, (float(band[0]), float(band[1])), rpm,
                        ratios, dict(zip(designs, y)), srpm, dict(zip(designs, ys)),
                        {d: float(v) for d, v in zip(designs, idle)}, best, kept, model.excitation.rpm,
                        nominal.guide if guide else "")


def band_markdown(model: Model, optimum: optimize.OptimizeResult, band: Sequence[float] = (780.0, 880.0), *,
                  ps: ParametricSystem | None = None) -> str:
    """A Markdown table for the reproduction report: present, our optimum and the reference design over ``band``.

    Parameters
    ----------
    model : Model
        The model ``optimum`` was found on.
    optimum : OptimizeResult
        Our idle-frequency optimum (it carries the reference design, the paper's optimum, as ratios too).
    band : (low, high)
        The idle-speed band (rpm).
    ps : ParametricSystem, optional
        ``model``'s fast path, if already built.
    """
    from ..analyses.sweep import beats_width

    ps = ParametricSystem.build(model) if ps is None else ps
    space = DesignSpace(optimum.keys, optimum.present, optimum.lower, optimum.upper)
    rows = {"present design": np.ones(len(space.keys)), "our optimum": np.asarray(optimum.optimum_ratios)}
    if optimum.reference is not None:
        rows[optimum.reference.label] = np.asarray(optimum.reference_ratios)
    X = space.values(np.vstack(list(rows.values())))
    rpm = np.linspace(float(band[0]), float(band[1]), BAND_POINTS)
    y = linear.seat_level(ps.model, ps.stacked_system(space.keys, X), rpm=rpm)[0]
    srpm = np.linspace(*SWEEP_RPM[:2], SWEEP_RPM[2])
    ys = linear.seat_level(ps.model, ps.stacked_system(space.keys, X), rpm=srpm)[0]
    idle = ps.seat_levels(space.keys, X)
    lo, hi = band
    lines = [f"Seat level (dB re 1 µm/s²) over the idle-speed band {lo:g}-{hi:g} rpm (order {model.excitation.order:g}, "
             f"{fixed(order_frequency(model, lo))}-{fixed(order_frequency(model, hi))} Hz; the gas torque amplitude held "
             "constant); frequency domain, 1 rpm steps.", "",
             f"| design | at {model.excitation.frequency:g} Hz | {lo:g} rpm | {hi:g} rpm | worst (rpm) | mean "
             f"| beats present by ≥ 3 dB ({srpm[0]:g}-{srpm[-1]:g} rpm) |",
             "|---|---:|---:|---:|---:|---:|---|"]
    for k, name in enumerate(rows):
        s = _summary(rpm, y[k], float(idle[k]))
        if k == 0:
            beat = "—"
        else:
            a, b, w = beats_width(srpm, ys[k] - ys[0], model.excitation.rpm)
            total = float(np.count_nonzero(ys[k] - ys[0] <= -3.0) * (srpm[1] - srpm[0]))
            beat = (f"{a:g}-{b:g} rpm around idle" if w > 0 or not np.isnan(a) else "not at idle") + f"; {total:g} rpm in all"
        lines.append(f"| {name} | {fixed(s['idle_db'])} | {fixed(s['low_edge_db'])} | {fixed(s['high_edge_db'])} | "
                     f"{fixed(s['worst_db'])} ({fixed(s['worst_rpm'], 0)}) | {fixed(s['mean_db'])} | {beat} |")
    return "\n".join(lines) + "\n"
