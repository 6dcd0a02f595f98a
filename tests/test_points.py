"""``--point``: the level at any point and direction, against the seat output and MuJoCo's time domain."""

import json

import numpy as np
import pytest

from helpers import small_search
from suv_mj.cli import app as cli
from suv_mj.dynamics import linear, mjcf, simulate
from suv_mj.analyses import points
from suv_mj.analyses.context import AnalysisContext
from suv_mj.model import ModelError

SEAT = "middle_floor:-0.75,0.38,0.35"


@pytest.fixture(scope="module")
def sys_(model):
    return linear.linearize(model)


def test_seat_point_equals_the_seat_level(model, sys_):
    p = points.parse_point(SEAT, model)
    assert points.levels(model, [p], context=AnalysisContext(model, sys_))[0].level_db == pytest.approx(linear.seat_level(model, sys_)[0], abs=1e-9)
    # The retargeted system's FRF is the seat FRF (its output row came from the accelerometer, this one from Jacobians).
    f = np.linspace(1, 50, 50)
    h0, h1 = sys_.frf(f), points.retarget(model, sys_, p).frf(f)
    assert np.max(np.abs(h1 - h0) / np.abs(h0)) < 1e-8



@pytest.fixture(scope="module")
def probe_run(model, sys_):
    """The MuJoCo idle run with the accelerometer moved to a point, once per body and position: the compiled model
    holds the site, not the direction, so two directions at one point read one run."""
    runs = {}

    def run(p):
        key = (p.body, tuple(p.position))
        if key not in runs:
            mjm = mjcf.compile_model(model, probe=(p.body, p.position))
            runs[key] = simulate.idle(model, context=AnalysisContext(model, sys_, mjm))
        return runs[key]

    return run


@pytest.mark.parametrize("spec, axis", [("rear_floor:-2.3,-0.5,0.4", 2), ("rear_floor:-2.3,-0.5,0.4:x", 0),
                                        ("powertrain:0.58,0.45,0.92", None)])
def test_moved_point_against_the_time_domain(model, sys_, probe_run, spec, axis):
    """MuJoCo with its accelerometer moved to the point (an MJCF site, not a Jacobian) gives the same level.

    On the powertrain, which the torque drives directly, the accelerometer at the start of a step sees the
    held torque half a step early (its direct feedthrough), so there only the coordinates' harmonic is compared.
    """
    p = points.parse_point(spec, model)
    fd = points.levels(model, [p], context=AnalysisContext(model, sys_))[0].level_db
    assert abs(fd - linear.seat_level(model, sys_)[0]) > 0.5  # it is not the seat's answer
    run = probe_run(p)
    assert run.converged
    if axis is not None:
        assert points.run_level(model, run, np.eye(3)[axis]) == pytest.approx(fd, abs=0.02)
    assert points.time_domain_level(model, p, run, context=AnalysisContext(model, sys_)) == pytest.approx(fd, abs=0.02)


def test_vector_direction_is_normalised_and_projects(model, sys_):
    px, pz = (points.parse_point(f"rear_floor:-2.3,-0.5,0.4:{d}", model) for d in ("x", "z"))
    pv = points.parse_point("rear_floor:-2.3,-0.5,0.4:3,0,4", model)
    assert np.linalg.norm(pv.direction) == pytest.approx(1.0)
    assert np.allclose(points.row(model, sys_, pv), 0.6 * points.row(model, sys_, px) + 0.8 * points.row(model, sys_, pz))


@pytest.mark.parametrize("text, words", [
    ("floor:0,0,0", "unknown body"), ("middle_floor:1,2", "three"), ("middle_floor:a,b,c", "three"),
    ("middle_floor:-0.75,0.38,3.0", "outside the middle_floor box"), ("middle_floor:-0.75,0.38,0.35:0,0,0", "direction"),
    ("middle_floor:-0.75,0.38,0.35:w", "direction"), ("middle_floor", "BODY:x,y,z")])
def test_bad_points_are_refused(model, text, words):
    with pytest.raises(ModelError, match=words):
        points.parse_point(text, model)


def test_idle_whatif_and_study_take_points(tmp_path, capsys, model, sys_):
    assert cli.main(["idle", "--no-record", "--json", "--out", str(tmp_path / "idle"), "--point", SEAT,
                     "--point", "rear_floor:-2.3,-0.5,0.4:x"]) == 0
    out = json.loads(capsys.readouterr().out)
    seat, rear = out["points"]
    assert seat["level_db"] == pytest.approx(out["frequency_domain_db"], abs=1e-9)
    assert seat["time_domain_db"] == pytest.approx(out["time_domain_db"], abs=0.02)
    assert rear["direction"] == [1.0, 0.0, 0.0]
    # the rear point's level is the one MuJoCo's moved accelerometer gives (test_moved_point_against_the_time_domain),
    # and this run's own time domain agrees with it
    ref = points.levels(model, [points.parse_point("rear_floor:-2.3,-0.5,0.4:x", model)],
                        context=AnalysisContext(model, sys_))[0].level_db
    assert rear["level_db"] == pytest.approx(ref, abs=1e-9) and abs(ref - seat["level_db"]) > 0.5
    assert rear["time_domain_db"] == pytest.approx(ref, abs=0.02)
    assert cli.main(["whatif", "--json", "--scale", "radiator.mass=1.2", "--point", SEAT]) == 0
    w = json.loads(capsys.readouterr().out)
    assert w["points"][0]["delta_db"] == pytest.approx(w["frequency_domain_delta_db"], abs=1e-8)
    assert cli.main(["idle", "--no-record", "--out", str(tmp_path / "bad"), "--point", "middle_floor:9,9,9"]) == 2
    assert "--point middle_floor:9,9,9" in capsys.readouterr().err and not (tmp_path / "bad").exists()


def test_study_objective_at_a_point(tmp_path, capsys, model, monkeypatch):
    """The default objective is the seat; a point moves it, and the optimum is confirmed there in MuJoCo."""
    # the baselines, the objective and the time-domain confirmation at the design found are checked, not the optimum
    small_search(monkeypatch)
    argv = ["study", "optimize", "--json", "--vars", "powertrain.engine_mount.stiffness"]
    assert cli.main([*argv, "--out", str(tmp_path / "a"), "--point", SEAT]) == 0
    at_seat = json.loads(capsys.readouterr().out)
    assert cli.main([*argv, "--out", str(tmp_path / "b")]) == 0
    default = json.loads(capsys.readouterr().out)
    assert at_seat["baseline_db"] == pytest.approx(default["baseline_db"], abs=1e-8)
    rear = "rear_floor:-2.3,-0.5,0.4:x"
    assert cli.main([*argv, "--out", str(tmp_path / "c"), "--point", rear]) == 0
    moved = json.loads(capsys.readouterr().out)
    assert moved["baseline_db"] == pytest.approx(points.levels(model, [points.parse_point(rear, model)])[0].level_db,
                                                 abs=1e-6)
    assert moved["confirmed_in_time_domain"]
    assert moved["objective"]["direction"] == [1.0, 0.0, 0.0] and "objective" not in default
    assert cli.main([*argv, "--out", str(tmp_path / "d"), "--point", SEAT, "--point", rear]) == 2
    assert "one objective" in capsys.readouterr().err
