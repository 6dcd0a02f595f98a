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

from ..model.excitation import gas_torque_amplitude
from ..model import Model

__all__ = ["CLAIM_DB", "CabinFloor", "Claim", "cabin_floor", "cabin_floor_change", "cabin_grid", "claim", "SEAT_MOVE"]

#: The paper's headline: its optimum lowers the driver-seat level by 9 dB (sec.5).
CLAIM_DB = -9.0
#: How far the seat may move (m) without the claimed change moving by more than 1 dB (issue 12).
SEAT_MOVE = 0.05
_GRID = (7, 5)


def cabin_grid(model: Model, shape: tuple[int, int] = _GRID) -> np.ndarray:
    """(n, 3) points on the cabin floor: a ``shape`` grid over the middle floor's measurement-point rectangle.

    The rectangle is the cabin floor's corners of the model file (``middle_floor.measurement_points``),
    shrunk by a tenth of each span so that no point sits on the joint line; height: their mean.
    """
    pts = np.asarray(model.bodies["middle_floor"].measurement_points, dtype=float)
    lo, hi = pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)
    pad = 0.1 * (hi - lo)
    xs = np.linspace(lo[0] + pad[0], hi[0] - pad[0], shape[0])
    ys = np.linspace(lo[1] + pad[1], hi[1] - pad[1], shape[1])
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, pts[:, 2].mean())])


def _z_rows(model: Model, body: str, points: np.ndarray) -> np.ndarray:
    """Vertical rows of the point Jacobians of ``points`` (n, 3) on ``body``: the Jacobian is affine in the point,
    so four evaluations give them all (the residuals of a calibration evaluate it at 44 points)."""
    from ..dynamics.assembly import point_jacobian

    points = np.asarray(points, dtype=float)
    origin = points.mean(axis=0)
    z0 = point_jacobian(model, body, origin)[2]
    slope = np.array([point_jacobian(model, body, origin + e)[2] - z0 for e in np.eye(3)])
    return z0 + (points - origin) @ slope


def _response(model: Model, M: np.ndarray, K: np.ndarray, C: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Complex coordinate amplitudes under the gas torque at the idle frequency (Z(ω)⁻¹ B M_t,
    :func:`suv_mj.dynamics.linear.dynamic_stiffness`)."""
    from ..dynamics.linear import dynamic_stiffness

    Z = dynamic_stiffness(M, K, C, model.excitation.frequency)
    return np.linalg.solve(Z, B * gas_torque_amplitude(model.excitation))


def _level(a: np.ndarray, ref: float) -> float:
    """The level (dB re ``ref``, rms over points and time) of peak amplitudes ``a``: the
    :func:`~suv_mj.dynamics.spectrum.level_db` of their quadratic mean."""
    from ..dynamics.spectrum import level_db

    return level_db(np.sqrt(np.mean(np.abs(a) ** 2)), ref)


@dataclass(frozen=True)
class CabinFloor:
    """RMS vertical acceleration level over the cabin-floor grid (dB re the seat's reference) and its points (m)."""

    level_db: float
    points: tuple[tuple[float, float, float], ...]

    def to_json(self) -> dict:
        return {"cabin_floor_db": self.level_db, "cabin_floor_points": len(self.points)}


def cabin_floor(model: Model, sys=None) -> CabinFloor:
    """The cabin-floor level of ``model`` at the idle frequency (fast assembly unless ``sys`` is given)."""
    from ..dynamics.assembly import assemble

    sys = assemble(model) if sys is None else sys
    pts = cabin_grid(model)
    q = _response(model, sys.M, sys.K, sys.C, sys.B)
    w = 2 * np.pi * model.excitation.frequency
    a = -(w**2) * _z_rows(model, "middle_floor", pts) @ q
    return CabinFloor(_level(a, model.seat.level_reference), tuple(map(tuple, pts.tolist())))


def cabin_floor_change(base: Model, overrides, *, base_db: float | None = None) -> dict:
    """``{"cabin_floor_db": variant level, "cabin_floor_delta_db": variant − base}`` (dB) for ``whatif --json``.

    Parameters
    ----------
    base : Model
        The present design.
    overrides : iterable of Override
        The variant's ``--set``/``--scale`` changes (geometry included: each model is assembled anew).
    base_db : float, optional
        ``base``'s cabin-floor level (dB) if already known (a batch of cases against one present design).
    """
    variant = base.with_overrides(list(overrides))
    b = cabin_floor(base).level_db if base_db is None else base_db
    v = cabin_floor(variant).level_db
    return {"cabin_floor_db": v, "cabin_floor_delta_db": v - b}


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

    def to_json(self) -> dict:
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
    q0 = _response(model, sys.M, sys.K, sys.C, sys.B)
    M, K, C = ps.matrices(ps.ratios_to_values(ratios))
    q1 = _response(model, M, K, C, sys.B)
    seat = np.asarray(model.seat.point, dtype=float)
    moves = [np.zeros(3)] + [SEAT_MOVE * np.array([np.cos(t), np.sin(t), 0.0])
                             for t in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    rows = _z_rows(model, model.seat.body, np.array([seat + d for d in moves]))
    floor = _z_rows(model, "middle_floor", cabin_grid(model))
    ref = model.seat.level_reference
    w2 = (2 * np.pi * model.excitation.frequency) ** 2
    s0, s1 = np.abs(w2 * rows @ q0), np.abs(w2 * rows @ q1)
    d = db_ratio(s1, s0)
    return Claim(_level(s0[:1], ref), float(d[0]), _level(w2 * floor @ q0, ref),
                 _level(w2 * floor @ q1, ref) - _level(w2 * floor @ q0, ref), float(np.max(np.abs(d - d[0]))))
