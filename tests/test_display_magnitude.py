"""One rule for every drawn motion, on every shipped vehicle: the idle and run-up recordings, rendered and read back
with Rerun's own reader, draw their largest measurement-point motion ``DISPLAY_SHARE`` of the vehicle's length (no
body moving farther than its own size), and the recording, the ODS figure and their notes print one magnification.

The runs are short (a few FFT windows of 4 periods, a 30 rpm run-up in 1 s): the rule is about what is drawn, not
about convergence.
"""

from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from helpers import blueprint_columns
from suv_mj.analyses import runup
from suv_mj.analyses.context import AnalysisContext
from suv_mj.analyses.ods import operating_deflection
from suv_mj.analyses.shape_views import DISPLAY_SHARE, magnification_text, vehicle_box
from suv_mj.dynamics import simulate
from suv_mj.model import load
from suv_mj.recording import record, runup_record
from suv_mj.util.figures import pyplot

ROOT = Path(__file__).resolve().parents[1]
ALL = sorted(p for p in [*ROOT.glob("models/*.toml"), *ROOT.glob("models/examples/*.toml")]
             if "[meta]" in p.read_text(encoding="utf-8"))
#: The vehicles driven by one harmonic (the paper's drive): idle and run-up recordings; the engine models record
#: their three-axis idle (recording/axes.py) by the same rule.
SHIPPED = [p for p in ALL if not load(p).excitation.has_orders]
ENGINES = [p for p in ALL if load(p).excitation.has_orders]


@pytest.fixture(scope="module", params=SHIPPED, ids=lambda p: p.stem)
def recorded(request, tmp_path_factory):
    """(model, idle .rrd, run-up .rrd) of a shipped vehicle, recorded with the default magnifications."""
    model = load(request.param)
    ctx = AnalysisContext(model)
    tmp = tmp_path_factory.mktemp(request.param.stem)
    run = simulate.idle(model, context=ctx, window_periods=4, min_windows=2)
    idle = record.record_run(model, run, tmp / "idle.rrd", context=ctx)
    rpm = model.excitation.rpm
    up = runup_record.record_run_up(model, runup.run_up(model, (rpm - 15, rpm + 15), 1.0, context=ctx),
                                    tmp / "runup.rrd")
    return model, ctx, idle, up


def _chunks(path):
    out = {}
    for ch in RrdReader(path).store().stream().to_chunks():
        out.setdefault(ch.entity_path, []).append((ch.is_static, ch.to_record_batch()))
    return out


def _transforms(chunks, entity, timeline):
    """(n, 3) translations and (n, 4) quaternions (xyzw) of ``entity``'s Transform3D, in time order."""
    batches = [b for static, b in chunks[entity] if not static and "Transform3D:translation" in b.schema.names]
    t = np.concatenate([b.column(timeline).cast(pa.int64()).to_numpy() for b in batches])
    tr = np.concatenate([np.array(b.column("Transform3D:translation").to_pylist(), float).reshape(-1, 3)
                         for b in batches])
    qu = np.concatenate([np.array(b.column("Transform3D:quaternion").to_pylist(), float).reshape(-1, 4)
                         for b in batches])
    order = np.argsort(t, kind="stable")
    return tr[order], qu[order]


def _rotate(q, v):
    """Rotate the points ``v`` (p, 3) by each unit quaternion of ``q`` (n, 4, xyzw): (n, p, 3)."""
    u, w = q[:, None, :3], q[:, None, 3:]
    v = v[None]
    return v + 2 * w * np.cross(u, v) + 2 * np.cross(u, np.cross(u, v))


def _drawn_motion(model, chunks, root, timeline):
    """{body: the largest distance one of its measurement points is drawn from rest} over the scene at ``root``."""
    out = {}
    for name, body in model.bodies.items():
        tr, qu = _transforms(chunks, f"/{root}/{name}", timeline)
        p = np.asarray(body.measurement_points, float).reshape(-1, 3)
        drawn = _rotate(qu, p) + tr[:, None, :]  # x' = R x + t moves what is drawn at rest
        out[name] = float(np.max(np.linalg.norm(drawn - p[None], axis=-1)))
    return out


def _text(chunks, entity):
    return next(b.column("TextDocument:text").to_pylist()[-1][0] for static, b in chunks[entity]
                if static and "TextDocument:text" in b.schema.names)


def _view_names(path):
    return [v[0][0] for (e, n), v in blueprint_columns(path).items() if n == "ViewBlueprint:display_name"]


