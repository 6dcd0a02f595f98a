"""Load, validate and override the model file: TOML with units and provenance in, an immutable SI `Model` out.

The model file (``models/suv_idle.toml``) is the single source of truth. Every numeric leaf is
``{ value = "<number> <unit>", source = "..." }`` or ``{ value = [...], unit = "...", source = "..." }``;
units are parsed and dimension-checked with pint and converted to SI here, so nothing downstream sees a unit.
Overrides address leaves by dotted key (``radiator.bushing.stiffness``), as the CLI's --set and --scale do.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Mapping

import numpy as np
from ..util.errors import SuvMjError

__all__ = [
    "BODY_NAMES",
    "DESIGN_VARIABLES",
    "DOFS",
    "Body",
    "Connector",
    "Excitation",
    "FloorJoint",
    "Model",
    "ModelError",
    "Override",
    "Seat",
    "Solver",
    "DEFAULT_MODEL_PATH",
    "DECISION_KEYS",
    "PART_FREQUENCY_BAND",
    "MAX_TIME_STEPS",
    "SEAT_BOX_MARGIN",
    "dumps",
    "part_frequencies",
    "load",
    "loads",
    "parse_override",
]

DEFAULT_MODEL_PATH = Path(__file__).resolve().parents[2] / "models" / "suv_idle.toml"

BODY_NAMES = ("powertrain", "radiator", "intercooler", "front_floor", "middle_floor", "rear_floor")
GROUND = "ground"

#: The paper's 13 independent coordinates (sec.3), in the order the MJCF declares them. For the middle and
#: rear floors the MJCF hinges are relative to the parent segment (linear map to the paper's absolute angles
#: in ``linear``/``lagrange``).
DOFS = (
    ("powertrain", "z"), ("powertrain", "rx"), ("powertrain", "ry"),
    ("radiator", "z"), ("radiator", "rx"),
    ("intercooler", "z"),
    ("front_floor", "z"), ("front_floor", "rx"), ("front_floor", "ry"),
    ("middle_floor", "rx"), ("middle_floor", "ry"),
    ("rear_floor", "rx"), ("rear_floor", "ry"),
)

#: The eight design variables of the paper's sec.5 (Table 4), as override keys.
DESIGN_VARIABLES = (
    "radiator.mass",
    "radiator.bushing.stiffness",
    "radiator.hose_upper.stiffness",
    "radiator.hose_lower.stiffness",
    "intercooler.mass",
    "intercooler.bushing.stiffness",
    "intercooler.hose_upper.stiffness",
    "intercooler.hose_lower.stiffness",
)

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
#: excitation.frequency may differ from order × engine_speed by this fraction (the paper rounds 27.67 Hz to
#: 27.7 Hz, 0.12 %); more is an inconsistent file or override, refused.
FREQUENCY_TOLERANCE = 0.01
CONNECTOR_KINDS = ("mount", "bushing", "hose", "suspension")
FLOOR_JOINTS = {"c1": ("front_floor", "middle_floor"), "c2": ("middle_floor", "rear_floor")}
#: The choices the paper leaves open that a model file's ``[decisions]`` table records (any other key is refused).
DECISION_KEYS = ("suspension_stiffness", "products_of_inertia", "seat_segment", "level", "excitation_axis", "hoses")


class ModelError(SuvMjError, ValueError):
    """A model file or override that cannot be used; the message is one line naming the file/key."""


# --------------------------------------------------------------------------------------------- schema
@dataclass(frozen=True)
class _Num:
    """A numeric leaf: the SI unit its value converts to, its shape (None = any length), its sign rule and
    the plausible range of its magnitude in SI (``lo`` applies to positive quantities: smaller is refused)."""

    si: str
    shape: tuple[int | None, ...] = ()
    check: str = "finite"  # finite | positive | nonnegative | unit_fraction | integer
    hi: float = math.inf
    lo: float = 0.0


@dataclass(frozen=True)
class _Str:
    choices: tuple[str, ...] | None = None


# Plausible ranges keep hostile or mistyped magnitudes (a mass of 1e30 kg, a unit off by 10^9) from reaching
# the solvers; they are wide: a vehicle part, not this vehicle.
_POSITION = _Num("m", (3,), hi=50.0)
_POINTS = _Num("m", (None, 3), hi=50.0)
_BODY = {
    "mass": _Num("kg", (), "positive", hi=1e5, lo=1e-3),
    "inertia": _Num("kg*m^2", (6,), hi=1e6),
    "com": _POSITION,
    "size": _Num("m", (3,), "positive", hi=50.0, lo=1e-4),
    "measurement_points": _POINTS,
}
_CONNECTOR = {
    "kind": _Str(CONNECTOR_KINDS),
    "body_a": _Str((GROUND,) + BODY_NAMES),
    "body_b": _Str(BODY_NAMES),
    "stiffness": _Num("N/m", (), "nonnegative", hi=1e10, lo=1.0),  # 0.001 N/mm; exactly 0: a rigid-body mode
    "damping": _Num("N*s/m", (), "nonnegative", hi=1e8),
    "points": _POINTS,
    "directions": _Num("", (None, 3), hi=1e3),
}
_FLOOR_JOINT = {
    "parent": _Str(BODY_NAMES),
    "child": _Str(BODY_NAMES),
    "point": _POSITION,
    "bending_stiffness": _Num("N*m/rad", (), "nonnegative", hi=1e12, lo=1.0),
    "torsion_stiffness": _Num("N*m/rad", (), "nonnegative", hi=1e12, lo=1.0),
    "bending_damping": _Num("N*m*s/rad", (), "nonnegative", hi=1e10),
    "torsion_damping": _Num("N*m*s/rad", (), "nonnegative", hi=1e10),
}
_SECTIONS = {
    "excitation": {
        "frequency": _Num("Hz", (), "positive", hi=1e3, lo=0.1),
        "pressure": _Num("Pa", (), "positive", hi=1e9, lo=1.0),
        "piston_area": _Num("m^2", (), "positive", hi=1.0, lo=1e-6),
        "crank_radius": _Num("m", (), "positive", hi=10.0, lo=1e-4),
        "rod_length": _Num("m", (), "positive", hi=10.0, lo=1e-4),
        "fraction": _Num("", (), "unit_fraction"),
        # Crank speed in rad/s (pint reads "830 rpm" as 86.9 rad/s); 60-20000 rpm.
        "engine_speed": _Num("rad/s", (), "positive", hi=2100.0, lo=6.0),
        "order": _Num("", (), "positive", hi=48.0),
    },
    "seat": {
        "body": _Str(BODY_NAMES),
        "point": _POSITION,
        "level_reference": _Num("m/s^2", (), "positive", hi=1e3, lo=1e-12),
    },
    "solver": {
        "integrator": _Str(INTEGRATORS),
        "steps_per_period": _Num("", (), "integer", hi=1e5),
        "window_periods": _Num("", (), "integer", hi=1e4),
        "tolerance_db": _Num("", (), "positive", hi=10.0, lo=1e-12),
        "max_duration": _Num("s", (), "positive", hi=3600.0, lo=1e-3),
        "connector_length": _Num("m", (), "positive", hi=10.0, lo=1e-4),
    },
}


# ------------------------------------------------------------------------------------------ dataclasses
def _frozen(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body of Table 1: mass (kg), inertia tensor about the mass centre (kg·m², global axes), positions (m)."""

    name: str
    mass: float
    inertia: np.ndarray
    com: np.ndarray
    size: np.ndarray
    measurement_points: np.ndarray


