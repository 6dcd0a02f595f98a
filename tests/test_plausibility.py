"""Geometry no vehicle has and parts no vehicle has, refused on load naming the key: points far from their bodies, a
mistyped mass centre, a part whose own frequency is implausible either way (``[plausibility]`` accepting a real
one), a zero stiffness that alone holds a motion, a free motion named by its coordinate; and schema 1 = schema 2.

Each refusal is made as a user makes it (an edited model file, run through the command line) and checked for the
exact line, exit status 2 and nothing written (``helpers.refused``). The expected lines are built here from the
edit and the geometry (the box distance computed again in numpy), not taken from the code under test.
"""

from __future__ import annotations

import copy
import math
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import MODELS, body_table, hinge_table, no_work, refused, springs_table, vehicle_text
from suv_mj.calibration import calibrate as cal
from suv_mj.calibration.geometry import apply
from suv_mj.cli import app as cli
from suv_mj.model import dumps, load, loads, shipped, toml_dumps

SHIPPED = {name: tomllib.loads(path.read_text()) for name, path in shipped.names().items()}
SLOW = settings(suppress_health_check=[HealthCheck.function_scoped_fixture])


def _write(folder: Path, doc: dict, name: str = "edited.toml") -> Path:
    path = folder / name
    path.write_text(toml_dumps(doc))
    return path


def _refused_edit(capsys, monkeypatch, doc: dict) -> tuple[Path, str]:
    """``modes`` on the edited document, written to a folder of its own: refused (``helpers.refused``: exit 2, one
    line, nothing written) before any work; the file's path and the line."""
    no_work(monkeypatch)
    with tempfile.TemporaryDirectory() as d:
        path = _write(Path(d), doc)
        return path, refused(capsys, ["modes", "--model", path], where=Path(d))


def _box_gap(p, com, size) -> float:
    """The distance from p to the box com ± size/2, written out per axis."""
    d = [max(abs(p[i] - com[i]) - size[i] / 2, 0.0) for i in range(3)]
    return math.sqrt(sum(x * x for x in d))


def _margin(size) -> float:
    return max(0.5, max(size) / 2)


def _v(leaf) -> list:
    """A list value of the raw document (metres in the shipped files)."""
    assert leaf["unit"] == "m"
    return leaf["value"]


def _fmt(p) -> str:
    return "[" + ", ".join(f"{float(x):.4g}" for x in p) + "] m"


# ------------------------------------------------------------------ every shipped and every admitted geometry loads
@pytest.mark.parametrize("path", sorted(MODELS.rglob("*.toml")), ids=lambda p: str(p.relative_to(MODELS)))
def test_every_shipped_file_loads(path):
    """Every model (models/, models/examples/), calibration and modal-test table (models/tests/) the package ships."""
    doc = tomllib.loads(path.read_text())
    if "meta" in doc:
        load(path)
    elif "settings" in doc:
        cal.check_against(cal.load_calibration(path), load(MODELS / path.name.replace("calibration", "suv_idle")))
    else:
        from suv_mj.analyses.context import AnalysisContext
        from suv_mj.calibration.frequency_table import read_table

        test = read_table(path, AnalysisContext(load(MODELS / "suv_idle.toml")).mode_ids)
        assert test.kind == "frequencies"


@pytest.mark.parametrize("model_name,calibration", [("suv_idle", "calibration.toml"),
                                                    ("suv_idle_modal", "calibration_modal.toml")])
@given(data=st.data())
def test_every_geometry_the_calibration_admits_passes_the_checks(model_name, calibration, data):
    """The checks judge vehicles, not this one: any geometry inside the calibration's bounds (where its fits and its
    uncertainty sampler go) loads."""
    model = load(shipped.path_of(model_name))
    calib = cal.load_calibration(MODELS / calibration)
    lo, hi = calib.bounds()
    x = [data.draw(st.floats(float(a), float(b))) for a, b in zip(lo, hi)]
    apply(model, calib.fitted, x)  # raises ModelError if a check refused it


# ------------------------------------------------------------------ points far from their bodies
def _bodies(doc) -> dict:
    return {k: v for k, v in doc.items() if isinstance(v, dict) and "dofs" in v}


