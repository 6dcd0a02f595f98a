"""An engine run-up in MuJoCo's time domain, and order tracking of the seat response along it.

The gas torque is a chirp M(t) = M₀ sin φ(t) whose phase is the integral of the instantaneous order frequency,
φ(t) = 2π ∫₀ᵗ order · N(τ)/60 dτ, with the engine speed N rising linearly from N₀ to N₁ rpm over the run
(eq. 6's amplitude M₀ is kept constant, as in the sweep). The run starts in the steady state of N₀, so no
start-up transient is left to decay.

The seat's order level is tracked with the time-variant discrete Fourier transform (TVDFT) of Blough, Brown and
Vold (“The time variant discrete Fourier transform as an order tracking method”, SAE Technical Paper 972006,
1997): a DFT over a short window whose kernel follows the measured phase, e^{−iφ(t)}, instead of a fixed
frequency. Here the window spans a whole number of order cycles and is a Hann window in phase, so the
conjugate term and neighbouring orders cancel; the samples are weighted by dφ so that the sum is a quadrature
over phase. What remains differs from the frequency-domain curve only through the sweep itself: the response
lags a resonance that is passed quickly (the sweep-rate effect quantified by :func:`rate_study`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .context import AnalysisContext, context_of
from ..dynamics import linear, mjcf, simulate
from ..dynamics.spectrum import level_db
from ..model.excitation import gas_torque_amplitude
from ..model import MAX_TIME_STEPS, Model
from ..model.speed import default_band
from ..util.errors import SuvMjError
from ..util.numbers import fixed, shortest, significant
from ..util.results import save_result

__all__ = ["MAX_DURATION_S", "MIN_DURATION_S", "MIN_TRACK_CYCLES", "RECOMMENDED_RATE_RPM_S", "TRACK_CYCLES",
           "RateStudy", "RunUp", "RunUpError", "RunUpPlan", "chirp_phase", "plan_run_up", "rate_study", "run_up",
           "track_order"]

#: Order cycles per TVDFT window: at 27.7 Hz, 0.58 s. Fewer lets the free response at nearby natural
#: frequencies (25.2 and 28.0 Hz) leak into the order; more smears the level over more speed.
TRACK_CYCLES = 16
#: The sweep rate (rpm/s) recommended for a run-up that reproduces the frequency-domain curve within 0.5 dB
#: over the whole 650-1100 rpm range; chosen from ``scripts/runup_rates.py`` (README, "The idle-speed band").
RECOMMENDED_RATE_RPM_S = 10.0
#: The run-up's length (s), whether given (``--duration``) or derived from the speed range at the recommended
#: rate: the same bounds for both.
MIN_DURATION_S, MAX_DURATION_S = 0.5, 600.0
#: The shortest TVDFT window (order cycles): a run-up too short for :data:`TRACK_CYCLES` twice over tracks with
#: half its cycles, down to this.
MIN_TRACK_CYCLES = 4
#: The chunk of steps simulated at a time: the rollout's full states live for one chunk only.
CHUNK_STEPS = 50_000
#: For the estimate before a run-up starts: steps per second of MuJoCo's RK4 rollout of this model on this
#: project's 2-core machine, quiet (the ``time_domain`` bench group: 4.3e4) and shared (3.2e3 measured for a
#: 10 s run-up at a load of 8).
STEPS_PER_SECOND = (4.0e4, 3.0e3)


def bytes_per_step(model: Model) -> int:
    """Bytes a run-up keeps per step of ``model``: time, speed, 3 seat accelerations and every coordinate for the
    recording; the tracker's phase, weight and demodulated signal."""
    return 8 * (2 + 3 + model.structure.size) + 8 * 4



class RunUpError(SuvMjError, ValueError):
    """A run-up that cannot be run as asked (too long, too many steps, too short to track): one line, exit 2."""


