"""``suv-mj update`` refuses, before any work, a test inconsistent with the model and the misleading inputs of
issue 31's classes A, B and E: each in one exact line naming the file, key or option, exit 2, nothing written.

The cases are made by random bad edits (Hypothesis) where a family of them exists: frequencies outside any
plausible range, tolerances that are no percentage, signs that are not ±1.
"""

from __future__ import annotations


import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from helpers import MODELS, SHIPPED_TEXT, refused
from suv_mj.dynamics import linear
from suv_mj.dynamics.assembly import assemble
from suv_mj.model import load

pytest.importorskip("pyuff")
FAST = settings(max_examples=12, suppress_health_check=[HealthCheck.function_scoped_fixture])
TABLE = '[test]\nsource = "a lab"\n{head}\n[modes]\n"radiator.bounce" = "{f} Hz"\n'
VARS = ["--vars", "radiator.bushing.stiffness"]


@pytest.fixture(scope="module")
def frequency_span():
    md = linear.modes(assemble(load()))
    return float(md.frequency_hz.min()), float(md.frequency_hz.max())


def _table(tmp_path, f: str, head: str = "", name: str = "t.toml"):
    path = tmp_path / name
    path.write_text(TABLE.format(f=f, head=head), encoding="utf-8")
    return path


@FAST
@given(st.floats(1e-320, 0.999), st.booleans())
def test_a_frequency_outside_any_plausible_range_is_refused(tmp_path, capsys, frequency_span, x, low):
    """Class A (and B's infinite error percentage, 1e-320 Hz): a test frequency more than 10 times below the
    model's lowest mode or above its highest."""
    lo, hi = frequency_span
    f = lo / 10 * x if low else hi * 10 / max(x, 1e-12)
    path = _table(tmp_path, repr(f))
    out = tmp_path / "run"
    refused(capsys, ["update", path, *VARS, "--out", out],
            f"{path}: modes.radiator.bounce: {f:.4g} Hz lies more than 10 times outside the model's modes "
            f"({lo:.3g}-{hi:.3g} Hz): not a mode of this vehicle (a test of another one, or a unit slip?)",
            where=tmp_path)


@FAST
@given(st.sampled_from([('"0 %"', "between"), ('"0.0 %"', "between"), ('"100 %"', "between"), ('"250 %"', "between"),
                        ('"1e400 %"', "between"), ('"-1 %"', "no"), ('"one %"', "no"), ('"1"', "no"), ("0.01", "no"),
                        ("true", "no"), ('"%"', "no")]))
def test_a_tolerance_that_is_no_percentage_or_no_uncertainty_is_refused(tmp_path, capsys, case):
    """Class E: `tolerance = "0 %"` is a percentage, of no uncertainty: told so, not that it is no percentage."""
    import tomllib

    raw, kind = case
    path = _table(tmp_path, "20", head=f"tolerance = {raw}")
    value = tomllib.loads(f"x = {raw}")["x"]
    expect = (f"{path}: test.tolerance: {value!r} must lie between 0 % and 100 %" if kind == "between"
              else f"{path}: test.tolerance: {value!r} is not a percentage such as \"1 %\"")
    refused(capsys, ["update", path, *VARS, "--out", tmp_path / "run"], expect, where=tmp_path)


@FAST
@given(st.lists(st.sampled_from([0, 2, -2, 0.5, 1e308, -0.999, 3]), min_size=1, max_size=1), st.integers(0, 3))
def test_a_mode_name_pattern_with_anything_but_signs_is_refused(tmp_path, capsys, bad, at):
    """Class A: `[mode_names]` patterns hold ±1 per connector instance; 0 used to end in a traceback."""
    pattern = [1, 1, -1, -1]
    pattern[at] = bad[0]
    old = '"floor.pitch" = { strain = ["suspension.front", "suspension.rear"], pattern = [1, 1, -1, -1] }'
    assert old in SHIPPED_TEXT
    model = tmp_path / "m.toml"
    model.write_text(SHIPPED_TEXT.replace(old, old.replace("[1, 1, -1, -1]", repr(pattern))), encoding="utf-8")
    path = _table(tmp_path, "20")
    refused(capsys, ["update", path, "--model", model, *VARS, "--out", tmp_path / "run"],
            f"{model}: mode_names.floor.pitch.pattern[{at}]: {bad[0]!r}; a pattern holds signs, 1 or -1, one per "
            "connector instance", where=tmp_path)


