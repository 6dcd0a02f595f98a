"""Time domain against closed forms (one free DOF) and against the frequency domain (the whole model)."""

import math

import mujoco
import numpy as np
import pytest

from suv_mj.dynamics import linear, mjcf, simulate, spectrum
from suv_mj.dynamics.context import ModelContext
from suv_mj.model import Override

# Intercooler on 3 bushings + 2 hoses, all vertical (paper Table 2, erratum 3): k, c, m typed from the paper.
K = 3 * 55.2e3 + 10.2e3 + 13.6e3
C = 3 * 54.4 + 150.3 + 189.8
M = 5.0
UNDAMPED = [Override("set", f"intercooler.{p}.damping", 0.0) for p in ("bushing", "hose_upper", "hose_lower")]


@pytest.fixture(scope="module")
def modal():
    """The modal-only model: its intercooler springs are all vertical, as the closed forms here assume (the
    default's are tilted by the claim calibration; tests/test_linear.py checks that case in closed form)."""
    from suv_mj.model import DEFAULT_MODEL_PATH, load

    return load(DEFAULT_MODEL_PATH.with_name("suv_idle_modal.toml"))


def _intercooler_only(model):
    return mjcf.compile_model(model, free=["intercooler.z"], drive="intercooler.z",
                              probe=("intercooler", model.bodies["intercooler"].com))


def test_single_dof_rings_at_sqrt_k_over_m(modal):
    m = modal.with_overrides(UNDAMPED)
    mjm = _intercooler_only(m)
    d = mujoco.MjData(mjm)
    d.qpos[0] = 1e-4
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(mjm, spec))
    mujoco.mj_getState(mjm, d, state, spec)
    nstep = 4000
    states, _ = simulate.rollout(mjm, d, state, np.zeros(nstep))
    z = np.concatenate([[1e-4], states[:, 1]])
    t = np.arange(nstep + 1) * mjm.opt.timestep
    up = np.nonzero((z[:-1] < 0) & (z[1:] >= 0))[0]
    crossings = t[up] - z[up] / (z[up + 1] - z[up]) * mjm.opt.timestep
    f = 1.0 / np.mean(np.diff(crossings))
    assert f == pytest.approx(math.sqrt(K / M) / (2 * math.pi), rel=1e-4)  # 31.0 Hz, Table 3
    assert f == pytest.approx(31.0, abs=0.05)


def test_single_dof_steady_state_amplitude(modal):
    model = modal
    mjm = _intercooler_only(model)
    F0 = 10.0
    run = simulate.harmonic_run(model, mjm, F0)
    w = 2 * math.pi * model.excitation.frequency
    exact = F0 / abs(K - M * w**2 + 1j * w * C)
    assert run.converged
    # Displacement: the accelerometer of a directly forced body also sees the held (mid-step) force.
    window = model.solver.window_periods * model.solver.steps_per_period
    amp = abs(spectrum.harmonic(run.seat_disp[-window:], model.solver.window_periods))
    assert abs(spectrum.level_db(amp, 1e-12) - spectrum.level_db(exact, 1e-12)) < 0.01


def test_idle_time_domain_matches_frequency_domain(model):
    run = simulate.idle(model)
    fd, amp = linear.seat_level(model)
    assert run.converged
    assert abs(run.level_db - fd) < 0.1
    assert abs(abs(run.amplitude) / abs(amp) - 1) < 0.01


def test_window_is_whole_periods(model):
    run = simulate.idle(model)
    spp, periods = model.solver.steps_per_period, model.solver.window_periods
    assert run.dt == pytest.approx(1 / (model.excitation.frequency * spp))
    assert len(run.time) % (spp * periods) == 0


def test_not_converged_is_reported(model):
    m = model.with_overrides([Override("set", "solver.tolerance_db", 1e-9)])
    run = simulate.idle(m, max_duration=4 * m.solver.window_periods / m.excitation.frequency)
    assert not run.converged and "NOT converged" in run.message


