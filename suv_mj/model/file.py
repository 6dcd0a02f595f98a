"""Read the model file: TOML with units and provenance in, an immutable SI `Model` out.

The model file (``models/suv_idle.toml``, schema 2; docs/model-file.md lists every key) is the single source of
truth: it declares the bodies with their motions, the joints, the connectors, the drive, the design variables and
every number. Every numeric leaf is ``{ value = "<number> <unit>", source = "..." }`` or
``{ value = [...], unit = "...", source = "..." }``; this module walks the document against the schema
(:mod:`~suv_mj.model.schema`), converts each leaf to SI (:mod:`~suv_mj.model.units`) and builds the model
(:func:`suv_mj.model.model.build`: geometry, parts and their checks). A schema-1 file is converted on load
(:mod:`~suv_mj.model.schema1`).
"""

from __future__ import annotations

import functools
import json
import math
import pickle
import tomllib
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Mapping

from . import drive_tables, plausibility, schema1, shipped
from .characteristic_file import parse_characteristics, parse_static, split_characteristics
from .drive_tables import DRIVE_TABLES
from .errors import ModelError
from .model import Model, build
from .params import Override
from .parts import DesignVariable, ModeHint, NamedDesign, Study
from .schema import (ADDED_MASS, AMPLITUDE, BODY, CONNECTOR, DECISION_KEYS, DESIGN_BOUNDS, DESIGN_NAME, DESIGN_RATIO,
                     EXCITATION, GAS_TORQUE_KEYS, HINGE, HINT_KEYS, JOINT, MODE_NAME, SCHEMA, SECTION_SPECS,
                     SECTIONS, Names)
from .structure import AXES, GROUND, ROTATIONS, TRANSLATIONS
from .units import parse_leaf, parse_names

__all__ = ["DEFAULT_MODEL_PATH", "load", "loads"]

DEFAULT_MODEL_PATH = shipped.models_dir() / f"{shipped.DEFAULT_NAME}.toml"  # package data, or the checkout's models/


def _walk_table(table: Any, schema: Mapping[str, Any], prefix: str, where: str,
                values: dict, prov: dict, optional: Iterable[str] = ()) -> None:
    if not isinstance(table, dict):
        raise ModelError(f"{where}: {prefix}: expected a table")
    for key in table:
        if key not in schema:
            raise ModelError(f"{where}: {prefix}.{key}: unknown key")
    for key, spec in schema.items():
        if key not in table:
            if key in optional:
                continue
            raise ModelError(f"{where}: {prefix}.{key}: missing")
        if isinstance(spec, Names):
            values[f"{prefix}.{key}"], source = parse_names(table[key], spec, f"{where}: {prefix}.{key}"), "file"
        else:
            values[f"{prefix}.{key}"], source = parse_leaf(table[key], spec, f"{where}: {prefix}.{key}")
        prov[f"{prefix}.{key}"] = source


def _walk_connector(table: Any, prefix: str, where: str, values: dict, prov: dict, folder: Path | None) -> None:
    """A connector table: its leaves, then its characteristic sub-tables (:mod:`~suv_mj.model.characteristic_file`;
    a data sheet's CSV read from ``folder``)."""
    plain, subs = split_characteristics(table)
    _walk_table(plain, CONNECTOR, prefix, where, values, prov)
    parse_characteristics(subs, prefix, where, values, prov, folder)


def _is_connector(key: str, v: Any) -> bool:
    """A sub-table of a body or group that is not one of its leaves: a connector table (its ``kind`` checked)."""
    return isinstance(v, dict) and key not in BODY and "value" not in v


def _classify(doc: dict, where: str) -> tuple[list[str], list[str]]:
    """The top-level tables that are bodies (they have body keys) and connector groups (tables of connectors)."""
    bodies, groups = [], []
    for key, v in doc.items():
        if key in SECTIONS:
            continue
        if key == GROUND:
            raise ModelError(f"{where}: {key}: 'ground' names the fixed world; a body needs another name")
        if isinstance(v, dict) and any(k in BODY for k in v):
            bodies.append(key)
        elif isinstance(v, dict) and v and all(_is_connector(k, x) for k, x in v.items()) and any(
                "kind" in x for x in v.values()):
            groups.append(key)
        else:
            raise ModelError(f"{where}: {key}: unknown key (a body table has dofs, mass, inertia, com, size and "
                             "measurement_points; a connector group holds connector tables with a kind)")
    if not bodies:
        raise ModelError(f"{where}: the file declares no body (a table with dofs, mass, inertia, com, size, "
                         "measurement_points)")
    return bodies, groups


