"""The drive at an order (dynamics/orders.py): the paper's single drive is its special case to the last digit, an
engine's orders are the wrench of the slider-crank through the body's Jacobians, and every seat level, steady state
and batch reads it."""

from pathlib import Path

import numpy as np
import pytest

from suv_mj.analyses.context import AnalysisContext
from suv_mj.analyses.idle_axes import weighted_rms_estimate
from suv_mj.dynamics import drive, linear, orders, spectrum
from suv_mj.model import ParamSet, load, loads
from suv_mj.model.crank import engine_orders
from suv_mj.model.excitation import gas_torque_amplitude
from suv_mj.studies.objectives import Objective, parse_objective

ROOT = Path(__file__).resolve().parent.parent
COMPACT = ROOT / "models" / "examples" / "compact_3cyl_engine.toml"


@pytest.fixture(scope="module")
def compact():
    m = load(COMPACT)
    return m, AnalysisContext(m)


def test_a_component_on_the_drive_coordinate_is_the_papers_drive(model, model_text):
    """eq. 6's torque as a component (amplitude·cos(2θ − 90°) = amplitude·sin 2θ on powertrain.ry) gives the
    shipped seat level: the same drive through the components' path."""
    amp = gas_torque_amplitude(model.excitation)
    text = model_text.replace("[seat]", '[excitation.components.gas]\ncoordinate = "powertrain.ry"\n'
                                        'order = { value = "2", source = "t" }\n'
                                        'amplitude = { value = "1 N*m", source = "t" }\n'
                                        'phase = { value = "-90 deg", source = "t" }\n\n[seat]', 1)
    comp = loads(text, "components").with_params({"excitation.components.gas.amplitude": amp})
    sys_ = linear.linearize(model)
    db, a = linear.seat_level(model, sys_)
    db_c, a_c = linear.seat_level(comp, sys_)
    assert db_c == pytest.approx(db, abs=1e-9)
    assert a_c == pytest.approx(-1j * a, rel=1e-9)  # the sine's phase: the component's is the crank angle's
    # and over a speed band, as the sweep computes it
    rpm = np.linspace(700, 950, 6)
    np.testing.assert_allclose(linear.seat_level(comp, sys_, rpm=rpm)[0], linear.seat_level(model, sys_, rpm=rpm)[0],
                               atol=1e-9)


def test_the_engines_orders_are_the_slider_cranks_wrench_through_the_bodys_jacobians(compact):
    m, ctx = compact
    sys_ = ctx.system
    e = m.excitation.engine
    speed = 2 * np.pi * m.excitation.frequency / m.excitation.order
    ref = engine_orders(e.spec, e.pressure, speed, max_order=6)  # the crank module's own FFT, independent of the split
    seat = m.structure.point_jacobian(m.seat.body, m.seat.point)
    expect = drive.order_response(sys_, ref.frequency_hz, ref.force, ref.moment_about(e.com), e.body, seat)
    d = orders.order_drive(m, sys_)
    np.testing.assert_allclose(d.orders, ref.order)
    got = d.response(sys_, outputs=seat)
    np.testing.assert_allclose(got, expect, rtol=1e-9, atol=1e-12 * np.abs(expect).max())
    db, _ = linear.seat_level(m, sys_)  # the seat level is the main order's vertical level
    assert db == pytest.approx(spectrum.level_db(got[d.at(m.excitation.order), 2], m.seat.level_reference), abs=1e-9)


def test_the_fast_path_and_the_variant_rule_give_the_engine_models_levels(compact):
    m, ctx = compact
    ps = ctx.parametric
    keys = ["powertrain.torque_rod.stiffness", "cooling_module.mass"]
    X = np.array([[ps.present[k] * f for k in keys] for f in (0.7, 1.3)])
    fast = ps.seat_levels(keys, X)
    full = [linear.seat_level(v := m.with_params(dict(zip(keys, x))), linear.linearize(v))[0] for x in X]
    np.testing.assert_allclose(fast, full, atol=1e-6)
    # a drive key (the engine's masses) moves the level without touching M, K, C: the plan stays fast
    plan = ctx.plan(ParamSet.scaled(m, {"excitation.engine.reciprocating_mass": 1.5}))
    assert plan.fast and not plan.values


def test_the_objectives_are_the_orders_by_superposition(compact):
    m, ctx = compact
    sys_ = ctx.system
    d = orders.order_drive(m, sys_)
    seat = m.structure.point_jacobian(m.seat.body, m.seat.point)
    amp = d.response(sys_, outputs=seat)
    lv, _ = Objective("order", 1.0).evaluate(m, sys_, sys_, seat)
    assert float(lv) == pytest.approx(spectrum.level_db(amp[d.at(1.0), 2], m.seat.level_reference), abs=1e-9)
    lv, a = Objective("weighted").evaluate(m, sys_, sys_, seat)
    aw = weighted_rms_estimate(d.frequency_hz, amp)
    assert float(np.abs(a)) / np.sqrt(2) == pytest.approx(np.sqrt(np.sum(aw ** 2)), rel=1e-12)
    with pytest.raises(Exception, match=r"--objective order:7: order '7' is not an order the excitation drives"):
        parse_objective("order:7", m)
