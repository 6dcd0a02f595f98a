"""Bad input that used to be accepted in silence: one request given twice two ways, an option with nothing to act
on, a schema that is not the integer 2. Each refused before the work, exit 2, one exact line, nothing written."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import MODELS, no_work, refused
from suv_mj.cli import app as cli
from suv_mj.model import load

SLOW = settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
MODEL = load(MODELS / "suv_idle.toml")
#: Single-valued options of some commands, each with values as typed and as the parser keeps them.
SINGLE = [
    (["idle", "--no-record"], "--rpm", st.integers(200, 3000).map(lambda r: (str(r), str(float(r))))),
    (["modes"], "--design", st.sampled_from(["paper-optimum", "our-optimum"]).map(lambda n: (n, n))),
    (["whatif", "--scale", "radiator.mass=1.1"], "--out", st.sampled_from(["a", "b", "runs/c"]).map(lambda n: (n, n))),
    (["frf"], "--points", st.integers(10, 5000).map(lambda n: (str(n), str(n)))),
    (["study", "optimize"], "--seed", st.integers(0, 99).map(lambda n: (str(n), str(n)))),
    (["hammer"], "--hits", st.integers(1, 9).map(lambda n: (str(n), str(n)))),
    (["ods"], "--model", st.sampled_from(["compact_3cyl", "suv_idle"]).map(lambda n: (n, n))),
]


@SLOW
@given(data=st.data())
def test_a_single_valued_option_given_twice_with_two_values_is_refused(work, capsys, monkeypatch, data):
    command, option, values = data.draw(st.sampled_from(SINGLE))
    (a, shown_a), (b, shown_b) = data.draw(st.lists(values, min_size=2, max_size=2, unique_by=lambda v: v[1]))
    no_work(monkeypatch)
    err = refused(capsys, [*command, option, a, option, b])
    assert err == (f"suv-mj: error: argument {option}: given twice ({option} {shown_a}, then {option} {shown_b}); give "
                   "it once\n")


def test_the_same_value_twice_is_one_request():
    args = cli._parser().parse_args(["idle", "--rpm", "900", "--rpm", "900", "--design", "x", "--design", "x"])
    assert args.rpm == 900.0 and args.design == "x"


#: Keys an override may change twice: every mass, stiffness and damping, and the joints' schema-1 aliases.
_KEYS = sorted({f"{b}.mass" for b in MODEL.bodies} | {f"{c.key}.{q}" for c in MODEL.connectors
                                                      for q in ("stiffness", "damping")})
_ALIASES = {"joints.c1.ry.stiffness": "floor_joints.c1.bending_stiffness",
            "joints.c2.rx.damping": "floor_joints.c2.torsion_damping"}


def _unit(key: str) -> str:
    """The SI unit of a mass, stiffness or damping key (a joint hinge's are per radian)."""
    hinge = key.startswith(("joints.", "floor_joints."))
    if key.endswith(".mass"):
        return "kg"
    if key.endswith("stiffness"):
        return "N*m/rad" if hinge else "N/m"
    return "N*m*s/rad" if hinge else "kg/s"


def _typed(op: str, key: str) -> str:
    """``KEY=VALUE`` of ``--set`` (10 % above the present value, with its unit) or ``--scale``."""
    return f"{key}=1.1" if op == "scale" else f"{key}={MODEL.values[key] * 1.1!r} {_unit(key)}"


@SLOW
@given(data=st.data())
def test_one_key_given_twice_by_set_and_scale_is_refused(work, capsys, monkeypatch, data):
    """Two --scale on one key compounded in silence, a --set after a --scale replaced it: whichever two, in any order,
    under either spelling of a joint key."""
    key = data.draw(st.sampled_from(_KEYS + sorted(_ALIASES)))
    first, second = data.draw(st.sampled_from(["set", "scale"])), data.draw(st.sampled_from(["set", "scale"]))
    spelled = data.draw(st.sampled_from([key, _ALIASES.get(key, key)]))
    command = data.draw(st.sampled_from([["whatif"], ["idle", "--no-record"], ["modes"], ["frf"]]))
    a, b = f"--{first}", f"--{second}"
    ta, tb = _typed(first, key), _typed(second, spelled)
    no_work(monkeypatch)
    err = refused(capsys, [*command, a, ta, b, tb])
    assert err == f"suv-mj: error: {b} {spelled}: given twice ({a} {ta}, then {b} {tb}); give each key once\n"


@pytest.mark.parametrize("key", ["radiator.mass", "intercooler.hose_lower.stiffness"])
def test_a_key_of_the_named_design_given_again_is_refused(work, capsys, monkeypatch, key):
    no_work(monkeypatch)
    err = refused(capsys, ["whatif", "--design", "paper-optimum", "--scale", f"{key}=1.1"])
    assert err == (f"suv-mj: error: --scale {key}: given twice (--design paper-optimum, then --scale {key}=1.1); give "
                   "each key once\n")


@pytest.mark.parametrize("override", ["--set=excitation.engine_speed=800 rpm", "--set=excitation.frequency=30 Hz",
                                      "--scale=excitation.engine_speed=1.1"])
def test_rpm_beside_an_override_of_the_engine_speed_is_refused(work, capsys, monkeypatch, override):
    flag, _, text = override.partition("=")
    no_work(monkeypatch)
    err = refused(capsys, ["whatif", "--rpm", "900", flag, text])
    key = text.partition("=")[0]
    assert err == (f"suv-mj: error: --rpm and {flag} {key}: both set the engine's speed (--rpm N sets "
                   "excitation.engine_speed and excitation.frequency); give one\n")


@pytest.mark.parametrize("name,text,line", [
    ("cases.toml", '[[case]]\nname = "a"\nset = { "radiator.mass" = "12 kg" }\nscale = { "radiator.mass" = 1.1 }\n',
     "case 'a': radiator.mass: given twice (set radiator.mass, then scale radiator.mass); give each key once"),
    ("cases.toml", '[[case]]\nname = "b"\nscale = { "floor_joints.c1.bending_stiffness" = 1.1, '
                   '"joints.c1.ry.stiffness" = 1.2 }\n',
     "case 'b': joints.c1.ry.stiffness: given twice (scale floor_joints.c1.bending_stiffness, then scale "
     "joints.c1.ry.stiffness); give each key once"),
    ("cases.csv", "name,scale:radiator.mass,scale:radiator.mass\nc,1.1,1.2\n",
     "line 2 ('c'): radiator.mass: given twice (scale radiator.mass, then scale radiator.mass); give each key once"),
])
def test_a_case_that_gives_one_key_twice_is_refused(work, capsys, monkeypatch, name, text, line):
    (work / name).write_text(text)
    no_work(monkeypatch)
    err = refused(capsys, ["whatif", "--cases", work / name, "--out", work / "batch"])
    assert err == f"suv-mj: error: --cases {work / name}: {line}\n"


def test_a_spreadsheets_byte_order_mark_is_not_part_of_the_first_column(work, capsys):
    (work / "cases.csv").write_bytes(b"\xef\xbb\xbfname,scale:radiator.mass\nheavier,1.1\n")
    assert cli.main(["whatif", "--cases", str(work / "cases.csv"), "--json", "--out", str(work / "b")]) == 0
    assert '"name": "heavier"' in capsys.readouterr().out


def test_resume_with_nothing_interrupted_is_refused(work, capsys, monkeypatch):
    no_work(monkeypatch)
    err = refused(capsys, ["study", "doe", "--resume", "--out", work / "never"])
    assert err == (f"suv-mj: error: --resume: --out {work / 'never'} holds no interrupted study (no .never.store beside "
                   "it: nothing to resume); drop --resume\n")


@pytest.mark.parametrize("argv,line", [
    (["sweep", "--no-record"], "--no-record: only with --time-domain (the frequency-domain sweep writes no recording)"),
    (["reproduce", "--no-readme"], "--no-readme: only with --update (without it the README is left alone anyway)"),
])
def test_an_option_with_nothing_to_act_on_is_refused(work, capsys, monkeypatch, argv, line):
    no_work(monkeypatch)
    assert refused(capsys, argv) == f"suv-mj: error: {line}\n"


@pytest.mark.parametrize("value", ["true", "2.0", '"2"'])
def test_a_schema_that_is_not_the_integer_2_is_refused(work, capsys, monkeypatch, value):
    text = (MODELS / "suv_idle.toml").read_text().replace("schema = 2\n", f"schema = {value}\n", 1)
    (work / "s.toml").write_text(text)
    no_work(monkeypatch)
    assert refused(capsys, ["modes", "--model", work / "s.toml"]) == (
        f"suv-mj: error: {work / 's.toml'}: meta.schema: {value}: this version reads schema 2, the integer "
        "(schema = 2), and converts schema 1\n")


@pytest.mark.parametrize("argv,rest", [
    (["--scale", "suspension.front.stiffness=0.001"],
     "suspension.front.stiffness: 28.9 N/m a line, 2 lines: alone it would carry front_floor (523.5 kg) at 0.05288 Hz, "
     "outside the plausible 0.1-200 Hz; check its unit, or, for a real part, say why in [plausibility] "
     "(\"suspension.front\" = \"<why it is real>\")"),
    (["--set", "radiator.com=[0.78, 0, 6.4] m"],
     "radiator.com: [0.78, 0, 6.4] m puts the box of radiator 5.36 m or more from every point the file places on it "
     "(10, between [0.7177, -0.35, 0.345] m and [0.78, 0.35, 0.82] m; more than 0.5 m): a typing error in the mass "
     "centre?"),
])
def test_a_model_the_overrides_make_implausible_is_refused_naming_them(work, capsys, monkeypatch, argv, rest):
    """The file is fine: the refusal names the override that made the part implausible, not the file alone."""
    no_work(monkeypatch)
    err = refused(capsys, ["modes", *argv])
    assert err == f"suv-mj: error: {MODELS / 'suv_idle.toml'} with --{argv[0][2:]} {argv[1]}: {rest}\n"
