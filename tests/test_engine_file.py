"""The engine in the model file (issue 34): its tables load into leaves with units and provenance, that --set/--scale
address and a written-back file keeps; a file without them keeps its meaning; bad input gets one line naming the key."""

from pathlib import Path

import numpy as np
import pytest

from suv_mj.cli import app as cli
from suv_mj.model import Override, dumps, load, loads

ROOT = Path(__file__).resolve().parent.parent
FULL = ROOT / "models" / "examples" / "suv_full_idle.toml"
COMPACT = ROOT / "models" / "examples" / "compact_3cyl_engine.toml"


@pytest.fixture(scope="module")
def full_text() -> str:
    return FULL.read_text()


@pytest.mark.parametrize("path", [FULL, COMPACT], ids=lambda p: p.stem)
def test_an_engine_file_written_back_loads_to_the_same_model(path):
    m = load(path)
    assert m.excitation.has_orders and m.excitation.engine is not None and set(m.excitation.transients) == {
        "start", "stop", "ac-on"}
    again = loads(dumps(m), "written back")
    assert again.digest == m.digest
    assert again.excitation.engine.mean_gas_torque == pytest.approx(m.excitation.engine.mean_gas_torque, rel=1e-12)


def test_the_engine_subtree_is_the_drive_and_every_leaf_is_addressed_by_key():
    m = load(COMPACT)
    roles = {k: m.params[k].role for k in m.values if k.startswith(("excitation.engine.", "transients."))}
    assert roles and set(roles.values()) == {"drive"}  # a drive change leaves M, K and C alone
    assert m.params["excitation.engine.reciprocating_mass"].unit == "kg"
    v = m.with_overrides([Override("scale", "excitation.engine.reciprocating_mass", 2.0)])
    assert v.geometry is m.geometry  # the same geometry: the parametric path, a patched compiled model
    order, f0, m0 = m.excitation.engine.orders(m.excitation.engine_speed, 6)
    _, f1, m1 = v.excitation.engine.orders(v.excitation.engine_speed, 6)
    k = int(np.flatnonzero(order == 1)[0])  # the inline three's primary couple: the reciprocating masses' alone
    assert abs(m1[k, 0]) == pytest.approx(2 * abs(m0[k, 0]), rel=1e-9)


def test_a_pressure_table_as_a_csv_beside_the_file_is_the_same_model(tmp_path, full_text):
    curve = load(FULL).excitation.engine.pressure
    deg = np.degrees(curve.angle[::40])
    bar = curve.pressure[::40] / 1e5
    rows = "\n".join(f"{float(a)!r},{float(p)!r}" for a, p in zip(deg, bar))
    (tmp_path / "p.csv").write_text("angle (deg),pressure [bar]\n" + rows + "\n")
    start = full_text.index("compression_ratio = ")
    end = full_text.index("[excitation.speed]")
    typed = full_text[:start] + (f"angle = {{ value = {deg.tolist()}, unit = \"deg\", source = \"t\" }}\n"
                                 f"pressure = {{ value = {bar.tolist()}, unit = \"bar\", source = \"t\" }}\n\n") + \
        full_text[end:]
    csv = full_text[:start] + 'file = { value = "p.csv", source = "t" }\n\n' + full_text[end:]
    (tmp_path / "typed.toml").write_text(typed)
    (tmp_path / "csv.toml").write_text(csv)
    a, b = load(tmp_path / "typed.toml"), load(tmp_path / "csv.toml")
    assert a.digest == b.digest
    assert b.provenance["excitation.engine.pressure.angle"] == "t (file p.csv)"


def _refused(capsys, tmp_path, text: str, *argv) -> str:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert cli.main([*(argv or ("idle",)), "--model", str(path), "--out", str(out)]) == 2
    assert not out.exists()  # refused before any work: no run folder
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    return err[0].removeprefix(f"suv-mj: error: {path}: ")


def _swap(text: str, old: str, new: str) -> str:
    assert old in text, old
    if old == WIEBE:  # the whole pressure table: up to the next table
        start = text.index(WIEBE)
        end = text.index("\n[", start + 1)
        return text[:start] + WIEBE + new + text[end:]
    return text.replace(old, new, 1)


