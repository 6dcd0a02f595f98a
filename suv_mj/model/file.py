"""Load, validate and override the model file: TOML with units and provenance in, an immutable SI `Model` out.

The model file (``models/suv_idle.toml``, schema 2; docs/model-file.md lists every key) is the single source of
truth: it declares the bodies with their motions, the joints, the connectors, the drive, the design variables and
every number. Every numeric leaf is ``{ value = "<number> <unit>", source = "..." }`` or
``{ value = [...], unit = "...", source = "..." }``; units are parsed and dimension-checked with pint and converted
to SI here, so nothing downstream sees a unit. The structure is built and checked on load
(:mod:`~suv_mj.model.structure`); a schema-1 file is converted on load (:mod:`~suv_mj.model.schema1`).
Overrides address leaves by dotted key (``radiator.bushing.stiffness``), as the CLI's --set and --scale do.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import pickle
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Iterator, Mapping

import numpy as np
from ..util.errors import SuvMjError
from . import geometry, plausibility, restraint, schema1, shipped
from .structure import AXES, GROUND, ROTATIONS, TRANSLATIONS, Structure, StructureError, axis_vector
from .structure import build as build_structure

__all__ = [
    "Body",
    "Connector",
    "DesignVariable",
    "Excitation",
    "Hinge",
    "Joint",
    "Model",
    "ModelError",
    "NamedDesign",
    "ModeHint",
    "Override",
    "Seat",
    "Solver",
    "DEFAULT_MODEL_PATH",
    "DECISION_KEYS",
    "PART_FREQUENCY_BAND",
    "MAX_TIME_STEPS",
    "SCHEMA",
    "SEAT_BOX_MARGIN",
    "dumps",
    "part_frequencies",
    "load",
    "loads",
    "parse_override",
]

DEFAULT_MODEL_PATH = shipped.models_dir() / f"{shipped.DEFAULT_NAME}.toml"  # package data, or the checkout's models/
#: The schema this version writes; schema 1 is converted on load.
SCHEMA = 2

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
#: excitation.frequency may differ from order × engine_speed by this fraction (the paper rounds 27.67 Hz to
#: 27.7 Hz, 0.12 %); more is an inconsistent file or override, refused.
FREQUENCY_TOLERANCE = 0.01
CONNECTOR_KINDS = ("mount", "bushing", "hose", "suspension")
#: The choices the paper leaves open that a model file's ``[decisions]`` table records (any other key is refused).
DECISION_KEYS = ("suspension_stiffness", "products_of_inertia", "seat_segment", "level", "excitation_axis", "hoses")
#: Top-level tables that are not bodies or connector groups.
SECTIONS = ("meta", "decisions", "excitation", "seat", "solver", "joints", "design", "designs", "mode_names",
            plausibility.SECTION)
#: The gas-torque inputs of the paper's eq. 6; a file gives these or ``excitation.amplitude``.
GAS_TORQUE_KEYS = ("pressure", "piston_area", "crank_radius", "rod_length", "fraction")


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


@dataclass(frozen=True)
class _Names:
    """A list of names, each one of ``choices``, none twice (a body's ``dofs``): part of the structure, not
    overridable."""

    choices: tuple[str, ...]


# Plausible ranges keep hostile or mistyped magnitudes (a mass of 1e30 kg, a unit off by 10^9) from reaching
# the solvers; they are wide: a vehicle part, not this vehicle.
_POSITION = _Num("m", (3,), hi=50.0)
_POINTS = _Num("m", (None, 3), hi=50.0)
_BODY = {
    "dofs": _Names(AXES),
    "mass": _Num("kg", (), "positive", hi=1e5, lo=1e-3),
    "inertia": _Num("kg*m^2", (6,), hi=1e6),
    "com": _POSITION,
    "size": _Num("m", (3,), "positive", hi=50.0, lo=1e-4),
    "measurement_points": _POINTS,
}
_CONNECTOR = {
    "kind": _Str(CONNECTOR_KINDS),
    "body_a": _Str(),
    "body_b": _Str(),
    "stiffness": _Num("N/m", (), "nonnegative", hi=1e10, lo=1.0),  # 0.001 N/mm; exactly 0: a rigid-body mode
    "damping": _Num("N*s/m", (), "nonnegative", hi=1e8),
    "points": _POINTS,
    "directions": _Num("", (None, 3), hi=1e3),
}
_JOINT = {
    "parent": _Str(),
    "child": _Str(),
    "point": _POSITION,
}
_HINGE = {
    "stiffness": _Num("N*m/rad", (), "nonnegative", hi=1e12, lo=1.0),  # exactly 0: a free hinge, a rigid-body mode
    "damping": _Num("N*m*s/rad", (), "nonnegative", hi=1e10),
}
_EXCITATION = {
    "drive": _Str(),
    "frequency": _Num("Hz", (), "positive", hi=1e3, lo=0.1),
    "pressure": _Num("Pa", (), "positive", hi=1e9, lo=1.0),
    "piston_area": _Num("m^2", (), "positive", hi=1.0, lo=1e-6),
    "crank_radius": _Num("m", (), "positive", hi=10.0, lo=1e-4),
    "rod_length": _Num("m", (), "positive", hi=10.0, lo=1e-4),
    "fraction": _Num("", (), "unit_fraction"),
    # Crank speed in rad/s (pint reads "830 rpm" as 86.9 rad/s); 60-20000 rpm.
    "engine_speed": _Num("rad/s", (), "positive", hi=2100.0, lo=6.0),
    "order": _Num("", (), "positive", hi=48.0),
}
#: The drive's amplitude when it is given directly: a torque on a rotation, a force on a translation.
_AMPLITUDE = {"rotation": _Num("N*m", (), "positive", hi=1e6, lo=1e-9),
              "translation": _Num("N", (), "positive", hi=1e7, lo=1e-9)}
_SECTIONS = {
    "excitation": _EXCITATION,
    "seat": {
        "body": _Str(),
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
_DESIGN_BOUNDS = _Num("", (2,), "positive", hi=1e3, lo=1e-6)
_DESIGN_RATIO = _Num("", (), "positive", hi=1e3, lo=1e-6)
_DESIGN_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")
_ADDED_MASS = _Num("kg", (None,), "positive", hi=1e4, lo=1e-6)
_HINT_KEYS = ("kinetic", "strain", "pattern", "order")
_MODE_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*$")


# ------------------------------------------------------------------------------------------ dataclasses
def _frozen(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body: mass (kg), inertia tensor about the mass centre (kg·m², global axes), positions (m) and the
    motions it has (``dofs``, global axes, :data:`~suv_mj.model.structure.AXES` order)."""

    name: str
    mass: float
    inertia: np.ndarray
    com: np.ndarray
    size: np.ndarray
    measurement_points: np.ndarray
    dofs: tuple[str, ...] = ()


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


@dataclass(frozen=True)
class Hinge:
    """One rotation a joint frees: its stiffness (N·m/rad) and damping (N·m·s/rad)."""

    stiffness: float
    damping: float


@dataclass(frozen=True, eq=False)
class Joint:
    """A joint: ``child`` hangs from ``parent`` (a body or ground) at ``point`` (m), turning relative to it by the
    ``hinges`` (axis → :class:`Hinge`, axes of ``rx``, ``ry``, ``rz``); every other relative motion is locked."""

    key: str
    parent: str
    child: str
    point: np.ndarray
    hinges: Mapping[str, Hinge]



@dataclass(frozen=True)
class Excitation:
    """The drive: the coordinate it acts on (``drive``, ``<body>.<axis>``), its frequency (Hz), the engine speed
    ω (rad/s) and order, and its amplitude: ``amplitude`` (N·m, or N on a translation) when the file gives it,
    else the gas-torque inputs of the paper's eqs. 5–6 in SI (Pa, m², m, m, fraction)."""

    frequency: float
    pressure: float | None
    piston_area: float | None
    crank_radius: float | None
    rod_length: float | None
    fraction: float | None
    engine_speed: float
    order: float
    drive: str = ""
    amplitude: float | None = None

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
    """The driver-seat point on a body and the dB reference of its acceleration level (m/s²)."""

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


@dataclass(frozen=True)
class DesignVariable:
    """A design variable of the studies: a model key (a mass, stiffness or damping) and its bounds as ratios to
    its present value, with their provenance."""

    key: str
    lower: float
    upper: float
    source: str


@dataclass(frozen=True)
class NamedDesign:
    """A named design of the file's ``[designs.<name>]``: factors on present values (``--design <name>`` applies
    them as ``--scale``), each with its provenance, and a one-line description."""

    name: str
    ratios: Mapping[str, float]
    sources: Mapping[str, str]
    description: str = ""


@dataclass(frozen=True)
class ModeHint:
    """A hint naming a mode: the mode ``name`` is the ``order``-th mode whose energy is mostly ``kinetic`` in the
    listed body coordinates or ``strain`` in the listed joint hinges (``joints.<j>.<axis>``) and connector groups,
    optionally with the deflection ``pattern`` (one sign per connector instance of ``strain``, in file order)."""

    name: str
    kinetic: tuple[str, ...] = ()
    strain: tuple[str, ...] = ()
    pattern: tuple[float, ...] = ()
    order: int = 1


class KeyMapping(Mapping):
    """A read-only mapping by model key that also accepts schema 1's spelling of the joint keys
    (:func:`~suv_mj.model.schema1.canonical_key`); it lists the schema-2 keys."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, Any]):
        self._data = data

    def __getitem__(self, key: str) -> Any:
        try:
            return self._data[key]
        except KeyError:
            return self._data[schema1.canonical_key(key)]

    def __contains__(self, key: object) -> bool:
        return isinstance(key, str) and (key in self._data or schema1.canonical_key(key) in self._data)

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"KeyMapping({dict(self._data)!r})"


@dataclass(frozen=True, eq=False)
class _Study:
    """What the file declares for the studies and the naming, carried unchanged through overrides."""

    design: tuple[DesignVariable, ...] = ()
    added_mass: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    added_mass_source: Mapping[str, str] = field(default_factory=dict)
    mode_hints: tuple[ModeHint, ...] = ()
    name: str = ""
    description: str = ""
    designs: Mapping[str, NamedDesign] = field(default_factory=dict)
    allowed: Mapping[str, str] = field(default_factory=dict)  # [plausibility]: part → why it is real


@dataclass(frozen=True, eq=False)
class Model:
    """The validated model in SI units. Build with :func:`load`; derive variants with :meth:`with_overrides`.

    ``structure`` (:class:`~suv_mj.model.structure.Structure`) holds the bodies' coordinates in MJCF order, the
    kinematic tree of ``joints``, the drive coordinate; ``design`` the design variables, ``added_mass`` the
    added-mass blocks (kg) per body, ``mode_hints`` the file's mode-name hints.
    """

    bodies: Mapping[str, Body]
    connectors: tuple[Connector, ...]
    joints: tuple[Joint, ...]
    excitation: Excitation
    seat: Seat
    solver: Solver
    values: Mapping[str, Any] = field(repr=False)
    provenance: Mapping[str, str] = field(repr=False)
    decisions: Mapping[str, str] = field(repr=False)
    source: str = ""
    structure: Structure | None = field(default=None, repr=False)
    study: _Study = field(default_factory=_Study, repr=False)

    @property
    def design(self) -> tuple[DesignVariable, ...]:
        """The design variables the file declares (``[design.variables]``), in file order."""
        return self.study.design

    @property
    def added_mass(self) -> Mapping[str, tuple[float, ...]]:
        """The added-mass blocks (kg) per body (``[design.added_mass]``)."""
        return self.study.added_mass

    @property
    def designs(self) -> Mapping[str, NamedDesign]:
        """The named designs the file declares (``[designs.<name>]``), in file order: name → :class:`NamedDesign`."""
        return self.study.designs

    @property
    def mode_hints(self) -> tuple[ModeHint, ...]:
        """The file's mode-name hints (``[mode_names]``), in file order."""
        return self.study.mode_hints

    @property
    def name(self) -> str:
        """``meta.name`` of the file."""
        return self.study.name

    def joint(self, key: str) -> Joint:
        for j in self.joints:
            if j.key == key:
                return j
        raise KeyError(key)

    def connector(self, key: str) -> Connector:
        for c in self.connectors:
            if c.key == key:
                return c
        raise KeyError(key)

    @staticmethod
    def canonical_key(key: str) -> str:
        """Schema 2's spelling of a model key (schema 1's joint keys are aliases, :mod:`~suv_mj.model.schema1`)."""
        return schema1.canonical_key(key)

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
            key = schema1.canonical_key(o.key)
            if key in ("excitation.frequency", "excitation.engine_speed", "excitation.order"):
                given[key] = float(values[key])
        if "excitation.frequency" in given and len(given) > 1:
            f = given["excitation.frequency"]
            order = given.get("excitation.order", float(self.values["excitation.order"]))
            speed = given.get("excitation.engine_speed", float(self.values["excitation.engine_speed"]))
            of = order * speed / (2.0 * math.pi)
            if abs(f - of) > FREQUENCY_TOLERANCE * of:
                raise ModelError(f"--set excitation.frequency: {f:g} Hz is not order × engine speed ({order:g} × "
                                 f"{speed * 30 / math.pi:.6g} rpm / 60 = {of:.4g} Hz) within {FREQUENCY_TOLERANCE:.0%}; "
                                 "give the frequency or the engine speed (the other follows it), not both")
        return _build(values, dict(self.provenance), dict(self.decisions), self.source, self.study)

    def with_values(self, changes: Mapping[str, Any]) -> "Model":
        """A new model with SI values replaced by key: the fast path for studies (no unit parsing)."""
        values = dict(self.values)
        for key, v in changes.items():
            key = schema1.canonical_key(key)
            if key not in values:
                raise ModelError(f"{self.source}: {key}: unknown key")
            values[key] = v if isinstance(v, (str, tuple)) else _frozen(v)
        return _build(values, dict(self.provenance), dict(self.decisions), self.source, self.study)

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
    if not unit and spec.si:  # a number without its unit: say so, not "wrong dimension, dimensionless"
        raise ModelError(f"{where}: no unit: give the value with its unit ('<number> <unit>' in {spec.si} or any unit "
                         "of that dimension)")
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
    # A scalar (most leaves) is checked as a float: the same comparisons without numpy's reductions (a model load
    # checks a hundred leaves, and each reduction costs microseconds).
    x = float(si) if si.ndim == 0 else None
    if not (math.isfinite(x) if x is not None else np.all(np.isfinite(si))):
        raise ModelError(f"{where}: must be finite, got {si.tolist()}")
    if spec.check == "positive" and (x <= 0 if x is not None else np.any(si <= 0)):
        raise ModelError(f"{where}: must be positive, got {_fmt(si)}")
    if spec.check == "nonnegative" and (x < 0 if x is not None else np.any(si < 0)):
        raise ModelError(f"{where}: must not be negative, got {_fmt(si)}")
    if spec.check == "unit_fraction" and not (0 < si <= 1):
        raise ModelError(f"{where}: must be in (0, 1], got {_fmt(si)}")
    if spec.check == "integer" and (si < 1 or si != round(float(si))):
        raise ModelError(f"{where}: must be a positive whole number, got {_fmt(si)}")
    unit = spec.si or "(dimensionless)"
    if abs(x) > spec.hi if x is not None else np.any(np.abs(si) > spec.hi):
        raise ModelError(f"{where}: {_fmt(si)} {unit} is beyond the plausible range (|value| <= {spec.hi:g} {unit})")
    # an exact 0 of a nonnegative value is checked elsewhere
    if spec.lo > 0 and (0 < x < spec.lo if x is not None else np.any((si > 0) & (si < spec.lo))):
        raise ModelError(f"{where}: {_fmt(si)} {unit} is below the plausible range (>= {spec.lo:g} {unit})")
    return _frozen(si)


def _fmt(si: np.ndarray) -> str:
    return f"{float(si):g}" if si.ndim == 0 else str(si.tolist())


def _names(raw: Any, spec: _Names, where: str) -> tuple[str, ...]:
    """A list of names, each one of the spec's choices, none twice."""
    if not isinstance(raw, list) or not all(isinstance(x, str) for x in raw):
        raise ModelError(f"{where}: expected a list of names ({', '.join(spec.choices)})")
    for x in raw:
        if x not in spec.choices:
            raise ModelError(f"{where}: {x!r} is not one of {', '.join(spec.choices)}")
    if len(set(raw)) != len(raw):
        twice = next(x for x in raw if raw.count(x) > 1)
        raise ModelError(f"{where}: {twice!r} is listed twice")
    return tuple(raw)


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
        if isinstance(spec, _Names):
            values[f"{prefix}.{key}"], source = _names(table[key], spec, f"{where}: {prefix}.{key}"), "file"
        else:
            values[f"{prefix}.{key}"], source = _leaf(table[key], spec, f"{where}: {prefix}.{key}")
        prov[f"{prefix}.{key}"] = source


def _is_connector(key: str, v: Any) -> bool:
    """A sub-table of a body or group that is not one of its leaves: a connector table (its ``kind`` checked)."""
    return isinstance(v, dict) and key not in _BODY and "value" not in v


def _classify(doc: dict, where: str) -> tuple[list[str], list[str]]:
    """The top-level tables that are bodies (they have body keys) and connector groups (tables of connectors)."""
    bodies, groups = [], []
    for key, v in doc.items():
        if key in SECTIONS:
            continue
        if key == GROUND:
            raise ModelError(f"{where}: {key}: 'ground' names the fixed world; a body needs another name")
        if isinstance(v, dict) and any(k in _BODY for k in v):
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


def _parse_excitation(table: Any, where: str, values: dict, prov: dict) -> None:
    if not isinstance(table, dict):
        raise ModelError(f"{where}: excitation: expected a table")
    if "drive" not in table:
        raise ModelError(f"{where}: excitation.drive: missing (the coordinate the excitation acts on, "
                         "<body>.<axis>: \"engine.ry\" for the pitch of a body named engine)")
    schema = dict(_EXCITATION)
    drive = table["drive"]
    axis = drive.rpartition(".")[2] if isinstance(drive, str) else ""
    schema["amplitude"] = _AMPLITUDE["translation" if axis in TRANSLATIONS else "rotation"]
    given = [k for k in GAS_TORQUE_KEYS if k in table]
    if "amplitude" in table and given:
        raise ModelError(f"{where}: excitation.amplitude: give either the amplitude or the gas-torque inputs of "
                         f"eq. 6 ({', '.join(GAS_TORQUE_KEYS)}), not both (excitation.{given[0]} is given too)")
    optional = GAS_TORQUE_KEYS if "amplitude" in table else ("amplitude",)
    _walk_table(table, schema, "excitation", where, values, prov, optional)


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
        _walk_table({k: v for k, v in j.items() if k not in hinges}, _JOINT, p, where, values, prov)
        if not hinges:
            raise ModelError(f"{where}: {p}: frees no rotation: give at least one hinge table "
                             f"[{p}.rx], [{p}.ry] or [{p}.rz] with its stiffness and damping")
        for a in ROTATIONS:  # in axis order, as the child's coordinates
            if a in hinges:
                _walk_table(j[a], _HINGE, f"{p}.{a}", where, values, prov)


def _parse_design(table: Any, where: str) -> tuple[list, dict, dict]:
    """``[design]``: ``variables`` (key → bounds as ratios to present) and ``added_mass`` (body → blocks, kg)."""
    if not isinstance(table, dict):
        raise ModelError(f"{where}: design: expected a table")
    for key in table:
        if key not in ("variables", "added_mass"):
            raise ModelError(f"{where}: design.{key}: unknown key (known: variables, added_mass)")
    variables, added, added_source = [], {}, {}
    for key, raw in _table(table.get("variables", {}), "design.variables", where).items():
        bounds, source = _leaf(raw, _DESIGN_BOUNDS, f"{where}: design.variables.{key}")
        if not bounds[0] < bounds[1]:
            raise ModelError(f"{where}: design.variables.{key}: the bounds {bounds.tolist()} must rise (lower < upper, "
                             "ratios to present)")
        variables.append(DesignVariable(key, float(bounds[0]), float(bounds[1]), source))
    for body, raw in _table(table.get("added_mass", {}), "design.added_mass", where).items():
        blocks, source = _leaf(raw, _ADDED_MASS, f"{where}: design.added_mass.{body}")
        added[body], added_source[body] = tuple(float(x) for x in blocks), source
    return variables, added, added_source


def _parse_designs(table: Any, where: str) -> dict[str, NamedDesign]:
    """``[designs.<name>]``: ``description`` and key → ``{ value = factor, unit = "", source = ... }``."""
    out = {}
    for name, raw in _table(table, "designs", where).items():
        p = f"designs.{name}"
        if not _DESIGN_NAME.match(name):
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
    if not _DESIGN_RATIO.lo <= v <= _DESIGN_RATIO.hi:
        raise ModelError(f"{where}: {v!r} is outside {_DESIGN_RATIO.lo:g}-{_DESIGN_RATIO.hi:g} (a factor on the "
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
        if not _MODE_NAME.match(name):
            raise ModelError(f"{where}: {p}: a mode name is words of letters, digits and _ joined by dots")
        if not isinstance(raw, dict):
            raise ModelError(f"{where}: {p}: expected {{ kinetic = ... }} or {{ strain = ... }}")
        for key in raw:
            if key not in _HINT_KEYS:
                raise ModelError(f"{where}: {p}.{key}: unknown key (known: {', '.join(_HINT_KEYS)})")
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
        order = raw.get("order", 1)
        if isinstance(order, bool) or not isinstance(order, int) or order < 1:
            raise ModelError(f"{where}: {p}.order: expected a whole number of at least 1")
        out.append(ModeHint(name, tuple(targets) if kind == "kinetic" else (),
                            tuple(targets) if kind == "strain" else (), tuple(float(x) for x in pattern), order))
    return out


def _parse_tree(doc: dict, where: str) -> tuple[dict, dict, dict, _Study]:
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
    _parse_excitation(doc["excitation"], where, values, prov)
    for name in ("seat", "solver"):
        _walk_table(doc[name], _SECTIONS[name], name, where, values, prov)
    for name in bodies:
        table = doc[name]
        if "dofs" not in table:
            raise ModelError(f"{where}: {name}.dofs: missing: a body lists the motions it has, any of "
                             f"{', '.join(AXES)} (global axes), e.g. dofs = [\"z\", \"rx\", \"ry\"]")
        if table["dofs"] == []:
            raise ModelError(f"{where}: {name}.dofs: no dofs: a body needs at least one motion of "
                             f"{', '.join(AXES)}; a part that does not move belongs to the body it is fixed to")
        _walk_table({k: v for k, v in table.items() if not _is_connector(k, v)}, _BODY, name, where, values, prov)
        for group, sub in table.items():
            if _is_connector(group, sub):
                _walk_table(sub, _CONNECTOR, f"{name}.{group}", where, values, prov)
    for name in groups:
        for group, sub in doc[name].items():
            _walk_table(sub, _CONNECTOR, f"{name}.{group}", where, values, prov)
    _parse_joints(doc.get("joints", {}), bodies, where, values, prov)
    variables, added, added_source = _parse_design(doc.get("design", {}), where)
    hints = _parse_hints(doc.get("mode_names", {}), where)
    designs = _parse_designs(doc.get("designs", {}), where)
    allowed, bad = plausibility.parse_allowed(doc.get(plausibility.SECTION, {}))
    _refuse(bad, where)
    study = _Study(tuple(variables), MappingProxyType(added), MappingProxyType(added_source), tuple(hints),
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


def loads(text: str, source: str = "<string>", overrides: Iterable[Override] = ()) -> Model:
    """:func:`load` from a string (``source`` names it in messages)."""
    if not text.strip():
        raise ModelError(f"{source}: the file is empty")
    try:
        doc = pickle.loads(_toml_document(text))
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: malformed TOML: {exc}") from None
    values, prov, decisions, study = _parse_tree(doc, source)
    model = _build(values, prov, decisions, source, study)
    overrides = list(overrides)
    return model.with_overrides(overrides) if overrides else model


def dumps(model: Model) -> str:
    """The model as a model file (schema 2) in SI units, with every provenance: :func:`loads` gives the same model
    back."""
    st = model.study
    doc: dict[str, Any] = {"meta": {"name": st.name or "model", "schema": SCHEMA,
                                    "description": f"resolved from {model.source} (SI units)"},
                           "decisions": dict(model.decisions)}
    for key, v in model.values.items():
        *path, leaf = key.split(".")
        node = doc
        for part in path:
            node = node.setdefault(part, {})
        spec = _spec_for(key, model.values)
        if isinstance(spec, _Str):
            node[leaf] = v
        elif isinstance(spec, _Names):
            node[leaf] = list(v)
        elif np.ndim(v) == 0:
            node[leaf] = {"value": f"{float(v)!r} {spec.si}".strip(), "source": model.provenance.get(key, "file")}
        else:
            node[leaf] = {"value": np.asarray(v).tolist(), "unit": spec.si, "source": model.provenance.get(key, "file")}
    design: dict[str, Any] = {}
    if st.design:
        design["variables"] = {d.key: {"value": [d.lower, d.upper], "unit": "", "source": d.source} for d in st.design}
    if st.added_mass:
        design["added_mass"] = {b: {"value": list(v), "unit": "kg", "source": st.added_mass_source[b]}
                                for b, v in st.added_mass.items()}
    if design:
        doc["design"] = design
    if st.designs:
        doc["designs"] = {d.name: {**({"description": d.description} if d.description else {}),
                                   **{k: {"value": r, "unit": "", "source": d.sources[k]} for k, r in d.ratios.items()}}
                          for d in st.designs.values()}
    if st.allowed:
        doc[plausibility.SECTION] = dict(st.allowed)
    if st.mode_hints:
        doc["mode_names"] = {h.name: {k: v for k, v in (
            ("kinetic", list(h.kinetic)), ("strain", list(h.strain)), ("pattern", list(h.pattern)),
            ("order", h.order)) if v and not (k == "order" and v == 1)} for h in st.mode_hints}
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
def _bodies_of(values: Mapping[str, Any]) -> list[str]:
    """The body names of a values mapping, in file order (each body has a ``dofs`` key)."""
    return [k[: -len(".dofs")] for k in values if k.endswith(".dofs")]


def _spec_for(key: str, values: Mapping[str, Any]) -> _Num | _Str | _Names:
    head, _, leaf = key.rpartition(".")
    section = head.split(".")[0]
    if head == "excitation" and leaf == "amplitude":
        axis = str(values.get("excitation.drive", "")).rpartition(".")[2]
        return _AMPLITUDE["translation" if axis in TRANSLATIONS else "rotation"]
    if head in _SECTIONS:
        return _SECTIONS[head][leaf]
    if section == "joints":
        return _HINGE[leaf] if head.count(".") == 2 else _JOINT[leaf]
    if f"{head}.dofs" in values:
        return _BODY[leaf]
    return _CONNECTOR[leaf]


def _apply(values: dict, o: Override, where: str) -> None:
    label = f"--{o.op} {o.key}"
    key = schema1.canonical_key(o.key)
    if key not in values:
        raise ModelError(f"{label}: unknown key (not in {where})")
    spec = _spec_for(key, values)
    body_mass = key.endswith(".mass") and f"{key[: -len('.mass')]}.dofs" in values
    if isinstance(spec, _Names):
        raise ModelError(f"{label}: a body's motions are the model's structure: edit the model file to change them")
    if o.op == "set":
        if isinstance(spec, _Str):
            if not isinstance(o.value, str):
                raise ModelError(f"{label}: expected a name, got {type(o.value).__name__}")
            values[key] = _check_choice(o.value, spec, label)
            return
        if isinstance(o.value, str):
            text = o.value.strip()
            si = _parse_vector_text(text, spec, label) if text.startswith("[") else _parse_scalar_text(text, spec, label)
        else:
            si = np.asarray(o.value, dtype=float)
        old = values[key]
        values[key] = _check_num(si, spec, label)
        if body_mass:
            _scale_inertia(values, key, float(values[key]) / float(old))
    elif o.op == "scale":
        if isinstance(spec, _Str):
            raise ModelError(f"{label}: is not a number and cannot be scaled")
        values[key] = _check_num(values[key] * float(o.value), spec, label)
        if body_mass:
            _scale_inertia(values, key, float(o.value))
    else:  # pragma: no cover - programming error
        raise ValueError(o.op)
    if key in ("excitation.engine_speed", "excitation.order"):  # the frequency follows the engine
        values["excitation.frequency"] = _frozen(
            float(values["excitation.order"]) * float(values["excitation.engine_speed"]) / (2.0 * math.pi))
    elif key == "excitation.frequency":  # and an engine speed follows an overridden frequency (same order)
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


def _body_name(name: str, known: Iterable[str], key: str, where: str, ground: bool) -> str:
    if name in known or (ground and name == GROUND):
        return name
    choices = ", ".join(known) + ("; or ground" if ground else "")
    raise ModelError(f"{where}: {key}: {name!r} is not one of the model's bodies ({choices})")


def _build(values: dict, prov: dict, decisions: dict, where: str, study: _Study) -> Model:
    names = _bodies_of(values)
    bodies = {}
    for name in names:
        tensor = _inertia_tensor(values[f"{name}.inertia"])
        eig = np.linalg.eigvalsh(tensor)
        if eig[0] <= 0:
            raise ModelError(f"{where}: {name}.inertia: not positive definite (principal moments {np.round(eig, 6).tolist()})")
        if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
            raise ModelError(f"{where}: {name}.inertia: principal moments {np.round(eig, 6).tolist()} "
                             "violate the triangle inequality (no rigid body has them)")
        dofs = tuple(a for a in AXES if a in values[f"{name}.dofs"])
        bodies[name] = Body(name, float(values[f"{name}.mass"]), _frozen(tensor), values[f"{name}.com"],
                            values[f"{name}.size"], values[f"{name}.measurement_points"], dofs)
    connectors = []
    groups = sorted({k.rsplit(".", 1)[0] for k in values if k.endswith(".kind")})
    for g in groups:
        points, dirs = values[f"{g}.points"], values[f"{g}.directions"]
        if len(points) != len(dirs):
            raise ModelError(f"{where}: {g}.directions: {len(dirs)} directions for {len(points)} points")
        norms = np.linalg.norm(dirs, axis=1)
        if np.any(norms < 1e-9):
            raise ModelError(f"{where}: {g}.directions: a direction is the zero vector")
        a = _body_name(values[f"{g}.body_a"], names, f"{g}.body_a", where, ground=True)
        b = _body_name(values[f"{g}.body_b"], names, f"{g}.body_b", where, ground=False)
        if a == b:
            raise ModelError(f"{where}: {g}: body_a and body_b are both {a!r}")
        connectors.append(Connector(g, values[f"{g}.kind"], a, b, float(values[f"{g}.stiffness"]),
                                    float(values[f"{g}.damping"]), points, _frozen(dirs / norms[:, None])))
    joints = []
    for key in [k[len("joints."): -len(".parent")] for k in values if k.startswith("joints.") and k.endswith(".parent")]:
        p = f"joints.{key}"
        hinges = {a: Hinge(float(values[f"{p}.{a}.stiffness"]), float(values[f"{p}.{a}.damping"]))
                  for a in ROTATIONS if f"{p}.{a}.stiffness" in values}
        joints.append(Joint(key, values[f"{p}.parent"], values[f"{p}.child"], values[f"{p}.point"],
                            MappingProxyType(hinges)))
    try:
        structure = build_structure({n: bodies[n].dofs for n in names},
                                    [(j.key, j.parent, j.child, tuple(j.hinges), j.point) for j in joints],
                                    {n: bodies[n].com for n in names}, values["excitation.drive"])
    except StructureError as exc:
        raise ModelError(f"{where}: {exc}") from None
    bodies = {n: bodies[n] for n in structure.bodies}  # MJCF order
    _refuse(geometry.placement_message(bodies, connectors, joints, (values["seat.body"], values["seat.point"])), where)
    _check_restrained(structure, bodies, connectors, joints, where)
    _refuse(restraint.zero_stiffness(structure, bodies, connectors, joints), where)
    _check_parts(bodies, connectors, joints, where, study.allowed)
    ex = _excitation(values, structure, where)
    seat = Seat(_body_name(values["seat.body"], names, "seat.body", where, ground=False), values["seat.point"],
                float(values["seat.level_reference"]))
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
    _check_study(study, values, bodies, connectors, joints, structure, where)
    return Model(MappingProxyType(bodies), tuple(connectors), tuple(joints), ex, seat, solver,
                 KeyMapping(MappingProxyType(values)), KeyMapping(MappingProxyType(prov)), MappingProxyType(decisions), where,
                 structure, study)


def _refuse(message: str | None, where: str) -> None:
    """Raise the message of a check of its own module (None: the check passed) as the file's ModelError."""
    if message:
        raise ModelError(f"{where}: {message}")


def _excitation(values: Mapping[str, Any], structure: Structure, where: str) -> Excitation:
    g = {k: float(values[f"excitation.{k}"]) if f"excitation.{k}" in values else None for k in GAS_TORQUE_KEYS}
    amplitude = float(values["excitation.amplitude"]) if "excitation.amplitude" in values else None
    if amplitude is None and structure.drive.rpartition(".")[2] in TRANSLATIONS:
        raise ModelError(f"{where}: excitation.drive: {structure.drive!r} is a translation, and the gas torque of eq. 6 "
                         "is a torque: drive a rotation, or give excitation.amplitude as a force (N)")
    ex = Excitation(float(values["excitation.frequency"]), g["pressure"], g["piston_area"], g["crank_radius"],
                    g["rod_length"], g["fraction"], float(values["excitation.engine_speed"]),
                    float(values["excitation.order"]), structure.drive, amplitude)
    if abs(ex.frequency - ex.order_frequency) > FREQUENCY_TOLERANCE * ex.order_frequency:
        raise ModelError(f"{where}: excitation.frequency: {ex.frequency:g} Hz is not order × engine speed "
                         f"({ex.order:g} × {ex.rpm:.6g} rpm / 60 = {ex.order_frequency:.4g} Hz) within "
                         f"{FREQUENCY_TOLERANCE:.0%}; a file gives both, so set excitation.engine_speed = "
                         f"\"{ex.frequency * 60 / ex.order:.6g} rpm\" too (an override of one moves the other), or use --rpm")
    return ex


#: A part's own natural frequency on its connectors (the others held still) outside this band (Hz) is a unit slip.
PART_FREQUENCY_BAND = (0.1, 200.0)
#: The most time steps the shortest converged idle run (three FFT windows) may take (36 steps per period: 3024).
MAX_TIME_STEPS = 2_000_000
#: A seat point farther than this (m) outside its body's box (mass centre ± size/2) is on the wrong body. The boxes
#: are for display and centred on the calibrated mass centre, so the shipped seat lies 0.25 m outside its box and a
#: 5 cm move of it (the design claim's robustness check) must still pass.
SEAT_BOX_MARGIN = 0.4


def part_frequencies(bodies: Mapping[str, Body], connectors: Iterable[Connector],
                     joints: Iterable[Joint] = ()) -> dict[str, dict[str, float]]:
    """Each part's own natural frequencies (Hz) on its connectors with every other part held still.

    Along a translation axis a: sqrt(Σ k (d·a)² / m)/2π over the connectors' instances; about a rotation axis:
    sqrt(K/I)/2π with K = Σ k ((r × d)·a)² about the mass centre plus the stiffness of the joint hinges about that
    axis of the joints the body is part of. Computed for the body's own motions (``dofs``; a body with none given,
    for the bounce and the two tilts); a motion with no stiffness is left out.

    Returns
    -------
    dict
        Body name → axis (``"z"``, ``"rx"``, …) → frequency in Hz (only the motions that have a stiffness).
    """
    out: dict[str, dict[str, float]] = {}
    connectors, joints = list(connectors), list(joints)
    arms = _arm_squares(tuple((name, b.dofs, b.com.tobytes()) for name, b in bodies.items()),
                        tuple((c.body_a, c.body_b, c.points.tobytes(), c.directions.tobytes(), c.points.shape)
                              for c in connectors))
    for name, b in bodies.items():
        axes = b.dofs or ("z", "rx", "ry")
        k = {a: 0.0 for a in axes}
        for i, a, g in arms[name]:
            k[a] += connectors[i].stiffness * g
        for j in joints:
            if name in (j.parent, j.child):
                for a, h in j.hinges.items():
                    if a in k:
                        k[a] += h.stiffness
        f = {}
        for a in axes:
            inertia = b.mass if a in TRANSLATIONS else float(axis_vector(a) @ b.inertia @ axis_vector(a))
            if k[a] > 0:
                f[a] = math.sqrt(k[a] / inertia) / (2 * math.pi)
        out[name] = f
    return out


@functools.lru_cache(maxsize=64)
def _arm_squares(bodies: tuple, connectors: tuple) -> dict[str, tuple[tuple[int, str, float], ...]]:
    """Body name → (connector index, axis, Σ (d·a)² or Σ ((r × d)·a)² over its instances) of :func:`part_frequencies`,
    in the order it sums them: the geometry's part, computed once for every variant a study or a fit builds (only
    the masses and stiffnesses change), the stiffness times it summed as before."""
    out = {}
    for name, dofs, com in bodies:
        com = np.frombuffer(com)
        terms = []
        for i, (a_body, b_body, points, directions, shape) in enumerate(connectors):
            if name not in (a_body, b_body):
                continue
            r, d = np.frombuffer(points).reshape(shape) - com, np.frombuffer(directions).reshape(shape)
            for a in dofs or ("z", "rx", "ry"):
                # the axis's component of d, or of the arm r × d (np.cross's own products, without its overhead)
                ax = AXES.index(a) % 3
                j, m = (ax + 1) % 3, (ax + 2) % 3
                along = d[:, ax] if a in TRANSLATIONS else r[:, j] * d[:, m] - r[:, m] * d[:, j]
                terms.append((i, a, float(np.sum(along ** 2))))
        out[name] = tuple(terms)
    return out


def _check_parts(bodies, connectors, joints, where: str, allowed: Mapping[str, str] = MappingProxyType({})) -> None:
    """Refuse a part whose own frequency shows a unit slip (``"11.5 g"``, ``"53.3 kN/mm"``, a suspension in N/m),
    naming its keys, before the time-step guard would blame ``solver.steps_per_period`` for it
    (:mod:`~suv_mj.model.plausibility`: bodies, connector groups and hinges, both ways, ``[plausibility]`` accepting
    a real part); and a connector group that repeats another under a new name (same kind and bodies, either way
    round, the same points and lines of action in any order): a pasted copy that would double the part's stiffness."""
    pair = _duplicate_connectors(tuple((c.kind, c.body_a, c.body_b, c.points.tobytes(), c.directions.tobytes(),
                                        c.points.shape) for c in connectors))
    if pair is not None:
        c, other = connectors[pair[0]], connectors[pair[1]]
        raise ModelError(f"{where}: {c.key}: duplicates {other.key} (the same kind, bodies, points and "
                         "directions under another name, which would double its stiffness); remove one")
    _refuse(plausibility.part_message(part_frequencies(bodies, connectors, joints), bodies, connectors, joints,
                                      allowed, PART_FREQUENCY_BAND), where)


@functools.lru_cache(maxsize=64)
def _duplicate_connectors(connectors: tuple) -> tuple[int, int] | None:
    """(i, h) of the first connector group ``i`` that repeats an earlier one ``h`` (same kind and bodies, either way
    round, the same points and lines of action in any order), or None: it depends on the geometry alone, so it is
    computed once for every variant a study or a fit builds."""
    def lines(points, directions, shape):  # each instance as its point and its line of action (d and -d: one line)
        p, d = np.frombuffer(points).reshape(shape), np.frombuffer(directions).reshape(shape)
        d = d * np.where(d[np.arange(len(d)), np.argmax(np.abs(d), 1)] < 0, -1.0, 1.0)[:, None]
        rows = np.round(np.hstack([p, d]), 9)
        return rows[np.lexsort(rows.T[::-1])]

    memo: dict[int, np.ndarray] = {}  # each connector's lines computed once, not once per pair

    def lines_of(i: int) -> np.ndarray:
        if i not in memo:
            memo[i] = lines(*connectors[i][3:])
        return memo[i]

    for i, (kind, a, b, _, _, shape) in enumerate(connectors):
        for h, (kind_h, a_h, b_h, _, _, shape_h) in enumerate(connectors[:i]):
            if (kind, {a, b}, shape[0]) == (kind_h, {a_h, b_h}, shape_h[0]) and np.array_equal(lines_of(i), lines_of(h)):
                return i, h
    return None


def _check_restrained(structure: Structure, bodies: Mapping[str, Body], connectors, joints, where: str) -> None:
    """Refuse a motion that no connector or joint restrains, naming the body and the direction.

    Each connector instance and each joint hinge counts with unit stiffness: the structure, not its values, must
    hold every combination of the coordinates (a stiffness set to zero is the linear analysis's rigid-body mode).
    """
    key = (structure.coordinates, tuple(map(tuple, (b.com for b in bodies.values()))),
           tuple((c.body_a, c.body_b, c.points.tobytes(), c.directions.tobytes()) for c in connectors),
           tuple((j.child, j.point.tobytes(), tuple(j.hinges)) for j in joints))
    message = _unrestrained(key, structure, bodies, connectors)
    if message:
        raise ModelError(f"{where}: {message}")


_RESTRAINT_CACHE: dict = {}


def _unrestrained(key, structure: Structure, bodies: Mapping[str, Body], connectors) -> str:
    if key in _RESTRAINT_CACHE:
        return _RESTRAINT_CACHE[key]
    n = structure.size
    scale = np.ones(n)  # rotations in metres at the body's size, so that both kinds of column weigh alike
    for i, c in enumerate(structure.coordinates):
        body, _, axis = c.rpartition(".")
        if axis in ROTATIONS:
            scale[i] = max(float(np.linalg.norm(bodies[body].size)), 1e-3)
    rows = [e @ (structure.point_jacobian(c.body_b, p) - structure.point_jacobian(c.body_a, p))
            for c in connectors for p, e in zip(c.points, c.directions)]
    for body in structure.joint_of:  # each hinge of a joint child: its own coordinate
        for axis in structure.dofs[body]:
            rows.append(np.eye(n)[structure.index(f"{body}.{axis}")])
    R = np.array(rows).reshape(-1, n) / scale[None, :] if rows else np.zeros((0, n))
    K = R.T @ R
    w, v = np.linalg.eigh(K)
    message = ""
    if w[0] <= 1e-9 * max(w[-1], 1e-300) or len(rows) == 0:
        message = _free_motion(structure, bodies, v[:, 0] / scale)
    if len(_RESTRAINT_CACHE) > 256:
        _RESTRAINT_CACHE.clear()
    _RESTRAINT_CACHE[key] = message
    return message


def _free_motion(structure: Structure, bodies: Mapping[str, Body], q: np.ndarray) -> str:
    """The free motion ``q`` named by the coordinates that move in it (``frame_front.x is free: …``): a body carried
    along by a free parent moves as much as the parent, so its name would point at the wrong table."""
    return restraint.free_motion(structure, bodies, q)


def _check_study(study: _Study, values: Mapping[str, Any], bodies, connectors, joints, structure, where: str) -> None:
    """The design variables, the added-mass blocks and the mode-name hints name things the model has."""
    variable_keys = {f"{b}.mass" for b in bodies}
    variable_keys |= {f"{c.key}.{q}" for c in connectors for q in ("stiffness", "damping")}
    variable_keys |= {f"joints.{j.key}.{a}.{q}" for j in joints for a in j.hinges for q in ("stiffness", "damping")}
    seen: dict[str, str] = {}
    for d in study.design:
        key = schema1.canonical_key(d.key)
        if key not in variable_keys:
            raise ModelError(f"{where}: design.variables.{d.key}: not a mass, stiffness or damping of the model "
                             "(<body>.mass, <connector>.stiffness|damping, joints.<j>.<axis>.stiffness|damping)")
        if key in seen:
            raise ModelError(f"{where}: design.variables.{d.key}: the same variable as design.variables.{seen[key]}")
        seen[key] = d.key
    for d in study.designs.values():
        for key in d.ratios:
            if schema1.canonical_key(key) not in variable_keys:
                raise ModelError(f"{where}: designs.{d.name}.{key}: not a mass, stiffness or damping of the model "
                                 "(<body>.mass, <connector>.stiffness|damping, joints.<j>.<axis>.stiffness|damping)")
    for body in study.added_mass:
        if body not in bodies:
            raise ModelError(f"{where}: design.added_mass.{body}: {body!r} is not a body of the model "
                             f"(bodies: {', '.join(bodies)})")
    hinges = {f"joints.{j.key}.{a}" for j in joints for a in j.hinges}
    groups = {c.key: c.count for c in connectors}
    for h in study.mode_hints:
        p = f"mode_names.{h.name}"
        for t in h.kinetic:
            if t not in structure.coordinates:
                raise ModelError(f"{where}: {p}.kinetic: {t!r} is not a body coordinate of the model "
                                 f"(e.g. {', '.join(structure.coordinates[:3])})")
        for t in h.strain:
            if t not in hinges and t not in groups:
                raise ModelError(f"{where}: {p}.strain: {t!r} is neither a joint hinge (joints.<j>.<axis>) nor a "
                                 "connector group of the model")
        if h.pattern:
            count = sum(groups.get(t, 0) for t in h.strain)
            if any(t in hinges for t in h.strain) or len(h.pattern) != count:
                raise ModelError(f"{where}: {p}.pattern: {len(h.pattern)} signs for the {count} connector instances "
                                 "of strain (a pattern goes with connector groups only)")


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
