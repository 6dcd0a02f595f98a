"""Time-domain runs of a model's engine orders (issue 34) in MuJoCo: the steady idle with every order kept, and the
transients, through ``mujoco.rollout`` with applied forces as its per-step controls.

The engine's wrench acts on its body through ``xfrc_applied`` (force and moment about the mass centre, global
axes), each component on its coordinate through ``qfrc_applied``; the model's motor stays at zero and its MJCF is
the model's own (only the compiled copy's time step changes). The step is chosen from the highest order kept: a
whole number of steps per 720° cycle, ``excitation.steps_per_order_period`` (24) per period of
``excitation.max_order`` (:func:`order_timestep`), so that every order falls on a bin of a window of whole cycles.

At a steady speed each order's controls are sampled at the steps' midpoints and divided by sinc(ωh/2)
(:func:`~suv_mj.dynamics.drive.hold_corrected`: MuJoCo's zero-order hold undone exactly, per order); with a
cyclic irregularity, a wander or a transient the wrench is computed in time from the crank's angle, speed and
acceleration at the midpoints and pre-emphasised by three taps (:func:`~suv_mj.dynamics.drive.hold_compensate`).
The steady run starts from the frequency domain's steady state and goes on window by window (whole cycles) until
the main order's vertical level of two windows agrees within ``solver.tolerance_db``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import drive, mjcf, orders, spectrum
from .context import ModelContext
from ..model import Model, ModelError
from ..model.engine import CYCLE
from ..util.numbers import fixed, significant

__all__ = ["OrderRun", "TransientRun", "batch_main_levels", "batch_orders", "main_level", "order_model",
           "order_timestep", "run_orders", "steady_order_start", "transient_run"]


def order_timestep(model: Model, speed: float | None = None) -> tuple[float, int]:
    """(dt s, steps per 720° cycle) at the crank ``speed`` (rad/s; default 2π·``excitation.frequency``/order):
    ⌈``steps_per_order_period`` × 2 × ``max_order``⌉ steps a cycle."""
    ex = model.excitation
    w = 2 * math.pi * ex.frequency / ex.order if speed is None else float(speed)
    n = int(math.ceil(ex.steps_per_order_period * 2 * ex.max_order - 1e-9))
    return CYCLE / w / n, n


def order_model(mj_model, dt: float):
    """A copy of the compiled ``mj_model`` with the time step ``dt`` (its MJCF, integrator and parts unchanged)."""
    m = copy.copy(mj_model)
    m.opt.timestep = dt
    return m


def _check_step(model: Model, system, dt: float) -> None:
    from . import linear
    from .simulate import STABLE_STEP

    lam = linear.fastest_decay_or_oscillation(system)
    limit = STABLE_STEP[model.solver.integrator]
    if lam * dt > limit:
        ex = model.excitation
        need = math.ceil(lam * ex.steps_per_order_period * dt / limit)
        raise ModelError(f"{model.source}: excitation.steps_per_order_period: {ex.steps_per_order_period} steps a "
                         f"period of order {ex.max_order:g} (dt = {significant(dt, 3)} s) is unstable with "
                         f"{model.solver.integrator} for the fastest mode (|λ| = {significant(lam, 4)} rad/s); use "
                         f"at least {need}")


def _quiet(message: str) -> None:
    """MuJoCo's warnings would print to stderr; a diverged state is detected here instead."""