@dataclass(frozen=True, eq=False)
class Connector:
    """A group of identical spring-dampers (e.g. the 4 radiator bushings) of Table 2.

    ``stiffness`` (N/m) and ``damping`` (N·s/m) are per instance; instance i acts between ``body_a`` and
    ``body_b`` at ``points[i]`` (m) along the unit vector ``directions[i]``.
    """

    key: str
    kind: str
    body_a: str
    body_b: str
    stiffness: float
    damping: float
    points: np.ndarray
    directions: np.ndarray

    @property
    def count(self) -> int:
        return len(self.points)


@dataclass(frozen=True, eq=False)
class FloorJoint:
    """A revolute-type floor joint (C1 or C2): bending about y and torsion about x, N·m/rad and N·m·s/rad."""

    key: str
    parent: str
    child: str
    point: np.ndarray
    bending_stiffness: float
    torsion_stiffness: float
    bending_damping: float
    torsion_damping: float


@dataclass(frozen=True)
class Excitation:
    """Gas-torque parameters of the paper's eqs. 5–6 in SI (Hz, Pa, m², m, m, fraction), the engine speed
    ω (rad/s) and the engine order of the excitation (2 for the four-cylinder gas torque of eq. 6)."""

    frequency: float
    pressure: float
    piston_area: float
    crank_radius: float
    rod_length: float
    fraction: float
    engine_speed: float
    order: float

    @property
    def order_frequency(self) -> float:
        """order × ω / 2π (Hz): the excitation frequency the engine speed gives (2 × 830/60 = 27.67 Hz)."""
        return self.order * self.engine_speed / (2.0 * math.pi)

    @property
    def rpm(self) -> float:
        """The engine speed in rpm."""
        return self.engine_speed * 60.0 / (2.0 * math.pi)


@dataclass(frozen=True, eq=False)
class Seat:
    """The driver-seat point on a floor segment and the dB reference of its acceleration level (m/s²)."""

    body: str
    point: np.ndarray
    level_reference: float


@dataclass(frozen=True)
class Solver:
    """Time-domain settings: integrator, steps per excitation period, FFT window, tolerance (dB), limits."""

    integrator: str
    steps_per_period: int
    window_periods: int
    tolerance_db: float
    max_duration: float
    connector_length: float


