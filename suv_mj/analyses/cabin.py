"""The cabin of any vehicle: the body that carries the seat with the bodies jointed to it, and the cabin-floor level.

The **floor** is the seat's body together with every body of its joint tree (its root and all that hang from it):
on the paper's vehicle the three floor segments, on a vehicle with no joints the seat's body alone. The ODS reports
its largest-moving body as ``floor``, the transfer paths are the connector forces into it, and the recording draws
it see-through and sums the forces into it.

The **cabin-floor level** is the RMS vertical acceleration over a 7 × 5 grid on a body's measurement-point rectangle
(default the seat's body), shrunk by a tenth of each span so that no point sits on a joint line, at the points'
mean height: a measure of the whole floor beside the single seat point, which may sit near a nodal line.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..model.excitation import gas_torque_amplitude

__all__ = ["CabinFloor", "GRID", "cabin_floor", "cabin_floor_change", "cabin_floor_levels", "cabin_grid",
           "finite_or_none", "floor_bodies", "level_of", "response", "z_rows"]

#: Grid points along x and y over the measurement-point rectangle.
GRID = (7, 5)


def floor_bodies(model: Model) -> tuple[str, ...]:
    """The seat's body and every body of its joint tree, in MJCF order."""
    st = model.structure
    root = st.chain(model.seat.body)[0]
    return tuple(b for b in st.bodies if st.chain(b)[0] == root)


def cabin_grid(model: Model, body: str | None = None, shape: tuple[int, int] = GRID) -> np.ndarray:
    """(n, 3) points (m) of a ``shape`` grid over ``body``'s measurement-point rectangle (default the seat's body),
    shrunk by a tenth of each span, at the points' mean height."""
    pts = np.asarray(model.bodies[body or model.seat.body].measurement_points, dtype=float)
    lo, hi = pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)
    pad = 0.1 * (hi - lo)
    xs = np.linspace(lo[0] + pad[0], hi[0] - pad[0], shape[0])
    ys = np.linspace(lo[1] + pad[1], hi[1] - pad[1], shape[1])
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, pts[:, 2].mean())])


def z_rows(model: Model, body: str, points: np.ndarray) -> np.ndarray:
    """(n, n_coordinates) vertical displacement (m) of each of ``points`` (n, 3) on ``body`` per coordinate: the
    vertical rows of the one point Jacobian (:func:`suv_mj.dynamics.kinematics.point_jacobian`). The Jacobian is
    affine in the point, so four evaluations give them all (a calibration's residuals evaluate it at 44 points)."""
    from ..dynamics.kinematics import point_jacobian

    points = np.asarray(points, dtype=float)
    origin = points.mean(axis=0)
    z0 = point_jacobian(model, body, origin)[2]
    slope = np.array([point_jacobian(model, body, origin + e)[2] - z0 for e in np.eye(3)])
    return z0 + (points - origin) @ slope


def response(model: Model, M: np.ndarray, K: np.ndarray, C: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Complex coordinate amplitudes under the drive at the excitation frequency (Z(ω)⁻¹ B M_t,
    :func:`suv_mj.dynamics.linear.dynamic_stiffness`)."""
    from ..dynamics.linear import dynamic_stiffness

    Z = dynamic_stiffness(M, K, C, model.excitation.frequency)
    return np.linalg.solve(Z, B * gas_torque_amplitude(model.excitation))


def level_of(a: np.ndarray, ref: float) -> float:
    """The level (dB re ``ref``, rms over points and time) of peak amplitudes ``a``: the
    :func:`~suv_mj.dynamics.spectrum.level_db` of their quadratic mean."""
    from ..dynamics.spectrum import level_db

    return level_db(np.sqrt(np.mean(np.abs(a) ** 2)), ref)


@dataclass(frozen=True)
class CabinFloor:
    """RMS vertical acceleration level over the cabin-floor grid (dB re the seat's reference) and its points (m)."""

    level_db: float
    points: tuple[tuple[float, float, float], ...]

    def to_dict(self) -> dict:
        return {"cabin_floor_db": self.level_db, "cabin_floor_points": len(self.points)}


def cabin_floor(model: Model, sys=None, body: str | None = None) -> CabinFloor:
    """The cabin-floor level of ``model`` at the excitation frequency over ``body`` (default the seat's), from the
    fast assembly unless ``sys`` is given."""
    from ..dynamics.assembly import assemble

    body = body or model.seat.body
    sys = assemble(model) if sys is None else sys
    pts = cabin_grid(model, body)
    from ..dynamics.orders import main_force
    from ..dynamics.linear import dynamic_stiffness

    # the main order's drive (B·M_t for the paper's, an engine's wrench otherwise): the same numbers as response()
    q = np.linalg.solve(dynamic_stiffness(sys.M, sys.K, sys.C, model.excitation.frequency), main_force(model, sys))
    w = 2 * np.pi * model.excitation.frequency
    a = -(w**2) * z_rows(model, body, pts) @ q
    return CabinFloor(level_of(a, model.seat.level_reference), tuple(map(tuple, pts.tolist())))


def cabin_floor_levels(model: Model, q: np.ndarray, body: str | None = None) -> np.ndarray:
    """Cabin-floor levels (dB) of coordinate amplitudes ``q`` (n, n_coordinates), each as :func:`cabin_floor`
    measures one design."""
    body = body or model.seat.body
    rows = z_rows(model, body, cabin_grid(model, body))
    a = -((2 * np.pi * model.excitation.frequency) ** 2) * np.atleast_2d(q) @ rows.T
    return np.array([level_of(x, model.seat.level_reference) for x in a])


def cabin_floor_change(base: Model, overrides, *, base_db: float | None = None, body: str | None = None) -> dict:
    """``{"cabin_floor_db": variant level, "cabin_floor_delta_db": variant − base}`` (dB) for ``whatif --json``;
    None where a level is not finite (:func:`finite_or_none`).

    Parameters
    ----------
    base : Model
        The present design.
    overrides : iterable of Override
        The variant's ``--set``/``--scale`` changes (geometry included: each model is assembled anew).
    base_db : float, optional
        ``base``'s cabin-floor level (dB) if already known (a batch of cases against one present design).
    body : str, optional
        The body whose floor is measured (default the present design's seat body, in both designs).
    """
    body = body or base.seat.body
    variant = base.with_overrides(list(overrides))
    b = cabin_floor(base, body=body).level_db if base_db is None else base_db
    v = cabin_floor(variant, body=body).level_db
    return {"cabin_floor_db": finite_or_none(v), "cabin_floor_delta_db": finite_or_none(v - b)}


def finite_or_none(level_db: float) -> float | None:
    """A level (dB) as the JSON gives it: None where the floor has no vertical motion at all (the grid of a body
    with one measurement point on a nodal line gives 0 m/s², whose level is −∞)."""
    return float(level_db) if np.isfinite(level_db) else None
