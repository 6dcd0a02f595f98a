"""Read the excitation's sub-tables and the transients of a model file: ``[excitation.components.<name>]``,
``[excitation.engine]`` with its ``balance_shafts.<name>`` and ``pressure``, ``[excitation.speed]`` and
``[transients.<name>]``, each leaf with its unit and provenance (docs/model-file.md, "The engine").

A table given as a CSV file beside the model file (``file = { value = "idle_pressure.csv", source = "..." }``) is
read into the same array leaves as a table typed into the file: its header names each column's unit in
parentheses (``crank angle (deg),pressure (bar)``). A file without these tables keeps its meaning exactly: nothing
is added to its values.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping

from .errors import ModelError
from .schema import AMPLITUDE, BALANCE_SHAFT, COMPONENT, ENGINE, PRESSURE, SPEED, TRANSIENT, TRANSIENT_NAME
from .structure import TRANSLATIONS
from .csv_columns import file_leaf, read_columns
from .units import parse_leaf

__all__ = ["DRIVE_TABLES", "ORDER_KEYS", "optional_keys", "parse", "parse_transients"]

#: The sub-tables of ``[excitation]`` (issue 34); ``engine`` or ``components`` make the excitation the orders'.
DRIVE_TABLES = ("components", "engine", "speed")
#: The optional ``[excitation]`` leaves that only a file with components or an engine may give.
ORDER_KEYS = ("max_order", "steps_per_order_period")
#: The leaves each table must have (the others are optional, with the defaults docs/model-file.md gives).
_REQUIRED = {"component": ("coordinate", "order", "amplitude"),
             "engine": ("cylinders", "firing_order", "crank_centre", "crank_axis", "cylinder_axis"),
             "balance_shaft": ("order",), "transient": ("time", "speed")}


def optional_keys(table: Mapping[str, Any], subs: Mapping[str, Any], optional: tuple[str, ...], where: str
                  ) -> tuple[str, ...]:
    """The optional leaves of ``[excitation]`` given its sub-tables ``subs``: with an engine or components the
    drive is theirs (``amplitude`` is refused, eq. 6's inputs are optional: the engine's fallbacks)."""
    from .schema import GAS_TORQUE_KEYS

    orders = "engine" in subs or "components" in subs
    if not orders:
        for key in ORDER_KEYS:
            if key in table:
                raise ModelError(f"{where}: excitation.{key}: only with [excitation.engine] or "
                                 "[excitation.components.<name>] (the orders it bounds)")
        if "speed" in subs:
            raise ModelError(f"{where}: excitation.speed: the crank's speed drives an engine: declare "
                             "[excitation.engine] too")
        return (*optional, *ORDER_KEYS)
    if "amplitude" in table:
        raise ModelError(f"{where}: excitation.amplitude: with [excitation.engine] or components the drive is "
                         "theirs; remove excitation.amplitude (eq. 6's inputs may stay: the engine's fallbacks)")
    return (*GAS_TORQUE_KEYS, "amplitude", *ORDER_KEYS)


def _walk(table: Any, schema: Mapping[str, Any], prefix: str, where: str, values: dict, prov: dict,
          required: Iterable[str] = ()) -> None:
    if not isinstance(table, dict):
        raise ModelError(f"{where}: {prefix}: expected a table")
    for key in table:
        if key not in schema:
            raise ModelError(f"{where}: {prefix}.{key}: unknown key (known: {', '.join(schema)})")
    for key in required:
        if key not in table:
            raise ModelError(f"{where}: {prefix}.{key}: missing")
    for key, raw in table.items():
        values[f"{prefix}.{key}"], prov[f"{prefix}.{key}"] = parse_leaf(raw, schema[key], f"{where}: {prefix}.{key}")


def _named(table: Any, prefix: str, where: str) -> dict:
    if not isinstance(table, dict) or not all(isinstance(v, dict) for v in table.values()):
        raise ModelError(f"{where}: {prefix}: expected named tables [{prefix}.<name>]")
    for name in table:
        if not TRANSIENT_NAME.match(name):
            raise ModelError(f"{where}: {prefix}.{name}: a name is a letter, then letters, digits, _ and -")
    return table


def parse(subs: Mapping[str, Any], where: str, values: dict, prov: dict, folder: Path | None) -> None:
    """The sub-tables ``subs`` of ``[excitation]`` (:data:`DRIVE_TABLES`) into ``values`` and ``prov``."""
    for name, raw in _named(subs.get("components", {}), "excitation.components", where).items():
        p = f"excitation.components.{name}"
        coordinate = raw.get("coordinate")
        axis = coordinate.rpartition(".")[2] if isinstance(coordinate, str) else ""
        schema = {**COMPONENT, "amplitude": AMPLITUDE["translation" if axis in TRANSLATIONS else "rotation"]}
        _walk(raw, schema, p, where, values, prov, _REQUIRED["component"])
    if "engine" in subs:
        engine = subs["engine"]
        if not isinstance(engine, dict):
            raise ModelError(f"{where}: excitation.engine: expected a table")
        leaves = {k: v for k, v in engine.items() if k not in ("balance_shafts", "pressure")}
        _walk(leaves, ENGINE, "excitation.engine", where, values, prov, _REQUIRED["engine"])
        for name, raw in _named(engine.get("balance_shafts", {}), "excitation.engine.balance_shafts", where).items():
            _walk(raw, BALANCE_SHAFT, f"excitation.engine.balance_shafts.{name}", where, values, prov,
                  _REQUIRED["balance_shaft"])
        if "pressure" in engine:
            _walk_file(engine["pressure"], PRESSURE, "excitation.engine.pressure", ("angle", "pressure"), where,
                       values, prov, folder)
    if "speed" in subs:
        _walk_file(subs["speed"], SPEED, "excitation.speed", ("time", "speed"), where, values, prov, folder)


def parse_transients(table: Any, where: str, values: dict, prov: dict, folder: Path | None) -> None:
    """``[transients.<name>]``: the speed–time and torque–time profiles, typed in or as a CSV file."""
    for name, raw in _named(table, "transients", where).items():
        p = f"transients.{name}"
        _walk_file(raw, TRANSIENT, p, ("time", "speed", "torque"), where, values, prov, folder,
                   _REQUIRED["transient"])


def _walk_file(table: Any, schema: Mapping[str, Any], prefix: str, columns: tuple[str, ...], where: str,
               values: dict, prov: dict, folder: Path | None, required: Iterable[str] = ()) -> None:
    """A table whose array leaves ``columns`` may come from ``file`` (a CSV beside the model file)."""
    if not isinstance(table, dict):
        raise ModelError(f"{where}: {prefix}: expected a table")
    if "file" not in table:
        _walk(table, schema, prefix, where, values, prov, required)
        return
    given = [c for c in columns if c in table]
    if given:
        raise ModelError(f"{where}: {prefix}.file: give the table in the file or in {prefix}.{given[0]}, not both")
    name, source = file_leaf(table["file"], f"{where}: {prefix}.file")
    want = [c for c in columns if c != "torque" or prefix.startswith("transients.")]
    read, sources = read_columns(name, folder, f"{where}: {prefix}.file", {c: schema[c] for c in want}, source,
                                 optional=[c for c in want if c == "torque"])
    for c, v in read.items():
        values[f"{prefix}.{c}"] = v
        prov[f"{prefix}.{c}"] = sources[c]
    rest = {k: v for k, v in table.items() if k != "file"}
    _walk(rest, schema, prefix, where, values, prov, [k for k in required if k not in read])
