"""The one kinematic tree and the one point Jacobian of the package, on any vehicle the model file declares.

The tree (bodies, their coordinates in MJCF order, which body hangs from which joint, the pivot each turns about)
is the model's :class:`~suv_mj.model.structure.Structure`, built and checked when the file is loaded; linearised
about rest, a material point p of body b moves by u = J_p q with J_p = Σ over the chain from b's root to b of
(translations + θ × (p − pivot)). The MJCF generator, the numpy assembly, the parametric path and the constrained
formulation all take their kinematics from here.
"""

from __future__ import annotations

import numpy as np

from ..model import Model

__all__ = ["body_jacobians", "connector_rows", "point_jacobian", "rotation_jacobian"]


def point_jacobian(model: Model, body: str, point) -> np.ndarray:
    """(3 × n) displacement (m) of the material point ``point`` (global at rest, m) of ``body`` per coordinate.

    ``body`` ``"ground"`` gives zeros. The columns are ``model.structure.coordinates`` (MuJoCo's order).
    """
    return model.structure.point_jacobian(body, point)


def rotation_jacobian(model: Model, body: str) -> np.ndarray:
    """(3 × n) rotation (rad, global axes) of ``body`` per coordinate; ``"ground"`` gives zeros."""
    return model.structure.rotation_jacobian(body)


def body_jacobians(model: Model) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each body's (translation at its mass centre, rotation) Jacobians, 3 × n each."""
    return {name: (point_jacobian(model, name, b.com), rotation_jacobian(model, name))
            for name, b in model.bodies.items()}


def connector_rows(model: Model) -> dict[str, np.ndarray]:
    """Each connector instance's elongation (m) per coordinate, by instance name ``<group>.<i>``: e·(J_b − J_a) at
    MuJoCo's two sites p ± (L/2)·e (L = ``solver.connector_length``), as its tendon's Jacobian."""
    half = model.solver.connector_length / 2
    rows = {}
    for c in model.connectors:
        for i, (p, e) in enumerate(zip(c.points, c.directions)):
            rows[f"{c.key}.{i}"] = e @ (point_jacobian(model, c.body_b, p + half * e)
                                        - point_jacobian(model, c.body_a, p - half * e))
    return rows