@dataclass(frozen=True, eq=False)
class Model:
    """The validated model in SI units. Build with :func:`load`; derive variants with :meth:`with_overrides`."""

    bodies: Mapping[str, Body]
    connectors: tuple[Connector, ...]
    floor_joints: tuple[FloorJoint, ...]
    excitation: Excitation
    seat: Seat
    solver: Solver
    values: Mapping[str, Any] = field(repr=False)
    provenance: Mapping[str, str] = field(repr=False)
    decisions: Mapping[str, str] = field(repr=False)
    source: str = ""

    def connector(self, key: str) -> Connector:
        for c in self.connectors:
            if c.key == key:
                return c
        raise KeyError(key)

    @property
    def digest(self) -> str:
        """SHA-256 of the resolved SI values: two models with the same digest are the same model."""
        return _digest(self.values)

    def to_dict(self) -> dict[str, Any]:
        """Resolved values (SI) keyed by dotted path, JSON-ready."""
        return {k: _jsonable(v) for k, v in self.values.items()}

    def with_overrides(self, overrides: Iterable["Override"]) -> "Model":
        """A new model with ``--set``/``--scale`` overrides applied in order (no file is re-read)."""
        values = dict(self.values)
        given = {}  # the drive's keys as the overrides give them: one moves the others, two must agree
        for o in overrides:
            _apply(values, o, self.source)
            if o.key in ("excitation.frequency", "excitation.engine_speed", "excitation.order"):
                given[o.key] = float(values[o.key])
        if "excitation.frequency" in given and len(given) > 1:
            f = given["excitation.frequency"]
            order = given.get("excitation.order", float(self.values["excitation.order"]))
            speed = given.get("excitation.engine_speed", float(self.values["excitation.engine_speed"]))
            of = order * speed / (2.0 * math.pi)
            if abs(f - of) > FREQUENCY_TOLERANCE * of:
                raise ModelError(f"--set excitation.frequency: {f:g} Hz is not order × engine speed ({order:g} × "
                                 f"{speed * 30 / math.pi:.6g} rpm / 60 = {of:.4g} Hz) within {FREQUENCY_TOLERANCE:.0%}; "
                                 "give the frequency or the engine speed (the other follows it), not both")
        return _build(values, dict(self.provenance), dict(self.decisions), self.source)

    def with_values(self, changes: Mapping[str, Any]) -> "Model":
        """A new model with SI values replaced by key: the fast path for studies (no unit parsing)."""
        values = dict(self.values)
        for key, v in changes.items():
            if key not in values:
                raise ModelError(f"{self.source}: {key}: unknown key")
            values[key] = v if isinstance(v, str) else _frozen(v)
        return _build(values, dict(self.provenance), dict(self.decisions), self.source)

    def scaled(self, factors: Mapping[str, float]) -> "Model":
        """A new model with values multiplied by factors (mass factors scale the inertia tensor too)."""
        return self.with_overrides(Override("scale", k, float(f)) for k, f in factors.items())


@dataclass(frozen=True)
class Override:
    """One ``--set KEY=VALUE`` (value: a string with unit, or an SI number) or ``--scale KEY=FACTOR``."""

    op: str  # "set" | "scale"
    key: str
    value: Any


def parse_override(op: str, text: str) -> Override:
    """Parse the CLI form ``KEY=VALUE`` of ``--set`` or ``--scale``."""
    key, sep, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key or not value:
        raise ModelError(f"--{op} {text!r}: expected KEY=VALUE")
    if op == "scale":
        try:
            factor = float(value)
        except ValueError:
            raise ModelError(f"--scale {key}: factor {value!r} is not a number") from None
        if not math.isfinite(factor):
            raise ModelError(f"--scale {key}: factor must be finite, got {value}")
        return Override("scale", key, factor)
    return Override("set", key, value)


# ------------------------------------------------------------------------------------------ loading
@functools.lru_cache(maxsize=1)
def _ureg():
    import pint  # slow to import: only when a file or an override with units is read

    return pint.UnitRegistry()


_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?nan|[-+]?inf)\s*(.*?)\s*$", re.I)


def _unit_cache_path() -> Path | None:
    """Where pint's answers are remembered between runs (keyed by pint's version), or None if unknown."""
    from importlib import metadata

    try:
        version = metadata.version("pint")
    except metadata.PackageNotFoundError:  # pragma: no cover - broken install
        return None
    root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return root / "suv-mj" / f"units-pint-{version}.json"


@functools.lru_cache(maxsize=1)
def _unit_cache() -> dict:
    path = _unit_cache_path()
    try:
        data = json.loads(path.read_text()) if path else {}
    except (OSError, ValueError):
        data = {}
    return data if isinstance(data, dict) else {}


def _unit_factor(unit: str, si: str) -> float | str:
    """Factor from ``unit`` to ``si``, or the reason it has none.

    pint decides every conversion; its answers are remembered in a small JSON file per pint version, so a
    run whose units have all been seen before does not pay pint's import and registry start-up (~0.6 s).
    """
    cache = _unit_cache()
    key = f"{unit}\x1f{si}" + ("\x1fcycles" if si == "Hz" else "")  # Hz: angular units in cycles (below)
    if key not in cache:
        cache[key] = _pint_factor(unit, si)
        path = _unit_cache_path()
        if path is not None:
            try:
                from ..util.io import atomic_write_text

                atomic_write_text(path, json.dumps(cache, sort_keys=True))
            except OSError:  # a read-only home: just no cache
                pass
    return cache[key]


