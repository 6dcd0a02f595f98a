"""Gas torque of eqs. 5–6 against the paper's printed numbers and the closed-form four-cylinder sum."""

import numpy as np
import pytest

from suv_mj.model.excitation import (
    cylinder_torque, engine_torque, full_gas_torque_amplitude, gas_torque, gas_torque_amplitude,
)


def test_four_cylinder_sum_cancels_first_order_and_equals_eq6():
    P, A, r, l = 9.45e6, 5728e-6, 0.048, 0.145  # paper eq. 6, SI
    w = 2 * np.pi * 830 / 60
    t = np.linspace(0, 10 * 2 * np.pi / w, 4000, endpoint=False)  # ten whole crank revolutions
    total = engine_torque(t, w, P, A, r, l)
    np.testing.assert_allclose(total, 2 * P * A * r**2 / l * np.sin(2 * w * t), atol=1e-9 * P * A * r)
    # The first order (crank frequency) is gone from the sum but present in one cylinder.
    one = cylinder_torque(t, w, P, A, r, l)
    basis = np.sin(w * t)
    assert abs(np.dot(total, basis)) < 1e-9 * abs(np.dot(one, basis))


def test_paper_numbers(model):
    # "2PAr^2/l = 1.72 x 10^6 N mm" and 1 % of it, 17.2 N m (paper sec.2)
    assert full_gas_torque_amplitude(model.excitation) == pytest.approx(1.72e3, rel=5e-3)
    assert gas_torque_amplitude(model.excitation) == pytest.approx(17.2, rel=5e-3)


def test_excitation_frequency_is_27_7_hz_not_2x(model):
    """Erratum 1: the drive is at 2ω = 2π·27.7 = 174.0 rad/s, not at 348.09 rad/s (= 2 × 2π·27.7): over whole periods
    of 27.7 Hz its whole amplitude is at 27.7 Hz and none at 55.4 Hz."""
    from suv_mj.dynamics.spectrum import harmonic

    f = model.excitation.frequency
    assert f == 27.7 and 2 * np.pi * f == pytest.approx(174.04, abs=0.01)
    periods, per = 20, 64
    t = np.arange(periods * per) / (per * f)
    m = gas_torque(t, model.excitation)
    assert abs(harmonic(m, periods)) == pytest.approx(gas_torque_amplitude(model.excitation), rel=1e-12)
    assert abs(harmonic(m, 2 * periods)) < 1e-12 * gas_torque_amplitude(model.excitation)
