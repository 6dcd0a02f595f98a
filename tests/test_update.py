"""``suv-mj update``: the model updated against a modal test recovers known factors, reads other tools' files,
keeps the result contract, resumes, and refuses bad input before any work.

The references are independent of the update: the factors a model was perturbed by (the test is the virtual
hammer's UFF, or mode shapes written with pyuff's own writer), the paper's Table 3, and closed forms.
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from helpers import MODELS, check_figure_layout, small_search
from suv_mj.analyses import modeid
from suv_mj.calibration import update as up
from suv_mj.calibration.correlate import correlate, model_modes
from suv_mj.calibration.update_fit import FitSettings, fit
from suv_mj.calibration.modal_test import ModalTest, TestMode
from suv_mj.calibration.read import read_test
from suv_mj.cli import app as cli
from suv_mj.dynamics import linear
from suv_mj.dynamics.assembly import assemble
from suv_mj.dynamics.kinematics import point_jacobian
from suv_mj.dynamics.parametric import ParametricSystem
from suv_mj.model import Override, load
from suv_mj.paper import tables as paper
from suv_mj.util.results import Result

pyuff = pytest.importorskip("pyuff")

PAPER_TEST = MODELS / "tests" / "paper_table3_experiment.toml"
#: The known truth: the factors the test vehicle's parts differ from the model by.
TRUTH = {"powertrain.engine_mount.stiffness": 1.15, "radiator.bushing.stiffness": 0.88,
         "suspension.front.stiffness": 1.2}


def _prior(model):
    sys_ = assemble(model)
    md = linear.modes(sys_)
    return sys_, md, modeid.identify(model, sys_, md)


def _read(path, model, **kw):
    return read_test(path, model, *_prior(model), **kw)


def _perturbed(model, factors=TRUTH):
    return model.with_overrides([Override("scale", k, f) for k, f in factors.items()])


def _poles(md) -> np.ndarray:
    """|λ|/2π of each mode's damped pole, from its damped frequency and damping ratio."""
    return md.damped_frequency_hz / np.sqrt(1 - md.damping_ratio ** 2)


def _one_line_refusal(capsys, argv, out):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("suv-mj: error:") and len(err.strip().splitlines()) == 1, err
    assert not out.exists() and not list(out.parent.glob(f".{out.name}*")), "something was written"
    return err


# ------------------------------------------------------------------------------------------ known truth
def test_known_truth_the_hammer_test_of_a_perturbed_model_gives_the_factors_back(tmp_path, model):
    """Deliverable 3: perturb the shipped model, run the virtual hammer (MuJoCo, time domain) on it, write its
    FRFs as UFF; updating the unperturbed model against that file recovers the factors (noise-free: 0.5 %)."""
    from suv_mj.analyses.points import seat_point
    from suv_mj.lab import hammer, uff

    truth = _perturbed(model)
    # Records of 6 s instead of the default 8 (every mode decayed to 0.2 % of its start): the update has converged.
    # 8 s -> 6 s: 11 test modes both; the factors off the truth by +0.001/+0.006/-0.032 % -> +0.001/+0.001/-0.017 %
    # (engine mount, radiator bushing, front suspension); after the update the largest frequency error 0.034 ->
    # 0.001 %, mean MAC 0.999999 -> 0.999996. (4 s records no longer recover the factors.)
    run = hammer.hammer_test(truth, seat_point(truth), hammer.HammerSettings(hits=1, noise=0.0, duration_s=6.0))
    path = uff.write(tmp_path / "truth.uff", run.uff_sets())
    test = _read(path, model)
    assert test.kind == "frfs" and len(test.modes) >= 8 and test.has_shapes
    space = up.variables(ParametricSystem.build(model, assemble(model)), list(TRUTH))
    res = up.update(model, test, space, settings=FitSettings(max_evals=60), predict=False)
    for key, ratio in zip(res.fit.keys, res.fit.ratios):
        assert ratio == pytest.approx(TRUTH[key], rel=5e-3), key
    assert set(res.fit.pinned) == set(TRUTH)
    # the truth's radiator roll lands 1.3 % from its floor torsion: the identified pole beside them is a blend,
    # which the fit leaves out as mispaired (and says so); every other mode is explained
    assert res.verdict.explained and res.verdict.max_percent < 0.2 < res.before.summary()["frequency_error_max_percent"]
    assert len(res.fit.excluded) <= 1 and res.after.mean_mac > 0.98
    for key in TRUTH:  # the updated model file holds the recovered values with their provenance
        assert res.model.values[key] == pytest.approx(TRUTH[key] * model.values[key], rel=5e-3)


