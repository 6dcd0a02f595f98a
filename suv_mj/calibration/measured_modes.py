"""A modal test as the update sees it: measured modes (frequency, and a shape at the test's channels where known).

Three kinds of test file give one :class:`ModalTest`: a UFF file of mode shapes (dataset 55, with the node
geometry of dataset 15), a UFF file of FRFs (dataset 58) identified first through the lab's EMA path, and a
small TOML table of frequencies by mode id (:mod:`suv_mj.calibration.frequency_table`); :func:`suv_mj.calibration.read.read_test`
reads any of them. A channel is one test
node along one axis; its row is the model's displacement there per coordinate (m per unit, 13), fixed by the
geometry, which the update does not change.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import ModelError

__all__ = ["FREQUENCY_KINDS", "ModalTest", "TestMode", "UpdateError"]

#: What a test's frequencies can be: the damped system's poles (a test's) or the undamped natural frequencies.
FREQUENCY_KINDS = ("damped", "undamped")


class UpdateError(ModelError):
    """A test or an update that cannot be used as given (one line naming the file, key or option; exit 2)."""


@dataclass(frozen=True, eq=False)
class TestMode:
    """One measured mode: ``name`` (the test's label), ``frequency_hz``, ``damping_ratio`` (None: not given),
    ``shape`` at the test's channels (real or complex; None: frequency only), ``mode_id`` the model mode id the
    test names it by (None: paired by shape or by frequency), ``frequency_sigma`` the relative one-sigma
    uncertainty of its frequency where the test knows it (an identification's), else None (the test's
    tolerance)."""

    __test__ = False  # not a pytest class

    name: str
    frequency_hz: float
    damping_ratio: float | None = None
    shape: np.ndarray | None = None
    mode_id: str | None = None
    frequency_sigma: float | None = None


@dataclass(frozen=True, eq=False)
class ModalTest:
    """The measured modes of one test file.

    Attributes
    ----------
    source : str
        The test file as given.
    kind : str
        ``"modes"`` (UFF dataset 55), ``"frfs"`` (UFF dataset 58, identified by LSCF/LSFD) or ``"frequencies"``
        (a TOML table by mode id).
    modes : tuple of TestMode
        Ascending in frequency.
    channels : tuple of (node, direction)
        The shape entries' test node and UFF direction (1, 2, 3 = +X, +Y, +Z); empty for a frequency table.
    rows : (channels, 13) array
        The model's displacement at each channel per coordinate (m per unit coordinate).
    frequency_tolerance : float
        Relative one-sigma uncertainty of a measured frequency: the unit of the frequency residuals.
    notes : tuple of str
        What was left out of the file and why (nodes on no body, skipped datasets, other references).
    digest : str
        SHA-256 of the file's bytes (what a checkpoint of the update depends on).
    frequency : str
        What the frequencies are: ``"damped"`` (|λ|/2π of the damped system's pole, what a test identifies; the
        default) or ``"undamped"`` (the undamped natural frequency of eq. 26, what an FE solver or ``modes --uff``
        gives). The update compares the model's frequency of the same kind.
    """

    __test__ = False

    source: str
    kind: str
    modes: tuple[TestMode, ...]
    channels: tuple = ()
    rows: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    frequency_tolerance: float = 0.01
    notes: tuple[str, ...] = ()
    digest: str = ""
    frequency: str = "damped"

    @property
    def has_shapes(self) -> bool:
        return any(m.shape is not None for m in self.modes)

    def sigma(self, i: int) -> float:
        """The relative one-sigma uncertainty of mode ``i``'s frequency: its own where the test gives one, and
        never below the test's tolerance's floor (a thousandth of it: the numbers' own precision)."""
        own = self.modes[i].frequency_sigma
        return self.frequency_tolerance if own is None else max(own, 1e-3 * self.frequency_tolerance)
