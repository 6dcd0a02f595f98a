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
from suv_mj.calibration.measured_modes import ModalTest, TestMode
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
    # one frequency fixes one combination: at most one of the two variables can be called identified, and the other
    # is left where the prior holds it (its ratio within 1 % of 1)
    assert len(res.pinned) <= 1 and sum(lab != "not identified" for lab in res.labels) <= 1
    left = [k for k, lab in zip(res.keys, res.labels) if lab == "not identified"]
    assert len(left) == 1 and res.ratios[res.keys.index(left[0])] == pytest.approx(1.0, abs=0.01)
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


# ------------------------------------------------------------------------------------------ like with like
def _complex_modes_file(path, truth):
    """The truth's damped modes as complex modes (UFF 55, analysis type 3: the eigenvalue in rad/s, complex
    shapes), as modal-analysis software exports them, at the measurement points."""
    sys_ = assemble(truth)
    md = linear.modes(sys_)
    points = [(name, p) for name, b in truth.bodies.items() for p in b.measurement_points]
    J = np.array([point_jacobian(truth, body, p) for body, p in points])
    shapes = np.einsum("nik,km->mni", J, md.damped_shapes)
    nums = np.arange(1, len(points) + 1)
    xyz = np.array([p for _, p in points])
    lam = -md.damping_ratio * _poles(md) * 2 * np.pi + 1j * md.damped_frequency_hz * 2 * np.pi
    sets = [pyuff.prepare_15(node_nums=nums, def_cs=np.zeros(len(nums), int), disp_cs=np.zeros(len(nums), int),
                             color=np.ones(len(nums), int), x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2])]
    for k in np.argsort(md.frequency_hz)[:10]:
        s = shapes[k]
        sets.append(pyuff.prepare_55(model_type=1, id1=f"cmode {k}", id2="x", id3="x", id4="x", id5="x",
                                     analysis_type=3, data_ch=2, spec_data_type=8, data_type=5, n_data_per_node=3,
                                     r1=s[:, 0], r2=s[:, 1], r3=s[:, 2], node_nums=nums, load_case=1,
                                     mode_n=int(k) + 1, eig=complex(lam[k]), modal_a=0j, modal_b=0j))
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    return path


@pytest.mark.parametrize("kind", ["modes --uff (undamped, marked so)", "complex modes (eigenvalues)"])
def test_the_models_own_modes_fed_back_give_the_factors_to_a_thousandth(tmp_path, model, kind):
    """Like with like: the truth's own modes, written as `modes --uff` writes them (undamped natural frequencies,
    the ID line says so) or as complex modes (analysis type 3: the damped poles), give the factors within 0.1 %."""
    from suv_mj.lab import exports, uff

    truth = _perturbed(model)
    if kind.startswith("modes"):
        sys_ = assemble(truth)
        md = linear.modes(sys_)
        path = uff.write(tmp_path / "own.uff", exports.modes_datasets(truth, sys_, md, modeid.identify(truth, sys_, md)))
    else:
        path = _complex_modes_file(tmp_path / "own.uff", truth)
    test = _read(path, model)
    assert test.frequency == ("undamped" if kind.startswith("modes") else "damped")
    space = up.variables(ParametricSystem.build(model, assemble(model)), list(TRUTH))
    res = up.update(model, test, space, predict=False)
    for key, ratio in zip(res.fit.keys, res.fit.ratios):
        assert ratio == pytest.approx(TRUTH[key], rel=1e-3), key
    assert res.verdict.explained


