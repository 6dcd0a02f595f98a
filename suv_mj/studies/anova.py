"""Main-effect analysis of variance of a balanced design: each factor's share of the total sum of squares.

For a three-level orthogonal array or a full factorial (both balanced: every level of every factor appears
equally often) the main-effect sums of squares are SS_j = Σ_l n_l (ȳ_jl − ȳ)², and the percent contribution
of factor j is 100·SS_j / SS_T (the paper's Fig. 20); what the main effects leave is interactions and error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["Anova", "main_effects"]


@dataclass(frozen=True, eq=False)
class Anova:
    """Main effects of ``factors`` on a response.

    Attributes
    ----------
    factors : tuple of str
    ss : (p,) sum of squares per factor (response units squared, here dB²); ``dof`` (p,) degrees of freedom
    share_percent : (p,) 100·SS_j/SS_T; ``residual_percent``: what main effects leave (interactions, error)
    level_means : (p, levels) mean response at each level of each factor
    ss_total : total sum of squares about the mean; ``n`` number of runs
    """

    factors: tuple[str, ...]
    ss: np.ndarray
    dof: np.ndarray
    share_percent: np.ndarray
    residual_percent: float
    level_means: np.ndarray
    ss_total: float
    n: int

    @property
    def ranking(self) -> tuple[str, ...]:
        """Factors by share, largest first."""
        return tuple(self.factors[i] for i in np.argsort(-self.share_percent, kind="stable"))

    @property
    def shares(self) -> dict[str, float]:
        return {f: float(s) for f, s in zip(self.factors, self.share_percent)}


def main_effects(codes: np.ndarray, y: np.ndarray, factors: Sequence[str], levels: int = 3) -> Anova:
    """Main-effect ANOVA of response ``y`` (n,) on the level codes ``codes`` (n×p, 0..levels−1).

    Raises
    ------
    ValueError
        If the design is not balanced (the shares would then not be a partition of SS_T).
    """
    codes = np.asarray(codes, dtype=int)
    y = np.asarray(y, dtype=float)
    n, p = codes.shape
    counts = np.stack([np.bincount(codes[:, j], minlength=levels) for j in range(p)])
    if np.any(counts != n // levels) or n % levels:
        raise ValueError("main_effects needs a balanced design: every level of every factor equally often")
    mean = y.mean()
    ss_total = float(np.sum((y - mean) ** 2))
    means = np.stack([np.bincount(codes[:, j], weights=y, minlength=levels) / counts[j] for j in range(p)])
    ss = (n // levels) * np.sum((means - mean) ** 2, axis=1)
    share = 100.0 * ss / ss_total if ss_total > 0 else np.zeros(p)
    return Anova(tuple(factors), ss, np.full(p, levels - 1), share, float(100.0 - share.sum()), means, ss_total, n)