def _parse_excitation(table: Any, where: str, values: dict, prov: dict, folder: Path | None = None) -> None:
    if not isinstance(table, dict):
        raise ModelError(f"{where}: excitation: expected a table")
    if "drive" not in table:
        raise ModelError(f"{where}: excitation.drive: missing (the coordinate the excitation acts on, "
                         "<body>.<axis>: \"engine.ry\" for the pitch of a body named engine)")
    subs = {k: table[k] for k in DRIVE_TABLES if k in table}
    table = {k: v for k, v in table.items() if k not in subs}
    schema = dict(EXCITATION)
    drive = table["drive"]
    axis = drive.rpartition(".")[2] if isinstance(drive, str) else ""
    schema["amplitude"] = AMPLITUDE["translation" if axis in TRANSLATIONS else "rotation"]
    optional = drive_tables.optional_keys(table, subs, GAS_TORQUE_KEYS if "amplitude" in table else ("amplitude",),
                                          where)
    given = [k for k in GAS_TORQUE_KEYS if k in table]
    if "amplitude" in table and given:
        raise ModelError(f"{where}: excitation.amplitude: give either the amplitude or the gas-torque inputs of "
                         f"eq. 6 ({', '.join(GAS_TORQUE_KEYS)}), not both (excitation.{given[0]} is given too)")
    _walk_table(table, schema, "excitation", where, values, prov, optional)
    drive_tables.parse(subs, where, values, prov, folder)


def _parse_joints(table: Any, bodies: list[str], where: str, values: dict, prov: dict) -> None:
    if not isinstance(table, dict):
        raise ModelError(f"{where}: joints: expected tables [joints.<name>]")
    for key, j in table.items():
        p = f"joints.{key}"
        if not isinstance(j, dict):
            raise ModelError(f"{where}: {p}: expected a table with parent, child, point and its hinges")
        hinges = [a for a in j if isinstance(j[a], dict) and "value" not in j[a]]
        for a in hinges:
            if a not in ROTATIONS:
                raise ModelError(f"{where}: {p}.{a}: a joint frees rotations only: its hinge tables are "
                                 f"{', '.join(ROTATIONS)}" + (" (the joint point keeps parent and child together)"
                                                              if a in TRANSLATIONS else ""))
        _walk_table({k: v for k, v in j.items() if k not in hinges}, JOINT, p, where, values, prov)
        if not hinges:
            raise ModelError(f"{where}: {p}: frees no rotation: give at least one hinge table "
                             f"[{p}.rx], [{p}.ry] or [{p}.rz] with its stiffness and damping")
        for a in ROTATIONS:  # in axis order, as the child's coordinates
            if a in hinges:
                _walk_table(j[a], HINGE, f"{p}.{a}", where, values, prov)


def _parse_design(table: Any, where: str) -> tuple[list, dict, dict]:
    """``[design]``: ``variables`` (key → bounds as ratios to present) and ``added_mass`` (body → blocks, kg)."""
    if not isinstance(table, dict):
        raise ModelError(f"{where}: design: expected a table")
    for key in table:
        if key not in ("variables", "added_mass"):
            raise ModelError(f"{where}: design.{key}: unknown key (known: variables, added_mass)")
    variables, added, added_source = [], {}, {}
    for key, raw in _table(table.get("variables", {}), "design.variables", where).items():
        bounds, source = parse_leaf(raw, DESIGN_BOUNDS, f"{where}: design.variables.{key}")
        if not bounds[0] < bounds[1]:
            raise ModelError(f"{where}: design.variables.{key}: the bounds {bounds.tolist()} must rise (lower < upper, "
                             "ratios to present)")
        variables.append(DesignVariable(key, float(bounds[0]), float(bounds[1]), source))
    for body, raw in _table(table.get("added_mass", {}), "design.added_mass", where).items():
        blocks, source = parse_leaf(raw, ADDED_MASS, f"{where}: design.added_mass.{body}")
        added[body], added_source[body] = tuple(float(x) for x in blocks), source
    return variables, added, added_source


def _parse_designs(table: Any, where: str) -> dict[str, NamedDesign]:
    """``[designs.<name>]``: ``description`` and key → ``{ value = factor, unit = "", source = ... }``."""
    out = {}
    for name, raw in _table(table, "designs", where).items():
        p = f"designs.{name}"
        if not DESIGN_NAME.match(name):
            raise ModelError(f"{where}: {p}: a design name is a letter, then letters, digits, _ and -")
        raw = _table(raw, p, where)
        description = raw.get("description", "")
        if not isinstance(description, str):
            raise ModelError(f"{where}: {p}.description: expected a string")
        ratios, sources = {}, {}
        for key, leaf in raw.items():
            if key == "description":
                continue
            ratios[key], sources[key] = _design_ratio(leaf, f"{where}: {p}.{key}")
        if not ratios:
            raise ModelError(f"{where}: {p}: changes nothing: give factors on present values, "
                             "\"<key>\" = { value = 1.2, unit = \"\", source = \"...\" }")
        out[name] = NamedDesign(name, MappingProxyType(ratios), MappingProxyType(sources), description)
    return out


