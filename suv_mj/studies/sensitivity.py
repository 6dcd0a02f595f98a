"""Global sensitivity of the seat level to the design variables: the ANOVA ranking and Sobol indices.

The ranking and shares come from the main-effect ANOVA of the full 3^p factorial over the box's levels (the
paper ranks its variables the same way, from its orthogonal-array ANOVA). As a second opinion, Sobol
indices (first order S1 and total ST) are estimated with SALib's Saltelli sampling over the box,
each variable uniform between its bounds in SI units; ST − S1 shows how much a variable acts through
interactions, which a three-level main-effect ANOVA lumps into its residual.

The factorial grows as 3^p and the Sobol' sample as N (p + 2): a size beyond what a study may evaluate is
refused before anything runs (:func:`suv_mj.studies.sizes.check_study`), with what would fit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..model import Model
from ..dynamics.parametric import ParametricSystem
from . import doe, sizes
from .anova import Anova, main_effects
from ._common import SEAT, evaluator, level_name, save_result
from .design import DesignSpace
from .guide import design_guide
from .store import Store
from ..util.numbers import fixed

__all__ = ["SensitivityResult", "SobolIndices", "run", "sobol_indices"]


@dataclass(frozen=True, eq=False)
class SobolIndices:
    """Sobol indices with their 95 % bootstrap half-widths; ``n_evaluations`` = N (p + 2)."""

    names: tuple[str, ...]
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray
    n_evaluations: int

    @property
    def ranking(self) -> tuple[str, ...]:
        return tuple(self.names[i] for i in np.argsort(-self.ST, kind="stable"))


def sobol_indices(
    fun: Callable[[np.ndarray], np.ndarray],
    bounds: Sequence[tuple[float, float]],
    names: Sequence[str] | None = None,
    *,
    n: int = 1024,
    seed: int = 0,
) -> SobolIndices:
    """First-order and total Sobol indices of ``fun`` (vectorised: (m, p) → (m,)) over a box, with SALib.

    Parameters
    ----------
    fun : callable
        (m, p) array of designs → (m,) outputs.
    bounds : sequence of (low, high)
        The box, one pair per input.
    names : sequence of str, optional
        Input names (default x0, x1, ...).
    n : int
        Base sample size N (a power of two); ``fun`` is evaluated N (p + 2) times (no second-order indices).
    seed : int
        Seeds both the scrambled Sobol' sequence and the bootstrap, so the result is reproducible.
    """
    from SALib.analyze import sobol as analyze
    from SALib.sample import sobol as sample

    names = tuple(names or (f"x{i + 1}" for i in range(len(bounds))))
    problem = {"num_vars": len(bounds), "names": list(names), "bounds": [list(map(float, b)) for b in bounds]}
    X = sample.sample(problem, n, calc_second_order=False, seed=seed)
    Y = np.asarray(fun(X), dtype=float)
    # SALib's analyze treats a seed of 0 as "no seed" (its bootstrap would then draw from numpy's global
    # generator): shift it, so every seed, 0 included, gives the same confidence intervals every run.
    res = analyze.analyze(problem, Y, calc_second_order=False, seed=int(seed) + 1, print_to_console=False)
    return SobolIndices(
        names,
        np.asarray(res["S1"]),
        np.asarray(res["S1_conf"]),
        np.asarray(res["ST"]),
        np.asarray(res["ST_conf"]),
        len(X),
    )


@dataclass(frozen=True, eq=False)
class SensitivityResult:
    """``ranking`` (most sensitive first) and ``shares`` (%) from the factorial ANOVA (``anova``); ``sobol`` the
    second opinion; ``level_means`` {key: {lower, present, upper: mean dB}} of the factorial."""

    frequency_hz: float
    keys: tuple[str, ...]
    ranking: tuple[str, ...]
    shares: dict
    residual_percent: float
    level_means: dict
    sobol: SobolIndices
    evaluations: dict
    anova: Anova
    objective: str = SEAT
    box: str = "the design box"
    guide: str = ""

    def rows(self) -> list[dict]:
        s = self.sobol
        return [
            {
                "rank": r + 1,
                "variable": k,
                "anova_share_percent": self.shares[k],
                "sobol_S1": float(s.S1[s.names.index(k)]),
                "sobol_S1_conf": float(s.S1_conf[s.names.index(k)]),
                "sobol_ST": float(s.ST[s.names.index(k)]),
                "sobol_ST_conf": float(s.ST_conf[s.names.index(k)]),
                "sobol_rank": s.ranking.index(k) + 1,
            }
            for r, k in enumerate(self.ranking)
        ]

    def to_dict(self) -> dict:
        s = self.sobol
        return {
            "ranking": list(self.ranking),
            "shares": self.shares,
            "residual_percent": self.residual_percent,
            "frequency_hz": self.frequency_hz,
            "sobol": {
                "ranking": list(s.ranking),
                "n_evaluations": s.n_evaluations,
                **{
                    f: {k: float(v) for k, v in zip(s.names, getattr(s, f))} for f in ("S1", "S1_conf", "ST", "ST_conf")
                },
            },
            "level_means_db": self.level_means,
            "evaluations": self.evaluations,
            **({"guide": self.guide} if self.guide else {}),
        }

    def table(self) -> str:
        lines = [
            f"Sensitivity of the {level_name(self.objective)} at {self.frequency_hz:g} Hz over {self.box}",
            f"{'rank':>4s} {'variable':34s} {'ANOVA %':>8s} {'Sobol S1':>9s} {'Sobol ST':>9s} {'ST rank':>7s}",
        ]
        for r in self.rows():
            lines.append(
                f"{r['rank']:4d} {r['variable']:34s} {fixed(r['anova_share_percent']):>8s} "
                f"{fixed(r['sobol_S1'], 3):>9s} {fixed(r['sobol_ST'], 3):>9s} {r['sobol_rank']:7d}"
            )
        lines.append(
            f"     {'interactions + error (ANOVA)':34s} {fixed(self.residual_percent):>8s}"
            f"   (Sobol: {self.sobol.n_evaluations} evaluations, 95 % intervals in the JSON)"
        )
        return "\n".join(lines)

    def plot(self, ax=None):
        from .figures import sensitivity_figure

        return sensitivity_figure(self, ax)

    def save(self, folder, extra=None):
        """``sensitivity.csv``, ``sensitivity.json``, ``sensitivity.txt``, ``sensitivity.png`` into ``folder``."""
        return save_result(self, folder, "sensitivity", extra)


def run(
    model: Model,
    *,
    store: Store | str | Path | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    sobol_n: int = 1024,
    seed: int = 0,
    ps: ParametricSystem | None = None,
    doe_result: doe.DoeResult | None = None,
    space: DesignSpace | None = None,
    objective: str = SEAT,
) -> SensitivityResult:
    """ANOVA ranking of the full factorial (reused from ``doe_result`` if given) and Sobol indices (SALib).

    Raises
    ------
    StudyError
        A factorial and Sobol' sample beyond :data:`~suv_mj.studies.sizes.MAX_DESIGNS` (before any evaluation).
    """
    ps = ParametricSystem.build(model) if ps is None else ps
    space = DesignSpace.declared(ps, study="study sensitivity") if space is None else space  # or --vars
    sizes.check_study("sensitivity", len(space.keys), sobol_n=sobol_n)
    with evaluator(
        model, store=store, workers=workers, scheduler=scheduler, progress=progress, study="sensitivity", ps=ps,
        keys=space.keys,
    ) as ev:
        if doe_result is None:
            _, _, _, full, y_full = doe.factorial_levels(ev, space, l27=False,
                                                         desc=f"sensitivity: 3^{len(space.keys)} factorial")
            a = main_effects(full, y_full, space.keys)
            del full, y_full
        else:
            a = doe_result.factorial_anova
        bounds = list(zip(space.lower * space.present, space.upper * space.present))
        sob = sobol_indices(lambda X: ev.levels(X, desc="sensitivity: Sobol"), bounds, space.keys, n=sobol_n, seed=seed)
        stats = ev.stats.to_dict()
    means = {k: dict(zip(("lower", "present", "upper"), a.level_means[j].tolist())) for j, k in enumerate(a.factors)}
    return SensitivityResult(
        model.excitation.frequency, space.keys, a.ranking, a.shares, a.residual_percent, means, sob, stats, a,
        objective, space.label, design_guide(anova=a, sobol=sob, objective=objective, box=space.label),
    )
