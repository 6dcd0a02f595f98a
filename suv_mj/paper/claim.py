"""The paper's design claim (−9 dB at the seat for Table 4's optimum) measured two ways: at the seat, over the cabin floor.

A seat point near a nodal line of the floor's 27.7 Hz shape could show any level change; so the change
is also measured as the RMS vertical acceleration over a grid on the middle (cabin) floor, and the seat
change is checked for stability under 5 cm seat moves. Everything here works on a
:class:`~suv_mj.dynamics.linear.LinearSystem` (from ``linear.linearize`` or the fast ``assembly.assemble``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..analyses import cabin
from ..analyses.cabin import GRID, CabinFloor
from ..model import Model

__all__ = ["CABIN_BODY", "CLAIM_DB", "CLAIM_ORIGIN", "FLOOR_BOUND_DB", "FLOOR_ORIGIN", "SEAT_SLACK_DB", "CabinFloor", "Claim", "cabin_floor", "cabin_floor_change", "cabin_grid", "claim", "SEAT_MOVE"]

#: The paper's headline: its optimum lowers the driver-seat level by 9 dB (sec.5).
CLAIM_DB = -9.0
#: How far from :data:`CLAIM_DB` a seat change still meets the claim (dB; this project's acceptance, issue 12).
SEAT_SLACK_DB = 1.0
#: The one cabin-floor target: the RMS change over the cabin floor at most this (dB). Not the paper's: the paper
#: gives the seat's −9 dB only; this project asks the claim to hold over the floor the seat stands on within 2 dB,
#: so that a seat near a nodal line cannot fake it (issue 12's acceptance).
FLOOR_BOUND_DB = -7.0
#: Where each number of the claim comes from, in words (the report and the calibration notes print them).
CLAIM_ORIGIN = "the paper's sec. 5: its optimum lowers the driver-seat level by 9 dB"
FLOOR_ORIGIN = ("this project's acceptance bound (issue 12), not the paper's: the paper gives the seat's change only, "
                "and the bound asks the claim to hold over the cabin floor within 2 dB, so that a seat near a nodal "
                "line cannot fake it")
#: How far the seat may move (m) without the claimed change moving by more than 1 dB (issue 12).
SEAT_MOVE = 0.05
#: The claim's floor: the cabin (middle) floor, the segment the driver seat stands on (decision ``seat_segment``).
CABIN_BODY = "middle_floor"


def cabin_grid(model: Model, shape: tuple[int, int] = GRID) -> np.ndarray:
    """(n, 3) points on the cabin floor: a ``shape`` grid over the middle floor's measurement-point rectangle
    (:func:`suv_mj.analyses.cabin.cabin_grid`), shrunk by a tenth of each span so that no point sits on the joint
    line; height: their mean."""
    return cabin.cabin_grid(model, CABIN_BODY, shape)


def cabin_floor(model: Model, sys=None) -> CabinFloor:
    """The cabin-floor level of ``model`` at the idle frequency (fast assembly unless ``sys`` is given)."""
    return cabin.cabin_floor(model, sys, CABIN_BODY)


def cabin_floor_change(base: Model, overrides, *, base_db: float | None = None) -> dict:
    """``{"cabin_floor_db": variant level, "cabin_floor_delta_db": variant − base}`` (dB) over the middle floor
    (:func:`suv_mj.analyses.cabin.cabin_floor_change`)."""
    return cabin.cabin_floor_change(base, overrides, base_db=base_db, body=CABIN_BODY)


@dataclass(frozen=True)
class Claim:
    """Level changes (dB) from the present design to a variant (default: the paper's optimum).

    ``seat_delta_db`` at the seat point; ``floor_delta_db`` of the cabin-floor RMS; ``seat_spread_db`` the
    largest departure of the seat change when the seat moves by ``SEAT_MOVE`` in x, y or diagonally;
    ``seat_db``/``floor_db`` the present levels.
    """

    seat_db: float
    seat_delta_db: float
    floor_db: float
    floor_delta_db: float
    seat_spread_db: float

    def to_dict(self) -> dict:
        return {k: float(v) for k, v in self.__dict__.items()}


def claim(model: Model, sys=None, ratios: Mapping[str, float] | None = None) -> Claim:
    """Seat and cabin-floor level changes when ``ratios`` (default Table 4's, erratum 3) are applied.

    Parameters
    ----------
    model : Model
        The present design.
    sys : LinearSystem, optional
        Its linear system (default: :func:`suv_mj.dynamics.assembly.assemble`).
    ratios : mapping, optional
        ``{key: variant / present}`` over masses and stiffnesses; default :data:`suv_mj.paper.tables.TABLE4_RATIOS`.
    """
    from . import tables as paper
    from ..dynamics.assembly import assemble
    from ..dynamics.parametric import ParametricSystem
    from ..dynamics.spectrum import db_ratio

    sys = assemble(model) if sys is None else sys
    ps = ParametricSystem.build(model, sys)
    ratios = paper.TABLE4_RATIOS if ratios is None else ratios
    q0 = cabin.response(model, sys.M, sys.K, sys.C, sys.B)
    M, K, C = ps.matrices(ps.ratios_to_values(ratios))
    q1 = cabin.response(model, M, K, C, sys.B)
    seat = np.asarray(model.seat.point, dtype=float)
    moves = [np.zeros(3)] + [SEAT_MOVE * np.array([np.cos(t), np.sin(t), 0.0])
                             for t in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    rows = cabin.z_rows(model, model.seat.body, np.array([seat + d for d in moves]))
    floor = cabin.z_rows(model, CABIN_BODY, cabin_grid(model))
    ref = model.seat.level_reference
    w2 = (2 * np.pi * model.excitation.frequency) ** 2
    s0, s1 = np.abs(w2 * rows @ q0), np.abs(w2 * rows @ q1)
    d = db_ratio(s1, s0)
    return Claim(cabin.level_of(s0[:1], ref), float(d[0]), cabin.level_of(w2 * floor @ q0, ref),
                 cabin.level_of(w2 * floor @ q1, ref) - cabin.level_of(w2 * floor @ q0, ref), float(np.max(np.abs(d - d[0]))))
