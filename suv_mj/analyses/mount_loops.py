"""Each mount's force–deflection loop at idle: from an idle run's joint history (:mod:`suv_mj.dynamics.connector_loops`).

:func:`idle_loops` follows the mounts (kind ``mount``) and every group with a characteristic over an idle run;
:func:`save_mount_loops` writes ``mount_loops.png`` (the loops over the run's last FFT window, the steady state, with
each static point) and ``mount_loops.json`` into an idle run folder, for a model that declares characteristics or
``[static]`` loads (a file without them writes the run folder it always did).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["idle_loops", "save_mount_loops"]


def idle_loops(result):
    """The :class:`~suv_mj.dynamics.connector_loops.ConnectorLoops` of an idle result
    (:class:`~suv_mj.analyses.idle_run.IdleResult`): its mounts and characterised groups over its run."""
    from ..dynamics.connector_loops import connector_loops

    model, run = result.model, result.run
    qpos = run.state_qpos if run.state_qpos is not None else run.qpos
    qvel = run.state_qvel if run.state_qvel is not None else run.qvel
    groups = [c.key for c in model.connectors if c.kind == "mount" or c.characteristic is not None]
    mjm = result.context.mj_model if result.context is not None else None
    if mjm is None:
        from ..dynamics import mjcf

        mjm = mjcf.compile_model(model)
    return connector_loops(model, mjm, qpos, qvel, dt=run.dt, groups=groups)


def save_mount_loops(result, path: Path) -> None:
    """Write ``mount_loops.png`` and ``mount_loops.json`` of an idle result into the run folder being written
    (``path``), when its model declares characteristics or ``[static]`` loads."""
    model = result.model
    if not model.characterised and model.static is None:
        return
    from ..util.figures import save_figure
    from ..util.io import atomic_write_json

    loops = idle_loops(result)
    if not loops.deflection:
        return
    last = model.solver.window_periods / result.run.frequency_hz
    save_figure(loops.plot(last=last), Path(path) / "mount_loops.png")
    atomic_write_json(Path(path) / "mount_loops.json", loops.to_dict())
