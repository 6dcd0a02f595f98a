"""Any vehicle: the structure the model file declares, checked on the four shipped models and on closed forms.

MuJoCo's linearisation, the numpy assembly and the paper's constrained formulation (eqs. 24–27 for any set of bodies
and joints) agree on every shipped model, and the time domain agrees with the frequency domain; a rigid body with six
motions on symmetric mounts and a two-body chain on a joint give their closed-form frequencies; schema 1 converts to
the same model; bad structure is refused with one line naming the key, before any work.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import MODELS, body_table, hinge_table, random_vehicle, springs_table, toml_list, vehicle_text
from suv_mj.cli import app as cli
from suv_mj.dynamics import assembly, lagrange, linear, mjcf, simulate
from suv_mj.dynamics.kinematics import point_jacobian
from suv_mj.model import DEFAULT_MODEL_PATH, ModelError, Override, dumps, load, loads

SHIPPED = ["suv_idle.toml", "suv_idle_modal.toml", "examples/suv_6dof_powertrain.toml", "examples/compact_3cyl.toml"]
SCHEMA1 = (MODELS.parent / "tests" / "data" / "suv_idle_schema1.toml").read_text()


def _db(a, b):
    return np.abs(20 * np.log10(np.abs(a) / np.abs(b)))


@pytest.fixture(scope="module", params=SHIPPED)
def shipped(request):
    model = load(MODELS / request.param)
    return request.param, model, linear.linearize(model)


# ------------------------------------------------------------------------- three formulations, one vehicle
def test_mujoco_numpy_and_constrained_formulation_agree(shipped):
    """Frequencies within 1e-8 and levels within 1e-6 dB.

    MuJoCo's stiffness comes from centred finite differences (1e-6 m or rad) of forces computed from positions of
    order 1 m, so it carries an absolute round-off of about k·1e-16/1e-6; beside the 6-DOF example's mounts
    (3e6 N/m) that is 4e-7 of its 0.14 Hz lateral mode's stiffness (230 N/m). ω² is compared within 2e-8 relative
    plus that floor, 1e-10 of the largest ω²; the numpy assembly and the constrained formulation, which have no
    finite differences, agree within 1e-8 on every mode.
    """
    name, model, sys = shipped
    asm, lag = assembly.assemble(model), lagrange.assemble(model)
    f_mj, f_np = linear.modes(sys).frequency_hz, linear.modes(asm).frequency_hz
    f_lag = lagrange.natural_frequencies(lag)
    assert len(f_mj) == len(f_lag) == model.structure.size == len(lagrange.coordinates(model)) - len(lag.A_L)
    np.testing.assert_allclose(f_lag, f_np, rtol=1e-8)
    np.testing.assert_allclose(f_mj ** 2, f_np ** 2, rtol=2e-8, atol=1e-10 * f_np[-1] ** 2)
    if name != "examples/suv_6dof_powertrain.toml":
        np.testing.assert_allclose(f_mj, f_np, rtol=1e-8)
    f = np.linspace(0.5, 60.0, 240)
    h_mj, h_np, h_lag = sys.frf(f), asm.frf(f), lagrange.frf(lag, f)
    assert np.max(_db(h_np, h_mj)) < 1e-6 and np.max(_db(h_lag, h_mj)) < 1e-6, name
    assert abs(linear.seat_level(model, sys)[0] - linear.seat_level(model, lag)[0]) < 1e-6


def test_time_domain_matches_frequency_domain(shipped):
    name, model, sys = shipped
    run = simulate.idle(model)
    assert run.converged, run.message
    assert abs(run.level_db - linear.seat_level(model, sys)[0]) < 0.05, name


def test_every_shipped_model_round_trips_through_dumps(shipped):
    name, model, _ = shipped
    again = loads(dumps(model), "dumped.toml")
    assert again.digest == model.digest and again.structure.coordinates == model.structure.coordinates
    assert again.design == model.design and again.mode_hints == model.mode_hints
    assert dict(again.added_mass) == dict(model.added_mass)


def test_the_papers_model_keeps_thirteen_coordinates(model):
    assert model.structure.size == 13 == mjcf.compile_model(model).nv
    assert model.structure.coordinates == linear.dof_names(model)
    assert len(lagrange.coordinates(model)) == 19 and len(lagrange.assemble(model).A_L) == 6


def test_examples_declare_other_structures():
    six = load(MODELS / "examples" / "suv_6dof_powertrain.toml")
    assert six.structure.dofs["powertrain"] == ("x", "y", "z", "rx", "ry", "rz") and six.structure.size == 16
    car = load(MODELS / "examples" / "compact_3cyl.toml")
    assert car.excitation.order == 1.5 and car.excitation.frequency == pytest.approx(20.0)
    assert car.excitation.amplitude == pytest.approx(45.0) and car.excitation.pressure is None
    assert car.structure.parent == {"rear_floor": "front_floor"} and car.structure.size == 20
    assert set(car.structure.dofs["ac_compressor"]) == set("x y z rx ry rz".split())
    assert mjcf.compile_model(car).nv == 20


# ------------------------------------------------------------------------- closed forms
def test_rigid_body_with_six_motions_on_symmetric_mounts():
    """Eight isotropic mounts at the corners (±a, ±b, ±c) of a box around the mass centre: the elastic centre is
    the mass centre, so the six motions decouple: ω² = 8k/m along each axis, 8k(b² + c²)/Ix about x, and so on."""
    m, k, (a, b, c), I = 40.0, 2.0e4, (0.3, 0.2, 0.15), (1.2, 1.9, 2.4)
    com = np.array([0.5, 0.0, 0.6])
    corners = [com + [sx * a, sy * b, sz * c] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    points = [p for p in corners for _ in range(3)]
    dirs = [d for _ in corners for d in np.eye(3)]
    text = vehicle_text(body_table("block", m, [*I, 0, 0, 0], com, ["x", "y", "z", "rx", "ry", "rz"]),
                    springs_table("mounts.corner", "ground", "block", k, points, dirs), point=tuple(com + 0.1))
    model = loads(text, "block.toml")
    expected = np.sort(np.sqrt(np.array([8 * k / m] * 3 + [8 * k * (b**2 + c**2) / I[0], 8 * k * (a**2 + c**2) / I[1],
                                                              8 * k * (a**2 + b**2) / I[2]])) / (2 * math.pi))
    np.testing.assert_allclose(linear.modes(linear.linearize(model)).frequency_hz, expected, rtol=1e-8)
    np.testing.assert_allclose(linear.modes(assembly.assemble(model)).frequency_hz, expected, rtol=1e-10)
    np.testing.assert_allclose(lagrange.natural_frequencies(lagrange.assemble(model)), expected, rtol=1e-10)


def test_two_body_chain_on_a_joint():
    """A body bouncing on a spring k1 carries a second body on a hinge about y (stiffness kθ) at P, whose mass
    centre lies L ahead of P on a spring k2. With q = (z1, θ) and z2 = z1 − Lθ:
    M = [[m1 + m2, −m2 L], [−m2 L, m2 L² + I2]], K = [[k1 + k2, −k2 L], [−k2 L, kθ + k2 L²]]."""
    m1, m2, i2, k1, k2, kt, L = 30.0, 12.0, 0.8, 3.0e4, 1.5e4, 2.0e3, 0.5
    P = np.array([0.0, 0.0, 0.5])
    c2 = P + [L, 0, 0]
    bodies = body_table("base", m1, [2, 2, 2, 0, 0, 0], [0, 0, 0.5], ["z"]) + body_table("arm", m2, [0.5, i2, 0.9, 0, 0, 0], c2, ["ry"])
    springs = springs_table("base.spring", "ground", "base", k1, [[0, 0, 0.5]], [[0, 0, 1]]) + \
        springs_table("arm.spring", "ground", "arm", k2, [c2], [[0, 0, 1]])
    joint = f"""[joints.hinge]
