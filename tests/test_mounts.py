"""Mounts as their makers specify them, through the model file (issue 35, phase 2): data-sheet tables, hydromounts,
force curves and static loads, against the analytic FRF, the hydromount's closed form, the curve's inverse, the
tangent stiffness and the time domain; bad input refused in one line naming the key."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from helpers import refused, toml_list
from suv_mj.analyses.context import AnalysisContext
from suv_mj.dynamics import linear, mjcf, simulate, spectrum
from suv_mj.dynamics.connector_loops import connector_loops
from suv_mj.dynamics.operating_point import operating_point
from suv_mj.model import ModelError, dumps, loads, parse_override
from suv_mj.model.characteristics import ForceCurve
from suv_mj.model.hydromount import Hydromount

SRC = 'source = "test"'
MASS, K, C = 30.0, 2.0e5, 100.0
#: A hydraulic mount (decoupler at its stops): loss peak 56° near 8 Hz; a data sheet of it at 0.5 Hz rows.
HYDRO = Hydromount(rubber_stiffness=2.0e5, rubber_damping=100.0, chamber_stiffness=3.4e5, bellows_stiffness=4.0e3,
                   fluid_mass=80.0, track_damping=4000.0)
ROWS = np.concatenate([np.arange(2.0, 60.0, 0.5), np.arange(60.0, 101.0, 2.0)])
#: Linear to ±2 mm (200 kN/m), progressive beyond, asymmetric, snubbers at 6 mm and 7 mm.
CURVE = ([-8.0, -4.0, -2.0, 0.0, 2.0, 5.0, 9.0], [-3400.0, -1200.0, -400.0, 0.0, 400.0, 1300.0, 3300.0])


def block(extra: str = "", *, static: str = "", frequency: float = 20.0, amplitude: float = 100.0,
          dofs=("z",), points=((0.0, 0.0, 0.3),), mass: float = MASS, kind: str = "mount") -> str:
    """A block on one connector group to the ground, driven by a vertical force; ``extra``: the group's
    characteristic sub-table(s), ``static``: a ``[static]`` table."""
    n = len(points)
    return f"""[meta]
name = "block"
schema = 2
[excitation]
drive = "block.z"
frequency = {{ value = "{frequency} Hz", {SRC} }}
engine_speed = {{ value = "{frequency * 30:g} rpm", {SRC} }}
order = {{ value = "2", {SRC} }}
amplitude = {{ value = "{amplitude} N", {SRC} }}
[seat]
body = "block"
point = {{ value = [0, 0, 0.5], unit = "m", {SRC} }}
level_reference = {{ value = "1 um/s^2", {SRC} }}
[solver]
integrator = "RK4"
steps_per_period = {{ value = "36", {SRC} }}
window_periods = {{ value = "10", {SRC} }}
tolerance_db = {{ value = "0.01", {SRC} }}
max_duration = {{ value = "20 s", {SRC} }}
connector_length = {{ value = "100 mm", {SRC} }}
{static}
[block]
dofs = {json.dumps(list(dofs))}
mass = {{ value = "{mass} kg", {SRC} }}
inertia = {{ value = [4, 4, 4, 0, 0, 0], unit = "kg*m^2", {SRC} }}
com = {{ value = [0, 0, 0.5], unit = "m", {SRC} }}
size = {{ value = [0.8, 0.2, 0.2], unit = "m", {SRC} }}
measurement_points = {{ value = [[0, 0, 0.5]], unit = "m", {SRC} }}
[block.mount]
kind = "{kind}"
body_a = "ground"
body_b = "block"
stiffness = {{ value = "{K} N/m", {SRC} }}
damping = {{ value = "{C} N*s/m", {SRC} }}
points = {{ value = {toml_list(points)}, unit = "m", {SRC} }}
directions = {{ value = {toml_list([[0, 0, 1]] * n)}, unit = "", {SRC} }}
{extra}"""


def sheet(rows=ROWS, mount=HYDRO) -> str:
    k = mount.complex_stiffness(rows)
    return f"""[block.mount.dynamic_stiffness]
