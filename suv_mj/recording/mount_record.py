"""Each mount's force–deflection loop in a Rerun recording: what :func:`log_mount_loops` adds to an idle run's.

For a model that declares connector characteristics or ``[static]`` loads, every mount (kind ``mount``) and every
characterised group gets, under ``mounts/<group>/<i>``, its deflection (mm) and force (N) at every step on the
recording's timeline, and ``mounts/<group>/loop``: the loop over the run's last FFT window in the plane of deflection
(mm) and force (kN), with the static point (:mod:`suv_mj.dynamics.connector_loops`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["log_mount_loops"]


def log_mount_loops(rec, model, run, mj_model, timeline: str) -> None:
    """Log the mounts' loops of ``run`` (a :class:`~suv_mj.dynamics.simulate.HarmonicRun` on the compiled
    ``mj_model``) into the recording ``rec`` on ``timeline``; nothing for a model without characteristics or
    ``[static]`` loads."""
    if not model.characterised and model.static is None:
        return
    import rerun as rr

    from ..dynamics.connector_loops import connector_loops

    groups = [c.key for c in model.connectors if c.kind == "mount" or c.characteristic is not None]
    qpos = run.state_qpos if run.state_qpos is not None else run.qpos
    qvel = run.state_qvel if run.state_qvel is not None else run.qvel
    loops = connector_loops(model, mj_model, qpos, qvel, dt=run.dt, groups=groups)
    times = [rr.TimeColumn(timeline, duration=run.time)]
    window = min(len(run.time), model.solver.window_periods * model.solver.steps_per_period)
    for key in groups:
        x, F = loops.deflection[key], loops.force[key]
        for i in range(x.shape[1]):
            entity = f"mounts/{key}/{i}"
            rec.log(entity, rr.SeriesLines(names=["deflection (mm)", "force (kN)"]), static=True)
            rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(
                scalars=np.column_stack([1e3 * x[:, i], 1e-3 * F[:, i]]).ravel()).partition([2] * len(run.time)))
        strips = [np.column_stack([1e3 * x[-window:, i], 1e-3 * F[-window:, i]]) for i in range(x.shape[1])]
        rec.log(f"mounts/{key}/loop", rr.LineStrips2D(strips, labels=[f"{key}.{i}" for i in range(x.shape[1])]),
                rr.Points2D(np.column_stack([1e3 * loops.static_deflection[key], 1e-3 * loops.static_force[key]]),
                            radii=[-4.0]), static=True)
