"""The Rerun recording read back with Rerun's own reader: entities, row counts, poses, forces, blueprint; `view`."""

import math

import mujoco
import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from suv_mj import cli, linear, mjcf, modeid, record, simulate, spectrum
from suv_mj.model import BODY_NAMES

MAG = 2000.0
STRIDE = 4


@pytest.fixture(scope="module")
def recorded(model, tmp_path_factory):
    run = simulate.idle(model)
    path = record.record_run(model, run, tmp_path_factory.mktemp("rec") / "recording.rrd",
                             magnification=MAG, frame_stride=STRIDE)
    return run, path


@pytest.fixture(scope="module")
def chunks(recorded):
    """{entity path: {"static": [record batches], "temporal": [record batches]}} of the recording store."""
    out = {}
    for ch in RrdReader(recorded[1]).store().stream().to_chunks():
        out.setdefault(ch.entity_path, {"static": [], "temporal": []})["static" if ch.is_static else "temporal"].append(
            ch.to_record_batch())
    return out


def _column(chunks, entity, name, timeline=record.TIMELINE):
    """(times, values) of a temporal component column, concatenated over chunks and sorted by time."""
    batches = [b for b in chunks[entity]["temporal"] if name in b.schema.names]
    times = np.concatenate([b.column(timeline).cast(pa.int64()).to_numpy() for b in batches])
    values = [v for b in batches for v in b.column(name).to_pylist()]
    order = np.argsort(times, kind="stable")
    return times[order], [values[i] for i in order]


def _static(chunks, entity, name):
    return next(b.column(name).to_pylist()[-1] for b in chunks[entity]["static"] if name in b.schema.names)


def _rotate(q_xyzw, v):
    x, y, z, w = q_xyzw
    u = np.array([x, y, z])
    return v + 2 * w * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))


def test_entities_exist(model, chunks):
    expected = {"/info", "/modes", "/ods", "/forces", "/signals/gas_torque", "/signals/seat_accel_z",
                "/spectrum/seat_accel_z", "/spectrum/idle_frequency", "/vehicle/connectors", "/vehicle/seat",
                "/ods/connectors"}
    expected |= {f"/vehicle/{b}" for b in BODY_NAMES} | {f"/ods/{b}" for b in BODY_NAMES}
    expected |= {f"/modes/{m}" for m in modeid.MODE_IDS}
    expected |= {f"/modes/{m}/{b}" for m in modeid.MODE_IDS for b in BODY_NAMES}
    assert expected <= set(chunks)
    mode_entities = {p.split("/")[2] for p in chunks if p.startswith("/modes/")}
    assert mode_entities == set(modeid.MODE_IDS)  # one entity per mode, nothing else under modes/


def test_row_counts_match_the_steps_logged(model, recorded, chunks):
    run, _ = recorded
    n = len(run.time)
    steps_ns = np.round(run.time * 1e9).astype(np.int64)
    for entity in ("/signals/gas_torque", "/signals/seat_accel_z"):
        t, v = _column(chunks, entity, "Scalars:scalars")
        assert len(t) == n and np.all(np.abs(t - steps_ns) <= 1)
    t, v = _column(chunks, "/forces", "Scalars:scalars")
    assert len(t) == n and all(len(row) == 3 for row in v)
    frames = len(range(0, n, STRIDE))
    n_conn = sum(c.count for c in model.connectors)
    for b in BODY_NAMES:
        t, _ = _column(chunks, f"/vehicle/{b}", "Transform3D:translation")
        assert len(t) == frames and np.all(np.abs(t - steps_ns[::STRIDE]) <= 1)
    t, strips = _column(chunks, "/vehicle/connectors", "LineStrips3D:strips")
    assert len(t) == frames and all(len(s) == n_conn for s in strips)
    for m in modeid.MODE_IDS + ("..",):
        entity = "/ods/powertrain" if m == ".." else f"/modes/{m}/powertrain"
        t, _ = _column(chunks, entity, "Transform3D:translation", record.MODE_TIMELINE)
        assert list(t) == list(range(record.PHASE_FRAMES))


def test_signals_equal_the_run(recorded, chunks):
    run, _ = recorded
    _, torque = _column(chunks, "/signals/gas_torque", "Scalars:scalars")
    _, accel = _column(chunks, "/signals/seat_accel_z", "Scalars:scalars")
    np.testing.assert_array_equal(np.ravel(torque), run.drive)
    np.testing.assert_array_equal(np.ravel(accel), run.seat_accel[:, 2])