def _unstable(model):
    # Negative stiffness is refused by the loader; an explicit step too long for the fastest mode is the
    # realistic fault.
    return model.with_overrides([Override("set", "solver.integrator", "Euler"),
                                 Override("set", "solver.steps_per_period", 8),
                                 Override("scale", "powertrain.roll_mount.stiffness", 60.0)])  # 118 Hz: plausible


def test_unstable_time_step_is_refused_before_running(model):
    with pytest.raises(simulate.TimeStepError, match="use at least"):
        simulate.idle(_unstable(model))
    assert simulate.check_time_step(model) < simulate.STABLE_STEP["RK4"]


def test_divergence_is_detected(model):
    """Past the guard (harmonic_run has none), MuJoCo's reset-on-instability is caught, not trusted."""
    m = _unstable(model)
    with pytest.raises(simulate.DivergedError):
        simulate.harmonic_run(m, mjcf.compile_model(m), 17.2)


def test_guard_limit_matches_where_the_integrator_really_fails(model):
    """The refused/accepted boundary is where the explicit step really goes unstable (within the margin)."""
    from suv_mj.model.excitation import gas_torque_amplitude

    m = _unstable(model)
    lam_dt = None
    try:
        simulate.check_time_step(m)
    except simulate.TimeStepError as exc:
        lam_dt = exc
    assert lam_dt is not None
    need = int(str(lam_dt).rsplit(" ", 1)[1])
    ok = m.with_overrides([Override("set", "solver.steps_per_period", need), Override("set", "solver.max_duration", 3.5)])
    simulate.check_time_step(ok)
    run = simulate.harmonic_run(ok, mjcf.compile_model(ok), gas_torque_amplitude(ok.excitation), max_duration=3.5)
    assert np.isfinite(run.level_db)


def test_steady_state_start_needs_only_a_few_periods(model):
    """Started on the linear path's harmonic solution, the run is converged within two short windows and
    agrees with the run from rest (the check) and with the frequency domain."""
    from suv_mj.model.excitation import gas_torque_amplitude

    amp = gas_torque_amplitude(model.excitation)
    mjm = mjcf.compile_model(model)
    fast = simulate.harmonic_run(model, mjm, amp, initial=simulate.steady_state(model, amp),
                                 min_windows=2, window_periods=4)
    assert fast.converged and fast.duration < 0.35
    assert abs(fast.window_db[0] - fast.window_db[1]) < 0.01  # no start-up transient to speak of
    assert abs(fast.level_db - simulate.idle(model, context=ModelContext(model, None, mjm)).level_db) < 0.05
    assert abs(fast.level_db - linear.seat_level(model)[0]) < 0.05


def test_batched_variants_match_their_runs_from_rest(model):
    """One rollout over per-variant patched models, each from its steady state, equals each run from rest."""
    import copy

    from suv_mj.model.excitation import gas_torque_amplitude
    from helpers import TABLE4_KEYS as DESIGN_VARIABLES
    from suv_mj.dynamics.parametric import ParametricSystem

    ps = ParametricSystem.build(model)
    base = mjcf.compile_model(model)
    rng = np.random.default_rng(11)
    variants, mjms, systems = [], [], []
    for ratios in rng.uniform(0.5, 2.0, (4, len(DESIGN_VARIABLES))):
        values = {k: ps.present[k] * r for k, r in zip(DESIGN_VARIABLES, ratios)}
        v = model.with_overrides([Override("set", k, x) for k, x in values.items()])
        m = copy.copy(base)
        mjcf.patch_model(m, v)
        variants.append(v), mjms.append(m), systems.append(ps.system(values))
    batch = simulate.batch_levels(model, mjms, systems, gas_torque_amplitude(model.excitation))
    for b, v, m in zip(batch, variants, mjms):
        assert b.converged
        assert abs(b.level_db - simulate.idle(v, context=ModelContext(v, None, m)).level_db) < 0.05
