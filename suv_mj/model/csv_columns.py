"""A table's columns from a CSV file beside the model file: ``file = { value = "<name>.csv", source = "..." }``.

The one reader of every tabulated leaf a file may keep apart (a pressure curve, a speed profile, a transient, a
supplier's dynamic-stiffness sheet): a header cell per column, ``<name> [<unit>]`` or ``<name> (<unit>)``, the
names those of the table's leaves in any order; ``#`` starts a comment line; each column is converted to SI and
checked against its leaf's descriptor, and its provenance reads ``<source> (file <name>.csv)``. A model written
back (:func:`suv_mj.model.dumps`) holds the values inline and loads to the same digest.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .errors import ModelError
from .schema import Num
from .units import check_number, to_si

__all__ = ["file_leaf", "read_columns"]

_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\]|\((.*)\))\s*$")


def file_leaf(raw: Any, where: str) -> tuple[str, str]:
    """(file name, source) of a ``file`` leaf ``{ value = "<name>.csv", source = "..." }``, or a one-line refusal."""
    if not isinstance(raw, dict) or set(raw) != {"value", "source"} or not isinstance(raw["value"], str) \
            or not raw["value"].strip() or not isinstance(raw["source"], str) or not raw["source"].strip():
        raise ModelError(f"{where}: expected {{ value = \"<name>.csv\", source = \"...\" }} (a CSV file beside the "
                         "model file; every number needs a provenance)")
    return raw["value"].strip(), raw["source"].strip()


def read_columns(name: str, folder: Path | None, where: str, columns: Mapping[str, Num], source: str,
                 optional: Sequence[str] = ()) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """The CSV file ``name`` (relative to ``folder``, the model file's; default the working folder) as checked SI
    arrays by leaf, and their provenance.

    ``columns``: leaf → descriptor; every one must be in the header but those of ``optional``. ``where``: the key
    of the ``file`` leaf, for the messages.
    """
    from ..util.io import read_text

    path = Path(name) if Path(name).is_absolute() or folder is None else Path(folder) / name
    label = f"{where}: {name}"
    text = read_text(path, label, ModelError)
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ModelError(f"{label}: no header line")
    number, head = lines[0]
    wanted = ", ".join(f"{c} [unit]" for c in columns)
    units: dict[str, str] = {}
    for cell in head.split(","):
        m = _HEADER.match(cell)
        if not m:
            raise ModelError(f"{label}: line {number}: column {cell.strip()!r} is not '<name> [<unit>]' (the "
                             f"columns: {wanted})")
        if m.group(1) not in columns:
            raise ModelError(f"{label}: line {number}: unknown column {m.group(1)!r} (the columns: {wanted})")
        if m.group(1) in units:
            raise ModelError(f"{label}: line {number}: column {m.group(1)!r} is given twice")
        unit = (m.group(2) if m.group(2) is not None else m.group(3)).strip()
        units[m.group(1)] = "" if unit == "1" else unit
    missing = [c for c in columns if c not in units and c not in optional]
    if missing:
        raise ModelError(f"{label}: line {number}: no column {missing[0]!r} (the columns: {wanted})")
    rows = []
    for number, line in lines[1:]:
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != len(units):
            raise ModelError(f"{label}: line {number}: {len(cells)} values for {len(units)} columns")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise ModelError(f"{label}: line {number}: {line.strip()!r} is not numbers") from None
    if len(rows) < 2:
        raise ModelError(f"{label}: expected a header line and at least two rows of numbers")
    data = np.array(rows, dtype=float)
    values, prov = {}, {}
    for j, (leaf, unit) in enumerate(units.items()):
        spec = columns[leaf]
        values[leaf] = check_number(to_si(data[:, j], unit, spec, f"{label}: column {leaf}"), spec,
                                    f"{label}: column {leaf}")
        prov[leaf] = f"{source} (file {name})"
    return values, prov