def test_body_poses_equal_the_simulated_magnified_poses(model, recorded, chunks):
    """Each box's centre and orientation, as Rerun composes them, against MuJoCo's kinematics of the run, x MAG."""
    run, _ = recorded
    mjm = mjcf.compile_model(model)
    data = mujoco.MjData(mjm)
    rows = np.arange(0, len(run.time), STRIDE)
    for b in BODY_NAMES:
        com = model.bodies[b].com
        assert np.allclose(_static(chunks, f"/vehicle/{b}", "Boxes3D:centers")[0], com, atol=1e-6)
        _, trans = _column(chunks, f"/vehicle/{b}", "Transform3D:translation")
        _, quat = _column(chunks, f"/vehicle/{b}", "Transform3D:quaternion")
        for k in rows[:: max(1, len(rows) // 40)]:  # 40 frames spread over the run
            data.qpos[:] = run.qpos[k]
            mujoco.mj_kinematics(mjm, data)
            i = mjm.body(b).id
            want_centre = com + MAG * (data.xpos[i] - com)
            w = np.empty(3)
            mujoco.mju_quat2Vel(w, data.xquat[i], 1.0)
            j = k // STRIDE
            q = np.array(quat[j][0], float)
            centre = np.array(trans[j][0], float) + _rotate(q, com)
            assert np.allclose(centre, want_centre, atol=2e-6), (b, k)
            # The recorded rotation is the simulated rotation vector magnified: compare rotation vectors.
            angle = 2 * math.atan2(np.linalg.norm(q[:3]), q[3])
            axis = q[:3] / max(np.linalg.norm(q[:3]), 1e-300)
            assert np.allclose(axis * angle, MAG * w, atol=2e-6), (b, k)


def test_forces_balance_the_floor_inertia(model, recorded, chunks):
    """Newton for the three floor segments together: the sum of the path forces = Σ m a_z (at the idle harmonic)."""
    run, _ = recorded
    sys_ = linear.linearize(model)
    periods = model.solver.window_periods
    window = periods * model.solver.steps_per_period
    _, v = _column(chunks, "/forces", "Scalars:scalars")
    total = np.sum(np.array(v)[-window - 1:-1], axis=1)
    z = sum(model.bodies[s].mass * (run.qpos @ sys_.body_jacobians[s][0][2]) for s in
            ("front_floor", "middle_floor", "rear_floor"))
    accel = (z[2:] - 2 * z[1:-1] + z[:-2]) / run.dt**2  # centred: accel[k] belongs to step k + 1
    f_hat = spectrum.harmonic(total, periods)
    ma_hat = spectrum.harmonic(accel[-window:], periods)
    # The second difference reads ω² low by (ωh)²/12; put that back before comparing.
    w = 2 * math.pi * model.excitation.frequency
    ma_hat /= (2 - 2 * math.cos(w * run.dt)) / (w * run.dt) ** 2
    assert abs(f_hat / ma_hat - 1) < 0.01


def test_spectrum_marks_the_idle_frequency(model, recorded, chunks):
    """The marked bar sits on the idle frequency with the run's converged seat amplitude; the spectrum holds it."""
    run, _ = recorded
    mark_f = _static(chunks, "/spectrum/idle_frequency", "BarChart:abscissa")[0]["buffer"]
    mark_a = _static(chunks, "/spectrum/idle_frequency", "BarChart:values")[0]["buffer"]
    assert mark_f == [pytest.approx(model.excitation.frequency)]
    assert mark_a == [pytest.approx(abs(run.amplitude), rel=1e-9)]
    freq = np.array(_static(chunks, "/spectrum/seat_accel_z", "BarChart:abscissa")[0]["buffer"])
    amp = np.array(_static(chunks, "/spectrum/seat_accel_z", "BarChart:values")[0]["buffer"])
    assert amp[np.argmin(np.abs(freq - mark_f[0]))] == pytest.approx(mark_a[0]) == amp.max()


def test_blueprint_and_magnification_are_stored(recorded, chunks):
    reader = RrdReader(recorded[1])
    (rec,), blueprints = reader.recordings(), reader.blueprints()
    assert len(blueprints) == 1 and blueprints[0].application_id == rec.application_id
    names, timeline = [], None
    for ch in reader.store(store=blueprints[0]).stream().to_chunks():
        b = ch.to_record_batch()
        if "ViewBlueprint:display_name" in b.schema.names:
            names += [x[0] for x in b.column("ViewBlueprint:display_name").to_pylist()]
        if "TimePanelBlueprint:timeline" in b.schema.names:
            timeline = b.column("TimePanelBlueprint:timeline").to_pylist()[0][0]
    assert timeline == record.TIMELINE
    assert f"Idle run (motion x{MAG:g})" in names and "Mode list" in names
    assert any(n.startswith("Seat spectrum") for n in names) and any(n.startswith("Seat vertical") for n in names)
    assert sum(n.split()[0] in modeid.MODE_IDS for n in names) == len(modeid.MODE_IDS)
    assert _static(chunks, "/__properties/suv_mj", "magnification") == [MAG]
    assert f"magnified x{MAG:g}" in _static(chunks, "/info", "TextDocument:text")[0]


def test_failed_recording_leaves_nothing(model, recorded, tmp_path, monkeypatch):
    run, _ = recorded

    def boom(*a, **k):
        raise RuntimeError("injected")

    monkeypatch.setattr(record, "scene_kinematics", boom)
    with pytest.raises(RuntimeError):
        record.record_run(model, run, tmp_path / "r.rrd")
    assert list(tmp_path.iterdir()) == []


def test_view_resolves_run_folders_and_files(recorded, tmp_path, monkeypatch, capsys):
    _, path = recorded
    calls = []
    monkeypatch.setattr(record, "open_viewer", lambda p, web=False, **kw: calls.append((p, web)) or 0)
    assert cli.main(["view", str(path.parent)]) == 0
    assert cli.main(["view", str(path), "--web"]) == 0
    assert calls == [(path, False), (path, True)]
    (tmp_path / "empty_run").mkdir()
    (tmp_path / "notes.rrd").write_text("not a recording")
    for bad, needle in ((tmp_path / "nope", "no such"), (tmp_path / "empty_run", "no recording.rrd"),
                        (tmp_path / "notes.rrd", "not a Rerun recording")):
        capsys.readouterr()
        assert cli.main(["view", str(bad)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and needle in err and "Traceback" not in err
    assert len(calls) == 2


def test_open_viewer_runs_the_bundled_cli(monkeypatch, tmp_path):
    seen = []
    monkeypatch.setattr(record.subprocess, "call", lambda cmd: seen.append(cmd) or 0)
    assert record.open_viewer(tmp_path / "x.rrd", web=True) == 0
    assert seen[0][1:] == ["-m", "rerun_cli", str(tmp_path / "x.rrd"), "--web-viewer"]
