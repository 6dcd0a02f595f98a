"""The engine's wrench against closed forms: eq. 6, the textbook shaking forces and couples of inline engines, the
Fourier series of the exact slider-crank, a V-twin's rotating primary, the balance shafts, the engine data's checks."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from suv_mj.model.combustion import PressureCurve
from suv_mj.model.crank import engine_orders, engine_wrench, eq6_comparison, inline_engine, mean_gas_torque
from suv_mj.model.engine import BalanceShaft, EngineSpec

P, A, R, L = 9.45e6, 5728e-6, 0.048, 0.145  # paper eq. 6, SI
LAM = R / L
W = 2 * math.pi * 830 / 60  # crank speed at the paper's idle
M_REC, PITCH = 0.8, 0.09
ZERO = PressureCurve.constant(0.0)


def _engine(n, order, **kw):
    return inline_engine(n, order, A, R, L, pitch=PITCH, crankcase_pressure=0.0, **kw)


def test_eq6_is_the_second_order_of_the_approximate_gas_torque_and_the_exact_difference_is_reported():
    c = eq6_comparison(P, A, R, L)
    assert c.eq6 == pytest.approx(1.72e3, rel=5e-3)  # the paper's 1.72e6 N·mm
    assert c.approximate == pytest.approx(c.eq6, rel=1e-12)
    # The exact kinematics' second order, against its series in λ (derived by hand: 1 + λ²/4 + 15λ⁴/128 + O(λ⁶)) and
    # against an independent quadrature of the textbook torque P A r sin θ (1 + λ cos θ / √(1 − λ² sin² θ)).
    assert c.exact / c.eq6 == pytest.approx(1 + LAM**2 / 4 + 15 * LAM**4 / 128, rel=2e-4)

    def torque(th):
        return sum(P * A * R * math.sin(a) * (1 + LAM * math.cos(a) / math.sqrt(1 - (LAM * math.sin(a)) ** 2))
                   for a in (th, th + math.pi, th + math.pi, th))

    second = quad(lambda th: torque(th) * math.sin(2 * th), 0, 2 * math.pi, limit=200)[0] / math.pi
    assert c.exact == pytest.approx(abs(second), rel=1e-9)
    assert c.difference_db == pytest.approx(20 * math.log10(c.exact / c.eq6))
    assert 0.2 < c.difference_db < 0.3 and c.fourth_order > 0


def test_the_reaction_on_the_block_is_minus_the_crank_torque_and_equals_the_papers_drive_about_minus_y():
    spec = inline_engine(4, (1, 3, 4, 2), A, R, L, crankcase_pressure=0.0, crank_axis=(0, -1, 0),
                         cylinder_axis=(0, 0, 1))
    o = engine_orders(spec, PressureCurve.constant(P), W, max_order=4, exact=False)
    eq6 = 2 * P * A * R**2 / L
    # M_y(θ) = +eq6·sin 2θ, the paper's +M_t on the pitch: Re(ĉ e^{i2θ}) = eq6 sin 2θ ⇔ ĉ = −i·eq6
    np.testing.assert_allclose(o.moment[o.at(2)], [0, -1j * eq6, 0], atol=1e-9 * eq6)
    np.testing.assert_allclose(o.gas_torque[o.at(2)], -1j * eq6, atol=1e-9 * eq6)  # +eq6 sin 2θ on the crank, about e_a
    assert np.abs(o.moment[o.at(1)]).max() < 1e-9 * eq6


def _textbook_force(spec, theta):
    """Σ m r ω² (cos θ_i + λ cos 2θ_i) along the bore, θ_i each cylinder's angle from TDC."""
    th = np.asarray(theta)[:, None] - spec.firing_angles[None, :]
    return M_REC * R * W**2 * (np.cos(th) + LAM * np.cos(2 * th))


@pytest.mark.parametrize("n, order", [(4, (1, 3, 4, 2)), (3, (1, 2, 3))])
def test_shaking_force_and_couple_equal_the_textbook_sums(n, order):
    spec = _engine(n, order, reciprocating_mass=M_REC)
    theta = np.random.default_rng(1).uniform(0, 4 * math.pi, 50)
    w = engine_wrench(spec, ZERO, theta, W, exact=False)
    per_cyl = _textbook_force(spec, theta)
    np.testing.assert_allclose(w.force[:, 2], per_cyl.sum(axis=1), atol=1e-9 * M_REC * R * W**2)
    np.testing.assert_allclose(w.force[:, :2], 0, atol=1e-9 * M_REC * R * W**2)
    z = np.asarray(spec.cylinder_positions)
    # e_a = y, e_c = z: z_i e_y × F_i e_z = z_i F_i e_x, the rocking couple about the third axis e_t = x
    np.testing.assert_allclose(w.rocking_moment[:, 0], (per_cyl * z).sum(axis=1), atol=1e-9 * M_REC * R * W**2)


