"""Rerun recordings of the seat in three axes (issue 34): the idle of an engine model (every order) and a transient.

Kept apart from :mod:`suv_mj.recording.record` (the paper's idle run) and drawn with its scene
(:func:`~suv_mj.recording.record.scene_kinematics`: the same bodies, joints, connectors and colours): the vehicle
in 3D on ``sim_time`` (motion magnified, as stated), the seat's acceleration in x, y and z, the crank's speed and
the drive, and, for an idle, each axis's spectrum in dB against Hz with the engine orders marked (the paper's
Fig. 4 manner) and the table of order levels; for a transient, each axis's ISO 2631-1 running r.m.s. (1 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analyses.context import context_of
from ..dynamics import spectrum
from ..util.numbers import fixed, shortest, significant
from ..analyses.shape_views import magnification_text
from .record import AGGREGATION, RECORDING_NAME, TIMELINE, log_scene, recording_file, rest_coordinates, scene_kinematics

__all__ = ["AXIS_COLOURS", "record_axes", "run_magnification", "save_axes_recording", "save_transient_recording"]

#: Series colours of the x, y and z axes.
AXIS_COLOURS = ([40, 120, 220], [40, 170, 80], [220, 40, 40])
_FRAMES = 1500  # 3D frames at most in a recording (every n-th step)
_SCALE = 0.32  # spectrum plot units per dB (as the idle recording's)


def _blueprint(spectra: float, magnification: float, model):
    """The layout: the scene and a text over the signals and, with ``spectra`` (the spectra's top frequency, Hz;
    0: a transient), the three spectra; otherwise the running r.m.s. and the crank's speed."""
    import rerun.blueprint as rrb

    from .record import camera

    scene = rrb.Spatial3DView(origin="/vehicle", name=f"Vehicle (motion {magnification_text(magnification)})",
                              eye_controls=camera(model))
    left = rrb.Vertical(scene, rrb.TextDocumentView(origin="/orders" if spectra else "/info",
                                                    name="Orders, three axes" if spectra else "About",
                                                    format_options=rrb.archetypes.TextDocumentFormat(
                                                        monospace=True, word_wrap=False)), row_shares=[3, 2])
    signals = [rrb.TimeSeriesView(origin=f"/signals/seat_accel_{a}", name=f"Seat {a} acceleration (m/s²)",
                                  plot_legend=rrb.PlotLegend(visible=False)) for a in "xyz"]
    if spectra:
        bounds = rrb.VisualBounds2D(x_range=[-14.0, spectra + 6.0], y_range=[-_SCALE * 100.0 - 9.0, 7.0])
        extra = [rrb.Spatial2DView(origin=f"/spectrum/{a}", name=f"Seat {a} spectrum (dB, Hz), orders marked",
                                   visual_bounds=bounds) for a in "xyz"]
        right = rrb.Horizontal(rrb.Vertical(*signals), rrb.Vertical(*extra))
    else:
        extra = [rrb.TimeSeriesView(origin="/signals/running_rms", name="ISO 2631-1 running r.m.s., 1 s (m/s²)"),
                 rrb.TimeSeriesView(origin="/signals/crank_speed_rpm", name="Crank speed (rpm)",
                                    plot_legend=rrb.PlotLegend(visible=False))]
        right = rrb.Vertical(*signals, *extra)
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[2, 3]),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(state="collapsed", timeline=TIMELINE, playback_speed=0.05, loop_mode="all",
                                       play_state="playing"))


def _signals(rec, time: np.ndarray, accel: np.ndarray, extra: dict) -> None:
    import rerun as rr

    times = [rr.TimeColumn(TIMELINE, duration=time)]
    series = {f"signals/seat_accel_{a}": (accel[:, j], f"seat {a} (m/s²)", AXIS_COLOURS[j])
              for j, a in enumerate("xyz")}
    series.update(extra)
    for entity, (values, name, colour) in series.items():
        values = np.asarray(values, dtype=float)
        if values.ndim == 2:
            rec.log(entity, rr.SeriesLines(names=list(name), colors=list(colour),
                                           aggregation_policy=[AGGREGATION] * values.shape[1]), static=True)
            rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=values.ravel())
                             .partition([values.shape[1]] * len(time)))
        else:
            rec.log(entity, rr.SeriesLines(names=[name], colors=[colour], aggregation_policy=AGGREGATION),
                    static=True)
            rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=values))


def _stride(time: np.ndarray) -> int:
    return max(1, int(np.ceil(len(time) / _FRAMES)))


def run_magnification(model, qpos: np.ndarray, time: np.ndarray, mjm) -> float:
    """The magnification of a run's 3D scene by the one rule of the drawn motions
    (:mod:`suv_mj.analyses.shape_views`): its largest measurement-point motion over the frames it shows drawn the
    vehicle's display amplitude."""
    from ..analyses.shape_views import display_scale, shape_geometry

    return display_scale(shape_geometry(model), qpos[::_stride(time)] - rest_coordinates(model, mjm))


def _scene(rec, model, qpos: np.ndarray, time: np.ndarray, ctx, mjm, magnification: float) -> int:
    import rerun as rr

    stride = _stride(time)
    frames = slice(None, None, stride)
    log_scene(rec, "vehicle", model, scene_kinematics(model, qpos[frames], magnification, context=ctx),
              [rr.TimeColumn(TIMELINE, duration=time[frames])], mjm, labels=True,
              extra=[rr.AnyValues(magnification=magnification, frame_stride=stride)])
    return stride