WIEBE = "[excitation.engine.pressure]\n"  # the Wiebe burn's table, replaced whole (_swap)
BAD = {
    "a pressure curve short of 720 deg": (
        WIEBE, 'angle = { value = [0, 90, 180, 270, 360], unit = "deg", source = "t" }\n'
               'pressure = { value = [1, 40, 5, 1, 1], unit = "bar", source = "t" }\n',
        "excitation.engine.pressure.angle: the table covers 360 deg of the 720 deg cycle (a gap of 360 deg, wider "
        "than its steps)"),
    "a firing order that is not a permutation": (
        "firing_order = { value = [1, 3, 4, 2]", "firing_order = { value = [1, 3, 3, 2]",
        "excitation.engine.firing_order: [1, 3, 3, 2] is not a permutation of the cylinders 1..4"),
    "a negative mass": (
        'reciprocating_mass = { value = "1.1 kg"', 'reciprocating_mass = { value = "-1.1 kg"',
        "excitation.engine.reciprocating_mass: must not be negative, got -1.1"),
    "a speed profile below zero": (
        'speed = { value = [0, 200, 250, 1079, 830, 830], unit = "rpm"',
        'speed = { value = [0, 200, -250, 1079, 830, 830], unit = "rpm"',
        "transients.start.speed: must not be negative, got "
        f"{(np.array([0, 200, -250, 1079, 830, 830], float) * 0.10471975511965977).tolist()}"),
    "an amplitude beside the engine": (
        'engine_speed = { value = "830 rpm"', 'amplitude = { value = "17.2 N*m", source = "t" }\n'
                                              'engine_speed = { value = "830 rpm"',
        "excitation.amplitude: with [excitation.engine] or components the drive is theirs; remove "
        "excitation.amplitude (eq. 6's inputs may stay: the engine's fallbacks)"),
    "a crank far from its body": (
        "crank_centre = { value = [0.19, -0.12, 0.52]", "crank_centre = { value = [3.19, -0.12, 0.52]",
        "excitation.engine.crank_centre: 2.7 m outside the box of 'powertrain', the body the engine drives (the "
        "drive powertrain.ry); more than 0.5 m"),
    "a balance shaft of no engine order": (
        'order = { value = "2", source = "paper:sec.1 (the crank', 'order = { value = "1.3", source = "paper:sec.1 (the crank',
        "excitation.engine.balance_shafts.lanchester.order: 1.3 is not an engine order of a 4-stroke (a multiple of "
        "0.5)"),
    "a missing pressure file": (
        WIEBE, 'file = { value = "nope.csv", source = "t" }\n',
        "excitation.engine.pressure.file: nope.csv: no such file"),
    "a transient's times that do not rise": (
        "time = { value = [0, 0.3, 0.5, 1, 1.4, 2.5]", "time = { value = [0, 0.3, 0.3, 1, 1.4, 2.5]",
        "transients.stop.time: the times must increase strictly (at least two)"),
    "an irregularity beside the crank inertia": (
        "[excitation.speed]\n", '[excitation.speed]\nirregularity = { value = "3 %", source = "t" }\n',
        "excitation.speed.irregularity: give the crank train's inertia or the irregularity, not both "
        "(excitation.speed.crank_inertia is given too)"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_engine_input_is_refused_in_one_line_naming_the_key(case, capsys, tmp_path, full_text):
    old, new, line = BAD[case]
    assert _refused(capsys, tmp_path, _swap(full_text, old, new)) == line


def test_components_refuse_an_order_that_is_no_engine_order(capsys, tmp_path, model_text):
    text = _swap(model_text, "[seat]", '[excitation.components.x]\ncoordinate = "powertrain.ry"\n'
                                        'order = { value = "1.3", source = "t" }\n'
                                        'amplitude = { value = "1 N*m", source = "t" }\n\n[seat]')
    assert _refused(capsys, tmp_path, text) == ("excitation.components.x.order: 1.3 is not an engine order of a "
                                                "four-stroke (a multiple of 0.5, whole over one 720° cycle)")
    text = text.replace('"1.3"', '"2"').replace('coordinate = "powertrain.ry"', 'coordinate = "powertrain.y"').replace('"1 N*m"', '"1 N"')
    assert _refused(capsys, tmp_path, text).startswith(
        "excitation.components.x.coordinate: 'powertrain.y' is not a coordinate of the model (powertrain.z, ")


def test_a_transient_on_a_vehicle_without_an_engine_is_refused(capsys, tmp_path, model_text):
    assert _refused(capsys, tmp_path, model_text, "transient", "start") == (
        "excitation.engine: missing: transient start runs the engine's speed and torque profiles; the model declares "
        "no [excitation.engine]")


def test_an_unknown_transient_names_those_the_model_has(capsys, tmp_path, full_text):
    assert _refused(capsys, tmp_path, full_text, "transient", "warm-up") == (
        "transients.warm-up: not a transient of the model (transients: ac-on, start, stop)")


def test_a_run_up_through_the_motor_is_refused_on_an_engine_model(capsys, tmp_path, full_text):
    assert _refused(capsys, tmp_path, full_text, "sweep", "--time-domain") == (
        "sweep --time-domain drives the paper's single torque through the motor; this model's excitation is its "
        "engine's orders: declare the run-up as [transients.<name>] (a speed ramp) and run suv-mj transient <name>")


def test_reproduce_is_refused_on_the_papers_vehicle_with_an_engine(capsys, tmp_path):
    out = tmp_path / "rep"
    assert cli.main(["reproduce", "--quick", "--model", str(FULL), "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip() == (
        f"suv-mj: error: --model {FULL}: reproduce renders the paper's tables of its single 2nd-order drive; {FULL} "
        "declares an engine's orders (run suv-mj idle on it)")
    assert not out.exists()
