"""Read a connector group's characteristic sub-tables and the ``[static]`` table into the model's leaves.

A connector table ``[<group>]`` may hold one sub-table of :data:`~suv_mj.model.schema.CHARACTERISTICS`
(``dynamic_stiffness``, ``hydromount``, ``force_curve``); each of its numbers is a leaf ``<group>.<table>.<leaf>``
with its unit and provenance, as every number of the file. A table's columns (``frequency``, ``magnitude``,
``loss_angle``) and a curve's points (``deflection``, ``force``) are array leaves, given inline or read from a CSV
file beside the model file (``file = "mount.csv"`` with ``source = "..."``): its header names each column with its
unit in brackets (``frequency [Hz], magnitude [N/mm], loss_angle [deg]``), ``#`` starts a comment line, and every
value read gets the provenance ``<source> (<file>)``. The leaves read from a file are the same leaves as inline
ones: a model written back (:func:`suv_mj.model.toml_writer.dumps`) holds them inline and loads to the same digest.

``[static]`` holds ``gravity`` (true or false), ``g`` (required with gravity on) and ``mean_torque`` (N·m on a
rotation drive, N on a translation; default 0). Bad input raises :class:`~suv_mj.model.errors.ModelError` with one
line naming the file and the key.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ModelError
from .schema import CHARACTERISTICS, STATIC, Flag, Num, Str, spec_for
from .units import check_number, parse_leaf, to_si

__all__ = ["COLUMNS", "parse_characteristics", "parse_static", "split_characteristics"]

#: The columns a table's CSV file holds, by characteristic (every one required, any order).
COLUMNS = {"dynamic_stiffness": ("frequency", "magnitude", "loss_angle"), "force_curve": ("deflection", "force")}
#: The leaves each characteristic requires (given inline or, for a table, through ``file``).
REQUIRED = {"dynamic_stiffness": COLUMNS["dynamic_stiffness"], "force_curve": COLUMNS["force_curve"],
            "hydromount": ("rubber_stiffness", "rubber_damping", "chamber_stiffness", "bellows_stiffness",
                           "fluid_mass", "track_damping")}
_HEADER = re.compile(r"^\s*([a-z_]+)\s*\[(.*)\]\s*$")


def split_characteristics(table: Any) -> tuple[Any, dict]:
    """A connector table without its characteristic sub-tables, and those sub-tables by name."""
    if not isinstance(table, dict):
        return table, {}
    subs = {k: v for k, v in table.items() if k in CHARACTERISTICS}
    return {k: v for k, v in table.items() if k not in subs}, subs


def parse_characteristics(subs: dict, prefix: str, where: str, values: dict, prov: dict) -> None:
    """Each characteristic sub-table of the connector group ``prefix`` into ``values`` and ``prov``."""
    for name, table in subs.items():
        p = f"{prefix}.{name}"
        if not isinstance(table, dict):
            raise ModelError(f"{where}: {p}: expected a table [{p}]")
        spec = CHARACTERISTICS[name]
        table = dict(table)
        if "file" in table or "source" in table:
            if name not in COLUMNS:
                key = "file" if "file" in table else "source"
                raise ModelError(f"{where}: {p}.{key}: unknown key (a hydromount's parameters are given inline)")
            _read_file(table, name, p, where, values, prov)
        for key, raw in table.items():
            if key not in spec:
                known = ", ".join([*spec, *(("file", "source") if name in COLUMNS else ())])
                raise ModelError(f"{where}: {p}.{key}: unknown key (known: {known})")
            values[f"{p}.{key}"], prov[f"{p}.{key}"] = parse_leaf(raw, spec[key], f"{where}: {p}.{key}")
        for key in REQUIRED[name]:
            if f"{p}.{key}" not in values:
                how = f" (inline, or the columns of a CSV file: file = \"<name>.csv\")" if name in COLUMNS else ""
                raise ModelError(f"{where}: {p}.{key}: missing{how}")


def _read_file(table: dict, name: str, p: str, where: str, values: dict, prov: dict) -> None:
    """``file`` (a CSV beside the model file) and ``source`` of table ``p``: its columns into the leaves."""
    from ..util.io import read_text

    file, source = table.pop("file", None), table.pop("source", None)
    if not isinstance(file, str) or not file.strip():
        raise ModelError(f"{where}: {p}.file: expected the name of a CSV file beside the model file"
                         + (" (source is given)" if file is None else ""))
    if not isinstance(source, str) or not source.strip():
        raise ModelError(f"{where}: {p}.source: missing (the provenance of the numbers in {file})")
    given = [c for c in COLUMNS[name] if c in table]
    if given:
        raise ModelError(f"{where}: {p}.{given[0]}: give the columns inline or in file = \"{file}\", not both")
    base = Path(where).parent if where and not where.startswith("<") else Path(".")
    path = base / file
    text = read_text(path, f"{where}: {p}.file", ModelError)
    label = f"{where}: {p}.file: {file}"
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ModelError(f"{label}: no header line")
    header = [c.strip() for c in lines[0][1].split(",")]
    units = {}
    for cell in header:
        m = _HEADER.match(cell)
        if not m:
            raise ModelError(f"{label}: line {lines[0][0]}: column {cell!r} is not '<name> [<unit>]' "
                             f"(the columns: {', '.join(f'{c} [unit]' for c in COLUMNS[name])})")
        if m.group(1) not in COLUMNS[name]:
            raise ModelError(f"{label}: line {lines[0][0]}: unknown column {m.group(1)!r} (the columns: "
                             f"{', '.join(COLUMNS[name])})")
        if m.group(1) in units:
            raise ModelError(f"{label}: line {lines[0][0]}: column {m.group(1)!r} is given twice")
        units[m.group(1)] = m.group(2).strip()
    missing = [c for c in COLUMNS[name] if c not in units]
    if missing:
        raise ModelError(f"{label}: line {lines[0][0]}: no column {missing[0]!r}")
    rows = []
    for number, line in lines[1:]:
        cells = [c.strip() for c in line.split(",")]
        if len(cells) != len(header):
            raise ModelError(f"{label}: line {number}: {len(cells)} values for {len(header)} columns")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise ModelError(f"{label}: line {number}: {line.strip()!r} is not numbers") from None
    if not rows:
        raise ModelError(f"{label}: no rows after the header")
    data = np.array(rows, dtype=float)
    for j, column in enumerate(c.split("[")[0].strip() for c in header):
        spec = CHARACTERISTICS[name][column]
        key = f"{p}.{column}"
        si = to_si(data[:, j], units[column], spec, f"{label}: column {column}")
        values[key] = check_number(si, spec, f"{where}: {key} (from {file})")
        prov[key] = f"{source} ({file})"


def parse_static(table: Any, where: str, values: dict, prov: dict) -> None:
    """``[static]`` into ``values`` and ``prov`` (after ``[excitation]``: the mean torque's unit follows the drive)."""
    if not isinstance(table, dict):
        raise ModelError(f"{where}: static: expected a table")
    for key in table:
        if key not in STATIC:
            raise ModelError(f"{where}: static.{key}: unknown key (known: {', '.join(STATIC)})")
    if "gravity" not in table:
        raise ModelError(f"{where}: static.gravity: missing (true: the static equilibrium under gravity, with g; "
                         "false: under the mean drive torque alone)")
    for key, raw in table.items():
        spec = spec_for(f"static.{key}", values)
        if isinstance(spec, Flag):
            if not isinstance(raw, bool):
                raise ModelError(f"{where}: static.{key}: expected true or false, got {raw!r}")
            values[f"static.{key}"], prov[f"static.{key}"] = raw, "file"
        elif isinstance(spec, (Num, Str)):
            values[f"static.{key}"], prov[f"static.{key}"] = parse_leaf(raw, spec, f"{where}: static.{key}")
    if table["gravity"] and "static.g" not in values:
        raise ModelError(f"{where}: static.g: missing (gravity = true needs g, e.g. "
                         "g = { value = \"9.81 m/s^2\", source = \"...\" })")