def test_pyuffs_own_complex_mode_sample_is_read_from_its_eigenvalue():
    """pyuff's sample of a complex mode (its repository's `data/uff55 sample_test record10.uff`, MIT licence): the
    frequency |λ|/2π and damping −Re λ/|λ| of the eigenvalue −0.1111 + 41.11 j rad/s, its shape complex."""
    from helpers import ROOT
    from suv_mj.lab import uff

    (rec,) = uff.read(ROOT / "tests" / "data" / "uff55 sample_test record10.uff").modes
    lam = complex(-0.1111111, 41.11111)
    assert rec.frequency_hz == pytest.approx(abs(lam) / (2 * math.pi), rel=1e-6)
    assert rec.damping_ratio == pytest.approx(0.1111111 / abs(lam), rel=1e-5)
    assert rec.frequency == "damped" and np.iscomplexobj(rec.shape) and rec.shape[0, 1] == pytest.approx(0.1111111 + 0.09111111j)


# ------------------------------------------------------------------------------------------ labels
def test_a_variable_the_test_cannot_see_stays_at_its_prior_and_is_written_unchanged(tmp_path, model):
    """A damping beside the known truth: the frequencies hardly see it; it is labelled not identified, held at its
    prior exactly, and the updated model file keeps its line."""
    path = _pyuff_modes_file(tmp_path / "lab.uff", _perturbed(model))
    test = _read(path, model)
    keys = list(TRUTH) + ["intercooler.hose_upper.damping"]
    space = up.variables(ParametricSystem.build(model, assemble(model)), keys)
    res = up.update(model, test, space, model_text=(MODELS / "suv_idle.toml").read_text(), predict=False)
    v = res.variables()["intercooler.hose_upper.damping"]
    assert v["identifiability"] == "not identified" and v["ratio"] == 1.0 and v["uncertainty_percent"] is None
    assert res.model.values["intercooler.hose_upper.damping"] == model.values["intercooler.hose_upper.damping"]
    assert "intercooler.hose_upper.damping" in res.fit.free and "intercooler.hose_upper.damping" not in res.fit.pinned
    assert "150.3 kg/s" in res.model_text and res.model_text.count("updated:") == len(TRUTH)
    for key in TRUTH:  # seen (the suspension only weakly, with the file's default 1 % tolerance), and moved
        assert res.fit.label(key) in ("identified", "weakly identified"), key
        assert res.variables()[key]["ratio"] == pytest.approx(TRUTH[key], rel=1e-3)


def test_the_95_percent_intervals_cover_the_truth_on_synthetic_tests(model):
    """The coverage of the stated method (the residual-scaled Gauss–Newton covariance) on the truth's own modes with
    1 % noise on every frequency (stated as their uncertainty), 12 seeds: the truth inside the 95 % interval for at
    least 90 % of the (seed, variable) pairs. The hammer's runs over 20 seeds and three vehicles are
    scripts/update_truth.py's (README: Known truth)."""
    from suv_mj.calibration import known_truth as kt

    inside = total = 0
    for seed in range(12):
        rec = kt.recover(model, kt.synthetic_truth(model, TRUTH, noise=0.01, seed=seed, max_hz=50.0), TRUTH)
        assert all(lab in ("identified", "weakly identified") for lab in rec.labels)
        inside += int(rec.inside.sum())
        total += len(rec.keys)
    assert inside >= 0.9 * total, (inside, total)


# ------------------------------------------------------------------------------------------ verdict
def test_the_verdict_names_the_support_and_the_consequences_on_the_papers_test(model, monkeypatch):
    """Table 3's experiment column with two mount stiffnesses as variables: the variables cannot explain it; the
    modes with the largest residuals are the floor's rigid ones, and of every parameter of the model the suspension's
    stiffnesses (the test vehicle's support) would explain the most; the design consequences come first."""
    small_search(monkeypatch)
    test = _read(PAPER_TEST, model)
    space = up.variables(ParametricSystem.build(model, assemble(model)),
                         ["powertrain.engine_mount.stiffness:0.4:1.2", "radiator.bushing.stiffness"])
    res = up.update(model, test, space, settings=FitSettings(max_evals=60), paper_ratios=paper.TABLE4_RATIOS)
    v = res.verdict
    assert not v.explained and {w[0] for w in v.worst[:2]} == {"floor.bounce", "floor.pitch"}
    assert v.suspects[0].key.startswith("suspension.") and v.suspects[0].ratio > 2 and not v.suspects[0].chosen
    table = res.table().splitlines()
    assert table[len(v.warnings)].startswith("the variables cannot explain this test")
    assert all(line.startswith("warning: ") for line in table[:len(v.warnings)])
    d = res.to_dict()["verdict"]
    assert d["explained"] is False and d["could_explain"][0]["key"] == v.suspects[0].key