# ------------------------------------------------------------------------------------------ another tool's file
def _pyuff_modes_file(path, truth):
    """Nodes (15) and mode shapes (55) of ``truth`` written with pyuff's own writer, numbered its own way."""
    sys_ = assemble(truth)
    md = linear.modes(sys_)
    points = [(name, p) for name, b in truth.bodies.items() for p in b.measurement_points]
    J = np.array([point_jacobian(truth, body, p) for body, p in points])  # (nodes, 3, 13)
    shapes = np.einsum("nik,km->mni", J, md.shapes)
    nums = np.arange(1, len(points) + 1)
    xyz = np.array([p for _, p in points])
    sets = [pyuff.prepare_15(node_nums=nums, def_cs=np.zeros(len(nums), int), disp_cs=np.zeros(len(nums), int),
                             color=np.ones(len(nums), int), x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2])]
    for k in np.argsort(md.frequency_hz)[:10]:
        s = shapes[k]
        sets.append(pyuff.prepare_55(model_type=1, id1=f"lab mode {k}", id2="another tool", id3="normal mode",
                                     id4="NONE", id5="NONE", analysis_type=2, data_ch=2, spec_data_type=8,
                                     data_type=2, n_data_per_node=3, r1=s[:, 0], r2=s[:, 1], r3=s[:, 2],
                                     node_nums=nums, load_case=1, mode_n=int(k) + 1, modal_m=1.0,
                                     freq=float(_poles(md)[k]), modal_damp_vis=float(md.damping_ratio[k]),
                                     modal_damp_his=0.0))
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    return path


def test_update_reads_mode_shapes_written_by_pyuff_itself(tmp_path, model, capsys, monkeypatch):
    """Deliverable 5: a UFF file of another tool (pyuff's writer, its own node numbers), through the command."""
    small_search(monkeypatch)  # our optimum's keys and plumbing are checked; the seat levels do not come from it
    path = _pyuff_modes_file(tmp_path / "lab.uff", _perturbed(model))
    out = tmp_path / "run"
    argv = ["update", str(path), "--out", str(out), "--json"] + [a for k in TRUTH for a in ("--vars", k)]
    assert cli.main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("test", "kind", "test_modes", "variables", "before", "after", "singular_values", "pinned", "free",
                "seat_level_db", "paper_optimum_delta_db", "optimum_delta_db", "model_file", "run_dir"):
        assert key in res, key
    assert res["kind"] == "modes" and res["test_modes"] == 10
    for key, ratio in TRUTH.items():
        assert res["variables"][key]["ratio"] == pytest.approx(ratio, rel=1e-3), key
    assert res["after"]["mean_mac"] > 0.999 and res["after"]["frequency_error_max_percent"] < 0.05
    names = {p.name for p in out.iterdir()}
    assert {"update.json", "update.txt", "correlation.csv", "variables.csv", "frequencies.png", "mac.png",
            "suv_idle_updated.toml", "update_checkpoint.jsonl"} <= names
    updated = load(out / "suv_idle_updated.toml")
    for key in TRUTH:
        assert updated.provenance[key].startswith(f"updated: {path}")
        assert updated.values[key] == pytest.approx(TRUTH[key] * model.values[key], rel=1e-3)
    changed = {k for k in model.values if updated.provenance[k] != model.provenance[k]}
    assert changed == set(TRUTH)  # no other value's provenance changed
    # The design quantities: the present seat level of each model, as the fast path gives it.
    assert res["seat_level_db"]["before"] == pytest.approx(linear.seat_level(model)[0], abs=1e-6)
    assert res["seat_level_db"]["after"] == pytest.approx(linear.seat_level(updated)[0], abs=1e-3)


# ------------------------------------------------------------------------------------------ the paper's test
def test_the_shipped_paper_test_is_table3s_experiment_column(model):
    doc = tomllib.loads(PAPER_TEST.read_text(encoding="utf-8"))
    assert "Table 3" in doc["test"]["source"]
    test = _read(PAPER_TEST, model)
    assert test.kind == "frequencies" and not test.has_shapes
    got = {m.mode_id: m.frequency_hz for m in test.modes}
    assert got == {k: exp for k, (_, exp) in paper.TABLE3.items()}
    assert all(leaf["value"].endswith(" Hz") for leaf in doc["modes"].values())