frequency = {{ value = {toml_list(rows)}, unit = "Hz", {SRC} }}
magnitude = {{ value = {toml_list(np.abs(k) / 1e3)}, unit = "N/mm", {SRC} }}
loss_angle = {{ value = {toml_list(np.degrees(np.angle(k)))}, unit = "deg", {SRC} }}
"""


def curve(deflection=CURVE[0], force=CURVE[1], gaps=True, extra="") -> str:
    snub = f"""compression_gap = {{ value = "6 mm", {SRC} }}
compression_rate = {{ value = "6e5 N/m", {SRC} }}
tension_gap = {{ value = "7 mm", {SRC} }}
tension_rate = {{ value = "3e5 N/m", {SRC} }}
""" if gaps else ""
    return f"""[block.mount.force_curve]
deflection = {{ value = {toml_list(deflection)}, unit = "mm", {SRC} }}
force = {{ value = {toml_list(force)}, unit = "N", {SRC} }}
{snub}{extra}"""


GRAVITY = f"""[static]
gravity = true
g = {{ value = "9.81 m/s^2", {SRC} }}
"""


def _db(x) -> np.ndarray:
    return 20 * np.log10(np.abs(x))


def _displacement(run) -> complex:
    """The seat's vertical displacement harmonic (m) over the last window of a run."""
    n = 10 * 36
    return spectrum.harmonic(run.seat_disp[-n:], 10)


# ---------------------------------------------------------------------------------------------- the model file
def test_a_data_sheet_from_a_csv_file_is_the_same_leaves_and_writes_back_to_the_same_digest(tmp_path):
    k = HYDRO.complex_stiffness(ROWS)
    lines = ["# supplier sheet 42", "loss_angle [deg], frequency [Hz], magnitude (N/mm)"]
    lines += [f"{d!r}, {f!r}, {m!r}" for f, m, d in zip(ROWS.tolist(), (np.abs(k) / 1e3).tolist(),
                                                         np.degrees(np.angle(k)).tolist())]
    (tmp_path / "sheet.csv").write_text("\n".join(lines) + "\n")
    path = tmp_path / "block.toml"
    path.write_text(block('[block.mount.dynamic_stiffness]\nfile = { value = "sheet.csv", source = "supplier sheet 42" }\n'))
    from suv_mj.model import load

    from_file, inline = load(path), loads(block(sheet()))
    assert from_file.digest == inline.digest  # the same leaves, in SI
    assert from_file.provenance["block.mount.dynamic_stiffness.magnitude"] == "supplier sheet 42 (file sheet.csv)"
    assert from_file.params["block.mount.dynamic_stiffness.loss_angle"].role == "characteristic"
    again = loads(dumps(from_file))
    assert again.digest == from_file.digest and again.connectors[0].characteristic.table == "dynamic_stiffness"
    np.testing.assert_allclose(again.connectors[0].characteristic.law.loss_angle, np.degrees(np.angle(k)))
    static = loads(block(curve(), static=GRAVITY + f'mean_torque = {{ value = "-50 N", {SRC} }}\n'))
    assert static.static.gravity and static.static.mean_torque == -50.0
    assert loads(dumps(static)).digest == static.digest


def test_scaling_a_groups_stiffness_scales_its_whole_characteristic_and_is_built_afresh():
    m = loads(block(sheet()))
    v = m.with_overrides([parse_override("scale", "block.mount.stiffness=2"),
                          parse_override("scale", "block.mount.damping=0.5")])
    k0, k1 = (x.connectors[0].characteristic.complex_stiffness(ROWS) for x in (m, v))
    np.testing.assert_allclose(k1.real, 2 * k0.real, rtol=1e-12)
    np.testing.assert_allclose(k1.imag, k0.imag, rtol=1e-12)  # stiffness ×2, its loss (damping) ×0.5
    assert v.provenance["block.mount.dynamic_stiffness.magnitude"].startswith("follows block.mount.")
    ctx = AnalysisContext(m)
    assert not ctx.plan({"block.mount.stiffness": 3e5}).fast  # a characterised group: compiled anew
    with pytest.raises(ModelError, match="block.mount.stiffness: the group has a characteristic"):
        ctx.parametric.matrices({"block.mount.stiffness": 3e5})
    loaded = AnalysisContext(loads(block(curve(), static=GRAVITY)))  # a curve under a static load: every mass and
    with pytest.raises(ModelError, match="^block.mass: a force curve carries the static load"):  # stiffness moves
        loaded.parametric.check(["block.mass"])  # its operating point
    assert not loaded.plan({"block.mass": 31.0}).fast and loaded.plan({"block.mount.damping": 90.0}).fast is False
    c = loads(block(curve())).with_overrides([parse_override("scale", "block.mount.stiffness=2")])
    np.testing.assert_allclose(c.connectors[0].characteristic.law.force, 2 * np.array(CURVE[1]))