def _design_ratio(raw: Any, where: str) -> tuple[float, str]:
    """One factor of a named design: ``{ value = <number>, unit = "", source = ... }``, the number exact as written
    (no unit parsing), positive and finite."""
    if not isinstance(raw, dict) or set(raw) - {"value", "unit", "source"} or "value" not in raw:
        raise ModelError(f"{where}: expected {{ value = <factor>, unit = \"\", source = ... }}")
    v, unit, source = raw["value"], raw.get("unit", ""), raw.get("source")
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ModelError(f"{where}: value must be a finite number (a factor on the present value)")
    if unit != "":
        raise ModelError(f"{where}: unit must be \"\" (a factor on the present value is dimensionless)")
    if not isinstance(source, str) or not source.strip():
        raise ModelError(f"{where}: missing 'source' (every number needs a provenance)")
    if not DESIGN_RATIO.lo <= v <= DESIGN_RATIO.hi:
        raise ModelError(f"{where}: {v!r} is outside {DESIGN_RATIO.lo:g}-{DESIGN_RATIO.hi:g} (a factor on the "
                         "present value)")
    return float(v), source


def _table(v: Any, prefix: str, where: str) -> dict:
    if not isinstance(v, dict):
        raise ModelError(f"{where}: {prefix}: expected a table")
    return v


def _parse_hints(table: Any, where: str) -> list[ModeHint]:
    """``[mode_names]``: mode name → ``{ kinetic = ..., strain = ..., pattern = [...], order = n }``."""
    out = []
    for name, raw in _table(table, "mode_names", where).items():
        p = f"mode_names.{name}"
        if not MODE_NAME.match(name):
            raise ModelError(f"{where}: {p}: a mode name is words of letters, digits and _ joined by dots")
        if not isinstance(raw, dict):
            raise ModelError(f"{where}: {p}: expected {{ kinetic = ... }} or {{ strain = ... }}")
        for key in raw:
            if key not in HINT_KEYS:
                raise ModelError(f"{where}: {p}.{key}: unknown key (known: {', '.join(HINT_KEYS)})")
        if ("kinetic" in raw) == ("strain" in raw):
            raise ModelError(f"{where}: {p}: give one of kinetic (body coordinates) or strain (joint hinges, "
                             "connector groups)")
        kind = "kinetic" if "kinetic" in raw else "strain"
        targets = raw[kind] if isinstance(raw[kind], list) else [raw[kind]]
        if not targets or not all(isinstance(t, str) for t in targets):
            raise ModelError(f"{where}: {p}.{kind}: expected a name or a list of names")
        pattern = raw.get("pattern", [])
        if kind == "kinetic" and pattern:
            raise ModelError(f"{where}: {p}.pattern: a pattern goes with strain in connector groups")
        if not isinstance(pattern, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                    and math.isfinite(x) for x in pattern):
            raise ModelError(f"{where}: {p}.pattern: expected a list of numbers (one sign per connector instance)")
        _check_signs(pattern, f"{where}: {p}.pattern")
        order = raw.get("order", 1)
        if isinstance(order, bool) or not isinstance(order, int) or order < 1:
            raise ModelError(f"{where}: {p}.order: expected a whole number of at least 1")
        out.append(ModeHint(name, tuple(targets) if kind == "kinetic" else (),
                            tuple(targets) if kind == "strain" else (), tuple(float(x) for x in pattern), order))
    return out


def _check_signs(pattern: list, where: str) -> None:
    """A deflection pattern is one sign per connector instance: each entry 1 or -1 (a 0 or a weight has no
    direction to project a mode on)."""
    for i, x in enumerate(pattern):
        if x not in (1, -1):
            raise ModelError(f"{where}[{i}]: {x!r}; a pattern holds signs, 1 or -1, one per connector instance")


