"""The Rerun recording read back with Rerun's own reader: entities, row counts, poses, forces, blueprint; `view`."""

import math

import mujoco
import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from suv_mj.cli import app as cli
from suv_mj.dynamics import linear, mjcf, simulate, spectrum
from suv_mj.paper.vehicle import mode_references
from suv_mj.recording import record
from helpers import PAPER_BODIES as BODY_NAMES, PAPER_MODE_IDS, blueprint_columns

MAG = 2000.0
STRIDE = 4


@pytest.fixture(scope="module")
def recorded(model, tmp_path_factory):
    run = simulate.idle(model)
    path = record.record_run(model, run, tmp_path_factory.mktemp("rec") / "recording.rrd",
                             magnification=MAG, frame_stride=STRIDE, reference=mode_references(model)[0])
    return run, path


@pytest.fixture(scope="module")
def chunks(recorded):
    """{entity path: {"static": [record batches], "temporal": [record batches]}} of the recording store."""
    out = {}
    for ch in RrdReader(recorded[1]).store().stream().to_chunks():
        out.setdefault(ch.entity_path, {"static": [], "temporal": []})["static" if ch.is_static else "temporal"].append(
            ch.to_record_batch())
    return out


def _rows(column: pa.ChunkedArray):
    """A column of (nested) lists as one numpy array of rows where every list at a depth has the same length (the
    recording's scalars, translations, quaternions and connector strips), else as Python lists; the same values
    either way (``to_pylist`` of a long column is most of what reading it back costs)."""
    arr = column.combine_chunks()
    shape = [len(arr)]
    while pa.types.is_list(arr.type) or pa.types.is_fixed_size_list(arr.type) or pa.types.is_large_list(arr.type):
        if arr.null_count:
            return column.to_pylist()
        lengths = np.unique(pa.compute.list_value_length(arr).to_numpy(zero_copy_only=False))
        if len(lengths) > 1:
            return column.to_pylist()
        shape.append(int(lengths[0]) if len(lengths) else 0)
        arr = arr.flatten()
    if arr.null_count or not (pa.types.is_floating(arr.type) or pa.types.is_integer(arr.type)):
        return column.to_pylist()
    return arr.to_numpy(zero_copy_only=False).reshape(shape)


_COLUMNS: dict = {}


def _column(chunks, entity, name, timeline=record.TIMELINE):
    """(times, values) of a temporal component column, concatenated over chunks and sorted by time (read once per
    recording: several tests read the same columns)."""
    key = (id(chunks), entity, name, timeline)
    if key not in _COLUMNS:
        batches = [b for b in chunks[entity]["temporal"] if name in b.schema.names]
        times = np.concatenate([b.column(timeline).cast(pa.int64()).to_numpy() for b in batches])
        values = _rows(pa.chunked_array([b.column(name) for b in batches]))
        order = np.argsort(times, kind="stable")
        _COLUMNS[key] = (chunks, times[order], values[order] if isinstance(values, np.ndarray)
                         else [values[i] for i in order])
    _, times, values = _COLUMNS[key]
    return times.copy(), values.copy() if isinstance(values, np.ndarray) else list(values)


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
    expected |= {f"/modes/{m}" for m in PAPER_MODE_IDS} | {"/vehicle/connector_ends", "/ods/powertrain/connector_ends"}
    expected |= {f"/{root}/{j.child}/hinge" for j in model.joints for root in ("vehicle", "ods")}
    expected |= {f"/modes/{m}/{b}" for m in PAPER_MODE_IDS for b in BODY_NAMES}
    assert expected <= set(chunks)
    mode_entities = {p.split("/")[2] for p in chunks if p.startswith("/modes/")}
    assert mode_entities == set(PAPER_MODE_IDS)  # one entity per mode, nothing else under modes/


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
    # the modes and the ODS loop on sim_time over the whole run, one cycle every MODE_CYCLE_S x speed seconds
    cycle = record.MODE_CYCLE_S * record.PLAYBACK_SPEED
    frames = math.ceil(run.time[-1] / cycle) * record.PHASE_FRAMES
    for m in PAPER_MODE_IDS + ("..",):
        entity = "/ods/powertrain" if m == ".." else f"/modes/{m}/powertrain"
        t, trans = _column(chunks, entity, "Transform3D:translation")
        assert len(t) == frames and t[-1] >= steps_ns[-1] - cycle * 1e9
        np.testing.assert_allclose(np.diff(t), cycle / record.PHASE_FRAMES * 1e9, atol=1)
        moves = np.array([row[0] for row in trans], float)
        np.testing.assert_allclose(moves[: record.PHASE_FRAMES], moves[-record.PHASE_FRAMES:])  # whole cycles
        _, strips = _column(chunks, entity.rsplit("/", 1)[0] + "/connectors", "LineStrips3D:strips")
        ends = np.array(strips[: record.PHASE_FRAMES], float)
        assert np.ptp(ends, axis=0).max() > 0.01, m  # it moves: some connector end by more than 10 mm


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


