"""The report's mount figures: each mount's force–deflection loop at idle, and a characteristic beside its realisation.

Functions the report's generator calls (:mod:`suv_mj.paper.report`); each returns a matplotlib figure computed from
the model (no number typed). :func:`mount_loop_figure` runs the idle run (or takes one) and draws every mount's loop
over the last FFT window with its static point (:mod:`suv_mj.dynamics.connector_loops`); a transient's loops come
from the same :func:`~suv_mj.dynamics.connector_loops.connector_loops` on that run's joint history.
:func:`characteristic_figure` draws each frequency-dependent group's |K*| and loss angle beside MuJoCo's realisation.
"""

from __future__ import annotations

__all__ = ["characteristic_figure", "mount_loop_figure"]


def mount_loop_figure(model, *, context=None, run=None):
    """Each mount's (kind ``mount``, and every characterised group's) force–deflection loop at idle.

    Parameters
    ----------
    model : Model
        The model.
    context : AnalysisContext, optional
        ``model``'s analyses, if already built.
    run : HarmonicRun, optional
        The idle run, if already made (made here from rest otherwise).
    """
    from ..analyses.context import context_of
    from ..dynamics import simulate
    from ..dynamics.connector_loops import connector_loops

    ctx = context_of(model, context)
    run = simulate.idle(model, context=ctx) if run is None else run
    qpos = run.state_qpos if run.state_qpos is not None else run.qpos
    qvel = run.state_qvel if run.state_qvel is not None else run.qvel
    groups = [c.key for c in model.connectors if c.kind == "mount" or c.characteristic is not None]
    loops = connector_loops(model, ctx.mj_model, qpos, qvel, dt=run.dt, groups=groups)
    fig = loops.plot(last=model.solver.window_periods / run.frequency_hz)
    fig.suptitle(f"Mount force–deflection loops at idle ({run.frequency_hz:.4g} Hz, last FFT window; + the static "
                 "point)", fontsize=10)
    return fig


def characteristic_figure(model):
    """Each frequency-dependent connector group's |K*| and loss angle as declared, beside the network MuJoCo
    integrates (:meth:`suv_mj.analyses.mount_report.MountReport.plot`); None for a model without one.

    Parameters
    ----------
    model : Model
        The model.
    """
    from ..analyses.mount_report import mount_report

    report = mount_report(model)
    return None if report is None or not report.realisations else report.plot()