parent = "base"
child = "arm"
point = {{ value = {toml_list(P)}, unit = "m", source = "test" }}
[joints.hinge.ry]
stiffness = {{ value = "{kt} N*m/rad", source = "test" }}
damping = {{ value = "1 N*m*s/rad", source = "test" }}
"""
    model = loads(vehicle_text(bodies, springs, joint, drive="arm.ry", seat="arm", point=tuple(c2)), "chain.toml")
    M = np.array([[m1 + m2, -m2 * L], [-m2 * L, m2 * L**2 + i2]])
    K = np.array([[k1 + k2, -k2 * L], [-k2 * L, kt + k2 * L**2]])
    # det(K − λM) = 0: a λ² + b λ + c = 0
    qa = np.linalg.det(M)
    qb = -(K[0, 0] * M[1, 1] + K[1, 1] * M[0, 0] - 2 * K[0, 1] * M[0, 1])
    qc = np.linalg.det(K)
    lam = np.sort([(-qb - math.sqrt(qb**2 - 4 * qa * qc)) / (2 * qa), (-qb + math.sqrt(qb**2 - 4 * qa * qc)) / (2 * qa)])
    expected = np.sqrt(lam) / (2 * math.pi)
    sys = linear.linearize(model)
    assert sys.dof_names == ("base.z", "arm.ry")
    np.testing.assert_allclose(linear.modes(sys).frequency_hz, expected, rtol=1e-8)
    np.testing.assert_allclose(lagrange.natural_frequencies(lagrange.assemble(model)), expected, rtol=1e-10)
    # the arm's mass centre moves by z1 − Lθ (the point Jacobian down the chain)
    np.testing.assert_allclose(point_jacobian(model, "arm", c2)[2], [1.0, -L], atol=1e-12)


@pytest.mark.parametrize("child_first", [False, True])
def test_a_body_hung_from_the_ground_and_the_tree_order(child_first):
    """A lever on a hinge about y to the ground at P (stiffness kθ) with a vertical spring k at distance d beyond
    its mass centre (r from P): ω² = (kθ + k (r + d)²) / (I_y + m r²). A root body declared after the lever in the
    file order decides the order of the roots (the lever hangs from the ground, so it is one); a second, independent
    root (a block on a spring) sits beside it. MuJoCo's FRF for a drive on the hinge equals the constrained
    formulation's."""
    m, iy, kt, k, r, d, mb, kb = 8.0, 0.3, 500.0, 4.0e3, 0.4, 0.2, 5.0, 2.0e4
    P = np.array([1.0, 0.0, 0.3])
    com = P + [r, 0, 0]
    lever = body_table("lever", m, [0.2, iy, 0.25, 0, 0, 0], com, ["ry"])
    block = body_table("block", mb, [0.1, 0.1, 0.1, 0, 0, 0], [0, 1, 0.3], ["z"])
    springs = springs_table("lever.end", "ground", "lever", k, [P + [r + d, 0, 0]], [[0, 0, 1]]) + \
        springs_table("block.spring", "ground", "block", kb, [[0, 1, 0.3]], [[0, 0, 1]])
    text = vehicle_text(block + lever if not child_first else lever + block, springs, hinge_table("pin", "ground", "lever", P, "ry", kt),
                    drive="lever.ry", seat="lever", point=tuple(com))
    model = loads(text, "lever.toml")
    assert model.structure.coordinates == (("lever.ry", "block.z") if child_first else ("block.z", "lever.ry"))
    expected = np.sort([math.sqrt((kt + k * (r + d) ** 2) / (iy + m * r**2)), math.sqrt(kb / mb)]) / (2 * math.pi)
    sys = linear.linearize(model)
    np.testing.assert_allclose(linear.modes(sys).frequency_hz, expected, rtol=1e-8)
    lag = lagrange.assemble(model)
    np.testing.assert_allclose(lagrange.natural_frequencies(lag), expected, rtol=1e-10)
    f = np.linspace(0.5, 40, 80)
    assert np.max(_db(lagrange.frf(lag, f), sys.frf(f))) < 1e-6


