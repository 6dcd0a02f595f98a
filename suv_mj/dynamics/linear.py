"""Linearised modal analysis and FRF of the MuJoCo model through ``mujoco.mjd_transitionFD``.

MuJoCo linearises one step of its semi-implicit Euler integrator with implicit damping switched off
(``eulerdamp`` disabled), so the discrete matrices relate to the continuous system exactly:

    v' = v + h·M⁻¹(−K q − C v + B u),   q' = q + h·v'
    ⇒  M⁻¹K = −A_vq / h,   M⁻¹C = (I − A_vv) / h,   M⁻¹B = B_v / h,

with no log-map and no dependence on h beyond the centred finite-difference error. Sensors are evaluated
at the start of the step, so C and D of the sensors are already continuous-time output matrices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import mjcf
from ..model.excitation import gas_torque_amplitude
from ..model import Model, ModelError
from .spectrum import level_db
from ..util.mac import mac as mass_mac

__all__ = ["DegenerateModelError", "LinearSystem", "Modes", "dof_names", "dynamic_stiffness", "steady_state", "fastest_decay_or_oscillation", "frf", "linearize", "modal_contributions", "modes",
           "natural_modes", "paper_coordinates", "seat_level"]


@dataclass(frozen=True, eq=False)
class LinearSystem:
    """Second-order linear model in MuJoCo's n coordinates (m, rad; a joint child's hinges relative to its parent).

    ``M``, ``K``, ``C`` (n×n, SI), ``B`` (n,) generalised force per unit of the drive (N·m or N),
    ``c_accel`` (2n,) / ``d_accel`` the seat vertical acceleration as C·[q, v] + D·u (m/s² per state / drive),
    ``Jz_seat`` (n,) the seat's vertical displacement per coordinate, ``body_jacobians`` per body
    (translational 3×n at the mass centre, rotational 3×n), ``connector_rows`` per connector instance
    (its elongation per coordinate), ``dof_names`` (``model.structure.coordinates`` for the full model).
    """

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    B: np.ndarray
    c_accel: np.ndarray
    d_accel: float
    Jz_seat: np.ndarray
    body_jacobians: dict
    connector_rows: dict
    dof_names: tuple[str, ...]
    timestep: float

    def with_matrices(self, M: np.ndarray, K: np.ndarray, C: np.ndarray) -> "LinearSystem":
        """The same geometry with other M, K, C; the seat output follows from qacc = M⁻¹(B u − K q − C v)."""
        from dataclasses import replace

        minv = np.linalg.inv(M)
        c_accel = np.concatenate([-self.Jz_seat @ minv @ K, -self.Jz_seat @ minv @ C])
        return replace(self, M=M, K=K, C=C, c_accel=c_accel, d_accel=float(self.Jz_seat @ minv @ self.B))

    @property
    def state_matrix(self) -> np.ndarray:
        """Continuous-time A (26×26) of x = [q, v]."""
        n = len(self.M)
        minv = np.linalg.inv(self.M)
        return np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ self.K, -minv @ self.C]])


def linearize(model: Model, *, timestep: float = 1e-4, eps: float = 1e-6, mj_model=None,
              submodel: dict | None = None) -> LinearSystem:
    """Linearise the MuJoCo model about rest with centred differences (``mjd_transitionFD``).

    Parameters
    ----------
    model : Model
        The model; its MJCF is generated and compiled here (geometry changes need this, what-ifs do not).
    timestep : float
        Step h (s) of the linearised Euler step; the recovered continuous matrices do not depend on it
        (a test shows this), only the finite-difference error does.
    eps : float
        Finite-difference perturbation (m, rad, N·m).
    mj_model : mujoco.MjModel, optional
        ``model`` already compiled (:func:`suv_mj.dynamics.mjcf.compile_model`); a copy is linearised, so that a command
        compiles once. Compiled here when not given.
    submodel : dict, optional
        ``free``/``drive``/``probe`` for :func:`suv_mj.dynamics.mjcf.generate`: a locked sub-model (closed-form checks);
        not with ``mj_model``.
    """
    import copy

    import mujoco

    mjm = mjcf.compile_model(model, **(submodel or {})) if mj_model is None else copy.copy(mj_model)
    mjm.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    mjm.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    mjm.opt.timestep = timestep
    data = mujoco.MjData(mjm)
    mujoco.mj_forward(mjm, data)
    nv, nu, ns = mjm.nv, mjm.nu, mjm.nsensordata
    A = np.zeros((2 * nv, 2 * nv))
    B = np.zeros((2 * nv, nu))
    C = np.zeros((ns, 2 * nv))
    D = np.zeros((ns, nu))
    mujoco.mjd_transitionFD(mjm, data, eps, True, A, B, C, D)
    mujoco.mj_forward(mjm, data)  # the finite differences leave perturbed kinematics behind: back to rest
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(mjm, data, M)
    h = timestep
    K = -M @ A[nv:, :nv] / h
    Cd = M @ (np.eye(nv) - A[nv:, nv:]) / h
    Bq = M @ B[nv:, 0] / h
    accel = mjm.sensor(mjcf.SEAT_ACCEL).adr[0] + 2
    pos = mjm.sensor(mjcf.SEAT_POS).adr[0] + 2
    # Symmetrise away finite-difference noise: the exact K and C of this model are symmetric.
    K, Cd = (K + K.T) / 2, (Cd + Cd.T) / 2
    jac = {}
    for body in model.bodies:
        jp, jr = np.zeros((3, nv)), np.zeros((3, nv))
        mujoco.mj_jacBodyCom(mjm, data, jp, jr, mjm.body(body).id)
        jac[body] = (jp, jr)
    ten_J = _tendon_jacobian(mjm, data)
    rows = {mjm.tendon(t).name: ten_J[t] for t in range(mjm.ntendon)}
    names = tuple(mjm.joint(j).name for j in range(mjm.njnt))
    return LinearSystem(M, K, Cd, Bq, C[accel].copy(), float(D[accel, 0]), C[pos, :nv].copy(), jac, rows,
                        names, h)


def _tendon_jacobian(mjm, data) -> np.ndarray:
    """Dense tendon Jacobian (ntendon×nv): elongation rate per generalised velocity."""
    J = np.asarray(data.ten_J, dtype=float).ravel()
    if J.size == mjm.ntendon * mjm.nv:  # dense storage (MuJoCo 3)
        return J.reshape(mjm.ntendon, mjm.nv).copy()
    out = np.zeros((mjm.ntendon, mjm.nv))  # sparse rows, structure in the model (MuJoCo 4)
    for t in range(mjm.ntendon):
        adr, nnz = mjm.ten_J_rowadr[t], mjm.ten_J_rownnz[t]
        out[t, mjm.ten_J_colind[adr:adr + nnz]] = J[adr:adr + nnz]
    return out


@dataclass(frozen=True, eq=False)
class Modes:
    """Modes of the linear system.

    ``frequency_hz`` (n,) undamped natural frequencies (eq. 26: damping neglected), ascending;
    ``shapes`` (n×n) mass-normalised real mode shapes in MuJoCo coordinates (columns);
    ``damping_ratio`` (n,) from the damped system's eigenvalues, matched to the undamped modes by MAC;
    ``damped_shapes`` (n×n complex) displacement parts of the damped eigenvectors.
    """

    frequency_hz: np.ndarray
    shapes: np.ndarray
    damping_ratio: np.ndarray
    damped_frequency_hz: np.ndarray
    damped_shapes: np.ndarray


class DegenerateModelError(ModelError):
    """The model has a rigid-body (zero-frequency) mode: a stiffness that should hold a part is zero."""


#: Below this a natural frequency is a rigid-body mode: nothing holds that motion.
RIGID_BODY_HZ = 0.01


def natural_modes(M: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies (Hz, ascending) and mass-normalised shapes (columns) of K φ = ω² M φ.

    Through the Cholesky factor M = L Lᵀ: a symmetric standard problem (numpy only). Stacks of matrices
    (…, n, n) give stacks of frequencies (…, n) and shapes (…, n, n): a batch of designs at once.
    """
    L = np.linalg.cholesky(M)
    Linv = np.linalg.inv(L)
    LinvT = np.swapaxes(Linv, -1, -2)
    w2, psi = np.linalg.eigh(Linv @ K @ LinvT)
    phi = LinvT @ psi  # mass-normalised: φᵀ M φ = I
    order = np.argsort(w2, axis=-1)
    w2 = np.take_along_axis(w2, order, axis=-1)
    phi = np.take_along_axis(phi, order[..., None, :], axis=-1)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi), phi


