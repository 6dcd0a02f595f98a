"""Cylinder pressure: the Wiebe single-zone model against the air-standard Otto cycle and its own energy balance, the
gas torque's mean against the indicated work, and the pressure table's checks."""

import math

import numpy as np
import pytest

from suv_mj.model.combustion import (
    PressureCurve, WiebeCombustion, burnt_fraction, cylinder_volume, imep, indicated_work,
)
from suv_mj.model.crank import inline_engine, mean_gas_torque

A, R, L = 5728e-6, 0.048, 0.145  # the paper's eq. 6 cylinder
RC, G = 16.5, 1.35
VD = 2 * R * A


def _closed_work(curve, start=-math.pi, stop=math.pi, n=200001):
    """∫ p dV on a fine grid of V itself (the trapezoid on V's differences: no derivative of the kinematics)."""
    th = np.linspace(start, stop, n)
    v = cylinder_volume(th, A, R, L, RC)
    p = curve(th)
    return float(np.sum((p[1:] + p[:-1]) / 2 * np.diff(v)))


def test_instantaneous_release_at_tdc_is_the_otto_cycle():
    q, p0 = 500.0, 1.0e5
    wb = WiebeCombustion(RC, p0, p0, q, 0.0, 1e-6, gamma=G)
    curve = wb.pressure_curve(A, R, L)
    vc = VD / (RC - 1)
    # after the release p V^γ = p0 V_bdc^γ + (γ−1)·V_c^(γ−1)·Q (isentropic compression, constant-volume heat
    # addition, isentropic expansion), so the peak is p0·r_c^γ + (γ−1)·Q/V_c (the grid's first point after TDC
    # lies 0.1° on: 2e-5 lower)
    th = np.radians([0.5, 30.0, 150.0])
    invariant = p0 * (vc * RC) ** G + (G - 1) * vc ** (G - 1) * q
    np.testing.assert_allclose(curve(th) * cylinder_volume(th, A, R, L, RC) ** G, invariant, rtol=2e-8)
    assert curve.peak == pytest.approx(p0 * RC**G + (G - 1) * q / vc, rel=1e-4)
    # net work η·Q with η = 1 − r_c^(1−γ), and no pumping work at equal intake and exhaust pressures
    eta = 1 - RC ** (1 - G)
    assert indicated_work(curve, A, R, L) == pytest.approx(eta * q, rel=1e-4)
    assert imep(curve, A, R, L) == pytest.approx(eta * q / VD, rel=1e-4)


def test_a_wiebe_burn_closes_its_energy_balance_and_the_gas_torque_its_work():
    p_in, p_ex = 0.95e5, 1.1e5
    wb = WiebeCombustion(RC, p_in, p_ex, 420.0, math.radians(-5), math.radians(45), gamma=G)
    curve = wb.pressure_curve(A, R, L)
    v_bdc = VD + VD / (RC - 1)
    # first law over the closed part (BDC to BDC): W = Q_released − ΔU, U = pV/(γ−1)
    p_end = float(curve(math.pi - 1e-9))
    q = 420.0 * float(burnt_fraction(math.pi, math.radians(-5), math.radians(45)))
    assert wb.heat_released() == pytest.approx(q)
    w_closed = q - (p_end - p_in) * v_bdc / (G - 1)
    assert _closed_work(curve) == pytest.approx(w_closed, rel=1e-5)
    # the whole cycle adds the pumping loop (p_in − p_ex)·V_d
    assert indicated_work(curve, A, R, L) == pytest.approx(w_closed + (p_in - p_ex) * VD, rel=1e-4)
    # the mean gas torque of four cylinders is their indicated work over the cycle's 4π (virtual work), the
    # crankcase pressure doing no net work
    engine = inline_engine(4, (1, 3, 4, 2), A, R, L)
    assert mean_gas_torque(engine, curve) == pytest.approx(4 * indicated_work(curve, A, R, L) / (4 * math.pi), rel=1e-6)
    assert 20 * curve.peak_angle > 0  # the peak comes after TDC for a burn centred after it


def test_motored_cycle_is_isentropic():
    wb = WiebeCombustion(RC, 1e5, 1e5, 0.0, 0.0, math.radians(40), gamma=G)
    curve = wb.pressure_curve(A, R, L)
    th = np.radians([-150.0, -60.0, 0.0, 30.0, 120.0])
    v = cylinder_volume(th, A, R, L, RC)
    np.testing.assert_allclose(curve(th) * v**G, 1e5 * (VD * RC / (RC - 1)) ** G, rtol=1e-9)
    assert indicated_work(curve, A, R, L) == pytest.approx(0.0, abs=1e-6 * 1e5 * VD)


def test_table_interpolates_periodically_and_refuses_a_curve_short_of_720_degrees():
    deg = np.arange(-360.0, 360.0, 0.5)
    curve = PressureCurve.from_table(np.radians(deg), 1e5 + deg**2)
    assert float(curve(math.radians(359.75))) == pytest.approx((1e5 + 359.5**2 + 1e5 + 360**2) / 2)  # wraps
    assert float(curve(math.radians(10.0 + 720))) == pytest.approx(1e5 + 100.0)
    closed = PressureCurve.from_table(np.radians([0, 360, 720]), [2e5, 3e5, 2e5])  # closing point dropped
    assert closed.angle.size == 2
    with pytest.raises(ValueError, match=r"^pressure: the table covers 600 deg"):
        PressureCurve.from_table(np.radians(np.arange(0.0, 601.0, 10.0)), np.full(61, 1e5))
    with pytest.raises(ValueError, match=r"^pressure: .*ends differ"):
        PressureCurve.from_table(np.radians([0, 360, 720]), [2e5, 3e5, 2.5e5])
    with pytest.raises(ValueError, match=r"^pressure: the crank angles must increase"):
        PressureCurve.from_table(np.radians([0, 300, 200, 700]), [1e5] * 4)
    with pytest.raises(ValueError, match=r"^pressure: a pressure is below zero"):
        PressureCurve.from_table(np.radians([0, 300, 600]), [1e5, -1, 1e5])
    with pytest.raises(ValueError, match=r"^pressure: the table spans 800 deg"):
        PressureCurve.from_table(np.radians([0, 400, 800]), [1e5] * 3)


@pytest.mark.parametrize("kw, field", [(dict(compression_ratio=1.0), "compression_ratio"),
                                       (dict(heat_release=-1.0), "heat_release"), (dict(gamma=0.9), "gamma"),
                                       (dict(start=math.radians(200)), "start"), (dict(duration=0.0), "duration")])
def test_bad_wiebe_inputs_name_the_field(kw, field):
    args = dict(compression_ratio=RC, intake_pressure=1e5, exhaust_pressure=1e5, heat_release=400.0, start=0.0,
                duration=0.7)
    args.update(kw)
    with pytest.raises(ValueError, match=rf"^{field}: "):
        WiebeCombustion(**args)
