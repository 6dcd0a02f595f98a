"""A wrench on a body in both domains: per-step ``xfrc_applied`` controls of ``mujoco.rollout`` with MuJoCo's
zero-order hold corrected, and the frequency-domain response of each order through the linear system's Jacobians.

Time domain. ``mujoco.rollout`` takes any part of the state as its per-step control (``control_spec``); with
``mjSTATE_XFRC_APPLIED`` each step's control row is every body's Cartesian wrench (force, torque; global axes,
at the body's mass centre), held constant over the step (all four RK4 stages see it). Holding a sampled tone
delays it by half a step and scales its fundamental by sinc(ωh/2): sampled at each step's midpoint and divided by
that factor (:func:`hold_corrected`, exact per order, the multi-tone form of
:func:`suv_mj.dynamics.simulate.zoh_samples`), or, for a signal given in time rather than by orders (a varying
speed), sampled at the midpoints and passed through the three-tap pre-emphasis u = s − δ²s/24
(:func:`hold_compensate`: its gain 1 + sin²(ωh/2)/6 matches 1/sinc(ωh/2) to 3e-5, 0.0002 dB, at 24 steps a period).
The seat's accelerometer has no direct feedthrough from a force on another body (the mass matrix couples them through no joint), so its samples at
the steps' starts carry no trace of the hold; a probe on the driven body itself would.

Frequency domain. The wrench (F, M about the mass centre) at frequency f gives the generalised force
Q = J_pᵀF + J_rᵀM (the body's mass-centre Jacobians of :attr:`LinearSystem.body_jacobians`, as MuJoCo maps
``xfrc_applied``), q̂ = Z(ω)⁻¹Q (:func:`suv_mj.dynamics.linear.dynamic_stiffness`), and a point's acceleration
â = −ω² J_point q̂, J_point = J_p − [r]× J_r for r from the mass centre to the point: each order by superposition.
Complex amplitudes follow :func:`suv_mj.dynamics.spectrum.harmonic`: w(t) = Re(ŵ e^{iωt}).

A model's own excitation as generalised forces per order is :mod:`suv_mj.dynamics.orders`.
"""

from __future__ import annotations

import math

import numpy as np

from . import mjcf, spectrum
from .linear import dynamic_stiffness

__all__ = ["generalised_force", "hold_compensate", "hold_corrected", "order_response", "point_jacobian",
           "rollout_wrench", "seat_orders", "steady_start", "xfrc_controls"]