def test_a_drive_on_a_translation_takes_a_force():
    com = np.array([0.0, 0.0, 0.5])
    corners = [com + [sx * 0.2, sy * 0.2, 0] for sx in (-1, 1) for sy in (-1, 1)]
    text = vehicle_text(body_table("block", 20.0, [1, 1, 1, 0, 0, 0], com, ["z"]),
                    springs_table("block.mount", "ground", "block", 1.0e4, corners, [[0, 0, 1]] * 4), drive="block.z",
                    point=tuple(com))
    with pytest.raises(ModelError, match="excitation.amplitude: unit 'N\\*m' has the wrong dimension, expected 'N'"):
        loads(text, "block.toml")
    model = loads(text.replace('"10 N*m"', '"10 N"'), "block.toml")
    gas = 'pressure = { value = "9 MPa", source = "t" }\npiston_area = { value = "50 cm^2", source = "t" }\n' \
          'crank_radius = { value = "40 mm", source = "t" }\nrod_length = { value = "140 mm", source = "t" }\n' \
          'fraction = { value = "1 %", source = "t" }\n'
    with pytest.raises(ModelError, match="excitation.drive: 'block.z' is a translation"):
        loads(text.replace('amplitude = { value = "10 N*m", source = "test" }\n', gas), "block.toml")
    sys = linear.linearize(model)
    w = 2 * math.pi * 20.0
    # one mass on springs: a = −ω² F / (K − ω² M)
    expected = -(w**2) * 10.0 / (4.0e4 - w**2 * 20.0)
    level, amp = linear.seat_level(model, sys)
    assert abs(abs(amp) - abs(expected)) < 1e-3 * abs(expected)