class _Controls:
    """The per-step control rows of ``qfrc_applied`` (nv) and ``xfrc_applied`` (6·nbody) for a model's drive."""

    def __init__(self, model: Model, mjm, system):
        import mujoco

        ex = model.excitation
        self.spec = mujoco.mjtState.mjSTATE_QFRC_APPLIED | mujoco.mjtState.mjSTATE_XFRC_APPLIED
        self.nv, self.nbody = mjm.nv, mjm.nbody
        self.engine = ex.engine
        self.body = mjm.body(ex.engine.body).id if ex.engine is not None else None
        self.components = ex.components
        self.dofs = [int(mjm.joint(c.coordinate).dofadr[0]) for c in ex.components]  # MuJoCo's own dof of each

    def rows(self, wrench: np.ndarray | None, components: np.ndarray | None) -> np.ndarray:
        """(n, nv + 6·nbody) rows of ``wrench`` (n, 6: force, moment about the body's mass centre) and the
        components' values (n, nc)."""
        n = len(wrench) if wrench is not None else len(components)
        out = np.zeros((n, self.nv + 6 * self.nbody))
        if wrench is not None and self.body is not None:
            out[:, self.nv + 6 * self.body: self.nv + 6 * self.body + 6] = wrench
        if components is not None:
            for j, dof in enumerate(self.dofs):
                out[:, dof] += components[:, j]
        return out

    def from_orders(self, d: orders.OrderDrive, dt: float, start: int, count: int) -> np.ndarray:
        """Rows of every order of ``d`` at a steady speed, each order's hold undone exactly."""
        u = drive.hold_corrected(d.frequency_hz, d.coefficients, dt, start, count)  # (count, m)
        six = 6 if self.engine is not None else 0
        return self.rows(u[:, :6] if six else None, u[:, six:] if self.components else None)

    def in_time(self, theta, omega, alpha, scale=1.0, load=None) -> np.ndarray:
        """Rows from the crank's motion at the steps' midpoints (extended by one step each side), pre-emphasised
        against the hold; ``scale``/``load`` as :meth:`suv_mj.model.drive_parts.EngineDrive.wrench`."""
        parts = []
        if self.engine is not None:
            f, m = self.engine.wrench(theta, omega, alpha, scale=scale, load=load)
            parts.append(np.hstack([f, m]))
        if self.components:
            parts.append(np.column_stack([c.amplitude * np.cos(c.order * np.asarray(theta) + c.phase)
                                          for c in self.components]))
        u = drive.hold_compensate(np.hstack(parts))[1:-1]
        six = 6 if self.engine is not None else 0
        return self.rows(u[:, :6] if six else None, u[:, six:] if self.components else None)


