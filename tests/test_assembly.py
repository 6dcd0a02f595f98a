"""The numpy assembly (the calibration's inner model) against MuJoCo's linearisation and the Lagrange formulation."""

import numpy as np
import pytest

from suv_mj.dynamics import assembly, kinematics, lagrange, linear
from suv_mj.calibration import calibrate


@pytest.fixture(scope="module")
def tilted(model):
    """The shipped model with every freed line of action turned off its prior: hoses, bushings, mounts."""
    calib = calibrate.load_calibration()
    params = [p for p in calib.fitted if p.kind != "component"]
    rng = np.random.default_rng(7)
    x = [p.lower + (0.2 + 0.6 * rng.random()) * (p.upper - p.lower) for p in params]
    return calibrate.apply(model, params, x)


@pytest.mark.parametrize("which", ["shipped", "tilted"])
def test_assembly_matches_mujoco(model, tilted, which):
    m = model if which == "shipped" else tilted
    a, mj = assembly.assemble(m), linear.linearize(m)
    fa, fm = linear.modes(a).frequency_hz, linear.modes(mj).frequency_hz
    assert np.max(np.abs(fa / fm - 1)) < 1e-8
    assert abs(linear.seat_level(m, a)[0] - linear.seat_level(m, mj)[0]) < 1e-6
    np.testing.assert_allclose(a.M, mj.M, rtol=0, atol=1e-9 * np.max(np.abs(mj.M)))
    for k, row in mj.connector_rows.items():
        np.testing.assert_allclose(a.connector_rows[k], row, atol=1e-9)


def test_assembly_matches_the_lagrange_formulation(tilted):
    """Eq. 26 in the paper's 19 constrained coordinates gives the same roots as the 13-coordinate tree."""
    f_tree = linear.modes(assembly.assemble(tilted)).frequency_hz
    f_lag = lagrange.natural_frequencies(lagrange.assemble(tilted))
    np.testing.assert_allclose(f_tree, f_lag, rtol=1e-8)


def test_point_jacobian_is_a_rigid_motion(model):
    """A small rotation of the rear floor about C2 moves C2 itself not at all, and a point 1 m behind it by 1 m·θ."""
    i = linear.dof_names(model).index("rear_floor.ry")
    c2 = model.joint("c2").point
    assert np.allclose(kinematics.point_jacobian(model, "rear_floor", c2)[:, i], 0)
    j = kinematics.point_jacobian(model, "rear_floor", c2 + [-1.0, 0, 0])[:, i]
    assert j == pytest.approx([0, 0, 1.0])  # θy × (−1, 0, 0) = (0, 0, θy)
