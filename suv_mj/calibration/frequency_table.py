"""A measured-frequency table (TOML): natural frequencies by mode id, when a test gives no shapes (Table 3).

The file::

    [test]
    description = "what was measured, how"             # optional
    source = "where the numbers come from"             # required: the provenance of every value
    tolerance = "1 %"                                  # optional: one-sigma frequency uncertainty (default 1 %)
    frequency = "damped"                               # optional: "damped" (the default: the damped poles
                                                       # |λ|/2π a test identifies) or "undamped" (eq. 26's)

    [modes]
    "powertrain.bounce" = { value = "4.8 Hz", source = "paper:Table 3 (experiment)" }   # source optional

Each key of ``[modes]`` must be one of the model's mode ids (quoted or not); each value is ``"<number> Hz"``,
positive.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

from .measured_modes import FREQUENCY_KINDS, ModalTest, TestMode, UpdateError

__all__ = ["read_table"]

_HZ = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*Hz\s*$")
_PERCENT = re.compile(r"^\s*((?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*%\s*$")
_TEST_KEYS = ("description", "source", "tolerance", "frequency")


def read_table(path: Path, ids, *, label: str | None = None) -> ModalTest:
    """The frequency table in ``path`` as a :class:`~suv_mj.calibration.measured_modes.ModalTest` of kind ``frequencies``.

    Parameters
    ----------
    path : Path
        The TOML file.
    ids : sequence of str
        The model's mode ids (a key outside them is refused).
    label : str, optional
        How messages name the file (default: the path).

    Raises
    ------
    UpdateError
        Malformed TOML, an unknown key or mode id, a value that is not a positive number of Hz, no mode.
    """
    from ..util.io import read_text

    label = label or str(path)
    try:
        doc = tomllib.loads(read_text(path, label, UpdateError))
    except tomllib.TOMLDecodeError as exc:
        raise UpdateError(f"{label}: malformed TOML: {exc}") from None
    for key in doc:
        if key not in ("test", "modes"):
            raise UpdateError(f"{label}: {key}: unknown key (a frequency table has [test] and [modes])")
    head = doc.get("test", {})
    if not isinstance(head, dict):
        raise UpdateError(f"{label}: test: expected a table")
    for key in head:
        if key not in _TEST_KEYS:
            raise UpdateError(f"{label}: test.{key}: unknown key (expected one of {', '.join(_TEST_KEYS)})")
    source = head.get("source")
    if not isinstance(source, str) or not source.strip():
        raise UpdateError(f"{label}: test.source: missing (where the measured frequencies come from)")
    tolerance = 0.01
    if "tolerance" in head:
        raw = head["tolerance"]
        m = _PERCENT.match(raw) if isinstance(raw, str) else None
        if not m:
            raise UpdateError(f"{label}: test.tolerance: {raw!r} is not a percentage such as \"1 %\"")
        value = float(m.group(1))
        if not (math.isfinite(value) and 0 < value < 100):
            raise UpdateError(f"{label}: test.tolerance: {raw!r} must lie between 0 % and 100 % (a one-sigma "
                              "frequency uncertainty; 0 % would trust the numbers beyond their printed digits)")
        tolerance = value / 100
    kind = head.get("frequency", "damped")
    if kind not in FREQUENCY_KINDS:
        raise UpdateError(f"{label}: test.frequency: {kind!r} is not one of {', '.join(map(repr, FREQUENCY_KINDS))} "
                          "(damped: the poles |λ|/2π a test identifies; undamped: the natural frequencies of eq. 26)")
    table = doc.get("modes")
    if not isinstance(table, dict) or not table:
        raise UpdateError(f"{label}: modes: no measured mode (a [modes] table of \"<mode id>\" = "
                          "{ value = \"<f> Hz\" })")
    known = tuple(ids)
    modes = []
    for mode_id, leaf in _flatten(table):
        where = f"{label}: modes.{mode_id}"
        if mode_id not in known:
            raise UpdateError(f"{where}: unknown mode id (the model's: {', '.join(known)})")
        raw = leaf.get("value") if isinstance(leaf, dict) else leaf
        if isinstance(leaf, dict):
            extra = set(leaf) - {"value", "source"}
            if extra:
                raise UpdateError(f"{where}: {sorted(extra)[0]}: unknown key (expected value, source)")
        m = _HZ.match(raw) if isinstance(raw, str) else None
        if m is None:
            raise UpdateError(f"{where}: {raw!r} is not a frequency such as \"4.8 Hz\" (a number and the unit Hz)")
        f = float(m.group(1))
        if not (math.isfinite(f) and f > 0):
            raise UpdateError(f"{where}: must be positive and finite, got {raw!r}")
        modes.append(TestMode(mode_id, f, mode_id=mode_id))
    modes.sort(key=lambda t: t.frequency_hz)
    return ModalTest(label, "frequencies", tuple(modes), frequency_tolerance=tolerance,
                     notes=(f"source: {source.strip()}",), frequency=kind)


def _flatten(table: dict, prefix: str = ""):
    """(dotted mode id, leaf) pairs: an unquoted ``powertrain.bounce = ...`` is a nested table in TOML."""
    for key, leaf in table.items():
        name = f"{prefix}{key}"
        if isinstance(leaf, dict) and "value" not in leaf and leaf:
            yield from _flatten(leaf, f"{name}.")
        else:
            yield name, leaf