def _documented(model):
    return DISPLAY_SHARE * float(np.max(vehicle_box(model).size))


@pytest.mark.parametrize("root", ["vehicle", "ods"])
def test_the_idle_recording_draws_its_largest_motion_the_documented_share(recorded, root):
    model, _, idle, _ = recorded
    motion = _drawn_motion(model, _chunks(idle), root, record.TIMELINE)
    assert max(motion.values()) == pytest.approx(_documented(model), rel=0.03), motion
    for name, d in motion.items():  # visible, and no body swings farther than its own size
        assert d <= float(np.max(model.bodies[name].size)), (name, d)


def test_the_run_up_recording_draws_its_largest_motion_the_documented_share(recorded):
    model, _, _, up = recorded
    motion = _drawn_motion(model, _chunks(up), "vehicle", runup_record.RPM_TIMELINE)
    assert max(motion.values()) == pytest.approx(_documented(model), rel=0.03), motion
    assert all(d <= float(np.max(model.bodies[n].size)) for n, d in motion.items()), motion


def test_the_recording_the_png_and_the_text_print_one_magnification(recorded):
    model, ctx, idle, up = recorded
    chunks = _chunks(idle)
    (props,) = [b.to_pylist()[0] for static, b in chunks["/__properties/suv_mj"] if static]
    deflection = operating_deflection(model, context=ctx)
    ods = magnification_text(deflection.magnification())
    info, names = _text(chunks, "/info"), _view_names(idle)
    (ods_tab,) = [n for n in names if n.startswith("ODS ")]
    (run_tab,) = [n for n in names if n.startswith("Idle run")]
    assert ods_tab.endswith(f"({ods})") and deflection.display_note() in info
    fig = deflection.shape_plot()
    assert deflection.display_note() in fig._suptitle.get_text()
    pyplot().close(fig)
    run_mag = run_tab.split("motion ")[1].rstrip(")")
    assert f"3D motion magnified {run_mag}**" in info
    assert magnification_text(props["ods_magnification"][0]) == ods  # the stored values are the printed ones
    assert magnification_text(props["magnification"][0]) == run_mag
    assert props["display_amplitude_m"][0] == pytest.approx(_documented(model), abs=5e-4)
    up_chunks = _chunks(up)
    (tab,) = [n for n in _view_names(up) if n.startswith("Run-up")]
    mag = tab.split("motion ")[1].rstrip(")")
    assert f"3D motion magnified {mag}, stroboscopic**" in _text(up_chunks, "/info")


def test_one_amplitude_and_one_magnification_for_the_ods_of_the_paper_vehicle(model):
    """The figure drew the instant of largest motion at one scale (19.8 µm, ×7577) and the recording the cycle's
    peak at another (19.9 µm, ×7533): both now draw the cycle's peak, the ODS table's peak displacement."""
    deflection = operating_deflection(model)
    peak = max(b.peak_amplitude_m for b in deflection.bodies.values())
    assert deflection.peak_motion_m() == peak
    assert deflection.magnification() == pytest.approx(deflection.geometry.amplitude / peak, rel=1e-12)
    q = deflection.shape()  # the instant drawn moves no point farther than the cycle's peak
    assert np.max(np.linalg.norm(deflection.geometry.displacements(q), axis=1)) <= peak * (1 + 1e-12)


@pytest.mark.parametrize("path", ENGINES, ids=lambda p: p.stem)
def test_an_engine_models_three_axis_recording_draws_its_largest_motion_the_documented_share(path, tmp_path):
    from suv_mj.analyses.idle_axes import idle_axes
    from suv_mj.analyses.shape_views import display_amplitude
    from suv_mj.recording import axes

    model = load(path)
    result = idle_axes(model, max_duration=1.0, window_cycles=2)
    rec = axes.record_axes(result, tmp_path / "axes.rrd")
    motion = _drawn_motion(model, _chunks(rec), "vehicle", record.TIMELINE)
    assert max(motion.values()) == pytest.approx(display_amplitude(model), rel=0.03), motion
    assert all(d <= float(np.max(model.bodies[n].size)) for n, d in motion.items()), motion
    (tab,) = [n for n in _view_names(rec) if n.startswith("Vehicle")]
    mag = tab.split("motion ")[1].rstrip(")")
    assert f"3D motion magnified {mag} " in _text(_chunks(rec), "/info")