def modes(sys: LinearSystem) -> Modes:
    """Undamped natural frequencies and shapes (K φ = ω² M φ), damping ratios from the damped system.

    Raises
    ------
    DegenerateModelError
        If a mode has (almost) no stiffness, naming the coordinates that move in it.
    """
    freq, phi = natural_modes(sys.M, sys.K)
    if freq[0] < RIGID_BODY_HZ:
        share = phi[:, 0] * (sys.M @ phi[:, 0])
        moving = [sys.dof_names[i] for i in np.argsort(-np.abs(share))[:3] if abs(share[i]) > 0.05]
        raise DegenerateModelError(f"the model has a rigid-body mode ({freq[0]:.2g} Hz) in {', '.join(moving)}: "
                                   "a stiffness that holds it is zero or negligible")
    lam, vec = np.linalg.eig(sys.state_matrix)
    keep = lam.imag > 0
    if np.count_nonzero(keep) < len(freq):  # overdamped modes come as real pairs: keep the slower half
        keep = lam.imag >= 0
    lam, vec = lam[keep], vec[: len(freq), keep]
    # Match each undamped mode to the damped eigenvector it resembles most (mass-weighted MAC).
    mac = mass_mac(phi, vec, weight=sys.M)
    from ..util.assignment import linear_sum_assignment

    rows, cols = linear_sum_assignment(-mac)
    pick = cols[np.argsort(rows)]
    lam_m = lam[pick]
    zeta = -lam_m.real / np.abs(lam_m)
    return Modes(freq, phi, zeta, np.abs(lam_m.imag) / (2 * np.pi), vec[:, pick])


