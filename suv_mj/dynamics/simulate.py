"""Time-domain idle runs in MuJoCo: the gas torque drives the model from rest until the seat level settles.

The run proceeds window by window (``solver.window_periods`` excitation periods, each of
``solver.steps_per_period`` steps) through ``mujoco.rollout``; it has converged when the seat level of two
successive windows agrees within ``solver.tolerance_db``. A run that has not settled by
``solver.max_duration`` is reported as not converged (never silently), and a run whose state stops being
finite raises :class:`DivergedError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import mjcf, spectrum
from .context import ModelContext
from ..model.excitation import gas_torque_amplitude
from ..model import Model, ModelError
from ..util.numbers import fixed, significant
from ..util.errors import SuvMjError

__all__ = ["BatchLevel", "DivergedError", "HarmonicRun", "batch_levels", "STABLE_STEP", "TimeStepError", "check_time_step", "harmonic_run", "idle", "rollout", "steady_state", "zoh_samples"]


class DivergedError(SuvMjError, RuntimeError):
    """The simulated state became non-finite or grew without bound."""


class TimeStepError(ModelError):
    """The time step is outside the integrator's stability region for the model's fastest mode."""


#: |λ|·dt beyond which each integrator is unstable on the model's fastest eigenvalue, with a 20 % margin:
#: RK4's stability region reaches |λh| ≈ 2.8 along the imaginary axis; MuJoCo integrates spring forces
#: explicitly in the Euler variants (semi-implicit Euler: ωh < 2).
STABLE_STEP = {"RK4": 0.8 * 2.8, "Euler": 0.8 * 2.0, "implicit": 0.8 * 2.0, "implicitfast": 0.8 * 2.0}


def _context(model: Model, context: ModelContext | None) -> ModelContext:
    return ModelContext(model) if context is None else context


def check_time_step(model: Model, *, context: ModelContext | None = None) -> float:
    """Refuse a time step the integrator cannot take on this model; return |λ|max·dt.

    ``context`` (:class:`suv_mj.analyses.context.AnalysisContext`) supplies the model's linear system; one is
    built from ``model`` when none is given.

    Raises
    ------
    TimeStepError
        With the number of steps per period that would be stable.
    """
    from . import linear

    # the compiled model's own eigenvalues: a realised characteristic's internal nodes included
    lam = linear.fastest_decay_or_oscillation(_context(model, context).time_domain_system)
    s = model.solver
    dt = 1.0 / (model.excitation.frequency * s.steps_per_period)
    limit = STABLE_STEP[s.integrator]
    if lam * dt > limit:
        need = math.ceil(lam / (limit * model.excitation.frequency))
        raise TimeStepError(f"solver.steps_per_period: {s.steps_per_period} steps per period (dt = {significant(dt, 3)} s) is "
                            f"unstable with {s.integrator} for the fastest mode (|λ| = {significant(lam, 4)} rad/s, "
                            f"|λ|·dt = {fixed(lam * dt)} > {fixed(limit)}); use at least {need}")
    return lam * dt


def zoh_samples(amplitude: float, frequency: float, dt: float, start: int, count: int) -> np.ndarray:
    """Per-step controls that reproduce amplitude·sin(2πft) through MuJoCo's zero-order hold.

    MuJoCo holds a control constant over a step. Sampling at each step's midpoint removes the hold's
    half-step delay, and dividing by sinc(ωdt/2) undoes its amplitude loss, so the held signal's
    fundamental equals the continuous sine exactly (its images lie near the sampling rate and above).
    """
    w = 2.0 * math.pi * frequency
    k = np.arange(start, start + count)
    gain = 1.0 / np.sinc(w * dt / (2.0 * math.pi))  # np.sinc(x) = sin(πx)/(πx)
    return amplitude * gain * np.sin(w * (k + 0.5) * dt)


def _instability_warnings(data) -> int:
    import mujoco

    return sum(int(data.warning[w].number) for w in (mujoco.mjtWarning.mjWARN_BADQACC,
                                                      mujoco.mjtWarning.mjWARN_BADQVEL,
                                                      mujoco.mjtWarning.mjWARN_BADQPOS))


def _quiet_warning(message: str) -> None:
    """MuJoCo's warnings would print to stderr; instabilities are detected and reported by this module instead."""