def test_inline_four_first_order_cancels_and_second_adds_fourfold():
    o = engine_orders(_engine(4, (1, 3, 4, 2), reciprocating_mass=M_REC), ZERO, W, exact=False)
    mrw = M_REC * R * W**2
    assert np.abs(o.force[o.at(1)]).max() < 1e-9 * mrw
    assert abs(o.force[o.at(2), 2]) == pytest.approx(4 * mrw * LAM, rel=1e-12)
    # mirror-symmetric crank: no rocking couple (about x, z; about the crank axis y acts the inertia torque)
    assert np.abs(o.moment[[o.at(1), o.at(2)]][:, [0, 2]]).max() < 1e-9 * mrw * PITCH


def test_exact_kinematics_follow_the_slider_cranks_fourier_series():
    # ẍ = −rω²[cos θ + (λ + λ³/4 + 15λ⁵/128) cos 2θ − (λ³/4 + 3λ⁵/16) cos 4θ + …] (the standard series)
    o = engine_orders(_engine(4, (1, 3, 4, 2), reciprocating_mass=M_REC), ZERO, W)
    mrw = M_REC * R * W**2
    assert np.abs(o.force[o.at(1)]).max() < 1e-9 * mrw  # the exact first order is cos θ alone: it still cancels
    # (the series' next term, (35/512)·λ⁷, is 1e-4 of the second order: the tolerance)
    assert abs(o.force[o.at(2), 2]) == pytest.approx(4 * mrw * (LAM + LAM**3 / 4 + 15 * LAM**5 / 128), rel=2e-4)
    # the fourth order's series converges slowly (its λ⁷ term is 0.7 %): checked to 1 %, and exactly against a
    # quadrature of the textbook closed form ẍ/rω² = −cos θ − λ(cos 2θ + λ² sin⁴θ)/(1 − λ² sin²θ)^(3/2)
    assert abs(o.force[o.at(4), 2]) == pytest.approx(4 * mrw * (LAM**3 / 4 + 3 * LAM**5 / 16), rel=1e-2)

    def accel(th):
        s2 = math.sin(th) ** 2
        return -math.cos(th) - LAM * (math.cos(2 * th) + LAM**2 * s2**2) / (1 - LAM**2 * s2) ** 1.5

    for k in (2, 4, 6):
        coef = quad(lambda th: accel(th) * math.cos(k * th), 0, 2 * math.pi, limit=200)[0] / math.pi
        assert abs(o.force[o.at(k), 2]) == pytest.approx(4 * mrw * abs(coef), rel=1e-9)


def test_inline_three_forces_cancel_and_the_textbook_rocking_couples_remain():
    spec = _engine(3, (1, 2, 3), reciprocating_mass=M_REC)
    o = engine_orders(spec, ZERO, W, exact=False)
    mrw = M_REC * R * W**2
    for k in (1, 2):
        assert np.abs(o.force[o.at(k)]).max() < 1e-9 * mrw
    # cylinders at −a, 0, a, cranks 120° apart: primary √3·m r ω² a, secondary √3·m r ω² λ a, about e_t (x)
    assert np.abs(o.moment[o.at(1)]) == pytest.approx([math.sqrt(3) * mrw * PITCH, 0, 0], abs=1e-9 * mrw)
    assert np.abs(o.moment[o.at(2)]) == pytest.approx([math.sqrt(3) * mrw * PITCH * LAM, 0, 0], abs=1e-9 * mrw)
    # and the inertia torque's third order about the crank, 3 × (3λ/4)·m r² ω² (single cylinder's textbook series)
    assert abs(o.inertia_torque[o.at(3)]) == pytest.approx(9 * LAM / 4 * M_REC * R**2 * W**2, rel=1e-12)


