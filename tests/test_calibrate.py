"""Calibration: the shipped model against the paper's Tables 3 and 5; a reduced fit converges from a prior."""

from dataclasses import replace

import numpy as np

from suv_mj.analyses import modeid
import pytest

from suv_mj.calibration import calibrate as cal
from suv_mj.paper import tables as paper
from suv_mj.paper.targets import optimal_design, paper_targets


@pytest.fixture(scope="module")
def calib():
    return cal.load_calibration()


@pytest.fixture(scope="module")
def targets(calib):
    return paper_targets(calib)


@pytest.fixture(scope="module")
def shipped(model):
    present = cal.frequencies(model)
    optimal = cal.frequencies(optimal_design(model))
    return present, optimal


def test_shipped_model_meets_table3(calib, shipped):
    present, _ = shipped
    for k, (sim, _) in paper.TABLE3.items():
        if k in calib.exclude:
            continue
        assert abs(present[k] / sim - 1) <= calib.table3_tolerance + 1e-9, f"{k}: {present[k]:.2f} Hz vs Table 3 {sim} Hz"


def test_modal_model_meets_table5():
    """The modal-only calibration (models/suv_idle_modal.toml) meets Table 5's fitted modes."""
    from suv_mj.model import DEFAULT_MODEL_PATH, load

    calib = cal.load_calibration(DEFAULT_MODEL_PATH.with_name("calibration_modal.toml"))
    optimal = cal.frequencies(optimal_design(load(DEFAULT_MODEL_PATH.with_name("suv_idle_modal.toml"))))
    for k, ref in paper.TABLE5_OPTIMAL.items():
        if k in calib.exclude or k in calib.exclude_table5:
            continue
        assert abs(optimal[k] / ref - 1) <= calib.table5_tolerance + 1e-9, f"{k}: {optimal[k]:.2f} Hz vs Table 5 {ref} Hz"


def test_default_model_misses_table5_only_where_the_claim_conflicts(calib, shipped):
    """The claim-fitting default misses Table 5 only in the radiator and intercooler bounce (CALIBRATION.md's
    Pareto front), and by missing them the optimum's radiator bounce lies above 27.7 Hz, the intercooler's near it."""
    _, optimal = shipped
    missed = {k for k, ref in paper.TABLE5_OPTIMAL.items() if k not in calib.exclude + calib.exclude_table5
              and abs(optimal[k] / ref - 1) > calib.table5_tolerance}
    assert missed <= {"radiator.bounce", "intercooler.bounce"}
    assert optimal["radiator.bounce"] > 27.7 > paper.TABLE5_OPTIMAL["radiator.bounce"]


def test_shipped_geometry_inside_the_calibration_bounds(model, calib):
    for p in calib.parameters:
        v = cal.current(model, p)
        assert p.lower - 1e-6 <= v <= p.upper + 1e-6, f"{p.name} = {v} outside [{p.lower}, {p.upper}]"


def test_excluded_modes_are_documented(calib):
    assert set(calib.exclude) <= set(paper.TABLE3) and calib.exclude_reason


def test_why_table5_radiator_roll_is_not_fitted(calib, shipped):
    """Table 4 doubles the radiator bushings, which carry its roll: the roll frequency rises far more than
    the paper's 34.1/30.3 = 1.125 (the reason written in models/calibration.toml)."""
    present, optimal = shipped
    assert "radiator.roll" in calib.exclude_table5
    assert optimal["radiator.roll"] / present["radiator.roll"] > 1.25 > 34.1 / 30.3


def test_reduced_calibration_converges_from_a_prior(model, calib, targets):
    """Knock three pinned parameters off their calibrated values, then fit only them from there."""
    names = ("powertrain.com.z", "roll_mount.z", "radiator.bushing.upper_tilt")
    params = tuple(p for p in calib.parameters if p.name in names)
    truth = np.array([cal.current(model, p) for p in params])
    offset = np.array([0.3 * (p.upper - p.lower) for p in params]) * np.array([1, -1, 1])
    start = np.clip(truth + offset, [p.lower for p in params], [p.upper for p in params])
    reduced = replace(calib, parameters=tuple(replace(p, prior=float(x)) for p, x in zip(params, start)),
                      regularization=0.0, starts=1)
    before = cal.residuals(model, reduced, start, targets=targets)
    result = cal.calibrate(cal.apply(model, params, start), reduced, targets=targets, starts=1, max_nfev=40)
    fitted = cal.residuals(model, reduced, result.x, targets=targets)
    assert np.sum(fitted**2) < 0.5 * np.sum(before**2)
    span = np.array([p.upper - p.lower for p in params])
    assert np.all(np.abs(result.x - truth) <= 0.05 * span), (result.x, truth)


def test_apply_writes_tilts_and_signed_components(model, calib):
    tilt = next(p for p in calib.parameters if p.kind == "tilt_yz" and p.sign < 0)
    span = next(p for p in calib.parameters if p.signs)
    m = cal.apply(model, (tilt, span), (30.0, 0.3))
    assert cal.current(m, tilt) == pytest.approx(30.0)
    d = np.asarray(m.values[tilt.key])[tilt.targets[0]]
    assert d[1] < 0 and np.linalg.norm(d) == pytest.approx(1.0)
    pts = np.asarray(m.values[span.key])
    assert [pts[t] for t in span.targets] == pytest.approx([s * 0.3 for s in span.signs])


