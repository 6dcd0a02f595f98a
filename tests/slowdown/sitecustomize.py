"""Tests only: each study chunk sleeps ``$SUV_MJ_TEST_CHUNK_DELAY`` seconds before it is evaluated, so that a kill
lands mid-study (the fault tests). A process started with this folder on ``PYTHONPATH`` (:func:`helpers.slow_env`)
imports it at start-up; the processes it forks (local workers, Dask workers) inherit the slowed kernel."""

import os

_DELAY = float(os.environ.get("SUV_MJ_TEST_CHUNK_DELAY") or 0.0)
if _DELAY:
    import time

    from suv_mj.studies import runner

    _call = runner.Kernel.__call__

    def _slow(self, X):
        time.sleep(_DELAY)
        return _call(self, X)

    runner.Kernel.__call__ = _slow

_SAVE_DELAY = float(os.environ.get("SUV_MJ_TEST_SAVE_DELAY") or 0.0)
if _SAVE_DELAY:  # a run folder's figures take this much longer: a signal lands while the folder is being written
    import time

    from suv_mj.util import figures

    _save = figures.save_figure

    def _slow_save(*args, **kwargs):
        time.sleep(_SAVE_DELAY)
        return _save(*args, **kwargs)

    figures.save_figure = _slow_save