BAD = {
    "frequency": (sheet(rows=np.array([2.0, 5.0, 4.0, 9.0])),
                  "block.mount.dynamic_stiffness.frequency: not increasing at row 3 (4 Hz after 5 Hz)"),
    "loss_angle": (f"""[block.mount.dynamic_stiffness]
frequency = {{ value = [1, 10, 100], unit = "Hz", {SRC} }}
magnitude = {{ value = [200, 300, 400], unit = "N/mm", {SRC} }}
loss_angle = {{ value = [5, 95, 10], unit = "deg", {SRC} }}
""", "block.mount.dynamic_stiffness.loss_angle: row 2 is 95°, outside 0–90°"),
    "not-through-zero": (curve([-8, -2, 2, 9], [-3000, -400, 400, 3000], gaps=False),
                         "block.mount.force_curve.deflection: the curve must pass through zero (a row with deflection 0)"),
    "force-not-zero": (curve([-8, 0, 9], [-3000, 10, 3000], gaps=False),
                       "block.mount.force_curve.force: the curve must pass through zero (the force at deflection 0 is 10 N)"),
    "not-increasing": (curve([-8, 0, 2, 9], [-3000, 0, 400, 300], gaps=False),
                       "block.mount.force_curve.force: not increasing at row 4 (300 N after 400 N)"),
    "two": (sheet() + curve(), "block.mount.force_curve: one characteristic per connector group "
                               "(block.mount.dynamic_stiffness is given too); split the part into two groups at the "
                               "same points"),
    "unknown": (f'[block.mount.force_curve]\nstiffness = {{ value = "1 N/m", {SRC} }}\n',
                "block.mount.force_curve.stiffness: unknown key (known: deflection, force, compression_gap, "
                "compression_rate, tension_gap, tension_rate, travel, beyond_travel, file, source)"),
}


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_characteristics_exit_2_in_one_line_naming_the_key(case, tmp_path, capsys, monkeypatch):
    text, line = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(block(text))
    monkeypatch.chdir(tmp_path)
    err = refused(capsys, ["modes", "--model", path])
    assert err.strip() == f"suv-mj: error: {path}: {line}"


