"""The design quantities an update re-predicts: the present seat level, a given design's change, our optimum's change.

The paper's optimum is data of the paper, not of this layer: the caller gives its ratios to present (Table 4's,
from :mod:`suv_mj.paper.tables`), and they are applied to whichever model is predicted. Our optimum is a
``study optimize`` of that model (its declared design box, frequency domain, no time-domain confirmation); a model
file without ``[design.variables]`` has no design box, and its optimum is not predicted (None).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

__all__ = ["NULL_DB", "DesignPrediction", "predict"]

#: A seat level below this (dB re 1 µm/s²) is a null of the seat response (the seat point on a node of the
#: response at exactly the idle frequency), which no real seat point or engine speed holds: its number is
#: round-off, so it is printed as a null, not as a level.
NULL_DB = 20.0


@dataclass(frozen=True)
class DesignPrediction:
    """Seat level (dB) of the present design; level change (dB) of the given design and of our optimum (None where
    the model declares no design box)."""

    seat_level_db: float
    paper_optimum_delta_db: float | None
    optimum_db: float | None
    optimum_delta_db: float | None

    @property
    def optimum_is_null(self) -> bool:
        return self.optimum_db is not None and self.optimum_db < NULL_DB

    def to_dict(self) -> dict:
        return {"seat_level_db": self.seat_level_db, "paper_optimum_delta_db": self.paper_optimum_delta_db,
                "optimum_db": self.optimum_db, "optimum_delta_db": self.optimum_delta_db}

    @classmethod
    def from_dict(cls, d: Mapping) -> "DesignPrediction":
        def opt(x):
            return None if x is None else float(x)

        return cls(float(d["seat_level_db"]), opt(d["paper_optimum_delta_db"]), opt(d["optimum_db"]),
                   opt(d["optimum_delta_db"]))


def predict(model, *, paper_ratios: Mapping[str, float] | None = None, progress: bool = False) -> DesignPrediction:
    """The design quantities of ``model`` (fast numpy assembly, parametric path).

    Parameters
    ----------
    model : Model
        The model to predict with.
    paper_ratios : mapping, optional
        ``{key: ratio to present}`` of a design (the paper's optimum, Table 4's ratios); None: not predicted.
    progress : bool
        The optimisation's progress bar on stderr (work over a second).
    """
    from ..dynamics.assembly import assemble
    from ..dynamics.parametric import ParametricSystem
    from ..studies import optimize

    ps = ParametricSystem.build(model, assemble(model))
    base = ps.seat_level()
    paper = None
    if paper_ratios:
        paper = ps.seat_level(ps.ratios_to_values(dict(paper_ratios))) - base
    if not model.design:
        return DesignPrediction(float(base), None if paper is None else float(paper), None, None)
    opt = optimize.run(model, progress=progress, confirm=False, ps=ps)
    return DesignPrediction(float(base), None if paper is None else float(paper), float(opt.optimum_db),
                            float(opt.optimum_db - base))


def estimate_seconds(model) -> float | None:
    """At most how long the re-predictions of an update take on this machine (s): two ``study optimize`` searches
    of the model's design box at their largest budget (:func:`suv_mj.studies.sizes.search_designs`), at the rate
    probed on a few designs now; None without a design box. Differential evolution stops earlier when it
    converges: an upper bound, said before the work."""
    import time

    import numpy as np

    from ..dynamics.assembly import assemble
    from ..dynamics.parametric import ParametricSystem
    from ..studies import sizes

    if not model.design:
        return None
    keys = [d.key for d in model.design]
    ps = ParametricSystem.build(model, assemble(model), keys=keys)
    # a probe of a few designs at a time (a batch of the studies' size would take gigabytes on a large model)
    X = np.array([ps.present[k] for k in keys]) * np.random.default_rng(0).uniform(0.9, 1.1, (4, len(keys)))
    ps.seat_levels(keys, X[:1])
    t0 = time.perf_counter()
    ps.seat_levels(keys, X)
    rate = (time.perf_counter() - t0) / len(X)
    return 2 * rate * sizes.search_designs(len(keys))
