"""Test against model: the model's modes as a test sees them, and the pairs of test and model modes.

A model mode's frequency is of the test's kind (:attr:`~suv_mj.calibration.measured_modes.ModalTest.frequency`): |λ|/2π
of the damped pole that belongs to it for a test's identified poles (as the hammer compares), the undamped natural
frequency for a test that gives those (an FE solver's, ``modes --uff``). Its shape at the test's channels is the
real (undamped, mass-normalised) shape for a test with real shapes, the damped system's complex shape for one with
complex shapes (complex modes, an identified FRF test). Pairs: a mode the test names by id goes with that model
mode (the test says which mode it is, whatever its frequency); every other mode by the rule of
:mod:`suv_mj.lab.pairing`, the one ``hammer`` and ``compare-test`` use: within the frequency window (±30 %) and,
with a shape, MAC ≥ ``min_mac``, the assignment of greatest summed MAC. A test mode left unpaired says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..lab.pairing import FREQUENCY_WINDOW, MIN_MAC, pair_modes, window_text
from ..util.mac import mac
from .measured_modes import ModalTest, UpdateError

__all__ = ["FULL_EIGEN", "MIN_MAC", "FREQUENCY_WINDOW", "Correlation", "ModelModes", "Pair", "correlate",
           "model_modes", "no_pairs", "shape_mac", "test_band_modes"]

#: Up to this many coordinates the damped modes come from the whole state matrix; beyond, from the undamped modes up
#: to three times the test's highest frequency (at least 24 of them, at most 4 per test mode and 24), with the
#: damping projected on them (the
#: state matrix of 2n × 2n costs seconds a solve at 600 coordinates, the projection milliseconds).
FULL_EIGEN = 150


@dataclass(frozen=True, eq=False)
class ModelModes:
    """The model's modes by id: ``frequency_hz`` (pole |λ|/2π), ``shapes`` (channels × modes) at the test's channels."""

    ids: tuple[str, ...]
    frequency_hz: np.ndarray
    shapes: np.ndarray


def model_modes(test: ModalTest, sys, md, ids) -> ModelModes:
    """The modes ``md`` (named ``ids``) of the linear system ``sys`` at the channels of ``test``: their frequencies
    of the test's kind (the damped pole |λ|/2π, or the undamped natural frequency: like with like)."""
    zeta = np.clip(md.damping_ratio, 0.0, 0.999999)
    pole = md.damped_frequency_hz / np.sqrt(1.0 - zeta**2) if test.frequency == "damped" else md.frequency_hz
    complex_test = any(m.shape is not None and np.iscomplexobj(m.shape) for m in test.modes)
    if len(test.channels):
        shapes = test.rows @ (md.damped_shapes if complex_test else md.shapes)
    else:
        shapes = np.zeros((0, len(ids)))
    return ModelModes(tuple(ids), np.asarray(pole, float), shapes)


def test_band_modes(sys, test: ModalTest):
    """The modes of the linear system ``sys`` a test can be compared with (:class:`~suv_mj.dynamics.linear.Modes`):
    every mode (:func:`suv_mj.dynamics.linear.modes`) up to :data:`FULL_EIGEN` coordinates; beyond, the undamped
    modes up to three times the test's highest frequency (at least 24, at most four per test mode and 24 more),
    their damped poles and shapes from the
    damping projected on them (Φᵀ C Φ: exact where the damping couples them to none of the modes above)."""
    from ..dynamics import linear

    n = len(sys.M)
    if n <= FULL_EIGEN:
        return linear.modes(sys)
    freq, phi = linear.natural_modes(sys.M, sys.K)
    top = max((m.frequency_hz for m in test.modes), default=freq[-1])
    k = int(min(n, max(24, np.searchsorted(freq, 3 * top) + 1), 4 * len(test.modes) + 24))
    freq, phi = freq[:k], phi[:, :k]
    w2 = (2 * math.pi * freq) ** 2
    A = np.block([[np.zeros((k, k)), np.eye(k)], [-np.diag(w2), -(phi.T @ sys.C @ phi)]])
    lam, vec = np.linalg.eig(A)
    keep = lam.imag > 0
    if np.count_nonzero(keep) < k:
        keep = lam.imag >= 0
    lam, q = lam[keep], vec[:k, keep]
    # each undamped mode's damped pole: the eigenvector with the most of it (the modal coordinates are orthonormal)
    from ..util.assignment import linear_sum_assignment

    rows, cols = linear_sum_assignment(-np.abs(q[:, : len(lam)]) ** 2 / np.sum(np.abs(q) ** 2, axis=0))
    pick = cols[np.argsort(rows)][:k]
    lam, q = lam[pick], q[:, pick]
    return linear.Modes(freq, phi, -lam.real / np.abs(lam), np.abs(lam.imag) / (2 * math.pi), phi @ q)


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
    """The pairs, the test modes left unpaired (and why), the model modes left unpaired, and the MAC matrix (test
    × model)."""

    pairs: tuple[Pair, ...]
    unpaired_test: tuple[str, ...]
    unpaired_model: tuple[str, ...]
    mac: np.ndarray
    test_names: tuple[str, ...]
    model_ids: tuple[str, ...]
    model_frequency_hz: np.ndarray
    reasons: dict = field(default_factory=dict)  # test mode name → why it is unpaired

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
        """The headline numbers: pair count, frequency errors (%), mean MAC, unpaired test modes (and why)."""
        mean = self.mean_mac
        return {"pairs": len(self.pairs), "frequency_error_rms_percent": 100 * self.frequency_error_rms,
                "frequency_error_max_percent": 100 * self.frequency_error_max, "mean_mac": mean,
                "unpaired_test": list(self.unpaired_test),
                "unpaired_reasons": {k: self.reasons[k] for k in self.unpaired_test if k in self.reasons}}


