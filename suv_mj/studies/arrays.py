"""Three-level designs: Taguchi's L27(3^13) orthogonal array and the full 3^p factorial.

The paper names an "L117(3^8)" array, which is not a standard array (erratum 6); a standard three-level array
with at least eight columns is L27, and since evaluations are cheap the full 3^8 = 6561-run factorial is the
reference. L27 is built here by its textbook construction over GF(3): with the base columns A, B, C of a
3^3 factorial (Taguchi's columns 1, 2 and 5), column j is (a_j A + b_j B + c_j C) mod 3 for the 13 points
(a_j, b_j, c_j) of the projective plane PG(2, 3) in Taguchi's order. (pyDOE3 tabulates the same array, but
importing it pulls in most of scipy; the tests check that both agree, and that the array is orthogonal.)
Eight factors go on columns 1, 2, 5, 9, 10, 12, 13 and 3: 1, 2, 5 are the base columns, and 9, 10, 12, 13
lie off the linear graph's 1×2 (3, 4), 1×5 (6, 7) and 2×5 (8, 11) interaction columns.
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["L27_COLUMNS", "L27_GENERATORS", "full_factorial", "is_orthogonal", "l27", "l27_full"]

#: (a, b, c) of Taguchi's L27 columns 1..13: column = (a·A + b·B + c·C) mod 3.
L27_GENERATORS = (
    (1, 0, 0),
    (0, 1, 0),
    (1, 1, 0),
    (2, 1, 0),
    (0, 0, 1),
    (1, 0, 1),
    (2, 0, 1),
    (0, 1, 1),
    (1, 1, 1),
    (2, 1, 1),
    (0, 2, 1),
    (1, 2, 1),
    (2, 2, 1),
)
L27_COLUMNS = (1, 2, 5, 9, 10, 12, 13, 3)  #: 1-based columns of L27(3^13) for up to eight factors, in order


def l27_full() -> np.ndarray:
    """The whole L27(3^13): 27 runs × 13 columns of level codes 0, 1, 2, in Taguchi's row and column order."""
    r = np.arange(27)
    base = np.stack([r // 9, (r // 3) % 3, r % 3])  # A, B, C: the 3^3 factorial, A slowest
    return (np.array(L27_GENERATORS) @ base).T % 3


def l27(factors: int = 8) -> np.ndarray:
    """The first ``factors`` (≤ 8) assigned columns of L27(3^13): a 27×factors array of level codes 0, 1, 2."""
    if not 1 <= factors <= len(L27_COLUMNS):
        raise ValueError(f"L27 is assigned here for 1 to {len(L27_COLUMNS)} factors, not {factors}")
    return l27_full()[:, [c - 1 for c in L27_COLUMNS[:factors]]].copy()


def full_factorial(factors: int, levels: int = 3) -> np.ndarray:
    """All levels**factors combinations of codes 0..levels−1 (the last factor varies fastest), as itertools.product
    orders them; built as one integer array (no Python tuple per run)."""
    return np.indices((levels,) * factors, dtype=int).reshape(factors, -1).T.copy()


def is_orthogonal(codes: np.ndarray, strength: int = 2) -> bool:
    """True if every ``strength`` columns show each combination of levels equally often (an OA of that strength)."""
    codes = np.asarray(codes, dtype=int)
    n, p = codes.shape
    s = int(codes.max()) + 1
    if n % s**strength:
        return False
    for cols in itertools.combinations(range(p), strength):
        idx = np.ravel_multi_index(codes[:, cols].T, (s,) * strength)
        if np.any(np.bincount(idx, minlength=s**strength) != n // s**strength):
            return False
    return True
