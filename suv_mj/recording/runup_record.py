"""A Rerun recording of an engine run-up: the ``rpm`` timeline, the tracked order level against rpm, the 3D motion.

Kept apart from :mod:`suv_mj.recording.record` (the idle run's recording) and built from its public kinematics
(:func:`~suv_mj.recording.record.scene_kinematics`, :func:`~suv_mj.recording.record.rigid_transforms`). Every entity is on two
timelines: ``sim_time`` (s) and ``rpm`` (the engine speed rounded to 1 rpm), so selecting ``rpm`` in the time
panel plots the tracked level and the frequency-domain curve against engine speed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model import Model
from ..analyses.runup import RunUp
from ..util.numbers import fixed, shortest, significant

__all__ = ["RPM_TIMELINE", "record_run_up"]

RPM_TIMELINE = "rpm"


def _times(rr, t: np.ndarray, rpm: np.ndarray) -> list:
    return [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn(RPM_TIMELINE, sequence=np.round(rpm).astype(np.int64))]


def record_run_up(model: Model, run: RunUp, path: str | Path, *, magnification: float = 2000.0,
                  frame_stride: int = 16) -> Path:
    """Write ``run`` as a Rerun recording at ``path`` (atomically).

    Parameters
    ----------
    model : Model
        The model that ran.
    run : RunUp
        The run-up (:func:`suv_mj.analyses.runup.run_up`).
    path : str or Path
        The ``.rrd`` file to write.
    magnification : float
        Factor on displacements and rotations in the 3D scene (stated in the recording).
    frame_stride : int
        Log every n-th step in the 3D scene (signals are logged at every step).
    """
    import rerun as rr
    import rerun.blueprint as rrb

    from .record import _camera, recording_file, rigid_transforms, scene_kinematics

    path = Path(path)
    bp = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/vehicle", name=f"Run-up (motion x{shortest(magnification)})",
                              eye_controls=_camera(model)),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/levels", name="Seat order level (dB re 1 µm/s²): tracked vs frequency domain"),
                rrb.TimeSeriesView(origin="/signals", name="Seat vertical acceleration (m/s²)"),
                rrb.TextDocumentView(origin="/info", name="About this recording"),
            ),
            column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=RPM_TIMELINE))  # the time panel stays open: the rpm timeline is the point
    with recording_file(path, "suv_mj_runup") as (rec, tmp):
        rec.save(tmp, default_blueprint=bp)
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("info", rr.TextDocument(
            f"# suv-mj run-up {shortest(run.rpm_range[0])} → {shortest(run.rpm_range[1])} rpm in "
            f"{shortest(run.duration)} s ({significant(run.rate_rpm_s, 3)} rpm/s)\n\n"
            f"- Timelines: `sim_time` and `rpm` (engine speed, rounded to 1 rpm): pick `rpm` to see the levels "
            f"against engine speed.\n"
            f"- `levels/tracked`: the seat's order level tracked by the TVDFT ({run.cycles}-cycle Hann window "
            f"following the phase); `levels/frequency_domain`: the exact steady-state level at the same speed. "
            f"Largest difference {fixed(run.max_error_db)} dB.\n"
            f"- **3D motion magnified x{shortest(magnification)}**, one frame every {frame_stride} steps of "
            f"{significant(run.dt * 1e3, 3)} ms.\n- Model digest {model.digest[:16]}.", media_type="text/markdown"), static=True)
        for name, colour in (("tracked", [220, 40, 40]), ("frequency_domain", [40, 90, 200])):
            rec.log(f"levels/{name}", rr.SeriesLines(names=[name.replace("_", " ")], colors=[colour]), static=True)
        idx = _times(rr, run.time, run.rpm)
        rec.send_columns("levels/tracked", indexes=idx, columns=rr.Scalars.columns(scalars=run.seat_level_db))
        rec.send_columns("levels/frequency_domain", indexes=idx,
                         columns=rr.Scalars.columns(scalars=run.frequency_domain_db))
        full = _times(rr, run.trace_time, run.trace_rpm)
        rec.log("signals/seat_accel_z", rr.SeriesLines(names=["seat z (m/s²)"], colors=[[220, 40, 40]]), static=True)
        rec.send_columns("signals/seat_accel_z", indexes=full,
                         columns=rr.Scalars.columns(scalars=run.trace_seat_accel[:, 2]))
        frames = slice(None, None, frame_stride)
        scene = scene_kinematics(model, run.trace_qpos[frames], magnification)
        sub = _times(rr, run.trace_time[frames], run.trace_rpm[frames])
        for name in model.bodies:
            body = model.bodies[name]
            rec.log(f"vehicle/{name}", rr.Boxes3D(centers=[body.com], half_sizes=[body.size / 2], labels=[name],
                                                  fill_mode="MajorWireframe"), static=True)
            t, q = rigid_transforms(body.com, *scene.poses[name])
            rec.send_columns(f"vehicle/{name}", indexes=sub,
                             columns=rr.Transform3D.columns(translation=t, quaternion=q))
        rec.log("vehicle/seat", rr.Points3D.from_fields(colors=[[230, 20, 20]], radii=[0.03], labels=["seat"]),
                static=True)
        rec.send_columns("vehicle/seat", indexes=sub, columns=rr.Points3D.columns(positions=scene.seat))
    return path