def test_a_characteristic_on_a_kind_that_cannot_take_it_and_a_preload_beyond_the_travel(tmp_path, capsys,
                                                                                         monkeypatch):
    monkeypatch.chdir(tmp_path)
    hydro = "[block.mount.hydromount]\n" + "".join(
        f'{k} = {{ value = "{v}", {SRC} }}\n' for k, v in (
            ("rubber_stiffness", "2e5 N/m"), ("rubber_damping", "100 N*s/m"), ("chamber_stiffness", "3.4e5 N/m"),
            ("bellows_stiffness", "4e3 N/m"), ("fluid_mass", "80 kg"), ("track_damping", "4000 N*s/m")))
    path = tmp_path / "bad.toml"
    path.write_text(block(hydro, kind="bushing"))
    err = refused(capsys, ["idle", "--model", path, "--out", tmp_path / "run"])
    assert err.strip() == (f"suv-mj: error: {path}: block.mount.hydromount: a hydromount is for connectors of "
                           "kind = 'mount'; block.mount is a bushing")
    # 300 kg on the curve: 2943 N sits beyond the compression snubber at 6 mm (x = -6.56 mm)
    path.write_text(block(curve(), static=GRAVITY, mass=300.0))
    err = refused(capsys, ["idle", "--model", path, "--out", tmp_path / "run"])
    assert err.strip() == (f"suv-mj: error: {path}: block.mount.force_curve.travel: the static deflection of instance 1 "
                           "under gravity (9.81 m/s^2) is -6.56 mm, beyond the travel -6 to 7 mm (it would sit on its "
                           "snubber; declare beyond_travel = \"warn\" to run it there)")
    warned = loads(block(curve(extra='beyond_travel = "warn"\n'), static=GRAVITY, mass=300.0))
    assert "beyond the travel -6 to 7 mm" in operating_point(warned).warnings[0]
    path.write_text(block(curve(), static="[static]\ngravity = true\n"))
    err = refused(capsys, ["modes", "--model", path])
    assert err.strip().startswith(f"suv-mj: error: {path}: static.g: missing")
    steep = f"""[block.mount.dynamic_stiffness]
frequency = {{ value = [1, 10, 100], unit = "Hz", {SRC} }}
magnitude = {{ value = [100, 200, 400], unit = "N/mm", {SRC} }}
loss_angle = {{ value = [1, 1, 1], unit = "deg", {SRC} }}
"""  # stiffens twofold a decade with no loss: no causal mount does (Bode's gain-phase relation)
    path.write_text(block(steep))
    err = refused(capsys, ["modes", "--model", path])
    assert err.startswith(f"suv-mj: error: {path}: block.mount.dynamic_stiffness: no spring–damper–inerter network "
                          "matches it within 2 % and 1° over 1–100 Hz (best: ") and "Bode's gain–phase relation" in err


# --------------------------------------------------------------------------------------------- the frequency domain
def test_a_mass_on_a_tabulated_connector_frf_and_mujocos_steady_state_at_five_frequencies():
    """The FRF of the model file's system equals the analytic 1/|K*(ω) − mω²| of the table within 0.01 dB; MuJoCo
    (the realised network, RK4 at 36 steps per period, the step of the lowest frequency) within 0.2 dB of it."""
    m = loads(block(sheet(), frequency=5.0))
    ctx = AnalysisContext(m)
    f = np.array([5.0, 10.0, 15.0, 25.0, 40.0])
    law = m.connectors[0].characteristic.law
    exact = 1.0 / (law.complex_stiffness(f) - MASS * (2 * np.pi * f) ** 2)
    H = ctx.system.frf(f, quantity="displacement")  # per N of the drive, at the block
    assert np.max(np.abs(_db(H) - _db(exact))) < 0.01
    assert np.max(np.abs(_db(linear.steady_state(ctx.system, f, ctx.system.B)[..., 0]) - _db(exact))) < 0.01
    from suv_mj.analyses import sweep

    rpm = np.array([150.0, 300.0, 450.0, 750.0, 1200.0])  # order 2: the same five frequencies, through the sweep
    levels = sweep.sweep(m, rpm, context=ctx, modes=False).seat_level_db
    accel = 100.0 * exact * (2 * np.pi * f) ** 2
    np.testing.assert_allclose(levels, 20 * np.log10(np.abs(accel) / np.sqrt(2) / 1e-6), atol=0.01)
    assert ctx.time_domain_system.M.shape[0] == ctx.mj_model.nv > 1  # the network's nodes
    import copy

    for fk, x in zip(f, 100.0 * exact):  # the displacement: the seat's acceleration on the driven block would
        mjm = copy.copy(ctx.mj_model)  # also hold the held drive's half-step offset (a sensor artefact, O(dt))
        mjm.opt.timestep = 1.0 / (fk * 36)
        start = simulate.steady_state(m, 100.0, fk, context=ctx)
        run = simulate.harmonic_run(m, mjm, 100.0, frequency=fk, initial=start, min_windows=2, window_periods=int(fk))
        assert run.qpos.shape[1] == 1 and run.state_qpos.shape[1] == mjm.nq
        steady = spectrum.harmonic(run.seat_disp[-int(fk) * 36:], int(fk))
        assert _db(steady) - _db(x) == pytest.approx(0.0, abs=0.2), fk