@functools.lru_cache(maxsize=256)
def _pint_factor(unit: str, si: str) -> float | str:
    import pint

    ureg = _ureg()
    try:
        u = ureg.Unit(unit) if unit else ureg.dimensionless
    except pint.UndefinedUnitError:
        return f"unknown unit {unit!r}"
    except Exception:  # pint raises assorted errors on malformed unit strings
        return f"malformed unit {unit!r}"
    target = ureg.Unit(si) if si else ureg.dimensionless
    if si == "Hz":
        return _cycles_factor(ureg, u, unit)
    try:
        return float(ureg.Quantity(1.0, u).to(target).magnitude)
    except pint.DimensionalityError:
        return f"unit {unit or 'dimensionless'!r} has the wrong dimension, expected {si or 'dimensionless'!r}"


RPM_MESSAGE = ("rpm is an engine speed, not the excitation frequency (the gas torque's 2nd engine order); give the "
               "excitation in Hz, or the engine speed with --rpm N or excitation.engine_speed")


def _cycles_factor(ureg, u, unit: str) -> float | str:
    """Factor from ``u`` to cycles per second, or the reason it has none.

    pint counts the radian as dimensionless, so it would take 174 rad/s for 174 Hz and 850 rpm for 89 Hz; an
    angular rate is converted here as ω/2π instead, and rpm is refused: it names an engine speed.
    """
    import pint

    canon = str(u)
    if "revolution" in canon or "rpm" in unit.lower():
        return RPM_MESSAGE
    q = ureg.Quantity(1.0, u)
    angle = dict(q.to_root_units()._units).get("radian", 0)
    try:
        if angle == 1:
            return float(q.to(ureg.radian / ureg.second).magnitude / (2.0 * math.pi))
        if angle != 0:
            raise pint.DimensionalityError(u, ureg.hertz)
        return float(q.to(ureg.hertz).magnitude)
    except pint.DimensionalityError:
        return f"unit {unit or 'dimensionless'!r} has the wrong dimension, expected 'Hz'"