def test_spectrum_in_db_marks_the_idle_frequency(model, recorded, chunks):
    """The spectrum is stored in dB (rms, the seat level's definition) with its unit; the idle line holds the level."""
    run, _ = recorded
    mark_f = _static(chunks, "/spectrum/idle_frequency", "frequency_hz")
    mark_db = _static(chunks, "/spectrum/idle_frequency", "level_db")
    assert mark_f == [pytest.approx(model.excitation.frequency)]
    # 20 log10(|A|/√2 / a_ref), written out here rather than through spectrum.level_db
    want = 20 * math.log10(abs(run.amplitude) / math.sqrt(2) / model.seat.level_reference)
    assert mark_db == [pytest.approx(want, abs=1e-9)] and mark_db[0] == pytest.approx(run.level_db, abs=1e-9)
    unit = _static(chunks, "/spectrum/seat_accel_z", "unit")
    assert unit[0].startswith("dB re 1 µm/s²")
    freq = np.array(_static(chunks, "/spectrum/seat_accel_z", "frequency_hz"))
    db = np.array(_static(chunks, "/spectrum/seat_accel_z", "level_db"))
    assert freq[-1] <= record.SPECTRUM_MAX_HZ < freq[-1] + 2 * freq[1] and freq[0] == 0
    assert db[np.argmin(np.abs(freq - mark_f[0]))] == pytest.approx(mark_db[0]) == db.max()
    # the drawing: the strip's heights are the levels above the plot's floor, x in Hz; the idle line is at 27.7 Hz
    (strip,) = _static(chunks, "/spectrum/seat_accel_z", "LineStrips2D:strips")
    xy = np.array(strip, float)
    assert np.allclose(xy[:, 0], freq)
    floor = 10 * math.ceil(db.max() / 10) - record.SPECTRUM_RANGE_DB
    height = -xy[:, 1]
    above = db > floor
    assert above.sum() >= 2 and np.allclose(height[above], record._SPECTRUM_SCALE * (db[above] - floor), rtol=1e-5)
    assert np.allclose(height[~above], 0.0)
    (line,) = _static(chunks, "/spectrum/idle_frequency", "LineStrips2D:strips")
    assert all(p[0] == pytest.approx(model.excitation.frequency) for p in line)
    labels = _static(chunks, "/spectrum/axes/labels", "Points2D:labels")
    assert "0" in labels and "100 Hz" in labels  # the unit on the axis's last tick
    assert _static(chunks, "/spectrum/axes/unit", "Points2D:labels") == ["dB"]
    assert f"idle {model.excitation.frequency:g} Hz" in _static(chunks, "/spectrum/idle_frequency",
                                                                 "Points2D:labels")[0]