def test_a_hydromount_through_the_model_file_is_its_closed_form_and_its_own_network():
    leaves = (("rubber_stiffness", HYDRO.rubber_stiffness, "N/m"), ("rubber_damping", HYDRO.rubber_damping, "N*s/m"),
              ("chamber_stiffness", HYDRO.chamber_stiffness, "N/m"),
              ("bellows_stiffness", HYDRO.bellows_stiffness, "N/m"), ("fluid_mass", HYDRO.fluid_mass, "kg"),
              ("track_damping", HYDRO.track_damping, "N*s/m"))
    text = "[block.mount.hydromount]\n" + "".join(f'{k} = {{ value = "{v!r} {u}", {SRC} }}\n' for k, v, u in leaves)
    m = loads(block(text))
    ctx = AnalysisContext(m)
    f = np.geomspace(1, 100, 40)
    num, den = HYDRO.transfer_function()
    s = 2j * np.pi * f
    closed = np.polyval(num, s) / np.polyval(den, s)
    exact = 1.0 / (closed - MASS * (2 * np.pi * f) ** 2)
    assert np.max(np.abs(_db(ctx.system.frf(f, quantity="displacement")) - _db(exact))) < 1e-6
    from suv_mj.analyses.mount_report import mount_report

    r = mount_report(m).to_dict()["groups"]["block.mount"]
    assert r["characteristic"] == "hydromount" and r["nodes_per_instance"] == 1 and r["magnitude_error"] < 1e-10
    assert _db(_displacement(simulate.idle(m, context=ctx))) == pytest.approx(
        _db(100.0 * ctx.system.frf(20.0, quantity="displacement")[0]), abs=0.01)  # its own network, RK4 at 36