def _connectors(doc) -> list[tuple[str, dict]]:
    out = []
    for top, v in doc.items():
        if isinstance(v, dict) and top not in ("meta", "decisions", "excitation", "seat", "solver", "joints", "design",
                                               "designs", "mode_names"):
            out += [(f"{top}.{k}", c) for k, c in v.items() if isinstance(c, dict) and "kind" in c]
    return out


def _far(ends, p, bodies) -> str:
    parts = []
    for k, name in enumerate(ends):
        b = bodies[name]
        com, size = _v(b["com"]), _v(b["size"])
        parts.append(f"{_box_gap(p, com, size):.3g} m outside {'the box of' if k == 0 else 'that of'} {name} "
                     f"(more than {_margin(size):.3g} m)")
    return " and ".join(parts)


@SLOW
@given(name=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_a_connector_point_far_from_both_its_bodies_is_refused(capsys, monkeypatch, name, data):
    doc = copy.deepcopy(SHIPPED[name])
    connectors = _connectors(doc)
    key, c = data.draw(st.sampled_from(connectors))
    points = _v(c["points"])
    i = data.draw(st.integers(0, len(points) - 1))
    direction = np.array(data.draw(st.sampled_from([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0]])))
    distance = data.draw(st.floats(3.0, 40.0))
    new = (np.array(points[i]) + distance * direction).round(6).tolist()
    points[i] = new
    bodies = _bodies(doc)
    ends = [e for e in (c["body_a"], c["body_b"]) if e in bodies]
    path, err = _refused_edit(capsys, monkeypatch, doc)
    assert err == (f"suv-mj: error: {path}: {key}.points[{i}]: {_fmt(new)} lies {_far(ends, new, bodies)}; is it on "
                   "another body, or mistyped?\n")