def rollout(mj_model, data, initial_state: np.ndarray, control: np.ndarray):
    """``mujoco.rollout`` of one trajectory: (states after each step, sensordata at each step)."""
    import mujoco
    from mujoco import rollout as _rollout

    mujoco.set_mju_user_warning(_quiet_warning)
    state, sensordata = _rollout.rollout(mj_model, data, initial_state[None, :], control[None, :, None])
    return state[0], sensordata[0]


@dataclass(frozen=True, eq=False)
class HarmonicRun:
    """A time-domain run under a harmonic drive, with its converged harmonic at the drive frequency.

    Attributes
    ----------
    time : (n,) s, at the start of each step; ``drive`` (n,) the applied torque/force samples (N·m or N);
    seat_accel : (n, 3) m/s², accelerometer at the seat (or probe) site, site frame = global at rest;
    seat_disp : (n,) m, vertical displacement of the site; qpos : (n, nq) joint coordinates (m, rad).
    amplitude : complex, peak complex amplitude (m/s²) of the vertical acceleration in the last window;
    level_db : dB re the model's reference; window_db : level of each window; converged : bool.
    qvel : (n, nv) joint velocities (m/s, rad/s) at the same instants as ``qpos``; None if not recorded.
    state_qpos, state_qvel : (n, nq) the compiled model's whole joint state, where it has more joints than the model
    has coordinates (the internal nodes of realised connector characteristics); ``qpos`` and ``qvel`` then hold the
    model's coordinates only. None otherwise.
    """

    time: np.ndarray
    drive: np.ndarray
    seat_accel: np.ndarray
    seat_disp: np.ndarray
    qpos: np.ndarray
    frequency_hz: float
    dt: float
    amplitude: complex
    level_db: float
    window_db: tuple[float, ...]
    converged: bool
    message: str
    qvel: np.ndarray | None = None
    state_qpos: np.ndarray | None = None
    state_qvel: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return len(self.time) * self.dt


