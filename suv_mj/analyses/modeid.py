"""Name the 13 modes (``powertrain.bounce`` … ``floor.torsion``) from their energy distribution, and keep the
names attached to the same shapes through a parameter sweep (energy character first, MAC to break ties).

Each mode is scored against each id by the share of energy that id stands for: kinetic energy in one
body coordinate (powertrain/radiator/intercooler modes), strain energy in the suspension with the
bounce/pitch/roll deflection pattern (rigid floor modes), strain energy in the floor's bending or torsion
hinges (flexible floor modes). One optimal assignment of modes to ids then names them all at once.
"""

from __future__ import annotations

import numpy as np

from ..dynamics.linear import LinearSystem, Modes
from ..model import Model
from ..util.mac import mac

__all__ = ["MODE_IDS", "PAPER_IDS", "identify", "track"]

#: The mode ids the CLI and JSON use; the floor has a second bending and a second torsion mode as well (two joints).
MODE_IDS = (
    "powertrain.bounce", "powertrain.pitch", "powertrain.roll",
    "radiator.bounce", "radiator.roll", "intercooler.bounce",
    "floor.bounce", "floor.pitch", "floor.roll",
    "floor.bending", "floor.torsion", "floor.bending_2", "floor.torsion_2",
)
#: The ten modes the paper tabulates (Tables 3 and 5).
PAPER_IDS = MODE_IDS[:8] + ("floor.bending", "floor.torsion")

_PATTERNS = {"floor.bounce": (1, 1, 1, 1), "floor.pitch": (1, 1, -1, -1), "floor.roll": (1, -1, 1, -1)}


def _scores(model: Model, sys: LinearSystem, shapes: np.ndarray) -> np.ndarray:
    """(n_modes × 13) score of each mode against each id, each a share of energy in [0, 1]."""
    names = sys.dof_names
    n = shapes.shape[1]
    S = np.zeros((n, len(MODE_IDS)))
    col = {k: i for i, k in enumerate(MODE_IDS)}
    kinetic = np.einsum("im,ij,jm->m", shapes, sys.M, shapes)
    strain = np.maximum(np.einsum("im,ij,jm->m", shapes, sys.K, shapes), 1e-300)
    for body, coords in (("powertrain", ("bounce", "roll", "pitch")), ("radiator", ("bounce", "roll")),
                         ("intercooler", ("bounce",))):
        jp, jr = sys.body_jacobians[body]
        b = model.bodies[body]
        z = jp[2] @ shapes
        wx, wy = jr[0] @ shapes, jr[1] @ shapes
        parts = {"bounce": b.mass * z ** 2, "roll": b.inertia[0, 0] * wx ** 2, "pitch": b.inertia[1, 1] * wy ** 2}
        for c in coords:
            S[:, col[f"{body}.{c}"]] = parts[c] / kinetic
    susp = [c for c in model.connectors if c.kind == "suspension"]
    rows = np.array([sys.connector_rows[f"{c.key}.{i}"] for c in susp for i in range(c.count)])
    k = np.array([c.stiffness for c in susp for _ in range(c.count)])
    defl = rows @ shapes  # suspension deflections per mode; order front L, R, rear L, R as in the file
    e_susp = np.sum(k[:, None] * defl ** 2, axis=0) / strain
    unit = defl / np.maximum(np.linalg.norm(defl, axis=0), 1e-300)
    for mid, pattern in _PATTERNS.items():
        p = np.array(pattern, float) / 2.0
        if len(p) == len(unit):
            S[:, col[mid]] = e_susp * (p @ unit) ** 2
    bend = torsion = 0.0
    for j in model.floor_joints:
        ry, rx = names.index(f"{j.child}.ry"), names.index(f"{j.child}.rx")
        bend = bend + j.bending_stiffness * shapes[ry] ** 2
        torsion = torsion + j.torsion_stiffness * shapes[rx] ** 2
    for mid in ("floor.bending", "floor.bending_2"):
        S[:, col[mid]] = bend / strain
    for mid in ("floor.torsion", "floor.torsion_2"):
        S[:, col[mid]] = torsion / strain
    return S


def identify(model: Model, sys: LinearSystem, md: Modes, previous: tuple[np.ndarray, tuple[str, ...]] | None = None,
             mac_weight: float = 0.1) -> tuple[str, ...]:
    """Id of each mode of ``md`` (same order as ``md.frequency_hz``).

    Parameters
    ----------
    model, sys, md
        The model, its linear system and its modes (:func:`suv_mj.dynamics.linear.modes`).
    previous : (shapes, ids), optional
        The previous step of a sweep. Its mass-weighted MAC (:func:`suv_mj.util.mac.mac`) against the new shapes is added to the energy scores with
        ``mac_weight``: it decides between modes of the same kind (the two bending modes, floor bounce vs
        pitch) and keeps names continuous, while the energy scores keep each name on its physical
        character where modes veer (MAC alone follows the eigen-branch, which swaps character at a veering).
    mac_weight : float
        Weight of the MAC against the energy scores (each in [0, 1]).
    """
    from ..util.assignment import linear_sum_assignment

    S = _scores(model, sys, md.shapes)
    if previous is not None:
        shapes, ids_prev = previous
        col = {k: i for i, k in enumerate(MODE_IDS)}
        S[:, [col[i] for i in ids_prev]] += mac_weight * mac(shapes, md.shapes, weight=sys.M).T
    rows, cols = linear_sum_assignment(-S)
    ids = [""] * len(rows)
    for r, c in zip(rows, cols):
        ids[r] = MODE_IDS[c]
    if previous is None:
        # Of two modes with the same kind of energy, the lower is the first (bending, torsion), the higher the second.
        for first, second in (("floor.bending", "floor.bending_2"), ("floor.torsion", "floor.torsion_2")):
            i, j = ids.index(first), ids.index(second)
            if md.frequency_hz[i] > md.frequency_hz[j]:
                ids[i], ids[j] = second, first
    return tuple(ids)


def track(model: Model, sys: LinearSystem, previous_shapes: np.ndarray, previous_ids, md: Modes) -> tuple[str, ...]:
    """Ids for ``md``, the next step of a sweep after (``previous_shapes``, ``previous_ids``)."""
    return identify(model, sys, md, previous=(previous_shapes, tuple(previous_ids)))
