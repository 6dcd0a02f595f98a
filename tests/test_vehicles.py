"""Every command that is not the paper's runs on any vehicle the schema allows, and names what it prints sensibly.

The two example vehicles (``models/examples/``) and three random vehicles of ``helpers.random_vehicle`` (bodies with
one motion, a vehicle with no joint, the seat on a root body, a force drive on a translation given by its amplitude)
each go once through the commands: ``idle``, ``view`` (the viewer stubbed), ``modes``, ``frf``, ``ods``, ``whatif``,
``sweep``, the studies, ``hammer``, ``compare``, ``compare-test`` and ``export-mjcf`` (small budgets; ``--no-record``
where the recording is not the point). A random vehicle declares no design variables and no added-mass blocks: its
studies run on ``--vars``, and without them are refused in one line. The paper's columns (Table 3, Table 5, the
paper's optimum) appear on no other vehicle.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest

from helpers import random_vehicle, short_hammer_records, small_search
from suv_mj.analyses import modeid
from suv_mj.cli import app as cli
from suv_mj.model import load, loads

EXAMPLES = Path(__file__).resolve().parent.parent / "models" / "examples"
#: Random vehicles and what each must have (checked, so that a change of the generator cannot drop a case).
RANDOM = {0: "one-dof body, joints, a force drive", 9: "no joint, the seat on a root body, a force drive",
          33: "one-dof bodies, joints, the seat on a root body, a torque drive"}


def _main(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def _commands(model, path: Path, d: Path, example: bool) -> dict:
    """Every command on the model at ``path`` (run folders under ``d``): name → (exit status, stdout, stderr)."""
    body = next(iter(model.bodies))
    m = ["--model", path]
    vars_ = [] if example else ["--vars", f"{body}.mass"]
    cmds = {
        "modes": ["modes", "--json", "--energy", *m],
        "modes_text": ["modes", "--uff", d / "modes.uff", *m],
        "idle": ["idle", "--json", "--out", d / "idle", *m] + ([] if example else ["--no-record"]),
        "frf": ["frf", "--points", 40, "--json", "--out", d / "frf", *m],
        "ods": ["ods", "--json", *m],
        "whatif": ["whatif", "--scale", f"{body}.mass=1.1", "--json", "--out", d / "whatif", *m],
        "sweep": ["sweep", "--points", 20, "--json", "--out", d / "sweep", *m],
        "parametric": ["study", "parametric", "--points", 3, "--json", "--out", d / "parametric", *vars_, *m],
        "doe": ["study", "doe", "--json", "--out", d / "doe", *vars_, *m],
        "sensitivity": ["study", "sensitivity", "--sobol-n", 64, "--json", "--out", d / "sensitivity", *vars_, *m],
        "optimize": ["study", "optimize", "--json", "--out", d / "optimize", *vars_, *m],
        "paths": ["study", "paths", "--json", "--out", d / "paths", *vars_, *m],
        "added-mass": ["study", "added-mass", "--json", "--out", d / "added_mass", *m],
        "compare-test": ["compare-test", d / "modes.uff", "--json", "--out", d / "compare_test", *m],
        "compare": ["compare", d / "idle", d / "whatif", "--json", "--out", d / "compare"],
        "export-mjcf": ["export-mjcf", "--out", d / "model.xml", *m],
    }
    if example or path.name == "random0.toml":
        cmds["hammer"] = ["hammer", "--hits", 1, "--json", "--out", d / "hammer", *m]
    if example:
        cmds["view"] = ["view", d / "idle"]
    else:  # no [design]: the studies that need variables or blocks say so in one line
        cmds["optimize_without_vars"] = ["study", "optimize", "--out", d / "refused", *m]
    return {name: _main(argv) for name, argv in cmds.items()}


@pytest.fixture(scope="module", params=["suv_6dof_powertrain", "compact_3cyl", *(f"random{s}" for s in RANDOM)])
def vehicle(request, tmp_path_factory):
    """(model, runs) of one vehicle, every command run once (the viewer stubbed)."""
    d = tmp_path_factory.mktemp(request.param)
    if request.param.startswith("random"):
        path = d / f"{request.param}.toml"
        path.write_text(random_vehicle(int(request.param.removeprefix("random"))))
    else:
        path = EXAMPLES / f"{request.param}.toml"
    model = load(path)
    with pytest.MonkeyPatch.context() as mp:
        from suv_mj.recording import record

        mp.setattr(record, "open_viewer", lambda path, **kw: 0 if Path(path).is_file() else 1)
        # the commands' plumbing, not the optimum: the small search budget for study optimize and study paths (its
        # best design still beats the present one on every vehicle here, by 0.001 dB to 22 dB: delta_db below)
        small_search(mp)
        # the command's flow on this vehicle, not the identification's accuracy (test_hammer's): records of 2 s
        # instead of 8 (a quarter of the simulated time, a shorter fit) still identify modes on each of the three
        # vehicles that run hammer (9, 9 and 4 of them; 11, 9 and 4 at 4 s and 8 s: the paper-like vehicle's
        # floor.pitch and floor.bending_2 need the longer record), every mode named by the vehicle's own ids
        short_hammer_records(mp, duration_s=2.0)
        runs = _commands(model, path, d, example=not request.param.startswith("random"))
    return model, runs


def test_the_random_vehicles_have_what_they_stand_for():
    for seed, features in RANDOM.items():
        m = loads(random_vehicle(seed), f"random{seed}")
        st = m.structure
        drive_axis = m.excitation.drive.rpartition(".")[2]
        checks = {"one-dof body": any(len(v) == 1 for v in st.dofs.values()), "joints": bool(m.joints),
                  "no joint": not m.joints, "the seat on a root body": not st.is_joint_child(m.seat.body),
                  "a force drive": drive_axis in ("x", "y", "z") and m.excitation.amplitude is not None,
                  "a torque drive": drive_axis.startswith("r"),
                  "one-dof bodies": sum(len(v) == 1 for v in st.dofs.values()) >= 2}
        for feature in features.split(", "):
            assert checks[feature], (seed, feature)
        assert not m.design and not m.added_mass and not m.mode_hints


def test_every_command_runs(vehicle):
    model, runs = vehicle
    for name, (code, out, err) in runs.items():
        if name == "optimize_without_vars":
            continue
        if name == "paths" and code == 2:  # a drive on the floor itself: no path into it, said in one line
            assert "acts on the floor" in err and len(err.strip().splitlines()) == 1, err
            continue
        if name == "added-mass" and not model.added_mass:
            assert code == 2 and "declares no added-mass blocks" in err, err
            continue
        assert code == 0, (name, err[-2000:])
        assert "Traceback" not in err, name


def test_names_are_the_models_own(vehicle):
    """Every mode is named once, by a hint of the file or by a coordinate or joint hinge of this vehicle; the
    frequencies ascend; the names are the same in every command that prints them."""
    model, runs = vehicle
    rows = json.loads(runs["modes"][1])["modes"]
    ids = [r["id"] for r in rows]
    assert len(ids) == model.structure.size == len(set(ids))
    elements = [*model.structure.coordinates, *(f"joints.{j.key}.{a}" for j in model.joints for a in j.hinges)]
    own = set(elements) | {modeid.plain_name(model, e) for e in elements}
    assert set(ids) <= own | {h.name for h in model.mode_hints} and set(ids) <= set(modeid.names(model))
    if not model.mode_hints:  # one convention, <part>.<motion>, in the paper's words
        assert set(ids) <= {modeid.plain_name(model, e) for e in elements}
        words = {*modeid.BODY_MOTIONS.values(), *modeid.JOINT_MOTIONS.values()}
        assert all(i.rpartition(".")[2] in words for i in ids)
    assert all(np.diff([r["frequency_hz"] for r in rows]) >= 0)
    assert not any(k.startswith("paper") for r in rows for k in r)  # no paper column on another vehicle
    assert set(json.loads(runs["modes"][1])["energy"]["bodies"]) == set(model.bodies)
    whatif = json.loads(runs["whatif"][1])
    assert {m["id"] for m in whatif["modes"]} == set(ids)
    sweep = json.loads(runs["sweep"][1])
    assert {c["id"] for c in sweep.get("crossings", [])} <= set(ids)
    text = runs["modes_text"][1]
    assert all(re.search(rf"^{re.escape(i)} ", text, re.M) for i in ids)


def test_what_the_commands_print_is_this_vehicles(vehicle):
    model, runs = vehicle
    ods = json.loads(runs["ods"][1])
    assert set(model.bodies) <= set(ods["bodies"]) and ods["floor_segment"] in model.bodies
    idle = json.loads(runs["idle"][1])
    frf = json.loads(runs["frf"][1])
    assert idle["frequency_domain_db"] == pytest.approx(frf["baseline_db"], abs=1e-6)
    assert abs(idle["time_domain_db"] - idle["frequency_domain_db"]) < 0.05
    opt = json.loads(runs["optimize"][1])
    assert "paper_optimum" not in opt and all("paper" not in k for r in opt["modes"] for k in r)
    assert opt["delta_db"] <= 1e-9
    if "hammer" in runs:
        hammer = json.loads(runs["hammer"][1])
        assert {m["id"] for m in hammer["modes"]} == {r["id"] for r in json.loads(runs["modes"][1])["modes"]}
        assert hammer["identified"] > 0 and all("paper_experiment_hz" not in m for m in hammer["modes"])
    assert (Path(runs["export-mjcf"][1].split()[-1])).is_file()


def test_the_studies_refuse_a_vehicle_without_design_variables(vehicle):
    model, runs = vehicle
    if model.design:
        pytest.skip("the examples declare their design variables")
    code, _, err = runs["optimize_without_vars"]
    assert code == 2 and err.count("\n") == 1 and "declares no design variables" in err and "--vars" in err


def test_reproduce_runs_on_the_papers_vehicle_only(tmp_path, capsys, monkeypatch):
    from helpers import refused

    monkeypatch.chdir(tmp_path)
    for name in ("suv_6dof_powertrain", "compact_3cyl"):
        refused(capsys, ["reproduce", "--quick", "--model", EXAMPLES / f"{name}.toml", "--out", tmp_path / name],
                "reproduce renders the paper's tables beside the paper's vehicle", "has another structure")


def test_uff_numbering_for_any_number_of_bodies():
    """Blocks of 100 per body in file order, the 900 block left to the response points; more than 99 points on a
    body is refused; the drive is the reference node and direction."""
    from helpers import body_table, springs_table, vehicle_text
    from suv_mj.lab import uff

    bodies = "".join(body_table(f"b{i}", 10, [1, 1, 1, 0, 0, 0], [i, 0, 1], ["z"]) for i in range(11))
    springs = "".join(springs_table(f"b{i}.m", "ground", f"b{i}", 1e5, [[i, 0, 0.8]], [[0, 0, 1]]) for i in range(11))
    model = loads(vehicle_text(bodies, springs, drive="b9.z", seat="b0", point=(0.1, 0.1, 1.0))
                  .replace('"10 N*m"', '"10 N"'), "eleven")
    numbers = {n.label: n.number for n in uff.nodes(model)}
    assert [numbers[f"b{i} mass centre"] for i in range(11)] == [100, 200, 300, 400, 500, 600, 700, 800, 1000, 1100,
                                                                   1200]
    assert numbers["b9 point 1"] == 1101 and numbers["driver seat"] == uff.SEAT_NODE == 900
    assert len(set(numbers.values())) == len(numbers) and uff.drive_reference(model) == (1100, 3)
    crowded = body_table("b0", 10, [1, 1, 1, 0, 0, 0], [0, 0, 1], ["z"]).replace(
        "measurement_points = { value = [[0.0, 0.0, 1.0]]", "measurement_points = { value = "
        + json.dumps([[0.0, 0.0, 1.0]] * 100))
    big = loads(vehicle_text(crowded, springs_table("b0.m", "ground", "b0", 1e5, [[0, 0, 0.8]], [[0, 0, 1]]),
                             drive="b0.z", seat="b0", point=(0.1, 0.1, 1.0)).replace('"10 N*m"', '"10 N"'), "crowded")
    with pytest.raises(uff.UffError, match="b0.measurement_points: 100 points; UFF numbering gives a body 99"):
        uff.nodes(big)
