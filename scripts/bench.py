"""Benchmarks: medians of repeated runs, each with its ratio to a baseline run in the same process.

    uv run python scripts/bench.py [--json] [--repeat N] [--only NAME ...]

Each benchmark returns rows of (name, median seconds, baseline name or None, extra dict). A ratio is
always against a baseline measured in this same process on the same model, never against a number
from another run or another machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from typing import Callable

import numpy as np

from suv_mj.paper.bench_report import (
    BENCH_PATH, FAST_PATH_TOLERANCE_DB, STEPS_PER_PERIOD_CANDIDATES, STEPS_PER_PERIOD_TOLERANCE_DB,
    fast_path_agreement, refresh_readme, steps_per_period_error,
)
from suv_mj.util.numbers import signed

BENCHES: dict[str, Callable] = {}
#: Claims (accuracy, not timing) the running bench adds beside its table; the tests recompute each.
CLAIMS: list[str] = []


def bench(fn: Callable) -> Callable:
    BENCHES[fn.__name__] = fn
    return fn


class Timing(float):
    """A median (s) that remembers how many runs it is the median of."""

    runs: int = 1


def median_time(fn: Callable, repeat: int, warmup: int = 1) -> Timing:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    out = Timing(statistics.median(times))
    out.runs = repeat
    return out


@bench
def linear_path(model, repeat):
    """Linearisation + eigen solve, 2000-point FRF (vectorised vs a per-frequency loop), the Lagrange path."""
    from suv_mj.dynamics import lagrange, linear

    sys_ = linear.linearize(model)
    f = np.linspace(0.5, 50, 2000)
    lag = lagrange.assemble(model)

    def loop_frf():
        A = sys_.state_matrix
        n = len(sys_.M)
        b = np.concatenate([np.zeros(n), np.linalg.solve(sys_.M, sys_.B)])
        rows = np.concatenate([sys_.Jz_seat, np.zeros(n)])  # the seat's displacement; acceleration = (iω)² × it
        return [(2j * np.pi * x) ** 2 * rows @ np.linalg.solve(2j * np.pi * x * np.eye(2 * n) - A, b) for x in f]

    return [
        ("linearize + modes", median_time(lambda: linear.modes(linear.linearize(model)), repeat), None, {}),
        ("frf 2000 points, per-frequency solve (baseline)", median_time(loop_frf, repeat), None, {}),
        ("frf 2000 points, vectorised", median_time(lambda: sys_.frf(f), repeat),
         "frf 2000 points, per-frequency solve (baseline)", {"target_s": 0.02}),
        ("lagrange assemble + eq. 26", median_time(lambda: lagrange.natural_frequencies(lagrange.assemble(model)), repeat),
         None, {}),
        ("lagrange eq. 30 FRF, 2000 points", median_time(lambda: lagrange.frf(lag, f), max(1, repeat // 3)),
         "frf 2000 points, vectorised", {}),
    ]


@bench
def what_if(model, repeat):
    """One what-if: full path (regenerate MJCF, compile, linearise) vs the fast parametric path."""
    from suv_mj.dynamics import linear
    from suv_mj.model import Override
    from suv_mj.dynamics.parametric import ParametricSystem

    design_keys = tuple(d.key for d in model.design)  # the paper's file declares Table 4's eight
    ps = ParametricSystem.build(model)
    rng = np.random.default_rng(0)
    X = rng.uniform(0.5, 2, (6561, 8)) * np.array([ps.present[k] for k in design_keys])
    full = lambda: linear.seat_level(model.with_overrides([Override("set", design_keys[0], X[0, 0])]))  # noqa: E731
    t_full = median_time(full, repeat)
    t_fast = median_time(lambda: ps.seat_level({design_keys[0]: X[0, 0]}), repeat)
    t_batch = median_time(lambda: ps.seat_levels(design_keys, X), max(1, repeat // 2))
    # The time domain of 20 what-ifs: one rollout over patched per-variant models from their steady states,
    # against running each from rest.
    import copy

    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.dynamics import mjcf, simulate
    from suv_mj.model.excitation import gas_torque_amplitude

    base = mjcf.compile_model(model)
    variants, mjms, systems = [], [], []
    for row in X[:20]:
        values = dict(zip(design_keys, row))
        v = model.with_overrides([Override("set", k, x) for k, x in values.items()])
        m = copy.copy(base)
        mjcf.patch_model(m, v)
        variants.append(v), mjms.append(m), systems.append(ps.system(values))
    amp = gas_torque_amplitude(model.excitation)
    t_serial = median_time(lambda: [simulate.idle(v, context=AnalysisContext(v, None, m)) for v, m in zip(variants, mjms)],
                           max(1, repeat // 3))
    t_rollout = median_time(lambda: simulate.batch_levels(model, mjms, systems, amp), repeat)
    return [
        ("what-if, full path (baseline)", t_full, None, {}),
        ("what-if, parametric path", t_fast, "what-if, full path (baseline)", {}),
        ("6561 designs, parametric batch", t_batch, None, {"evaluations_per_s": 6561 / t_batch}),
        ("20 what-ifs in the time domain, each from rest (baseline)", t_serial, None, {}),
        ("20 what-ifs in the time domain, one rollout from steady states", t_rollout,
         "20 what-ifs in the time domain, each from rest (baseline)", {}),
    ]


def _level_error(model, fd_db, accel, spp) -> float:
    """|level of the last ~1 s of whole periods of ``accel`` (``spp`` uniform samples per period) − the
    frequency-domain level| (dB)."""
    from suv_mj.dynamics import spectrum

    periods = int(model.excitation.frequency)
    a = np.asarray(accel)[-periods * spp:]
    return abs(spectrum.level_db(spectrum.harmonic(a, periods), model.seat.level_reference) - fd_db)


@bench
def time_domain(model, repeat):
    """10 s of idle: MuJoCo (Python loop, rollout) and solve_ivp (RK45, LSODA), each at the coarsest setting that
    keeps the 27.7 Hz level within 0.1 dB, and an exact-discretisation loop of the same linear system at MuJoCo's
    step; and the time to a converged level from rest vs from the linear path's steady state."""
    import mujoco
    import scipy.linalg as sla
    from scipy.integrate import solve_ivp

    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.dynamics import linear, mjcf, simulate
    from suv_mj.model.excitation import gas_torque_amplitude
    from suv_mj.model import Override

    T = 10.0
    sys_ = linear.linearize(model)
    fd_db = linear.seat_level(model, sys_)[0]
    amp = gas_torque_amplitude(model.excitation)
    f = model.excitation.frequency
    w = 2 * np.pi * f
    rows = []

    # MuJoCo RK4: the fewest steps per period within 0.1 dB (the shipped model uses 36 for margin).
    errors = {}
    for spp in STEPS_PER_PERIOD_CANDIDATES:
        errors[spp] = steps_per_period_error(model, spp, T)
        if abs(errors[spp]) < STEPS_PER_PERIOD_TOLERANCE_DB:
            break
    CLAIMS.append(f"Steps per period: {spp} is the coarsest of {', '.join(map(str, STEPS_PER_PERIOD_CANDIDATES))} "
                  f"whose 10 s RK4 run from rest gives the idle level within {STEPS_PER_PERIOD_TOLERANCE_DB:g} dB of "
                  "the frequency-domain level (error " + ", ".join(f"{k}: {signed(v, 3)} dB" for k, v in errors.items())
                  + f"); the shipped model runs {model.solver.steps_per_period} for margin.")
    m = model.with_overrides([Override("set", "solver.steps_per_period", spp)])
    mjm = mjcf.compile_model(m)
    dt = mjm.opt.timestep
    n = int(round(T / dt))
    ctrl = simulate.zoh_samples(amp, f, dt, 0, n)
    data = mujoco.MjData(mjm)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(mjm, spec))
    mujoco.mj_getState(mjm, data, x0, spec)
    adr = mjm.sensor(mjcf.SEAT_ACCEL).adr[0] + 2

    def python_loop():
        d = mujoco.MjData(mjm)
        out = np.empty(n)
        for k in range(n):
            d.ctrl[0] = ctrl[k]
            mujoco.mj_step(mjm, d)
            out[k] = d.sensordata[adr]
        return out

    t_rollout = median_time(lambda: simulate.rollout(mjm, mujoco.MjData(mjm), x0, ctrl), repeat)
    t_loop = median_time(python_loop, max(1, repeat // 2))
    rows += [(f"10 s idle, MuJoCo RK4 rollout ({spp} steps/period)", t_rollout, None,
              {"sim_s_per_wall_s": T / t_rollout, "steps_per_s": n / t_rollout, "target_s": 0.15}),
             (f"10 s idle, MuJoCo RK4 Python mj_step loop ({spp} steps/period)", t_loop,
              f"10 s idle, MuJoCo RK4 rollout ({spp} steps/period)", {"steps_per_s": n / t_loop})]

    A = sys_.state_matrix
    nv = len(sys_.M)
    b = np.concatenate([np.zeros(nv), np.linalg.solve(sys_.M, sys_.B)]) * amp
    c = np.concatenate([np.zeros(nv), sys_.Jz_seat]) @ A  # the seat acceleration's state row (the drive adds none)

    def rhs(t, x):
        return A @ x + b * np.sin(w * t)

    t_eval = np.arange(int(round(T * f * 36))) / (36 * f)  # output on a whole-period grid for the FFT
    for method in ("RK45", "LSODA"):
        for rtol in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
            sol = solve_ivp(rhs, (0, T), np.zeros(2 * nv), method=method, rtol=rtol, atol=rtol * 1e-6,
                            t_eval=t_eval)
            if _level_error(model, fd_db, c @ sol.y, 36) < 0.1:
                break
        t_ivp = median_time(lambda: solve_ivp(rhs, (0, T), np.zeros(2 * nv), method=method, rtol=rtol,
                                              atol=rtol * 1e-6, t_eval=t_eval), max(1, repeat // 2))
        rows.append((f"10 s idle, solve_ivp {method}, loosest rtol within 0.1 dB ({rtol:g})", t_ivp,
                     f"10 s idle, MuJoCo RK4 rollout ({spp} steps/period)", {"sim_s_per_wall_s": T / t_ivp}))

    # Exact discretisation (zero-order hold of the sampled torque): x_{k+1} = Φ x_k + Γ u_k, at MuJoCo's step.
    dt = 1.0 / (f * spp)
    n_exact = int(round(T / dt))
    aug = sla.expm(np.block([[A, b[:, None] / amp], [np.zeros((1, 2 * nv + 1))]]) * dt)
    Phi, Gam = aug[:2 * nv, :2 * nv], aug[:2 * nv, -1]
    u = simulate.zoh_samples(amp, f, dt, 0, n_exact)

    def exact_loop():
        x = np.zeros(2 * nv)
        out = np.empty(n_exact)
        for k in range(n_exact):
            out[k] = c @ x
            x = Phi @ x + Gam * u[k]
        return out

    t_exact = median_time(exact_loop, max(1, repeat // 2))
    rows.append((f"10 s idle, exact discretisation (expm) Python loop ({spp} steps/period)", t_exact,
                 f"10 s idle, MuJoCo RK4 rollout ({spp} steps/period)", {}))

    mjm36 = mjcf.compile_model(model)
    t_rest = median_time(lambda: simulate.idle(model, context=AnalysisContext(model, sys_, mjm36)), repeat)

    def steady():
        init = simulate.steady_state(model, amp, context=AnalysisContext(model, sys_))
        return simulate.harmonic_run(model, mjm36, amp, initial=init, min_windows=2, window_periods=4)

    t_steady = median_time(steady, repeat)
    rest_name = f"converged idle level, from rest ({model.solver.steps_per_period} steps/period, compiled model given)"
    rows += [(rest_name, t_rest, None, {}),
             ("converged idle level, from the linear steady state (2 windows of 4 periods, same model)", t_steady,
              rest_name, {"target_s": 0.05})]
    agreement = fast_path_agreement(model)
    CLAIMS.append("Fast paths against their references (tests hold them to these tolerances): "
                  + "; ".join(f"{k}: largest |difference| {agreement[k]:.2g} dB (tolerance {tol:g} dB)"
                              for k, tol in FAST_PATH_TOLERANCE_DB.items()) + ".")
    return rows


def _hydromount_suv_text(model) -> str:
    """The shipped model file with each mount group given a hydraulic mount's data sheet (0.5 Hz rows to 60 Hz,
    2 Hz to 100 Hz; loss peak 56° near 8 Hz), scaled so that its storage stiffness at the idle frequency is the
    group's Table 2 rate."""
    from suv_mj.model import DEFAULT_MODEL_PATH
    from suv_mj.model.hydromount import Hydromount

    shape = Hydromount(rubber_stiffness=2.0e5, rubber_damping=100.0, chamber_stiffness=3.4e5, bellows_stiffness=4.0e3,
                       fluid_mass=80.0, track_damping=4000.0)
    rows = np.concatenate([np.arange(2.0, 60.0, 0.5), np.arange(60.0, 101.0, 2.0)])
    text = DEFAULT_MODEL_PATH.read_text(encoding="utf-8")
    for c in model.connectors:
        if c.kind != "mount":
            continue
        k = shape.complex_stiffness(rows) * c.stiffness / shape.complex_stiffness(model.excitation.frequency).real
        text += (f"\n[{c.key}.dynamic_stiffness]\n"
                 f'frequency = {{ value = {json.dumps(rows.tolist())}, unit = "Hz", source = "bench" }}\n'
                 f'magnitude = {{ value = {json.dumps(np.abs(k).tolist())}, unit = "N/m", source = "bench" }}\n'
                 f'loss_angle = {{ value = {json.dumps(np.degrees(np.angle(k)).tolist())}, unit = "deg", '
                 'source = "bench" }\n')
    return text


@bench
def mounts(model, repeat):
    """Mounts as their makers specify them (issue 35): a 10 s idle from rest, MuJoCo RK4 rollout at the shipped 36
    steps per period, of the SUV with hydraulic-mount data sheets on its three mount groups (fitted networks), with
    progressive mounts and snubbers (models/examples/suv_progressive_mounts.toml, deadband tendons), and with both
    (data sheets on the engine and transmission mounts, the progressive roll mount), each against the linear
    model's run (target <= 3x); and the realisation's fit per connector group (target <= 1 s)."""
    import mujoco

    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.dynamics import realisation, simulate
    from suv_mj.model import load, loads
    from suv_mj.model.excitation import gas_torque_amplitude

    root = __import__("pathlib").Path(__file__).resolve().parent.parent
    hydro_text = _hydromount_suv_text(model)
    progressive = load(root / "models" / "examples" / "suv_progressive_mounts.toml")
    hydro = loads(hydro_text, "bench: hydromount SUV")
    prog_text = (root / "models" / "examples" / "suv_progressive_mounts.toml").read_text(encoding="utf-8")
    both_text = _section(hydro_text, "powertrain.roll_mount.dynamic_stiffness", drop=True) + \
        _section(prog_text, "powertrain.roll_mount.force_curve") + _section(prog_text, "static")
    both = loads(both_text, "bench: both")
    amp = gas_torque_amplitude(model.excitation)
    T = 10.0
    runs = []
    for label, m in (("linear (the shipped model)", model), ("hydromount data sheets, 3 groups", hydro),
                     ("progressive mounts and snubbers, 3 groups", progressive),
                     ("data sheets on 2 groups, a progressive roll mount", both)):
        ctx = AnalysisContext(m)
        mjm = ctx.mj_model
        dt = mjm.opt.timestep
        ctrl = simulate.zoh_samples(amp, m.excitation.frequency, dt, 0, int(round(T / dt)))
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        x0 = np.empty(mujoco.mj_stateSize(mjm, spec))
        mujoco.mj_getState(mjm, mujoco.MjData(mjm), x0, spec)
        runs.append((f"10 s idle, RK4 rollout: {label}", lambda mjm=mjm, x0=x0, ctrl=ctrl: simulate.rollout(
            mjm, mujoco.MjData(mjm), x0, ctrl), {"nv": int(mjm.nv), "lambda_dt": simulate.check_time_step(m, context=ctx)}))
    times = {name: [] for name, _, _ in runs}
    for _ in range(1 + repeat):  # interleaved, so that a busy machine slows all four alike; the first round warms up
        for name, run, _ in runs:
            t0 = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - t0)
    rows, first = [], runs[0][0]
    for name, _, extra in runs:
        t = Timing(statistics.median(times[name][1:]))
        t.runs = repeat
        rows.append((name, t, None if name == first else first, extra if name == first else {**extra, "target_ratio": 3.0}))
    dt = realisation.timestep_of(hydro)
    for c in hydro.characterised:
        law, band = c.characteristic.law, c.characteristic.band

        def fit():
            from threadpoolctl import threadpool_limits

            with threadpool_limits(1, user_api="blas"):
                return realisation.realise(law, dt, band=band)

        r = fit()
        rows.append((f"realisation fit, {c.key} (data sheet, {len(law.frequency)} rows)", median_time(fit, repeat),
                     None, {"target_s": 1.0, "nodes": r.branches, "magnitude_error": r.magnitude_error,
                            "loss_angle_error_deg": r.loss_angle_error}))
    return rows


def _section(text: str, table: str, drop: bool = False) -> str:
    """The ``[table]`` section of a model file's text (to the next table), or, with ``drop``, the text without it."""
    start = text.index(f"\n[{table}]\n")
    end = text.find("\n[", start + 2)
    end = len(text) if end < 0 else end
    return text[:start] + text[end:] if drop else text[start:end] + "\n"


@bench
def recording(model, repeat):
    """The idle run's Rerun recording, and what batch logging (``send_columns``) saves over one ``log`` per step
    for the run's signals (gas torque, seat acceleration: one scalar per step each) and its 3D seat marker."""
    import tempfile

    import rerun as rr

    from suv_mj.recording import record
    from suv_mj.analyses.idle_run import idle

    result = idle(model)
    run = result.run
    t = run.time

    def whole():
        with tempfile.TemporaryDirectory() as d:
            record.record_run(model, run, f"{d}/r.rrd", context=result.context)

    def signals(batched):
        with tempfile.TemporaryDirectory() as d:
            rec = rr.RecordingStream("bench")
            rec.save(f"{d}/s.rrd")
            if batched:
                times = [rr.TimeColumn("sim_time", duration=t)]
                rec.send_columns("torque", indexes=times, columns=rr.Scalars.columns(scalars=run.drive))
                rec.send_columns("seat", indexes=times, columns=rr.Scalars.columns(scalars=run.seat_accel[:, 2]))
                rec.send_columns("marker", indexes=times, columns=rr.Points3D.columns(positions=run.seat_accel))
            else:
                for k, tk in enumerate(t):
                    rec.set_time("sim_time", duration=tk)
                    rec.log("torque", rr.Scalars(run.drive[k]))
                    rec.log("seat", rr.Scalars(run.seat_accel[k, 2]))
                    rec.log("marker", rr.Points3D([run.seat_accel[k]]))
            rec.flush()
            rec.disconnect()

    steps = len(t)
    one_by_one = f"{steps} steps x 3 entities, one `log` per step and entity (baseline)"
    return [
        ("`record.record_run` of the idle run (modes, ODS, 3D scenes, signals; context given)",
         median_time(whole, repeat), None, {}),
        (one_by_one, median_time(lambda: signals(False), max(1, repeat // 2)), None, {}),
        (f"the same {steps} steps x 3 entities, one `send_columns` per entity", median_time(lambda: signals(True), repeat),
         one_by_one, {}),
    ]


STARTUP_REFERENCE = 'uv run python -c "import mujoco, numpy"'
#: The commands of the start-up targets (issue 14): each a median of ``repeat`` processes beside the reference.
STARTUP_COMMANDS = {
    "suv-mj idle (recording included)": (["idle", "--out", "{tmp}/run{i}"], 3.0),
    "suv-mj whatif (one case)": (["whatif", "--scale", "radiator.mass=1.2"], 1.5),
    "suv-mj modes": (["modes"], 1.5),
    "suv-mj idle --no-record": (["idle", "--no-record", "--out", "{tmp}/plain{i}"], None),  # the recording's share
}
#: ``suv-mj idle`` as it ran before its recording moved to a child process (util/beside.py): everything in one.
STARTUP_SERIAL = ("import sys; import suv_mj.util.beside as b; b._can_fork = lambda: False; "
                  "sys.argv = ['suv-mj', *sys.argv[1:]]; from suv_mj.cli import entry; entry()")


@bench
def startup(model, repeat):
    """Whole processes as a user starts them (``uv run``) after the quick start (packages and the project's own
    modules compiled to bytecode), each command beside ``uv run python -c "import mujoco, numpy"``; the runs
    alternate, so that a slow spell of a shared machine hits both."""
    import shutil
    import tempfile
    from pathlib import Path

    uv = shutil.which("uv")
    prefix = [uv, "run", "--no-sync"] if uv else []  # --no-sync: time the start, not a dependency check
    # The quick start's second step: where PYTHONDONTWRITEBYTECODE is set, nothing else compiles suv_mj itself.
    subprocess.run([*prefix, "python", "-m", "compileall", "-q", str(Path(__file__).resolve().parent.parent / "suv_mj")]
                   if uv else [sys.executable, "-m", "compileall", "-q", "suv_mj"], check=True, capture_output=True)
    reference = [*prefix, "python", "-c", "import mujoco, numpy"] if uv else [sys.executable, "-c", "import mujoco, numpy"]
    cli = [*prefix, "suv-mj"] if uv else [sys.executable, "-m", "suv_mj.cli"]
    times = {name: [] for name in STARTUP_COMMANDS}
    ref, serial = [], []
    python = [*prefix, "python"] if uv else [sys.executable]

    def once(cmd):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        n = max(5, repeat)
        for i in range(n + 1):  # the first round warms the file cache and is not counted
            r = once(reference)
            row = {name: once([*cli, *(a.format(tmp=tmp, i=i) for a in argv)])
                   for name, (argv, _) in STARTUP_COMMANDS.items()}
            s = once([*python, "-c", STARTUP_SERIAL, "idle", "--out", f"{tmp}/serial{i}"])
            if i:
                ref.append(r)
                serial.append(s)
                for name, t in row.items():
                    times[name].append(t)
    first = None
    if uv:  # the quick start's first command, once, into a fresh environment (packages from uv's cache)
        import os

        with tempfile.TemporaryDirectory() as env:
            t0 = time.perf_counter()
            subprocess.run([uv, "sync", "--locked", "--compile-bytecode", "--quiet"], check=True, capture_output=True,
                           env={**os.environ, "UV_PROJECT_ENVIRONMENT": f"{env}/venv"})
            first = time.perf_counter() - t0
    ref_name = f"`{STARTUP_REFERENCE}`"
    rows = [(ref_name, statistics.median(ref), None, {"runs": n})]
    for name, (argv, target) in STARTUP_COMMANDS.items():
        label = " ".join(["uv run suv-mj", *argv]).replace("{tmp}/run{i}", "DIR").replace("{tmp}/plain{i}", "DIR")
        rows.append((f"`{label}`", statistics.median(times[name]), ref_name,
                     {"runs": n, **({"target_ratio": target} if target else {})}))
    rows.append(("`uv run suv-mj idle --out DIR` with its recording in the command's own process (as before "
                 "`util/beside.py`)", statistics.median(serial), ref_name, {"runs": n}))
    if first is not None:
        rows.append(("first `uv sync --locked --compile-bytecode` into a fresh environment, packages in uv's cache",
                     first, None, {"runs": 1}))
    return rows


@bench
def studies(model, repeat):
    """Design studies: evaluations per second, the full 3^8 factorial (target < 2 s), the optimisation (< 10 s)."""
    import tempfile

    from scipy.optimize import differential_evolution

    from suv_mj.dynamics.parametric import ParametricSystem
    from suv_mj.studies import arrays, doe, optimize
    from suv_mj.studies.design import DesignSpace
    from suv_mj.studies.runner import Evaluator

    ps = ParametricSystem.build(model)
    space = DesignSpace.declared(ps)
    X = space.values(space.level_ratios(arrays.full_factorial(8)))
    loop = lambda: [ps.seat_level(space.as_dict(x)) for x in X]  # noqa: E731
    t_loop = median_time(loop, max(1, repeat // 3))
    t_plain = median_time(lambda: ps.seat_levels(space.keys, X), repeat)
    t_chunked = median_time(lambda: Evaluator(ps, progress=False).levels(X), repeat)

    def stored():
        with tempfile.TemporaryDirectory() as d, Evaluator(ps, store=f"{d}/s.sqlite", progress=False) as ev:
            ev.levels(X)

    t_stored = median_time(stored, max(1, repeat // 2))

    def study():
        with tempfile.TemporaryDirectory() as d:
            doe.run(model, store=f"{d}/s.sqlite", progress=False, ps=ps)

    t_doe = median_time(study, max(1, repeat // 2))
    lo, hi = space.lower * space.present, space.upper * space.present

    def de_one_at_a_time():  # the same search, one design per call: what vectorising through the batch saves
        differential_evolution(lambda u: ps.seat_level(space.as_dict(lo + u * (hi - lo))), [(0, 1)] * 8, seed=0,
                               popsize=15, maxiter=400, tol=1e-7, atol=0, updating="deferred", polish=False)

    t_de_loop = median_time(de_one_at_a_time, 1, warmup=0)
    t_opt = median_time(lambda: optimize.run(model, progress=False, confirm=False, ps=ps), max(1, repeat // 3))
    t_opt_td = median_time(lambda: optimize.run(model, progress=False, ps=ps), 1, warmup=0)

    def opt_stored():  # as `suv-mj study optimize` runs it: every generation committed to SQLite
        with tempfile.TemporaryDirectory() as d:
            optimize.run(model, store=f"{d}/s.sqlite", progress=False, ps=ps)

    t_opt_stored = median_time(opt_stored, 1, warmup=0)
    n = len(X)
    return [
        ("3^8 factorial, one solve per design (baseline)", t_loop, None, {"evaluations_per_s": n / t_loop}),
        ("3^8 factorial, one plain batch solve (no chunks, no store)", t_plain,
         "3^8 factorial, one solve per design (baseline)", {"evaluations_per_s": n / t_plain}),
        ("3^8 factorial, chunked batch solves, no store (designs not hashed)", t_chunked,
         "3^8 factorial, one plain batch solve (no chunks, no store)", {"evaluations_per_s": n / t_chunked}),
        ("3^8 factorial, chunked + SQLite store", t_stored, "3^8 factorial, one solve per design (baseline)",
         {"evaluations_per_s": n / t_stored, "target_s": 2.0}),
        ("study doe (L27 + 3^8 + ANOVA, stored)", t_doe, "3^8 factorial, one solve per design (baseline)",
         {"target_s": 2.0}),
        ("optimise: DE one design per call (baseline)", t_de_loop, None, {}),
        ("study optimize (DE + polish, batched)", t_opt, "optimise: DE one design per call (baseline)",
         {"target_s": 10.0}),
        ("study optimize + time-domain confirmation", t_opt_td, "optimise: DE one design per call (baseline)",
         {"target_s": 10.0}),
        ("study optimize + confirmation, stored", t_opt_stored, "optimise: DE one design per call (baseline)",
         {"target_s": 10.0}),
    ]


#: The whatif --cases bench: cases in the file, and the variables each case scales (one row of a CSV per case).
WHATIF_CASES = 10_000
WHATIF_CASE_KEYS = ("radiator.mass", "radiator.bushing.stiffness", "intercooler.mass", "intercooler.hose_upper.stiffness")
#: A child process that runs ``suv-mj`` with its arguments and writes its own peak resident memory (bytes) to a file.
#: On Linux the peak is VmHWM of /proc/self/status: getrusage's ru_maxrss survives exec, so a child of this process
#: (which holds 10,000 variant models by then) would report this process's peak as its own.
_PEAK_RSS_CHILD = """
import resource, sys
from suv_mj.cli.app import main
code = main(sys.argv[2:])
try:
    line = next(x for x in open("/proc/self/status") if x.startswith("VmHWM:"))
    peak = int(line.split()[1]) * 1024
except (OSError, StopIteration):
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    peak = peak if sys.platform == "darwin" else peak * 1024
open(sys.argv[1], "w").write(str(peak))
sys.exit(code)
"""


@bench
def whatif_cases(model, repeat):
    """``whatif --cases`` with 10,000 cases (target 60 s, at most 500 MB at any size), each a whole ``suv-mj`` process
    with its peak memory, beside the check every case needs (its variant model built) in this process."""
    import tempfile
    from pathlib import Path

    from suv_mj.model import parse_override

    rng = np.random.default_rng(0)
    ratios = rng.uniform(0.8, 1.2, (WHATIF_CASES, len(WHATIF_CASE_KEYS)))
    with tempfile.TemporaryDirectory() as tmp:
        cases = Path(tmp) / "cases.csv"
        cases.write_text("name," + ",".join(f"scale:{k}" for k in WHATIF_CASE_KEYS) + "\n" + "".join(
            f"case{i}," + ",".join(f"{x:.4f}" for x in row) + "\n" for i, row in enumerate(ratios)))
        overrides = [[parse_override("scale", f"{k}={x:.4f}") for k, x in zip(WHATIF_CASE_KEYS, row)] for row in ratios]
        t_check = median_time(lambda: [model.with_overrides(o) for o in overrides], 1, warmup=0)
        peaks, times = [], []
        for i in range(max(1, repeat // 3)):
            out, peak = Path(tmp) / f"run{i}", Path(tmp) / f"peak{i}"
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", _PEAK_RSS_CHILD, str(peak), "whatif", "--cases", str(cases),
                            "--out", str(out)], check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
            peaks.append(int(peak.read_text()))
    t_batch = Timing(statistics.median(times))
    t_batch.runs = len(times)
    check = f"{WHATIF_CASES} variant models built (the check each case needs), in this process (baseline)"
    return [
        (check, t_check, None, {"cases_per_s": WHATIF_CASES / t_check}),
        (f"`suv-mj whatif --cases` of {WHATIF_CASES} cases (frequency domain), whole process", t_batch, check,
         {"target_s": 60.0, "peak_rss_mb": max(peaks) / 1e6, "target_peak_rss_mb": 500,
          "cases_per_s": WHATIF_CASES / t_batch}),
    ]


@bench
def engine_sweep(model, repeat):
    """1000 engine speeds in the frequency domain after the model is built (target 20 ms), vs one speed per call."""
    from suv_mj.dynamics import linear
    from suv_mj.analyses import sweep
    from suv_mj.analyses.context import AnalysisContext

    sys_ = linear.linearize(model)
    rpm = np.linspace(650.0, 1100.0, 1000)
    per_tenth = median_time(lambda: [linear.seat_level(model, sys_, rpm=[r]) for r in rpm[::10]], repeat)
    t_one = Timing(per_tenth * 10)  # every tenth speed timed, scaled to the 1000: each call costs the same
    t_one.runs = per_tenth.runs
    t_levels = median_time(lambda: linear.seat_level(model, sys_, rpm=rpm), repeat)
    t_full = median_time(lambda: sweep.sweep(model, rpm, context=AnalysisContext(model, sys_)), repeat)
    return [
        ("sweep: 1000 speeds, one call per speed (baseline; 100 of them timed, x10)", t_one, None, {}),
        ("sweep: 1000 speeds, levels (one eigen-decomposition)", t_levels,
         "sweep: 1000 speeds, one call per speed (baseline; 100 of them timed, x10)", {"target_s": 0.020}),
        ("sweep: 1000 speeds + modes, ids, Campbell background", t_full,
         "sweep: 1000 speeds, one call per speed (baseline; 100 of them timed, x10)", {"target_s": 0.020}),
    ]


@bench
def engine_orders(model, repeat):
    """Issue 34's time domain of every order: a 10 s three-axis idle of the paper's SUV on its whole engine
    (models/examples/suv_full_idle.toml, steady speed, 12 orders) against the paper's single tone; 1000 designs x 3 s
    in batched rollouts (two threads) against a Python loop of single rollouts; MuJoCo's RK4 against scipy's DOP853
    on the same linear equations at the same accuracy (every order and axis within 0.1 dB of the exact solution),
    the single tone and every order, as the model's MJCF compiles and with its spatial tendons replaced by fixed ones
    on their linearised rows (the same K and C) and the unused sites removed."""
    from pathlib import Path

    import mujoco
    from mujoco import rollout
    from scipy.integrate import solve_ivp

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import profile_step as ps_

    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.dynamics import drive, linear, mjcf, order_run, simulate
    from suv_mj.model import loads
    from suv_mj.model.excitation import gas_torque_amplitude

    root = Path(__file__).resolve().parent.parent
    text = (root / "models" / "examples" / "suv_full_idle.toml").read_text()
    start = text.index("[excitation.speed]")
    engine = loads(text[:start] + text[text.index("\n[", start + 1) + 1:], "suv_full_idle (steady)")
    ectx = AnalysisContext(engine)
    rows = []
    # (1) 10 s, three axes, every order (rollout through xfrc_applied, 288 steps a cycle) vs the single tone
    T = 10.0
    mjm = mjcf.compile_model(model)
    n = int(round(T / mjm.opt.timestep))
    amp = gas_torque_amplitude(model.excitation)
    ctrl = simulate.zoh_samples(amp, model.excitation.frequency, mjm.opt.timestep, 0, n)
    data = mujoco.MjData(mjm)
    x0 = np.empty(mujoco.mj_stateSize(mjm, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(mjm, data, x0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    single = f"10 s idle, the paper's single tone (rollout, {model.solver.steps_per_period} steps/period, baseline)"
    rows.append((single, median_time(lambda: simulate.rollout(mjm, data, x0, ctrl), repeat), None, {}))
    every = order_run.run_orders(engine, context=ectx, max_duration=T, window_cycles=1, converge=False)
    t_every = median_time(lambda: order_run.run_orders(engine, context=ectx, max_duration=T, window_cycles=1,
                                                       converge=False), repeat)
    rows.append((f"10 s three-axis idle, every order 0.5-6 (suv_full_idle, {every.steps_per_cycle} steps a cycle, "
                 f"{every.duration:.2f} s)", t_every, single, {"target_ratio": 3.0}))
    # (2) 1000 designs x 3 s: one rollout per design in a Python loop vs batched rollouts on two threads
    designs = int(__import__("os").environ.get("SUV_MJ_BENCH_DESIGNS", "1000"))  # fewer for a quick look
    cycles = int(round(3.0 / (order_run.order_timestep(engine)[0] * order_run.order_timestep(engine)[1])))
    dt = order_run.order_timestep(engine)[0]
    base = order_run.order_model(ectx.mj_model, dt)
    pps = ectx.parametric
    keys = [d.key for d in engine.design]
    rng = np.random.default_rng(0)
    X = rng.uniform(0.8, 1.2, (designs, len(keys))) * np.array([pps.present[k] for k in keys])
    from suv_mj.studies.time_kernel import BATCH, time_kernel

    kernel = time_kernel(engine, pps, keys, context=ectx, threads=2)
    models = [kernel._patched(x) for x in X]  # noqa: SLF001 - the same patched models for both, built once
    systems = [pps.system(dict(zip(keys, x))) for x in X]

    def loop():
        return [order_run.batch_orders(engine, [m], [s], window_cycles=cycles - 1, threads=1)
                for m, s in zip(models, systems)]

    def batched():
        return [order_run.batch_orders(engine, models[i:i + BATCH], systems[i:i + BATCH], window_cycles=cycles - 1,
                                       threads=2) for i in range(0, designs, BATCH)]

    name = f"{designs} designs x {cycles * dt * (order_run.order_timestep(engine)[1]):.2f} s, a Python loop of single rollouts (baseline)"
    t_loop = median_time(loop, 1, warmup=0)
    t_batch = median_time(batched, 1, warmup=0)
    rows += [(name, t_loop, None, {"per_design_ms": 1e3 * t_loop / designs}),
             (f"{designs} designs, batched rollouts of {BATCH} on 2 threads", t_batch, name,
              {"per_design_ms": 1e3 * t_batch / designs, "target_ratio": round(1 / 1.8, 3)})]
    # (3) MuJoCo RK4 against DOP853 on the same linear equations at the same accuracy (profile_step's yardstick)
    system = linear.linearize(model)
    f2 = model.excitation.frequency
    cycle_s = 2 * model.excitation.order / f2
    rng = np.random.default_rng(3)
    force = rng.normal(size=(12, 3)) * np.exp(2j * np.pi * rng.uniform(size=(12, 3)))
    moment = 0.2 * rng.normal(size=(12, 3)) * np.exp(2j * np.pi * rng.uniform(size=(12, 3)))
    freqs = ps_.ORDERS * f2 / model.excitation.order
    problems = {"single tone": ps_.Problem(model, system, [f2], [system.B * amp / 1j]),
                "every order": ps_.Problem(model, system, freqs, drive.generalised_force(system, "powertrain", force,
                                                                                         moment))}
    wrench = np.hstack([force, moment])
    mujoco.set_mju_user_warning(lambda msg: None)

    def mujoco_run(xml, kind):
        m = mujoco.MjModel.from_xml_string(xml)
        steps = int(round(ps_.DURATION / m.opt.timestep))
        d = [mujoco.MjData(m)]
        x = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(m, d[0], x, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        if kind == "single tone":
            u = simulate.zoh_samples(amp, f2, m.opt.timestep, 0, steps)[None, :, None]
            cs = mujoco.mjtState.mjSTATE_CTRL
        else:
            h = drive.hold_corrected(freqs, wrench, m.opt.timestep, 0, steps)
            u, cs = drive.xfrc_controls(m, "powertrain", h[:, :3], h[:, 3:])[None], mujoco.mjtState.mjSTATE_XFRC_APPLIED

        def go():
            return rollout.rollout(m, d, x[None], u, control_spec=cs)[1][0]

        adr = m.sensor(mjcf.SEAT_ACCEL).adr[0]
        return go, go()[:, adr:adr + 3], m.opt.timestep

    def error(prob, accel, dt):
        t = np.arange(len(accel)) * dt
        return ps_.error_db(ps_.levels(accel, dt, cycle_s), ps_.levels(prob.exact_accel(t), dt, cycle_s))

    for kind, prob in problems.items():
        for spp in ps_.RK4_STEPS:
            go, accel, step = mujoco_run(ps_.variant_xml(model, spp), kind)
            if error(prob, accel, step) < ps_.TOLERANCE_DB:
                break
        fast, accel_f, step_f = mujoco_run(ps_.variant_xml(model, spp, fixed_tendons=True, strip_sites=True), kind)
        err_fast = error(prob, accel_f, step_f)
        dt_out = 1 / (f2 * 36)
        t_eval = np.arange(int(round(ps_.DURATION / dt_out))) * dt_out
        for rtol in ps_.RTOLS:
            def solve(rtol=rtol):
                return solve_ivp(prob.rhs(), (0, t_eval[-1]), np.zeros(2 * prob.n), method="DOP853", rtol=rtol,
                                 atol=rtol * 1e-6, t_eval=t_eval)

            sol = solve()
            xdot = np.array([prob.rhs()(t, x) for t, x in zip(sol.t, sol.y.T)])
            if error(prob, xdot[:, prob.n:] @ prob.jp.T, dt_out) < ps_.TOLERANCE_DB:
                break
        ivp = f"10 s, {kind}: solve_ivp DOP853 on the linear equations, loosest rtol within 0.1 dB ({rtol:g}; baseline)"
        target = 1.0 if kind == "single tone" else 0.5
        rows += [(ivp, median_time(solve, max(1, repeat // 2)), None, {}),
                 (f"10 s, {kind}: MuJoCo RK4 {spp} steps/period (coarsest within 0.1 dB), the model's MJCF",
                  median_time(go, repeat), ivp, {"target_ratio": target}),
                 (f"10 s, {kind}: MuJoCo RK4 {spp} steps/period, fixed tendons on the linearised rows, unused sites "
                  f"removed (error {err_fast:.3f} dB)", median_time(fast, repeat), ivp, {"target_ratio": target})]
    return rows


@bench
def calibration(model, repeat):
    """The full multi-start calibration of the shipped default (models/calibration.toml: its starts and residual
    evaluations per start, the fast numpy assembly inside, the finite differences in worker processes), as
    `suv-mj calibrate --no-feasibility` runs it; run once: it takes minutes."""
    from suv_mj.calibration import calibrate as cal
    from suv_mj.calibration.pool import available_workers
    from suv_mj.cli.calibrate import DEFAULT_WORKERS
    from suv_mj.paper.targets import paper_targets

    calib = cal.load_calibration()
    targets = paper_targets(calib)
    workers = min(available_workers(), DEFAULT_WORKERS)
    t = median_time(lambda: cal.calibrate(model, calib, targets=targets, max_nfev=calib.max_evals, workers=workers), 1,
                    warmup=0)
    return [(f"calibrate: {calib.starts} starts x {calib.max_evals} evaluations, {len(calib.fitted)} parameters, "
             f"{workers} worker processes", t, None, {"target_s": 300.0})]


@bench
def pareto(model, repeat):
    """The Pareto front between the modal tables and the design claim (`suv-mj calibrate --pareto`): 8 claim
    weights, two warm-started continuations, the finite differences in worker processes as the command runs them
    (target 10 min on this machine); run once: it takes minutes."""
    from suv_mj.calibration import calibrate as cal
    from suv_mj.calibration.pool import available_workers
    from suv_mj.cli.calibrate import DEFAULT_WORKERS
    from suv_mj.model import DEFAULT_MODEL_PATH, load
    from suv_mj.paper import tradeoff

    calib = cal.load_calibration()
    modal = load(DEFAULT_MODEL_PATH.with_name("suv_idle_modal.toml"))
    workers = min(available_workers(), DEFAULT_WORKERS)
    t = median_time(lambda: tradeoff.pareto(model, calib, modal=modal, workers=workers), 1, warmup=0)
    return [(f"calibrate --pareto: {len(tradeoff.WEIGHTS)} weights, two branches, {workers} worker processes", t, None,
             {"target_s": 600.0})]


@bench
def update(model, repeat):
    """``suv-mj update`` with 8 variables on the default model (target 60 s on this machine): against the paper's
    Table 3 experiment column (a TOML table: fit, correlation, the updated model file, two ``study optimize`` runs
    for the re-predictions), and against a virtual hammer test's UFF file of a perturbed model (its FRFs
    identified from the data first; the hammer run that writes the file is not timed). Then one variable on a model
    of 200 bodies (600 coordinates) against its own modes, in a fresh process each (time and peak memory, target 60
    s and 500 MB): without the re-predictions, and the re-predictions' own time as the command estimates it
    beforehand."""
    import tempfile
    from pathlib import Path

    from suv_mj.analyses import modeid
    from suv_mj.analyses.points import seat_point
    from suv_mj.calibration import update as up
    from suv_mj.calibration.read import read_test
    from suv_mj.dynamics import linear
    from suv_mj.dynamics.assembly import assemble
    from suv_mj.dynamics.parametric import ParametricSystem
    from suv_mj.lab import hammer, uff
    from suv_mj.model import Override
    from suv_mj.paper.experiment import TEST_FILE
    from suv_mj.paper.tables import TABLE4_RATIOS

    root = Path(__file__).resolve().parent.parent
    keys = ["suspension.front.stiffness:1:12", "suspension.rear.stiffness:1:12", "powertrain.engine_mount.stiffness:0.4:1.2",
            "powertrain.transmission_mount.stiffness:0.4:1.2", "powertrain.roll_mount.stiffness:0.4:1.2",
            "radiator.bushing.stiffness", "intercooler.bushing.stiffness", "joints.c1.ry.stiffness:0.7:1.3"]
    design_keys = tuple(d.key for d in model.design)
    truth = model.with_overrides([Override("scale", k, f) for k, f in zip(design_keys, (1.05, 0.9, 1.1, 0.95,
                                                                                         1.1, 0.9, 1.05, 1.1))])
    folder = Path(tempfile.mkdtemp(prefix="bench-update-"))
    path = uff.write(folder / "hammer.uff", hammer.hammer_test(truth, seat_point(truth), hammer.HammerSettings(
        hits=1, noise=0.0)).uff_sets())

    def run(test_path, specs):
        sys_ = assemble(model)
        md = linear.modes(sys_)
        test = read_test(test_path, model, sys_, md, modeid.identify(model, sys_, md))
        space = up.variables(ParametricSystem.build(model, sys_, keys=()), specs)
        return up.update(model, test, space, paper_ratios=TABLE4_RATIOS)

    n = max(1, repeat // 5)
    rows = [
        ("update: paper's Table 3 experiment (TOML), 8 variables, with re-predictions",
         median_time(lambda: run(root / TEST_FILE, keys), n, warmup=0), None, {"target_s": 60.0}),
        ("update: hammer UFF (76 FRFs, identified first), Table 4's 8 variables, with re-predictions",
         median_time(lambda: run(path, list(design_keys)), n, warmup=0), None, {"target_s": 60.0}),
    ]
    big = folder / "chain_200.toml"
    big.write_text(many_bodies(200), encoding="utf-8")
    from suv_mj.calibration import known_truth as kt
    from suv_mj.lab import exports
    from suv_mj.model import load

    chain = kt.truth_model(load(big), {"body1.link.stiffness": 1.1})  # the test: its truth's 10 lowest modes
    ts = assemble(chain)
    tmd = linear.modes(ts)
    modes = uff.write(folder / "chain_modes.uff",
                      exports.modes_datasets(chain, ts, tmd, modeid.identify(chain, ts, tmd))[:11])
    probe = subprocess.run([sys.executable, "-c", _BIG_UPDATE, str(big), str(modes)], capture_output=True,
                           text=True, check=True)
    got = json.loads(probe.stdout.strip().splitlines()[-1])
    t = Timing(got["update_s"])
    rows.append(("update: 200 bodies (600 coordinates), 1 variable, its 10 lowest modes, --no-repredict", t, None,
                 {"target_s": 60.0, "peak_rss_mb": got["peak_rss_mb"], "read_s": got["read_s"],
                  "target_peak_mb": 500.0, "repredict_estimate_s": got["repredict_estimate_s"]}))
    return rows


def many_bodies(n: int) -> str:
    """A model file of ``n`` bodies in a chain (z, rx, ry each: 3n coordinates), each on four ground springs and
    joined to the next by two: the size of a detailed body model, for the update's scaling."""
    src = 'source = "assumed: bench — a chain of equal bodies"'
    out = [f'''[meta]
name = "chain_{n}"
schema = 2
description = "bench: {n} bodies in a chain on springs"

[excitation]
drive = "body0.ry"
frequency = {{ value = "25 Hz", {src} }}
engine_speed = {{ value = "750 rpm", {src} }}
order = {{ value = "2", {src} }}
amplitude = {{ value = "10 N*m", {src} }}

[seat]
body = "body0"
point = {{ value = [0, 0.2, 1.0], unit = "m", {src} }}
level_reference = {{ value = "1 um/s^2", {src} }}

[solver]
integrator = "RK4"
steps_per_period = {{ value = "40", {src} }}
window_periods = {{ value = "25", {src} }}
tolerance_db = {{ value = "0.05", {src} }}
max_duration = {{ value = "30 s", {src} }}
connector_length = {{ value = "100 mm", {src} }}
''']
    rng = np.random.default_rng(0)
    for i in range(n):
        x = round(-0.2 * i, 3)
        m = 20 * (1 + 0.3 * rng.random())
        out.append(f'''[body{i}]
dofs = ["z", "rx", "ry"]
mass = {{ value = "{m:.4f} kg", {src} }}
inertia = {{ value = [1.1, 0.15, 1.2, 0, 0, 0], unit = "kg*m^2", {src} }}
com = {{ value = [{x}, 0, 1.0], unit = "m", {src} }}
size = {{ value = [0.2, 0.8, 0.2], unit = "m", {src} }}
measurement_points = {{ value = [[{round(x + 0.08, 3)}, 0.35, 1.0], [{round(x - 0.08, 3)}, -0.35, 1.0]], unit = "m", {src} }}

[body{i}.ground]
kind = "suspension"
body_a = "ground"
body_b = "body{i}"
stiffness = {{ value = "{1.5e4 * (1 + 0.5 * rng.random()):.1f} N/m", {src} }}
damping = {{ value = "30 kg/s", {src} }}
points = {{ value = [[{round(x + 0.08, 3)}, 0.3, 0.9], [{round(x + 0.08, 3)}, -0.3, 0.9], [{round(x - 0.08, 3)}, 0.3, 0.9], [{round(x - 0.08, 3)}, -0.3, 0.9]], unit = "m", {src} }}
directions = {{ value = [[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1]], unit = "", {src} }}
''')
        if i:
            out.append(f'''[body{i}.link]
kind = "mount"
body_a = "body{i - 1}"
body_b = "body{i}"
stiffness = {{ value = "4e4 N/m", {src} }}
damping = {{ value = "40 kg/s", {src} }}
points = {{ value = [[{round(x + 0.1, 3)}, 0.3, 1.0], [{round(x + 0.1, 3)}, -0.3, 1.0]], unit = "m", {src} }}
directions = {{ value = [[0, 0, 1], [0, 0, 1]], unit = "", {src} }}
''')
    out.append(f'''[design.variables]
"body0.ground.stiffness" = {{ value = [0.5, 2.0], unit = "", {src} }}
"body1.link.stiffness" = {{ value = [0.5, 2.0], unit = "", {src} }}
''')
    return "\n".join(out)


#: The 200-body update in a process of its own: its time, its peak memory, and the re-predictions' estimate.
_BIG_UPDATE = """
import json, resource, sys, time
from pathlib import Path
from suv_mj.model import load
from suv_mj.analyses import modeid
from suv_mj.calibration import update as up
from suv_mj.calibration.predictions import estimate_seconds
from suv_mj.calibration.read import read_test
from suv_mj.dynamics import linear
from suv_mj.dynamics.assembly import assemble
from suv_mj.dynamics.parametric import ParametricSystem
model, path = load(sys.argv[1]), Path(sys.argv[2])
t0 = time.perf_counter()
sys_ = assemble(model)
md = linear.modes(sys_)
test = read_test(path, model, sys_, md, modeid.identify(model, sys_, md))
t1 = time.perf_counter()
up.update(model, test, up.variables(ParametricSystem.build(model, sys_, keys=()), ["body1.link.stiffness"]), predict=False)
t2 = time.perf_counter()
est = estimate_seconds(model)
# VmHWM: the peak resident set of this program (ru_maxrss would count the parent's pages from before the exec)
hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM")]
peak = int(hwm[0].split()[1]) / 1e3 if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
print(json.dumps({"read_s": t1 - t0, "update_s": t2 - t1, "repredict_estimate_s": est, "peak_rss_mb": peak}))
"""

#: The acceptance of issue 21: the full suite, as the README runs it, in at most this many seconds.
SUITE_TARGET_S = 90.0
#: A fixed CPU workload, timed in a fresh process before each pair of suite runs: the machine's speed at the time of
#: the suite's figures (a shared machine's speed varies by half from hour to hour, and the suite's time with it).
REFERENCE_WORKLOAD = "20,000 MuJoCo steps of the shipped model and a million-term Python sum, in one process"
_REFERENCE_CODE = """
import time, mujoco
from suv_mj.dynamics import mjcf
from suv_mj.model import load
m = mjcf.compile_model(load()); d = mujoco.MjData(m); t = time.perf_counter()
for _ in range(20000):
    mujoco.mj_step(m, d)
s = 0
for i in range(1000000):
    s += i * i
print(time.perf_counter() - t)
"""


@bench
def suite(model, repeat):
    """The full test suite as the README runs it (``uv run pytest``: pytest-xdist, a process per core) beside the
    same suite in one process (``-n 0``); the runs alternate, so that a slow spell of a shared machine hits
    both, and a fixed CPU workload before each pair says how fast the machine was. Each row says how many tests
    passed and failed (a failing suite is timed too, and says so)."""
    import re
    import shutil
    from pathlib import Path

    uv = shutil.which("uv")
    pytest = [uv, "run", "--no-sync", "pytest"] if uv else [sys.executable, "-m", "pytest"]
    root = Path(__file__).resolve().parent.parent
    variants = {"`uv run pytest` (pytest-xdist)": [], "`uv run pytest -n 0` (one process)": []}
    counts: dict[str, dict] = {}

    def once(name, extra):
        t0 = time.perf_counter()
        proc = subprocess.run([*pytest, "-p", "no:cacheprovider", *extra], cwd=root, capture_output=True, text=True)
        t = time.perf_counter() - t0
        tally = {k: int(v) for v, k in re.findall(r"(\d+) (passed|failed|errors?|skipped)", proc.stdout[-2000:])}
        counts[name] = {"exit_status": proc.returncode, **tally}
        return t

    reference = []
    for _ in range(max(1, repeat // 5)):  # minutes a run: a fifth of the repeats, no warm-up run
        reference.append(float(subprocess.run([sys.executable, "-c", _REFERENCE_CODE], cwd=root, check=True,
                                              capture_output=True, text=True).stdout))
        for (name, times), extra in zip(variants.items(), ([], ["-n", "0"])):
            times.append(once(name, extra))
    (fast, t_fast), (one, t_one) = ((n, statistics.median(t)) for n, t in variants.items())
    return [(f"the machine's speed: a fixed CPU workload ({REFERENCE_WORKLOAD})", statistics.median(reference), None,
             {"runs": len(reference), "each_s": [round(t, 3) for t in reference]}),
            (one, t_one, None, {"runs": len(variants[one]), **counts[one]}),
            (fast, t_fast, one, {"runs": len(variants[fast]), "target_s": SUITE_TARGET_S, **counts[fast]})]


def _machine() -> dict:
    import os
    import platform

    return {"system": f"{platform.system()} {platform.release()}", "machine": platform.machine(),
            "processor": _cpu_name() or platform.processor(), "cpus": os.cpu_count(),
            "python": platform.python_version()}


def _cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo", encoding="utf-8"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def _row(name, t, baseline, extra, times) -> dict:
    extra = dict(extra)
    row = {"name": name, "median_s": float(t), "runs": getattr(t, "runs", extra.pop("runs", None)),
           "baseline": baseline, "ratio_to_baseline": (t / times[baseline]) if baseline else None}
    for k in ("target_s", "target_ratio"):
        if k in extra:
            row[k] = extra.pop(k)
    return {**row, "extra": extra}


def main(argv=None) -> int:
    import datetime
    from pathlib import Path

    from suv_mj.util.io import atomic_write_text
    from suv_mj.util.runs import package_versions

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--only", nargs="*", default=None, choices=sorted(BENCHES))
    p.add_argument("--no-write", action="store_true",
                   help="leave reports/bench.json and the README alone (default: update both with what ran)")
    p.add_argument("--render", action="store_true", help="measure nothing: render the README from bench.json")
    args = p.parse_args(argv)
    root = Path(__file__).resolve().parent.parent
    bench_path, readme = root / BENCH_PATH, root / "README.md"
    if args.render:
        print(f"README.md {'refreshed' if refresh_readme(readme, json.loads(bench_path.read_text())) else 'current'}")
        return 0
    from suv_mj.model import load

    model = load()
    benches = {}
    for name, fn in BENCHES.items():
        if args.only and name not in args.only:
            continue
        print(f"[bench] {name} ...", file=sys.stderr, flush=True)
        CLAIMS.clear()
        rows = fn(model, args.repeat)
        times = {r[0]: r[1] for r in rows}
        benches[name] = {"doc": " ".join(fn.__doc__.split()), "date": datetime.datetime.now(datetime.timezone.utc)
                         .isoformat(timespec="seconds"), "machine": _machine(), "versions": package_versions(),
                         "repeat": args.repeat, "rows": [_row(*r, times) for r in rows], "claims": list(CLAIMS)}
    if not args.no_write:
        data = json.loads(bench_path.read_text()) if bench_path.exists() else {"benches": {}}
        merged = {n: benches.get(n, data["benches"].get(n)) for n in BENCHES if n in benches or n in data["benches"]}
        data = {"schema": 1, "benches": merged}
        atomic_write_text(bench_path, json.dumps(data, indent=1, ensure_ascii=False) + "\n")
        changed = refresh_readme(readme, data)
        print(f"[bench] wrote {BENCH_PATH}; README.md {'refreshed' if changed else 'current'}", file=sys.stderr)
    if args.json:
        print(json.dumps(benches, indent=1, ensure_ascii=False))
        return 0
    for name, b in benches.items():
        print(f"{name}:")
        for r in b["rows"]:
            ratio = f"{r['ratio_to_baseline']:.3g}x {r['baseline']}" if r["baseline"] else ""
            target = (f" (target <= {r['target_ratio']:g}x)" if "target_ratio" in r
                      else f" (target <= {r['target_s']:g} s)" if "target_s" in r else "")
            print(f"  {r['name']:60s} {1e3 * r['median_s']:10.1f} ms  {ratio}{target}")
        for c in b["claims"]:
            print(f"  {c}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
