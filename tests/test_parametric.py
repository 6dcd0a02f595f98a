"""The fast what-if path against the full path (MJCF regenerated, re-linearised) and against patching."""

import numpy as np
import pytest

from suv_mj.dynamics import linear, mjcf, simulate
from suv_mj.dynamics.context import ModelContext
from helpers import TABLE4_KEYS as DESIGN_VARIABLES
from suv_mj.model import ModelError, Override
from suv_mj.dynamics.parametric import ParametricSystem


@pytest.fixture(scope="module")
def ps(model):
    return ParametricSystem.build(model)


def test_parts_rebuild_the_matrices(ps):
    M, K, C = ps.matrices()
    for ours, ref in ((M, ps.base.M), (K, ps.base.K), (C, ps.base.C)):
        assert np.max(np.abs(ours - ref)) < 1e-6 * np.max(np.abs(ref))


def test_batch_levels_equal_the_full_path(model, ps):
    rng = np.random.default_rng(7)
    ratios = rng.uniform(0.5, 2.0, size=(4, len(DESIGN_VARIABLES)))
    X = ratios * np.array([ps.present[k] for k in DESIGN_VARIABLES])
    fast = ps.seat_levels(DESIGN_VARIABLES, X)
    for row, level in zip(X, fast):
        variant = model.with_overrides([Override("set", k, v) for k, v in zip(DESIGN_VARIABLES, row)])
        assert level == pytest.approx(linear.seat_level(variant)[0], abs=1e-3)


def test_variant_system_modes_equal_the_full_path(model, ps):
    changes = {"radiator.bushing.stiffness": 2 * ps.present["radiator.bushing.stiffness"],
               "intercooler.mass": 6.0, "floor_joints.c2.torsion_stiffness": 2.5e6}
    variant = model.with_overrides([Override("set", k, v) for k, v in changes.items()])
    ours = linear.modes(ps.system(changes)).frequency_hz
    ref = linear.modes(linear.linearize(variant)).frequency_hz
    np.testing.assert_allclose(ours, ref, rtol=1e-6)


def test_geometry_is_not_a_fast_key(ps):
    with pytest.raises(ModelError, match="not a mass, stiffness or damping"):
        ps.seat_levels(["seat.point"], np.zeros((1, 1)))


def test_patched_mjmodel_equals_recompiled(model):
    variant = model.with_overrides([Override("scale", "radiator.mass", 1.3),
                                    Override("scale", "intercooler.bushing.stiffness", 1.7),
                                    Override("scale", "floor_joints.c1.bending_damping", 2.0)])
    fresh = mjcf.compile_model(variant)
    patched = mjcf.compile_model(model)
    mjcf.patch_model(patched, variant)
    for field in ("body_mass", "body_inertia", "tendon_stiffness", "tendon_damping", "jnt_stiffness", "dof_damping"):
        np.testing.assert_allclose(getattr(patched, field), getattr(fresh, field), rtol=1e-12, atol=1e-12)
    assert simulate.idle(variant, context=ModelContext(variant, None, patched)).level_db == pytest.approx(
        simulate.idle(variant, context=ModelContext(variant, None, fresh)).level_db, abs=1e-9)