def steady_order_start(d: orders.OrderDrive, system) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) at t = 0 of the steady response to every order of ``d``: q(0) = Σ Re q̂_k,
    v(0) = Σ Re(iω_k q̂_k), q̂_k = Z(ω_k)⁻¹ Q_k."""
    from .linear import dynamic_stiffness

    q = d.forces(system)
    f = np.asarray(d.frequency_hz, dtype=float)
    q_hat = np.linalg.solve(dynamic_stiffness(system.M, system.K, system.C, f), q[..., None])[..., 0]
    return q_hat.real.sum(axis=0), (1j * 2 * np.pi * f[:, None] * q_hat).real.sum(axis=0)


class _Roller:
    """One trajectory rolled out chunk by chunk: the state carried on, qpos/qvel at each step's start kept."""

    def __init__(self, mjm, initial: tuple[np.ndarray, np.ndarray] | None, spec: int):
        import mujoco

        self.mjm, self.spec = mjm, spec
        self.data = mujoco.MjData(mjm)
        full = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state = np.empty(mujoco.mj_stateSize(mjm, full))
        mujoco.mj_getState(mjm, self.data, self.state, full)
        self.nq, self.nv = mjm.nq, mjm.nv
        if initial is not None:
            self.state[1:1 + self.nq], self.state[1 + self.nq:1 + self.nq + self.nv] = initial
        self.steps = 0

    def step(self, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(qpos, qvel, sensordata) at the start of each of the ``len(controls)`` steps."""
        import mujoco
        from mujoco import rollout

        mujoco.set_mju_user_warning(_quiet)
        states, sens = rollout.rollout(self.mjm, self.data, self.state[None], controls[None], control_spec=self.spec)
        states, sens = states[0], sens[0]
        nq, nv = self.nq, self.nv
        qpos = np.vstack([self.state[1:1 + nq], states[:-1, 1:1 + nq]])
        qvel = np.vstack([self.state[1 + nq:1 + nq + nv], states[:-1, 1 + nq:1 + nq + nv]])
        self.steps += len(controls)
        if not (np.all(np.isfinite(states)) and np.all(np.isfinite(sens))) or np.max(np.abs(qpos)) > 1.0:
            from .simulate import DivergedError

            raise DivergedError(f"the simulation diverged (a coordinate beyond 1 m or 1 rad, or not finite) by "
                                f"t = {fixed(self.steps * self.mjm.opt.timestep, 3)} s; raise "
                                "excitation.steps_per_order_period")
        self.state = states[-1].copy()
        return qpos, qvel, sens


@dataclass(frozen=True, eq=False)
class OrderRun:
    """A steady idle run with every order kept (:func:`run_orders`).

    Attributes
    ----------
    time : (n,) s at the start of each step; dt : s; steps_per_cycle : steps of one 720° cycle;
    warmup : steps at the start left out of every analysis (the start-up from the linear estimate).
    seat_accel : (n, 3) m/s² the seat accelerometer (site frame, global at rest); qpos, qvel : (n, nq), (n, nv).
    drive : (n,) the generalised force on the drive coordinate (N·m or N) at each step's midpoint.
    speed : (n,) rad/s the crank's speed at each step's midpoint.
    orders : (K,) the orders kept; frequency_hz : (K,) at the mean speed; window_cycles : cycles per window.
    seat_orders : (K, 3) complex m/s² each order's seat acceleration over the last window (exact bins when the
        speed is periodic, from the Hann spectrum otherwise); window_db : the main order's vertical level of each
        window; converged, message; periodic : the motion is periodic over a cycle (steady or cyclic speed).
    """

    time: np.ndarray
    dt: float
    steps_per_cycle: int
    warmup: int
    seat_accel: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    drive: np.ndarray
    speed: np.ndarray
    orders: np.ndarray
    frequency_hz: np.ndarray
    window_cycles: int
    seat_orders: np.ndarray
    window_db: tuple[float, ...]
    converged: bool
    message: str
    periodic: bool = True

    @property
    def duration(self) -> float:
        return len(self.time) * self.dt

    @property
    def window(self) -> slice:
        """The steps of the last window (whole cycles)."""
        n = self.window_cycles * self.steps_per_cycle
        return slice(len(self.time) - n, len(self.time))

    @property
    def record(self) -> slice:
        """The steps analysed as the record (after the warm-up: whole cycles)."""
        return slice(self.warmup, len(self.time))

    def point_orders(self, jacobian: np.ndarray) -> np.ndarray:
        """(K, 3) complex m/s² of each order at the point whose displacement rows are ``jacobian`` (3, n), over the
        last window: −ω_k² times the bins of its displacement J·q (exact per order for a periodic motion)."""
        q = self.qpos[self.window] @ np.asarray(jacobian).T
        bins = np.rint(2 * self.orders * self.window_cycles).astype(int)
        return -((2 * np.pi * self.frequency_hz) ** 2)[:, None] * spectrum.bin_amplitudes(q - q.mean(axis=0), bins)

    def point_accel(self, jacobian: np.ndarray) -> np.ndarray:
        """(n, 3) m/s² at the point of ``jacobian`` (3, n): J·Δv/Δt between the steps' starts (centred; each end
        repeats its neighbour), the record's acceleration history in three axes."""
        v = self.qvel @ np.asarray(jacobian).T
        a = np.gradient(v, self.dt, axis=0)
        return a


def _window_orders(accel: np.ndarray, orders: np.ndarray, cycles: int, periodic: bool, dt: float,
                   frequency_hz: np.ndarray) -> np.ndarray:
    if periodic:
        return spectrum.bin_amplitudes(accel, np.rint(2 * orders * cycles).astype(int))
    ls = spectrum.linear_spectrum(accel, dt)
    return np.array([ls.tone_amplitude(f) for f in frequency_hz]).astype(complex)