def shape_mac(test: ModalTest, mm: ModelModes) -> np.ndarray:
    """MAC (test modes × model modes); rows of zeros for test modes without a shape."""
    out = np.zeros((len(test.modes), len(mm.ids)))
    for i, t in enumerate(test.modes):
        if t.shape is not None and mm.shapes.size:
            out[i] = mac(t.shape, mm.shapes)[0]
    return out


def correlate(test: ModalTest, mm: ModelModes, *, min_mac: float = MIN_MAC, window: float = FREQUENCY_WINDOW
              ) -> Correlation:
    """Pair the modes of ``test`` with the model's (see the module's docstring)."""
    macs = shape_mac(test, mm)
    index = {k: j for j, k in enumerate(mm.ids)}
    pairs: dict[int, Pair] = {}
    for i, t in enumerate(test.modes):  # named by id: the test says which mode it is
        if t.mode_id is not None and t.mode_id in index and t.shape is None:
            j = index[t.mode_id]
            pairs[i] = Pair(t.name, t.mode_id, t.frequency_hz, float(mm.frequency_hz[j]), None, "id", i)
    rest = [i for i in range(len(test.modes)) if i not in pairs]
    rule = pair_modes([test.modes[i].frequency_hz for i in rest], mm.frequency_hz, macs[rest],
                      shaped=[test.modes[i].shape is not None for i in rest], window=window, min_mac=min_mac,
                      model_names=mm.ids, taken=[index[p.model_id] for p in pairs.values()])
    for r, j in rule.pairs:
        i = rest[r]
        t = test.modes[i]
        shaped = t.shape is not None
        pairs[i] = Pair(t.name, mm.ids[j], t.frequency_hz, float(mm.frequency_hz[j]),
                        float(macs[i, j]) if shaped else None, "MAC" if shaped else "frequency", i)
    reasons = {test.modes[rest[r]].name: why for r, why in rule.test_reasons.items()}
    ordered = tuple(pairs[i] for i in sorted(pairs))
    unpaired_test = tuple(t.name for i, t in enumerate(test.modes) if i not in pairs)
    taken = {p.model_id for p in ordered}
    lo = min((t.frequency_hz for t in test.modes), default=0.0)
    hi = max((t.frequency_hz for t in test.modes), default=0.0)
    # The model modes inside the test's band that no test mode took: what the test did not see.
    unpaired_model = tuple(mm.ids[j] for j in np.argsort(mm.frequency_hz)
                           if mm.ids[j] not in taken and lo * (1 - window) <= mm.frequency_hz[j] <= hi * (1 + window))
    return Correlation(ordered, unpaired_test, unpaired_model, macs, tuple(t.name for t in test.modes), mm.ids,
                       mm.frequency_hz, reasons)


def no_pairs(source: str, min_mac: float = MIN_MAC, window: float = FREQUENCY_WINDOW) -> UpdateError:
    """The error of a test none of whose modes pairs with a model mode."""
    return UpdateError(f"{source}: no test mode pairs with a model mode (by mode id, or within {window_text(window)} "
                       f"of its frequency and, with a shape, MAC >= {min_mac:g}): nothing to update against")
