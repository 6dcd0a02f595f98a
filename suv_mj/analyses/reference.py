"""Published frequencies to set beside a model's modes: a column of values by mode id, with its title and source.

The analyses know no publication: the caller hands them reference columns (the command line composes the paper's
Table 3 for the paper's vehicle, :mod:`suv_mj.paper.vehicle`; a user may pass a test's frequencies), and the mode
tables, the hammer test and the recording print a column per reference where one is given, and none otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

__all__ = ["ReferenceColumn"]


@dataclass(frozen=True)
class ReferenceColumn:
    """Reference frequencies (Hz) by mode id.

    Attributes
    ----------
    key : str
        The JSON key of the column in a mode row (``<key>`` is ``None`` where the reference has no such mode).
    title : str
        The column's header in a text table (nine characters or fewer).
    label : str
        Its name in a figure's legend.
    source : str
        Where the values come from, for a footnote.
    hz : mapping
        Mode id → frequency (Hz).
    """

    key: str
    title: str
    label: str
    source: str
    hz: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))

    def get(self, mode_id: str) -> float | None:
        """The reference frequency of ``mode_id`` (Hz), or None."""
        return self.hz.get(mode_id)