def harmonic_run(model: Model, mj_model, amplitude: float, *, frequency: float | None = None,
                 max_duration: float | None = None, min_windows: int = 3,
                 initial: tuple[np.ndarray, np.ndarray] | None = None,
                 window_periods: int | None = None) -> HarmonicRun:
    """Drive ``mj_model``'s actuator with amplitude·sin(2πft) from rest until the seat level converges.

    Parameters
    ----------
    model : Model
        Supplies the solver settings, the drive frequency (default ``excitation.frequency``) and the dB reference.
    mj_model : mujoco.MjModel
        Compiled by :func:`suv_mj.dynamics.mjcf.compile_model` (its time step must be 1/(f·steps_per_period)).
    amplitude : float
        Peak of the drive, N·m (or N for a slide joint).
    frequency : float, optional
        Drive frequency (Hz); default ``excitation.frequency``.
    max_duration : float, optional
        Give up after this much simulated time (s); default ``solver.max_duration``.
    min_windows : int
        Windows simulated before convergence is judged (the first one holds the start-up transient).
    initial : (qpos, qvel), optional
        Start from this state instead of rest (see :func:`steady_state`: the harmonic solution of the
        linear path, from which a run needs only a few periods).
    window_periods : int, optional
        Periods per FFT window (default ``solver.window_periods``).
    """
    import mujoco

    s = model.solver
    f = model.excitation.frequency if frequency is None else frequency
    spp, periods = s.steps_per_period, window_periods or s.window_periods
    dt = 1.0 / (f * spp)
    if not math.isclose(mj_model.opt.timestep, dt, rel_tol=1e-9):
        raise ValueError(f"mj_model time step {mj_model.opt.timestep} s is not 1/(f·steps_per_period) = {dt} s")
    window = periods * spp
    max_windows = max(min_windows + 1, int((max_duration or s.max_duration) / (window * dt)))
    data = mujoco.MjData(mj_model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(mj_model, spec))
    mujoco.mj_getState(mj_model, data, state, spec)
    nq, nv = mj_model.nq, mj_model.nv
    if initial is not None:  # qpos0 is all zeros (no free joints), so a displacement is the qpos itself
        state[1:1 + nq], state[1 + nq:1 + nq + nv] = initial
    accel_adr = mj_model.sensor(mjcf.SEAT_ACCEL).adr[0]
    pos_adr = mj_model.sensor(mjcf.SEAT_POS).adr[0]
    z0 = None
    chunks: dict[str, list[np.ndarray]] = {"drive": [], "accel": [], "disp": [], "qpos": [], "qvel": []}
    levels: list[float] = []
    amp = 0j
    converged = False
    for w in range(max_windows):
        ctrl = zoh_samples(amplitude, f, dt, w * window, window)
        states, sens = rollout(mj_model, data, state, ctrl)
        # MuJoCo resets an unstable state to rest and only warns: count its warnings, never trust the reset.
        if _instability_warnings(data) or not np.all(np.isfinite(states)) or not np.all(np.isfinite(sens)):
            raise DivergedError(f"the simulation diverged (unstable or non-finite state) by t = "
                                f"{fixed((w + 1) * window * dt, 3)} s with {s.integrator} at {spp} steps per period; "
                                "raise solver.steps_per_period" + ("" if s.integrator == "RK4" else " or use RK4"))
        if z0 is None:
            data0 = mujoco.MjData(mj_model)
            mujoco.mj_forward(mj_model, data0)
            z0 = data0.sensordata[pos_adr + 2]
        # sensordata[k] belongs to the state at the start of step k: the previous window's last state + this one's.
        qpos = np.vstack([state[1:1 + nq], states[:-1, 1:1 + nq]])
        qvel = np.vstack([state[1 + nq:1 + nq + nv], states[:-1, 1 + nq:1 + nq + nv]])  # state = [t, qpos, qvel, ...]
        state = states[-1].copy()
        accel = sens[:, accel_adr:accel_adr + 3]
        chunks["drive"].append(ctrl)
        chunks["accel"].append(accel)
        chunks["disp"].append(sens[:, pos_adr + 2] - z0)
        chunks["qpos"].append(qpos)
        chunks["qvel"].append(qvel)
        amp = spectrum.harmonic(accel[:, 2], periods)
        levels.append(spectrum.level_db(amp, model.seat.level_reference) if amp != 0 else -math.inf)
        if np.max(np.abs(states[:, 1:1 + nq])) > 1.0:
            raise DivergedError(f"the simulation diverged: a coordinate exceeded 1 m or 1 rad by "
                                f"t = {fixed((w + 1) * window * dt, 3)} s (the model is linear about rest)")
        if w + 1 >= min_windows and abs(levels[-1] - levels[-2]) < s.tolerance_db:
            converged = True
            break
    n = sum(len(c) for c in chunks["drive"])
    duration = n * dt
    qpos_all, qvel_all, full = np.vstack(chunks["qpos"]), np.vstack(chunks["qvel"]), {}
    if nq > model.structure.size:  # a realised characteristic's nodes sit among the coordinates: keep both
        cols = mjcf.coordinate_columns(mj_model, model)
        full = {"state_qpos": qpos_all, "state_qvel": qvel_all}
        qpos_all, qvel_all = qpos_all[:, cols], qvel_all[:, cols]
    if converged:
        message = f"converged after {fixed(duration)} s ({len(levels)} windows of {periods} periods)"
    else:
        message = (f"NOT converged after {fixed(duration)} s: the last two windows differ by "
                   f"{fixed(abs(levels[-1] - levels[-2]), 3)} dB (tolerance {s.tolerance_db} dB); "
                   "raise solver.max_duration")
    return HarmonicRun(
        time=np.arange(n) * dt,
        drive=np.concatenate(chunks["drive"]),
        seat_accel=np.vstack(chunks["accel"]),
        seat_disp=np.concatenate(chunks["disp"]),
        qpos=qpos_all,
        frequency_hz=f, dt=dt, amplitude=amp, level_db=levels[-1], window_db=tuple(levels),
        converged=converged, message=message, qvel=qvel_all, **full,
    )


