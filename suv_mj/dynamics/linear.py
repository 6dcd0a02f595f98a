"""Linearised modal analysis and FRF of the MuJoCo model through ``mujoco.mjd_transitionFD``.

MuJoCo linearises one step of its semi-implicit Euler integrator with implicit damping switched off
(``eulerdamp`` disabled), so the discrete matrices relate to the continuous system exactly:

    v' = v + h·M⁻¹(−K q − C v + B u),   q' = q + h·v'
    ⇒  M⁻¹K = −A_vq / h,   M⁻¹C = (I − A_vv) / h,   M⁻¹B = B_v / h,

with no log-map and no dependence on h beyond the centred finite-difference error. A model with frequency-dependent
connectors (issue 35) is linearised with every connector one linear tendon and carries each such group's
K*(ω) − k − iωc on its unit matrix (:class:`ConnectorGroup`), exactly at every frequency; its modes are each at its own
frequency (:func:`own_frequency_modes`; :mod:`suv_mj.dynamics.frequency_dependent` documents the formulas). Outputs are displacement rows
(MuJoCo's own analytic site and body Jacobians): a point's velocity and acceleration follow as iω and (iω)² times
its displacement (:meth:`LinearSystem.frf`). The system evaluates itself at any frequencies, outputs, inputs and
stacks of designs; its modal sums go through one state-space decomposition
(:class:`~suv_mj.dynamics.state_space.StateSpaceModes`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import mjcf
from ..model import Model, ModelError
from .spectrum import level_db
from .state_space import StateSpaceModes
from ..util.mac import mac as mass_mac

__all__ = ["APPROXIMATION", "ConnectorGroup", "DIRECT_FREQUENCIES", "DegenerateModelError", "LinearSystem", "Modes",
           "OwnFrequencyModes", "QUANTITIES", "connector_groups", "dof_names", "dynamic_stiffness",
           "fastest_decay_or_oscillation", "linearize", "modes", "modes_at_own_frequency", "natural_modes",
           "own_frequency_modes", "paper_coordinates", "seat_level", "steady_state", "unit_matrix"]


#: The output quantities of :meth:`LinearSystem.frf`, by the power of s = iω that turns displacement into each.
QUANTITIES = {"displacement": 0, "velocity": 1, "acceleration": 2}
#: Up to this many frequencies :meth:`LinearSystem.frf` solves the dynamic stiffness directly; beyond, it sums the
#: modal terms of one eigen-decomposition (the two agree to rounding).
DIRECT_FREQUENCIES = 8


@dataclass(frozen=True, eq=False)
class LinearSystem:
    """Second-order linear model in MuJoCo's n coordinates (m, rad; a joint child's hinges relative to its parent).

    ``M``, ``K``, ``C`` (n×n, SI; or stacks (…, n, n) of designs that share the geometry), ``B`` (n,) generalised
    force per unit of the drive (N·m or N), ``Jz_seat`` (n,) the seat's vertical displacement per coordinate (the
    default output), ``body_jacobians`` per body (translational 3×n at the mass centre, rotational 3×n),
    ``connector_rows`` per connector instance (its elongation per coordinate), ``dof_names``
    (``model.structure.coordinates`` for the full model), ``frequency_dependent`` the connector groups whose
    dynamic stiffness K*(ω) replaces their constant rates (:class:`~suv_mj.dynamics.frequency_dependent.ConnectorGroup`;
    empty for a model without such characteristics).

    The system evaluates itself: :meth:`frf` (any outputs, inputs, frequencies, designs), :meth:`modal` (the
    state-space decomposition every modal sum of the package uses), :meth:`modal_contributions`. With
    frequency-dependent groups, :meth:`dynamic_stiffness_at` adds each group's K*(ω) − k − iωc at every frequency and
    :meth:`frf` solves it directly (the modal sums, :meth:`modal` and its contributions, are of the constant-rate
    system).
    """

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    B: np.ndarray
    Jz_seat: np.ndarray
    body_jacobians: dict
    connector_rows: dict
    dof_names: tuple[str, ...]
    timestep: float
    frequency_dependent: tuple = ()

    def dynamic_stiffness_at(self, frequency_hz) -> np.ndarray:
        """Z(ω) = K − ω²M + iωC (:func:`dynamic_stiffness`) plus each frequency-dependent group's (K*_g(ω) − k_g −
        iωc_g)·G_g (:mod:`~suv_mj.dynamics.frequency_dependent`): exact at every frequency; shapes as there."""
        Z = dynamic_stiffness(self.M, self.K, self.C, frequency_hz)
        if not self.frequency_dependent:
            return Z
        f = np.asarray(frequency_hz, dtype=float)
        for g in self.frequency_dependent:
            corr = g.correction(f.ravel())
            Z = Z + (corr[:, None, None] if f.ndim else corr[0]) * g.unit
        return Z

    def with_matrices(self, M: np.ndarray, K: np.ndarray, C: np.ndarray) -> "LinearSystem":
        """The same geometry (inputs, outputs, Jacobians) with other M, K, C, or stacks of them (a batch of designs)."""
        from dataclasses import replace

        return replace(self, M=M, K=K, C=C)

    @cached_property
    def state_matrix(self) -> np.ndarray:
        """Continuous-time A (2n×2n, or a stack) of x = [q, v]."""
        n = self.M.shape[-1]
        A = np.zeros((*self.M.shape[:-2], 2 * n, 2 * n))
        A[..., :n, n:] = np.eye(n)
        A[..., n:, :n] = -np.linalg.solve(self.M, self.K)
        A[..., n:, n:] = -np.linalg.solve(self.M, self.C)
        return A

    @cached_property
    def modal(self) -> StateSpaceModes:
        """The eigen-decomposition of :attr:`state_matrix` (:class:`~suv_mj.dynamics.state_space.StateSpaceModes`),
        once per system."""
        return StateSpaceModes.of(self.state_matrix)

    def _io(self, outputs, inputs) -> tuple[np.ndarray, np.ndarray]:
        J = self.Jz_seat[None, :] if outputs is None else np.atleast_2d(np.asarray(outputs, dtype=float))
        F = self.B[:, None] if inputs is None else np.asarray(inputs, dtype=float)
        return J, (F[:, None] if F.ndim == 1 else F)

    def _state_io(self, J: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Displacement rows [J, 0] and input columns [0; M⁻¹F] of the state-space form."""
        n = J.shape[-1]
        rows = np.concatenate([J, np.zeros_like(J)], axis=-1)
        minv_f = np.linalg.solve(self.M, np.broadcast_to(F, (*self.M.shape[:-2], n, F.shape[-1])))
        return rows, np.concatenate([np.zeros_like(minv_f), minv_f], axis=-2)

    def frf(self, frequency_hz, *, outputs=None, inputs=None, quantity: str = "acceleration",
            method: str = "auto") -> np.ndarray:
        """Frequency response of ``outputs`` to ``inputs`` (the paper's eq. 29 receptance, times (iω)^k).

        H(ω) = (iω)^k J (K − ω²M + iωC)⁻¹ F, k = 0, 1, 2 for displacement, velocity, acceleration (m, m/s, m/s² per
        unit input), in the style of python-control's ``frequency_response``.

        Parameters
        ----------
        frequency_hz : float or (F,) array
        outputs : (o, n) array, optional
            Displacement rows (m per coordinate); default the seat's vertical (``Jz_seat``).
        inputs : (n,) or (n, i) array, optional
            Generalised forces per unit input; default the drive ``B`` (per N·m of gas torque).
        quantity : {"acceleration", "velocity", "displacement"}
        method : {"auto", "modal", "direct"}
            ``modal`` sums the terms of one eigen-decomposition (:attr:`modal`), ``direct`` solves the dynamic
            stiffness (:meth:`dynamic_stiffness_at`) at each frequency; ``auto`` solves directly for up to
            :data:`DIRECT_FREQUENCIES` frequencies. A system with frequency-dependent groups always solves directly.

        Returns
        -------
        (…, F) complex for the default output and input (… the designs of a stacked system); (…, F, o, i) otherwise.
        """
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        J, F = self._io(outputs, inputs)
        s = 2j * np.pi * f
        if method == "direct" or self.frequency_dependent or (method == "auto" and len(f) <= DIRECT_FREQUENCIES):
            Z = self.dynamic_stiffness_at(f)  # (…, F, n, n)
            q = np.linalg.solve(Z, np.broadcast_to(F, (*Z.shape[:-1], F.shape[-1])))  # (…, F, n, i)
            H = J @ q
        else:
            H = self.modal.response(s, *self._state_io(J, F))
        H = H * (s ** QUANTITIES[quantity])[:, None, None]
        return H[..., 0, 0] if outputs is None and inputs is None else H

    def modal_terms(self, s: complex, *, outputs=None, inputs=None) -> np.ndarray:
        """(o, i, 2n): each pole's term of the displacement response of ``outputs`` to ``inputs`` (as :meth:`frf`)
        at the complex frequency ``s``; they sum to the response (:meth:`StateSpaceModes.terms
        <suv_mj.dynamics.state_space.StateSpaceModes.terms>`)."""
        return self.modal.terms(s, *self._state_io(*self._io(outputs, inputs)))

    def pole_owners(self, md: "Modes") -> np.ndarray:
        """(2n,): the mode of ``md`` each pole's eigenvector resembles most (mass-weighted MAC of the displacement
        parts): how the poles' terms are grouped into modes."""
        return self.modal.owners(md.shapes, self.M)

    def modal_contributions(self, md: "Modes", frequency_hz: float) -> np.ndarray:
        """Complex contribution of each mode of ``md`` to the seat acceleration per unit drive at ``frequency_hz``;
        they sum to :meth:`frf` (:meth:`modal_terms` grouped by :meth:`pole_owners`)."""
        s = 2j * np.pi * float(frequency_hz)
        terms = self.modal_terms(s)[0, 0] * s**2
        owner = self.pole_owners(md)
        return np.array([terms[owner == r].sum() for r in range(md.shapes.shape[1])])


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
        compiles once: its own linearisation, the nodes of any realised characteristic included. Not given: the
        model's frequency-domain system, compiled here with every connector as one linear tendon
        (``realise=False``, a force curve at its tangent stiffness about the operating point) and the
        frequency-dependent groups attached (``frequency_dependent``), so that its FRF is exact at every frequency.
    submodel : dict, optional
        ``free``/``drive``/``probe`` for :func:`suv_mj.dynamics.mjcf.generate`: a locked sub-model (closed-form checks);
        not with ``mj_model``.
    """
    import copy

    import mujoco

    mjm = mjcf.compile_model(model, realise=False, **(submodel or {})) if mj_model is None else copy.copy(mj_model)
    mjm.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    mjm.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    mjm.opt.timestep = timestep
    data = mujoco.MjData(mjm)
    mujoco.mj_forward(mjm, data)
    nv, nu = mjm.nv, mjm.nu
    A = np.zeros((2 * nv, 2 * nv))
    B = np.zeros((2 * nv, nu))
    mujoco.mjd_transitionFD(mjm, data, eps, True, A, B, None, None)
    mujoco.mj_forward(mjm, data)  # the finite differences leave perturbed kinematics behind: back to rest
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(mjm, data, M)
    h = timestep
    K = -M @ A[nv:, :nv] / h
    Cd = M @ (np.eye(nv) - A[nv:, nv:]) / h
    Bq = M @ B[nv:, 0] / h
    # Symmetrise away finite-difference noise: the exact K and C of this model are symmetric.
    K, Cd = (K + K.T) / 2, (Cd + Cd.T) / 2
    jac = {}
    for body in model.bodies:
        jp, jr = np.zeros((3, nv)), np.zeros((3, nv))
        mujoco.mj_jacBodyCom(mjm, data, jp, jr, mjm.body(body).id)
        jac[body] = (jp, jr)
    seat = np.zeros((3, nv))  # the seat site's Jacobian: exact, where the framepos sensor's differences are not
    mujoco.mj_jacSite(mjm, data, seat, None, mjm.site("seat").id)
    ten_J = _tendon_jacobian(mjm, data)
    rows = {mjm.tendon(t).name: ten_J[t] for t in range(mjm.ntendon)}
    names = tuple(mjm.joint(j).name for j in range(mjm.njnt))
    groups = ()
    if mj_model is None and model.characterised:
        groups = connector_groups(model, rows)
    return LinearSystem(M, K, Cd, Bq, seat[2].copy(), jac, rows, names, h, groups)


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
    ``damped_shapes`` (n×n complex) displacement parts of the damped eigenvectors;
    ``approximation``: "" for the exact modes of a linear system, else what they approximate (a system with
    frequency-dependent connectors: :data:`~suv_mj.dynamics.frequency_dependent.APPROXIMATION`).
    """

    frequency_hz: np.ndarray
    shapes: np.ndarray
    damping_ratio: np.ndarray
    damped_frequency_hz: np.ndarray
    damped_shapes: np.ndarray
    approximation: str = ""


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

    A system with frequency-dependent connector groups has no single eigenproblem: its modes are each mode at its
    own frequency (:func:`suv_mj.dynamics.frequency_dependent.own_frequency_modes`, and ``approximation`` says so).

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
    if sys.frequency_dependent:
        return own_frequency_modes(sys)
    lam, vec = sys.modal.poles, sys.modal.vectors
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

    One frequency gives an n×n matrix; an array of frequencies a (len × n × n) stack; stacked matrices (…, n, n) of
    designs a leading design axis before the frequency's. The one definition of the harmonic solve: every steady
    state, FRF and transfer path of the package goes through it.
    """
    w = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    if w.ndim == 0:
        return K - w**2 * M + 1j * w * C
    return (K[..., None, :, :] - (w**2)[:, None, None] * M[..., None, :, :]
            + 1j * w[:, None, None] * C[..., None, :, :])


def steady_state(sys: LinearSystem, frequency_hz, force: np.ndarray) -> np.ndarray:
    """Complex amplitudes of the coordinates (m, rad) under the harmonic generalised ``force`` at ``frequency_hz``.

    q̂ = Z(ω)⁻¹ f (:meth:`LinearSystem.dynamic_stiffness_at`, frequency-dependent connectors included); ``force`` (n,) or (n, k) in N, N·m; an array of frequencies gives a
    leading frequency axis.
    """
    Z = sys.dynamic_stiffness_at(frequency_hz) if isinstance(sys, LinearSystem) else \
        dynamic_stiffness(sys.M, sys.K, sys.C, frequency_hz)
    f = np.asarray(force)
    if Z.ndim == 3:
        f = np.broadcast_to(f, (Z.shape[0], *f.shape))
        return np.linalg.solve(Z, f[..., None])[..., 0] if f.ndim == 2 else np.linalg.solve(Z, f)
    return np.linalg.solve(Z, f)


def fastest_decay_or_oscillation(sys: LinearSystem) -> float:
    """max |λ| (rad/s) over the damped system's eigenvalues: what limits an explicit integrator's step."""
    return float(np.max(np.abs(sys.modal.poles)))


def seat_level(model: Model, sys=None, *, context=None, rpm=None):
    """Frequency-domain seat level: (dB re the model's reference, complex amplitude m/s²) at the idle frequency, or
    at the order frequency of each engine speed of ``rpm`` (the drive's amplitude held, as the band assumes).

    The one seat level of the package: the seat's vertical acceleration per unit drive (``sys.frf``:
    :meth:`LinearSystem.frf`, or eq. 30's :meth:`suv_mj.dynamics.lagrange.ConstrainedSystem.frf`) times the drive's
    amplitude (:func:`~suv_mj.model.excitation.gas_torque_amplitude`), in dB (:func:`~suv_mj.dynamics.spectrum.level_db`).
    ``context`` (:class:`suv_mj.analyses.context.AnalysisContext`) supplies the linear system when ``sys`` is not
    given. A stacked system (a batch of designs) gives a leading design axis, ``rpm`` a trailing speed axis.
    """
    from .orders import order_drive

    sys = (context.system if context is not None else linearize(model)) if sys is None else sys
    # the main order's vertical seat response: H·B·amplitude for the paper's drive, every input of an engine's
    amp = order_drive(model, sys, rpm=None if rpm is None else np.atleast_1d(rpm),
                      orders=[model.excitation.order]).response(sys)[..., 0, 0]
    if rpm is None:
        if np.ndim(amp) == 0:
            amp = complex(amp)
    return level_db(amp, model.seat.level_reference), amp


def dof_names(model: Model) -> tuple[str, ...]:
    """MuJoCo's joint names in the model's order (``model.structure.coordinates``)."""
    return model.structure.coordinates


# ------------------------------------------------ frequency-dependent connector groups (issue 35, frequency_dependent.py)
#: What the modes of a system with frequency-dependent connectors are (the mode table and its JSON say so).
APPROXIMATION = ("each mode at its own frequency: the frequency-dependent connectors' storage stiffness Re K*(f) "
                 "taken at the mode's frequency, found by fixed-point iteration; damping from Im K*(f)/ω there")


def unit_matrix(jacobians) -> np.ndarray:
    """G = Σ_i J_iᵀJ_i (n×n) from the instances' line-of-action Jacobians, an (instances × n) array."""
    J = np.atleast_2d(np.asarray(jacobians, dtype=float))
    return J.T @ J


@dataclass(frozen=True, eq=False)
class ConnectorGroup:
    """A group with a characteristic: its unit matrix G (n×n), the constant stiffness k (N/m) and damping c
    (N·s/m) per instance that K and C already hold, and the characteristic (``complex_stiffness(f)``, N/m)."""

    unit: np.ndarray
    stiffness: float
    damping: float
    characteristic: object
    key: str = ""

    def correction(self, frequency_hz) -> np.ndarray:
        """(K*(ω) − k − iωc), one value per frequency (N/m, complex).

        Raises
        ------
        suv_mj.model.ModelError
            A frequency outside a table whose rows the file says to refuse beyond (``outside = "refuse"``), naming
            the group's key.
        """
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        try:
            k = np.asarray(self.characteristic.complex_stiffness(f), dtype=complex)
        except ValueError as exc:
            raise ModelError(f"{self.key}.dynamic_stiffness.{exc}") from None
        return k - self.stiffness - 2j * np.pi * f * self.damping


def connector_groups(model, rows) -> tuple[ConnectorGroup, ...]:
    """The frequency-dependent connector groups of ``model`` (a table or a hydromount), each with its unit matrix
    from ``rows`` (instance name ``<key>.<i>`` → its elongation per coordinate: a linear system's
    ``connector_rows``) and its constant rates."""
    out = []
    for c in model.characterised:
        if c.characteristic.frequency_dependent:
            G = unit_matrix([rows[f"{c.key}.{i}"] for i in range(c.count)])
            out.append(ConnectorGroup(G, c.stiffness, c.damping, c.characteristic, c.key))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class OwnFrequencyModes:
    """Each mode at its own frequency: ``frequency_hz`` (m,), ``shapes`` (n × m, mass-normalised at their own
    stiffness), ``iterations`` (m,) the fixed-point steps each took, ``constant_hz`` the constant rates' modes."""

    frequency_hz: np.ndarray
    shapes: np.ndarray
    iterations: np.ndarray
    constant_hz: np.ndarray


def modes_at_own_frequency(M: np.ndarray, K: np.ndarray, groups: tuple[ConnectorGroup, ...], *,
                           tolerance: float = 1e-9, max_iterations: int = 100) -> OwnFrequencyModes:
    """The modes of the module docstring's approximation: mode j (the j-th by frequency) solves
    f = f_j(K(f)), f_j the j-th natural frequency of the stiffness at frequency f.

    Each mode is followed by its place in the frequency order, not by its shape, so that two modes never end on one
    shape where a stiffening connector moves one past another. The fixed-point iteration f ← f_j(K(f)) from the
    constant rates' f_j is used while it contracts; otherwise the root of f_j(K(f)) − f is bracketed and found by
    Brent's method (f_j(K(f)) is continuous in f and bounded where the characteristic is).

    Parameters
    ----------
    M, K : (n, n) arrays
        Mass and stiffness with each group's constant stiffness k_g·G_g in K.
    groups : tuple of ConnectorGroup
        The frequency-dependent groups.
    tolerance : float
        Relative change of a mode's frequency at which its iteration stops.
    max_iterations : int
        Fixed-point steps tried per mode before the bracketed root.

    Raises
    ------
    ValueError
        When no frequency solves a mode's equation (naming the mode's index).
    """
    from scipy.optimize import brentq

    f0, shapes0 = natural_modes(M, K)

    def stiffness_at(f: float) -> np.ndarray:
        out = K.copy()
        for g in groups:
            out = out + float(np.real(g.correction(f)[0])) * g.unit  # Re K*(f) − k: the storage stiffness
        return out

    def own(j: int, f: float):
        fj, sj = natural_modes(M, stiffness_at(f))
        return float(fj[j]), sj[:, j]

    freqs, shapes, its = np.empty(len(f0)), np.empty_like(shapes0), np.zeros(len(f0), int)
    for j in range(len(f0)):
        f, steps, done = max(float(f0[j]), 1e-6), 0, False
        last = np.inf
        for steps in range(1, max_iterations + 1):
            f_new, _ = own(j, f)
            change = abs(f_new - f)
            done = change <= tolerance * max(f_new, 1e-12)
            if done or change >= last:  # settled, or not contracting: bracket the root instead
                f = f_new
                break
            f, last = f_new, change
        if not done:
            lo, hi = 1e-3 * max(float(f0[0]), 1e-3), max(f, float(f0[-1]), 1.0)
            for _ in range(60):
                if own(j, hi)[0] < hi:
                    break
                hi *= 2.0
            else:
                raise ValueError(f"mode {j + 1}: no frequency f solves f = f_{j + 1}(K(f)) below {hi:.4g} Hz")
            f = brentq(lambda x: own(j, x)[0] - x, lo, hi, xtol=tolerance * hi, rtol=4 * np.finfo(float).eps)
        freqs[j], its[j] = f, steps
        shapes[:, j] = own(j, f)[1]
    return OwnFrequencyModes(freqs, shapes, its, np.asarray(f0))


def own_frequency_modes(sys):
    """:class:`~suv_mj.dynamics.linear.Modes` of a system with frequency-dependent groups (``sys.frequency_dependent``)
    by the module docstring's approximation (:data:`APPROXIMATION`): frequencies and shapes from
    :func:`modes_at_own_frequency`; each mode's damping ratio, damped frequency and complex shape from the damped
    system with the groups' K*(ω_j) at its own frequency (the pole whose shape resembles the mode's most)."""
    groups = sys.frequency_dependent
    own = modes_at_own_frequency(sys.M, sys.K, groups)
    n = len(own.frequency_hz)
    zeta, damped_hz, damped = np.empty(n), np.empty(n), np.empty((n, n), complex)
    for j, f in enumerate(own.frequency_hz):
        w = 2 * np.pi * max(float(f), 1e-9)
        K, C = sys.K.copy(), sys.C.copy()
        for g in groups:
            corr = complex(g.correction(f)[0])
            K, C = K + corr.real * g.unit, C + corr.imag / w * g.unit
        ss = sys.with_matrices(sys.M, K, C).modal
        keep = ss.poles.imag >= 0
        lam, vec = ss.poles[keep], ss.vectors[:n, keep]
        pick = int(np.argmax(mass_mac(own.shapes[:, j], vec, sys.M)[0]))
        zeta[j], damped_hz[j], damped[:, j] = -lam[pick].real / abs(lam[pick]), abs(lam[pick].imag) / (2 * np.pi), \
            vec[:, pick]
    order = np.argsort(own.frequency_hz)
    return Modes(own.frequency_hz[order], own.shapes[:, order], zeta[order], damped_hz[order], damped[:, order],
                 APPROXIMATION)