@pytest.mark.parametrize("hint,needle", [
    ('"powertrain.bounce" = { kinetic = "powertrain.x" }', "mode_names.powertrain.bounce.kinetic: 'powertrain.x'"),
    ('"test.bounce" = { strain = ["suspension.front"], pattern = [1, 1, 1, 1] }', "4 signs for the 2 connector"),
    ('"test.bending" = { strain = ["joints.c9.ry"] }', "'joints.c9.ry' is neither"),
    ('"test.bending" = { kinetic = "front_floor.z", strain = ["joints.c1.ry"] }', "give one of kinetic"),
    ('"floor bending" = { strain = ["joints.c1.ry"] }', "a mode name is words"),
])
def test_bad_mode_name_hints_are_refused(write_model, hint, needle):
    line = '"powertrain.bounce" = { kinetic = "powertrain.z" }\n'
    with pytest.raises(ModelError, match=needle.replace(".", "\\.").replace("(", "\\(").replace("[", "\\[")):
        load(write_model(line, hint + "\n"))


@pytest.mark.parametrize("seed", range(12))
def test_random_structures_agree_in_three_formulations(seed):
    model = loads(random_vehicle(seed), f"random{seed}.toml")
    sys, asm, lag = linear.linearize(model), assembly.assemble(model), lagrange.assemble(model)
    f_mj, f_np = linear.modes(sys).frequency_hz, linear.modes(asm).frequency_hz
    np.testing.assert_allclose(lagrange.natural_frequencies(lag), f_np, rtol=1e-8)
    np.testing.assert_allclose(f_mj ** 2, f_np ** 2, rtol=2e-8, atol=1e-10 * f_np[-1] ** 2)
    # Below the lowest mode the acceleration FRF is quasi-static, a small sum of large modal terms, where MuJoCo's
    # finite-difference floor shows (a few 1e-6 dB at 0.5 Hz): MuJoCo is compared from 2 Hz, the exact two everywhere.
    f = np.linspace(0.5, 40, 80)
    h_mj, h_np, h_lag = sys.frf(f), asm.frf(f), lagrange.frf(lag, f)
    live = np.abs(h_np) > 1e-10  # (m/s²)/(N·m); a seat the drive does not reach reads zero in all three
    if live.any():
        assert np.max(_db(h_lag[live], h_np[live])) < 1e-6
        assert np.max(_db(h_mj[live & (f >= 2)], h_np[live & (f >= 2)]), initial=0.0) < 1e-6
    assert np.max(np.abs(h_lag[~live]), initial=0.0) < 1e-9 and np.max(np.abs(h_mj[~live]), initial=0.0) < 1e-9


