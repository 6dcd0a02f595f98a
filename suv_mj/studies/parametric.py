"""One-at-a-time parametric study (the paper's Fig. 19): each design variable swept, the others at present.

Each of the eight variables is swept over the normalised values 0.5–1.5 of present (Fig. 19's span) and over
its bounds (the model file's; the paper's Table 4: 80–120 % for masses, 50–200 % for stiffnesses, erratum 4), ``points`` values each.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model import Model
from ..dynamics.parametric import ParametricSystem
from . import sizes
from ._common import SEAT, evaluator, level_key, level_name, save_result
from .design import PARAMETRIC_RANGE, DesignSpace
from .store import Store
from ..util.numbers import fixed

__all__ = ["ParametricResult", "run"]


@dataclass(frozen=True, eq=False)
class ParametricResult:
    """Seat level (dB) along each sweep.

    Attributes
    ----------
    keys : the eight variables; ``present`` (p,) SI
    span_ratios : (n,) ratios 0.5–1.5; ``span_db`` (p, n) levels along them
    bound_ratios : (p, n) ratios from each variable's lower to upper bound; ``bound_db`` (p, n)
    baseline_db : level of the present design
    objective : "seat", or the label of the ``--point`` whose level every number here is
    """

    frequency_hz: float
    keys: tuple[str, ...]
    present: np.ndarray
    baseline_db: float
    span_ratios: np.ndarray
    span_db: np.ndarray
    bound_ratios: np.ndarray
    bound_db: np.ndarray
    evaluations: dict
    objective: str = SEAT

    def rows(self) -> list[dict]:
        rows, key = [], level_key(self.objective)
        for j, k in enumerate(self.keys):
            for sweep, R, Y in (
                ("span", np.broadcast_to(self.span_ratios, self.span_db.shape), self.span_db),
                ("table4_bounds", self.bound_ratios, self.bound_db),
            ):
                rows += [
                    {
                        "variable": k,
                        "sweep": sweep,
                        "ratio": float(r),
                        "value_si": float(r * self.present[j]),
                        key: float(y),
                        "delta_db": float(y - self.baseline_db),
                    }
                    for r, y in zip(R[j], Y[j])
                ]
        return rows

    def summary(self) -> list[dict]:
        """Per variable: the level at the ends of each sweep and where it is lowest."""
        out = []
        for j, k in enumerate(self.keys):
            s, b = self.span_db[j], self.bound_db[j]
            out.append(
                {
                    "variable": k,
                    "db_at_0.5": float(s[0]),
                    "db_at_1.5": float(s[-1]),
                    "lower_bound_ratio": float(self.bound_ratios[j, 0]),
                    "upper_bound_ratio": float(self.bound_ratios[j, -1]),
                    "db_at_lower_bound": float(b[0]),
                    "db_at_upper_bound": float(b[-1]),
                    "best_ratio_in_bounds": float(self.bound_ratios[j, np.argmin(b)]),
                    "best_db_in_bounds": float(b.min()),
                    "range_in_bounds_db": float(b.max() - b.min()),
                }
            )
        return out

    def to_dict(self) -> dict:
        return {
            "frequency_hz": self.frequency_hz,
            "baseline_db": self.baseline_db,
            "summary": self.summary(),
            "sweeps": self.rows(),
            "evaluations": self.evaluations,
        }

    def table(self) -> str:
        lines = [
            f"One-at-a-time study of the {level_name(self.objective)} at {self.frequency_hz:g} Hz (Fig. 19): "
            f"present {fixed(self.baseline_db)} dB",
            f"{'variable':34s} {'@0.5':>7s} {'@1.5':>7s} {'@lower':>7s} {'@upper':>7s} {'best ratio':>10s} "
            f"{'best dB':>8s} {'range dB':>8s}",
        ]
        for r in sorted(self.summary(), key=lambda r: -r["range_in_bounds_db"]):
            lines.append(
                f"{r['variable']:34s} {fixed(r['db_at_0.5']):>7s} {fixed(r['db_at_1.5']):>7s} "
                f"{fixed(r['db_at_lower_bound']):>7s} {fixed(r['db_at_upper_bound']):>7s} "
                f"{fixed(r['best_ratio_in_bounds']):>10s} {fixed(r['best_db_in_bounds']):>8s} "
                f"{fixed(r['range_in_bounds_db']):>8s}"
            )
        return "\n".join(lines)

    def plot(self, ax=None):
        from .figures import parametric_figure

        return parametric_figure(self, ax)

    def save(self, folder, extra=None):
        """``parametric.csv``, ``parametric.json``, ``parametric.txt``, ``parametric.png`` into ``folder``."""
        return save_result(self, folder, "parametric", extra)


def run(
    model: Model,
    *,
    store: Store | str | Path | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    points: int = 41,
    ps: ParametricSystem | None = None,
    space: DesignSpace | None = None,
    objective: str = SEAT,
    quantity=None,
    time_domain: bool = False,
    threads: int = 2,
) -> ParametricResult:
    """Sweep each variable over 0.5–1.5 and over its bounds with ``points`` values, others at present.

    ``quantity`` (:class:`~suv_mj.studies.objectives.Objective`): an order's level or the weighted r.m.s. instead of
    the seat level; ``time_domain``: every design in MuJoCo's time domain (batched rollouts on ``threads`` threads,
    :mod:`~suv_mj.studies.time_kernel`) instead of the frequency domain.

    Raises
    ------
    StudyError
        Sweeps of more designs than :data:`~suv_mj.studies.sizes.MAX_DESIGNS` (before any evaluation).
    """
    if points < 2:
        raise ValueError("points: at least 2")
    ps = ParametricSystem.build(model) if ps is None else ps
    space = DesignSpace.declared(ps, study="study parametric") if space is None else space  # or --vars
    p = len(space.keys)
    sizes.check_study("parametric", p, points=points)
    span = np.linspace(*PARAMETRIC_RANGE, points)
    bounds = np.stack([np.linspace(lo, hi, points) for lo, hi in zip(space.lower, space.upper)])
    blocks = []
    for R in (np.broadcast_to(span, (p, points)), bounds):
        for j in range(p):
            ratios = np.ones((points, p))
            ratios[:, j] = R[j]
            blocks.append(ratios)
    X = space.values(np.vstack([np.ones((1, p))] + blocks))
    kernel = None
    if time_domain:
        from .time_kernel import time_kernel

        kernel = time_kernel(model, ps, space.keys, quantity=quantity, threads=threads)
    if quantity is not None:
        objective = quantity.label
    with evaluator(
        model, store=store, workers=workers, scheduler=scheduler, progress=progress, study="parametric", ps=ps,
        keys=space.keys, quantity=quantity, kernel=kernel,
    ) as ev:
        y = ev.levels(X)
        stats = ev.stats.to_dict()
    curves = y[1:].reshape(2, p, points)
    return ParametricResult(
        model.excitation.frequency, space.keys, space.present, float(y[0]), span, curves[0], bounds, curves[1], stats,
        objective,
    )