def test_single_cylinder_inertia_torque_is_the_textbook_series():
    spec = _engine(1, (1,), reciprocating_mass=M_REC)
    th = np.linspace(0, 4 * math.pi, 37)
    ti = engine_wrench(spec, ZERO, th, W, exact=False).inertia_torque
    ref = M_REC * R**2 * W**2 * (LAM / 4 * np.sin(th) - np.sin(2 * th) / 2 - 3 * LAM / 4 * np.sin(3 * th)
                                 - LAM**2 / 4 * np.sin(4 * th))
    np.testing.assert_allclose(ti, ref, atol=1e-12 * M_REC * R**2 * W**2)


def test_rotating_unbalance_is_a_force_of_constant_size_turning_with_the_pin():
    spec = _engine(1, (1,), rotating_mass=2.0, counterweight_share=0.25)
    th = np.linspace(0, 4 * math.pi, 25)
    f = engine_wrench(spec, ZERO, th, W).force
    np.testing.assert_allclose(np.linalg.norm(f, axis=1), 1.5 * R * W**2, rtol=1e-12)
    np.testing.assert_allclose(f[:, 2], 1.5 * R * W**2 * np.cos(th), atol=1e-9)  # along the bore at TDC


def test_a_ninety_degree_v_twin_on_one_pin_has_a_rotating_primary_of_one_cylinders_size():
    # Bores ±45° about the crank, one shared pin (firing 450°/270°): the two primaries add to m r ω² along the pin.
    spec = EngineSpec(2, (1, 2), A, R, L, (0.0, 0.0), (0, 0, 0), (0, 1, 0), (0, 0, 1), reciprocating_mass=M_REC,
                      firing_intervals=(math.radians(450), math.radians(270)),
                      bank_angles=(math.radians(-45), math.radians(45)), crankcase_pressure=0.0)
    assert spec.throw_angles[0] == pytest.approx(spec.throw_angles[1])
    f1 = engine_orders(spec, ZERO, W, max_order=2, exact=False).force[1]  # order 1
    mrw = M_REC * R * W**2
    assert abs(f1[2]) == pytest.approx(mrw) and abs(f1[0]) == pytest.approx(mrw) and abs(f1[1]) < 1e-9 * mrw
    assert abs(np.angle(f1[0] / f1[2])) == pytest.approx(math.pi / 2)  # a circle, not a line


def test_balance_shafts_cancel_their_order_by_the_declared_share():
    base = dict(reciprocating_mass=M_REC, rotating_mass=1.0, counterweight_share=0.0)
    none = engine_orders(_engine(4, (1, 3, 4, 2), **base), ZERO, W)
    for share in (1.0, 0.5):
        o = engine_orders(_engine(4, (1, 3, 4, 2), balance_shafts=(BalanceShaft(2, share),), **base), ZERO, W)
        np.testing.assert_allclose(o.force[o.at(2)], (1 - share) * none.force[none.at(2)], atol=1e-9)
        np.testing.assert_allclose(o.force[o.at(4)], none.force[none.at(4)], atol=1e-9)  # other orders untouched
    three = dict(reciprocating_mass=M_REC)
    bare = engine_orders(_engine(3, (1, 2, 3), **three), ZERO, W)
    o = engine_orders(_engine(3, (1, 2, 3), balance_shafts=(BalanceShaft(1, 1.0),), **three), ZERO, W)
    assert np.abs(o.moment[o.at(1)]).max() < 1e-9 * np.abs(bare.moment[bare.at(1)]).max()
    np.testing.assert_allclose(o.moment[o.at(2)], bare.moment[bare.at(2)], atol=1e-9)
    # offset along the crank by d, the cancelling force leaves its own couple d × F about the centre
    off = engine_orders(_engine(4, (1, 3, 4, 2), balance_shafts=(BalanceShaft(2, 1.0, (0.0, 0.1, 0.0)),), **base),
                        ZERO, W)
    assert abs(off.moment[off.at(2), 0]) == pytest.approx(0.1 * abs(none.force[none.at(2), 2]), rel=1e-9)