def _to_si(magnitude: Any, unit: str, spec: _Num, where: str) -> np.ndarray:
    factor = _unit_factor(unit, spec.si)
    if isinstance(factor, str):
        raise ModelError(f"{where}: {factor}")
    try:
        arr = np.asarray(magnitude, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: value must be numbers") from None
    return arr * factor


def _parse_scalar_text(text: str, spec: _Num, where: str) -> np.ndarray:
    m = _NUMBER.match(text)
    if not m:
        raise ModelError(f"{where}: {text!r} is not '<number> <unit>'")
    return _to_si(float(m.group(1)), m.group(2), spec, where)


def _parse_vector_text(text: str, spec: _Num, where: str) -> np.ndarray:
    close = text.rfind("]")
    if not text.lstrip().startswith("[") or close < 0:
        raise ModelError(f"{where}: {text!r} is not '[numbers...] <unit>'")
    try:
        numbers = json.loads(text[: close + 1])
    except json.JSONDecodeError:
        raise ModelError(f"{where}: {text[:close + 1]!r} is not a list of numbers") from None
    return _to_si(numbers, text[close + 1:].strip(), spec, where)


def _leaf(raw: Any, spec: _Num | _Str, where: str) -> tuple[Any, str]:
    """Parse one leaf of the file into (SI value, provenance)."""
    if isinstance(spec, _Str):
        if not isinstance(raw, str):
            raise ModelError(f"{where}: expected a string, got {type(raw).__name__}")
        return _check_choice(raw, spec, where), "file"
    if not isinstance(raw, dict):
        raise ModelError(f"{where}: expected {{ value = ..., source = ... }}, got {type(raw).__name__}")
    extra = set(raw) - {"value", "unit", "source"}
    if extra:
        raise ModelError(f"{where}: unknown key {sorted(extra)[0]!r}")
    if "value" not in raw:
        raise ModelError(f"{where}: missing 'value'")
    source = raw.get("source")
    if not isinstance(source, str) or not source.strip():
        raise ModelError(f"{where}: missing 'source' (every number needs a provenance)")
    value = raw["value"]
    if isinstance(value, str):
        if "unit" in raw:
            raise ModelError(f"{where}: give the unit inside the value string or in 'unit', not both")
        si = _parse_scalar_text(value, spec, where)
    elif isinstance(value, list):
        unit = raw.get("unit")
        if not isinstance(unit, str):
            raise ModelError(f"{where}: a list value needs a 'unit' string ('' for dimensionless)")
        if not all(isinstance(x, (int, float)) or (isinstance(x, list) and all(
                isinstance(y, (int, float)) and not isinstance(y, bool) for y in x)) for x in value) or any(
                isinstance(x, bool) for x in value):
            raise ModelError(f"{where}: value must be a list of numbers (or of lists of numbers)")
        try:
            si = _to_si(value, unit, spec, where)
        except ModelError:
            raise
    else:
        raise ModelError(f"{where}: value must be a string '<number> <unit>' or a list, got {type(value).__name__}")
    return _check_num(si, spec, where), source


def _check_choice(text: str, spec: _Str, where: str) -> str:
    """``text`` if it is one of the names ``spec`` allows (exactly: no case folding, no stripping)."""
    if spec.choices is not None and text not in spec.choices:
        raise ModelError(f"{where}: {text!r} is not one of {', '.join(spec.choices)}")
    return text


def _check_num(si: np.ndarray, spec: _Num, where: str) -> np.ndarray:
    if si.ndim != len(spec.shape) or any(w is not None and w != n for w, n in zip(spec.shape, si.shape)):
        want = "a number" if not spec.shape else "shape (" + ", ".join("n" if s is None else str(s) for s in spec.shape) + ")"
        raise ModelError(f"{where}: expected {want}, got shape {si.shape}")
    if si.size == 0:
        raise ModelError(f"{where}: is empty")
    if not np.all(np.isfinite(si)):
        raise ModelError(f"{where}: must be finite, got {si.tolist()}")
    if spec.check == "positive" and np.any(si <= 0):
        raise ModelError(f"{where}: must be positive, got {_fmt(si)}")
    if spec.check == "nonnegative" and np.any(si < 0):
        raise ModelError(f"{where}: must not be negative, got {_fmt(si)}")
    if spec.check == "unit_fraction" and not (0 < si <= 1):
        raise ModelError(f"{where}: must be in (0, 1], got {_fmt(si)}")
    if spec.check == "integer" and (si < 1 or si != round(float(si))):
        raise ModelError(f"{where}: must be a positive whole number, got {_fmt(si)}")
    unit = spec.si or "(dimensionless)"
    if np.any(np.abs(si) > spec.hi):
        raise ModelError(f"{where}: {_fmt(si)} {unit} is beyond the plausible range (|value| <= {spec.hi:g} {unit})")
    if spec.lo > 0 and np.any((si > 0) & (si < spec.lo)):  # an exact 0 of a nonnegative value is checked elsewhere
        raise ModelError(f"{where}: {_fmt(si)} {unit} is below the plausible range (>= {spec.lo:g} {unit})")
    return _frozen(si)


def _fmt(si: np.ndarray) -> str:
    return f"{float(si):g}" if si.ndim == 0 else str(si.tolist())


def _walk_table(table: Any, schema: Mapping[str, Any], prefix: str, where: str,
                values: dict, prov: dict) -> None:
    if not isinstance(table, dict):
        raise ModelError(f"{where}: {prefix}: expected a table")
    for key in table:
        if key not in schema:
            raise ModelError(f"{where}: {prefix}.{key}: unknown key")
    for key, spec in schema.items():
        if key not in table:
            raise ModelError(f"{where}: {prefix}.{key}: missing")
        values[f"{prefix}.{key}"], source = _leaf(table[key], spec, f"{where}: {prefix}.{key}")
        prov[f"{prefix}.{key}"] = source


def _parse_tree(doc: dict, where: str) -> tuple[dict, dict, dict]:
    values: dict[str, Any] = {}
    prov: dict[str, str] = {}
    known = {"meta", "decisions", "floor_joints", "suspension", *BODY_NAMES, *_SECTIONS}
    for key in doc:
        if key not in known:
            raise ModelError(f"{where}: {key}: unknown key")
    for key in ("meta", "floor_joints", "suspension", *BODY_NAMES, *_SECTIONS):
        if key not in doc:
            raise ModelError(f"{where}: {key}: missing section")
    decisions = doc.get("decisions", {})
    if not isinstance(decisions, dict) or not all(isinstance(v, str) for v in decisions.values()):
        raise ModelError(f"{where}: decisions: every decision must be a string")
    for key in decisions:
        if key not in DECISION_KEYS:
            raise ModelError(f"{where}: decisions.{key}: unknown key (known: {', '.join(DECISION_KEYS)})")
    meta = doc["meta"]
    if not isinstance(meta, dict) or meta.get("schema") != 1:
        raise ModelError(f"{where}: meta.schema: this version reads schema 1")
    for key, v in meta.items():
        if key not in ("name", "schema", "description"):
            raise ModelError(f"{where}: meta.{key}: unknown key")
        if key != "schema" and not isinstance(v, str):
            raise ModelError(f"{where}: meta.{key}: expected a string")
    for name, schema in _SECTIONS.items():
        _walk_table(doc[name], schema, name, where, values, prov)
    for name in BODY_NAMES:
        table = doc[name]
        if not isinstance(table, dict):
            raise ModelError(f"{where}: {name}: expected a table")
        _walk_table({k: v for k, v in table.items() if k in _BODY or not isinstance(v, dict) or "kind" not in v},
                    _BODY, name, where, values, prov)
        for group, sub in table.items():
            if isinstance(sub, dict) and "kind" in sub:
                _walk_table(sub, _CONNECTOR, f"{name}.{group}", where, values, prov)
    susp = doc["suspension"]
    if not isinstance(susp, dict) or not susp:
        raise ModelError(f"{where}: suspension: expected tables of springs")
    for group, sub in susp.items():
        _walk_table(sub, _CONNECTOR, f"suspension.{group}", where, values, prov)
    joints = doc["floor_joints"]
    if not isinstance(joints, dict):
        raise ModelError(f"{where}: floor_joints: expected a table")
    for key in joints:
        if key not in FLOOR_JOINTS:
            raise ModelError(f"{where}: floor_joints.{key}: unknown key (the floor has joints c1 and c2)")
    for key in FLOOR_JOINTS:
        if key not in joints:
            raise ModelError(f"{where}: floor_joints.{key}: missing")
        _walk_table(joints[key], _FLOOR_JOINT, f"floor_joints.{key}", where, values, prov)
    return values, prov, dict(decisions)


def loads(text: str, source: str = "<string>", overrides: Iterable[Override] = ()) -> Model:
    """:func:`load` from a string (``source`` names it in messages)."""
    if not text.strip():
        raise ModelError(f"{source}: the file is empty")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: malformed TOML: {exc}") from None
    values, prov, decisions = _parse_tree(doc, source)
    model = _build(values, prov, decisions, source)
    overrides = list(overrides)
    return model.with_overrides(overrides) if overrides else model


def dumps(model: Model) -> str:
    """The model as a model file in SI units, with every provenance: :func:`loads` gives the same model back."""
    doc: dict[str, Any] = {"meta": {"name": "suv_idle", "schema": 1,
                                    "description": f"resolved from {model.source} (SI units)"},
                           "decisions": dict(model.decisions)}
    for key, v in model.values.items():
        *path, leaf = key.split(".")
        node = doc
        for part in path:
            node = node.setdefault(part, {})
        spec = _spec_for(key)
        if isinstance(spec, _Str):
            node[leaf] = v
        elif np.ndim(v) == 0:
            node[leaf] = {"value": f"{float(v)!r} {spec.si}".strip(), "source": model.provenance.get(key, "file")}
        else:
            node[leaf] = {"value": np.asarray(v).tolist(), "unit": spec.si, "source": model.provenance.get(key, "file")}
    return toml_dumps(doc)


def toml_dumps(doc: Mapping[str, Any]) -> str:
    """A small TOML writer for model-file shaped data: tables of scalars, lists and one-level inline tables."""
    out: list[str] = []

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
        if isinstance(v, str):
            return json.dumps(v, ensure_ascii=False)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{_toml_key(k)} = {value(x)}" for k, x in v.items()) + " }"
        raise TypeError(f"cannot write {type(v).__name__} as TOML")

    def table(name: str, node: Mapping[str, Any]) -> None:
        leaves = {k: v for k, v in node.items() if not (isinstance(v, dict) and not _is_leaf_table(v))}
        subs = {k: v for k, v in node.items() if k not in leaves}
        if name and (leaves or not subs):
            out.append(f"\n[{name}]")
        for k, v in leaves.items():
            out.append(f"{_toml_key(k)} = {value(v)}")
        for k, v in subs.items():
            table(f"{name}.{_toml_key(k)}" if name else _toml_key(k), v)

    table("", doc)
    return "\n".join(out).lstrip("\n") + "\n"


