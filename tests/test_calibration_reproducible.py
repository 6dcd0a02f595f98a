"""Issue 20: calibration reproducible within stated tolerances, with verdicts that a rerun within them cannot flip,
and a Pareto sweep that resumes and says how long it has left.

A rerun on another machine is simulated by inputs that differ in their last digits: the model's values scaled by
1 + 1e-13, which changes every rounding of the fit's path as a different BLAS would.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, strategies as st

from suv_mj.calibration import calibrate as cal
from suv_mj.calibration import reproducibility as rep
from suv_mj.model import DEFAULT_MODEL_PATH, load
from suv_mj.paper import tradeoff
from suv_mj.paper.targets import paper_targets

SHIPPED = {"default": ("suv_idle.toml", "calibration.toml"), "modal": ("suv_idle_modal.toml", "calibration_modal.toml")}
#: A small calibration for the tests: parameters the data pin, one start from the prior and one random.
SMALL = ("powertrain.com.z", "roll_mount.z", "roll_mount.tilt", "radiator.bushing.half_span", "c2.x")


@pytest.fixture(scope="module")
def calib():
    return cal.load_calibration()


@pytest.fixture(scope="module")
def small(calib):
    return replace(calib, parameters=tuple(p for p in calib.parameters if p.name in SMALL), starts=2)


def _perturbed(model, calib, rel=1e-13):
    """The model with every fitted key's values scaled by 1 + rel: the same model to its last digits."""
    keys = {p.key for p in calib.fitted}
    return model.with_params({k: np.asarray(model.values[k], dtype=float) * (1 + rel) for k in keys})


# ------------------------------------------------------------------------------------------------ verdicts
def test_a_margin_inside_the_tolerance_is_reported_at_the_limit():
    tol, band = 0.02, rep.ERROR_TOLERANCE
    assert rep.verdict(0.02 - 2 * band, tol) == "ok" and rep.verdict(-0.02 - 2 * band, tol) == "MISSED"
    for e in (0.0201, -0.0201, 0.0199, -0.02, 0.02 + 0.9 * band, 0.02 - 0.9 * band):
        assert rep.verdict(e, tol) == "at the limit", e


@given(st.floats(-0.2, 0.2), st.floats(-1.0, 1.0), st.sampled_from([0.02, 0.03, 0.05]))
def test_a_rerun_within_the_tolerance_never_turns_ok_into_missed(e, frac, tol):
    a, b = rep.verdict(e, tol), rep.verdict(e + frac * rep.ERROR_TOLERANCE, tol)
    assert {a, b} != {"ok", "MISSED"}


@pytest.mark.parametrize("which", sorted(SHIPPED))
def test_the_shipped_verdicts_are_stable_at_the_measured_spread(which, request):
    """Every verdict of a shipped calibration stays what it is when its error moves by a tenth of the tolerance,
    ten times the spread measured between reruns (README): no shipped margin sits on a band edge."""
    mf, cf = SHIPPED[which]
    if which == "default":  # the shipped model and calibration, as the session and this module loaded them
        assert (mf, cf) == (DEFAULT_MODEL_PATH.name, "calibration.toml")
        model, calib = request.getfixturevalue("model"), request.getfixturevalue("calib")
    else:
        model, calib = load(DEFAULT_MODEL_PATH.with_name(mf)), cal.load_calibration(DEFAULT_MODEL_PATH.with_name(cf))
    targets = paper_targets(calib)
    res = cal.assess(model, calib, [cal.current(model, p) for p in calib.fitted], targets=targets, identifiability=False)
    spread = rep.ERROR_TOLERANCE / 10
    for t, err in zip(targets.tables, res.errors):
        for k, e in err.items():
            assert rep.verdict(e - spread, t.tolerance) == rep.verdict(e + spread, t.tolerance), (which, t.label, k, e)