# ------------------------------------------------------------------------- schema 1 and the public joint keys
def test_schema1_file_loads_as_the_same_model(model):
    old = loads(SCHEMA1, "schema1.toml")
    assert old.digest == model.digest
    assert [d.key for d in old.design] == [d.key for d in model.design]
    assert dict(old.added_mass) == dict(model.added_mass)


def test_schema1_joint_keys_are_aliases(model):
    a = model.with_overrides([Override("set", "floor_joints.c1.bending_stiffness", "3.1e6 N*m/rad"),
                              Override("scale", "floor_joints.c2.torsion_damping", 2.0)])
    b = model.with_overrides([Override("set", "joints.c1.ry.stiffness", "3.1e6 N*m/rad"),
                              Override("scale", "joints.c2.rx.damping", 2.0)])
    assert a.digest == b.digest != model.digest
    assert model.values["floor_joints.c2.torsion_stiffness"] == model.joint("c2").hinges["rx"].stiffness


@pytest.mark.parametrize("value", ["3", "true", "2.0", '"2"', "1.0", "false", "0"])
def test_a_schema_the_loader_does_not_know_is_refused(write_model, value):
    """Only the integers 2 and 1: ``true`` (which Python counts as 1) and ``2.0`` (equal to 2) are no schema."""
    path = write_model("schema = 2\n", f"schema = {value}\n")
    with pytest.raises(ModelError) as err:
        load(path)
    assert str(err.value) == (f"{path}: meta.schema: {value}: this version reads schema 2, the integer (schema = 2), "
                              "and converts schema 1")


# ------------------------------------------------------------------------- bad structure: exit 2, one line
_COMPRESSOR = """[ac_compressor]
dofs = ["x", "y", "z", "rx", "ry", "rz"]
mass = { value = "6.5 kg", source = "test" }
inertia = { value = [0.02, 0.015, 0.018, 0, 0, 0], unit = "kg*m^2", source = "test" }
com = { value = [0.42, -0.2, 0.4], unit = "m", source = "test" }
size = { value = [0.2, 0.12, 0.12], unit = "m", source = "test" }
measurement_points = { value = [[0.42, -0.2, 0.4]], unit = "m", source = "test" }

[ac_compressor.bracket]
kind = "mount"
body_a = "powertrain"
body_b = "ac_compressor"
stiffness = { value = "800 N/mm", source = "test" }
damping = { value = "25 kg/s", source = "test" }
points = { value = [[0.36, -0.25, 0.45], [0.36, -0.25, 0.45], [0.48, -0.15, 0.45], [0.48, -0.15, 0.45], [0.42, -0.2, 0.33], [0.42, -0.2, 0.33]], unit = "m", source = "test" }
directions = { value = [[1, 0, 0], [0, 0, 1], [1, 0, 0], [0, 0, 1], [1, 0, 0], [0, 0, 1]], unit = "", source = "test" }
"""
_LOOP = """
[joints.c3]
parent = "rear_floor"
child = "front_floor"
point = { value = [-3.5, 0, 0.5], unit = "m", source = "test" }
[joints.c3.rx]
stiffness = { value = "1e6 N*m/rad", source = "test" }
damping = { value = "1 N*m*s/rad", source = "test" }
[joints.c3.ry]
stiffness = { value = "1e6 N*m/rad", source = "test" }
damping = { value = "1 N*m*s/rad", source = "test" }
"""


