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

from pathlib import Path
from typing import Any


from .errors import ModelError
from .schema import CHARACTERISTICS, STATIC, Flag, Num, Str, spec_for
from .csv_columns import file_leaf, read_columns
from .units import parse_leaf

__all__ = ["COLUMNS", "parse_characteristics", "parse_static", "split_characteristics"]

#: The columns a table's CSV file holds, by characteristic (every one required, any order).
COLUMNS = {"dynamic_stiffness": ("frequency", "magnitude", "loss_angle"), "force_curve": ("deflection", "force")}
#: The leaves each characteristic requires (given inline or, for a table, through ``file``).
REQUIRED = {"dynamic_stiffness": COLUMNS["dynamic_stiffness"], "force_curve": COLUMNS["force_curve"],
            "hydromount": ("rubber_stiffness", "rubber_damping", "chamber_stiffness", "bellows_stiffness",
                           "fluid_mass", "track_damping")}


def split_characteristics(table: Any) -> tuple[Any, dict]:
    """A connector table without its characteristic sub-tables, and those sub-tables by name."""
    if not isinstance(table, dict):
        return table, {}
    subs = {k: v for k, v in table.items() if k in CHARACTERISTICS}
    return {k: v for k, v in table.items() if k not in subs}, subs


def parse_characteristics(subs: dict, prefix: str, where: str, values: dict, prov: dict,
                          folder: Path | None = None) -> None:
    """Each characteristic sub-table of the connector group ``prefix`` into ``values`` and ``prov`` (a table's
    ``file`` read from ``folder``, the model file's)."""
    for name, table in subs.items():
        p = f"{prefix}.{name}"
        if not isinstance(table, dict):
            raise ModelError(f"{where}: {p}: expected a table [{p}]")
        spec = CHARACTERISTICS[name]
        table = dict(table)
        if "file" in table:
            if name not in COLUMNS:
                raise ModelError(f"{where}: {p}.file: unknown key (a hydromount's parameters are given inline)")
            _read_file(table, name, p, where, values, prov, folder)
        for key, raw in table.items():
            if key not in spec:
                known = ", ".join([*spec, *(("file", "source") if name in COLUMNS else ())])
                raise ModelError(f"{where}: {p}.{key}: unknown key (known: {known})")
            values[f"{p}.{key}"], prov[f"{p}.{key}"] = parse_leaf(raw, spec[key], f"{where}: {p}.{key}")
        for key in REQUIRED[name]:
            if f"{p}.{key}" not in values:
                how = f" (inline, or the columns of a CSV file: file = \"<name>.csv\")" if name in COLUMNS else ""
                raise ModelError(f"{where}: {p}.{key}: missing{how}")


def _read_file(table: dict, name: str, p: str, where: str, values: dict, prov: dict, folder: Path | None) -> None:
    """``file = { value = "<name>.csv", source = "..." }`` of table ``p``: its columns into the leaves
    (:func:`suv_mj.model.csv_columns.read_columns`)."""
    file, source = file_leaf(table.pop("file"), f"{where}: {p}.file")
    given = [c for c in COLUMNS[name] if c in table]
    if given:
        raise ModelError(f"{where}: {p}.{given[0]}: give the columns inline or in file = {{ value = \"{file}\", "
                         "... }, not both")
    read, sources = read_columns(file, folder, f"{where}: {p}.file", {c: CHARACTERISTICS[name][c] for c in COLUMNS[name]},
                                 source)
    for column, v in read.items():
        values[f"{p}.{column}"], prov[f"{p}.{column}"] = v, sources[column]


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
