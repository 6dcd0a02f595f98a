"""Rerun recordings (.rrd) of a run: the bodies moving (motion magnified), the gas torque, the seat signal."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import mjcf
from .model import BODY_NAMES, Model
from .simulate import HarmonicRun

__all__ = ["TIMELINE", "body_poses", "record_run"]

TIMELINE = "sim_time"


def body_poses(model: Model, qpos: np.ndarray, magnification: float):
    """Magnified global poses of the six bodies for each row of ``qpos``.

    Returns ``{body: (translation (n,3) m, rotation-vector (n,3) rad)}``: displacement and rotation
    relative to rest multiplied by ``magnification``, so that µm motions are visible.
    """
    import mujoco

    mjm = mjcf.compile_model(model)
    data = mujoco.MjData(mjm)
    ids = {b: mjm.body(b).id for b in BODY_NAMES}
    out = {b: (np.empty((len(qpos), 3)), np.empty((len(qpos), 3))) for b in BODY_NAMES}
    rotvec = np.empty(3)
    for k, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(mjm, data)
        for b, i in ids.items():
            com = model.bodies[b].com
            out[b][0][k] = com + magnification * (data.xpos[i] - com)
            mujoco.mju_quat2Vel(rotvec, data.xquat[i], 1.0)
            out[b][1][k] = magnification * rotvec
    return out


def _quaternions_xyzw(rotvec: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(rotvec, axis=1)
    axis = np.divide(rotvec, angle[:, None], out=np.zeros_like(rotvec), where=angle[:, None] > 0)
    return np.column_stack([axis * np.sin(angle / 2)[:, None], np.cos(angle / 2)])


def record_run(model: Model, run: HarmonicRun, path: str | Path, *, magnification: float = 2000.0,
               frame_stride: int = 4) -> Path:
    """Write ``run`` as a Rerun recording at ``path`` (atomically).

    Parameters
    ----------
    magnification : float
        Factor applied to displacements and rotations in the 3D scene (stated in the recording).
    frame_stride : int
        Log every n-th step of the body poses (the signals are logged at every step).
    """
    import rerun as rr

    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    rec = rr.RecordingStream("suv_mj", recording_id=f"{model.digest[:16]}")
    rec.save(tmp)
    rec.log("info", rr.TextDocument(
        f"suv-mj idle run at {run.frequency_hz:g} Hz; 3D motion magnified x{magnification:g}; "
        f"seat level {run.level_db:.2f} dB re {model.seat.level_reference:g} m/s^2 ({run.message})."), static=True)
    t = run.time
    times = [rr.TimeColumn(TIMELINE, duration=t)]
    rec.send_columns("signals/gas_torque", indexes=times, columns=rr.Scalars.columns(scalars=run.drive))
    rec.send_columns("signals/seat_accel_z", indexes=times, columns=rr.Scalars.columns(scalars=run.seat_accel[:, 2]))
    frames = slice(None, None, frame_stride)
    poses = body_poses(model, run.qpos[frames], magnification)
    ftimes = [rr.TimeColumn(TIMELINE, duration=t[frames])]
    for name in BODY_NAMES:
        body = model.bodies[name]
        rec.log(f"vehicle/{name}", rr.Boxes3D(half_sizes=[body.size / 2], labels=[name]), static=True)
        trans, rot = poses[name]
        rec.send_columns(f"vehicle/{name}", indexes=ftimes,
                         columns=rr.Transform3D.columns(translation=trans, quaternion=_quaternions_xyzw(rot)))
    rec.flush()
    rec.disconnect()
    tmp.replace(path)
    return path
