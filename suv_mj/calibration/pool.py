"""Finite differences in parallel: forked worker processes evaluate the residual at the points a Jacobian needs.

A fit spends 63 of every 64 residual evaluations on its finite-difference Jacobian; those are independent, so a
pool of processes forked from the fit (each holding the residual function, nothing pickled but the points and
the residuals) computes them side by side. The numbers are the ones a serial run computes, bit for bit: the
same function at the same points. Where processes cannot be forked, or with one worker, everything runs here.
"""

from __future__ import annotations

import multiprocessing
import os
from typing import Callable, Iterable

import numpy as np

__all__ = ["ResidualPool", "available_workers"]

_FUN: Callable[[np.ndarray], np.ndarray] | None = None  # the residual of the fit, inherited by the forked workers


def _evaluate(x: np.ndarray) -> np.ndarray:
    return _FUN(x)


def available_workers() -> int:
    """The CPUs this process may run on (its affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - platforms without sched_getaffinity
        return max(1, os.cpu_count() or 1)


class ResidualPool:
    """Context manager: ``map(f, points)`` evaluates the residual ``fun`` at ``points`` in ``workers`` processes.

    ``map`` is what scipy's ``least_squares(..., workers=...)`` calls for its finite differences (with its own
    wrapper of ``fun`` as ``f``: the workers call ``fun`` itself, which is what that wrapper calls). The workers
    end with the context.
    """

    def __init__(self, fun: Callable[[np.ndarray], np.ndarray], workers: int = 1):
        self.fun, self.workers, self.pool = fun, int(workers), None
        self.evaluations = 0

    def __enter__(self) -> "ResidualPool":
        global _FUN
        if self.workers > 1 and "fork" in multiprocessing.get_all_start_methods():
            _FUN = self.fun
            self.pool = multiprocessing.get_context("fork").Pool(self.workers)
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        global _FUN
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
            self.pool = None
        _FUN = None

    def map(self, f: Callable, points: Iterable[np.ndarray]) -> list[np.ndarray]:
        points = list(points)
        self.evaluations += len(points)
        if self.pool is None:
            return [f(x) for x in points]
        return self.pool.map(_evaluate, points, chunksize=max(1, len(points) // (2 * self.workers)))
