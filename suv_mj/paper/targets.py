"""The paper's calibration targets: Table 3's simulation column, Table 5 with Table 4's ratios (erratum 3), and the
design claim (−9 dB at the seat for Table 4's optimum, the cabin floor below its bound, stable under seat moves).

The calibration engine (:mod:`suv_mj.calibration`) knows none of them; the ``calibrate`` command, the Pareto front
and the reproduction report hand these to it.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from ..calibration.spec import Calibration
from ..calibration.targets import ExtraTarget, FrequencyTable, Targets
from ..model import Model, Override
from ..util.numbers import fixed, shortest, signed
from . import tables as paper

__all__ = ["OUR_OPTIMUM", "PREDICTIONS", "claim_residuals", "optimal_design", "paper_targets"]

#: What the uncertainty sampler predicts over the admitted geometries: key → (row label, unit).
PREDICTIONS = MappingProxyType({
    "seat_level_db": ("seat level at 27.7 Hz", "dB"),
    "paper_optimum_delta_db": ("paper optimum (Table 4 ratios), level change", "dB"),
    "paper_optimum_floor_delta_db": ("paper optimum, cabin-floor RMS change", "dB"),
    "our_optimum_delta_db": ("our optimum (design held fixed), level change", "dB"),
})
#: The model file's named design the sampler also predicts, where the file declares it (``[designs.our-optimum]``).
OUR_OPTIMUM = "our-optimum"


def optimal_design(model: Model) -> Model:
    """Table 4's optimum applied to the present design as ratios (erratum 3)."""
    return model.with_overrides([Override("scale", k, r) for k, r in paper.TABLE4_RATIOS.items()])


def claim_residuals(model: Model, calib: Calibration, sys=None) -> np.ndarray:
    """The design claim as residuals (in units of ``calib.claim_tolerance_db``), before the claim's weight.

    Seat change minus −9 dB; cabin-floor change above ``floor_claim_db`` (one-sided); seat change moving
    by more than 1 dB under 5 cm seat moves (one-sided).
    """
    from .claim import CLAIM_DB, claim

    c = claim(model, sys)
    tol = calib.claim_tolerance_db
    return np.array([(c.seat_delta_db - CLAIM_DB) / tol, max(0.0, c.floor_delta_db - calib.floor_claim_db) / tol,
                     max(0.0, c.seat_spread_db - 1.0) / tol])


def _describe(calib: Calibration):
    from .claim import CLAIM_DB, CLAIM_ORIGIN, FLOOR_BOUND_DB, FLOOR_ORIGIN, SEAT_SLACK_DB

    def describe(k: dict) -> str:
        floor = k["floor_delta_db"]
        verdict = "meets it" if floor <= FLOOR_BOUND_DB else "MISSED"
        if calib.claim_weight == 0:
            return (f"Design claim, not a target of this fit (claim weight 0): Table 4's optimum applied as ratios "
                    f"changes the seat level by {signed(k['seat_delta_db'])} dB (the paper: {shortest(CLAIM_DB)} dB) "
                    f"and the cabin-floor RMS by {signed(floor)} dB (the cabin-floor target: <= "
                    f"{shortest(FLOOR_BOUND_DB)} dB); present seat level {fixed(k['seat_db'])} dB.")
        return (f"Design claim, a fitted target (claim weight {shortest(calib.claim_weight)}; Table 4's optimum "
                f"applied as ratios): the seat change {shortest(CLAIM_DB)} ± {shortest(SEAT_SLACK_DB)} dB "
                f"({CLAIM_ORIGIN}) and the one cabin-floor target, RMS change <= {shortest(FLOOR_BOUND_DB)} dB "
                f"({FLOOR_ORIGIN}; the fit aims at floor_claim_db = {shortest(calib.floor_claim_db)} dB, since its "
                f"one-sided penalty stops short of its aim). Fitted: seat change {signed(k['seat_delta_db'])} dB, "
                f"cabin-floor RMS change {signed(floor)} dB ({verdict}), seat change moves by at most "
                f"{fixed(k['seat_spread_db'])} dB for 5 cm seat moves; present seat level {fixed(k['seat_db'])} dB.")

    return describe


def _predict(model: Model, sys) -> dict[str, float]:
    from .claim import claim

    c = claim(model, sys)
    out = {"seat_level_db": c.seat_db, "paper_optimum_delta_db": c.seat_delta_db,
           "paper_optimum_floor_delta_db": c.floor_delta_db}
    if OUR_OPTIMUM in model.designs:  # not a target: how far the calibration's spread moves our optimum's gain
        out["our_optimum_delta_db"] = claim(model, sys, ratios=model.designs[OUR_OPTIMUM].ratios).seat_delta_db
    return out


def paper_targets(calib: Calibration) -> Targets:
    """The paper's targets with the tolerances, exclusions and claim settings of the calibration file ``calib``."""
    from .claim import claim

    table3 = FrequencyTable("table3", "Table 3", MappingProxyType({k: v[0] for k, v in paper.TABLE3.items()}),
                            calib.table3_tolerance, tuple(calib.exclude))
    table5 = FrequencyTable("table5", "Table 5", MappingProxyType(dict(paper.TABLE5_OPTIMAL)), calib.table5_tolerance,
                            tuple(calib.exclude) + tuple(calib.exclude_table5),
                            MappingProxyType(dict(paper.TABLE4_RATIOS)))
    extra = ExtraTarget("claim", calib.claim_weight, lambda m, s: claim_residuals(m, calib, s),
                        lambda m, s: claim(m, s).to_dict(), _describe(calib),
                        (calib.claim_tolerance_db, calib.floor_claim_db))
    return Targets((table3, table5), extra, _predict, PREDICTIONS)