@dataclass(frozen=True)
class RunUpPlan:
    """What a run-up will take, known before it starts: ``duration`` (s), ``dt`` (s), ``steps``, ``cycles`` (the
    TVDFT window), and the estimates ``seconds`` (wall time on a quiet and on a shared machine) and ``bytes``
    (memory)."""

    duration: float
    dt: float
    steps: int
    cycles: int
    seconds: tuple[float, float]
    bytes: int

    def estimate(self) -> str:
        """What it takes, in words: ``990 s simulated: 1.19e+07 steps of 83.3 us, 5 min to 66 min and 2.1 GB``."""
        def wall(t: float) -> str:
            return (f"{significant(t, 2)} s" if t < 90 else f"{significant(t / 60, 2)} min" if t < 5400
                    else f"{significant(t / 3600, 2)} h")

        mem = f"{significant(self.bytes / 1e9, 2)} GB" if self.bytes >= 1e9 else f"{significant(self.bytes / 1e6, 3)} MB"
        return (f"{significant(self.duration, 4)} s simulated: {self.steps:.3g} steps of "
                f"{significant(self.dt * 1e6, 3)} us, {wall(self.seconds[0])} to {wall(self.seconds[1])} and {mem}")


def plan_run_up(model: Model, rpm: Sequence[float], duration: float | None = None, *, cycles: int = TRACK_CYCLES,
                label: str | None = None) -> RunUpPlan:
    """The run-up's length, step, steps and tracking window, checked before any work.

    ``duration`` None: (high − low) / :data:`RECOMMENDED_RATE_RPM_S`. Given or derived, the duration must lie in
    [:data:`MIN_DURATION_S`, :data:`MAX_DURATION_S`], the steps at most :data:`~suv_mj.model.MAX_TIME_STEPS` (the
    limit of every run), and the run must hold two TVDFT windows of at least :data:`MIN_TRACK_CYCLES` cycles.

    Raises
    ------
    RunUpError
        One line naming ``label`` (default ``--duration S`` or, when derived, ``--rpm LOW:HIGH``) with the
        estimate (time, memory) of what was asked.
    """
    if model.excitation.has_orders:  # issue 34: an engine's run-up is a transient of all its orders
        raise RunUpError(f"{model.source}: sweep --time-domain drives the paper's single torque through the motor; this "
                         "model's excitation is its engine's orders: declare the run-up as [transients.<name>] (a "
                         "speed ramp) and run suv-mj transient <name>")
    n0, n1 = float(rpm[0]), float(rpm[1])
    derived = duration is None
    T = (n1 - n0) / RECOMMENDED_RATE_RPM_S if derived else float(duration)
    if label is None:
        label = f"--rpm {n0:g}:{n1:g}" if derived else f"--duration {T:g}"
    how = f" (derived at the recommended {RECOMMENDED_RATE_RPM_S:g} rpm/s)" if derived else ""
    if not math.isfinite(T) or T <= 0:
        raise RunUpError(f"{label}: the run-up's duration must be a number of seconds, "
                         f"{MIN_DURATION_S:g}-{MAX_DURATION_S:g} s")
    f_top = model.excitation.order * max(n0, n1) / 60.0
    dt = 1.0 / (f_top * model.solver.steps_per_period)
    steps = int(math.ceil(T / dt))
    plan = RunUpPlan(T, dt, steps, cycles, tuple(steps / r for r in STEPS_PER_SECOND), steps * bytes_per_step(model))
    fix = "give --duration S or a narrower --rpm" if derived else "give a shorter --duration or a narrower --rpm"
    if T > MAX_DURATION_S:
        raise RunUpError(f"{label}: the run-up{how} lasts {plan.estimate()}; longer than the {MAX_DURATION_S:g} s "
                         f"a run-up may take; {fix}")
    if steps > MAX_TIME_STEPS:
        raise RunUpError(f"{label}: the run-up{how} takes {plan.estimate()}; more than the {MAX_TIME_STEPS:.0e} "
                         f"steps a run may take; {fix} (the step follows the top speed)")
    if T < MIN_DURATION_S * (1 - 1e-12):
        raise RunUpError(f"{label}: choose a run-up of {MIN_DURATION_S:g}-{MAX_DURATION_S:g} s")
    total = model.excitation.order * T * (n0 + n1) / 120.0  # order cycles over the run: φ(T) / 2π
    use = min(cycles, int(total // 2))
    if use < MIN_TRACK_CYCLES:
        need = 2 * MIN_TRACK_CYCLES * 120.0 / (model.excitation.order * (n0 + n1))
        raise RunUpError(f"{label}: the run-up covers {significant(total, 3)} order cycles; tracking needs at least "
                         f"{2 * MIN_TRACK_CYCLES} (--duration {significant(need, 3)} s or more at these speeds)")
    return RunUpPlan(T, dt, steps, use, plan.seconds, plan.bytes)



def chirp_phase(t, rpm: Sequence[float], duration: float, order: float) -> np.ndarray:
    """φ(t) (rad) of the order under a speed rising linearly from ``rpm[0]`` to ``rpm[1]`` over ``duration`` s."""
    t = np.asarray(t, dtype=float)
    n0, n1 = float(rpm[0]), float(rpm[1])
    return 2.0 * math.pi * order / 60.0 * (n0 * t + 0.5 * (n1 - n0) / duration * t**2)


def track_order(signal: np.ndarray, phase: np.ndarray, cycles: int = TRACK_CYCLES, step_cycles: float = 1.0):
    """Complex order amplitude (peak) along a run by the TVDFT (Blough, Brown & Vold 1997).

    Parameters
    ----------
    signal : (n,) array
        The response, sampled at the instants of ``phase``.
    phase : (n,) array
        The order's phase φ (rad) at each sample, increasing.
    cycles : int
        Window length in order cycles (a Hann window in phase).
    step_cycles : float
        Spacing of the window centres, in cycles.

    Returns
    -------
    centre_index : (m,) int array
        The sample nearest each window's centre.
    amplitude : (m,) complex array
        The order's complex peak amplitude there (signal units).
    """
    half = math.pi * cycles
    dphi = np.gradient(phase)  # quadrature weight: the phase each sample covers
    centres = np.arange(phase[0] + half, phase[-1] - half, 2.0 * math.pi * step_cycles)
    lo = np.searchsorted(phase, centres - half)
    hi = np.searchsorted(phase, centres + half)
    z = signal * np.exp(-1j * phase)
    idx, amp = [], []
    for c, a, b in zip(centres, lo, hi):
        x = (phase[a:b] - c) / half
        w = 0.5 * (1.0 + np.cos(math.pi * x)) * dphi[a:b]
        # a sin φ = (e^{iφ} − e^{−iφ}) / 2i: the demodulated mean is A / 2i; report the peak amplitude A·e^{iθ}
        amp.append(2j * np.sum(w * z[a:b]) / np.sum(w))
        idx.append(a + int(np.argmin(np.abs(phase[a:b] - c))))
    return np.array(idx, dtype=int), np.array(amp, dtype=complex)


@dataclass(frozen=True, eq=False)
class RunUp:
    """A MuJoCo run-up and its tracked order level beside the exact frequency-domain level at the same speeds.

    Attributes
    ----------
    rpm_range : (low, high)
        Start and end speed (rpm); ``duration`` (s); ``rate_rpm_s`` = (high − low) / duration.
    time, rpm, frequency_hz : (m,) arrays
        Centre of each tracking window: time (s), engine speed (rpm), order frequency (Hz).
    seat_level_db : (m,) array
        Tracked order level of the seat (dB re 1 µm/s²).
    frequency_domain_db : (m,) array
        The sweep's level at the same speeds (:func:`suv_mj.dynamics.linear.seat_level`).
    band_rpm : (low, high)
        The band over which ``band_error_db`` (max |tracked − frequency domain|) is taken.
    dt : float
        Time step (s); ``cycles`` the TVDFT window in order cycles.
    trace_time, trace_rpm, trace_seat_accel, trace_qpos : arrays
        The run sampled at every step (s, rpm, m/s², joint coordinates), for recordings.
    """

    rpm_range: tuple[float, float]
    duration: float
    time: np.ndarray
    rpm: np.ndarray
    frequency_hz: np.ndarray
    seat_level_db: np.ndarray
    frequency_domain_db: np.ndarray
    band_rpm: tuple[float, float]
    dt: float
    cycles: int
    trace_time: np.ndarray = field(repr=False)
    trace_rpm: np.ndarray = field(repr=False)
    trace_seat_accel: np.ndarray = field(repr=False)
    trace_qpos: np.ndarray = field(repr=False)

    @property
    def rate_rpm_s(self) -> float:
        return (self.rpm_range[1] - self.rpm_range[0]) / self.duration

    @property
    def error_db(self) -> np.ndarray:
        return self.seat_level_db - self.frequency_domain_db

    @property
    def max_error_db(self) -> float:
        """max |tracked − frequency domain| over every tracked speed (dB)."""
        return float(np.max(np.abs(self.error_db)))

    @property
    def band_error_db(self) -> float:
        """max |tracked − frequency domain| over the band's tracked speeds (dB); nan if none lies in it."""
        inside = (self.rpm >= self.band_rpm[0]) & (self.rpm <= self.band_rpm[1])
        return float(np.max(np.abs(self.error_db[inside]))) if inside.any() else float("nan")

    def to_dict(self) -> dict:
        """The ``time_domain`` object of ``suv-mj sweep --time-domain --json``."""
        return {"rpm_range": list(self.rpm_range), "duration_s": self.duration, "rate_rpm_s": self.rate_rpm_s,
                "timestep_s": self.dt, "tracking": f"TVDFT, Hann window of {self.cycles} order cycles",
                "rpm": self.rpm.tolist(), "seat_level_db": self.seat_level_db.tolist(),
                "frequency_domain_db": self.frequency_domain_db.tolist(), "max_error_db": self.max_error_db,
                "band_rpm": list(self.band_rpm),
                "band_error_db": None if math.isnan(self.band_error_db) else self.band_error_db}

    def rows(self) -> list[dict]:
        """``runup.csv``'s rows: time, speed, order frequency, tracked and frequency-domain levels."""
        return [{"time_s": float(t), "rpm": float(r), "frequency_hz": float(f), "tracked_db": float(y),
                 "frequency_domain_db": float(x)}
                for t, r, f, y, x in zip(self.time, self.rpm, self.frequency_hz, self.seat_level_db,
                                         self.frequency_domain_db)]

    def table(self) -> str:
        """The line ``suv-mj sweep --time-domain`` prints under the sweep."""
        band = "" if math.isnan(self.band_error_db) else (
            f", {fixed(self.band_error_db)} dB over {shortest(self.band_rpm[0])}-{shortest(self.band_rpm[1])} rpm")
        return (f"  MuJoCo run-up {shortest(self.rpm_range[0])} -> {shortest(self.rpm_range[1])} rpm in "
                f"{shortest(self.duration)} s ({significant(self.rate_rpm_s, 3)} rpm/s, dt {fixed(self.dt * 1e3, 3)} ms), "
                f"order tracked by TVDFT ({self.cycles} cycles): max |tracked - frequency domain| "
                f"{fixed(self.max_error_db)} dB{band}")

    def plot(self, ax=None):
        """The tracked order level against engine speed beside the frequency-domain level at the same speeds."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(8, 4.5), layout="constrained")
        ax.axvspan(*self.band_rpm, color="0.9", label=f"band {shortest(self.band_rpm[0])}-{shortest(self.band_rpm[1])} rpm")
        ax.plot(self.rpm, self.frequency_domain_db, lw=1.8, label="frequency domain")
        ax.plot(self.rpm, self.seat_level_db, "k.", ms=2.5,
                label=f"MuJoCo run-up, {significant(self.rate_rpm_s, 3)} rpm/s (TVDFT, {self.cycles} cycles)")
        ax.set_xlabel("engine speed (rpm)")
        ax.set_ylabel("seat order level (dB re 1 µm/s²)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        return fig

    def save(self, folder) -> Path:
        """Write ``runup.csv`` (:meth:`rows`), ``runup.json``, ``runup.txt`` and ``runup.png`` into ``folder`` (a path
        or a run folder; :func:`suv_mj.util.results.save_result`). Returns the folder."""
        from ..util.io import csv_text

        return save_result(self, folder, "runup", {"runup.csv": csv_text(self.rows())})


def run_up(model: Model, rpm: Sequence[float] = (650.0, 1100.0), duration: float | None = None, *,
           band: Sequence[float] | None = None, cycles: int = TRACK_CYCLES,
           context: AnalysisContext | None = None, progress=None) -> RunUp:
    """Run the engine up from ``rpm[0]`` to ``rpm[1]`` in MuJoCo and track the seat's order level.

    Parameters
    ----------
    model : Model
        The design; its solver settings give the integrator and the steps per period (at the top speed).
    rpm : (low, high)
        Start and end engine speed (rpm); the speed rises linearly.
    duration : float, optional
        Run time (s); default (high − low) / :data:`RECOMMENDED_RATE_RPM_S`.
    band : (low, high), optional
        Band of ``band_error_db``; default the model's idle speed ± 50 rpm.
    cycles : int
        TVDFT window in order cycles (fewer, down to :data:`MIN_TRACK_CYCLES`, where the run is too short for two).
    context : AnalysisContext, optional
        ``model``'s analyses, if already built: the linear system (the steady-state start and the
        frequency-domain reference) and the compiled model (a copy of it runs, at the run-up's own step).
    progress : callable, optional
        Called as ``progress(steps_done, steps)`` after each chunk of :data:`CHUNK_STEPS` steps.

    Raises
    ------
    RunUpError
        Before anything runs, where :func:`plan_run_up` refuses the size.
    """
    import copy

    import mujoco


    n0, n1 = float(rpm[0]), float(rpm[1])
    plan = plan_run_up(model, (n0, n1), duration, cycles=cycles)
    duration, dt, n, cycles = plan.duration, plan.dt, plan.steps, plan.cycles
    order = model.excitation.order
    ctx = context_of(model, context)
    sys = ctx.system
    mjm = copy.copy(ctx.mj_model)  # the step is set below: the context's compiled model stays as it is
    lam = linear.fastest_decay_or_oscillation(ctx.time_domain_system)  # a realised mount's nodes included
    if lam * dt > simulate.STABLE_STEP[model.solver.integrator]:
        raise simulate.TimeStepError(f"run-up: dt = {significant(dt, 3)} s is unstable for the fastest mode; "
                                     "raise solver.steps_per_period")
    mjm.opt.timestep = dt
    t = np.arange(n) * dt
    amp = gas_torque_amplitude(model.excitation)
    data = mujoco.MjData(mjm)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(mjm, spec))
    mujoco.mj_getState(mjm, data, state, spec)
    nq, nv = mjm.nq, mjm.nv
    state[1:1 + nq], state[1 + nq:1 + nq + nv] = simulate.steady_state(model, amp, order * n0 / 60.0, context=ctx)
    adr = mjm.sensor(mjcf.SEAT_ACCEL).adr[0]
    accel, qpos = np.empty((n, 3)), np.empty((n, nq))
    # Chunk by chunk, so that the rollout's full states (every field of MuJoCo's state at every step) never
    # exist for the whole run: what is kept is the seat's acceleration and the coordinates, per step.
    for start in range(0, n, CHUNK_STEPS):
        k = np.arange(start, min(n, start + CHUNK_STEPS))
        # MuJoCo holds each control over its step: the midpoint sample with the hold's gain undone at the
        # instantaneous frequency gives the continuous chirp's fundamental (see simulate.zoh_samples).
        mid = (k + 0.5) * dt
        f_mid = order / 60.0 * (n0 + (n1 - n0) * mid / duration)
        ctrl = amp * np.sin(chirp_phase(mid, (n0, n1), duration, order)) / np.sinc(f_mid * dt)
        states, sens = simulate.rollout(mjm, data, state, ctrl)
        if not np.all(np.isfinite(sens)):
            raise simulate.DivergedError("run-up: the simulated state is not finite")
        accel[k] = sens[:, adr:adr + 3]
        qpos[k[0]] = state[1:1 + nq]  # at the start of each step
        qpos[k[1:]] = states[:-1, 1:1 + nq]
        state = states[-1].copy()
        del states, sens
        if progress is not None:
            progress(int(k[-1]) + 1, n)
    if nq > model.structure.size:  # a realised characteristic's nodes sit among the coordinates
        qpos = qpos[:, mjcf.coordinate_columns(mjm, model)]
    idx, a = track_order(accel[:, 2], chirp_phase(t, (n0, n1), duration, order), cycles)
    speed = n0 + (n1 - n0) * t / duration
    level = level_db(a, model.seat.level_reference)
    band = default_band(model) if band is None else (float(band[0]), float(band[1]))
    return RunUp((n0, n1), duration, t[idx], speed[idx], order * speed[idx] / 60.0, level,
                 linear.seat_level(model, sys, rpm=speed[idx])[0], band, dt, cycles, t, speed, accel, qpos)


@dataclass(frozen=True)
class RateStudy:
    """Run-up error against sweep rate: max |tracked − frequency domain| (dB) over the range and the band.

    ``agree_below_rpm_s``: the rate (rpm/s, log-interpolated) below which the full-range error stays within
    ``tolerance_db``; None if no tested rate reaches it.
    """

    rpm_range: tuple[float, float]
    band_rpm: tuple[float, float]
    rates_rpm_s: tuple[float, ...]
    max_error_db: tuple[float, ...]
    band_error_db: tuple[float, ...]
    tolerance_db: float
    agree_below_rpm_s: float | None

    def to_dict(self) -> dict:
        """The rate study as ``scripts/runup_rates.py --json`` prints it."""
        return {"rpm_range": list(self.rpm_range), "band_rpm": list(self.band_rpm), "rates_rpm_s": list(self.rates_rpm_s),
                "max_error_db": list(self.max_error_db), "band_error_db": list(self.band_error_db),
                "tolerance_db": self.tolerance_db, "agree_below_rpm_s": self.agree_below_rpm_s}

    def table(self) -> str:
        """The error (dB) at each sweep rate, over the whole range and over the band."""
        lines = [f"run-up {shortest(self.rpm_range[0])}-{shortest(self.rpm_range[1])} rpm: max |tracked - frequency "
                 "domain| (dB)",
                 f"{'rate rpm/s':>11s} {'whole range':>12s} "
                 f"{'band ' + '-'.join(shortest(b) for b in self.band_rpm):>14s}"]
        lines += [f"{significant(r, 3):>11s} {fixed(e, 3):>12s} {fixed(b, 3):>14s}"
                  for r, e, b in zip(self.rates_rpm_s, self.max_error_db, self.band_error_db)]
        if self.agree_below_rpm_s is not None:
            lines.append(f"agreement within {self.tolerance_db} dB over the whole range below about "
                         f"{significant(self.agree_below_rpm_s, 3)} rpm/s")
        return "\n".join(lines)

    def plot(self, ax=None):
        """The run-up's error (dB) against the sweep rate (rpm/s), over the whole range and over the band."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(6, 4), layout="constrained")
        ax.loglog(self.rates_rpm_s, self.max_error_db, "o-", label="whole range")
        ax.loglog(self.rates_rpm_s, self.band_error_db, "s--",
                  label=f"band {shortest(self.band_rpm[0])}-{shortest(self.band_rpm[1])} rpm")
        ax.axhline(self.tolerance_db, color="0.4", lw=0.8, ls=":")
        ax.set_xlabel("sweep rate (rpm/s)")
        ax.set_ylabel("max |tracked - frequency domain| (dB)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        return fig

    def save(self, folder) -> Path:
        """Write ``runup_rates.json``, ``runup_rates.txt`` and ``runup_rates.png`` into ``folder`` (a path or a run
        folder; :func:`suv_mj.util.results.save_result`). Returns the folder."""
        return save_result(self, folder, "runup_rates")


def rate_study(model: Model, rates: Sequence[float] = (5, 10, 20, 50, 100, 200, 500), *,
               rpm: Sequence[float] = (650.0, 1100.0), band: Sequence[float] | None = None,
               tolerance_db: float = 0.5) -> RateStudy:
    """Run-ups at several sweep rates (rpm/s): the sweep-rate effect and the rate where it falls within tolerance.

    Parameters
    ----------
    model : Model
        The design.
    rates : sequence of float
        Sweep rates (rpm/s), each one run-up over ``rpm``.
    rpm : (low, high)
        Speed range (rpm).
    band : (low, high), optional
        The idle-speed band; default idle ± 50 rpm.
    tolerance_db : float
        The agreement asked for (dB).
    """
    ctx = AnalysisContext(model)
    rates = tuple(sorted(float(r) for r in rates))
    runs = [run_up(model, rpm, (rpm[1] - rpm[0]) / r, band=band, context=ctx) for r in rates]
    err = tuple(r.max_error_db for r in runs)
    below = None
    for k in range(len(rates) - 1):
        if err[k] <= tolerance_db < err[k + 1]:
            x = np.log([rates[k], rates[k + 1]])
            y = np.log([err[k], err[k + 1]])
            below = float(np.exp(x[0] + (math.log(tolerance_db) - y[0]) * (x[1] - x[0]) / (y[1] - y[0])))
            break
    else:
        if err and err[-1] <= tolerance_db:
            below = rates[-1]
    return RateStudy((float(rpm[0]), float(rpm[1])), runs[0].band_rpm, rates, err,
                     tuple(r.band_error_db for r in runs), tolerance_db, below)
