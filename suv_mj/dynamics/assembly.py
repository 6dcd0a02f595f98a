"""M, K, C of the model assembled with numpy from the geometry: the fast inner model of the calibration.

The same coordinates as the MJCF (``model.structure.coordinates``): a root body moves about its mass centre by
the translations and rotations its ``dofs`` name; a joint's child turns relative to its parent about the joint's
point (the kinematic tree MuJoCo builds, :mod:`suv_mj.dynamics.kinematics`). Linearised about rest (eqs. 8–10),
M = Σ m J_cᵀJ_c + J_rᵀ I J_r, K = Σ k (e·(J_b − J_a))ᵀ(e·(J_b − J_a)) plus the hinge stiffnesses, C likewise. No MJCF,
no compile, no finite differences: the result is a :class:`~suv_mj.dynamics.linear.LinearSystem` that every linear
analysis takes in place of ``linear.linearize``.
"""

from __future__ import annotations

import numpy as np

from . import kinematics
from .linear import LinearSystem
from ..model import Model

__all__ = ["assemble"]


def assemble(model: Model) -> LinearSystem:
    """The linear system of ``model`` (same matrices, coordinates and outputs as :func:`suv_mj.dynamics.linear.linearize`)."""
    st = model.structure
    n = st.size
    M = np.zeros((n, n))
    jac = kinematics.body_jacobians(model)
    for name, body in model.bodies.items():
        jp, jr = jac[name]
        M += body.mass * jp.T @ jp + jr.T @ body.inertia @ jr
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    rows = kinematics.connector_rows(model)  # MuJoCo's tendon runs between sites p ∓ half·e on body_a and body_b
    for c in model.connectors:
        for i in range(c.count):
            r = rows[f"{c.key}.{i}"]
            K += c.stiffness * np.outer(r, r)
            C += c.damping * np.outer(r, r)
    for j in model.joints:
        for axis, h in j.hinges.items():
            i = st.index(f"{j.child}.{axis}")
            K[i, i] += h.stiffness
            C[i, i] += h.damping
    B = np.zeros(n)
    B[st.index(st.drive)] = 1.0  # the drive acts on its coordinate's joint, as MuJoCo's motor does
    Jz = kinematics.point_jacobian(model, model.seat.body, model.seat.point)[2]
    return LinearSystem(M, K, C, B, Jz, jac, rows, st.coordinates, 1e-4)
