"""The trade-off between the modal tables and the paper's design claim: a Pareto front over the claim's weight.

Each point of the front is the calibration refitted with the claim (−9 dB at the seat for Table 4's
optimum, cabin floor ≤ −7 dB) at one weight, warm-started from the previous weight's geometry; for each
it records the worst Table 3 / Table 5 error, the claim's two measures and the optimal design's radiator
and intercooler bounce frequencies, which carry the conflict.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .calibrate import Calibration, _target_residuals, apply, calibrate, frequencies, optimal_design
from .model import Model

__all__ = ["ParetoFront", "ParetoPoint", "pareto", "point"]

#: The claim weights swept by default: 0 is the modal-only calibration.
WEIGHTS = (0.0, 0.03, 0.1, 0.3, 1.0, 3.0)


@dataclass(frozen=True)
class ParetoPoint:
    """One calibration of the sweep: errors (fractions), claim measures (dB), optimum frequencies (Hz)."""

    weight: float
    table3_max: float
    table5_max: float
    table5_radiator_bounce: float
    table5_intercooler_bounce: float
    seat_delta_db: float
    floor_delta_db: float
    seat_spread_db: float
    radiator_bounce_opt_hz: float
    intercooler_bounce_opt_hz: float
    x: tuple[float, ...]

    @property
    def claim_distance_db(self) -> float:
        """|seat change − (−9 dB)|."""
        return abs(self.seat_delta_db + 9.0)


def point(model: Model, calib: Calibration, x: Sequence[float], weight: float) -> ParetoPoint:
    """Evaluate the geometry ``x`` (``calib.fitted`` order): the row of the front it gives."""
    from .claim import claim

    m = apply(model, calib.fitted, x)
    r3, r5 = (np.expm1(r) for r in _target_residuals(m))
    t3, t5 = calib.targeted()
    opt = frequencies(optimal_design(m))
    c = claim(m)
    from . import paper

    k5 = list(paper.TABLE5_OPTIMAL)
    return ParetoPoint(float(weight), float(np.max(np.abs(r3[t3]))), float(np.max(np.abs(r5[t5]))),
                       float(r5[k5.index("radiator.bounce")]), float(r5[k5.index("intercooler.bounce")]),
                       c.seat_delta_db, c.floor_delta_db, c.seat_spread_db, opt["radiator.bounce"],
                       opt["intercooler.bounce"], tuple(float(v) for v in x))


@dataclass(frozen=True)
class ParetoFront:
    """The sweep's points, weight ascending."""

    points: tuple[ParetoPoint, ...]

    def to_json(self) -> dict:
        return {"points": [{**p.__dict__, "x": list(p.x)} for p in self.points]}

    def save(self, path: str | Path) -> Path:
        from .io import atomic_write_text

        return atomic_write_text(Path(path), json.dumps(self.to_json(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "ParetoFront":
        doc = json.loads(Path(path).read_text())
        return cls(tuple(ParetoPoint(**{**p, "x": tuple(p["x"])}) for p in doc["points"]))

    def table(self) -> str:
        """Markdown table of the front (generated; CALIBRATION.md and the report embed it)."""
        lines = ["| claim weight | worst Table 3 error | worst Table 5 error | Table 5 radiator bounce "
                 "| Table 5 intercooler bounce | seat Δ (dB) | cabin floor Δ (dB) | seat Δ spread, 5 cm (dB) "
                 "| optimum radiator / intercooler bounce (Hz) |", "|---|---|---|---|---|---|---|---|---|"]
        for p in self.points:
            lines.append(f"| {p.weight:g} | {100 * p.table3_max:.2f} % | {100 * p.table5_max:.2f} % "
                         f"| {100 * p.table5_radiator_bounce:+.1f} % | {100 * p.table5_intercooler_bounce:+.1f} % "
                         f"| {p.seat_delta_db:+.2f} | {p.floor_delta_db:+.2f} | {p.seat_spread_db:.2f} "
                         f"| {p.radiator_bounce_opt_hz:.1f} / {p.intercooler_bounce_opt_hz:.1f} |")
        return "\n".join(lines) + "\n"

    def plot(self):
        """Figure: modal evidence (worst Table 5 error) against the claim's distance from −9 dB."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        d = [p.claim_distance_db for p in self.points]
        ax.plot(d, [100 * p.table5_max for p in self.points], "o-", label="worst Table 5 error")
        ax.plot(d, [100 * p.table3_max for p in self.points], "s--", label="worst Table 3 error")
        for p, x in zip(self.points, d):
            ax.annotate(f"w={p.weight:g}", (x, 100 * p.table5_max), textcoords="offset points", xytext=(4, 4),
                        fontsize=7)
        ax.axhline(3, color="grey", lw=0.6, ls=":")
        ax.axhline(2, color="grey", lw=0.6, ls=":")
        ax.set_xlabel("distance of the seat change from the paper's -9 dB (dB)")
        ax.set_ylabel("frequency error (%)")
        ax.set_title("Modal tables vs the design claim (fitted modes)")
        ax.legend()
        fig.tight_layout()
        return fig


def pareto(model: Model, calib: Calibration, weights: Sequence[float] = WEIGHTS, *, max_nfev: int = 60,
           progress: Callable[[str], None] | None = None) -> ParetoFront:
    """Refit at each claim weight (one start each, warm-started from the previous weight's optimum).

    Parameters
    ----------
    model : Model
        The model whose unpublished quantities are fitted.
    calib : Calibration
        The calibration; its ``claim_weight`` is replaced by each weight in turn.
    weights : sequence of float
        Claim weights, ascending (0: Tables 3 and 5 only).
    max_nfev : int
        Residual evaluations per fit.
    progress : callable, optional
        Called with one line per finished weight.
    """
    pts = []
    x0 = calib.prior()
    for w in sorted(weights):
        c = replace(calib, claim_weight=float(w))
        res = calibrate(model, c, starts=1, max_nfev=max_nfev, x0=x0)
        x0 = res.x
        pts.append(point(model, c, res.x, w))
        if progress:
            p = pts[-1]
            progress(f"weight {w:g}: seat {p.seat_delta_db:+.2f} dB, floor {p.floor_delta_db:+.2f} dB, "
                     f"Table 5 worst {100 * p.table5_max:.1f} %")
    if not all(math.isfinite(p.seat_delta_db) for p in pts):  # pragma: no cover - a degenerate geometry
        raise ValueError("a point of the front is not finite")
    return ParetoFront(tuple(pts))