def _own_modes(path, model, repeat: int = 1):
    from suv_mj.analyses import modeid
    from suv_mj.lab import exports, uff

    sys_ = assemble(model)
    md = linear.modes(sys_)
    sets = exports.modes_datasets(model, sys_, md, modeid.identify(model, sys_, md))
    return uff.write(path, sets[:1] + sets[1:] * repeat)


def test_a_test_with_more_modes_than_the_model_has_is_refused(tmp_path, capsys):
    """Class A: 26 modes against the 13 of the model (it used to end in the assignment's traceback)."""
    path = _own_modes(tmp_path / "twice.uff", load(), repeat=2)
    refused(capsys, ["update", path, *VARS, "--out", tmp_path / "run"],
            f"{path}: 26 test modes, more than the 13 the model has: a test of another vehicle? (compare-test "
            "shows which of its modes pair with this model)", where=tmp_path)


def test_a_test_of_another_vehicle_is_refused(tmp_path, capsys):
    """Class A: the compact car's own modes (20 of them, at its own points) against the shipped SUV."""
    path = _own_modes(tmp_path / "compact.uff", load(MODELS / "examples" / "compact_3cyl.toml"))
    err = refused(capsys, ["update", path, *VARS, "--out", tmp_path / "run"], f"{path}: ", where=tmp_path)
    assert "a test of another vehicle?" in err


def test_bounds_from_the_files_design_variables_are_blamed_on_the_file(tmp_path, capsys):
    """Class E: declared bounds that exclude the present value name the file's design.variables key, with and
    without --vars (a key given without bounds takes the declared ones)."""
    old = '"radiator.mass" = { value = [0.8, 1.2]'
    assert old in SHIPPED_TEXT
    model = tmp_path / "m.toml"
    model.write_text(SHIPPED_TEXT.replace(old, '"radiator.mass" = { value = [1.1, 1.2]'), encoding="utf-8")
    path = _table(tmp_path, "20")
    tail = "the bounds 1.1:1.2 exclude the present value (ratio 1); an update starts from the model file's value of radiator.mass"
    refused(capsys, ["update", path, "--model", model, "--out", tmp_path / "run"],
            f"{model}: design.variables.radiator.mass: {tail}", where=tmp_path)
    refused(capsys, ["update", path, "--model", model, "--vars", "radiator.mass", "--out", tmp_path / "run"],
            f"{model}: design.variables.radiator.mass (the bounds of --vars radiator.mass): {tail}", where=tmp_path)


@pytest.mark.parametrize("option", ["--setup", "--vars"])
def test_a_bad_key_is_reported_under_its_own_option(tmp_path, capsys, option):
    """Class E: a bad --setup key is reported as --setup, not as --vars."""
    path = _table(tmp_path, "20")
    refused(capsys, ["update", path, option, "radiator.stiffness", "--out", tmp_path / "run"],
            f"{option} radiator.stiffness: 'radiator.stiffness' is not a mass, stiffness or damping of the model",
            where=tmp_path)


def test_files_saved_with_a_byte_order_mark_are_read(tmp_path, capsys, monkeypatch):
    """Class E: a CSV of cases saved by a spreadsheet ("UTF-8 with BOM") has its first column `name`; a test table
    with a BOM is read too."""
    import json

    from suv_mj.cli import app as cli

    cases = tmp_path / "cases.csv"
    cases.write_bytes("\ufeffname,scale:radiator.mass\nheavier,1.1\n".encode("utf-8"))
    assert cli.main(["whatif", "--cases", str(cases), "--json", "--out", str(tmp_path / "w")]) == 0
    assert json.loads(capsys.readouterr().out)["cases"][0]["name"] == "heavier"
    table = tmp_path / "bom.toml"
    table.write_bytes(("\ufeff" + TABLE.format(f="20", head="")).encode("utf-8"))
    assert cli.main(["update", str(table), *VARS, "--no-repredict", "--json", "--out", str(tmp_path / "u")]) == 0
    assert json.loads(capsys.readouterr().out)["test_modes"] == 1
