"""The paper's own formulation, with no MuJoCo in it: absolute coordinates, holonomic joint constraints, Lagrange
multipliers (eqs. 24–27), for any set of bodies and joints the model file declares.

Coordinates: each root body's own coordinates (its ``dofs``), and for each joint's child the translations
x, y, z of its mass centre plus its absolute rotations about the axes it can turn about (those its joint frees and
those its parent turns about). Constraints (eqs. 12–16): the joint point is shared, g = r_p + T_p s_p − r_c − T_c s_c
= 0, linearised to three rows of A_L q = 0 per joint; and the relative rotation about each axis the joint does not
free is locked (one row each). For the paper's vehicle that is 19 coordinates (the 13 independent ones plus the
middle and rear floor mass-centre translations x_2, y_2, z_2, x_3, y_3, z_3) and 6 constraints. M, C, K come from
the kinetic energy, the Rayleigh function and the potential energy (eqs. 8–10) linearised about rest; natural
frequencies from eq. 26, the constrained FRF from eq. 30. The joint dampers the project adds (not in the paper)
are included as rotational dampers so that both formulations describe the same system; the drive acts on its
body coordinate (a joint child's: as a torque between the child and its parent, as MuJoCo's motor does).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import GROUND, Model, ModelError
from .linear import dynamic_stiffness

__all__ = ["ConstrainedSystem", "assemble", "coordinates", "frf", "natural_frequencies", "natural_modes"]

_COMPONENT = {"x": 0, "y": 1, "z": 2, "rx": 3, "ry": 4, "rz": 5}


def _rotations(model: Model) -> dict[str, tuple[str, ...]]:
    """Each body's absolute rotation coordinates: a root's own, a joint child's freed ∪ its parent's."""
    st = model.structure
    out: dict[str, tuple[str, ...]] = {}
    for b in st.bodies:  # parents come first (MJCF order)
        own = {a for a in st.dofs[b] if a.startswith("r")}
        parent = st.parent.get(b, GROUND)
        if st.is_joint_child(b) and parent != GROUND:
            own |= set(out[parent])
        out[b] = tuple(a for a in ("rx", "ry", "rz") if a in own)
    return out


def coordinates(model: Model) -> tuple[tuple[str, str], ...]:
    """The constrained formulation's coordinates (body, component), bodies in MJCF order, x … rz within each."""
    st = model.structure
    rot = _rotations(model)
    out = []
    for b in st.bodies:
        if st.is_joint_child(b):
            out += [(b, c) for c in ("x", "y", "z")] + [(b, c) for c in rot[b]]
        else:
            out += [(b, c) for c in st.dofs[b]]
    return tuple(out)