def _is_leaf_table(v: Mapping[str, Any]) -> bool:
    return "value" in v and not any(isinstance(x, dict) for x in v.values())


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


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
    return loads(read_text(path, str(path), ModelError), printable(str(path)), overrides)


# ------------------------------------------------------------------------------------------ overrides
def _spec_for(key: str) -> _Num | _Str:
    head, _, leaf = key.rpartition(".")
    section = head.split(".")[0]
    if section in _SECTIONS:
        return _SECTIONS[section][leaf]
    if section == "floor_joints":
        return _FLOOR_JOINT[leaf]
    if head in BODY_NAMES:
        return _BODY[leaf]
    return _CONNECTOR[leaf]


def _apply(values: dict, o: Override, where: str) -> None:
    label = f"--{o.op} {o.key}"
    if o.key not in values:
        raise ModelError(f"{label}: unknown key (not in {where})")
    spec = _spec_for(o.key)
    if o.op == "set":
        if isinstance(spec, _Str):
            if not isinstance(o.value, str):
                raise ModelError(f"{label}: expected a name, got {type(o.value).__name__}")
            values[o.key] = _check_choice(o.value, spec, label)
            return
        if isinstance(o.value, str):
            text = o.value.strip()
            si = _parse_vector_text(text, spec, label) if text.startswith("[") else _parse_scalar_text(text, spec, label)
        else:
            si = np.asarray(o.value, dtype=float)
        old = values[o.key]
        values[o.key] = _check_num(si, spec, label)
        if o.key.endswith(".mass") and o.key[: -len(".mass")] in BODY_NAMES:
            _scale_inertia(values, o.key, float(values[o.key]) / float(old))
    elif o.op == "scale":
        if isinstance(spec, _Str):
            raise ModelError(f"{label}: is not a number and cannot be scaled")
        values[o.key] = _check_num(values[o.key] * float(o.value), spec, label)
        if o.key.endswith(".mass") and o.key[: -len(".mass")] in BODY_NAMES:
            _scale_inertia(values, o.key, float(o.value))
    else:  # pragma: no cover - programming error
        raise ValueError(o.op)
    if o.key in ("excitation.engine_speed", "excitation.order"):  # the frequency follows the engine
        values["excitation.frequency"] = _frozen(
            float(values["excitation.order"]) * float(values["excitation.engine_speed"]) / (2.0 * math.pi))
    elif o.key == "excitation.frequency":  # and an engine speed follows an overridden frequency (same order)
        values["excitation.engine_speed"] = _frozen(
            float(values["excitation.frequency"]) * 2.0 * math.pi / float(values["excitation.order"]))


