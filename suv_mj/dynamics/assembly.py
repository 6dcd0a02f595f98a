"""M, K, C of the 13-DOF model assembled with numpy from the geometry: the fast inner model of the calibration.

The same coordinates as the MJCF (``model.DOFS``): powertrain, radiator, intercooler and front floor move
about their mass centres; the middle floor turns relative to the front floor about C1, the rear floor
relative to the middle floor about C2 (paper sec.3, the kinematic tree MuJoCo builds). Linearised about
rest, a material point p of a body moves by u = J_p q with J_p = Σ over the chain (translation +
θ × (p − pivot)); then (eqs. 8–10) M = Σ m J_cᵀJ_c + J_rᵀ I J_r, K = Σ k (e·(J_b − J_a))ᵀ(e·(J_b − J_a)) plus the
hinge stiffnesses, C likewise. No MJCF, no compile, no finite differences: the result is a
:class:`~suv_mj.dynamics.linear.LinearSystem` that every linear analysis takes in place of ``linear.linearize``.
"""

from __future__ import annotations

import numpy as np

from .linear import LinearSystem, dof_names
from ..model import DOFS, Model

__all__ = ["assemble", "point_jacobian"]

_INDEX = {f"{b}.{d}": i for i, (b, d) in enumerate(DOFS)}
_PARENT = {"middle_floor": "front_floor", "rear_floor": "middle_floor"}
_AXIS = {"rx": 0, "ry": 1}


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _chain(model: Model, body: str) -> list[tuple[str, np.ndarray]]:
    """(body, pivot) from the root of ``body``'s branch to ``body``: the points its own coordinates turn about."""
    joints = {j.child: j.point for j in model.floor_joints}
    out = []
    b = body
    while True:
        out.append((b, np.asarray(joints.get(b, model.bodies[b].com), dtype=float)))
        if b not in _PARENT:
            return out[::-1]
        b = _PARENT[b]


def _rotation_jacobian(model: Model, body: str) -> np.ndarray:
    n = len(DOFS)
    Jr = np.zeros((3, n))
    for b, _ in _chain(model, body):
        for d, ax in _AXIS.items():
            if f"{b}.{d}" in _INDEX:
                Jr[ax, _INDEX[f"{b}.{d}"]] = 1.0
    return Jr


def point_jacobian(model: Model, body: str, point) -> np.ndarray:
    """J (3×13): displacement (m) of the material point ``point`` (global, m) of ``body`` per coordinate.

    ``body`` ``"ground"`` gives zeros.
    """
    n = len(DOFS)
    J = np.zeros((3, n))
    if body == "ground":
        return J
    p = np.asarray(point, dtype=float)
    for b, pivot in _chain(model, body):
        if f"{b}.z" in _INDEX:
            J[2, _INDEX[f"{b}.z"]] = 1.0
        for d, ax in _AXIS.items():
            key = f"{b}.{d}"
            if key in _INDEX:
                axis = np.zeros(3)
                axis[ax] = 1.0
                J[:, _INDEX[key]] += np.cross(axis, p - pivot)  # θ × (p − pivot)
    return J


def assemble(model: Model) -> LinearSystem:
    """The linear system of ``model`` (same matrices, coordinates and outputs as :func:`suv_mj.dynamics.linear.linearize`)."""
    n = len(DOFS)
    M = np.zeros((n, n))
    jac = {}
    for name, body in model.bodies.items():
        jp, jr = point_jacobian(model, name, body.com), _rotation_jacobian(model, name)
        jac[name] = (jp, jr)
        M += body.mass * jp.T @ jp + jr.T @ body.inertia @ jr
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    rows = {}
    half = model.solver.connector_length / 2
    for c in model.connectors:
        for i, (p, e) in enumerate(zip(c.points, c.directions)):
            # MuJoCo's tendon runs between sites p − half·e (on body_a) and p + half·e (on body_b).
            r = e @ (point_jacobian(model, c.body_b, p + half * e) - point_jacobian(model, c.body_a, p - half * e))
            rows[f"{c.key}.{i}"] = r
            K += c.stiffness * np.outer(r, r)
            C += c.damping * np.outer(r, r)
    for j in model.floor_joints:
        for d, k, cd in (("rx", j.torsion_stiffness, j.torsion_damping), ("ry", j.bending_stiffness, j.bending_damping)):
            i = _INDEX[f"{j.child}.{d}"]
            K[i, i] += k
            C[i, i] += cd
    B = np.zeros(n)
    B[_INDEX["powertrain.ry"]] = 1.0  # the gas torque on the powertrain pitch hinge (eq. 11, erratum 7)
    Jz = point_jacobian(model, model.seat.body, model.seat.point)[2]
    minv = np.linalg.inv(M)
    c_accel = np.concatenate([-Jz @ minv @ K, -Jz @ minv @ C])
    return LinearSystem(M, K, C, B, c_accel, float(Jz @ minv @ B), Jz, jac, rows, dof_names(), 1e-4)