def modal_contributions(sys: LinearSystem, md: Modes, frequency_hz: float) -> np.ndarray:
    """Complex contribution of each mode of ``md`` to the seat FRF at ``frequency_hz``; they sum to :func:`frf`.

    The damped system is decomposed into its 26 eigenvalues; each eigenvector (and so its conjugate) is given
    to the undamped mode it resembles most (mass-weighted MAC of the displacement parts). The direct
    feedthrough D, if any, is not a mode and is left out (it is zero for the seat).
    """
    A = sys.state_matrix
    n = len(sys.M)
    b = np.concatenate([np.zeros(n), np.linalg.solve(sys.M, sys.B)])
    lam, V = np.linalg.eig(A)
    terms = (sys.c_accel @ V) * np.linalg.solve(V, b) / (2j * np.pi * frequency_hz - lam)
    disp = V[:n]
    owner = np.argmax(mass_mac(md.shapes, disp, weight=sys.M), axis=0)
    return np.array([terms[owner == r].sum() for r in range(md.shapes.shape[1])])


def paper_coordinates(model: Model) -> np.ndarray:
    """T (n×n): the paper's absolute coordinates = T @ MuJoCo coordinates.

    A joint child's MuJoCo hinges are relative to its parent; the paper's angles are absolute: a child's angle
    about an axis is the sum of the relative angles about that axis down its chain (θ_2 = θ_1 + θ_2,rel,
    θ_3 = θ_1 + θ_2,rel + θ_3,rel for the paper's floor; linearised, each axis apart).
    """
    from .kinematics import rotation_jacobian

    st = model.structure
    T = np.eye(st.size)
    for i, name in enumerate(st.coordinates):
        body, _, axis = name.rpartition(".")
        if st.is_joint_child(body):
            T[i] = rotation_jacobian(model, body)[("rx", "ry", "rz").index(axis)]
    return T


def dynamic_stiffness(M: np.ndarray, K: np.ndarray, C: np.ndarray, frequency_hz) -> np.ndarray:
    """Z(ω) = K − ω²M + iωC, the inverse of the receptance H(ω) of the paper's eq. 29, at ω = 2π f.

    One frequency gives an n×n matrix; an array of frequencies a (len × n × n) stack. The one definition of the
    harmonic solve: every steady state, FRF and transfer path of the package goes through it.
    """
    w = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    if w.ndim == 0:
        return K - w**2 * M + 1j * w * C
    return K[None] - (w**2)[:, None, None] * M[None] + 1j * w[:, None, None] * C[None]


def steady_state(sys: LinearSystem, frequency_hz, force: np.ndarray) -> np.ndarray:
    """Complex amplitudes of the coordinates (m, rad) under the harmonic generalised ``force`` at ``frequency_hz``.

    q̂ = Z(ω)⁻¹ f (:func:`dynamic_stiffness`); ``force`` (n,) or (n, k) in N, N·m; an array of frequencies gives a
    leading frequency axis.
    """
    Z = dynamic_stiffness(sys.M, sys.K, sys.C, frequency_hz)
    f = np.asarray(force)
    if Z.ndim == 3:
        f = np.broadcast_to(f, (Z.shape[0], *f.shape))
        return np.linalg.solve(Z, f[..., None])[..., 0] if f.ndim == 2 else np.linalg.solve(Z, f)
    return np.linalg.solve(Z, f)


def fastest_decay_or_oscillation(sys: LinearSystem) -> float:
    """max |λ| (rad/s) over the damped system's eigenvalues: what limits an explicit integrator's step."""
    return float(np.max(np.abs(np.linalg.eigvals(sys.state_matrix))))


def frf(sys: LinearSystem, frequency_hz) -> np.ndarray:
    """Seat vertical acceleration per unit gas torque, (m/s²)/(N·m), complex, at each frequency (vectorised).

    H(ω) = C_a (iω I − A)⁻¹ B + D, evaluated through the eigen-decomposition of A once for all frequencies.
    """
    A = sys.state_matrix
    n = len(sys.M)
    b = np.concatenate([np.zeros(n), np.linalg.solve(sys.M, sys.B)])
    lam, V = np.linalg.eig(A)
    left = sys.c_accel @ V
    right = np.linalg.solve(V, b)
    s = 2j * np.pi * np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    return (left * right) @ (1.0 / (s[None, :] - lam[:, None])) + sys.d_accel


def seat_level(model: Model, sys: LinearSystem | None = None, *, context=None) -> tuple[float, complex]:
    """Frequency-domain seat level at the idle frequency: (dB re the model's reference, complex amplitude m/s²).

    ``context`` (:class:`suv_mj.analyses.context.AnalysisContext`) supplies the linear system when ``sys`` is not given.
    """
    sys = (context.system if context is not None else linearize(model)) if sys is None else sys
    amp = complex(frf(sys, model.excitation.frequency)[0]) * gas_torque_amplitude(model.excitation)
    return level_db(amp, model.seat.level_reference), amp


def dof_names(model: Model) -> tuple[str, ...]:
    """MuJoCo's joint names in the model's order (``model.structure.coordinates``)."""
    return model.structure.coordinates