# ------------------------------------------------------------------------------------------------ the comparison
def test_calibration_differences_accept_within_and_refuse_beyond_the_tolerance(model, small):
    targets = paper_targets(small)
    x = np.array([cal.current(model, p) for p in small.fitted])
    a = cal.assess(model, small, x, targets=targets, identifiability=False)
    span = np.array([p.upper - p.lower for p in small.fitted])
    near = replace(a, x=x + 0.5 * rep.PARAMETER_TOLERANCE * span)
    far = replace(a, x=x + np.eye(len(x))[2] * 2 * rep.PARAMETER_TOLERANCE * span)
    assert rep.calibration_differences(a, near) == []
    assert [d.split(":")[0] for d in rep.calibration_differences(a, far)] == [f"parameter {small.fitted[2].name}"]
    off = replace(a, errors=({**a.errors[0], "floor.torsion": a.errors[0]["floor.torsion"] + 2 * rep.ERROR_TOLERANCE},
                             a.errors[1]))
    assert rep.calibration_differences(a, off)[0].startswith("Table 3 error floor.torsion")
    assert rep.calibration_differences(a, replace(a, cost=a.cost * (1 + 2 * rep.COST_TOLERANCE)))[0].startswith("cost")
    assert rep.calibration_differences(a, replace(a, cost=a.cost * (1 + 0.5 * rep.COST_TOLERANCE))) == []


def test_a_rerun_whose_inputs_differ_in_their_last_digits_agrees_within_the_tolerance(model, small):
    """The fit is chaotic in its last digits: the two runs differ, but by far less than the stated tolerances."""
    targets = paper_targets(small)
    a = cal.calibrate(model, small, targets=targets, starts=1, max_nfev=10)
    b = cal.calibrate(_perturbed(model, small), small, targets=targets, starts=1, max_nfev=10)
    assert rep.calibration_differences(a, b, levels=("seat_delta_db", "floor_delta_db")) == []