def test_uncertainty_samples_meet_the_targets(model, calib, targets):
    res = cal.uncertainty(model, calib, 4, seed=3, targets=targets)
    assert res.samples.shape == (4, len(calib.parameters))
    again = cal.uncertainty(model, calib, 4, seed=3, targets=targets)
    np.testing.assert_array_equal(res.samples, again.samples)  # seeded: reproducible
    for row in res.samples:
        m = cal.apply(model, calib.parameters, row)
        present = cal.frequencies(m)
        for k, (sim, _) in paper.TABLE3.items():
            if k not in calib.exclude:
                assert abs(present[k] / sim - 1) <= calib.table3_tolerance + 1e-9
    assert np.all(np.isfinite(res.predictions["seat_level_db"])) and "seat level" in res.table()


def test_uncertainty_states_the_model_beside_its_alternatives(model, calib, targets):
    """The walk keeps the calibrated model's own predictions (the claim computed afresh here, and its modes); each
    row says how many alternatives lie below it and whether it lies inside their range; no percentile is printed.
    A thinned walk keeps every k-th accepted step: as many samples, from a walk k times as long."""
    from suv_mj.dynamics import linear
    from suv_mj.paper.claim import claim

    res = cal.uncertainty(model, calib, 4, seed=3, targets=targets)
    c = claim(model)
    assert res.start["seat_level_db"] == pytest.approx(c.seat_db, abs=1e-9)
    assert res.start["paper_optimum_delta_db"] == pytest.approx(c.seat_delta_db, abs=1e-9)
    freq = dict(zip(modeid.identify(model, linear.linearize(model), linear.modes(linear.linearize(model))),
                    linear.modes(linear.linearize(model)).frequency_hz))
    assert res.start["floor.bending_2"] == pytest.approx(freq["floor.bending_2"], rel=1e-6)
    for row in res.rows():
        v = res.predictions.get(row["key"], res.untabulated_hz.get(row["key"]))
        assert row["below"] == int(np.sum(v < row["model"])) and row["inside"] == (v.min() <= row["model"] <= v.max())
    text = res.table()
    assert "the model" in text and "lowest" in text and "%" not in text.split("\n\n", 1)[1]
    thinned = cal.uncertainty(model, calib, 4, seed=3, targets=targets, thin=3)
    assert len(thinned) == 4 and not np.array_equal(thinned.samples, res.samples)
    assert res.to_dict()["seat_level_db"]["below_model"] == res.rows()[0]["below"]


def _reduced_calibration(tmp_path):
    """The shipped calibration file with two of its parameters (roll_mount.z, c2.x) and one start."""
    from suv_mj.model import DEFAULT_MODEL_PATH

    full = DEFAULT_MODEL_PATH.with_name("calibration.toml").read_text()
    head, params = full.split("\n[[parameter]]", 1)
    keep = [p for p in ("\n" + params).split("\n[[parameter]]") if 'name = "roll_mount.z"' in p or 'name = "c2.x"' in p]
    path = tmp_path / "c.toml"
    path.write_text(head.replace("starts = 4", "starts = 1") + "".join("\n[[parameter]]" + p for p in keep))
    return path


def test_calibrate_command_rewrites_a_model_file_and_a_rerun_leaves_it_as_it_is(tmp_path, model, capsys):
    """End to end on a copy: a reduced calibration of a detuned model rewrites only the calibrated lines, and the
    file loads; the same calibration run again agrees with what it wrote within the reproduction tolerances and
    leaves every file as it is."""
    import json
    from types import SimpleNamespace

    from suv_mj.cli import app as cli
    from suv_mj.model import DEFAULT_MODEL_PATH, load

    calib_file = _reduced_calibration(tmp_path)
    model_file = tmp_path / "m.toml"
    text = cal.write_calibrated(DEFAULT_MODEL_PATH, model, SimpleNamespace(  # roll mount and C2 far from calibrated
        calibration=cal.load_calibration(calib_file), x=np.array([0.45, -1.5])))
    model_file.write_text(text)

    # --max-evals 6 (not 15): the rewrite and the rerun's agreement are checked, not the fit's optimum (both runs fit
    # from the same prior on the same budget, so they agree whatever that budget is)
    def run(out):  # the command in this process (the command line, not a fresh interpreter, is what is tested)
        code = cli.main(["calibrate", "--model", str(model_file), "--calibration", str(calib_file), "--max-evals", "6",
                         "--no-feasibility", "--json", "--out", str(tmp_path / out)])
        captured = capsys.readouterr()
        assert code == 0, captured.err
        assert (tmp_path / out / "calibration_report.md").exists()
        return json.loads(captured.out)

    out = run("first")
    assert out["agrees_with_shipped"] is False and out["written"] == str(model_file)
    changed = [a for a, b in zip(text.splitlines(), model_file.read_text().splitlines()) if a != b]
    assert 1 <= len(changed) <= 2 and all("roll_mount" in line or "point =" in line for line in changed)
    assert "calibrated (c.toml: " in model_file.read_text()
    load(model_file)
    notes = (tmp_path / "CALIBRATION.md").read_text()
    written = model_file.read_text()
    again = run("again")
    assert again["agrees_with_shipped"] is True and again["written"] is None, again["differences"]
    assert model_file.read_text() == written and (tmp_path / "CALIBRATION.md").read_text() == notes