def _scale_inertia(values: dict, mass_key: str, factor: float) -> None:
    """A part made heavier keeps its shape: its inertia tensor scales with its mass (set the inertia after
    the mass to override)."""
    ikey = mass_key[: -len("mass")] + "inertia"
    values[ikey] = _frozen(values[ikey] * factor)


# ------------------------------------------------------------------------------------------ building
def _inertia_tensor(v: np.ndarray) -> np.ndarray:
    """Table 1 order [Ix, Iy, Iz, Ixy, Iyz, Izx] → symmetric 3×3 (products used as tensor elements)."""
    ix, iy, iz, ixy, iyz, izx = v
    return np.array([[ix, ixy, izx], [ixy, iy, iyz], [izx, iyz, iz]])


def _build(values: dict, prov: dict, decisions: dict, where: str) -> Model:
    bodies = {}
    for name in BODY_NAMES:
        tensor = _inertia_tensor(values[f"{name}.inertia"])
        eig = np.linalg.eigvalsh(tensor)
        if eig[0] <= 0:
            raise ModelError(f"{where}: {name}.inertia: not positive definite (principal moments {np.round(eig, 6).tolist()})")
        if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
            raise ModelError(f"{where}: {name}.inertia: principal moments {np.round(eig, 6).tolist()} "
                             "violate the triangle inequality (no rigid body has them)")
        bodies[name] = Body(name, float(values[f"{name}.mass"]), _frozen(tensor), values[f"{name}.com"],
                            values[f"{name}.size"], values[f"{name}.measurement_points"])
    connectors = []
    groups = sorted({k.rsplit(".", 1)[0] for k in values if k.endswith(".kind")})
    for g in groups:
        points, dirs = values[f"{g}.points"], values[f"{g}.directions"]
        if len(points) != len(dirs):
            raise ModelError(f"{where}: {g}.directions: {len(dirs)} directions for {len(points)} points")
        norms = np.linalg.norm(dirs, axis=1)
        if np.any(norms < 1e-9):
            raise ModelError(f"{where}: {g}.directions: a direction is the zero vector")
        a, b = values[f"{g}.body_a"], values[f"{g}.body_b"]
        if a == b:
            raise ModelError(f"{where}: {g}: body_a and body_b are both {a!r}")
        connectors.append(Connector(g, values[f"{g}.kind"], a, b, float(values[f"{g}.stiffness"]),
                                    float(values[f"{g}.damping"]), points, _frozen(dirs / norms[:, None])))
    joints = []
    for key, (parent, child) in FLOOR_JOINTS.items():
        p = f"floor_joints.{key}"
        if (values[f"{p}.parent"], values[f"{p}.child"]) != (parent, child):
            raise ModelError(f"{where}: {p}: must join {parent} (parent) to {child} (child)")
        joints.append(FloorJoint(key, parent, child, values[f"{p}.point"],
                                 *(float(values[f"{p}.{n}"]) for n in (
                                     "bending_stiffness", "torsion_stiffness", "bending_damping", "torsion_damping"))))
    _check_parts(bodies, connectors, joints, where)
    ex = Excitation(*(float(values[f"excitation.{n}"]) for n in _SECTIONS["excitation"]))
    if abs(ex.frequency - ex.order_frequency) > FREQUENCY_TOLERANCE * ex.order_frequency:
        raise ModelError(f"{where}: excitation.frequency: {ex.frequency:g} Hz is not order × engine speed "
                         f"({ex.order:g} × {ex.rpm:.6g} rpm / 60 = {ex.order_frequency:.4g} Hz) within "
                         f"{FREQUENCY_TOLERANCE:.0%}; a file gives both, so set excitation.engine_speed = "
                         f"\"{ex.frequency * 60 / ex.order:.6g} rpm\" too (an override of one moves the other), or use --rpm")
    seat = Seat(values["seat.body"], values["seat.point"], float(values["seat.level_reference"]))
    _check_seat(seat, bodies[seat.body], where)
    s = "solver."
    solver = Solver(values[s + "integrator"], int(values[s + "steps_per_period"]), int(values[s + "window_periods"]),
                    float(values[s + "tolerance_db"]), float(values[s + "max_duration"]),
                    float(values[s + "connector_length"]))
    if solver.steps_per_period < 8:
        raise ModelError(f"{where}: solver.steps_per_period: at least 8 steps per excitation period are needed")
    if solver.max_duration < 3 * solver.window_periods / ex.frequency:
        raise ModelError(f"{where}: solver.max_duration: shorter than three FFT windows")
    least = 3 * solver.window_periods * solver.steps_per_period  # three windows: the shortest converged run
    if least > MAX_TIME_STEPS:
        raise ModelError(f"{where}: solver.steps_per_period: {solver.steps_per_period} steps per period make at least "
                         f"{least:.3g} time steps (3 windows of {solver.window_periods} periods), more than the "
                         f"{MAX_TIME_STEPS:.0e} a run may take; use fewer steps per period")
    return Model(MappingProxyType(bodies), tuple(connectors), tuple(joints), ex, seat, solver,
                 MappingProxyType(values), MappingProxyType(prov), MappingProxyType(decisions), where)


