"""Typed parameters and the one way to make a variant: ``Model.with_params`` against the model file written back
and read again, the variant rule's fast matrices against MuJoCo's linearisation of the variant built anew, and a
parameter being one parameter under every spelling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import MODELS, random_vehicle
from suv_mj.analyses.context import AnalysisContext
from suv_mj.dynamics import linear
from suv_mj.model import ModelError, ParamSet, dumps, load, loads
from suv_mj.model.params import Override

SHIPPED = [MODELS / "suv_idle.toml", *sorted((MODELS / "examples").glob("*.toml"))]


def _parts_equal(a, b) -> None:
    """The two models' parts, field by field, exactly."""
    assert list(a.bodies) == list(b.bodies)
    for name in a.bodies:
        x, y = a.bodies[name], b.bodies[name]
        assert (x.mass, x.dofs) == (y.mass, y.dofs), name
        for f in ("inertia", "com", "size", "measurement_points"):
            assert np.array_equal(getattr(x, f), getattr(y, f)), (name, f)
    for x, y in zip(a.connectors, b.connectors, strict=True):
        assert (x.key, x.kind, x.body_a, x.body_b, x.stiffness, x.damping) == \
            (y.key, y.kind, y.body_a, y.body_b, y.stiffness, y.damping)
        assert np.array_equal(x.points, y.points) and np.array_equal(x.directions, y.directions), x.key
    for x, y in zip(a.joints, b.joints, strict=True):
        assert (x.key, x.parent, x.child, dict(x.hinges)) == (y.key, y.parent, y.child, dict(y.hinges))
        assert np.array_equal(x.point, y.point)
    assert (a.excitation, a.solver, a.seat.body, a.seat.level_reference) == \
        (b.excitation, b.solver, b.seat.body, b.seat.level_reference)
    assert np.array_equal(a.seat.point, b.seat.point)


def _random_set(model, rng: np.random.Generator, geometry: bool) -> ParamSet:
    """A random set over the model's masses, stiffnesses and dampings (ratios 0.7–1.4), a body's inertia of its own
    now and then, and with ``geometry`` a connector group's points moved by a few millimetres."""
    part = [k for k, p in ((k, model.params[k]) for k in model.values) if p.role == "part" and not k.endswith("inertia")]
    keys = list(rng.choice(part, size=min(len(part), int(rng.integers(1, 6))), replace=False))
    values = {k: float(model.values[k]) * float(rng.uniform(0.7, 1.4)) for k in keys}
    body = str(rng.choice(list(model.bodies)))
    if rng.random() < 0.3 and f"{body}.mass" not in values:
        values[f"{body}.inertia"] = np.asarray(model.values[f"{body}.inertia"]) * [1.1, 1.05, 1.0, 0, 0, 0] + \
            np.asarray(model.values[f"{body}.inertia"]) * [0, 0, 0, 1, 1, 1]
    p = ParamSet.of(model, values, source="test: random set")
    if geometry and model.connectors:
        c = model.connectors[int(rng.integers(len(model.connectors)))]
        p = p | ParamSet.of(model, {f"{c.key}.points": np.asarray(c.points) + rng.uniform(-0.004, 0.004, c.points.shape)},
                            source="test: moved")
    return p


@settings(max_examples=30)
@given(seed=st.integers(0, 10_000), geometry=st.booleans())
def test_a_variant_is_the_model_file_written_back_with_the_set_applied(seed, geometry):
    """model.with_params(p) == loads(dumps(model.with_params(p))): the same values, provenance, parts and digest,
    on random vehicles; a set that moves no geometry shares the model's geometry object."""
    model = loads(random_vehicle(seed % 97), f"random{seed % 97}.toml")
    p = _random_set(model, np.random.default_rng(seed), geometry)
    try:
        variant = model.with_params(p)
    except ModelError:  # a random set may push a part outside its plausible band: refused like a file would be
        return
    again = loads(dumps(variant), "again.toml")
    assert dict(again.values).keys() == dict(variant.values).keys()
    for k in variant.values:
        a, b = variant.values[k], again.values[k]
        assert (a == b) if isinstance(a, (str, tuple)) else np.array_equal(a, b), k
    assert dict(again.provenance) == dict(variant.provenance)
    assert again.digest == variant.digest
    _parts_equal(variant, again)
    assert (variant.geometry is model.geometry) == (not geometry or not model.connectors)
    for k in p:
        assert variant.provenance[k] == p.sources[k]