def _spectrum(rec, axis: str, colour, frequency_hz, level_db, orders, order_hz, order_db) -> None:
    """One axis's spectrum as a 2D plot: x in Hz, y = −(level − floor)·scale (2D views point y down), the orders
    as labelled points; the levels are stored as values beside the drawing."""
    import rerun as rr

    top = 10 * np.ceil(max(np.max(level_db), np.max(order_db)) / 10)
    floor = top - 100.0
    y = lambda v: -_SCALE * (np.clip(np.asarray(v, float), floor, None) - floor)  # noqa: E731
    rec.log(f"spectrum/{axis}/line", rr.LineStrips2D([np.column_stack([frequency_hz, y(level_db)])], colors=[colour],
                                                     radii=[-1.5]),
            rr.AnyValues(frequency_hz=frequency_hz, level_db=level_db), static=True)
    rec.log(f"spectrum/{axis}/orders", rr.Points2D(np.column_stack([order_hz, y(order_db)]), colors=[[20, 20, 20]],
                                                  radii=[-3.0], labels=[shortest(o) if float(o).is_integer() else ""
                                                                        for o in orders], show_labels=True),
            rr.AnyValues(order=np.asarray(orders, float), frequency_hz=order_hz, level_db=order_db), static=True)
    h = _SCALE * 100.0
    hi = float(frequency_hz[-1])
    ticks = [[[0, -h], [0, 0], [hi, 0]]] + [[[x, 0], [x, -h]] for x in order_hz]
    rec.log(f"spectrum/{axis}/axes", rr.LineStrips2D(ticks, colors=[[150, 150, 150]] + [[60, 60, 60]] * len(order_hz),
                                                    radii=[-1.0] + [-0.4] * len(order_hz)),
            rr.Points2D([[-7.0, -h], [-7.0, 0.0], [hi, 4.0]], radii=[0.01], colors=[[150, 150, 150]],
                        labels=[f"{shortest(top)} dB", f"{shortest(floor)} dB", f"{shortest(round(hi))} Hz"],
                        show_labels=True), static=True)


def record_axes(result, path: str | Path) -> Path:
    """Write a three-axis idle (:class:`~suv_mj.analyses.idle_axes.AxesIdleResult`) as a Rerun recording at
    ``path`` (atomically): the scene, the three axes' signals, spectra with the orders marked, the order table."""
    import rerun as rr

    model, run = result.model, result.run
    ctx = context_of(model, result.context)
    mjm = ctx.mj_model
    path = Path(path)
    ref = model.seat.level_reference
    magnification = run_magnification(model, run.qpos, run.time, mjm)
    with recording_file(path, "suv_mj") as (rec, tmp):
        ls = result.spectrum
        band = ls.frequency_hz <= 1.08 * float(result.frequency_hz[-1])
        rec.save(tmp, default_blueprint=_blueprint(float(ls.frequency_hz[band][-1]), magnification, model))
        s = result.summary()
        rec.send_property("suv_mj", rr.AnyValues(magnification=magnification, seat_level_db=s["seat_level_db"],
                                                 vibration_total_value_m_s2=s["vibration_total_value_m_s2"],
                                                 model_digest=model.digest))
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("orders", rr.TextDocument(result.table(), media_type="text/plain"), static=True)
        _signals(rec, run.time, run.seat_accel, {"signals/drive": (run.drive, "drive", [90, 90, 90]),
                                                 "signals/crank_speed_rpm": (run.speed * 30 / np.pi, "crank rpm",
                                                                             [150, 100, 40])})
        stride = _scene(rec, model, run.qpos, run.time, ctx, mjm, magnification)
        td = result.levels_db("td")
        for j, a in enumerate("xyz"):
            _spectrum(rec, a, AXIS_COLOURS[j], ls.frequency_hz[band],
                      spectrum.level_db(np.maximum(ls.amplitude[band, j], 1e-300), ref), result.orders,
                      result.frequency_hz, td[:, j])
        rec.log("info", rr.TextDocument(
            f"# Seat in three axes: {model.name or model.source}\n\n- 3D motion magnified {magnification_text(magnification)} "
            "(its largest measurement-point motion drawn the vehicle's display amplitude), "
            f"one frame every {stride} steps of {significant(run.dt * 1e3, 3)} ms.\n- Orders "
            f"{shortest(result.orders[0])}-{shortest(result.orders[-1])}; spectra: Hann, "
            f"{ls.averages} averages of {fixed(ls.segment * ls.dt, 3)} s.", media_type="text/markdown"), static=True)
    return path


def save_axes_recording(result, folder: str | Path) -> Path:
    """``recording.rrd`` of a three-axis idle in ``folder``: the recorder ``AxesIdleResult.save`` takes."""
    return record_axes(result, Path(folder) / RECORDING_NAME)


def save_transient_recording(result, folder: str | Path) -> Path:
    """``recording.rrd`` of a transient (:class:`~suv_mj.analyses.transient.TransientResult`) in ``folder``: the
    scene, the seat's three axes, their ISO 2631-1 running r.m.s. and the crank's speed."""
    import rerun as rr

    model, run = result.model, result.run
    ctx = context_of(model, result.context)
    path = Path(folder) / RECORDING_NAME
    magnification = run_magnification(model, run.qpos, run.time, ctx.mj_model)
    with recording_file(path, "suv_mj") as (rec, tmp):
        rec.save(tmp, default_blueprint=_blueprint(0.0, magnification, model))
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("info", rr.TextDocument(result.table(), media_type="text/plain"), static=True)
        _signals(rec, run.time, run.seat_accel, {
            "signals/running_rms": (result.running_rms, [f"{a} ({w})" for a, w in zip("xyz", ("Wd", "Wd", "Wk"))],
                                    AXIS_COLOURS),
            "signals/crank_speed_rpm": (run.speed * 30 / np.pi, "crank rpm", [150, 100, 40])})
        _scene(rec, model, run.qpos, run.time, ctx, ctx.mj_model, magnification)
    return path