#: A part's own natural frequency on its connectors (the others held still) outside this band (Hz) is a unit slip.
PART_FREQUENCY_BAND = (0.1, 200.0)
#: The most time steps the shortest converged idle run (three FFT windows) may take (36 steps per period: 3024).
MAX_TIME_STEPS = 2_000_000
#: A seat point farther than this (m) outside its body's box (mass centre ± size/2) is on the wrong body. The boxes
#: are for display and centred on the calibrated mass centre, so the shipped seat lies 0.25 m outside its box and a
#: 5 cm move of it (the design claim's robustness check) must still pass.
SEAT_BOX_MARGIN = 0.4


def part_frequencies(bodies: Mapping[str, Body], connectors: Iterable[Connector],
                     joints: Iterable[FloorJoint] = ()) -> dict[str, dict[str, float]]:
    """Each part's own natural frequencies (Hz) on its connectors with every other part held still.

    Bounce: sqrt(Σk / m)/2π over the connectors' instances; roll (x) and pitch (y): sqrt(K/I)/2π with
    K = Σ k ((r × d)·a)² about the mass centre plus the floor joints' torsion (x) or bending (y) stiffness.
    A motion with no stiffness is left out (the rigid-body-mode check names it).

    Returns
    -------
    dict
        Body name → {"z", "rx", "ry"} → frequency in Hz (only the motions that have a stiffness).
    """
    out: dict[str, dict[str, float]] = {}
    axes = {"rx": np.array([1.0, 0.0, 0.0]), "ry": np.array([0.0, 1.0, 0.0])}
    for name, b in bodies.items():
        k_z, k_rot = 0.0, {a: 0.0 for a in axes}
        for c in connectors:
            if name not in (c.body_a, c.body_b):
                continue
            k_z += c.stiffness * float(np.sum(c.directions[:, 2] ** 2))
            arm = np.cross(c.points - b.com, c.directions)
            for a, v in axes.items():
                k_rot[a] += c.stiffness * float(np.sum((arm @ v) ** 2))
        for j in joints:
            if name in (j.parent, j.child):
                k_rot["rx"] += j.torsion_stiffness
                k_rot["ry"] += j.bending_stiffness
        f = {}
        if k_z > 0:
            f["z"] = math.sqrt(k_z / b.mass) / (2 * math.pi)
        for a, v in axes.items():
            if k_rot[a] > 0:
                f[a] = math.sqrt(k_rot[a] / float(v @ b.inertia @ v)) / (2 * math.pi)
        out[name] = f
    return out


def _check_parts(bodies, connectors, joints, where: str) -> None:
    """Refuse a part whose own frequency shows a unit slip (``"11.5 g"``, ``"53.3 kN/mm"``), naming its keys,
    before the time-step guard would blame ``solver.steps_per_period`` for it; and a connector group that repeats
    another under a new name (same kind and bodies, either way round, the same points and lines of action in any
    order): a pasted copy that would double the part's stiffness."""
    def lines(c):  # each instance as its point and its line of action (a direction and its opposite are one line)
        d = c.directions * np.where(c.directions[np.arange(len(c.directions)), np.argmax(np.abs(c.directions), 1)]
                                    < 0, -1.0, 1.0)[:, None]
        rows = np.round(np.hstack([c.points, d]), 9)
        return rows[np.lexsort(rows.T[::-1])]

    for i, c in enumerate(connectors):
        for other in connectors[:i]:
            if (c.kind, {c.body_a, c.body_b}, len(c.points)) == (other.kind, {other.body_a, other.body_b},
                                                                 len(other.points)) and \
                    np.array_equal(lines(c), lines(other)):
                raise ModelError(f"{where}: {c.key}: duplicates {other.key} (the same kind, bodies, points and "
                                 "directions under another name, which would double its stiffness); remove one")
    lo, hi = PART_FREQUENCY_BAND
    for name, freqs in part_frequencies(bodies, connectors, joints).items():
        for motion, f in freqs.items():
            if lo <= f <= hi:
                continue
            own = [c for c in connectors if name in (c.body_a, c.body_b)]
            stiff = max(own, key=lambda c: c.stiffness).key + ".stiffness" if own else "its floor joints"
            inert = f"{name}.mass" if motion == "z" else f"{name}.inertia"
            raise ModelError(f"{where}: {inert} or {stiff}: the {name} alone on its connectors would vibrate at "
                             f"{f:.4g} Hz in {motion}, outside the plausible {lo:g}-{hi:g} Hz; check their units "
                             f"({name}.mass {bodies[name].mass:.4g} kg)")


def _check_seat(seat: Seat, body: Body, where: str) -> None:
    gap = float(np.linalg.norm(np.maximum(np.abs(seat.point - body.com) - body.size / 2, 0.0)))
    if gap > SEAT_BOX_MARGIN:
        raise ModelError(f"{where}: seat.point: {gap:.3g} m outside the box of seat.body {seat.body!r} "
                         f"(more than {SEAT_BOX_MARGIN:g} m); is it on another body?")


def _jsonable(v: Any) -> Any:
    return v.tolist() if isinstance(v, np.ndarray) else v


def _digest(values: Mapping[str, Any]) -> str:
    canon = json.dumps({k: _jsonable(values[k]) for k in sorted(values)}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()