def _skew(r) -> np.ndarray:
    x, y, z = np.asarray(r, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def point_jacobian(system, com, body: str, point) -> np.ndarray:
    """(3, n) translational Jacobian of ``point`` (global at rest) on ``body``, whose mass centre is ``com``:
    J_p − [point − com]× J_r, from ``system.body_jacobians``."""
    jp, jr = system.body_jacobians[body]
    return jp - _skew(np.asarray(point, dtype=float) - np.asarray(com, dtype=float)) @ jr


def generalised_force(system, body: str, force, moment) -> np.ndarray:
    """(…, n) Q = J_pᵀF + J_rᵀM of a wrench on ``body``: ``force`` (…, 3) N and ``moment`` (…, 3) N·m about its mass
    centre, global axes (real or complex amplitudes)."""
    jp, jr = system.body_jacobians[body]
    return np.asarray(force) @ jp + np.asarray(moment) @ jr


def order_response(system, frequency_hz, force, moment, body: str, probe_jacobian) -> np.ndarray:
    """(K, 3) complex m/s²: the steady acceleration at a point (``probe_jacobian``, :func:`point_jacobian`) for each
    of K harmonic wrenches on ``body`` (``force``, ``moment`` (K, 3) complex about its mass centre) at
    ``frequency_hz`` (K,)."""
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    q = generalised_force(system, body, force, moment)
    # a LinearSystem adds its frequency-dependent connectors' K*(ω) at each order's frequency (issue 35)
    z = system.dynamic_stiffness_at(f) if hasattr(system, "dynamic_stiffness_at") else \
        dynamic_stiffness(system.M, system.K, system.C, f)
    q_hat = np.linalg.solve(z, q[..., None])[..., 0]
    return -((2 * np.pi * f) ** 2)[:, None] * (q_hat @ np.asarray(probe_jacobian).T)


def steady_start(system, frequency_hz, force, moment, body: str) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) at t = 0 of the steady response to the harmonic wrenches of :func:`order_response`:
    q(0) = Σ Re q̂_k, v(0) = Σ Re(iω_k q̂_k)."""
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    q = generalised_force(system, body, force, moment)
    q_hat = np.linalg.solve(dynamic_stiffness(system.M, system.K, system.C, f), q[..., None])[..., 0]
    return q_hat.real.sum(axis=0), (1j * 2 * np.pi * f[:, None] * q_hat).real.sum(axis=0)


def hold_corrected(frequency_hz, amplitude, dt: float, start: int, count: int) -> np.ndarray:
    """(count, m) per-step controls whose zero-order hold reproduces Σ_k Re(â_k e^{iω_k t}) exactly at each
    frequency: each tone sampled at the steps' midpoints and divided by sinc(ω_k dt/2).

    ``amplitude`` (K, m) complex, K tones of m channels (a wrench: m = 6); steps ``start`` … ``start + count − 1``.
    """
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    a = np.asarray(amplitude, dtype=complex).reshape(len(f), -1)
    w = 2 * math.pi * f
    gain = 1.0 / np.sinc(w * dt / (2 * math.pi))  # np.sinc(x) = sin(πx)/(πx)
    t = (np.arange(start, start + count) + 0.5) * dt
    return np.real(np.exp(1j * t[:, None] * w[None, :]) @ (gain[:, None] * a))


def hold_compensate(midpoint_samples) -> np.ndarray:
    """u = s − (s₊ − 2s + s₋)/24 (axis 0): the held steps of a signal ``midpoint_samples`` sampled at the steps'
    midpoints, pre-emphasised against the hold's sinc loss (module docstring); the ends repeat their neighbour."""
    s = np.asarray(midpoint_samples, dtype=float)
    padded = np.concatenate([s[:1], s, s[-1:]])
    return s - (padded[2:] - 2 * s + padded[:-2]) / 24.0


def xfrc_controls(mj_model, body: str, force, moment) -> np.ndarray:
    """(n, 6·nbody) control rows for ``control_spec`` = ``mjSTATE_XFRC_APPLIED``: ``force`` (n, 3) N and ``moment``
    (n, 3) N·m about ``body``'s mass centre (global axes) on that body, zero on every other."""
    f = np.atleast_2d(np.asarray(force, dtype=float))
    out = np.zeros((f.shape[0], mj_model.nbody, 6))
    b = mj_model.body(body).id
    out[:, b, :3] = f
    out[:, b, 3:] = np.atleast_2d(np.asarray(moment, dtype=float))
    return out.reshape(f.shape[0], 6 * mj_model.nbody)


def rollout_wrench(mj_model, initial: tuple[np.ndarray, np.ndarray] | None, controls, *, data=None):
    """``mujoco.rollout`` of one trajectory driven by ``controls`` (:func:`xfrc_controls`) from ``initial``
    (qpos, qvel; None: rest): (states after each step, sensordata at the start of each step). The model's motor
    is left at zero."""
    import mujoco
    from mujoco import rollout

    d = mujoco.MjData(mj_model) if data is None else data
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    mujoco.mj_resetData(mj_model, d)
    state = np.empty(mujoco.mj_stateSize(mj_model, spec))
    mujoco.mj_getState(mj_model, d, state, spec)
    nq, nv = mj_model.nq, mj_model.nv
    if initial is not None:
        state[1:1 + nq], state[1 + nq:1 + nq + nv] = initial
    states, sens = rollout.rollout(mj_model, d, state[None], np.asarray(controls, dtype=float)[None],
                                   control_spec=mujoco.mjtState.mjSTATE_XFRC_APPLIED)
    return states[0], sens[0]


def seat_orders(mj_model, sensordata, periods) -> np.ndarray:
    """(K, 3) complex m/s²: the seat accelerometer's harmonic that completes each of ``periods`` (K,) whole cycles
    in ``sensordata`` (a window of whole engine cycles), per axis (:func:`suv_mj.dynamics.spectrum.bin_amplitudes`)."""
    adr = mj_model.sensor(mjcf.SEAT_ACCEL).adr[0]
    return spectrum.bin_amplitudes(np.asarray(sensordata)[:, adr:adr + 3], np.rint(periods).astype(int))