def test_modes_at_their_own_frequency_say_so_and_the_time_step_check_sees_the_nodes(capsys, tmp_path):
    m = loads(block(sheet()))
    ctx = AnalysisContext(m)
    md = ctx.modes
    law = m.connectors[0].characteristic.law
    own = md.frequency_hz[0]
    assert (2 * np.pi * own) ** 2 * MASS == pytest.approx(law.complex_stiffness(own).real, rel=1e-8)
    assert md.approximation.startswith("each mode at its own frequency")
    nodes = max(np.abs(n.network.node_eigenvalues()).max() for n in _realised(m))
    dt = 1.0 / (20.0 * 36)
    assert simulate.check_time_step(m, context=ctx) >= 0.9 * nodes * dt  # the nodes, not the block's 2.8 Hz mode
    path = tmp_path / "m.toml"
    path.write_text(block(sheet()))
    from suv_mj.cli import app as cli

    assert cli.main(["modes", "--model", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["approximation"] == md.approximation


def _realised(m):
    from suv_mj.dynamics.realisation import realisations

    return list(realisations(m).values())


# ------------------------------------------------------------------------------------ force curves, static loads
def test_a_body_on_progressive_springs_under_gravity_deflects_by_the_curves_inverse():
    """Two curve instances at x = ±0.3 m under a 120 kg block and a mean force: the static deflection is the curve's
    inverse at the load per mount; the modes (bounce, pitch) come from the tangent stiffness there; MuJoCo's run
    about that point gives the frequency domain's level."""
    d = 0.3
    static = GRAVITY + f'mean_torque = {{ value = "-300 N", {SRC} }}\n'
    m = loads(block(curve(), static=static, mass=80.0, dofs=("z", "ry"), points=((-d, 0, 0.3), (d, 0, 0.3))))
    ctx = AnalysisContext(m)
    law = ForceCurve(np.array(CURVE[0]) / 1e3, CURVE[1], 0.006, 6e5, 0.007, 3e5)
    per_mount = (-80.0 * 9.81 - 300.0) / 2
    x = law.deflection_at(per_mount)
    st = operating_point(m).connectors["block.mount"]
    np.testing.assert_allclose(st.deflection, [x, x], rtol=1e-9)
    kt = law.tangent_stiffness(x)
    assert kt == 4.0e5 and x < -0.002  # preloaded into the progressive part: twice the rate at rest
    expected = sorted([math.sqrt(2 * kt / 80.0), math.sqrt(2 * kt * d**2 / 4.0)])
    np.testing.assert_allclose(np.sort(ctx.modes.frequency_hz), np.array(expected) / (2 * math.pi), rtol=1e-6)
    start = simulate.steady_state(m, 100.0, context=ctx)  # lightly damped (1 %): from rest it would beat for long
    run = simulate.harmonic_run(m, ctx.mj_model, 100.0, initial=start, min_windows=2)
    assert _db(_displacement(run)) == pytest.approx(_db(100.0 * ctx.system.frf(20.0, quantity="displacement")[0]),
                                                    abs=0.01)
    loops = connector_loops(m, ctx.mj_model, run.qpos, run.qvel)
    xs, F = loops.deflection["block.mount"], loops.force["block.mount"]
    ref = law.force_at(xs) + C * np.gradient(xs, run.dt, axis=0)  # the curve plus the damper, where it sits
    assert np.max(np.abs(F - ref)[5:-5]) < 2e-3 * np.max(np.abs(F))
    assert abs(np.mean(F) - per_mount) < 0.01 * abs(per_mount)


def test_a_progressive_spring_small_amplitude_limit_and_the_linearity_check():
    """At a small drive the block on the curve is the linear model of its slope at rest (within 0.01 dB); driven
    into the snubbers the linearity check says it is not linear."""
    from suv_mj.analyses.linearity import linearity

    small = loads(block(curve(), amplitude=20.0))
    plain = loads(block(amplitude=20.0))  # the constant rate 200 kN/m is the curve's slope at rest
    levels = [simulate.idle(m).level_db for m in (small, plain)]
    assert levels[0] == pytest.approx(levels[1], abs=0.01)
    big = loads(block(curve(), amplitude=1500.0, frequency=12.0))
    check = linearity(big)
    assert not check.linear and np.max(np.abs(check.departure_db)) > 0.5
    assert linearity(plain).linear and np.max(np.abs(linearity(plain).departure_db)) < 0.01
    assert "NOT linear" in check.table() and check.to_dict()["factors"] == [0.5, 1.0, 2.0]


def test_static_loads_without_characteristics_leave_the_dynamics_as_they_are():
    plain, loaded = loads(block()), loads(block(static=GRAVITY))
    assert mjcf.generate(plain).replace(plain.digest[:16], "") == mjcf.generate(loaded).replace(loaded.digest[:16], "")
    st = operating_point(loaded).connectors["block.mount"]
    assert st.deflection[0] == pytest.approx(-MASS * 9.81 / K, rel=1e-9) and st.force[0] == pytest.approx(-MASS * 9.81)


def test_a_fast_variant_of_a_model_with_a_table_keeps_its_k_star_and_runs_in_one_batch():
    m = loads(block(sheet()))
    ctx = AnalysisContext(m)
    plan = ctx.plan({"block.mass": 36.0})
    assert plan.fast
    var = ctx.variant(plan)
    fresh = AnalysisContext(plan.model)
    f = np.array([8.0, 20.0, 33.0])
    np.testing.assert_allclose(var.system.frf(f), fresh.system.frf(f), rtol=1e-7)
    assert var.mj_model.nv == ctx.mj_model.nv and var.mj_model.body("block").mass[0] == 36.0
    amp = 100.0
    levels = simulate.batch_levels(m, [ctx.mj_model, var.mj_model], [ctx.system, var.system], amp)
    assert levels[1].level_db == pytest.approx(simulate.idle(plan.model, context=fresh).level_db, abs=0.02)
    assert levels[0].level_db == pytest.approx(simulate.idle(m, context=ctx).level_db, abs=0.02)


def test_the_readme_mounts_block_holds_the_examples_frequency_domain_numbers():
    """The README's mounts block (scripts/mount_readme.py --write): its frequency-domain lines recomputed."""
    import importlib.util

    from helpers import ROOT, assert_lines_in_document, readme_between

    spec = importlib.util.spec_from_file_location("mount_readme", ROOT / "scripts" / "mount_readme.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    constant, hydro, _ = script.models()
    assert_lines_in_document(script.frequency_lines(constant, hydro), readme_between(script.BEGIN, script.END),
                             "README's mounts block", "uv run python scripts/mount_readme.py --write")
    assert (ROOT / "docs" / "mount_frf.png").read_bytes()[:4] == b"\x89PNG"