def test_a_setup_variable_is_fitted_then_put_back(model):
    """The floor's rigid modes of Table 3's test need a support several times stiffer; as a set-up variable the
    fitted support is reported and the updated model keeps the car's suspension."""
    test = _read(PAPER_TEST, model)
    ps = ParametricSystem.build(model, assemble(model))
    space = up.variables(ps, ["radiator.bushing.stiffness"],
                         ["suspension.front.stiffness:1:12", "suspension.rear.stiffness:1:12"])
    res = up.update(model, test, space, settings=FitSettings(max_evals=60), predict=False)
    ratios = dict(zip(res.fit.keys, res.fit.ratios))
    assert ratios["suspension.front.stiffness"] > 2 and ratios["suspension.rear.stiffness"] > 2
    pairs = {p.model_id: p for p in res.after.pairs}
    assert abs(pairs["floor.bounce"].frequency_error) < 0.1  # as tested: on the fitted support
    for key in ("suspension.front.stiffness", "suspension.rear.stiffness"):
        assert res.model.values[key] == model.values[key]  # in service: on its suspension
        assert "updated:" not in res.model_text.split(key.split(".")[1] + "]", 1)[-1].split("[", 1)[0]
    assert res.model.values["radiator.bushing.stiffness"] != model.values["radiator.bushing.stiffness"]
    assert res.to_dict()["setup"] == ["suspension.front.stiffness", "suspension.rear.stiffness"]


# ------------------------------------------------------------------------------------------ identifiability
def test_one_frequency_pins_one_combination_the_stiffness_over_the_mass(model):
    """The radiator bounce alone, with the radiator's bushing stiffness and mass free: √(k/m) fixes ln k − ln m
    (a closed form), and leaves ln k + ln m to the prior."""
    sys_, md, ids = _prior(model)
    f = float(_poles(md)[ids.index("radiator.bounce")])
    test = ModalTest("one mode", "frequencies", (TestMode("radiator.bounce", 1.05 * f, mode_id="radiator.bounce"),))
    ps = ParametricSystem.build(model, sys_)
    res = fit(ps, ["radiator.bushing.stiffness", "radiator.mass"], [0.5, 0.8], [2.0, 1.2], test)
    k, m = res.ratios
    sv = res.singular_values
    assert sv[0] > 1 > sv[1] == 0.0
    v = res.combinations[0] * np.sign(res.combinations[0][0])
    assert v[1] < 0 < v[0]  # the stiffness and the mass with opposite signs
    assert res.pinned == () or len(res.pinned) <= 2
    # The mode is mostly the radiator on its bushings: its frequency moves by about √(k/m).
    assert math.sqrt(k / m) == pytest.approx(1.05, rel=0.02)


def test_pairs_by_id_by_frequency_and_by_mac(model):
    sys_, md, ids = _prior(model)
    poles = _poles(md)
    j = ids.index("powertrain.pitch")
    by_freq = TestMode("a peak", 1.02 * poles[j])
    by_id = TestMode("rad", 19.0, mode_id="radiator.bounce")
    far = TestMode("nothing near", 500.0)
    corr = correlate(ModalTest("t", "frequencies", (by_id, by_freq, far)), model_modes(
        ModalTest("t", "frequencies", ()), sys_, md, ids))
    got = {p.test_name: (p.model_id, p.by) for p in corr.pairs}
    assert got == {"rad": ("radiator.bounce", "id"), "a peak": ("powertrain.pitch", "frequency")}
    assert corr.unpaired_test == ("nothing near",)


# ------------------------------------------------------------------------------------------ resume
def test_an_interrupted_fit_resumes_to_the_uninterrupted_result(tmp_path, model):
    test = _read(PAPER_TEST, model)
    ps = ParametricSystem.build(model, assemble(model))
    keys = ["powertrain.engine_mount.stiffness", "powertrain.roll_mount.stiffness", "suspension.front.stiffness"]
    lo, hi = [0.4, 0.4, 1.0], [1.2, 1.2, 12.0]
    # Three rounds of 8 evaluations (not six): the interrupted run keeps two, and the resumed run takes those two
    # from the checkpoint and computes the third, which is all a resume does however many rounds follow.
    settings = FitSettings(round_evals=8, max_evals=24)
    whole = fit(ps, keys, lo, hi, test, settings)
    assert whole.rounds >= 3
    checkpoint = tmp_path / "rounds.jsonl"

    class Stop(Exception):
        pass

    def stop_after_two(line):
        if line.startswith("round 2"):
            raise Stop

    with pytest.raises(Stop):
        fit(ps, keys, lo, hi, test, settings, checkpoint=checkpoint, progress=stop_after_two)
    assert len(checkpoint.read_text().splitlines()) == 2
    seen = []
    again = fit(ps, keys, lo, hi, test, settings, checkpoint=checkpoint, progress=seen.append)
    assert [("from the checkpoint" in s) for s in seen[:3]] == [True, True, False]
    assert np.array_equal(again.values, whole.values) and again.evaluations == whole.evaluations