def run_orders(model: Model, *, context: ModelContext | None = None, max_duration: float | None = None,
               window_cycles: int | None = None, warmup_cycles: int = 1, min_windows: int = 2,
               progress: Callable[[float, float], None] | None = None, converge: bool = True) -> OrderRun:
    """The steady idle of ``model``'s orders in MuJoCo (module docstring): from the frequency domain's steady state,
    window by window, until the main order's vertical level settles.

    Parameters
    ----------
    model : Model
        A model whose excitation declares components or an engine (:attr:`~suv_mj.model.Excitation.has_orders`).
    context : ModelContext, optional
        Its compiled model and linear system (built when not given).
    max_duration : float, optional
        Simulated seconds at most (default ``solver.max_duration``).
    window_cycles : int, optional
        720° cycles per FFT window (default the cycles nearest ``solver.window_periods`` periods of the main
        order, at least one).
    warmup_cycles : int
        Cycles before the first window (a start from the linear estimate leaves a small transient).
    min_windows : int
        Windows run before convergence is judged (two: the levels of two windows are compared).
    progress : callable, optional
        Called with (simulated s, max s) after each window.
    converge : bool
        Stop once two windows agree (default); False: run every window ``max_duration`` holds (a fixed length).
    """
    ex = model.excitation
    if not ex.has_orders:
        raise ValueError("run_orders: the model's excitation declares no components and no engine")
    ctx = ModelContext(model) if context is None else context
    system = ctx.time_domain_system  # in MuJoCo's own joints: a realised mount's nodes among the coordinates
    dt, per_cycle = order_timestep(model)
    _check_step(model, system, dt)
    mjm = order_model(ctx.mj_model, dt)
    d = orders.order_drive(model, system)
    speed = 2 * math.pi * ex.frequency / ex.order
    cyclic = None
    sp = ex.speed
    if sp is not None and not sp.periodic:
        raise ModelError(f"{model.source}: excitation.speed: a wander or a speed table is not a steady idle; run it "
                         "as a transient (suv-mj transient) or drop it for the idle")
    if sp is not None and sp.cyclic:
        from ..model.crank_speed import cyclic_speed

        e = ex.engine
        cyclic = cyclic_speed(e.spec, e.pressure, speed, inertia=sp.crank_inertia, irregularity=sp.irregularity,
                              exact=e.exact)
    cycles = window_cycles or max(1, int(round(model.solver.window_periods / (2 * ex.order))))
    window = cycles * per_cycle
    limit = max_duration or model.solver.max_duration
    max_windows = max(min_windows, int(round(limit / dt - warmup_cycles * per_cycle) // window))
    controls = _Controls(model, mjm, system)
    roller = _Roller(mjm, steady_order_start(d, system), controls.spec)
    chunks = {"qpos": [], "qvel": [], "accel": [], "drive": [], "speed": []}
    adr = mjm.sensor(mjcf.SEAT_ACCEL).adr[0]
    drive_col = system.dof_names.index(ex.drive)
    main = d.at(ex.order)
    levels: list[float] = []
    converged = False
    orders_amp = None

    def advance(count: int) -> None:
        start = roller.steps
        if cyclic is None:
            u = controls.from_orders(d, dt, start, count)
            w = np.full(count, speed)
        else:
            t = (start + np.arange(-1, count + 1) + 0.5) * dt
            theta = cyclic.angle_at(t)
            w = cyclic.at_angle(theta, cyclic.speed)
            u = controls.in_time(theta, w, cyclic.at_angle(theta, cyclic.acceleration))
            w = w[1:-1]
        qpos, qvel, sens = roller.step(u)
        chunks["qpos"].append(qpos)
        chunks["qvel"].append(qvel)
        chunks["accel"].append(sens[:, adr:adr + 3])
        chunks["drive"].append(_generalised(u, controls, system)[:, drive_col])
        chunks["speed"].append(w)

    advance(warmup_cycles * per_cycle)
    for k in range(max_windows):
        advance(window)
        a = chunks["accel"][-1]
        orders_amp = _window_orders(a, d.orders, cycles, True, dt, d.frequency_hz)
        z = orders_amp[main, 2]
        levels.append(spectrum.level_db(z, model.seat.level_reference) if z != 0 else -math.inf)
        if progress is not None:
            progress(roller.steps * dt, limit)
        if k + 1 >= min_windows and abs(levels[-1] - levels[-2]) < model.solver.tolerance_db:
            converged = True
            if converge:
                break
    n = roller.steps
    if converged:
        message = f"converged after {fixed(n * dt)} s ({len(levels)} windows of {cycles} cycles)"
    else:
        message = (f"NOT converged after {fixed(n * dt)} s: the last two windows differ by "
                   f"{fixed(abs(levels[-1] - levels[-2]), 3)} dB (tolerance {model.solver.tolerance_db} dB); raise "
                   "solver.max_duration")
    cols = mjcf.coordinate_columns(mjm, model)  # the model's coordinates, without the realisations' nodes
    return OrderRun(np.arange(n) * dt, dt, per_cycle, warmup_cycles * per_cycle, np.vstack(chunks["accel"]),
                    np.vstack(chunks["qpos"])[:, cols], np.vstack(chunks["qvel"])[:, cols],
                    np.concatenate(chunks["drive"]),
                    np.concatenate(chunks["speed"]), d.orders, np.asarray(d.frequency_hz, dtype=float), cycles,
                    orders_amp, tuple(levels), converged, message, True)


def _generalised(rows: np.ndarray, controls: _Controls, system) -> np.ndarray:
    """(n, nv) the generalised forces of control ``rows``: qfrc_applied plus J_pᵀF + J_rᵀM of the wrench."""
    q = rows[:, :controls.nv].copy()
    if controls.body is not None:
        w = rows[:, controls.nv + 6 * controls.body: controls.nv + 6 * controls.body + 6]
        jp, jr = system.body_jacobians[controls.engine.body]
        q += w[:, :3] @ jp + w[:, 3:] @ jr
    return q


@dataclass(frozen=True, eq=False)
class TransientRun:
    """A transient in MuJoCo (:func:`transient_run`): ``time`` (n,) s, ``dt``, ``seat_accel`` (n, 3) m/s², ``qpos``,
    ``qvel``, the crank's ``speed`` (n,) rad/s and the engine's mean ``torque`` (n,) N·m at the steps' midpoints,
    ``drive`` (n,) the generalised force on the drive coordinate, ``start``: how it started ("rest" or "steady idle
    at … rpm")."""

    name: str
    time: np.ndarray
    dt: float
    seat_accel: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    speed: np.ndarray
    torque: np.ndarray
    drive: np.ndarray
    start: str

    @property
    def duration(self) -> float:
        return len(self.time) * self.dt


def transient_run(model: Model, transient, *, context: ModelContext | None = None, chunk_steps: int = 4096,
                  progress: Callable[[float, float], None] | None = None, resume: dict | None = None,
                  checkpoint: Callable[[dict], None] | None = None) -> TransientRun:
    """``transient`` (a :class:`~suv_mj.model.drive_parts.Transient`) in MuJoCo: the crank's speed and mean torque
    from its profiles (linear between points), the engine's wrench in time, chunk by chunk.

    Parameters
    ----------
    model : Model
        A model that declares an engine.
    transient : Transient
        The profiles (``time`` s, ``speed`` rad/s, ``torque`` N·m; a NaN torque is the idle's mean gas torque).
    context : ModelContext, optional
        Its compiled model and linear system.
    chunk_steps : int
        Steps per rollout call (each chunk reported to ``progress`` and ``checkpoint``).
    progress : callable, optional
        Called with (simulated s, duration s) after each chunk.
    resume : dict, optional
        A checkpoint written before (its ``state`` and the histories so far): the run goes on from it.
    checkpoint : callable, optional
        Called with the checkpoint dict after each chunk (the run folder saves it as it goes).
    """
    from ..model.crank_speed import crank_motion

    ex = model.excitation
    e = ex.engine
    if e is None:
        raise ModelError(f"{model.source}: transient {transient.name}: the model declares no engine "
                         "([excitation.engine]); a transient runs the engine's speed and torque profiles")
    ctx = ModelContext(model) if context is None else context
    system = ctx.time_domain_system  # in MuJoCo's own joints: a realised mount's nodes among the coordinates
    top = float(np.max(transient.speed))
    dt, _ = order_timestep(model, max(top, 1e-3))
    _check_step(model, system, dt)
    mjm = order_model(ctx.mj_model, dt)
    n = int(math.ceil(transient.duration / dt))
    t = (np.arange(-1, n + 1) + 0.5) * dt  # step midpoints, one beyond each end (the hold's pre-emphasis)
    # The profile's mean speed alone: the cyclic irregularity's quasi-static scaling (its angle swing grows as
    # 1/ω̄²) fails at cranking and run-down speeds, where it would turn the crank backwards.
    mean = np.interp(t, transient.time, transient.speed)
    motion = crank_motion(t, np.clip(mean, 0.0, None))
    torque = np.interp(t, transient.time, np.where(np.isnan(transient.torque), e.mean_gas_torque, transient.torque))
    t0 = e.mean_gas_torque
    scale = np.clip(torque / t0, 0.0, None) if t0 > 0 else np.ones_like(torque)
    controls = _Controls(model, mjm, system)
    rows = controls.in_time(motion.angle, motion.speed, motion.acceleration, scale=scale, load=torque)
    start_speed = float(transient.speed[0])
    if start_speed > 0:
        rpm = start_speed * 60 / (2 * math.pi)
        initial = steady_order_start(orders.order_drive(model, system, rpm=rpm), system)
        start = f"steady idle at {fixed(rpm, 0)} rpm (frequency domain)"
    else:
        initial, start = None, "rest"
    roller = _Roller(mjm, initial, controls.spec)
    out = {"qpos": [], "qvel": [], "accel": []}
    done = 0
    if resume is not None:
        roller.state = np.asarray(resume["state"], dtype=float).copy()
        roller.steps = done = int(resume["steps"])
        for key in out:
            out[key].append(np.asarray(resume[key], dtype=float))
    adr = mjm.sensor(mjcf.SEAT_ACCEL).adr[0]
    while done < n:
        count = min(chunk_steps, n - done)
        qpos, qvel, sens = roller.step(rows[done:done + count])
        out["qpos"].append(qpos)
        out["qvel"].append(qvel)
        out["accel"].append(sens[:, adr:adr + 3])
        done += count
        if checkpoint is not None:
            checkpoint({"state": roller.state, "steps": done, **{k: np.vstack(v) for k, v in out.items()}})
        if progress is not None:
            progress(done * dt, n * dt)
    drive_col = system.dof_names.index(ex.drive)
    cols = mjcf.coordinate_columns(mjm, model)  # the model's coordinates, without the realisations' nodes
    return TransientRun(transient.name, np.arange(n) * dt, dt, np.vstack(out["accel"]),
                        np.vstack(out["qpos"])[:, cols], np.vstack(out["qvel"])[:, cols], motion.speed[1:-1],
                        torque[1:-1],
                        _generalised(rows, controls, system)[:, drive_col], start)


def batch_orders(model, mj_models, systems, *, window_cycles: int = 2, warmup_cycles: int = 1, threads: int = 2,
                 ) -> np.ndarray:
    """(D, K, 3) complex m/s²: each design's seat acceleration per order over a window of whole cycles, all designs
    in one ``mujoco.rollout`` call on ``threads`` threads, each started at its own frequency-domain steady state.

    Parameters
    ----------
    model : Model
        (or anything with its ``excitation``, ``solver`` and ``source``): the drive every design shares.
    mj_models : sequence of mujoco.MjModel
        One compiled (or patched) model per design, the same structure, time step :func:`order_timestep`'s.
    systems : sequence of LinearSystem
        Each design's linear system (its steady start; the first one's Jacobians map the drive).
    window_cycles, warmup_cycles : int
        720° cycles analysed, after the ones let settle.
    threads : int
        MjData instances, one per rollout thread.
    """
    import mujoco
    from mujoco import rollout

    first = mj_models[0]
    base = systems[0]
    d = orders.order_drive(model, base)
    dt, per_cycle = order_timestep(model)
    if not math.isclose(first.opt.timestep, dt, rel_tol=1e-9):
        raise ValueError(f"mj_models' time step {first.opt.timestep} s is not the orders' {dt} s (order_model)")
    controls = _Controls(model, first, base)
    n = (warmup_cycles + window_cycles) * per_cycle
    if model.excitation.speed is not None and model.excitation.speed.cyclic:
        from ..model.crank_speed import cyclic_speed

        e, sp = model.excitation.engine, model.excitation.speed
        cyc = cyclic_speed(e.spec, e.pressure, 2 * math.pi * model.excitation.frequency / model.excitation.order,
                           inertia=sp.crank_inertia, irregularity=sp.irregularity, exact=e.exact)
        t = (np.arange(-1, n + 1) + 0.5) * dt
        theta = cyc.angle_at(t)
        u = controls.in_time(theta, cyc.at_angle(theta, cyc.speed), cyc.at_angle(theta, cyc.acceleration))
    else:
        u = controls.from_orders(d, dt, 0, n)
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    states = np.zeros((len(mj_models), mujoco.mj_stateSize(first, full)))
    nq, nv = first.nq, first.nv
    cols = mjcf.coordinate_columns(first, model) if nq != len(base.M) else slice(None)
    for i, (mjm, sys_) in enumerate(zip(mj_models, systems)):
        mujoco.mj_getState(mjm, mujoco.MjData(mjm), states[i], full)
        q, v = steady_order_start(d, sys_)
        # a realised mount's nodes start at rest (the coordinates at their steady state): the warm-up cycles let
        # the small start-up transient settle
        states[i, 1:1 + nq][cols], states[i, 1 + nq:1 + nq + nv][cols] = q, v
    mujoco.set_mju_user_warning(_quiet)
    datas = [mujoco.MjData(first) for _ in range(max(1, int(threads)))]
    _, sens = rollout.rollout(list(mj_models), datas, states, u[None], control_spec=controls.spec)
    adr = first.sensor(mjcf.SEAT_ACCEL).adr[0]
    window = sens[:, warmup_cycles * per_cycle:, adr:adr + 3]
    if not np.all(np.isfinite(window)):
        from .simulate import DivergedError

        raise DivergedError("a design's time-domain run diverged (not finite); raise excitation.steps_per_order_period")
    bins = np.rint(2 * d.orders * window_cycles).astype(int)
    return np.moveaxis(spectrum.bin_amplitudes(np.moveaxis(window, 1, 0), bins), 0, 1)


def batch_main_levels(model, mj_models, systems, *, threads: int = 2) -> list:
    """Each design's time-domain level of the main order at the seat (vertical), all in one rollout: an engine's
    every order (:func:`batch_orders`, the copies' time step set to the orders'), or the paper's drive through the
    motor (:func:`suv_mj.dynamics.simulate.batch_levels`); a list of :class:`~suv_mj.dynamics.simulate.BatchLevel`."""
    from . import simulate

    ex = model.excitation
    if not ex.has_orders:
        from ..model.excitation import gas_torque_amplitude

        return simulate.batch_levels(model, mj_models, systems, gas_torque_amplitude(ex))
    dt, _ = order_timestep(model)
    td = batch_orders(model, [order_model(m, dt) for m in mj_models], systems, threads=threads)
    k = orders.order_drive(model, systems[0]).at(ex.order)
    ref = model.seat.level_reference
    return [simulate.BatchLevel(spectrum.level_db(a, ref), complex(a), True) for a in td[:, k, 2]]


def main_level(model: Model, context: ModelContext | None = None):
    """The main order's time-domain seat level of one model: :func:`run_orders` for an engine (from its steady
    state, until it settles), :func:`suv_mj.dynamics.simulate.idle` for the paper's drive (from rest); a
    :class:`~suv_mj.dynamics.simulate.BatchLevel`."""
    from . import simulate

    if not model.excitation.has_orders:
        run = simulate.idle(model, context=context)
        return simulate.BatchLevel(run.level_db, run.amplitude, run.converged)
    run = run_orders(model, context=context)
    k = int(np.flatnonzero(np.isclose(run.orders, model.excitation.order))[0])
    a = complex(run.seat_orders[k, 2])
    return simulate.BatchLevel(spectrum.level_db(a, model.seat.level_reference), a, run.converged)