@pytest.mark.parametrize("edits,needles", [
    # a connector or a joint to an unknown body
    ([('body_a = "front_floor"\nbody_b = "radiator"', 'body_a = "cabin"\nbody_b = "radiator"')],
     ["radiator.bushing.body_a", "'cabin' is not one of the model's bodies"]),
    ([('parent = "front_floor"\nchild = "middle_floor"', 'parent = "cabin"\nchild = "middle_floor"')],
     ["joints.c1.parent", "'cabin'"]),
    # a joint loop (the front floor made a joint child so that the tree closes)
    ([('[front_floor]\ndofs = ["z", "rx", "ry"]', '[front_floor]\ndofs = ["rx", "ry"]'), ("[suspension.front]", _LOOP + "\n[suspension.front]")],
     ["joints.c3", "loop", "front_floor -> middle_floor -> rear_floor -> front_floor"]),
    # duplicate names: a motion listed twice, a body hanging from two joints, a design variable given twice
    ([('[radiator]\ndofs = ["z", "rx"]', '[radiator]\ndofs = ["z", "rx", "z"]')], ["radiator.dofs", "'z' is listed twice"]),
    ([('parent = "middle_floor"\nchild = "rear_floor"', 'parent = "front_floor"\nchild = "middle_floor"')],
     ["joints.c2.child", "already hangs from joints.c1"]),
    ([('"intercooler.mass" = {', '"floor_joints.c1.bending_stiffness" = { value = [0.5, 2.0], unit = "", source = "t" }\n'
       '"joints.c1.ry.stiffness" = {')], ["design.variables.joints.c1.ry.stiffness", "the same variable"]),
    # a drive on a coordinate its body does not have
    ([('drive = "powertrain.ry"', 'drive = "intercooler.rx"')], ["excitation.drive", "intercooler has no 'rx'"]),
    # a body free to move along a direction that nothing restrains
    ([("[suspension.front]", _COMPRESSOR + "\n[suspension.front]")],
     ["bad.toml: ac_compressor.y is free: no connector or joint restrains it (ac_compressor can move along y)"]),
    # an inertia that is not positive definite
    ([("inertia = { value = [0.57, 0.33, 0.52,", "inertia = { value = [0.57, -0.33, 0.52,")],
     ["radiator.inertia", "not positive definite"]),
    # a body with no dofs
    ([('[radiator]\ndofs = ["z", "rx"]\n', "[radiator]\n")], ["radiator.dofs", "missing"]),
    ([('[radiator]\ndofs = ["z", "rx"]', "[radiator]\ndofs = []")], ["radiator.dofs", "no dofs"]),
    # a joint child whose motions are not its joint's hinges
    ([('[rear_floor]\ndofs = ["rx", "ry"]', '[rear_floor]\ndofs = ["z", "rx", "ry"]')], ["rear_floor.dofs", "joints.c2"]),
])
def test_bad_structure_is_refused_before_any_work(tmp_path, capsys, model_text, edits, needles):
    text = model_text
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "run"
    assert cli.main(["idle", "--no-record", "--model", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("suv-mj: error:") and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    for n in needles:
        assert n in err, (n, err)
    assert not out.exists()


def test_a_zero_stiffness_that_alone_holds_a_motion_is_refused_on_load_naming_its_keys(model):
    """A stiffness set to zero leaves the structure restrained, and a rigid-body mode where nothing else holds the
    motion: refused on load, naming the file, the keys and the coordinate they leave free (the linear analysis,
    which finds the same rigid-body mode, knows no key)."""
    zero = [Override("set", f"intercooler.{g}.stiffness", 0.0) for g in ("bushing", "hose_upper", "hose_lower")]
    with pytest.raises(ModelError) as err:
        model.with_overrides(zero)
    assert str(err.value) == (
        f"{model.source}: intercooler.bushing.stiffness, intercooler.hose_lower.stiffness and "
        "intercooler.hose_upper.stiffness are 0, which leaves intercooler.z free: a rigid-body mode (intercooler can "
        "move along z; nothing else restrains it); give them a stiffness")
    free = model.with_overrides(zero[:2])  # one hose still holds it: a stiffness of zero elsewhere is fine
    assert linear.modes(assembly.assemble(free)).frequency_hz[0] > 0.1


def test_default_model_path_is_schema_2():
    assert 'schema = 2' in DEFAULT_MODEL_PATH.read_text()