def test_connectors_are_drawn_as_the_simulated_tendons(model, recorded, chunks):
    """Every connector is drawn between its tendon's two sites: at rest p -/+ L/2 e (written out here from the model
    file's point, direction and connector_length), so its drawn length is the tendon's; in every frame each end is
    its site carried by its own body (through the recorded transform), and each end is marked."""
    run, _ = recorded
    _, strips = _column(chunks, "/vehicle/connectors", "LineStrips3D:strips")
    half = model.solver.connector_length / 2
    rest = np.array([[p - half * e / np.linalg.norm(e), p + half * e / np.linalg.norm(e)]
                     for c in model.connectors for p, e in zip(c.points, c.directions)])
    owners = [(c.body_a, c.body_b) for c in model.connectors for _ in range(c.count)]
    poses = {b: (_column(chunks, f"/vehicle/{b}", "Transform3D:translation")[1],
                 _column(chunks, f"/vehicle/{b}", "Transform3D:quaternion")[1]) for b in BODY_NAMES}
    mounts = [k for k, c in enumerate(c for c in model.connectors for _ in range(c.count)) if c.kind == "mount"]
    anchors, pairs = record.connector_anchors(model)
    np.testing.assert_allclose(anchors, rest, atol=1e-9)
    assert list(pairs) == owners
    assert np.allclose(np.linalg.norm(anchors[mounts, 1] - anchors[mounts, 0], axis=1), 2 * half)  # not 1.5-24 mm
    for body in dict.fromkeys(b for pair in owners for b in pair):  # each end marked, riding on its own body
        entity = f"/vehicle/{body}/connector_ends" if body in model.bodies else "/vehicle/connector_ends"
        want = [rest[i, e] for i, pair in enumerate(owners) for e in (0, 1) if pair[e] == body]
        np.testing.assert_allclose(np.array(_static(chunks, entity, "Points3D:positions"), float), want, atol=1e-6)
    for j in range(0, len(strips), max(1, len(strips) // 30)):
        ends = np.array(strips[j], float)
        for i, pair in enumerate(owners):
            for e, body in enumerate(pair):
                if body not in model.bodies:
                    assert np.allclose(ends[i, e], rest[i, e], atol=1e-9)  # a ground site does not move
                    continue
                t = np.array(poses[body][0][j][0], float)
                q = np.array(poses[body][1][j][0], float)
                carried = t + _rotate(q, rest[i, e])  # the rest site carried by the body's drawn pose
                # The ends are magnified linearly about rest, the box turns through the magnified angle: the two
                # differ at second order, by up to (distance to the mass centre) * angle^2 / 2.
                angle = 2 * np.arccos(min(1.0, abs(q[3])))
                slack = 1e-4 + np.linalg.norm(rest[i, e] - model.bodies[body].com) * angle**2
                assert np.linalg.norm(carried - ends[i, e]) <= slack, (j, i, body)


def _box(chunks, entity):
    centre = np.array(_static(chunks, entity, "Boxes3D:centers")[0], float)
    half = np.array(_static(chunks, entity, "Boxes3D:half_sizes")[0], float)
    return centre - half, centre + half


def test_jointed_segments_meet_at_their_joints(model, recorded, chunks):
    """Each joint's point lies on a face of its parent's box and on the facing face of its child's box, the two faces
    in one plane (within 1 mm: no gap, no overlap), at rest and, through the recorded transforms, in every frame;
    the joint is drawn at its point with a line along each hinge axis."""
    assert model.joints
    for j in model.joints:
        (plo, phi), (clo, chi) = _box(chunks, f"/vehicle/{j.parent}"), _box(chunks, f"/vehicle/{j.child}")
        p = np.asarray(j.point, float)
        for lo, hi in ((plo, phi), (clo, chi)):
            assert np.all(p >= lo - 1e-3) and np.all(p <= hi + 1e-3), j.key  # on or in each box
        # the axis along which they meet: the child's face towards the parent = the parent's face towards it
        gap = np.minimum(np.abs(chi - plo), np.abs(clo - phi))
        a = int(np.argmin(gap))
        assert gap[a] <= 1e-3 and min(abs(p[a] - plo[a]), abs(p[a] - phi[a])) <= 1e-3, j.key
        assert min(abs(p[a] - clo[a]), abs(p[a] - chi[a])) <= 1e-3, j.key
        overlap = min(phi[a], chi[a]) - max(plo[a], clo[a])
        assert overlap <= 1e-3, (j.key, overlap)
        hinge = f"/vehicle/{j.child}/hinge"
        assert np.allclose(_static(chunks, hinge, "Points3D:positions")[0], p)
        axes = np.array(_static(chunks, hinge, "LineStrips3D:strips"), float)
        assert len(axes) == len(j.hinges) and np.allclose(axes.mean(axis=1), p)
        # in motion: the joint's point carried by the parent and by the child stays one point (within 1 mm)
        pt, pq = (_column(chunks, f"/vehicle/{j.parent}", f"Transform3D:{c}")[1] for c in ("translation", "quaternion"))
        ct, cq = (_column(chunks, f"/vehicle/{j.child}", f"Transform3D:{c}")[1] for c in ("translation", "quaternion"))
        for k in range(0, len(pt), max(1, len(pt) // 40)):
            on_parent = np.array(pt[k][0], float) + _rotate(np.array(pq[k][0], float), p)
            on_child = np.array(ct[k][0], float) + _rotate(np.array(cq[k][0], float), p)
            assert np.linalg.norm(on_parent - on_child) <= 1e-3, (j.key, k)


def test_the_seat_sits_on_its_body(model, chunks):
    """The seat's body box holds the seat point (the cabin no longer floats above its own seat)."""
    lo, hi = _box(chunks, f"/vehicle/{model.seat.body}")
    assert np.all(model.seat.point >= lo - 1e-9) and np.all(model.seat.point <= hi + 1e-9)


def test_every_series_keeps_its_envelope(chunks):
    """Each plotted series is drawn with Rerun's MinMax aggregation (enum 5): a pixel shows its samples' minimum and
    maximum, so a ±0.03 m/s² oscillation does not read ±0.0001 when zoomed out (the default averages the two)."""
    series = {e for e, c in chunks.items() for b in c["static"] if "SeriesLines:names" in b.schema.names}
    assert {"/signals/seat_accel_z", "/signals/gas_torque", "/forces"} <= series
    for e in series:
        policy = _static(chunks, e, "SeriesLines:aggregation_policy")
        assert policy and set(policy) == {5}, e


def test_mode_table_rows(model, chunks):
    """One row per mode in frequency order, the paper's Table 3 value beside it; the complex shares sum to 100 %."""
    from suv_mj.paper import tables as paper

    sys_ = linear.linearize(model)
    md = linear.modes(sys_)
    ids = _static(chunks, "/modes", "id")
    freq = _static(chunks, "/modes", "frequency_hz")
    assert sorted(ids) == sorted(PAPER_MODE_IDS) and np.allclose(freq, np.sort(md.frequency_hz))
    for i, p in zip(ids, _static(chunks, "/modes", "paper_hz")):
        want = paper.TABLE3.get(i, (None, None))[0]
        assert (math.isnan(p) and want is None) or p == pytest.approx(want)
    share = np.array(_static(chunks, "/modes", "share_percent"))
    phase = np.radians(_static(chunks, "/modes", "share_phase_deg"))
    assert abs(np.sum(share * np.exp(1j * phase)) - 100) < 1e-6 and share.sum() > 100
    text = _static(chunks, "/modes", "TextDocument:text")[0]
    assert _static(chunks, "/modes", "TextDocument:media_type")[0] == "text/plain"
    lines = text.splitlines()
    for i, f in zip(ids, freq):
        assert any(line.startswith(i + " ") and f"{f:.2f}" in line for line in lines)
    assert "cancel" in text and max(len(line) for line in lines) <= 60


def _tabs(cols):
    """{container entity: (display name, [children], active child)} of every Tabs container (kind 1)."""
    out = {}
    for (e, n), v in cols.items():
        if n == "ContainerBlueprint:container_kind" and v[0][0] == 1:
            name = cols.get((e, "ContainerBlueprint:display_name"), [[None]])[0][0]
            out[e] = (name, cols[(e, "ContainerBlueprint:contents")][0],
                      cols[(e, "ContainerBlueprint:active_tab")][0][0])
    return out


def test_layout_plays_every_tab_on_one_timeline(model, recorded):
    """The recording opens playing sim_time, looped, at 0.05x (an idle cycle in 0.7 s, a mode cycle in 2 s); the
    scenes are tabs of at most 7 entries (the run, the ODS, the modes grouped by their id's first part), so that a
    mode moves as soon as its tab is picked and the plots beside it keep their data."""
    cols = blueprint_columns(recorded[1])
    panel = {n.split(":")[1]: v[0][0] for (e, n), v in cols.items() if e == "/time_panel"}
    assert panel["timeline"] == record.TIMELINE and panel["play_state"] == 2 and panel["loop_mode"] == 3
    assert 1 / (model.excitation.frequency * panel["playback_speed"]) == pytest.approx(0.72, abs=0.01)
    assert record.MODE_CYCLE_S * record.PLAYBACK_SPEED == pytest.approx(0.1)
    for panel in ("/blueprint_panel", "/selection_panel", "/time_panel"):
        key = "PanelBlueprint:state" if panel != "/time_panel" else "TimePanelBlueprint:state"
        assert cols[(panel, key)][0][0] == 2  # collapsed
    tabs = _tabs(cols)
    assert all(len(children) <= 7 for _, children, _ in tabs.values())
    views = {e: cols[(e, "ViewBlueprint:space_origin")][0][0] for (e, n) in cols if n == "ViewBlueprint:space_origin"}
    tabbed = {"/" + c for _, children, _ in tabs.values() for c in children if c.startswith("view/")}
    assert {views[v] for v in tabbed} == {"/vehicle", "/ods"} | {f"/modes/{m}" for m in PAPER_MODE_IDS}
    groups = {name for name, _, _ in tabs.values()}
    assert {"floor (7)", "powertrain (3)", "radiator (2)", "intercooler (1)", "Modes (13)", "3D"} <= groups
    # it opens on the idle run: the 3D tabs' active tab is the view of /vehicle
    (top,) = [active for name, _, active in tabs.values() if name == "3D"]
    assert cols[("/" + top, "ViewBlueprint:display_name")][0][0].startswith("Idle run")
    assert views["/" + top] == "/vehicle"
    # the camera stands ahead of the vehicle (+x forward), to its left and above, looking at its centre from
    # CAMERA_DISTANCE vehicle lengths, every body's box within 35° of the line of sight (the screenshots: all in
    # view; issue 33: the framing of the front end cut off the rear floor)
    from suv_mj.analyses.shape_views import vehicle_box
    from suv_mj.model.boxes import body_boxes

    eyes = [np.array(v[0][0]) for (e, n), v in cols.items() if n == "EyeControls3D:position"]
    targets = [np.array(v[0][0]) for (e, n), v in cols.items() if n == "EyeControls3D:look_target"]
    box = vehicle_box(model)
    corners = np.array([[(b.lower, b.upper)[(i >> a) & 1][a] for a in range(3)]
                        for b in body_boxes(model).values() for i in range(8)])
    assert eyes and len(eyes) == len(targets)
    for eye, target in zip(eyes, targets):
        np.testing.assert_allclose(target, box.centre, atol=1e-5)
        assert eye[0] > box.centre[0] + 1 and eye[1] > box.upper[1] and eye[2] > box.upper[2] + 1
        assert np.linalg.norm(eye - target) == pytest.approx(record.CAMERA_DISTANCE * box.size.max(), rel=1e-5)
        sight = (target - eye) / np.linalg.norm(target - eye)
        rays = (corners - eye) / np.linalg.norm(corners - eye, axis=1)[:, None]
        assert np.degrees(np.arccos(np.clip(rays @ sight, -1, 1))).max() < 35


def test_modes_are_grouped_by_the_first_part_of_their_id():
    views = [("/modes/floor.bounce", "floor.bounce 1.1 Hz"), ("/modes/floor.bending", "floor.bending 25.3 Hz"),
             ("/modes/radiator.roll", "radiator.roll 30.3 Hz")]
    assert record.mode_groups(views) == {"floor": [("/modes/floor.bounce", "bounce 1.1 Hz"),
                                                   ("/modes/floor.bending", "bending 25.3 Hz")],
                                         "radiator": [("/modes/radiator.roll", "roll 30.3 Hz")]}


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