def test_a_joint_key_in_schema_1_spelling_is_the_schema_2_key(model, calib, tmp_path):
    """A calibration file may spell a joint key as schema 1 did (floor_joints.c2.point): it is read as schema 2's
    key (joints.c2.point), moves the same element, and its line is found in a schema-1 model file too
    ([floor_joints.c2] point = ...), where the rewrite puts the calibrated value."""
    from pathlib import Path

    from suv_mj.model import DEFAULT_MODEL_PATH, load
    from suv_mj.model import loads as load_text

    text = DEFAULT_MODEL_PATH.with_name("calibration.toml").read_text()
    legacy = tmp_path / "legacy.toml"
    legacy.write_text(text.replace('key = "joints.c2.point"', 'key = "floor_joints.c2.point"'))
    old = cal.load_calibration(legacy)
    assert [p.key for p in old.parameters] == [p.key for p in calib.parameters]
    c2 = [p for p in calib.parameters if p.name in ("c2.x", "c2.z")]
    schema1 = Path(__file__).parent / "data" / "suv_idle_schema1.toml"
    reduced = replace(old, parameters=tuple(p for p in old.parameters if p.name in ("c2.x", "c2.z")))
    cal.check_rewritable(schema1, load(schema1), reduced)  # its [floor_joints.c2] point line is found
    x = np.array([-1.80, 0.55])
    res = cal.assess(model, reduced, x, targets=paper_targets(reduced), identifiability=False)
    new = cal.write_calibrated(schema1, load(schema1), res)
    line = next(s for s in new.split("[floor_joints.c2]")[1].splitlines() if s.startswith("point ="))
    assert line.startswith("point = { value = [-1.8, 0, 0.55]") and "c2.x, c2.z" in line
    assert np.allclose(load_text(new).values["joints.c2.point"], [-1.80, 0.0, 0.55])
    assert np.allclose(cal.apply(model, c2, x).values["joints.c2.point"], [-1.80, 0.0, 0.55])


def test_erratum_8_per_wheel_is_nearer_table3(model):
    """Suspension 28.9/31.6 N/mm per wheel (as modelled) vs per axle (half per spring): per wheel is nearer Table 3."""
    from suv_mj.model import Override

    per_axle = model.with_overrides([Override("scale", "suspension.front.stiffness", 0.5),
                                     Override("scale", "suspension.rear.stiffness", 0.5)])
    wheel, axle = cal.frequencies(model), cal.frequencies(per_axle)
    rigid = ("floor.bounce", "floor.pitch")
    err = lambda f: sum(np.log(f[k] / paper.TABLE3[k][0]) ** 2 for k in rigid)  # noqa: E731
    assert all(axle[k] < wheel[k] for k in rigid)
    assert err(wheel) < 0.5 * err(axle), (wheel, axle)
    # the body bounce, the paper's lowest mode, is the one per wheel gets close to (within 15 %)
    assert abs(wheel["floor.bounce"] / 1.2 - 1) < 0.15 < abs(axle["floor.bounce"] / 1.2 - 1)


def test_calibration_resumes_from_its_checkpoint(model, calib, targets, tmp_path):
    """Finished starts are kept as they complete; a rerun takes them from the checkpoint, same result."""
    params = tuple(p for p in calib.parameters if p.name in ("roll_mount.z", "c2.x"))
    reduced = replace(calib, parameters=params, starts=2)
    ck = tmp_path / "starts.jsonl"
    # 4 evaluations a start (not 10): what is checked is the resume (the finished start taken from the checkpoint,
    # the start whose line a crash cut fitted again to the same x), not where a fit ends
    first = cal.calibrate(model, reduced, targets=targets, max_nfev=4, checkpoint=ck)
    lines = ck.read_text().splitlines()
    assert len(lines) == 2
    ck.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # a crash cut the second line short
    notes = []
    again = cal.calibrate(model, reduced, targets=targets, max_nfev=4, checkpoint=ck, progress=notes.append)
    assert "from the checkpoint" in notes[0] and "from the checkpoint" not in notes[1]
    np.testing.assert_allclose(again.x, first.x, rtol=1e-12)


def test_calibrate_command_does_not_restart_an_interrupted_fit_silently(tmp_path, capsys):
    from suv_mj.cli import app as cli

    out = tmp_path / "run"
    (tmp_path / ".run.store").mkdir()
    assert cli.main(["calibrate", "--dry-run", "--out", str(out)]) == 2
    assert "add --resume" in capsys.readouterr().err
    assert cli.main(["calibrate", "--resume"]) == 2
    assert "--resume needs --out" in capsys.readouterr().err
