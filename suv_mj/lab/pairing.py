"""Which test mode is which model mode: one rule for ``hammer``, ``compare-test`` and ``update``.

A test mode and a model mode may be paired only when both hold:

- their frequencies lie within the **frequency window**: |f_model / f_test − 1| ≤ ``window`` (default ±30 %);
- where the test mode has a shape, its **MAC** with the model mode's shape at the test's channels is at least
  ``min_mac`` (default 0.5).

Among the admissible pairs, the one-to-one assignment of greatest summed MAC is taken (a small pull toward the
nearer frequency breaks ties: two model modes the channels cannot tell apart go by frequency); a test mode without
a shape goes with the admissible model mode of nearest frequency. Every test mode left out gets the reason
(nothing within the window; nothing within it with MAC ≥ ``min_mac``, naming the best; or its candidates went to
test modes that match them better), and so does every model mode left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["FREQUENCY_WINDOW", "MIN_MAC", "Pairing", "half_power_overlap", "pair_modes", "window_text"]

FREQUENCY_WINDOW = 0.30  #: default relative frequency window of a pair (±30 %)
MIN_MAC = 0.5  #: default least MAC of a pair of modes with shapes
_FREQUENCY_PULL = 0.1  #: weight of |ln(f_model / f_test)| beside MAC in the assignment (breaks ties)
_INADMISSIBLE = 1e6


def window_text(window: float) -> str:
    """``±30 %``."""
    return f"±{100 * window:g} %"


@dataclass(frozen=True)
class Pairing:
    """The assignment: ``pairs`` ((test index, model index), ...) by test index; ``test_reasons`` {test index:
    why unpaired}; ``model_reasons`` {model index: why unpaired}; the rule's ``window`` and ``min_mac``."""

    pairs: tuple
    test_reasons: dict = field(default_factory=dict)
    model_reasons: dict = field(default_factory=dict)
    window: float = FREQUENCY_WINDOW
    min_mac: float = MIN_MAC

    def model_of(self, i: int) -> int | None:
        """The model mode paired with test mode ``i`` (None: unpaired)."""
        return next((j for t, j in self.pairs if t == i), None)


def pair_modes(test_hz, model_hz, mac=None, *, shaped=None, window: float = FREQUENCY_WINDOW,
               min_mac: float = MIN_MAC, model_names=None, taken=()) -> Pairing:
    """Pair test modes with model modes by frequency and shape together (see the module's docstring).

    Parameters
    ----------
    test_hz, model_hz : (t,), (m,) arrays
        Frequencies (Hz) of the same kind (both damped poles, or both undamped).
    mac : (t, m) array, optional
        MAC of each test mode's shape with each model mode's; rows of modes without a shape are ignored.
    shaped : (t,) bool array, optional
        Which test modes have a shape (default: all, if ``mac`` is given, else none).
    window, min_mac : float
        The rule's frequency window (relative) and least MAC.
    model_names : sequence of str, optional
        How the reasons name model modes (default ``mode <j>``).
    taken : iterable of int
        Model modes already paired otherwise (by id): left out of the assignment.
    """
    from ..util.assignment import linear_sum_assignment

    ft, fm = np.asarray(test_hz, float), np.asarray(model_hz, float)
    t, m = len(ft), len(fm)
    shaped = np.zeros(t, bool) if mac is None and shaped is None else \
        np.ones(t, bool) if shaped is None else np.asarray(shaped, bool)
    macs = np.zeros((t, m)) if mac is None else np.asarray(mac, float)
    names = list(model_names) if model_names is not None else [f"mode {j}" for j in range(m)]
    taken = set(taken)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(np.log(fm[None, :] / ft[:, None])) if t and m else np.zeros((t, m))
    inside = np.abs(fm[None, :] / np.where(ft[:, None] > 0, ft[:, None], np.inf) - 1.0) <= window * (1 + 1e-12)
    ok = inside & np.where(shaped[:, None], macs >= min_mac, True)
    ok[:, sorted(taken)] = False
    cost = np.where(shaped[:, None], -macs, 0.0) + _FREQUENCY_PULL * np.where(np.isfinite(ratio), ratio, 0.0)
    cost = np.where(ok, cost, _INADMISSIBLE)
    pairs: list[tuple[int, int]] = []
    rows = [i for i in range(t) if ok[i].any()]
    if rows:
        sub = cost[rows]
        # "no model mode" columns, so that every row has one and rows ≤ columns
        sub = np.hstack([sub, np.full((len(rows), len(rows)), _INADMISSIBLE / 2)])
        _, cols = linear_sum_assignment(sub)
        pairs = sorted((rows[r], int(c)) for r, c in enumerate(cols) if c < m and ok[rows[r], c])
    paired_t = {i for i, _ in pairs}
    paired_m = {j for _, j in pairs}
    test_reasons = {}
    for i in range(t):
        if i in paired_t:
            continue
        near = np.flatnonzero(inside[i])
        if not len(near):
            j = int(np.argmin(ratio[i])) if m else None
            test_reasons[i] = (f"no model mode within {window_text(window)} of its frequency"
                               + (f" (nearest: {names[j]} at {fm[j]:.4g} Hz)" if j is not None else ""))
        elif shaped[i] and not np.any(macs[i, near] >= min_mac):
            j = int(near[np.argmax(macs[i, near])])
            test_reasons[i] = (f"no model mode within {window_text(window)} has MAC >= {min_mac:g} with its shape "
                               f"(best: {names[j]}, MAC {macs[i, j]:.2f})")
        else:
            others = [names[j] for j in np.flatnonzero(ok[i])]
            test_reasons[i] = (f"its candidates ({', '.join(others[:4]) or 'none left'}) went to test modes that "
                               "match them better")
    model_reasons = {}
    for j in range(m):
        if j in paired_m or j in taken:
            continue
        if not np.any(inside[:, j]):
            model_reasons[j] = f"no test mode within {window_text(window)} of its frequency"
        elif not np.any(ok[:, j]):
            model_reasons[j] = f"no test mode within {window_text(window)} has MAC >= {min_mac:g} with it"
        else:
            model_reasons[j] = "its candidates went to model modes that match them better"
    return Pairing(tuple(pairs), test_reasons, model_reasons, window, min_mac)


def half_power_overlap(f1: float, z1: float, f2: float, z2: float) -> bool:
    """Whether two modes' half-power bands overlap: |f1 − f2| < ζ1 f1 + ζ2 f2 (a single reference cannot tell
    them apart once one of them is missing from the identified set)."""
    return abs(f1 - f2) < max(z1, 0.0) * f1 + max(z2, 0.0) * f2 and math.isfinite(f1 + f2)