def test_design_consequences_are_stated(model):
    """A re-predicted seat level 3 dB away, or a design's change turning sign, is a warning (closed cases)."""
    from suv_mj.calibration.predictions import DesignPrediction
    from suv_mj.calibration.update_verdict import design_warnings

    a = DesignPrediction(78.8, -9.0, 63.8, -15.0)
    assert design_warnings(a, DesignPrediction(79.5, -8.0, 64.0, -15.5), has_paper_design=True) == ()
    w = design_warnings(a, DesignPrediction(60.2, 3.45, 50.0, -10.2), has_paper_design=True)
    assert len(w) == 3 and "-18.60 dB" in w[0] and "turns from -9.00 dB to +3.45 dB" in w[1] and "-10.20 dB" in w[2]


# ------------------------------------------------------------------------------------------ plumbing
def test_vars_on_a_file_without_design_variables_and_no_repredict(tmp_path, capsys, monkeypatch):
    """`--vars` works on any model file: without [design.variables] the update runs to the end (our optimum is not
    predicted: the file has no design box); `--no-repredict` leaves the design quantities out."""
    small_search(monkeypatch)
    text = (MODELS / "examples" / "compact_3cyl.toml").read_text(encoding="utf-8")
    bare = tmp_path / "bare.toml"
    bare.write_text(text[:text.index("[design.variables]")] + text[text.index("[design.added_mass]"):],
                    encoding="utf-8")
    m = load(bare)
    assert not m.design
    sys_, md, ids = _prior(m)
    f = float(_poles(md)[ids.index("cooling_module.bounce")])
    table = tmp_path / "t.toml"
    table.write_text(f'[test]\nsource = "a lab"\n[modes]\n"cooling_module.bounce" = "{1.04 * f:.6f} Hz"\n',
                     encoding="utf-8")
    argv = ["update", str(table), "--model", str(bare), "--vars", "cooling_module.bushing_lower.stiffness", "--json"]
    assert cli.main(argv + ["--out", str(tmp_path / "a")]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["optimum_delta_db"] == {"before": None, "after": None} and res["seat_level_db"]["after"] is not None
    assert cli.main(argv + ["--out", str(tmp_path / "b"), "--no-repredict"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["seat_level_db"] == {"before": None, "after": None}
    assert res["variables"]["cooling_module.bushing_lower.stiffness"]["ratio"] > 1.02


def test_modes_json_carries_the_shapes_at_the_measurement_points(model, capsys, tmp_path):
    """`modes --json`: the shapes at every measurement point (what an engineer correlates outside the tool), equal to
    J_p φ of the modes; `--shapes FILE` writes them to a new file."""
    assert cli.main(["modes", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    shapes = d["shapes"]
    sys_, md, ids = _prior(model)
    points = [(name, p) for name, b in model.bodies.items() for p in b.measurement_points]
    assert len(shapes["points"]) == len(points)
    for mode in shapes["modes"][:3]:
        k = ids.index(mode["id"])
        u = np.array([point_jacobian(model, b, p) @ md.shapes[:, k] for b, p in points])
        s = np.sign(u.ravel() @ np.array(mode["shape"]).ravel())
        assert np.allclose(np.array(mode["shape"]), s * u, atol=1e-9)
    out = tmp_path / "shapes.json"
    assert cli.main(["modes", "--json", "--shapes", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["shapes_file"] == str(out)
    assert json.loads(out.read_text())["modes"][0]["id"] == shapes["modes"][0]["id"]
    assert cli.main(["modes", "--shapes", str(out)]) == 2  # never over a file