@settings(max_examples=12)
@given(seed=st.integers(0, 10_000))
def test_the_fast_matrices_equal_mujocos_linearisation_of_the_variant_built_anew(seed):
    """The variant rule's fast path (the parametric matrices, an inertia of its own as Jωᵀ ΔI Jω) against
    ``linearize`` of the variant compiled from scratch."""
    model = loads(random_vehicle(seed % 97), f"random{seed % 97}.toml")
    p = _random_set(model, np.random.default_rng(seed), geometry=False)
    try:
        variant = model.with_params(p)
    except ModelError:
        return
    ctx = AnalysisContext(model)
    plan = ctx.plan(p)
    assert plan.fast and plan.model.digest == variant.digest
    fast = ctx.variant(plan).system
    fresh = linear.linearize(variant)
    for a, b in ((fast.M, fresh.M), (fast.K, fresh.K), (fast.C, fresh.C)):
        assert np.allclose(a, b, rtol=1e-6, atol=1e-6 * np.abs(b).max())


def test_the_shipped_models_round_trip_through_a_variant():
    for path in SHIPPED:
        model = load(path)
        key = next(k for k in model.values if k.endswith(".stiffness"))
        variant = model.with_params(ParamSet.scaled(model, {key: 1.25}))
        again = loads(dumps(variant))
        assert again.digest == variant.digest != model.digest
        _parts_equal(variant, again)


def test_a_mass_carries_its_inertia_unless_the_set_gives_it():
    model = load()
    scaled = model.with_params(ParamSet.scaled(model, {"radiator.mass": 1.2}))
    assert np.array_equal(scaled.values["radiator.inertia"], np.asarray(model.values["radiator.inertia"]) * 1.2)
    inertia = np.asarray(model.values["radiator.inertia"]) * 0.9
    own = model.with_params({"radiator.mass": 12.0, "radiator.inertia": inertia})
    assert np.array_equal(own.values["radiator.inertia"], inertia)
    assert own.provenance["radiator.inertia"] == "set"
    assert scaled.provenance["radiator.inertia"].startswith("follows radiator.mass")


def test_the_engine_speed_and_the_frequency_follow_each_other_unless_both_are_given():
    model = load()
    faster = model.with_params({"excitation.engine_speed": "900 rpm"})
    assert faster.excitation.frequency == pytest.approx(2 * 900 / 60)
    both = model.with_params({"excitation.engine_speed": 900 * 2 * np.pi / 60, "excitation.frequency": 30.0})
    assert (both.excitation.frequency, both.excitation.rpm) == (30.0, pytest.approx(900))
    with pytest.raises(ModelError, match="not order × engine speed"):
        model.with_params({"excitation.engine_speed": "900 rpm", "excitation.frequency": "40 Hz"})


def test_an_alias_is_the_same_parameter():
    """Schema 1's joint keys name the same parameter as schema 2's: one handle, and one value per set."""
    model = load()
    assert model.params["floor_joints.c1.bending_stiffness"] is model.params["joints.c1.ry.stiffness"]
    assert model.params["joints.c1.ry.stiffness"].aliases == ("floor_joints.c1.bending_stiffness",)
    with pytest.raises(ModelError, match=r"the same parameter as joints\.c1\.ry\.stiffness"):
        ParamSet.of(model, {"joints.c1.ry.stiffness": 3e6, "floor_joints.c1.bending_stiffness": 2e6})
    with pytest.raises(ModelError, match=r"^--scale floor_joints\.c1\.bending_stiffness: the same parameter as "
                                         r"--set joints\.c1\.ry\.stiffness"):
        ParamSet.from_overrides(model, [Override("set", "joints.c1.ry.stiffness", "3e6 N*m/rad"),
                                        Override("scale", "floor_joints.c1.bending_stiffness", 1.1)])


def test_a_param_carries_its_unit_provenance_and_role():
    model = load()
    p = model.params["radiator.bushing.stiffness"]
    assert (p.unit, p.role, p.provenance) == ("N/m", "part", model.provenance["radiator.bushing.stiffness"])
    assert model.params["radiator.bushing.points"].role == "geometry"
    assert model.params["excitation.frequency"].role == "drive"
    assert model.params["radiator.dofs"].role == "structure"
    with pytest.raises(ModelError, match="the model's structure"):
        ParamSet.of(model, {"radiator.dofs": ("z",)})
    with pytest.raises(ModelError, match="unknown key"):
        ParamSet.of(model, {"radiator.colour": 1.0})