def _body_map(coords, body: str) -> np.ndarray:
    """G (6×n): [Δr; θ] of the body's mass centre as a linear function of q (a component it lacks stays 0)."""
    G = np.zeros((6, len(coords)))
    for j, (b, comp) in enumerate(coords):
        if b == body:
            G[_COMPONENT[comp], j] = 1.0
    return G


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True, eq=False)
class ConstrainedSystem:
    """M, C, K (n×n), A_L (m×n), F (n,) per unit of the drive, seat vertical displacement row (n,), and the
    ``coordinates`` (body, component) the columns stand for."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    A_L: np.ndarray
    F: np.ndarray
    seat_row: np.ndarray
    coordinates: tuple[tuple[str, str], ...] = ()

    def frf(self, frequency_hz) -> np.ndarray:
        """Eq. 30's seat acceleration per unit drive at each frequency (:func:`frf`): this system evaluates itself as
        :class:`~suv_mj.dynamics.linear.LinearSystem` does, so :func:`suv_mj.dynamics.linear.seat_level` takes it."""
        return frf(self, frequency_hz)


def assemble(model: Model) -> ConstrainedSystem:
    """Build eqs. 8–16 linearised about rest from ``model``."""
    coords = coordinates(model)
    n = len(coords)
    G = {b: _body_map(coords, b) for b in model.bodies}
    G[GROUND] = np.zeros((6, n))
    centre = {b: model.bodies[b].com for b in model.bodies}

    def point_map(body: str, p: np.ndarray) -> np.ndarray:
        """Displacement of material point p of ``body``: u = Δr + θ × (p − c)  (3×n)."""
        if body == GROUND:
            return np.zeros((3, n))
        return G[body][:3] - _skew(p - centre[body]) @ G[body][3:]

    M = np.zeros((n, n))
    for b, body in model.bodies.items():
        inertia = np.zeros((6, 6))
        inertia[:3, :3] = body.mass * np.eye(3)
        inertia[3:, 3:] = body.inertia
        M += G[b].T @ inertia @ G[b]  # T = ½ Σ m vᵀv + ½ Σ ωᵀ I ω  (eq. 8)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for c in model.connectors:
        for p, e in zip(c.points, c.directions):
            g = e @ (point_map(c.body_b, p) - point_map(c.body_a, p))  # Δl_j, linearised along the line of action
            K += c.stiffness * np.outer(g, g)  # V = ½ Σ k_j Δl_j²  (eq. 9)
            C += c.damping * np.outer(g, g)  # F_d = ½ Σ c_s Δv_s²  (eq. 10)
    rows = []
    rot = _rotations(model)
    for j in model.joints:
        for axis, h in j.hinges.items():
            a = _COMPONENT[axis]
            g = G[j.child][a] - G[j.parent][a]  # relative rotation Δθ_r about the hinge's axis
            K += h.stiffness * np.outer(g, g)
            C += h.damping * np.outer(g, g)
        rows.append(point_map(j.parent, j.point) - point_map(j.child, j.point))  # g12, g23 (eqs. 12–16)
        for axis in rot[j.child]:
            if axis not in j.hinges:  # a relative rotation the joint does not free is locked
                a = _COMPONENT[axis]
                rows.append((G[j.child][a] - G[j.parent][a])[None, :])
    A_L = np.vstack(rows) if rows else np.zeros((0, n))
    body, _, axis = model.structure.drive.rpartition(".")
    F = G[body][_COMPONENT[axis]].copy()  # f = the drive on its coordinate (eq. 11, erratum 7)
    if model.structure.is_joint_child(body):  # a hinge's motor turns the child against its parent
        F -= G[model.structure.parent[body]][_COMPONENT[axis]]
    seat_row = point_map(model.seat.body, model.seat.point)[2]
    return ConstrainedSystem(M, C, K, A_L, F, seat_row, coords)


def _reduce(sys: ConstrainedSystem) -> np.ndarray:
    """N (n × (n − m)): an orthonormal basis of the null space of A_L (Q = N z satisfies A_L Q = 0)."""
    n, m = len(sys.M), len(sys.A_L)
    if m == 0:
        return np.eye(n)
    _, sv, vt = np.linalg.svd(sys.A_L)
    if len(sv) < m or sv[-1] <= 1e-12 * sv[0]:
        raise ModelError("the constraint matrix A_L is singular: the joints do not fix the bodies they join")
    return vt[m:].T


def natural_modes(sys: ConstrainedSystem) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 26: [[K, A_Lᵀ], [A_L, 0]] {Q, Λ} = ω² [[M, 0], [0, 0]] {Q, Λ}.

    Returns the finite roots as frequencies (Hz, ascending) and the Q parts of their eigenvectors (n × (n − m)).
    """
    import scipy.linalg as sla

    n, m = len(sys.M), len(sys.A_L)
    if m and np.linalg.matrix_rank(sys.A_L) < m:
        raise ModelError("the constraint matrix A_L is singular: the joints do not fix the bodies they join")
    a = np.block([[sys.K, sys.A_L.T], [sys.A_L, np.zeros((m, m))]])
    b = np.block([[sys.M, np.zeros((n, m))], [np.zeros((m, n)), np.zeros((m, m))]])
    w2, vec = sla.eig(a, b)
    finite = np.isfinite(w2) & (np.abs(w2) < 1e12)
    w2, vec = w2[finite].real, vec[:n, finite].real
    if len(w2) != n - m:
        raise ModelError(f"eq. 26 gave {len(w2)} finite roots, expected {n - m}: the model is degenerate "
                         "(a rigid-body mode or singular constraints)")
    order = np.argsort(w2)
    return np.sqrt(np.clip(w2[order], 0.0, None)) / (2 * np.pi), vec[:, order]


def natural_frequencies(sys: ConstrainedSystem) -> np.ndarray:
    """Natural frequencies (Hz, ascending) of eq. 26, with the multipliers eliminated (numpy only).

    Eq. 26's finite roots are those of the n − m unconstrained directions: with N an orthonormal basis of the
    null space of A_L (Q = N z satisfies A_L Q = 0), (Nᵀ K N) z = ω² (Nᵀ M N) z. It gives the roots of
    :func:`natural_modes` (a test compares them) without importing scipy, which costs more than the analysis.
    """
    N = _reduce(sys)
    L = np.linalg.cholesky(N.T @ sys.M @ N)
    Linv = np.linalg.inv(L)
    Kr = Linv @ (N.T @ sys.K @ N) @ Linv.T
    w2 = np.linalg.eigvalsh((Kr + Kr.T) / 2)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)


def frf(sys: ConstrainedSystem, frequency_hz) -> np.ndarray:
    """Eq. 30: seat vertical acceleration per unit of the drive (N·m of gas torque), complex, at each frequency (Hz).

    H = (K − ω²M + iωC)⁻¹,  Ĥ = H {I − A_Lᵀ [A_L H A_Lᵀ]⁻¹ A_L H},  Q = Ĥ F,  a = −ω² u_seat(Q).
    """
    out = []
    for f in np.atleast_1d(np.asarray(frequency_hz, dtype=float)):
        w = 2 * np.pi * f
        H = np.linalg.inv(dynamic_stiffness(sys.M, sys.K, sys.C, f))
        if len(sys.A_L):
            AH = sys.A_L @ H
            H = H @ (np.eye(len(H)) - sys.A_L.T @ np.linalg.solve(AH @ sys.A_L.T, AH))
        Hc = H
        out.append(-(w**2) * sys.seat_row @ (Hc @ sys.F))
    return np.array(out)
