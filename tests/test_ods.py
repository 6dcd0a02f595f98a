"""The ODS against the time domain (MuJoCo's kinematics of a simulated run), MuJoCo's point Jacobian, closed forms."""

import json
import math

import mujoco
import numpy as np
import pytest

from suv_mj.cli import app as cli
from suv_mj.dynamics import linear, mjcf, simulate, spectrum
from suv_mj.analyses import ods
from suv_mj.analyses.context import AnalysisContext
from helpers import PAPER_BODIES as BODY_NAMES, PAPER_FLOOR
from suv_mj.dynamics import kinematics

ODS_KEYS = {"powertrain", "radiator", "intercooler", "front_floor", "middle_floor", "rear_floor", "floor"}


@pytest.fixture(scope="module")
def system(model):
    return linear.linearize(model)


@pytest.fixture(scope="module")
def deflection(model, system):
    return ods.operating_deflection(model, context=AnalysisContext(model, system))


def test_peak_displacement_closed_forms():
    # A line (any phase), a circle, and an ellipse with axes 3 and 4 (peak = semi-major axis).
    assert ods.peak_displacement(np.array([0.0, 2.0, 0.0]) * np.exp(0.7j)) == pytest.approx(2.0)
    assert ods.peak_displacement(np.array([1.0, 1j, 0.0])) == pytest.approx(1.0)
    assert ods.peak_displacement(np.array([3.0, 4j, 0.0])) == pytest.approx(4.0)
    u = np.array([1 + 2j, -0.5 + 1j, 0.3 - 0.2j])  # against a brute-force sweep of the phase
    theta = np.linspace(0, 2 * np.pi, 20001)
    brute = np.max(np.linalg.norm(np.real(np.outer(np.exp(1j * theta), u)), axis=1))
    assert ods.peak_displacement(u) == pytest.approx(brute, rel=1e-7)


def test_point_jacobian_matches_mujoco(model, system):
    mjm = mjcf.compile_model(model)
    data = mujoco.MjData(mjm)
    mujoco.mj_forward(mjm, data)
    for body in BODY_NAMES:
        for p in model.bodies[body].measurement_points:
            jp, jr = np.zeros((3, mjm.nv)), np.zeros((3, mjm.nv))
            mujoco.mj_jac(mjm, data, jp, jr, np.asarray(p, float), mjm.body(body).id)
            # linearize() takes body Jacobians after mjd_transitionFD, i.e. at a configuration off rest by its
            # finite-difference step (1e-6): the rear floor's differ from rest by ~6e-7 m/rad, hence the tolerance.
            np.testing.assert_allclose(kinematics.point_jacobian(model, body, p), jp, atol=2e-6)


def test_response_gives_the_frequency_domain_seat_level(model, system, deflection):
    # Direct solve of the second-order system vs the state-space eigen-expansion of linear.frf.
    w = 2 * math.pi * deflection.frequency_hz
    seat = -(w**2) * system.Jz_seat @ deflection.response
    assert seat == pytest.approx(linear.seat_level(model, system)[1], rel=1e-6)


def test_ods_matches_time_domain_within_0p1_db(model, deflection):
    """Peak displacement of every measurement point from a simulated run (MuJoCo sites), vs the linear ODS."""
    mjm = mjcf.compile_model(model)
    run = simulate.idle(model, context=AnalysisContext(model, None, mjm))
    assert run.converged
    periods = model.solver.window_periods
    window = periods * model.solver.steps_per_period
    data = mujoco.MjData(mjm)
    mujoco.mj_kinematics(mjm, data)
    rest = data.site_xpos.copy()
    xpos = np.empty((window, mjm.nsite, 3))
    for k, q in enumerate(run.qpos[-window:]):
        data.qpos[:] = q
        mujoco.mj_kinematics(mjm, data)
        xpos[k] = data.site_xpos
    theta = np.linspace(0, 2 * np.pi, 3601)
    for body in BODY_NAMES:
        peaks = []
        for i in range(len(model.bodies[body].measurement_points)):
            s = mjm.site(f"{body}.point.{i}").id
            u = np.array([spectrum.harmonic(xpos[:, s, a] - rest[s, a], periods) for a in range(3)])
            peaks.append(np.max(np.linalg.norm(np.real(np.outer(np.exp(1j * theta), u)), axis=1)))
        td = max(peaks)
        fd = deflection.bodies[body].peak_amplitude_m
        assert abs(20 * math.log10(td / fd)) < 0.1, (body, td, fd)
        # Symmetric points can tie: the point the ODS names must be a peak point of the time domain too.
        assert abs(20 * math.log10(peaks[deflection.bodies[body].point] / td)) < 0.1, body


