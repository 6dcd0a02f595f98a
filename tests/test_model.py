"""Loader and overrides: SI conversion, provenance, validation of bad values, mass scaling."""

import numpy as np
import pytest

from helpers import TABLE4_KEYS as DESIGN_VARIABLES
from suv_mj.model import ModelError, Override, load, parse_override


def test_si_conversion_and_provenance(model):
    assert model.connector("radiator.bushing").stiffness == pytest.approx(53.3e3)  # N/mm → N/m
    assert model.excitation.pressure == pytest.approx(9.45e6)  # N/mm² → Pa
    assert model.excitation.piston_area == pytest.approx(5728e-6)
    assert model.excitation.fraction == pytest.approx(0.01)
    assert model.provenance["radiator.bushing.stiffness"].startswith("paper:Table 2")
    assert "erratum:2" in model.provenance["floor_joints.c1.bending_stiffness"]
    assert all(model.provenance[k] for k in model.provenance)


def test_every_numeric_leaf_has_a_provenance(model):
    numeric = [k for k, v in model.values.items() if not isinstance(v, str)]
    assert numeric and all(k in model.provenance for k in numeric)


def test_design_variables_are_keys(model):
    for key in DESIGN_VARIABLES:
        assert key in model.values


def test_scale_mass_scales_inertia(model):
    m = model.with_overrides([parse_override("scale", "radiator.mass=1.2")])
    assert m.bodies["radiator"].mass == pytest.approx(1.2 * 11.5)
    np.testing.assert_allclose(m.bodies["radiator"].inertia, 1.2 * model.bodies["radiator"].inertia)
    assert m.digest != model.digest


def test_set_with_units(model):
    m = model.with_overrides([parse_override("set", "intercooler.bushing.stiffness=0.1 kN/mm")])
    assert m.connector("intercooler.bushing").stiffness == pytest.approx(1e5)
    m = model.with_overrides([parse_override("set", "seat.point=[-0.8, 0.4, 0.35] m")])
    np.testing.assert_allclose(m.seat.point, [-0.8, 0.4, 0.35])


def test_overrides_do_not_touch_the_original(model):
    before = model.digest
    model.with_overrides([Override("scale", "powertrain.mass", 2.0)])
    assert model.digest == before


@pytest.mark.parametrize("text,message", [
    ("radiator.mass=0 kg", "must be positive"),
    ("radiator.mass=nan kg", "finite"),
    ("radiator.mass=-1 kg", "must be positive"),
    ("radiator.bushing.stiffness=-5 N/mm", "must not be negative"),
    ("radiator.bushing.stiffness=5 N/mmm", "unknown unit"),
    ("radiator.bushing.stiffness=5 kg", "wrong dimension"),
    ("radiator.bushing.stifness=5 N/mm", "unknown key"),
    ("radiator.bushing.stiffness=five N/mm", "not '<number> <unit>'"),
    ("radiator.mass", "expected KEY=VALUE"),
])
def test_bad_overrides(model, text, message):
    with pytest.raises(ModelError, match=message):
        model.with_overrides([parse_override("set", text)])


def test_non_physical_inertia_is_refused(model):
    with pytest.raises(ModelError, match="radiator.inertia"):
        model.with_overrides([Override("set", "radiator.inertia", [0.57, 0.01, 0.01, 0, 0, 0])])


@pytest.mark.parametrize("old,new,message", [
    ('mass = { value = "11.5 kg"', 'mass = { value = "-11.5 kg"', "radiator.mass: must be positive"),
    ('mass = { value = "11.5 kg"', 'mass = { value = "0 kg"', "radiator.mass: must be positive"),
    ('mass = { value = "11.5 kg"', 'mass = { value = "nan kg"', "radiator.mass: must be finite"),
    ('stiffness = { value = "53.3 N/mm"', 'stiffness = { value = "-53.3 N/mm"', "radiator.bushing.stiffness: must not be negative"),
    ('stiffness = { value = "53.3 N/mm"', 'stiffness = { value = "53.3 N/mn"', "radiator.bushing.stiffness: unknown unit"),
    ('stiffness = { value = "53.3 N/mm"', 'stiffness = { value = "53.3 N"', "radiator.bushing.stiffness: unit 'N' has the wrong dimension"),
    ('stiffness = { value = "53.3 N/mm"', 'stifness = { value = "53.3 N/mm"', "radiator.bushing.stifness: unknown key"),
    ('mass = { value = "11.5 kg", source = "paper:Table 1 (weighed)" }', 'mass = { value = "11.5 kg" }', "missing 'source'"),
    ("[radiator]\n", "[radiator]\ncolour = 3\n", "radiator.colour: unknown key"),
    ("[seat]", "[seats]", "seats: unknown key"),
])
def test_bad_files(write_model, old, new, message):
    with pytest.raises(ModelError, match=message.replace("(", r"\(")):
        load(write_model(old, new))


def test_file_level_errors(tmp_path, write_model):
    with pytest.raises(ModelError, match="no such file"):
        load(tmp_path / "missing.toml")
    with pytest.raises(ModelError, match="empty"):
        load(write_model(text="\n"))
    with pytest.raises(ModelError, match="malformed TOML"):
        load(write_model(text="[radiator\nmass = 3"))


def test_set_mass_scales_inertia_too(model):
    m = model.with_overrides([parse_override("set", "intercooler.mass=6 kg")])
    np.testing.assert_allclose(m.bodies["intercooler"].inertia, 1.2 * model.bodies["intercooler"].inertia)


def test_unit_cache_spares_pint_and_agrees_with_it(tmp_path):
    """The second load in a fresh process takes every unit from the cache (pint not imported), same values."""
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    code = ("import sys, json; from suv_mj.model import load; m = load(); "
            "print(json.dumps({'pint': 'pint' in sys.modules, 'digest': m.digest}))")
    first = json.loads(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                      check=True).stdout)
    second = json.loads(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                       check=True).stdout)
    assert first["pint"] and not second["pint"]
    assert first["digest"] == second["digest"]
    assert list(tmp_path.glob("suv-mj/units-pint-*.json"))