def test_cylinder_to_cylinder_variation_gives_half_orders_by_superposition():
    curve = PressureCurve.from_table(np.radians(np.arange(-360, 360, 30.0)),
                                     1e5 + 4e6 * np.exp(-(np.arange(-360, 360, 30.0) / 60.0) ** 2))
    even = engine_orders(_engine(4, (1, 3, 4, 2)), curve, W)
    assert np.abs(even.moment[[even.at(0.5), even.at(1), even.at(1.5)]]).max() < 1e-9 * np.abs(even.moment).max()
    weak = engine_orders(_engine(4, (1, 3, 4, 2), pressure_scale=(1, 1, 0.9, 1)), curve, W)
    alone = engine_orders(_engine(4, (1, 3, 4, 2), pressure_scale=(0, 0, 1, 0)), curve, W)
    np.testing.assert_allclose(weak.moment - even.moment, -0.1 * alone.moment, atol=1e-9 * np.abs(alone.moment).max())
    assert abs(weak.moment[weak.at(0.5), 1]) > 0.01 * abs(even.moment[even.at(2), 1])
    late = engine_orders(_engine(4, (1, 3, 4, 2), phase_offset=(0, math.radians(3), 0, 0)), curve, W)
    assert abs(late.moment[late.at(0.5), 1]) > 1e-3 * abs(even.moment[even.at(2), 1])
    # the mean gas torque is that cylinder's share less
    assert mean_gas_torque(_engine(4, (1, 3, 4, 2), pressure_scale=(1, 1, 0.9, 1)), curve) == pytest.approx(
        0.975 * mean_gas_torque(_engine(4, (1, 3, 4, 2)), curve), rel=1e-9)


@pytest.mark.parametrize("change, field", [
    (dict(firing_order=(1, 3, 3, 2)), "firing_order"), (dict(firing_order=(1, 2, 3)), "firing_order"),
    (dict(reciprocating_mass=-0.1), "reciprocating_mass"), (dict(rotating_mass=-1), "rotating_mass"),
    (dict(rod_length=0.04), "rod_length"), (dict(cylinder_axis=(0, 1, 1)), "cylinder_axis"),
    (dict(crank_axis=(0, 0, 0)), "crank_axis"), (dict(firing_intervals=(1, 1, 1, 1)), "firing_intervals"),
    (dict(cylinder_positions=(0, 1)), "cylinder_positions"), (dict(pressure_scale=(1, 1, -1, 1)), "pressure_scale"),
    (dict(counterweight_share=1.5), "counterweight_share"), (dict(piston_area=0), "piston_area"),
    (dict(gas_share=2.0), "gas_share"),
    (dict(balance_shafts=(BalanceShaft(2),), cylinders=0), "cylinders"),
])
def test_bad_engine_data_names_the_field(change, field):
    args = dict(cylinders=4, firing_order=(1, 3, 4, 2), piston_area=A, crank_radius=R, rod_length=L,
                cylinder_positions=(0, 0, 0, 0), crank_centre=(0, 0, 0), crank_axis=(0, 1, 0), cylinder_axis=(0, 0, 1))
    args.update(change)
    with pytest.raises(ValueError, match=rf"^{field}: "):
        EngineSpec(**args)


@pytest.mark.parametrize("kw, field", [(dict(order=0.7), "order"), (dict(order=2, share=1.2), "share"),
                                       (dict(order=2, position=(1, 2)), "position")])
def test_bad_balance_shaft_names_the_field(kw, field):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        BalanceShaft(**kw)


def test_the_papers_drive_is_the_special_case_of_engine_data(model):
    # eq. 5's kinematics, the constant P, a crankcase at 0, no masses, the paper's 1 % and a crank turning about −y:
    # one 2nd order of 17.2 N·m on the pitch, M_y = 17.2 sin 2θ, nothing else (the model's own drive, eq. 6)
    from suv_mj.model.excitation import gas_torque_amplitude

    ex = model.excitation
    spec = inline_engine(4, (1, 3, 4, 2), ex.piston_area, ex.crank_radius, ex.rod_length, crankcase_pressure=0.0,
                         crank_axis=(0, -1, 0), gas_share=ex.fraction)
    o = engine_orders(spec, PressureCurve.constant(ex.pressure), W, max_order=6, exact=False)
    amp = gas_torque_amplitude(ex)
    assert amp == pytest.approx(17.2, rel=5e-3)
    np.testing.assert_allclose(o.moment[o.at(2)], [0, -1j * amp, 0], atol=1e-9 * amp)
    others = np.delete(np.abs(o.moment), o.at(2), axis=0)
    assert others.max() < 1e-9 * amp and np.abs(o.force).max() < 1e-9 * amp