def test_floor_is_the_largest_segment_and_motions_are_physical(deflection):
    segs = {s: deflection.bodies[s].peak_amplitude_m for s in PAPER_FLOOR}
    floor = deflection.bodies["floor"]
    assert floor.peak_amplitude_m == max(segs.values()) and floor.segment == max(segs, key=segs.get)
    # The intercooler has one coordinate (bounce); the radiator two (bounce, roll); the gas torque pitches the engine.
    assert deflection.bodies["intercooler"].dominant_motion == "bounce"
    assert deflection.bodies["radiator"].dominant_motion in ("bounce", "roll")
    assert deflection.bodies["powertrain"].dominant_motion == "pitch"
    for b in deflection.bodies.values():
        assert b.dominant_motion == max(b.motion_amplitudes, key=b.motion_amplitudes.get)


def test_motion_amplitudes_from_the_harmonic_response(model, system, deflection):
    """The parts that are roots of the tree, from q̂ = Z(ω)⁻¹ B T: bounce |ẑ|, roll and pitch the rotation's
    amplitude times the largest lever arm from the mass centre to a measurement point (y–z and x–z planes)."""
    from suv_mj.model.excitation import gas_torque_amplitude

    q = linear.steady_state(system, model.excitation.frequency, system.B * gas_torque_amplitude(model.excitation))
    for name in ("powertrain", "radiator", "intercooler"):
        body = model.bodies[name]
        r = np.asarray(body.measurement_points) - body.com
        lever = {"bounce": 1.0, "roll": np.hypot(r[:, 1], r[:, 2]).max(), "pitch": np.hypot(r[:, 0], r[:, 2]).max()}
        got = deflection.bodies[name].motion_amplitudes
        for motion, axis in (("bounce", "z"), ("roll", "rx"), ("pitch", "ry")):
            coordinate = f"{name}.{axis}"
            want = abs(q[system.dof_names.index(coordinate)]) * lever[motion] if coordinate in system.dof_names else 0.0
            assert got[motion] == pytest.approx(want, rel=1e-9, abs=1e-15), (name, motion)
        assert got["x"] == got["y"] == got["yaw"] == 0.0  # none of these parts moves so


def test_ods_json(capsys, deflection):
    assert cli.main(["ods", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frequency_hz"] == pytest.approx(27.7)
    assert set(out["bodies"]) == ODS_KEYS
    for name, entry in out["bodies"].items():
        assert set(entry) == {"peak_amplitude_m", "dominant_motion"}
        assert 0 < entry["peak_amplitude_m"] < 1e-3
        # the deflection checked against the time domain above (test_ods_matches_time_domain_within_0p1_db)
        assert entry["peak_amplitude_m"] == pytest.approx(deflection.bodies[name].peak_amplitude_m, rel=1e-9)
        assert entry["dominant_motion"] == deflection.bodies[name].dominant_motion
    assert out["bodies"]["floor"] == out["bodies"][out["floor_segment"]]


def test_ods_table_and_bad_override(capsys):
    assert cli.main(["ods"]) == 0
    assert "floor (" in capsys.readouterr().out
    assert cli.main(["ods", "--set", "radiator.weight=3 kg"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "unknown key" in err


def test_ods_out_writes_the_shape_figure_at_the_instant_of_largest_motion(model, deflection, tmp_path, capsys):
    from helpers import check_figure_layout

    out = tmp_path / "ods"
    assert cli.main(["ods", "--json", "--out", str(out)]) == 0
    json.loads(capsys.readouterr().out)  # stdout stays one JSON object
    assert {p.name for p in out.iterdir()} == {"ods.json", "ods.txt", "ods.png", "ods_shape.png"}
    assert cli.main(["ods", "--out", str(out)]) == 2  # an existing folder is never written into
    assert "not empty" in capsys.readouterr().err
    # the drawn instant: the largest sum of squared point displacements over the cycle, found here by brute force
    geo = deflection.geometry
    u = geo.displacements(deflection.response)
    theta = np.linspace(0, 2 * np.pi, 3601)
    energy = [np.sum((u * np.exp(1j * t)).real ** 2) for t in theta]
    q = deflection.shape()
    assert np.sum(geo.displacements(q) ** 2) == pytest.approx(max(energy), rel=1e-6)
    fig = deflection.shape_plot()
    words = check_figure_layout(fig)
    assert "27.7 Hz" in fig._suptitle.get_text() and "µm" in fig._suptitle.get_text()
    views = [a.get_title().split(" view")[0] for a in fig.axes]
    assert views == ["side", "top", "front", "isometric"]
    # the most-moving point is drawn the vehicle's display amplitude from rest in the side view's x–z plane at most
    side = fig.axes[0]
    dots = [ln for ln in side.get_lines() if ln.get_label() == "measurement points"][0]
    x, z = dots.get_data()
    assert np.max(np.hypot(x - geo.points[:, 0], z - geo.points[:, 2])) <= geo.amplitude + 1e-9
    assert words
