"""The static equilibrium of a compiled MuJoCo model under its loads, and its linearisation there.

Under gravity (``opt.gravity``) and constant controls (the mean drive torque), the equilibrium is the qpos at which
the generalized force at rest, f(q) = qfrc_passive + qfrc_actuator − qfrc_bias (qvel = 0), vanishes. It is found
by Newton's method with a central-difference Jacobian and a backtracking line search; f is piecewise linear for a
force–deflection curve realised as deadband springs, so Newton ends in a few steps on the segment that holds the
equilibrium. The tangent stiffness there, K_t = −∂f/∂q, and the mass matrix M(q) give the linearised frequencies.

:func:`preload` is the small-displacement form, with no MuJoCo: the connectors' deflections x = J q under a static
generalized load W (gravity, the mean drive torque) from K q + Σ_i J_iᵀ F_i(J_i q) = W, the Jacobians those of the
declared geometry. It is what makes the declared geometry the loaded one (each tendon's free length offset by its
static deflection), the paper's convention ("linear about static equilibrium") kept with curves that are not linear.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Equilibrium", "Preload", "generalized_force", "preload", "static_equilibrium"]


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """A static equilibrium.

    Attributes
    ----------
    qpos : (nq,) joint coordinates (m, rad); residual : max |f| there (N, N·m); iterations : Newton steps taken;
    stiffness : (nv, nv) tangent stiffness −∂f/∂q (N/m, N·m/rad); mass : (nv, nv) M(qpos) (kg, kg·m², armature in).
    """

    qpos: np.ndarray
    residual: float
    iterations: int
    stiffness: np.ndarray
    mass: np.ndarray

    def frequencies(self) -> np.ndarray:
        """Linearised undamped natural frequencies about the equilibrium (Hz, ascending): eig(K_t, M)."""
        from scipy.linalg import eigh

        K = 0.5 * (self.stiffness + self.stiffness.T)
        lam = eigh(K, self.mass, eigvals_only=True)
        return np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)


def generalized_force(mj_model, data, qpos: np.ndarray, ctrl: np.ndarray | None = None) -> np.ndarray:
    """f(q) at rest (module docstring): the net generalized force (nv,) at ``qpos`` with zero velocity.

    Parameters
    ----------
    mj_model : mujoco.MjModel
        The compiled model (its gravity and passive forces as they are).
    data : mujoco.MjData
        Scratch data for ``mj_model`` (overwritten).
    qpos : array (nq,)
        Joint coordinates.
    ctrl : array (nu,), optional
        Constant controls (default zero).
    """
    import mujoco

    data.qpos[:] = qpos
    data.qvel[:] = 0.0
    data.act[:] = 0.0
    data.ctrl[:] = 0.0 if ctrl is None else ctrl
    mujoco.mj_forward(mj_model, data)
    return data.qfrc_passive + data.qfrc_actuator + data.qfrc_applied - data.qfrc_bias


def static_equilibrium(mj_model, *, ctrl: np.ndarray | None = None, qpos: np.ndarray | None = None,
                       tolerance: float = 1e-9, max_iterations: int = 60, eps: float = 1e-7) -> Equilibrium:
    """Solve f(q) = 0 (module docstring) from ``qpos`` (default the model's qpos0).

    Parameters
    ----------
    mj_model : mujoco.MjModel
        A model of hinges and slides only (nq = nv).
    ctrl : array (nu,), optional
        Constant controls, e.g. the mean drive torque (default zero).
    qpos : array (nq,), optional
        The starting point.
    tolerance : float
        Accepted max |f|, relative to the largest generalized force at the start (or 1 N where that is smaller).
    max_iterations : int
        Newton steps allowed.
    eps : float
        Central-difference step (m, rad).

    Raises
    ------
    ValueError
        For a model with free or ball joints, or when no equilibrium is found (say where it stopped).
    """
    import mujoco

    if mj_model.nq != mj_model.nv:
        raise ValueError("mj_model: static_equilibrium takes hinges and slides only (nq = nv)")
    data = mujoco.MjData(mj_model)
    q = np.array(mj_model.qpos0 if qpos is None else qpos, dtype=float)
    f = generalized_force(mj_model, data, q, ctrl)
    limit = tolerance * max(1.0, float(np.max(np.abs(f), initial=0.0)))

    def jacobian(q):
        J = np.empty((mj_model.nv, mj_model.nv))
        for i in range(mj_model.nv):
            dq = np.zeros_like(q)
            dq[i] = eps
            J[:, i] = (generalized_force(mj_model, data, q + dq, ctrl)
                       - generalized_force(mj_model, data, q - dq, ctrl)) / (2 * eps)
        return J

    it = 0
    while np.max(np.abs(f), initial=0.0) > limit:
        if it == max_iterations:
            raise ValueError(f"no static equilibrium after {it} Newton steps (largest force left "
                             f"{np.max(np.abs(f)):.3g}): the load may exceed what the connectors carry, or a "
                             "connector's static deflection exceed its site spacing")
        step = np.linalg.lstsq(jacobian(q), -f, rcond=None)[0]
        norm, t = np.linalg.norm(f), 1.0
        while True:  # backtracking: a kink can make the full step overshoot
            f_new = generalized_force(mj_model, data, q + t * step, ctrl)
            if np.linalg.norm(f_new) < norm or t < 1e-6:
                break
            t *= 0.5
        q, f, it = q + t * step, f_new, it + 1
    K = -jacobian(q)
    M = np.zeros((mj_model.nv, mj_model.nv))
    generalized_force(mj_model, data, q, ctrl)
    mujoco.mj_fullM(mj_model, data, M)
    return Equilibrium(q, float(np.max(np.abs(f), initial=0.0)), it, K, M)


@dataclass(frozen=True, eq=False)
class Preload:
    """The small-displacement static state: ``q`` (n,) the coordinates under the load (m, rad), per connector
    instance its ``deflection`` (m), ``force`` (N, tension) and ``tangent`` stiffness (N/m); ``iterations``."""

    q: np.ndarray
    deflection: np.ndarray
    force: np.ndarray
    tangent: np.ndarray
    iterations: int


def preload(stiffness: np.ndarray, rows: np.ndarray, curves, load: np.ndarray, *, tolerance: float = 1e-10,
            max_iterations: int = 60) -> Preload:
    """Solve K q + Σ_i J_iᵀ F_i(J_i q) = W by Newton's method (module docstring).

    Parameters
    ----------
    stiffness : (n, n) array
        K: everything linear (joint hinges, connectors with constant rates), N/m and N·m/rad.
    rows : (m, n) array
        J_i, each curve instance's extension per coordinate.
    curves : sequence of ForceCurve
        F_i, one per row.
    load : (n,) array
        W, the static generalized load (N, N·m): gravity and the mean drive torque.
    tolerance : float
        Accepted max |residual| relative to max |W|.
    max_iterations : int
        Newton steps allowed.

    Raises
    ------
    ValueError
        When no equilibrium is found.
    """
    K, J, W = (np.asarray(a, dtype=float) for a in (stiffness, rows, load))
    J = J.reshape(len(curves), K.shape[0])
    q = np.zeros(len(W))

    def residual(q):
        x = J @ q
        F = np.array([c.force_at(xi) for c, xi in zip(curves, x)])
        return K @ q + J.T @ F - W, x, F

    r, x, F = residual(q)
    limit = tolerance * max(1.0, float(np.max(np.abs(W), initial=0.0)))
    it = 0
    while np.max(np.abs(r), initial=0.0) > limit:
        if it == max_iterations:
            raise ValueError(f"no static equilibrium after {it} Newton steps (largest force left "
                             f"{np.max(np.abs(r)):.3g})")
        kt = np.array([c.tangent_stiffness(xi) for c, xi in zip(curves, x)])
        step = np.linalg.solve(K + J.T @ (kt[:, None] * J), -r)
        t = 1.0
        while True:  # piecewise linear: a full step may cross a kink and overshoot
            r_new, x_new, F_new = residual(q + t * step)
            if np.linalg.norm(r_new) < np.linalg.norm(r) or t < 1e-6:
                break
            t *= 0.5
        q, r, x, F, it = q + t * step, r_new, x_new, F_new, it + 1
    kt = np.array([c.tangent_stiffness(xi) for c, xi in zip(curves, x)])
    return Preload(q, x, F, kt, it)
