"""The crank's speed: the energy method's cyclic irregularity against a direct integration of the crank train's
equation of motion and the flywheel formula, the wander, the measured table, and their checks."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from suv_mj.model.combustion import WiebeCombustion
from suv_mj.model.crank import gas_torque, inline_engine, mean_gas_torque
from suv_mj.model.crank_speed import constant_speed, crank_motion, cyclic_speed, speed_table, wander

A, R, L = 5728e-6, 0.048, 0.145
W = 2 * math.pi * 830 / 60
ENGINE = inline_engine(4, (1, 3, 4, 2), A, R, L, pitch=0.09, reciprocating_mass=0.8)
CURVE = WiebeCombustion(16.5, 1.0e5, 1.05e5, 400.0, math.radians(-2), math.radians(40)).pressure_curve(A, R, L)


def _smooth_pressure(angle):
    """A smooth firing pulse (Pa) over a 1 bar base, periodic in 720°: the equation of motion below in closed form."""
    a = np.mod(np.asarray(angle, dtype=float) + 2 * math.pi, 4 * math.pi) - 2 * math.pi
    return 1e5 + 3e6 * np.exp(-((a - 0.2) / 0.4) ** 2)


def test_cyclic_speed_follows_the_crank_trains_equation_of_motion():
    # d/dt(J_eff θ̇) − ½ J_eff' θ̇² = T_g(θ) − T̄, written out here per cylinder (x' and x'' of the slider-crank by
    # hand) and integrated in time by scipy from the energy method's state at θ = 0
    j, m = 0.25, 0.8
    cs = cyclic_speed(ENGINE, _smooth_pressure, W, inertia=j)
    load = mean_gas_torque(ENGINE, _smooth_pressure)
    phases = ENGINE.firing_angles

    def rhs(t, y):
        torque, j_eff, dj = -load, j, 0.0
        for phi in phases:
            th = y[0] - phi
            s, c = math.sin(th), math.cos(th)
            root = math.sqrt(L**2 - (R * s) ** 2)
            dx = -R * s - R**2 * s * c / root
            ddx = -R * c - R**2 * math.cos(2 * th) / root - R**4 * (s * c) ** 2 / root**3
            torque -= (float(_smooth_pressure(th)) - 101325.0) * A * dx
            j_eff += m * dx**2
            dj += 2 * m * dx * ddx
        return [y[1], (torque - 0.5 * dj * y[1] ** 2) / j_eff]

    sol = solve_ivp(rhs, (0, cs.period), [0.0, cs.speed[0]], method="DOP853", rtol=1e-9, atol=1e-10,
                    dense_output=True)
    assert sol.y[0, -1] == pytest.approx(4 * math.pi, rel=1e-5)  # one cycle in 4π/ω̄: the mean speed by time
    t = np.linspace(0, cs.period, 200)
    th, w = sol.sol(t)
    np.testing.assert_allclose(cs.angle_at(t), th, atol=2e-5)
    np.testing.assert_allclose(cs.at_angle(th, cs.speed), w, rtol=1e-5)
    acc = np.array([rhs(0, [a, b])[1] for a, b in zip(th, w)])
    np.testing.assert_allclose(cs.at_angle(th, cs.acceleration), acc, atol=1e-3 * np.abs(acc).max())
    assert 0.01 < cs.irregularity < 0.5


def test_irregularity_follows_the_flywheel_formula_and_a_declared_one_gives_its_inertia():
    # δ ≈ ΔE/(J ω̄²) for a heavy flywheel, ΔE the swing of ∫(T_g − T̄)dθ; without reciprocating masses, whose
    # inertia torque would add its own swing to the gas torque's
    light = inline_engine(4, (1, 3, 4, 2), A, R, L)
    big = cyclic_speed(light, CURVE, W, inertia=20.0)
    excess = gas_torque(light, CURVE, big.angle) - mean_gas_torque(light, CURVE)
    work = np.cumsum(excess) * (4 * math.pi / big.angle.size)
    assert big.irregularity == pytest.approx(np.ptp(work) / (20.0 * W**2), rel=1e-3)
    declared = cyclic_speed(ENGINE, CURVE, W, irregularity=0.08)
    assert declared.irregularity == pytest.approx(0.08, rel=1e-9)
    assert cyclic_speed(ENGINE, CURVE, W, inertia=declared.inertia).irregularity == pytest.approx(0.08, rel=1e-9)


def test_crank_motion_is_the_cycle_repeated_and_scales_with_the_mean_speed():
    cs = cyclic_speed(ENGINE, CURVE, W, inertia=0.3)
    t = np.arange(0, 2.0, 1e-3)
    m = crank_motion(t, W, cs)
    # the angle's swing about ω̄t repeats every cycle (the record is not a whole number of cycles: interpolated)
    np.testing.assert_allclose(m.angle[-1] - W * t[-1], cs.angle_at(t[-1] % cs.period) - W * (t[-1] % cs.period),
                               atol=1e-9)
    assert np.ptp(m.speed) / W == pytest.approx(cs.irregularity, rel=2e-2)
    steady = crank_motion(t, W)
    np.testing.assert_allclose(steady.angle, W * t)
    np.testing.assert_allclose(constant_speed(t, W, 0.5).angle, 0.5 + W * t)


def test_wander_spans_its_band_at_its_rate_and_a_table_integrates_exactly():
    t = np.linspace(0, 20, 20001)
    w = wander(t, (80.0, 90.0), 2.0)
    assert w.min() == pytest.approx(80.0, abs=1e-6) and w.max() == pytest.approx(90.0, abs=1e-6)
    assert np.max(np.abs(np.gradient(w, t))) == pytest.approx(2.0, rel=1e-4)
    ramp = speed_table([0.0, 2.0, 4.0], [0.0, 100.0, 100.0])
    m = crank_motion(np.linspace(0, 4, 401), ramp)
    np.testing.assert_allclose(m.angle[:201], 25.0 * m.time[:201] ** 2, atol=1e-9)  # ω = 50 t → θ = 25 t²
    assert m.angle[-1] == pytest.approx(100.0 + 200.0)


@pytest.mark.parametrize("call, field", [
    (lambda: speed_table([0, 1, 2], [80, -5, 80]), "speed"), (lambda: speed_table([0, 2, 1], [80, 80, 80]), "speed"),
    (lambda: wander([0, 1], (90, 80), 1.0), "band"), (lambda: wander([0, 1], (80, 90), 0.0), "rate"),
    (lambda: cyclic_speed(ENGINE, CURVE, W), "inertia"),
    (lambda: cyclic_speed(ENGINE, CURVE, W, inertia=-1), "inertia"),
    (lambda: cyclic_speed(ENGINE, CURVE, W, irregularity=1.5), "irregularity"),
    (lambda: cyclic_speed(ENGINE, CURVE, -W, inertia=1), "mean_speed"),
    (lambda: crank_motion([0, 1, 2], lambda t: np.array([80, -1, 80])), "mean_speed"),
])
def test_bad_speed_input_names_the_field(call, field):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        call()
