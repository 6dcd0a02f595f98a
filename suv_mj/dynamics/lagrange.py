"""The paper's own formulation, with no MuJoCo in it: 19 coordinates, 6 holonomic constraints, Lagrange multipliers.

Coordinates (paper sec.3): the 13 independent ones plus the middle and rear floor mass-centre translations
x_2, y_2, z_2, x_3, y_3, z_3. The joint points C1, C2 are shared (eqs. 12–16): g12 = r1 + T1 s12 − r2 − T2 s21 = 0,
g23 = r2 + T2 s23 − r3 − T3 s32 = 0, linearised to A_L q = 0 (6×19). M, C, K (19×19) come from the kinetic energy,
the Rayleigh function and the potential energy (eqs. 8–10) linearised about rest; natural frequencies from eq. 26,
the constrained FRF from eq. 30. The floor-joint dampers the project adds (not in the paper) are included as
rotational dampers so that both formulations describe the same system.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.excitation import gas_torque_amplitude
from ..model import Model, ModelError
from .linear import dynamic_stiffness
from .spectrum import level_db

__all__ = ["COORDINATES", "ConstrainedSystem", "assemble", "frf", "natural_frequencies", "natural_modes", "seat_level"]

#: The 19 coordinates of the paper, in this module's order: (body, component) with component in x, y, z, rx, ry.
COORDINATES = (
    ("powertrain", "z"), ("powertrain", "rx"), ("powertrain", "ry"),
    ("radiator", "z"), ("radiator", "rx"),
    ("intercooler", "z"),
    ("front_floor", "z"), ("front_floor", "rx"), ("front_floor", "ry"),
    ("middle_floor", "x"), ("middle_floor", "y"), ("middle_floor", "z"), ("middle_floor", "rx"), ("middle_floor", "ry"),
    ("rear_floor", "x"), ("rear_floor", "y"), ("rear_floor", "z"), ("rear_floor", "rx"), ("rear_floor", "ry"),
)
_COMPONENT = {"x": 0, "y": 1, "z": 2, "rx": 3, "ry": 4}


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _body_map(body: str) -> np.ndarray:
    """G (6×19): [Δr; θ] of the body's mass centre as a linear function of q (θz ≡ 0: no body yaws)."""
    G = np.zeros((6, len(COORDINATES)))
    for j, (b, comp) in enumerate(COORDINATES):
        if b == body:
            G[_COMPONENT[comp], j] = 1.0
    return G


@dataclass(frozen=True, eq=False)
class ConstrainedSystem:
    """M, C, K (19×19), A_L (6×19), F (19,) per N·m of gas torque, seat vertical displacement row (19,)."""

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    A_L: np.ndarray
    F: np.ndarray
    seat_row: np.ndarray


def assemble(model: Model) -> ConstrainedSystem:
    """Build eqs. 8–16 linearised about rest from ``model``."""
    n = len(COORDINATES)
    G = {b: _body_map(b) for b in model.bodies}
    centre = {b: model.bodies[b].com for b in model.bodies}

    def point_map(body: str, p: np.ndarray) -> np.ndarray:
        """Displacement of material point p of ``body``: u = Δr + θ × (p − c)  (3×19)."""
        if body == "ground":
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
    for j in model.floor_joints:
        for axis, k, cd in ((4, j.bending_stiffness, j.bending_damping), (3, j.torsion_stiffness, j.torsion_damping)):
            g = G[j.child][axis] - G[j.parent][axis]  # relative rotation Δθ_r about y (bending) or x (torsion)
            K += k * np.outer(g, g)
            C += cd * np.outer(g, g)
        rows.append(point_map(j.parent, j.point) - point_map(j.child, j.point))  # g12, g23 (eqs. 12–16)
    A_L = np.vstack(rows)
    F = np.zeros(n)
    F[COORDINATES.index(("powertrain", "ry"))] = 1.0  # f_3 = M_t (eq. 11, erratum 7)
    seat_row = point_map(model.seat.body, model.seat.point)[2]
    return ConstrainedSystem(M, C, K, A_L, F, seat_row)


def natural_modes(sys: ConstrainedSystem) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 26: [[K, A_Lᵀ], [A_L, 0]] {Q, Λ} = ω² [[M, 0], [0, 0]] {Q, Λ}.

    Returns the finite roots as frequencies (Hz, ascending) and the Q parts of their eigenvectors (19 × 13).
    """
    import scipy.linalg as sla

    n, m = len(sys.M), len(sys.A_L)
    if np.linalg.matrix_rank(sys.A_L) < m:
        raise ModelError("the constraint matrix A_L is singular: the floor joints do not fix the segments")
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

    Eq. 26's finite roots are those of the 13 unconstrained directions: with N an orthonormal basis of the
    null space of A_L (Q = N z satisfies A_L Q = 0), (Nᵀ K N) z = ω² (Nᵀ M N) z. It gives the roots of
    :func:`natural_modes` (a test compares them) without importing scipy, which costs more than the analysis.
    """
    n, m = len(sys.M), len(sys.A_L)
    _, sv, vt = np.linalg.svd(sys.A_L)
    if len(sv) < m or sv[-1] <= 1e-12 * sv[0]:
        raise ModelError("the constraint matrix A_L is singular: the floor joints do not fix the segments")
    N = vt[m:].T
    L = np.linalg.cholesky(N.T @ sys.M @ N)
    Linv = np.linalg.inv(L)
    Kr = Linv @ (N.T @ sys.K @ N) @ Linv.T
    w2 = np.linalg.eigvalsh((Kr + Kr.T) / 2)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)


def frf(sys: ConstrainedSystem, frequency_hz) -> np.ndarray:
    """Eq. 30: seat vertical acceleration per N·m of gas torque, complex, at each frequency (Hz).

    H = (K − ω²M + iωC)⁻¹,  Ĥ = H {I − A_Lᵀ [A_L H A_Lᵀ]⁻¹ A_L H},  Q = Ĥ F,  a = −ω² u_seat(Q).
    """
    out = []
    for f in np.atleast_1d(np.asarray(frequency_hz, dtype=float)):
        w = 2 * np.pi * f
        H = np.linalg.inv(dynamic_stiffness(sys.M, sys.K, sys.C, f))
        AH = sys.A_L @ H
        Hc = H @ (np.eye(len(H)) - sys.A_L.T @ np.linalg.solve(AH @ sys.A_L.T, AH))
        out.append(-(w**2) * sys.seat_row @ (Hc @ sys.F))
    return np.array(out)


def seat_level(model: Model, sys: ConstrainedSystem | None = None) -> tuple[float, complex]:
    """Seat level at the idle frequency by eq. 30: (dB re the model's reference, complex amplitude m/s²)."""
    sys = assemble(model) if sys is None else sys
    amp = complex(frf(sys, model.excitation.frequency)[0]) * gas_torque_amplitude(model.excitation)
    return level_db(amp, model.seat.level_reference), amp