def _parse_tree(doc: dict, where: str, folder: Path | None = None) -> tuple[dict, dict, dict, Study]:
    values: dict[str, Any] = {}
    prov: dict[str, str] = {}
    meta = doc.get("meta")
    if not isinstance(meta, dict):
        raise ModelError(f"{where}: meta: missing section")
    if _schema(meta, where) == 1:
        doc = schema1.convert(doc)
        meta = doc["meta"]
    for key, v in meta.items():
        if key not in ("name", "schema", "description"):
            raise ModelError(f"{where}: meta.{key}: unknown key")
        if key != "schema" and not isinstance(v, str):
            raise ModelError(f"{where}: meta.{key}: expected a string")
    bodies, groups = _classify(doc, where)
    for key in ("excitation", "seat", "solver"):
        if key not in doc:
            raise ModelError(f"{where}: {key}: missing section")
    decisions = doc.get("decisions", {})
    if not isinstance(decisions, dict) or not all(isinstance(v, str) for v in decisions.values()):
        raise ModelError(f"{where}: decisions: every decision must be a string")
    for key in decisions:
        if key not in DECISION_KEYS:
            raise ModelError(f"{where}: decisions.{key}: unknown key (known: {', '.join(DECISION_KEYS)})")
    _parse_excitation(doc["excitation"], where, values, prov, folder)
    if "static" in doc:
        parse_static(doc["static"], where, values, prov)
    for name in ("seat", "solver"):
        _walk_table(doc[name], SECTION_SPECS[name], name, where, values, prov)
    for name in bodies:
        table = doc[name]
        if "dofs" not in table:
            raise ModelError(f"{where}: {name}.dofs: missing: a body lists the motions it has, any of "
                             f"{', '.join(AXES)} (global axes), e.g. dofs = [\"z\", \"rx\", \"ry\"]")
        if table["dofs"] == []:
            raise ModelError(f"{where}: {name}.dofs: no dofs: a body needs at least one motion of "
                             f"{', '.join(AXES)}; a part that does not move belongs to the body it is fixed to")
        _walk_table({k: v for k, v in table.items() if not _is_connector(k, v)}, BODY, name, where, values, prov)
        for group, sub in table.items():
            if _is_connector(group, sub):
                _walk_connector(sub, f"{name}.{group}", where, values, prov, folder)
    for name in groups:
        for group, sub in doc[name].items():
            _walk_connector(sub, f"{name}.{group}", where, values, prov, folder)
    _parse_joints(doc.get("joints", {}), bodies, where, values, prov)
    drive_tables.parse_transients(doc.get("transients", {}), where, values, prov, folder)
    variables, added, added_source = _parse_design(doc.get("design", {}), where)
    hints = _parse_hints(doc.get("mode_names", {}), where)
    designs = _parse_designs(doc.get("designs", {}), where)
    allowed, bad = plausibility.parse_allowed(doc.get(plausibility.SECTION, {}))
    if bad:
        raise ModelError(f"{where}: {bad}")
    study = Study(tuple(variables), MappingProxyType(added), MappingProxyType(added_source), tuple(hints),
                  meta.get("name", ""), meta.get("description", ""), MappingProxyType(designs),
                  MappingProxyType(allowed))
    return values, prov, dict(decisions), study


def _schema(meta: Mapping[str, Any], where: str) -> int:
    """``meta.schema``: the integer 2, or 1 (converted); ``true`` (which Python counts as 1), ``2.0`` or ``"2"`` is
    no schema number, and is refused rather than read as one."""
    schema = meta.get("schema")
    if type(schema) is int and schema in (1, SCHEMA):
        return schema
    given = "missing" if schema is None else json.dumps(schema)
    raise ModelError(f"{where}: meta.schema: {given}: this version reads schema {SCHEMA}, the integer (schema = "
                     f"{SCHEMA}), and converts schema 1")


@functools.lru_cache(maxsize=32)
def _toml_document(text: str) -> bytes:
    """``tomllib.loads(text)``, pickled: a command loads the same file several times (its own load, a variant's, a
    study's), and unpickling the document is thirty times faster than parsing it again; each call gets a fresh copy."""
    return pickle.dumps(tomllib.loads(text))


def loads(text: str, source: str = "<string>", overrides: Iterable[Override] = (), folder: Path | None = None) -> Model:
    """:func:`load` from a string (``source`` names it in messages; ``folder``: where the CSV files the file names
    are read from, default the current folder)."""
    if not text.strip():
        raise ModelError(f"{source}: the file is empty")
    try:
        doc = pickle.loads(_toml_document(text))
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: malformed TOML: {exc}") from None
    values, prov, decisions, study = _parse_tree(doc, source, folder)
    model = build(values, prov, decisions, source, study)
    overrides = list(overrides)
    return model.with_overrides(overrides) if overrides else model



def load(path: str | Path | None = None, overrides: Iterable[Override] = ()) -> Model:
    """Read, validate and convert a model file to SI; then apply ``overrides`` in order.

    Parameters
    ----------
    path : str or Path, optional
        The model file; default ``models/suv_idle.toml``.
    overrides : iterable of Override
        ``--set``/``--scale`` overrides (see :func:`parse_override`).

    Raises
    ------
    ModelError
        On any problem, with a one-line message naming the file and key.
    """
    from ..util.io import printable, read_text

    path = Path(path) if path is not None else DEFAULT_MODEL_PATH
    # A file name with bytes that are not UTF-8 is shown escaped (messages, MJCF comment, JSON stay printable).
    return loads(read_text(path, str(path), ModelError), printable(str(path)), overrides, path.parent)
