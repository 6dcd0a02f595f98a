"""Three-level design of experiments with ANOVA (the paper's sec. 5 and Fig. 20).

The design variables at their lower / present / upper values (the paper's: Table 4's 80/100/120 % for masses,
50/100/200 % for stiffnesses) on the standard L27 orthogonal array (the paper's "L117(3^8)" is not a standard array, erratum 6)
and, since an evaluation costs microseconds, on the full 3^8 = 6561-run factorial as the reference. The
ANOVA share of each variable is its main-effect sum of squares over the total (:mod:`.anova`).

The L27 array takes at most eight variables as this package assigns its columns (:mod:`.arrays`); more
``--vars`` are refused before anything is evaluated (:func:`suv_mj.studies.sizes.check_study`), and so is a
factorial beyond the designs a study may evaluate.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model import Model
from ..dynamics.parametric import ParametricSystem
from . import arrays, sizes
from ._common import SEAT, evaluator, level_key, level_name, save_result
from .anova import Anova, main_effects
from .design import DesignSpace
from .guide import design_guide
from .store import Store
from ..util.numbers import fixed

__all__ = ["DoeResult", "factorial_anova", "factorial_levels", "run"]


@dataclass(frozen=True, eq=False)
class DoeResult:
    """Both designs, their seat levels (dB) and their ANOVA.

    Attributes
    ----------
    keys : the design variables; ``lower``, ``upper`` (p,) their bounds as ratios to present
    l27_codes : (27, p) level codes 0/1/2 (lower/present/upper); ``l27_db`` (27,) levels
    factorial_codes : (6561, p); ``factorial_db`` (6561,)
    l27_anova, factorial_anova : :class:`~suv_mj.studies.anova.Anova`
    objective : "seat", or the label of the ``--point`` whose level every number here is
    """

    frequency_hz: float
    keys: tuple[str, ...]
    present: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    baseline_db: float
    l27_codes: np.ndarray
    l27_db: np.ndarray
    factorial_codes: np.ndarray
    factorial_db: np.ndarray
    l27_anova: Anova
    factorial_anova: Anova
    evaluations: dict
    objective: str = SEAT
    box: str = "the design box"
    guide: str = ""

    def ratios(self, codes) -> np.ndarray:
        table = np.stack([self.lower, np.ones_like(self.lower), self.upper])
        codes = np.asarray(codes, dtype=int)
        return table[codes, np.arange(codes.shape[-1])]

    @property
    def best_factorial(self) -> tuple[np.ndarray, float]:
        """(ratios, dB) of the lowest factorial run."""
        i = int(np.argmin(self.factorial_db))
        return self.ratios(self.factorial_codes[i]), float(self.factorial_db[i])

    def rows(self) -> list[dict]:
        """The L27 runs: codes, ratios and levels."""
        return self._runs(self.l27_codes, self.l27_db)

    def factorial_rows(self) -> list[dict]:
        """The factorial runs: ratios and levels."""
        return self._runs(self.factorial_codes, self.factorial_db)

    def _runs(self, codes, y) -> list[dict]:
        R, key = np.asarray(self.ratios(codes), float), level_key(self.objective)
        # rows as Python floats at once (tolist), not one numpy scalar a cell: the same values
        return [{"run": i + 1, **dict(zip(self.keys, r, strict=True)), key: float(y[i])}
                for i, r in enumerate(R.tolist())]

    def anova_rows(self) -> list[dict]:
        rows = []
        for name, a in (("L27", self.l27_anova), ("full_factorial", self.factorial_anova)):
            for j, k in enumerate(self.keys):
                rows.append(
                    {
                        "design": name,
                        "variable": k,
                        "share_percent": float(a.share_percent[j]),
                        "ss_db2": float(a.ss[j]),
                        "dof": int(a.dof[j]),
                        **{
                            f"mean_db_{lv}": float(a.level_means[j, i])
                            for i, lv in enumerate(("lower", "present", "upper"))
                        },
                    }
                )
            rows.append(
                {
                    "design": name,
                    "variable": "interactions+error",
                    "share_percent": a.residual_percent,
                    "ss_db2": a.ss_total * a.residual_percent / 100,
                    "dof": int(a.n - 1 - a.dof.sum()),
                    "mean_db_lower": "",
                    "mean_db_present": "",
                    "mean_db_upper": "",
                }
            )
        return rows

    def to_dict(self) -> dict:
        best_r, best_db = self.best_factorial
        return {
            "frequency_hz": self.frequency_hz,
            "baseline_db": self.baseline_db,
            "shares_l27": self.l27_anova.shares,
            "shares_full_factorial": self.factorial_anova.shares,
            "ranking_full_factorial": list(self.factorial_anova.ranking),
            "residual_percent": {
                "L27": self.l27_anova.residual_percent,
                "full_factorial": self.factorial_anova.residual_percent,
            },
            "l27_runs": self.rows(),
            "anova": self.anova_rows(),
            "best_factorial": {level_key(self.objective): best_db, "ratios": dict(zip(self.keys, best_r.tolist()))},
            "evaluations": self.evaluations,
            **({"guide": self.guide} if self.guide else {}),
        }

    def table(self) -> str:
        a, f = self.l27_anova, self.factorial_anova
        lines = [
            f"DOE of the {level_name(self.objective)} at {self.frequency_hz:g} Hz: L27 orthogonal array and full "
            f"3^{len(self.keys)} factorial ({len(self.factorial_db)} runs), levels lower/present/upper of {self.box} "
            "(Fig. 20)",
            f"  present {fixed(self.baseline_db)} dB; L27 runs {fixed(self.l27_db.min())}..{fixed(self.l27_db.max())} dB; "
            f"factorial {fixed(self.factorial_db.min())}..{fixed(self.factorial_db.max())} dB",
            f"{'variable':34s} {'L27 %':>7s} {f'3^{len(self.keys)} %':>7s}   mean dB at lower/present/upper (3^{len(self.keys)})",
        ]
        for k in f.ranking:
            j = self.keys.index(k)
            m = f.level_means[j]
            lines.append(
                f"{k:34s} {a.share_percent[j]:7.2f} {f.share_percent[j]:7.2f}   {fixed(m[0])} / {fixed(m[1])} / {fixed(m[2])}"
            )
        lines.append(f"{'interactions + error':34s} {a.residual_percent:7.2f} {f.residual_percent:7.2f}")
        r, db = self.best_factorial
        lines.append(f"best factorial run: {fixed(db)} dB, at these ratios to present")
        lines += [f"  {k:32s} {x:g}" for k, x in zip(self.keys, r)]
        return "\n".join(lines)

    def plot(self, ax=None):
        from .figures import anova_figure

        return anova_figure(self, ax)

    def save(self, folder, extra=None):
        """``doe.csv`` (L27 runs), ``doe_factorial.csv``, ``doe_anova.csv``, ``doe.json``, ``doe.txt``, ``doe.png``."""
        return save_result(self, folder, "doe", extra)


def factorial_levels(ev, space: DesignSpace, *, l27: bool = True, desc: str | None = None):
    """Levels of the present design, the L27 runs (if ``l27``) and the full 3^p factorial through ``ev``.

    Returns ``(present dB, L27 codes or None, their dB or None, factorial codes, their dB)``.
    """
    p = len(space.keys)
    codes = arrays.l27(p) if l27 else np.zeros((0, p), dtype=int)
    full = arrays.full_factorial(p)
    X = space.values(np.vstack([np.ones((1, p)), space.level_ratios(codes), space.level_ratios(full)]))
    del full  # rebuilt below: the stacked designs are the peak, not three copies of them
    y = ev.levels(X, desc=desc or f"3^{p} factorial")
    del X
    y_l27, y_full = y[1 : 1 + len(codes)], y[1 + len(codes) :]
    return float(y[0]), (codes if l27 else None), (y_l27 if l27 else None), arrays.full_factorial(p), y_full


def run(
    model: Model,
    *,
    store: Store | str | Path | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    ps: ParametricSystem | None = None,
    space: DesignSpace | None = None,
    objective: str = SEAT,
) -> DoeResult:
    """Evaluate the L27 array and the full factorial over the box's three levels; ANOVA of both.

    ``objective``: "seat", or the label of the point ``ps`` is retargeted to (its name in tables and keys).

    Raises
    ------
    StudyError
        More variables than L27 takes, or a factorial beyond :data:`~suv_mj.studies.sizes.MAX_DESIGNS`.
    """
    ps = ParametricSystem.build(model) if ps is None else ps
    space = DesignSpace.declared(ps, study="study doe") if space is None else space  # or --vars
    p = len(space.keys)
    sizes.check_study("doe", p)
    with evaluator(
        model, store=store, workers=workers, scheduler=scheduler, progress=progress, study="doe", ps=ps,
        keys=space.keys,
    ) as ev:
        y0, l27, y_l27, full, y_full = factorial_levels(ev, space, desc=f"doe: L27 + 3^{p}")
        stats = ev.stats.to_dict()
    return DoeResult(
        model.excitation.frequency,
        space.keys,
        space.present,
        space.lower,
        space.upper,
        y0,
        l27,
        y_l27,
        full,
        y_full,
        main_effects(l27, y_l27, space.keys),
        main_effects(full, y_full, space.keys),
        stats,
        objective,
        space.label,
        design_guide(anova=main_effects(full, y_full, space.keys), objective=objective, box=space.label),
    )


def factorial_for_guide(model: Model, space: DesignSpace, **shape) -> tuple[Anova | None, str]:
    """The full factorial's ANOVA for the design guide beside a search, where its 3^p runs fit
    (:func:`~suv_mj.studies.sizes.guide_factorial`), else None and why not (a line of the guide); ``shape`` as
    :func:`factorial_anova`."""
    p = len(space.keys)
    if sizes.guide_factorial(p):
        return factorial_anova(model, space=space, **shape), ""
    return None, (f"not computed beside the search (a 3^{p} factorial is {sizes.factorial_designs(p):,} designs, "
                  f"more than the {sizes.GUIDE_FACTORIAL:,} the guide runs); study sensitivity ranks the variables")


def factorial_anova(model: Model, *, space: DesignSpace | None = None, **shape) -> Anova:
    """Main-effect ANOVA of the full 3^p factorial alone (no L27): what the design guide beside a search draws on.

    ``shape``: the studies' common call shape (``store``, ``workers``, ``scheduler``, ``progress``, ``ps``).
    """
    ps = shape.pop("ps", None) or ParametricSystem.build(model)
    space = DesignSpace.declared(ps, study="the design guide") if space is None else space
    with evaluator(model, study="doe", ps=ps, keys=space.keys, **{"store": None, "workers": 1, "scheduler": None,
                                                                    "progress": True, **shape}) as ev:
        _, _, _, full, y = factorial_levels(ev, space, l27=False, desc=f"design guide: 3^{len(space.keys)} factorial")
    return main_effects(full, y, space.keys)
