"""suv-mj: a MuJoCo reproduction of a 13-DOF idle-vibration model of a diesel SUV (``suv-mj --help``)."""

__all__ = ["idle"]


def idle(model, **kwargs):
    """The ``suv-mj idle`` pipeline: an :class:`~suv_mj.analyses.idle_run.IdleResult` (``.to_json()``, ``.save(folder)``).

    Parameters
    ----------
    model : Model
        The model to run (:func:`suv_mj.model.load`).
    **kwargs
        As :func:`suv_mj.analyses.idle_run.idle` (``context``, ``overrides``, ``progress``). No file is written: call
        ``.save(folder)`` on the result for the run folder ``suv-mj idle`` writes.
    """
    from .analyses.idle_run import idle as run  # imported on use: ``import suv_mj`` stays free

    return run(model, **kwargs)