@SLOW
@given(name=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_a_joint_point_far_from_both_its_bodies_is_refused(capsys, monkeypatch, name, data):
    doc = copy.deepcopy(SHIPPED[name])
    key = data.draw(st.sampled_from(sorted(doc["joints"])))
    j = doc["joints"][key]
    new = (np.array(_v(j["point"])) + [0.0, data.draw(st.floats(3.0, 30.0)) * data.draw(st.sampled_from([1, -1])),
                                        0.0]).round(6).tolist()
    j["point"]["value"] = new
    bodies = _bodies(doc)
    ends = [e for e in (j["parent"], j["child"]) if e in bodies]
    path, err = _refused_edit(capsys, monkeypatch, doc)
    assert err == (f"suv-mj: error: {path}: joints.{key}.point: {_fmt(new)} lies {_far(ends, new, bodies)}; is it on "
                   "another body, or mistyped?\n")


@SLOW
@given(name=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_a_mistyped_mass_centre_is_named_not_taken_for_a_unit_slip(capsys, monkeypatch, name, data):
    """A digit slip in a mass centre (0.64 typed 6.4, or 64) moves the body's box away from every point the file
    places on it: the message names ``<body>.com``, not the part's units."""
    doc = copy.deepcopy(SHIPPED[name])
    bodies = _bodies(doc)
    body = data.draw(st.sampled_from(sorted(bodies)))
    axis, factor = data.draw(st.sampled_from([0, 1, 2])), data.draw(st.sampled_from([10.0, -10.0, 8.0]))
    com = list(_v(bodies[body]["com"]))
    # a digit slip moves it by at least 8 m, beyond any point the shipped bodies hold (2.7 m from their centres)
    com[axis] = round(com[axis] * factor if abs(com[axis]) >= 1 else com[axis] + 8.0, 6)
    bodies[body]["com"]["value"] = com
    size = _v(bodies[body]["size"])
    points = [p for _, c in _connectors(doc) if body in (c["body_a"], c["body_b"]) for p in _v(c["points"])]
    points += [_v(j["point"]) for j in doc.get("joints", {}).values() if body in (j["parent"], j["child"])]
    points += ([_v(doc["seat"]["point"])] if doc["seat"]["body"] == body else []) + _v(bodies[body]["measurement_points"])
    gap = min(_box_gap(p, com, size) for p in points)
    lo, hi = np.min(points, axis=0), np.max(points, axis=0)
    path, err = _refused_edit(capsys, monkeypatch, doc)
    assert err == (f"suv-mj: error: {path}: {body}.com: {_fmt(com)} puts the box of {body} {gap:.3g} m or more from "
                   f"every point the file places on it ({len(points)}, between {_fmt(lo)} and {_fmt(hi)}; more than "
                   f"{_margin(size):.3g} m): a typing error in the mass centre?\n")


def test_the_radiators_mass_centre_typed_ten_times_too_high(work, capsys, monkeypatch):
    no_work(monkeypatch)
    text = (MODELS / "suv_idle.toml").read_text().replace("com = { value = [0.78, 0, 0.641605]",
                                                           "com = { value = [0.78, 0, 6.41605]")
    (work / "typo.toml").write_text(text)
    err = refused(capsys, ["idle", "--model", work / "typo.toml"])
    assert err == ("suv-mj: error: {}: radiator.com: [0.78, 0, 6.416] m puts the box of radiator 5.37 m or more from "
                   "every point the file places on it (10, between [0.7177, -0.35, 0.345] m and [0.78, 0.35, 0.82] m; "
                   "more than 0.5 m): a typing error in the mass centre?\n").format(work / "typo.toml")


# ------------------------------------------------------------------ a part's own frequency, both ways
_SUSPENSION_LINE = ("suv-mj: error: {path}: suspension.front.stiffness: 28.9 N/m a line, 2 lines: alone it would carry "
                    "front_floor (523.5 kg) at 0.05288 Hz, outside the plausible 0.1-200 Hz; check its unit, or, for a "
                    "real part, say why in [plausibility] (\"suspension.front\" = \"<why it is real>\")\n")


def test_a_suspension_in_n_per_m_is_refused_though_the_floor_alone_is_plausible(work, capsys, monkeypatch):
    """28.9 N/m instead of N/mm: the floor's own frequency on all its connectors (the engine mounts among them) is
    plausible, and the vehicle would bounce at 0.04 Hz; the suspension alone carrying the floor shows it."""
    no_work(monkeypatch)
    text = (MODELS / "suv_idle.toml").read_text()
    bad = text.replace('"28.9 N/mm"', '"28.9 N/m"').replace('"31.6 N/mm"', '"31.6 N/m"')
    (work / "slip.toml").write_text(bad)
    assert refused(capsys, ["modes", "--model", work / "slip.toml"]) == _SUSPENSION_LINE.format(path=work / "slip.toml")


def _battery(k_n_per_mm: float, extra: str = "") -> str:
    """The compact car with a 20 kg battery on four stiff mounts to the front floor (255 Hz alone at 12,830 N/mm)."""
    text = (MODELS / "examples" / "compact_3cyl.toml").read_text()
    src = 'source = "test: a battery on stiff rubber-metal mounts"'
    battery = f"""
[battery]
dofs = ["z"]
mass = {{ value = "20 kg", {src} }}
inertia = {{ value = [0.3, 0.3, 0.3, 0, 0, 0], unit = "kg*m^2", {src} }}
com = {{ value = [0.2, 0.5, 0.6], unit = "m", {src} }}
size = {{ value = [0.3, 0.2, 0.2], unit = "m", {src} }}
measurement_points = {{ value = [[0.2, 0.5, 0.6]], unit = "m", {src} }}

[battery.mount]
kind = "mount"
body_a = "front_floor"
body_b = "battery"
stiffness = {{ value = "{k_n_per_mm} N/mm", {src} }}
damping = {{ value = "200 kg/s", {src} }}
points = {{ value = [[0.1, 0.45, 0.5], [0.3, 0.45, 0.5], [0.1, 0.55, 0.5], [0.3, 0.55, 0.5]], unit = "m", {src} }}
directions = {{ value = [[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1]], unit = "", {src} }}
{extra}"""
    return text + battery


def test_a_stiff_real_part_is_refused_until_the_file_says_why(work, capsys, monkeypatch):
    (work / "stiff.toml").write_text(_battery(12830))
    no_work(monkeypatch)
    err = refused(capsys, ["modes", "--model", work / "stiff.toml"])
    assert err == (f"suv-mj: error: {work / 'stiff.toml'}: battery.mass or battery.mount.stiffness: the battery alone "
                   "on its connectors would vibrate at 254.9 Hz in z, outside the plausible 0.1-200 Hz; check their "
                   "units (battery.mass 20 kg), or, for a real part, say why in [plausibility] (\"battery\" = \"<why it "
                   "is real>\")\n")
    monkeypatch.undo()
    for part in ("battery", "battery.mount"):  # the body or its connector: either names the part
        accepted = work / f"accepted_{part}.toml"
        accepted.write_text(_battery(12830, f'\n[plausibility]\n"{part}" = "a stiff mount, measured on the rig: '
                                            '255 Hz"\n'))
        m = load(accepted)
        assert m.study.allowed == {part: "a stiff mount, measured on the rig: 255 Hz"}
        assert loads(dumps(m)).study.allowed == m.study.allowed  # written back by dumps
        assert cli.main(["modes", "--model", str(accepted), "--json"]) == 0
        capsys.readouterr()


@pytest.mark.parametrize("table,line", [
    ('"batery" = "typo"', "plausibility.batery: not a part of the model (a body, a connector group or a joint hinge "
                          "joints.<j>.<axis>)"),
    ('"battery" = ""', "plausibility.battery: expected the reason the part is real, as text (\"battery\" = \"a stiff "
                       "mount, measured on the rig\")"),
    ('"battery" = 1', "plausibility.battery: expected the reason the part is real, as text (\"battery\" = \"a stiff "
                      "mount, measured on the rig\")"),
])
def test_a_bad_plausibility_table_is_refused(work, capsys, monkeypatch, table, line):
    (work / "bad.toml").write_text(_battery(12830, f"\n[plausibility]\n{table}\n"))
    no_work(monkeypatch)
    assert refused(capsys, ["modes", "--model", work / "bad.toml"]) == f"suv-mj: error: {work / 'bad.toml'}: {line}\n"


def _own_frequency(model, key: str) -> float:
    """A connector group alone carrying the body it holds (the lighter one, by the reduced mass of two), along its
    stiffest direction: written out here from the loaded model."""
    c = model.connector(key)
    d = np.array(c.directions)
    stiffest = max(np.linalg.eigvalsh(d.T @ d))
    mb = model.bodies[c.body_b].mass
    mass = mb if c.body_a == "ground" else 1.0 / (1.0 / mb + 1.0 / model.bodies[c.body_a].mass)
    return math.sqrt(c.stiffness * stiffest / mass) / (2 * math.pi)


@SLOW
@given(name=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_a_stiffness_that_puts_its_part_outside_the_band_is_refused_naming_it(capsys, monkeypatch, name, data):
    """A connector group's stiffness off by any factor (a unit slip: N/m for N/mm is 10^-3, kN/mm 10^3) that puts
    the group's own frequency outside 0.1-200 Hz: refused on load, one line naming the group or a body it holds."""
    doc = copy.deepcopy(SHIPPED[name])
    key, c = data.draw(st.sampled_from(_connectors(doc)))
    factor = 10.0 ** data.draw(st.floats(-7.0, 7.0))
    f = _own_frequency(load(shipped.path_of(name)), key) * math.sqrt(factor)
    if 0.1 <= f <= 200:
        return  # inside the band on its own: whether the bodies' own frequencies stay plausible is another test
    value, unit = c["stiffness"]["value"].split()
    c["stiffness"]["value"] = f"{float(value) * factor!r} {unit}"
    path, err = _refused_edit(capsys, monkeypatch, doc)
    names = (f"{key}.stiffness", f"the {c['body_a']} ", f"the {c['body_b']} ")
    assert err.startswith(f"suv-mj: error: {path}: ") and any(n in err for n in names) and "plausible" in err, err


@SLOW
@given(name=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_a_mass_a_thousand_times_off_is_refused_naming_its_body(capsys, monkeypatch, name, data):
    """g or t for kg: refused on load, by the body's own frequencies, the part's that holds it or, where those stay
    plausible, its mass against its inertia (the radius of gyration against its box)."""
    doc = copy.deepcopy(SHIPPED[name])
    body = data.draw(st.sampled_from(sorted(_bodies(doc))))
    value, unit = doc[body]["mass"]["value"].split()
    doc[body]["mass"]["value"] = f"{float(value) * data.draw(st.sampled_from([1e-3, 1e3]))!r} {unit}"
    path, err = _refused_edit(capsys, monkeypatch, doc)
    names = (f"{body}.mass", f"the {body} ", f"carry {body} (")
    assert err.startswith(f"suv-mj: error: {path}: ") and any(n in err for n in names) and "plausible" in err, err


def test_a_compressor_in_tonnes_is_refused_by_its_radius_of_gyration(work, capsys, monkeypatch):
    """6.5 t for 6.5 kg leaves every frequency plausible (the bracket carries it at 3 Hz): its mass and its inertia
    cannot belong together."""
    text = (MODELS / "examples" / "compact_3cyl.toml").read_text()
    old = next(line for line in text.splitlines() if line.startswith('mass = { value = "6.5 kg"'))
    (work / "heavy.toml").write_text(text.replace(old, old.replace('"6.5 kg"', '"6.5 t"'), 1))
    no_work(monkeypatch)
    assert refused(capsys, ["modes", "--model", work / "heavy.toml"]) == (
        f"suv-mj: error: {work / 'heavy.toml'}: ac_compressor.mass or ac_compressor.inertia: about x the ac_compressor "
        "turns with a radius of gyration sqrt(I/m) of 1.75 mm, 0.0358 times that of a solid box of its size (0.2 x "
        "0.12 x 0.12 m), outside the plausible 0.1-10; check their units (ac_compressor.mass 6500 kg), or, for a real "
        "part, say why in [plausibility] (\"ac_compressor\" = \"<why it is real>\")\n")


# ------------------------------------------------------------------ a zero stiffness, a free motion: named
def _three_bodies(free: str = "", hinge_k: float = 1e5) -> str:
    """A frame on its suspension with a jointed rear frame and an engine on mounts; ``free``: a motion that nothing
    holds (a dof added to the frame without a connector along it)."""
    dofs = ["z", "rx", "ry"] + ([free] if free else [])
    bodies = (body_table("frame_front", 100, [5, 5, 5, 0, 0, 0], [0, 0, 0.5], dofs)
              + body_table("frame_rear", 100, [5, 5, 5, 0, 0, 0], [-1, 0, 0.5], ["ry"])
              + body_table("engine", 150, [5, 5, 5, 0, 0, 0], [0.3, 0, 0.8], ["z", "ry"]))
    conns = (springs_table("frame_front.susp", "ground", "frame_front", 3e4, [[0.2, 0.5, 0.3], [0.2, -0.5, 0.3]],
                           [[0, 0, 1]] * 2)
             + springs_table("frame_rear.susp", "ground", "frame_rear", 3e4, [[-1.2, 0.5, 0.3], [-1.2, -0.5, 0.3]],
                             [[0, 0, 1]] * 2)
             + springs_table("engine.mount", "frame_front", "engine", 3e5, [[0.4, 0.2, 0.7], [0.2, -0.2, 0.7]],
                             [[0, 0, 1]] * 2))
    return vehicle_text(bodies, conns, hinge_table("c", "frame_front", "frame_rear", [-0.5, 0, 0.5], "ry", hinge_k),
                        drive="engine.ry", seat="frame_front", point=(0.1, 0.1, 0.5))


@pytest.mark.parametrize("free,line", [
    ("x", "frame_front.x is free: no connector or joint restrains it (frame_front can move along x)"),
    ("y", "frame_front.y is free: no connector or joint restrains it (frame_front can move along y)"),
    ("rz", "frame_front.rz is free: no connector or joint restrains it (frame_front can turn about z)"),
])
def test_a_free_motion_is_named_by_its_coordinate(work, capsys, monkeypatch, free, line):
    """The frame's fore-aft motion carries the rear frame and moves nothing else: the message names the coordinate
    (the one the file declares), not the body that happens to move most in it."""
    (work / "free.toml").write_text(_three_bodies(free))
    no_work(monkeypatch)
    assert refused(capsys, ["modes", "--model", work / "free.toml"]) == f"suv-mj: error: {work / 'free.toml'}: {line}\n"


def test_a_zero_stiffness_hinge_is_named_with_its_file_and_key(work, capsys, monkeypatch):
    (work / "hinge.toml").write_text(_three_bodies(hinge_k=0))
    no_work(monkeypatch)
    assert refused(capsys, ["modes", "--model", work / "hinge.toml"]) == (
        f"suv-mj: error: {work / 'hinge.toml'}: joints.c.ry.stiffness is 0, which leaves frame_rear.ry free: a "
        "rigid-body mode (frame_rear can turn about y, with frame_front.ry and engine.ry; nothing else restrains it); "
        "give it a stiffness\n")


@SLOW
@given(name=st.sampled_from(sorted(SHIPPED)), data=st.data())
def test_zero_stiffness_on_every_connector_of_a_part_is_refused_naming_the_keys(capsys, monkeypatch, name, data):
    """Every connector and hinge that holds a body (or a random one of them) set to exactly zero: refused on load
    wherever the zeros free a motion, naming the zero keys and 'rigid-body mode'; where something else still holds
    it, the command runs (and its linear analysis finds no rigid-body mode the load let through)."""
    doc = copy.deepcopy(SHIPPED[name])
    body = data.draw(st.sampled_from(sorted(_bodies(doc))))
    holding = [(k, c) for k, c in _connectors(doc) if body in (c["body_a"], c["body_b"])]
    hinges = [(f"joints.{j}.{a}", h) for j, t in doc.get("joints", {}).items() if t["child"] == body
              for a, h in t.items() if isinstance(h, dict) and "stiffness" in h]
    chosen = holding + hinges if data.draw(st.booleans()) else [data.draw(st.sampled_from(holding + hinges))]
    for _, c in chosen:
        c["stiffness"]["value"] = "0 " + c["stiffness"]["value"].split()[1]
    with tempfile.TemporaryDirectory() as d:
        path = _write(Path(d), doc)
        code = cli.main(["modes", "--model", str(path), "--json"])
        err = capsys.readouterr().err
        assert code in (0, 2), err
        if code == 2:
            assert err.startswith(f"suv-mj: error: {path}: ") and err.count("\n") == 1
            # a group with a characteristic refuses a zero reference rate itself, naming its key (issue 35)
            assert "rigid-body mode" in err or "plausible" in err or "constant-rate reference above 0" in err, err
            if "rigid-body mode" in err:
                named = err.split(f"{path}: ", 1)[1].split(" is 0" if " is 0" in err else " are 0")[0]
                assert set(named.replace(" and ", ", ").split(", ")) <= {f"{k}.stiffness" for k, _ in chosen}


# ------------------------------------------------------------------ schema 1 gives the same model as schema 2
def test_a_schema1_file_gives_the_same_model_as_its_schema2_copy(capsys):
    """Its digest, design variables, added-mass blocks, mode names, the mode table with Table 3 beside it."""
    from suv_mj.analyses.mode_table import mode_table
    from suv_mj.paper.vehicle import mode_references

    old = load(Path(__file__).parent / "data" / "suv_idle_schema1.toml")
    new = load(MODELS / "suv_idle.toml")
    assert old.digest == new.digest and old.mode_hints == new.mode_hints
    assert [(d.key, d.lower, d.upper) for d in old.design] == [(d.key, d.lower, d.upper) for d in new.design]
    assert mode_table(old, references=mode_references(old)).to_dict() == \
        mode_table(new, references=mode_references(new)).to_dict()
    assert [r.label for r in mode_references(old)] == [r.label for r in mode_references(new)]
    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.calibration.frequency_table import read_table

    test = MODELS / "tests" / "paper_table3_experiment.toml"  # the paper's update: its modes by the model's ids
    a, b = read_table(test, AnalysisContext(old).mode_ids), read_table(test, AnalysisContext(new).mode_ids)
    assert [(m.mode_id, m.frequency_hz) for m in a.modes] == [(m.mode_id, m.frequency_hz) for m in b.modes]
    assert len(a.modes) == 10 and all(m.mode_id for m in a.modes)
