"""Robust design over the idle-speed band: the band optimum against the nominal one, levels against MuJoCo."""

import contextlib
import io

import numpy as np
import pytest

from helpers import shipped_search_shared, small_search
from suv_mj.cli import app as cli
from suv_mj.dynamics import linear
from suv_mj.dynamics.parametric import ParametricSystem
from suv_mj.paper.vehicle import paper_optimum
from suv_mj.studies import optimize, robust
from suv_mj.studies.design import DesignSpace


@pytest.fixture(scope="module")
def ps(model):
    return ParametricSystem.build(model)


@pytest.fixture(scope="module")
def nominal(model, ps):
    with shipped_search_shared():  # the shipped model's search, run once a process (helpers)
        return optimize.run(model, progress=False, confirm=False, ps=ps, reference=paper_optimum(model))


@pytest.fixture(scope="module")
def result(model, ps, nominal):
    # a small search budget: the band search beats the nominal optimum's worst case by far more than it needs
    return robust.run(model, band=(780, 880), progress=False, ps=ps, nominal=nominal, popsize=6, maxiter=30)


def test_robust_worst_case_is_no_higher_than_the_nominal_optimum(result):
    """Acceptance: over the band the robust optimum's worst case is no higher than the nominal optimum's."""
    assert not result.kept_nominal  # the band search found it by itself
    assert result.levels["robust"].max() <= result.levels["nominal"].max()
    # and the nominal optimum is the better design exactly at the frequency it was tuned for
    assert result.idle_db["nominal"] <= result.idle_db["robust"] + 1e-9


def test_band_levels_match_mujoco_linearisations_of_the_designs(model, ps, result):
    space = DesignSpace.declared(ps)
    for name in ("present", "robust", "paper"):
        variant = model.with_params(space.as_dict(space.values(result.ratios[name])))
        exact = linear.seat_level(variant, linear.linearize(variant), rpm=result.rpm)[0]
        np.testing.assert_allclose(result.levels[name], exact, atol=0.01)


def test_mean_objective_beats_the_nominal_mean(model, ps, nominal, monkeypatch):
    # a small search budget, without the L-BFGS-B polish: the differential evolution alone beats the nominal
    # optimum's mean by about 5 dB (the polish would add 1 dB at four times the cost)
    small_search(monkeypatch, polish=False)
    r = robust.run(model, band=(780, 880), objective="mean", progress=False, ps=ps, nominal=nominal,
                   popsize=6, maxiter=30)
    assert not r.kept_nominal  # found by the search itself, not the fallback to the nominal optimum
    assert r.levels["robust"].mean() <= r.levels["nominal"].mean() + 1e-9


def test_band_json_and_widths(model, result):
    band = result.to_dict()["band"]
    for key in ("rpm", "present_max_db", "optimum_max_db", "present_mean_db", "optimum_mean_db"):
        assert key in band
    assert band["rpm"][0] == 780 and band["rpm"][-1] == 880
    present = linear.seat_level(model, linear.linearize(model), rpm=np.asarray(band["rpm"]))[0]  # MuJoCo's own linearisation
    assert band["present_max_db"] == pytest.approx(present.max(), abs=0.01)
    assert band["present_mean_db"] == pytest.approx(present.mean(), abs=0.01)
    assert band["optimum_max_db"] == pytest.approx(max(band["levels"]["robust"]))
    for d, s in band["designs"].items():
        b = s["beats_present_by_3db"]
        delta = result.sweep_levels[d] - result.sweep_levels["present"]
        assert b["total_rpm"] == pytest.approx(np.count_nonzero(delta <= -3) * 1.0)
        assert b["width_rpm"] <= b["total_rpm"]


def test_study_optimize_rpm_band_cli_rejects_bad_band():
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["study", "optimize", "--rpm-band", "880:780", "--json"])
    assert code == 2 and len(err.getvalue().strip().splitlines()) == 1


def test_band_markdown_for_the_report(model, ps, nominal, result):
    text = robust.band_markdown(model, nominal, (780, 880), ps=ps)
    rows = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line][1:]
    assert [r.split("|")[1].strip() for r in rows] == ["present design", "our optimum",
                                                       "the paper's optimum (Table 4 ratios)"]
    worst = {r.split("|")[1].strip(): float(r.split("|")[5].split()[0]) for r in rows}
    assert worst["our optimum"] == pytest.approx(result.levels["nominal"].max(), abs=0.005)
    assert worst["present design"] == pytest.approx(result.levels["present"].max(), abs=0.005)


def test_readme_band_table_is_current(model, ps, nominal):
    from helpers import assert_lines_in_document, band_script_and_block

    _, block = band_script_and_block()
    table = robust.band_markdown(model, nominal, ps=ps).rstrip()
    assert_lines_in_document(table.splitlines(), block, "README band block",
                             "uv run python scripts/band_readme.py --write")


def test_robust_search_over_chosen_variables(model, ps):
    """--vars with --rpm-band: the robust search runs over the chosen variables, and its worst case is no higher
    than the nominal optimum's over the same variables."""
    space = DesignSpace.from_specs(ps, ["powertrain.engine_mount.stiffness:0.5:2"])
    r = robust.run(model, space=space, ps=ps, progress=False, confirm=False, popsize=6, maxiter=30)
    assert len(r.ratios["robust"]) == 1
    assert np.max(r.levels["robust"]) <= np.max(r.levels["nominal"]) + 1e-9
