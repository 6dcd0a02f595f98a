"""The model file rewritten with calibrated values: only the calibrated lines change, each with its new source."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Sequence

import numpy as np

from ..model import Model, ModelError
from ..model.schema1 import canonical_key
from ..util.numbers import significant
from .geometry import apply
from .spec import Calibration, CalibrationFileError

__all__ = ["check_rewritable", "write_calibrated"]

_HEADER = re.compile(r"^\[([^\]]+)\]\s*$")
_LEAF = re.compile(r"^(\w+) = \{ value = (.*), unit = \"([^\"]*)\", source = \"([^\"]*)\" \}\s*$")


def _format_array(a: np.ndarray) -> str:
    if a.ndim == 0:
        return significant(float(a), 6)
    return "[" + ", ".join(_format_array(r) for r in a) + "]"


def _rewrite(text: str, calibrated: Model, calib: Calibration, label: str) -> tuple[str, set, dict]:
    """``text`` with each fitted key's line rewritten from ``calibrated``; the keys whose line was found; and the
    keys whose unit is neither m nor dimensionless (their lines left as they are), with that unit."""
    keys = sorted({p.key for p in calib.fitted})
    lines = text.splitlines(keepends=True)
    table, found, units = "", set(), {}
    for i, line in enumerate(lines):
        header = _HEADER.match(line)
        if header:
            table = header.group(1)
            continue
        m = _LEAF.match(line)
        key = canonical_key(f"{table}.{m.group(1)}") if m else ""  # a schema-1 file's [floor_joints.c1] too
        if key not in keys:
            continue
        found.add(key)
        if m.group(3) not in ("m", ""):
            units[key] = m.group(3)
            continue
        names = ", ".join(p.name for p in calib.fitted if p.key == key)
        value = np.asarray(calibrated.values[key], dtype=float)
        lines[i] = (f'{m.group(1)} = {{ value = {_format_array(value)}, unit = "{m.group(3)}", '
                    f'source = "{label} ({Path(calib.source).name}: {names})" }}\n')
    return "".join(lines), found, units


def write_calibrated(model_path: str | Path, model: Model, result, label: str = "calibrated") -> str:
    """The model file's text with each calibrated leaf rewritten (value and ``source = "<label> ..."``).

    Only the lines of the calibrated keys change; comments and everything else stay as they are. ``result`` is a
    :class:`~suv_mj.calibration.fit.CalibrationResult` (its ``calibration`` and ``x`` are used).
    """
    calib = result.calibration
    text, _, units = _rewrite(Path(model_path).read_text(encoding="utf-8"), apply(model, calib.fitted, result.x),
                              calib, label)
    for key, unit in units.items():
        raise ModelError(f"{model_path}: {key}: calibrated values are written in m or dimensionless, not {unit!r}")
    return text


def check_rewritable(model_path: str | Path, model: Model, calib: Calibration, x: Sequence[float] | None = None) -> None:
    """Before a fit: every fitted key has one line ``leaf = { value = ..., unit = "m", source = ... }`` in the
    model file to rewrite, in m or dimensionless (otherwise the fit's result could not be written back).

    Raises
    ------
    CalibrationFileError
        Naming the calibration file, the parameter and its key.
    """
    x = calib.prior() if x is None else x
    _, found, units = _rewrite(Path(model_path).read_text(encoding="utf-8"), apply(model, calib.fitted, x), calib,
                               "calibrated")
    for i, p in enumerate(calib.parameters):
        if p.fit and p.key not in found:
            raise CalibrationFileError(f"{calib.source}: parameter[{i}] ({p.name}).key: {p.key} has no one-line "
                                       f"'value = ..., unit = ..., source = ...' table in {model_path} to rewrite")
        if p.fit and p.key in units:
            raise CalibrationFileError(f"{calib.source}: parameter[{i}] ({p.name}).key: {p.key} is in "
                                       f"{units[p.key]!r} in {model_path}; calibrated values are written in m or "
                                       "dimensionless (set fit = false to sample it only)")