def steady_state(model: Model, amplitude: float, frequency: float | None = None, *,
                 context: ModelContext | None = None):
    """The state (qpos, qvel) at t = 0 of the harmonic response to amplitude·sin(2πft), from the linear path.

    q(t) = Im(q̂ e^{iωt}) with q̂ = (K − ω²M + iωC)⁻¹ B·amplitude (:func:`suv_mj.dynamics.linear.steady_state`),
    so q(0) = Im q̂ and v(0) = ω Re q̂. ``context`` supplies the linear system (built from ``model`` if not given):
    the compiled model's own (:attr:`~suv_mj.dynamics.context.ModelContext.time_domain_system`), in its joints'
    order, a realised characteristic's internal nodes included.
    """
    from . import linear

    sys = _context(model, context).time_domain_system
    f = model.excitation.frequency if frequency is None else frequency
    q_hat = linear.steady_state(sys, f, sys.B * amplitude)
    return q_hat.imag.copy(), 2 * math.pi * f * q_hat.real


@dataclass(frozen=True)
class BatchLevel:
    """One variant's converged level from :func:`batch_levels`: dB, complex amplitude (m/s²), converged."""

    level_db: float
    amplitude: complex
    converged: bool


def batch_levels(model: Model, mj_models, systems, amplitude: float, *, window_periods: int = 4) -> list[BatchLevel]:
    """Seat levels of many variants in one ``mujoco.rollout`` call, each started at its steady state.

    Parameters
    ----------
    model : Model
        Supplies the solver settings, the drive frequency and the dB reference (shared by the variants).
    mj_models : sequence of mujoco.MjModel
        One compiled (or patched, :func:`suv_mj.dynamics.mjcf.patch_model`) model per variant, all the same structure.
    systems : sequence of LinearSystem
        Each variant's linear system, for its steady-state start (:func:`steady_state`).
    amplitude : float
        Peak gas torque (N·m).
    window_periods : int
        Periods per FFT window; two windows are run and must agree within ``solver.tolerance_db``. A variant
        that does not is rerun alone from rest (:func:`harmonic_run`), so no level is reported unconverged.
    """
    import mujoco
    from mujoco import rollout as _rollout

    s = model.solver
    f = model.excitation.frequency
    spp = s.steps_per_period
    dt = 1.0 / (f * spp)
    window = window_periods * spp
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    first = mj_models[0]
    nq, nv = first.nq, first.nv
    states = np.zeros((len(mj_models), mujoco.mj_stateSize(first, spec)))
    for i, (mjm, sys) in enumerate(zip(mj_models, systems)):
        data = mujoco.MjData(mjm)
        mujoco.mj_getState(mjm, data, states[i], spec)
        states[i, 1:1 + nq], states[i, 1 + nq:1 + nq + nv] = steady_state(
            model, amplitude, context=ModelContext(model, sys, mjm))
    ctrl = zoh_samples(amplitude, f, dt, 0, 2 * window)
    mujoco.set_mju_user_warning(_quiet_warning)
    datas = [mujoco.MjData(first) for _ in range(2)]
    _, sens = _rollout.rollout(list(mj_models), datas, states, np.broadcast_to(ctrl[None, :, None],
                                                                             (len(mj_models), 2 * window, 1)).copy())
    adr = first.sensor(mjcf.SEAT_ACCEL).adr[0] + 2
    out = []
    for i, mjm in enumerate(mj_models):
        a = sens[i, :, adr]
        amps = [spectrum.harmonic(a[k * window:(k + 1) * window], window_periods) for k in range(2)]
        lv = [spectrum.level_db(x, model.seat.level_reference) if x else -math.inf for x in amps]
        if np.all(np.isfinite(a)) and abs(lv[1] - lv[0]) < s.tolerance_db:
            out.append(BatchLevel(lv[1], amps[1], True))
        else:  # not settled from the linear start (or diverged): the full run decides
            run = harmonic_run(model, mjm, amplitude)
            out.append(BatchLevel(run.level_db, run.amplitude, run.converged))
    return out


def idle(model: Model, *, context: ModelContext | None = None, **kwargs) -> HarmonicRun:
    """The idle run: the gas torque (eq. 6, 1 %) on the powertrain pitch at 27.7 Hz, from rest.

    The time step is checked against the model's fastest mode first (:func:`check_time_step`). ``context``
    (:class:`suv_mj.analyses.context.AnalysisContext`, or a variant's) supplies the compiled model that runs and
    its linear system; one is built from ``model`` when none is given. ``kwargs`` go to :func:`harmonic_run`.
    """
    ctx = _context(model, context)
    check_time_step(model, context=ctx)
    return harmonic_run(model, ctx.mj_model, gas_torque_amplitude(model.excitation), **kwargs)