def test_the_command_resumes_from_a_kept_checkpoint(tmp_path, capsys, monkeypatch):
    """The checkpoint of a finished run, kept as an interrupted run keeps it: --resume takes every stage from it."""
    import shutil

    small_search(monkeypatch)  # our optimum's keys and plumbing are checked; the seat levels do not come from it
    argv = ["update", str(PAPER_TEST), "--vars", "radiator.bushing.stiffness", "--vars", "intercooler.bushing.stiffness"]
    assert cli.main(argv + ["--out", str(tmp_path / "a"), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    staging = tmp_path / ".b.store"
    staging.mkdir()
    shutil.copy(tmp_path / "a" / "update_checkpoint.jsonl", staging / "update_checkpoint.jsonl")
    assert cli.main(argv + ["--out", str(tmp_path / "b"), "--resume"]) == 0
    captured = capsys.readouterr()
    assert "from the checkpoint" in captured.err and "design quantities of" not in captured.err  # nothing redone
    again = json.loads((tmp_path / "b" / "update.json").read_text())
    assert again["variables"] == first["variables"] and again["seat_level_db"] == first["seat_level_db"]
    assert not staging.exists() and (tmp_path / "b" / "update_checkpoint.jsonl").is_file()


def test_a_kept_checkpoint_needs_resume(tmp_path, capsys):
    out = tmp_path / "run"
    staging = tmp_path / ".run.store"
    staging.mkdir()
    assert cli.main(["update", str(PAPER_TEST), "--vars", "radiator.bushing.stiffness", "--out", str(out)]) == 2
    assert "add --resume" in capsys.readouterr().err and not out.exists()


# ------------------------------------------------------------------------------------------ contract, file text
@pytest.mark.figures
def test_result_contract_figures_and_model_text(tmp_path, model):
    path = _pyuff_modes_file(tmp_path / "lab.uff", _perturbed(model, {"radiator.bushing.stiffness": 0.9}))
    test = _read(path, model)
    space = up.variables(ParametricSystem.build(model, assemble(model)), ["radiator.bushing.stiffness"])
    res = up.update(model, test, space, model_text=(MODELS / "suv_idle.toml").read_text(), predict=False)
    assert isinstance(res, Result)
    check_figure_layout(res.plot())
    check_figure_layout(res.plot_mac(), cover_check=False)
    from suv_mj.util.figures import pyplot

    fig, ax = pyplot().subplots()
    assert res.plot(ax=ax) is fig and ax.lines
    pyplot().close(fig)
    assert "radiator.bounce" in res.table() and "not re-predicted" in res.table()
    json.dumps(res.to_dict())  # JSON-ready, no NaN
    old = (MODELS / "suv_idle.toml").read_text().splitlines()
    new = res.model_text.splitlines()
    changed = [(a, b) for a, b in zip(old, new) if a != b]
    assert len(old) == len(new) and len(changed) == 1  # the one stiffness line; comments and all else kept
    assert changed[0][1].startswith("stiffness = ") and f"updated: {path} (prior 53.3 N/mm; paper:Table 2" in changed[0][1]
    saved = res.save(tmp_path / "saved")
    assert load(saved / "suv_idle_updated.toml").values["radiator.bushing.stiffness"] == pytest.approx(
        res.model.values["radiator.bushing.stiffness"], rel=1e-9)


# ------------------------------------------------------------------------------------------ bad input
def _orthogonal_modes_file(path, model):
    """A mode whose shape is orthogonal to every model mode at the nodes: it pairs with none."""
    sys_, md, _ = _prior(model)
    points = [(name, p) for name, b in model.bodies.items() for p in b.measurement_points]
    J = np.array([point_jacobian(model, body, p) for body, p in points]).reshape(-1, len(md.shapes))
    phi = J @ md.shapes
    q, _ = np.linalg.qr(phi)
    v = np.random.default_rng(1).normal(size=len(J))
    v = (v - q @ (q.T @ v)).reshape(-1, 3)
    nums = np.arange(1, len(points) + 1)
    xyz = np.array([p for _, p in points])
    pyuff.UFF(str(path)).write_sets([
        pyuff.prepare_15(node_nums=nums, def_cs=np.zeros(len(nums), int), disp_cs=np.zeros(len(nums), int),
                         color=np.ones(len(nums), int), x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2]),
        pyuff.prepare_55(model_type=1, id1="odd", id2="x", id3="x", id4="x", id5="x", analysis_type=2, data_ch=2,
                         spec_data_type=8, data_type=2, n_data_per_node=3, r1=v[:, 0], r2=v[:, 1], r3=v[:, 2],
                         node_nums=nums, load_case=1, mode_n=1, modal_m=1.0, freq=10.0, modal_damp_vis=0.05,
                         modal_damp_his=0.0)], mode="overwrite")
    return path


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("case, expect", [
    ("unknown_var", "'radiator.stiffness' is not a mass, stiffness or damping"),
    ("bounds_exclude", "exclude the present value"),
    ("twice", "is given twice"),
    ("unknown_id", "modes.floor.wobble: unknown mode id"),
    ("malformed_toml", "malformed TOML"),
    ("bad_unit", "is not a frequency such as"),
    ("no_source", "test.source: missing"),
    ("empty_table", "no measured mode"),
    ("garbage_uff", "pyuff finds no dataset in it"),
    ("geometry_only", "no mode shape (dataset 55) and no FRF"),
    ("no_pair", "no test mode pairs with a model mode"),
    ("missing", "no such test file"),
    ("resume_no_out", "--resume needs --out"),
    ("max_evals", "--max-evals 0"),
    ("out_in_models", "which this command does not write"),
    ("out_a_file", "exists and is not a folder"),
])
def test_bad_input_is_refused_before_any_work(tmp_path, model, capsys, case, expect):
    toml = "[test]\nsource = \"a lab\"\n\n[modes]\n"
    var = ["--vars", "radiator.bushing.stiffness"]
    test = tmp_path / "t.toml"
    extra = []
    if case == "unknown_var":
        _write(test, toml + '"radiator.bounce" = "20 Hz"\n')
        var = ["--vars", "radiator.stiffness"]
    elif case == "bounds_exclude":
        _write(test, toml + '"radiator.bounce" = "20 Hz"\n')
        var = ["--vars", "radiator.mass:1.1:1.2"]
    elif case == "twice":
        _write(test, toml + '"radiator.bounce" = "20 Hz"\n')
        var += ["--setup", "radiator.bushing.stiffness"]
    elif case == "unknown_id":
        _write(test, toml + '"floor.wobble" = "3 Hz"\n')
    elif case == "malformed_toml":
        _write(test, toml + '"radiator.bounce" = \n')
    elif case == "bad_unit":
        _write(test, toml + '"radiator.bounce" = "20 kHz"\n')
    elif case == "no_source":
        _write(test, '[modes]\n"radiator.bounce" = "20 Hz"\n')
    elif case == "empty_table":
        _write(test, toml)
    elif case == "garbage_uff":
        test = _write(tmp_path / "t.uff", "this is not a universal file\n" * 20)
    elif case == "geometry_only":
        from suv_mj.lab import uff

        test = uff.write(tmp_path / "g.uff", [uff.geometry_set(uff.nodes(model))])
    elif case == "no_pair":
        test = _orthogonal_modes_file(tmp_path / "odd.uff", model)
    elif case == "missing":
        test = tmp_path / "none.uff"
    elif case == "resume_no_out":
        _write(test, toml + '"radiator.bounce" = "20 Hz"\n')
        extra = ["--resume"]
    elif case == "max_evals":
        _write(test, toml + '"radiator.bounce" = "20 Hz"\n')
        extra = ["--max-evals", "0"]
    out = tmp_path / "run"
    if case in ("out_in_models", "out_a_file"):
        _write(test, toml + '"radiator.bounce" = "20 Hz"\n')
        out = MODELS / "newrun" if case == "out_in_models" else _write(tmp_path / "mine.dat", "precious")
    argv = ["update", str(test), *var, *extra] + ([] if case == "resume_no_out" else ["--out", str(out)])
    if case == "out_a_file":
        assert cli.main(argv) == 2 and out.read_text() == "precious"
        err = capsys.readouterr().err
    else:
        err = _one_line_refusal(capsys, argv, out)
    assert expect in err
