"""A Rerun recording of an engine run-up: the ``rpm`` timeline, the tracked order level against rpm, the 3D motion.

Kept apart from :mod:`suv_mj.recording.record` (the idle run's recording) and drawn with its scene
(:func:`~suv_mj.recording.record.scene_kinematics`, the same bodies, joints, connectors and colours). Every entity
is on two timelines: ``sim_time`` (s) and ``rpm`` (the engine speed rounded to 1 rpm), and the layout opens on
``rpm``, so the plots run against engine speed. The 3D motion is a stroboscope (:func:`strobe_steps`): one frame
per rpm, each taken at the step where the order's phase has advanced one :data:`STROBE_FRAMES`-th of a cycle
more than at the frame before, so that the vehicle shows its operating shape at that speed moving through one
cycle every :data:`STROBE_FRAMES` rpm instead of the aliased 2-4 frames per cycle of a fixed frame rate.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analyses.context import context_of
from ..analyses.runup import RunUp, chirp_phase
from ..model import Model
from ..util.numbers import fixed, shortest, significant
from .record import (AGGREGATION, DRAWING, camera, log_scene, recording_file, rest_coordinates, scene_kinematics,
                     signal_axis)

__all__ = ["RPM_TIMELINE", "RUNUP_CAMERA_DISTANCE", "STROBE_FPS", "STROBE_FRAMES", "record_run_up", "strobe_steps"]

RPM_TIMELINE = "rpm"
#: Frames per apparent cycle of the stroboscopic 3D motion (one frame per rpm).
STROBE_FRAMES = 24
#: Frames (rpm) a second the layout plays the ``rpm`` timeline at: one apparent cycle in 2 s.
STROBE_FPS = 12.0
#: The 3D eye's distance in vehicle lengths: the run-up's 3D view is about square, narrower than the idle layout's.
RUNUP_CAMERA_DISTANCE = 1.5


def _times(rr, t: np.ndarray, rpm: np.ndarray) -> list:
    return [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn(RPM_TIMELINE, sequence=np.round(rpm).astype(np.int64))]


def strobe_steps(model: Model, run: RunUp, frames_per_cycle: int = STROBE_FRAMES) -> tuple[np.ndarray, np.ndarray]:
    """The trace steps the stroboscopic 3D motion shows, and the whole rpm each stands for.

    For each whole rpm r the engine passes (the k-th from the start), the step nearest the instant, within half
    an order cycle of passing r, at which the order's phase φ (the drive's, :func:`suv_mj.analyses.runup.chirp_phase`)
    equals 2πk / ``frames_per_cycle`` modulo 2π. Returns (steps, rpm) as integer arrays.
    """
    t, rpm = run.trace_time, run.trace_rpm
    phase = chirp_phase(t, run.rpm_range, run.duration, model.excitation.order)
    lo, hi = sorted((float(rpm[0]), float(rpm[-1])))
    speeds = np.arange(math.ceil(lo), math.floor(hi) + 1)
    if rpm[-1] < rpm[0]:  # a run-down: the speeds in the order the engine passes them
        speeds = speeds[::-1]
    inc = np.argsort(rpm, kind="stable")
    passing = np.interp(speeds, rpm[inc], t[inc])  # when the engine passes each whole rpm
    k = np.arange(len(speeds))
    wanted = 2 * np.pi * k / frames_per_cycle
    shift = np.mod(wanted - np.interp(passing, t, phase) + np.pi, 2 * np.pi) - np.pi
    omega = 2 * np.pi * model.excitation.order * speeds / 60.0
    at = np.clip(passing + shift / omega, t[0], t[-1])
    steps = np.clip(np.round((at - t[0]) / run.dt).astype(np.int64), 0, len(t) - 1)
    return steps, speeds.astype(np.int64)


def _band_marks(rec, rr, low_db: float, high_db: float, band: tuple[float, float], idle_rpm: float) -> None:
    """The idle-speed band (a bracket: its two edges over the plot's height, joined along the top) and the idle
    speed (a vertical line), on ``rpm``.

    Two values at one rpm draw a vertical line, since each pixel shows the minimum and the maximum of its
    samples (:data:`~suv_mj.recording.record.AGGREGATION`); the top of the bracket runs through every rpm between
    the edges, so that no line joins one edge's top to the other's foot.
    """
    a, b = (int(round(x)) for x in band)
    idle = int(round(idle_rpm))
    inside = np.arange(a + 1, b)
    bracket = (np.concatenate([[a, a], inside, [b, b]]),
               np.concatenate([[low_db, high_db], np.full(len(inside), high_db), [low_db, high_db]]))
    for entity, name, colour, (at, values) in (
            ("levels/idle_band", f"idle band {a}-{b} rpm", [120, 200, 120], bracket),
            ("levels/idle", f"idle {idle} rpm", [240, 200, 40], ([idle, idle], [low_db, high_db]))):
        rec.log(entity, rr.SeriesLines(names=[name], colors=[colour], widths=[2.0], aggregation_policy=AGGREGATION),
                static=True)
        rec.send_columns(entity, indexes=[rr.TimeColumn(RPM_TIMELINE, sequence=np.asarray(at, np.int64))],
                         columns=rr.Scalars.columns(scalars=np.asarray(values, float)))


def record_run_up(model: Model, run: RunUp, path: str | Path, *, magnification: float | None = None,
                  frames_per_cycle: int = STROBE_FRAMES) -> Path:
    """Write ``run`` as a Rerun recording at ``path`` (atomically).

    Parameters
    ----------
    model : Model
        The model that ran.
    run : RunUp
        The run-up (:func:`suv_mj.analyses.runup.run_up`).
    path : str or Path
        The ``.rrd`` file to write.
    magnification : float, optional
        Factor on displacements and rotations in the 3D scene (stated in the recording); default the one rule of the
        drawn motions (:mod:`suv_mj.analyses.shape_views`): the largest measurement-point motion over the frames shown
        drawn the vehicle's display amplitude.
    frames_per_cycle : int
        Frames (rpm) per apparent cycle of the stroboscopic 3D motion (:func:`strobe_steps`).
    """
    import rerun as rr
    import rerun.blueprint as rrb

    from ..analyses.shape_views import DISPLAY_SHARE, display_scale, magnification_text, shape_geometry

    path = Path(path)
    ctx = context_of(model)
    steps, speeds = strobe_steps(model, run, frames_per_cycle)
    geometry = shape_geometry(model)
    shown = run.trace_qpos[steps] - rest_coordinates(model, ctx.mj_model)
    motion = np.linalg.norm(geometry.displacements(shown), axis=-1).max(axis=-1)  # the largest point's, per frame
    peak, at_rpm = float(motion.max()), int(speeds[int(np.argmax(motion))])
    magnification = display_scale(geometry, shown) if magnification is None else float(magnification)
    accel = run.trace_seat_accel[:, 2]
    levels = np.concatenate([run.seat_level_db, run.frequency_domain_db])
    low_db, high_db = 10 * math.floor(levels.min() / 10), 10 * math.ceil(levels.max() / 10)
    idle_rpm = model.excitation.rpm
    band = tuple(run.band_rpm)
    first = int(round(min(run.rpm_range)))
    # the rpm timeline is a sequence, whose values the viewer writes with a # in front: said where it shows
    speed = f"engine speed in rpm (#{first} = {first} rpm)"
    bp = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/vehicle", name=f"Run-up, stroboscopic: one frame per rpm "
                                                      f"(motion {magnification_text(magnification)})",
                              eye_controls=camera(model, RUNUP_CAMERA_DISTANCE)),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/levels", name=f"Seat order level (dB re 1 µm/s²) against {speed}",
                                   axis_y=rrb.ScalarAxis(range=[low_db, high_db]),
                                   plot_legend=rrb.PlotLegend("RightTop")),
                rrb.TimeSeriesView(origin="/signals", name=f"Seat vertical acceleration (m/s²) against {speed}",
                                   axis_y=rrb.ScalarAxis(range=signal_axis(accel)),
                                   plot_legend=rrb.PlotLegend("RightTop")),
                rrb.TextDocumentView(origin="/info", name="About this recording"),
                row_shares=[3, 2, 2]),
            column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=RPM_TIMELINE, fps=STROBE_FPS, loop_mode="all",
                      play_state="playing"))
    with recording_file(path, "suv_mj_runup") as (rec, tmp):
        rec.save(tmp, default_blueprint=bp)
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("info", rr.TextDocument(
            f"# suv-mj run-up {shortest(run.rpm_range[0])} → {shortest(run.rpm_range[1])} rpm in "
            f"{shortest(run.duration)} s ({significant(run.rate_rpm_s, 3)} rpm/s)\n\n"
            f"- Timelines: `rpm` (engine speed, rounded to 1 rpm; the plots' x axis, in rpm, each value written "
            f"with a # as the viewer writes a sequence: #{first} is {first} rpm) and `sim_time`.\n"
            f"- `levels/tracked`: the seat's order level tracked by the TVDFT ({run.cycles}-cycle Hann window "
            f"following the phase); `levels/frequency_domain`: the exact steady-state level at the same speed. "
            f"Largest difference {fixed(run.max_error_db)} dB. Idle band {shortest(band[0])}-{shortest(band[1])} rpm "
            f"in green, idle {shortest(round(idle_rpm))} rpm in yellow.\n"
            f"- **3D motion magnified {magnification_text(magnification)}, stroboscopic**: the largest point "
            f"motion of the frames shown, {significant(peak * 1e6, 3)} µm at {at_rpm} rpm, drawn "
            f"{fixed(peak * magnification * 1e3, 0)} mm ({shortest(100 * DISPLAY_SHARE)} % of the vehicle's length, "
            f"the rule of every drawn motion). One frame per rpm, each the "
            f"simulated motion at the step where the order's phase has advanced 1/{frames_per_cycle} cycle more "
            f"than at the frame before (within half an order cycle of passing that rpm): the vehicle shows its "
            f"operating shape at each speed, moving through one cycle every {frames_per_cycle} rpm "
            f"({shortest(frames_per_cycle / STROBE_FPS)} s at {shortest(STROBE_FPS)} rpm a second), not the true "
            f"speed of the motion.\n"
            f"- {DRAWING}\n"
            f"- Plots: each pixel shows the minimum and the maximum of its samples ({AGGREGATION}).\n"
            f"- Model digest {model.digest[:16]}.", media_type="text/markdown"), static=True)
        for name, colour in (("tracked", [220, 40, 40]), ("frequency_domain", [40, 90, 200])):
            rec.log(f"levels/{name}", rr.SeriesLines(names=[name.replace("_", " ")], colors=[colour],
                                                     aggregation_policy=AGGREGATION), static=True)
        idx = _times(rr, run.time, run.rpm)
        rec.send_columns("levels/tracked", indexes=idx, columns=rr.Scalars.columns(scalars=run.seat_level_db))
        rec.send_columns("levels/frequency_domain", indexes=idx,
                         columns=rr.Scalars.columns(scalars=run.frequency_domain_db))
        _band_marks(rec, rr, low_db, high_db, band, idle_rpm)
        full = _times(rr, run.trace_time, run.trace_rpm)
        rec.log("signals/seat_accel_z", rr.SeriesLines(names=["seat z (m/s²)"], colors=[[220, 40, 40]],
                                                       aggregation_policy=AGGREGATION), static=True)
        rec.send_columns("signals/seat_accel_z", indexes=full, columns=rr.Scalars.columns(scalars=accel))
        # The viewer labels its gridlines in powers of ten only, too dense to label here: the envelope's peak is
        # drawn and named instead, so that the plot says its own scale.
        k = int(np.argmax(np.abs(accel)))
        ends = np.round(run.trace_rpm[[0, -1]]).astype(np.int64)
        rec.log("signals/peak", rr.SeriesLines(
            names=[f"peak {significant(abs(accel[k]), 2)} m/s² ({int(round(run.trace_rpm[k]))} rpm)"],
            colors=[[150, 150, 150]], widths=[1.0], aggregation_policy=AGGREGATION), static=True)
        rec.send_columns("signals/peak", indexes=[rr.TimeColumn(RPM_TIMELINE, sequence=ends)],
                         columns=rr.Scalars.columns(scalars=np.full(2, abs(accel[k]))))
        scene = scene_kinematics(model, run.trace_qpos[steps], magnification, context=ctx)
        index = [rr.TimeColumn("sim_time", duration=run.trace_time[steps]),
                 rr.TimeColumn(RPM_TIMELINE, sequence=speeds)]
        log_scene(rec, "vehicle", model, scene, index, ctx.mj_model, labels=True,
                   extra=[rr.AnyValues(magnification=magnification, frames_per_cycle=frames_per_cycle)])
    return path
