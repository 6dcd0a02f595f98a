"""The crank's speed and angle against time: the cyclic irregularity, a slow wander of the idle speed, or a measured
rpm–time table, each turned into θ(t), ω(t), α(t) for the time domain.

Cyclic irregularity (the flywheel's energy method, e.g. Heisler, *Advanced Engine Technology*, 1995, §2.9, and any
dynamics of machinery text): the crank train of inertia J, with the reciprocating masses' angle-dependent share
J_eff(θ) = J + Σ m_rec·(dx_i/dθ)², has the kinetic energy E(θ) = ½·J_eff(θ)·ω², and dE/dθ = T_g(θ) − T̄ (the gas
torque less the steady load, the cycle's mean gas torque). So ω(θ) = √(2E(θ)/J_eff(θ)), E(θ) = E₀ + ∫(T_g − T̄)dθ,
with E₀ chosen so that the cycle takes 4π/ω̄ (ω̄ the mean speed by time), and α = (T_g − T̄ − ½J_eff'ω²)/J_eff. The
irregularity δ = (ω_max − ω_min)/ω̄. Declared instead of J, δ sets the J that gives it. J is the whole crank train
about its axis: crankshaft, flywheel (and clutch), the rotating masses m_rot·r², the accessories it drives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .crank import cycle_angles, gas_torque, piston_motion
from .engine import CYCLE, EngineSpec, table_columns

__all__ = ["CrankMotion", "CyclicSpeed", "constant_speed", "crank_motion", "cyclic_speed", "speed_table", "wander"]


@dataclass(frozen=True, eq=False)
class CrankMotion:
    """The crank's motion at each instant: ``time`` (n,) s, ``angle`` (n,) rad (θ of :mod:`~suv_mj.model.crank`),
    ``speed`` (n,) rad/s, ``acceleration`` (n,) rad/s²."""

    time: np.ndarray
    angle: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray

    @property
    def rpm(self) -> np.ndarray:
        return self.speed * 60.0 / (2 * math.pi)


@dataclass(frozen=True, eq=False)
class CyclicSpeed:
    """The steady idle's speed over one cycle (module docstring).

    ``angle`` (m,) rad over [0, 720°); ``speed`` ω(θ) and ``acceleration`` α(θ) there; ``mean_speed`` ω̄ (rad/s,
    by time); ``inertia`` J (kg·m²); ``irregularity`` δ; ``time`` (m,) s at which each angle is reached from θ = 0.
    """

    angle: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray
    time: np.ndarray
    mean_speed: float
    inertia: float
    irregularity: float

    @property
    def period(self) -> float:
        """s, one cycle: 4π/ω̄."""
        return CYCLE / self.mean_speed

    def angle_at(self, time) -> np.ndarray:
        """θ (rad) at ``time`` (s, from θ = 0), periodic in the cycle plus 4π per cycle."""
        t = np.asarray(time, dtype=float)
        k = np.floor(t / self.period)
        tt = np.concatenate([self.time, [self.period]])
        aa = np.concatenate([self.angle, [CYCLE]])
        return k * CYCLE + np.interp(t - k * self.period, tt, aa)

    def at_angle(self, angle, values: np.ndarray) -> np.ndarray:
        """``values`` (speed or acceleration over :attr:`angle`) at crank angles ``angle``, periodic."""
        return np.interp(np.asarray(angle, dtype=float), self.angle, values, period=CYCLE)


def _profile(spec: EngineSpec, pressure, exact: bool, samples: int):
    theta = cycle_angles(samples)
    dx, ddx = piston_motion(theta[:, None] - spec.firing_angles[None, :], spec.crank_radius, spec.rod_length,
                            exact)[1:]
    torque = gas_torque(spec, pressure, theta, exact)
    excess = torque - np.mean(torque)  # the load T̄ on the same grid, so that the work closes over the cycle
    # ∫(T − T̄)dθ by the trapezoid rule from θ = 0: periodic, since T − T̄ has zero mean over the cycle.
    work = np.concatenate([[0.0], np.cumsum((excess[1:] + excess[:-1]) / 2)]) * (CYCLE / samples)
    m = spec.reciprocating_mass
    return theta, excess, work, m * (dx**2).sum(axis=1), 2 * m * (dx * ddx).sum(axis=1)


def _solve(theta, excess, work, j_var, dj_var, inertia: float, mean_speed: float) -> CyclicSpeed:
    j_eff = inertia + j_var
    step = CYCLE / theta.size

    def speed(e0):
        return np.sqrt(2 * (e0 + work) / j_eff)

    def period_error(e0):
        w = speed(e0)
        return step * np.sum(1.0 / w) - CYCLE / mean_speed

    e_low = float(np.max(-work)) * (1 + 1e-12) + 1e-12 * (1 + inertia * mean_speed**2)
    e_high = 0.5 * float(np.max(j_eff)) * mean_speed**2 + float(np.max(-work)) + 1.0
    while period_error(e_high) > 0:
        e_high *= 2
    e0 = brentq(period_error, e_low, e_high, xtol=1e-14 * e_high, rtol=1e-15, maxiter=200)
    w = speed(e0)
    alpha = (excess - 0.5 * dj_var * w**2) / j_eff
    time = np.concatenate([[0.0], np.cumsum((1 / w[1:] + 1 / w[:-1]) / 2)]) * step
    delta = float((w.max() - w.min()) / mean_speed)
    return CyclicSpeed(theta, w, alpha, time, float(mean_speed), float(inertia), delta)


def cyclic_speed(spec: EngineSpec, pressure, mean_speed: float, *, inertia: float | None = None,
                 irregularity: float | None = None, exact: bool = True, samples: int = 4096) -> CyclicSpeed:
    """The steady idle's ω(θ) over one cycle, from the gas torque and the crank train's ``inertia`` (kg·m²), or
    from a declared ``irregularity`` δ (the J that gives it is found); exactly one of the two.

    Raises
    ------
    ValueError
        Naming ``inertia``, ``irregularity`` or ``mean_speed`` when one is missing, out of range or unreachable.
    """
    if (inertia is None) == (irregularity is None):
        raise ValueError("inertia: give the crank train's inertia or the irregularity, one of the two")
    if not (math.isfinite(mean_speed) and mean_speed > 0):
        raise ValueError(f"mean_speed: {mean_speed!r} rad/s must be positive")
    parts = _profile(spec, pressure, exact, samples)
    if inertia is not None:
        if not (math.isfinite(inertia) and inertia > 0):
            raise ValueError(f"inertia: {inertia!r} kg*m^2 must be positive")
        return _solve(*parts, inertia, mean_speed)
    if not (math.isfinite(irregularity) and 0 < irregularity < 1):
        raise ValueError(f"irregularity: {irregularity!r} must lie between 0 and 1 (a share of the mean speed)")
    # Small-δ estimate J ≈ ΔE/(δ ω̄²), then the exact J by bisection on log J (δ falls as J grows).
    swing = float(np.ptp(parts[2])) + 1e-30
    guess = swing / (irregularity * mean_speed**2)

    def error(log_j):
        return math.log(_solve(*parts, math.exp(log_j), mean_speed).irregularity / irregularity)

    lo, hi = math.log(guess) - 1.0, math.log(guess) + 1.0
    for _ in range(60):
        if error(lo) > 0:
            break
        lo -= 1.0
    else:
        raise ValueError(f"irregularity: {irregularity:g} is beyond what the gas torque can give at this speed")
    while error(hi) > 0:
        hi += 1.0
    return _solve(*parts, math.exp(brentq(error, lo, hi, xtol=1e-12)), mean_speed)


def constant_speed(time, speed: float, angle0: float = 0.0) -> CrankMotion:
    """θ = θ₀ + ω t at the steady ``speed`` (rad/s)."""
    t = np.asarray(time, dtype=float)
    return CrankMotion(t, angle0 + speed * t, np.full(t.shape, float(speed)), np.zeros(t.shape))


def wander(time, band: tuple[float, float], rate: float, phase: float = 0.0) -> np.ndarray:
    """A slow wander of the mean speed (rad/s) across ``band`` (low, high rad/s) whose steepest slope is ``rate``
    (rad/s²): ω̄(t) = mid + half·sin(rate·t/half + phase), a deterministic stand-in for an idle controller's hunt
    (period 2π·half/rate)."""
    lo, hi = float(band[0]), float(band[1])
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
        raise ValueError(f"band: {band!r} must be two speeds, 0 < low <= high")
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate: {rate!r} rad/s^2 must be positive")
    half, mid = (hi - lo) / 2, (hi + lo) / 2
    t = np.asarray(time, dtype=float)
    if half == 0:
        return np.full(t.shape, mid)
    return mid + half * np.sin(rate * t / half + phase)


def speed_table(times, speeds, name: str = "speed"):
    """A measured speed–time table (s, rad/s) as a function ω̄(t), linear between points, held beyond the ends.

    ValueError names ``name`` for times that do not increase or a speed below zero.
    """
    t, w = table_columns(times, speeds, name, ("time", "speed"), 2)
    return lambda time: np.interp(np.asarray(time, dtype=float), t, w)


def crank_motion(time, mean_speed, cyclic: CyclicSpeed | None = None, angle0: float = 0.0) -> CrankMotion:
    """θ(t), ω(t), α(t) at ``time`` (s, increasing) for the mean speed ``mean_speed`` (rad/s: a number, an array at
    ``time`` or a callable of time, e.g. :func:`wander` or :func:`speed_table`), with the ``cyclic`` irregularity
    superposed if given.

    The mean angle ψ(t) = θ₀ + ∫ω̄ dt (trapezoid: exact for a piecewise-linear table). With ``cyclic``, computed at
    its speed ω_c, θ = ψ + (ω_c/ω̄)²·(Θ(ψ) − ψ), Θ the steady map of the mean angle to the angle: the energy
    swing of the cycle is the gas torque's, so the angle's swing scales with 1/ω̄² (quasi-static in ω̄). ω and α
    are the derivatives of θ (second-order differences) where the speed varies, exact where it is steady.
    """
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("time: expected an increasing array of at least two instants")
    wbar = mean_speed(t) if callable(mean_speed) else np.broadcast_to(np.asarray(mean_speed, dtype=float), t.shape)
    wbar = np.asarray(wbar, dtype=float)
    if np.any(wbar < 0) or not np.all(np.isfinite(wbar)):
        raise ValueError("mean_speed: the speed profile goes below zero or is not finite")
    psi = angle0 + np.concatenate([[0.0], np.cumsum((wbar[1:] + wbar[:-1]) / 2 * np.diff(t))])
    steady = bool(np.all(wbar == wbar[0]))
    if cyclic is None:
        if steady:
            return constant_speed(t, float(wbar[0]), angle0)
        speed = wbar.copy()
        return CrankMotion(t, psi, speed, np.gradient(speed, t))
    if steady and math.isclose(wbar[0], cyclic.mean_speed, rel_tol=1e-12):
        theta = cyclic.angle_at((psi - angle0) / cyclic.mean_speed) + angle0
        return CrankMotion(t, theta, cyclic.at_angle(theta - angle0, cyclic.speed),
                           cyclic.at_angle(theta - angle0, cyclic.acceleration))
    swing = cyclic.angle_at((psi - angle0) / cyclic.mean_speed) - (psi - angle0)
    scale = np.divide(cyclic.mean_speed**2, wbar**2, out=np.zeros_like(wbar), where=wbar > 0)
    theta = psi + scale * swing
    speed = np.gradient(theta, t)
    return CrankMotion(t, theta, speed, np.gradient(speed, t))
