"""The wrench's two domains on the shipped model: MuJoCo's time domain (xfrc_applied through rollout's control spec,
the hold corrected) against the frequency domain (the linear system's Jacobians), per order and per axis."""

import math

import mujoco
import numpy as np
import pytest

from suv_mj.analyses.context import AnalysisContext
from suv_mj.dynamics import drive
from suv_mj.dynamics.simulate import rollout
from suv_mj.model import Override

ORDERS = np.arange(1, 13) / 2  # 0.5 … 6: every order of a four-stroke up to the sixth


@pytest.fixture(scope="module")
def fine(model):
    # 72 steps a period of the 27.7 Hz second order: 24 a period of the sixth (83 Hz), where RK4's error is 0.01 dB
    m = model.with_overrides([Override("set", "solver.steps_per_period", 72)])
    return m, AnalysisContext(m)


def test_a_torque_through_xfrc_applied_is_the_motor_drive(model):
    ctx = AnalysisContext(model)
    mjm, n = ctx.mj_model, 300
    torque = 17.2 * np.sin(np.arange(n) * 0.3)
    _, via_xfrc = drive.rollout_wrench(mjm, None, drive.xfrc_controls(mjm, "powertrain", np.zeros((n, 3)),
                                                                       np.outer(torque, [0, 1, 0])))
    data = mujoco.MjData(mjm)
    x0 = np.empty(mujoco.mj_stateSize(mjm, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(mjm, data, x0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    _, via_motor = rollout(mjm, data, x0, torque)  # the model's motor on the powertrain pitch
    np.testing.assert_allclose(via_xfrc, via_motor, atol=1e-9 * np.abs(via_motor).max())


def test_every_order_and_axis_of_a_multi_order_wrench_matches_the_frequency_domain(fine):
    m, ctx = fine
    sys_, mjm = ctx.system, ctx.mj_model
    f = ORDERS * m.excitation.frequency / m.excitation.order  # order × crank speed
    rng = np.random.default_rng(3)
    # 1 N and 0.2 N·m of every order, random directions and phases: small enough that MuJoCo's geometric
    # nonlinearity (rotations of the bodies, of the accelerometer's frame) stays far below 0.05 dB everywhere
    force = rng.normal(size=(12, 3)) * np.exp(2j * np.pi * rng.uniform(size=(12, 3)))
    moment = 0.2 * rng.normal(size=(12, 3)) * np.exp(2j * np.pi * rng.uniform(size=(12, 3)))
    seat = m.seat
    fd = drive.order_response(sys_, f, force, moment, "powertrain",
                              drive.point_jacobian(sys_, m.bodies[seat.body].com, seat.body, seat.point))
    dt = mjm.opt.timestep
    cycle = int(round(2 * m.excitation.order / (m.excitation.frequency * dt)))  # steps of one 720° cycle
    assert cycle == 2 * m.excitation.order * 72
    warm, window = 1, 4
    n = (warm + window) * cycle
    start = drive.steady_start(sys_, f, force, moment, "powertrain")
    by_order = drive.hold_corrected(f, np.hstack([force, moment]), dt, 0, n)
    t_mid = (np.arange(n) + 0.5) * dt
    in_time = drive.hold_compensate(np.real(np.exp(2j * np.pi * t_mid[:, None] * f) @ np.hstack([force, moment])))
    for u in (by_order, in_time):
        _, sens = drive.rollout_wrench(mjm, start, drive.xfrc_controls(mjm, "powertrain", u[:, :3], u[:, 3:]))
        td = drive.seat_orders(mjm, sens[warm * cycle:], 2 * ORDERS * window)
        err = 20 * np.log10(np.abs(td) / np.abs(fd))
        assert np.max(np.abs(err)) < 0.05, np.round(err, 3)
        assert np.max(np.abs(np.angle(td / fd))) < 0.01


def test_hold_corrections_undo_the_hold_for_a_tone():
    dt, per = 1e-3, 12  # twelve steps a period (83.3 Hz), 40 periods
    w, n = 2 * math.pi / (per * dt), 40 * per
    k = np.arange(n)
    u = drive.hold_corrected([w / (2 * math.pi)], [[1.0 + 0.5j]], dt, 0, n)[:, 0]
    # the held staircase's fundamental over whole periods: (2/n)·Σ u_k e^{−iω(k+½)dt}·sinc(ωdt/2)
    fund = 2 / n * np.sum(u * np.exp(-1j * w * (k + 0.5) * dt)) * np.sinc(w * dt / (2 * math.pi))
    assert fund == pytest.approx(1.0 + 0.5j, rel=1e-12)
    # the three-tap pre-emphasis: gain 1 + sin²(ωdt/2)/6 inside the record, within 3e-5 of 1/sinc at 24 steps
    s = np.real((1.0 + 0.5j) * np.exp(1j * w * (k + 0.5) * dt))
    gain = 1 + math.sin(w * dt / 2) ** 2 / 6
    np.testing.assert_allclose(drive.hold_compensate(s)[1:-1], gain * s[1:-1], atol=1e-12)
    x = 2 * math.pi / 24
    assert (1 + math.sin(x / 2) ** 2 / 6) * np.sinc(x / (2 * math.pi)) == pytest.approx(1.0, abs=3e-5)
