"""Test against model: the model's modes as a test sees them, and the pairs of test and model modes.

A test identifies the damped system's poles, so a model mode's frequency here is |λ|/2π of the damped pole that
belongs to it (as the hammer compares); its shape at the test's channels is the real (undamped, mass-normalised)
shape for a test with real shapes, the damped system's complex shape for one with complex shapes (an identified
FRF test). Pairs: where the test has shapes, the assignment of test to model modes of greatest summed MAC (a
small pull toward the nearer frequency breaks ties), kept where MAC ≥ ``min_mac``; a mode without a shape goes
with the model mode of its id (a frequency table) or else the unpaired model mode of nearest frequency within
``window``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..util.mac import mac
from .modal_test import ModalTest, UpdateError

__all__ = ["MIN_MAC", "FREQUENCY_WINDOW", "Correlation", "ModelModes", "Pair", "correlate", "model_modes", "no_pairs"]

MIN_MAC = 0.5  #: a shape pair below this MAC is not the same mode
FREQUENCY_WINDOW = 0.25  #: a mode paired by frequency alone lies within this relative distance
_FREQUENCY_PULL = 0.1  #: weight of |ln(f_model / f_test)| beside MAC in the shape assignment


@dataclass(frozen=True, eq=False)
class ModelModes:
    """The model's modes by id: ``frequency_hz`` (pole |λ|/2π), ``shapes`` (channels × modes) at the test's channels."""

    ids: tuple[str, ...]
    frequency_hz: np.ndarray
    shapes: np.ndarray


def model_modes(test: ModalTest, sys, md, ids) -> ModelModes:
    """The modes ``md`` (named ``ids``) of the linear system ``sys`` at the channels of ``test``."""
    zeta = np.clip(md.damping_ratio, 0.0, 0.999999)
    pole = md.damped_frequency_hz / np.sqrt(1.0 - zeta**2)
    complex_test = any(m.shape is not None and np.iscomplexobj(m.shape) for m in test.modes)
    if len(test.channels):
        shapes = test.rows @ (md.damped_shapes if complex_test else md.shapes)
    else:
        shapes = np.zeros((0, len(ids)))
    return ModelModes(tuple(ids), np.asarray(pole, float), shapes)


@dataclass(frozen=True)
class Pair:
    """A test mode and its model mode: frequencies (Hz), MAC (None: paired without a shape), how paired."""

    test_name: str
    model_id: str
    test_frequency_hz: float
    model_frequency_hz: float
    mac: float | None
    by: str  # "MAC", "id" or "frequency"
    index: int = -1  # the test mode's place in the test


    @property
    def frequency_error(self) -> float:
        """(f_model − f_test) / f_test."""
        return self.model_frequency_hz / self.test_frequency_hz - 1.0

    def to_dict(self) -> dict:
        return {"test_mode": self.test_name, "model_id": self.model_id, "test_frequency_hz": self.test_frequency_hz,
                "model_frequency_hz": self.model_frequency_hz,
                "frequency_error_percent": 100 * self.frequency_error, "mac": self.mac, "paired_by": self.by}


@dataclass(frozen=True, eq=False)
class Correlation:
    """The pairs, the test modes left unpaired, the model modes left unpaired, and the MAC matrix (test × model)."""

    pairs: tuple[Pair, ...]
    unpaired_test: tuple[str, ...]
    unpaired_model: tuple[str, ...]
    mac: np.ndarray
    test_names: tuple[str, ...]
    model_ids: tuple[str, ...]
    model_frequency_hz: np.ndarray

    @property
    def frequency_error_rms(self) -> float:
        e = [p.frequency_error for p in self.pairs]
        return float(np.sqrt(np.mean(np.square(e)))) if e else math.nan

    @property
    def frequency_error_max(self) -> float:
        e = [abs(p.frequency_error) for p in self.pairs]
        return float(max(e)) if e else math.nan

    @property
    def mean_mac(self) -> float | None:
        v = [p.mac for p in self.pairs if p.mac is not None]
        return float(np.mean(v)) if v else None

    def summary(self) -> dict:
        """The headline numbers: pair count, frequency errors (%), mean MAC, unpaired test modes."""
        mean = self.mean_mac
        return {"pairs": len(self.pairs), "frequency_error_rms_percent": 100 * self.frequency_error_rms,
                "frequency_error_max_percent": 100 * self.frequency_error_max, "mean_mac": mean,
                "unpaired_test": list(self.unpaired_test)}


def shape_mac(test: ModalTest, mm: ModelModes) -> np.ndarray:
    """MAC (test modes × model modes); rows of zeros for test modes without a shape."""
    out = np.zeros((len(test.modes), len(mm.ids)))
    for i, t in enumerate(test.modes):
        if t.shape is not None and mm.shapes.size:
            out[i] = mac(t.shape, mm.shapes)[0]
    return out


def assign_by_shape(test: ModalTest, mm: ModelModes, macs: np.ndarray, which) -> dict[int, int]:
    """Test mode index → model mode index, for the test modes ``which`` (with shapes): the greatest summed MAC."""
    from ..util.assignment import linear_sum_assignment

    which = list(which)
    if not which:
        return {}
    ft = np.array([test.modes[i].frequency_hz for i in which])
    cost = -macs[which] + _FREQUENCY_PULL * np.abs(np.log(mm.frequency_hz[None, :] / ft[:, None]))
    rows, cols = linear_sum_assignment(cost)
    return {which[r]: int(c) for r, c in zip(rows, cols)}


def correlate(test: ModalTest, mm: ModelModes, *, min_mac: float = MIN_MAC, window: float = FREQUENCY_WINDOW
              ) -> Correlation:
    """Pair the modes of ``test`` with the model's (see the module's docstring)."""
    macs = shape_mac(test, mm)
    shaped = [i for i, t in enumerate(test.modes) if t.shape is not None]
    chosen = {i: j for i, j in assign_by_shape(test, mm, macs, shaped).items() if macs[i, j] >= min_mac}
    pairs: dict[int, Pair] = {}
    for i, j in chosen.items():
        t = test.modes[i]
        pairs[i] = Pair(t.name, mm.ids[j], t.frequency_hz, float(mm.frequency_hz[j]), float(macs[i, j]), "MAC", i)
    taken = set(chosen.values())
    index = {k: j for j, k in enumerate(mm.ids)}
    for i, t in enumerate(test.modes):
        if i in pairs or t.shape is not None or t.mode_id is None or t.mode_id not in index:
            continue
        j = index[t.mode_id]
        if j not in taken:
            taken.add(j)
            pairs[i] = Pair(t.name, t.mode_id, t.frequency_hz, float(mm.frequency_hz[j]), None, "id", i)
    for i, t in enumerate(test.modes):
        if i in pairs or t.shape is not None:
            continue
        free = [j for j in range(len(mm.ids)) if j not in taken]
        if not free:
            continue
        j = min(free, key=lambda j: abs(math.log(mm.frequency_hz[j] / t.frequency_hz)))
        if abs(mm.frequency_hz[j] / t.frequency_hz - 1) <= window:
            taken.add(j)
            pairs[i] = Pair(t.name, mm.ids[j], t.frequency_hz, float(mm.frequency_hz[j]), None, "frequency", i)
    ordered = tuple(pairs[i] for i in sorted(pairs))
    unpaired_test = tuple(t.name for i, t in enumerate(test.modes) if i not in pairs)
    lo = min((t.frequency_hz for t in test.modes), default=0.0)
    hi = max((t.frequency_hz for t in test.modes), default=0.0)
    # The model modes inside the test's band that no test mode took: what the test did not see.
    unpaired_model = tuple(mm.ids[j] for j in np.argsort(mm.frequency_hz)
                           if j not in taken and lo * (1 - window) <= mm.frequency_hz[j] <= hi * (1 + window))
    return Correlation(ordered, unpaired_test, unpaired_model, macs, tuple(t.name for t in test.modes), mm.ids,
                       mm.frequency_hz)


def no_pairs(source: str, min_mac: float = MIN_MAC) -> UpdateError:
    """The error of a test none of whose modes pairs with a model mode."""
    return UpdateError(f"{source}: no test mode pairs with a model mode (MAC >= {min_mac:g}, by mode id, or by "
                       f"frequency within {100 * FREQUENCY_WINDOW:g} %): nothing to update against")
