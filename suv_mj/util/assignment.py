"""Optimal assignment (the Hungarian method) in numpy: which mode goes with which id, shape or eigenvector.

The mode tables pair n modes with n ids or n eigenvectors by the assignment that maximises the summed
score. ``scipy.optimize.linear_sum_assignment`` solves it, but importing ``scipy.optimize`` costs more than the
whole modal analysis; this O(n³) shortest-augmenting-path form of Kuhn–Munkres (with row and column potentials)
gives the same optimum for the small square problems of this package. Where every row's least cost lies in a
column of its own (strictly, no tie), that is the one optimum and is returned at once: tracking modes through a
batch of small changes is mostly that case.
"""

from __future__ import annotations

import numpy as np

__all__ = ["linear_sum_assignment"]


def linear_sum_assignment(cost) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the assignment of least total ``cost``, as ``scipy.optimize.linear_sum_assignment``.

    Parameters
    ----------
    cost : (n, m) array_like, n ≤ m
        Finite cost of giving row i to column j (any unit; negate a score to maximise it).

    Returns
    -------
    rows, cols : (n,) int arrays
        ``rows`` is ``0..n-1``; row ``rows[k]`` is given to column ``cols[k]``; no column twice.
    """
    C = np.asarray(cost, dtype=float)
    if C.ndim != 2 or C.shape[0] > C.shape[1]:
        raise ValueError(f"cost must be a 2-D array with no more rows than columns, got shape {C.shape}")
    if not np.all(np.isfinite(C)):
        raise ValueError("cost has non-finite entries")
    n, m = C.shape
    best = np.argmin(C, axis=1)
    if len(np.unique(best)) == n:  # each row's least cost in a column of its own: no assignment costs less
        second = np.partition(C, 1, axis=1)[:, 1] if m > 1 else np.full(n, np.inf)
        if np.all(C[np.arange(n), best] < second):  # and strictly so in every row: the one optimum (no tie)
            return np.arange(n), best
    u, v = np.zeros(n + 1), np.zeros(m + 1)  # potentials; index 0 is the virtual start
    p = np.zeros(m + 1, dtype=int)  # p[j]: the row (1-based) holding column j, 0 for none
    way = np.zeros(m + 1, dtype=int)
    for i in range(1, n + 1):
        p[0] = i
        j0 = 0
        minv = np.full(m + 1, np.inf)
        used = np.zeros(m + 1, dtype=bool)
        while True:  # grow a shortest alternating path from row i until it reaches a free column
            used[j0] = True
            i0 = p[j0]
            free = ~used[1:]
            reduced = C[i0 - 1] - u[i0] - v[1:]
            better = free & (reduced < minv[1:])
            minv[1:][better] = reduced[better]
            way[1:][better] = j0
            candidates = np.where(free, minv[1:], np.inf)
            j1 = int(np.argmin(candidates)) + 1
            delta = candidates[j1 - 1]
            u[p[used]] += delta
            v[used] -= delta
            minv[1:][free] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while j0:  # flip the path: each column on it passes to the row before
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
    cols = np.empty(n, dtype=int)
    for j in range(1, m + 1):
        if p[j]:
            cols[p[j] - 1] = j - 1
    return np.arange(n), cols
