"""The static equilibrium of a compiled MuJoCo model under its loads, and its linearisation there.

Under gravity (``opt.gravity``) and constant controls (the mean drive torque), the equilibrium is the qpos at which
the generalized force at rest, f(q) = qfrc_passive + qfrc_actuator − qfrc_bias (qvel = 0), vanishes. It is found
by Newton's method with a central-difference Jacobian and a backtracking line search; f is piecewise linear for a
force–deflection curve realised as deadband springs, so Newton ends in a few steps on the segment that holds the
equilibrium. The tangent stiffness there, K_t = −∂f/∂q, and the mass matrix M(q) give the linearised frequencies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Equilibrium", "generalized_force", "static_equilibrium"]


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
                             f"{np.max(np.abs(f)):.3g}); the load may exceed what the connectors can carry")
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