# ------------------------------------------------------------------------------------------------ Pareto
def test_pareto_front_resumes_from_its_checkpoint_and_estimates_the_time_left(model, small, tmp_path):
    """A fit per weight and branch is kept as it completes; a rerun after a crash fits only what is missing and
    gives the same front; each line says how many fits are done and the minutes left."""
    small = replace(small, parameters=small.parameters[:2])
    ck = tmp_path / "fits.jsonl"
    notes: list[str] = []
    first = tradeoff.pareto(model, small, (0.0, 3.0, 10.0), max_nfev=6, checkpoint=ck, progress=notes.append)
    lines = ck.read_text().splitlines()
    assert len(lines) == len(notes) >= 4 and all("min left" in n and "fits" in n for n in notes)
    ck.write_text("\n".join(lines[:-2]) + "\n" + lines[-2][: len(lines[-2]) // 2])  # a crash cut a line short
    again: list[str] = []
    second = tradeoff.pareto(model, small, (0.0, 3.0, 10.0), max_nfev=6, checkpoint=ck, progress=again.append,
                             workers=2)
    assert ["from the checkpoint" in n for n in again] == [True] * (len(lines) - 2) + [False, False]
    assert second.to_dict() == first.to_dict()  # two worker processes: the same numbers
    assert {p.branch for p in first.points} <= {"modal", "claim"}


def test_front_differences_accept_within_and_refuse_beyond_the_tolerance():
    front = tradeoff.ParetoFront.load(DEFAULT_MODEL_PATH.with_name("pareto.json"))
    p = front.points[1]
    near = tradeoff.ParetoFront(front.points[:1] + (replace(p, floor_delta_db=p.floor_delta_db
                                                              + 0.5 * rep.SWEEP_LEVEL_TOLERANCE_DB),) + front.points[2:])
    far = tradeoff.ParetoFront(front.points[:1] + (replace(p, table5_max=p.table5_max + 2 * rep.SWEEP_ERROR_TOLERANCE),)
                               + front.points[2:])
    assert tradeoff.front_differences(front, near) == []
    assert [d.split(":")[0] for d in tradeoff.front_differences(front, far)] == [f"weight {p.weight:g}"]
    assert tradeoff.front_differences(front, tradeoff.ParetoFront(front.points[1:]))[0].startswith("weights")
    # a seat change near a nodal line (it moves by more than 0.5 dB under 5 cm seat moves) is held to its spread
    shaky = replace(p, seat_spread_db=0.8)
    for shift, agrees in ((1.0, True), (1.3, False)):
        moved = replace(shaky, seat_delta_db=shaky.seat_delta_db + shift)
        pair = [tradeoff.ParetoFront(front.points[:1] + (q,) + front.points[2:]) for q in (shaky, moved)]
        assert (tradeoff.front_differences(*pair) == []) is agrees, shift


# ------------------------------------------------------------------------------------------------ results
@pytest.mark.figures
def test_the_results_keep_the_result_contract(model, small, tmp_path):
    from suv_mj.util.results import Result

    from helpers import FigureReplay

    targets = paper_targets(small)
    res = cal.assess(model, small, [cal.current(model, p) for p in small.fitted], targets=targets, identifiability=False)
    unc = cal.uncertainty(model, small, 1, targets=targets, seed=1)
    front = tradeoff.ParetoFront.load(DEFAULT_MODEL_PATH.with_name("pareto.json"))
    replay = FigureReplay()  # each figure rasterised for real by its result's first save, given again to the others
    for r, files in ((res, ("calibration_report.md", "calibration.json")),
                     (unc, ("uncertainty.md", "uncertainty.csv", "uncertainty.json", "uncertainty.png")),
                     (front, ("pareto.json", "pareto.png"))):
        assert isinstance(r, Result)
        folder = tmp_path / type(r).__name__
        folder.mkdir()
        with replay.drawing(type(r).__name__):
            assert r.save(folder) == folder and sorted(p.name for p in folder.iterdir()) == sorted(files)
        assert r.table() and r.to_dict()
        fig = r.plot()
        assert fig.axes
    from suv_mj.util.io import OutputPathError
    from suv_mj.util.runs import RunFolder

    for r, name in ((res, "calibration.json"), (unc, "uncertainty.json")):  # core's one rule (util.results.Output)
        with pytest.raises(OutputPathError, match="not empty"):
            r.save(tmp_path / type(r).__name__)  # a folder with files in it is refused, not written into
        with RunFolder(tmp_path / f"run-{type(r).__name__}") as run:  # an open run folder gets the files
            with replay.again(type(r).__name__):
                r.save(run)
            (run.path / "command.txt").write_text("mine\n")
        assert (run.target / name).is_file() and (run.target / "command.txt").is_file()
        with replay.again(type(r).__name__):
            assert r.save(tmp_path / f"new-{type(r).__name__}") == tmp_path / f"new-{type(r).__name__}"
    import json

    assert json.loads(json.dumps(res.to_dict()))["table3_error"] == res.errors[0]


def test_the_readme_states_both_durations_from_the_bench_file():
    """The Calibration section's durations are rendered from reports/bench.json (`scripts/bench.py --render`),
    never typed: the calibration and Pareto groups, or a line saying which group to run."""
    from helpers import ROOT, readme_between
    from suv_mj.paper import bench_report

    data = bench_report.load(ROOT / bench_report.BENCH_PATH)
    block = readme_between(bench_report.DURATION_BEGIN, bench_report.DURATION_END).strip()
    assert block == bench_report.durations(data), "run `uv run python scripts/bench.py --render`"
    for name, command in bench_report.DURATIONS.items():
        assert command in block and (f"`{name}` group" in block or f"--only {name}" in block)


def test_uncertainty_histogram_counts_are_integers():
    """One panel per prediction and untabulated mode, each counting geometries on integer ticks."""
    rng = np.random.default_rng(0)
    res = cal.UncertaintyResult(("a",), rng.random((7, 1)), {"seat_level_db": rng.normal(85, 0.3, 7),
                                                             "paper_optimum_delta_db": rng.normal(-8, 0.5, 7)},
                                {"seat_level_db": ("seat level", "dB")}, {"floor.roll": rng.normal(2.2, 0.1, 7)}, 0.25)
    fig = res.plot()
    fig.canvas.draw()
    assert len(fig.axes) == 3
    for ax in fig.axes:
        ticks = [t for t in ax.get_yticks() if ax.get_ylim()[0] <= t <= ax.get_ylim()[1]]
        assert len(ticks) >= 2 and all(float(t).is_integer() for t in ticks)
