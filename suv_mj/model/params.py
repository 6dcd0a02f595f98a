"""Typed parameters: a :class:`Param` handle per model quantity and the immutable :class:`ParamSet` of values that
makes a variant (:meth:`suv_mj.model.Model.with_params`, the one way to make one).

A key is parsed once, where its text enters: ``--set``/``--scale`` words (:meth:`ParamSet.from_overrides`), a
design's SI values (:meth:`ParamSet.of`) or ratios on present values (:meth:`ParamSet.scaled`) all give a
:class:`ParamSet` of resolved (schema 2) keys and checked SI values. What a change implies is part of the set, so
that a variant's values, parts, provenance and digest always agree: a body's inertia follows its mass (unless the
set gives the inertia), and the excitation frequency and the engine speed follow each other (order × speed).
A value may be a number, an array (a point, the directions of a connector group) or a name; a parameter's
descriptor (:mod:`~suv_mj.model.schema`) checks it, so a table or a curve is a parameter like any other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Iterable, Iterator, Mapping

import numpy as np

from . import schema1
from .characteristic_parts import characteristic_keys
from .checks import FREQUENCY_TOLERANCE
from .errors import ModelError
from .geometry import is_geometry_key
from .schema import CHARACTERISTICS, Flag, Names, Num, Str, spec_for
from .units import check_choice, check_number, frozen, parse_scalar_text, parse_vector_text

__all__ = ["FREQUENCY_KEYS", "Override", "Param", "ParamSet", "ParamTable", "parse_override"]

#: The excitation keys that move each other: the frequency is order × engine speed.
FREQUENCY_KEYS = ("excitation.frequency", "excitation.engine_speed", "excitation.order")
_PART_LEAVES = ("mass", "inertia", "stiffness", "damping")


@dataclass(frozen=True)
class Override:
    """One ``--set KEY=VALUE`` (value: a string with unit, or an SI number) or ``--scale KEY=FACTOR``, as given."""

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


@dataclass(frozen=True)
class Param:
    """A handle to one quantity of a model.

    ``key``: its resolved (schema 2) key; ``spec``: its descriptor (SI unit, shape, checks); ``role``: ``part`` (a
    mass, inertia, stiffness or damping: the parametric path varies it), ``geometry`` (a point, direction, place or
    connection: a variant gets a geometry of its own), ``drive``, ``solver`` or ``seat``; ``characteristic`` (a
    leaf of a connector group's dynamic-stiffness table, hydromount or force curve) and ``static`` (the ``[static]``
    loads): a variant that changes one is built afresh; ``structure`` (a body's motions: not a parameter a variant
    may change); ``provenance``: where the model's value comes from; ``aliases``: other spellings of the key
    (schema 1's joint keys).
    """

    key: str
    spec: Num | Str | Names | Flag
    role: str
    provenance: str = ""
    aliases: tuple[str, ...] = ()

    @property
    def unit(self) -> str:
        """The SI unit of its values (``""``: dimensionless or a name)."""
        return getattr(self.spec, "si", "")

    def check(self, value: Any, where: str) -> Any:
        """``value`` (SI) checked against the descriptor: a read-only array, or a name."""
        if isinstance(self.spec, Names):
            raise ModelError(f"{where}: a body's motions are the model's structure: edit the model file to change them")
        if isinstance(self.spec, Str):
            if not isinstance(value, str):
                raise ModelError(f"{where}: expected a name, got {type(value).__name__}")
            return check_choice(value, self.spec, where)
        if isinstance(self.spec, Flag):
            if isinstance(value, bool) or value in ("true", "false"):
                return value if isinstance(value, bool) else value == "true"
            raise ModelError(f"{where}: expected true or false, got {value!r}")
        if isinstance(value, str):
            text = value.strip()
            si = parse_vector_text(text, self.spec, where) if text.startswith("[") else \
                parse_scalar_text(text, self.spec, where)
        else:
            si = np.asarray(value, dtype=float)
        return check_number(si, self.spec, where)


def _role(key: str, values: Mapping[str, Any]) -> str:
    head, _, leaf = key.rpartition(".")
    if leaf == "dofs" and f"{head}.dofs" in values:
        return "structure"
    if is_geometry_key(key, values):
        return "geometry"
    if head.startswith(("excitation.", "transients.")):  # the engine, its speed, components, transients: no K, M, C
        return "drive"
    if head in ("excitation", "solver", "seat"):
        return {"excitation": "drive"}.get(head, head)
    group, _, table = head.rpartition(".")
    if table in CHARACTERISTICS and f"{group}.kind" in values:
        return "characteristic"
    if head == "static":
        return "static"
    return "part" if leaf in _PART_LEAVES else "geometry"


class ParamTable(Mapping):
    """The parameters of one model by resolved key (:class:`Param`); schema 1's spellings of the joint keys resolve
    to the same handles. Built from a model's values and provenance."""

    __slots__ = ("_values", "_provenance", "_source", "_params")

    def __init__(self, values: Mapping[str, Any], provenance: Mapping[str, str], source: str):
        self._values, self._provenance, self._source = values, provenance, source
        self._params: dict[str, Param] = {}

    def __getitem__(self, key: str) -> Param:
        key = schema1.canonical_key(key)
        if key not in self._params:
            if key not in self._values:
                raise KeyError(key)
            legacy = schema1.legacy_key(key)
            self._params[key] = Param(key, spec_for(key, self._values), _role(key, self._values),
                                      self._provenance.get(key, ""), (legacy,) if legacy else ())
        return self._params[key]

    def __contains__(self, key: object) -> bool:
        return isinstance(key, str) and schema1.canonical_key(key) in self._values

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def resolve(self, key: str, label: str) -> Param:
        """The parameter ``key`` names, or a one-line :class:`ModelError` starting with ``label``."""
        if key not in self:
            raise ModelError(f"{label}: unknown key (not in {self._source})")
        return self[key]


@dataclass(frozen=True, eq=False)
class ParamSet(Mapping):
    """An immutable set of parameter values (SI) by resolved key, each with its provenance: what a variant changes.

    Build with :meth:`of`, :meth:`scaled` or :meth:`from_overrides` against the model it varies; ``given`` are the
    keys the caller gave (the others follow from them: a mass's inertia, the frequency an engine speed moves).
    Sets combine with ``|`` (the right one wins on a key both give).
    """

    data: Mapping[str, Any]
    sources: Mapping[str, str]
    given: tuple[str, ...] = ()

    def __getitem__(self, key: str) -> Any:
        return self.data[schema1.canonical_key(key)]

    def __contains__(self, key: object) -> bool:
        return isinstance(key, str) and schema1.canonical_key(key) in self.data

    def __iter__(self) -> Iterator[str]:
        return iter(self.data)

    def __len__(self) -> int:
        return len(self.data)

    def __or__(self, other: "ParamSet") -> "ParamSet":
        return ParamSet(MappingProxyType({**self.data, **other.data}),
                        MappingProxyType({**self.sources, **other.sources}),
                        tuple(dict.fromkeys(self.given + other.given)))

    def __repr__(self) -> str:
        return f"ParamSet({ {k: _plain(v) for k, v in self.data.items()} !r})"

    def ratios(self, model) -> dict[str, float]:
        """The given scalar values as ratios to ``model``'s present values."""
        return {k: float(self.data[k]) / float(model.values[k]) for k in self.given
                if np.ndim(self.data[k]) == 0 and not isinstance(self.data[k], str)}

    @classmethod
    def of(cls, model, values: Mapping[str, Any], source: str = "set") -> "ParamSet":
        """SI ``values`` (or texts with units) by key on ``model``; ``source`` is their provenance."""
        return cls._apply(model, (("set", k, v, source) for k, v in values.items()))

    @classmethod
    def scaled(cls, model, factors: Mapping[str, float], source: str = "scaled") -> "ParamSet":
        """``model``'s present values times ``factors`` by key (a mass's inertia by the same factor)."""
        return cls._apply(model, (("scale", k, f, source) for k, f in factors.items()))

    @classmethod
    def from_overrides(cls, model, overrides: Iterable[Override]) -> "ParamSet":
        """``--set``/``--scale`` overrides on ``model``, applied in order; each value's provenance is its option."""
        return cls._apply(model, ((o.op, o.key, o.value, f"--{o.op} {o.key}={_plain(o.value)}") for o in overrides),
                          labels=True)

    @classmethod
    def _apply(cls, model, steps, *, labels: bool = False) -> "ParamSet":
        """Each (op, key, value, source) in order on a working copy of ``model``'s values, with what follows from
        it: a quantity the set gives itself never follows another (a given inertia stays as given)."""
        work: dict[str, Any] = {}
        sources: dict[str, str] = {}
        frequency: dict[str, float] = {}  # the drive's keys as given: one moves the others, two must agree
        values, params = model.values, model.params
        resolved, spelled = [], {}
        for op, key, value, source in steps:
            label = f"--{op} {key}" if labels else f"{model.source}: {key}"
            param = params.resolve(key, label)
            if param.key in spelled:  # one value per parameter, whatever its spelling (schema 1's aliases)
                raise ModelError(f"{label}: the same parameter as {spelled[param.key]} ({param.key}); give one value "
                                 "per parameter")
            spelled[param.key] = f"--{op} {key}" if labels else key
            resolved.append((op, param, value, source, label))
        given = tuple(dict.fromkeys(param.key for _, param, _, _, _ in resolved))
        for op, param, value, source, label in resolved:
            key = param.key
            old = work.get(key, values[key])
            if isinstance(param.spec, Names):
                raise ModelError(f"{label}: a body's motions are the model's structure: edit the model file to "
                                 "change them")
            if op == "set":
                new = param.check(value, label)
            else:
                if not isinstance(param.spec, Num):
                    raise ModelError(f"{label}: is not a number and cannot be scaled")
                new = check_number(np.asarray(old, dtype=float) * float(value), param.spec, label)
            work[key], sources[key] = new, source
            ikey = key[: -len("mass")] + "inertia"
            if key.endswith(".mass") and ikey in values and ikey not in given and f"{key[:-5]}.dofs" in values:
                # a part made heavier keeps its shape: its inertia scales with its mass
                factor = float(value) if op == "scale" else float(new) / float(old)
                work[ikey] = frozen(work.get(ikey, values[ikey]) * factor)
                sources[ikey] = f"follows {key} ({source})"
            group, _, leaf = key.rpartition(".")
            if leaf in ("stiffness", "damping") and characteristic_keys(values, group):
                _follow_characteristic(work, values, key, op, value, old, new, sources, source, given, label)
            if key in FREQUENCY_KEYS:
                _follow_frequency(work, values, key, sources, source, given)
                frequency[key] = float(work[key])
        _check_frequency(frequency, values)
        return cls(MappingProxyType(work), MappingProxyType(sources), given)


#: What follows a connector group's stiffness or damping in its characteristic (``--scale <group>.stiffness=a``
#: multiplies the whole characteristic by a: K*(ω) → a·K*(ω), a curve's forces → a × forces; ``--scale
#: <group>.damping=b`` multiplies its dissipation by b). ``loss`` marks the table's loss stiffness K″ = |K*| sin δ.
_FOLLOWS = {
    ("dynamic_stiffness", "stiffness"): ("magnitude",),
    ("dynamic_stiffness", "damping"): ("loss",),
    ("hydromount", "stiffness"): ("rubber_stiffness", "rubber_damping", "chamber_stiffness", "bellows_stiffness",
                                  "fluid_mass", "track_damping", "decoupler_mass", "decoupler_damping",
                                  "decoupler_stiffness"),
    ("hydromount", "damping"): ("rubber_damping", "track_damping", "decoupler_damping"),
    ("force_curve", "stiffness"): ("force", "compression_rate", "tension_rate"),
    ("force_curve", "damping"): (),  # the damper beside the curve is the group's damping itself
}


def _follow_characteristic(work: dict, values: Mapping[str, Any], key: str, op: str, value: Any, old: Any, new: Any,
                           sources: dict, source: str, given: tuple[str, ...], label: str) -> None:
    """A group's characteristic follows its stiffness or damping (:data:`_FOLLOWS`), unless the set gives it."""
    group, _, leaf = key.rpartition(".")
    table = characteristic_keys(values, group)[0]
    if op == "scale":
        factor = float(value)
    elif float(old) > 0:
        factor = float(new) / float(old)
    else:
        raise ModelError(f"{label}: the group's characteristic ({group}.{table}) cannot follow a {leaf} set from 0; "
                         f"scale it, or set the {table}'s own values")
    p = f"{group}.{table}"
    get = lambda k: np.asarray(work.get(k, values[k]), dtype=float)  # noqa: E731
    for name in _FOLLOWS[(table, leaf)]:
        if name == "loss":
            m, d = f"{p}.magnitude", f"{p}.loss_angle"
            if m in given or d in given:
                continue
            k = get(m) * np.exp(1j * get(d))
            k = k.real + 1j * factor * k.imag
            updated = {m: np.abs(k), d: np.angle(k)}
        elif f"{p}.{name}" in values and f"{p}.{name}" not in given:
            updated = {f"{p}.{name}": get(f"{p}.{name}") * factor}
        else:
            continue
        for k, v in updated.items():
            work[k] = check_number(np.asarray(v, dtype=float), spec_for(k, values), label)
            sources[k] = f"follows {key} ({source})"


def _follow_frequency(work: dict, values: Mapping[str, Any], key: str, sources: dict, source: str,
                      given: tuple[str, ...]) -> None:
    """The excitation frequency follows the engine speed and order (and the engine speed an overridden frequency),
    unless the set gives it too."""
    get = lambda k: float(work.get(k, values[k]))  # noqa: E731
    if key == "excitation.frequency":
        if "excitation.engine_speed" in given:
            return
        work["excitation.engine_speed"] = frozen(get("excitation.frequency") * 2.0 * math.pi / get("excitation.order"))
        sources["excitation.engine_speed"] = f"follows excitation.frequency ({source})"
    elif "excitation.frequency" not in given:
        work["excitation.frequency"] = frozen(get("excitation.order") * get("excitation.engine_speed") / (2.0 * math.pi))
        sources["excitation.frequency"] = f"follows {key} ({source})"


def _check_frequency(given: Mapping[str, float], values: Mapping[str, Any]) -> None:
    """A frequency given beside the engine speed or the order must be order × speed (within 1 %)."""
    if "excitation.frequency" not in given or len(given) < 2:
        return
    f = given["excitation.frequency"]
    order = given.get("excitation.order", float(values["excitation.order"]))
    speed = given.get("excitation.engine_speed", float(values["excitation.engine_speed"]))
    of = order * speed / (2.0 * math.pi)
    if abs(f - of) > FREQUENCY_TOLERANCE * of:
        raise ModelError(f"--set excitation.frequency: {f:g} Hz is not order × engine speed ({order:g} × "
                         f"{speed * 30 / math.pi:.6g} rpm / 60 = {of:.4g} Hz) within {FREQUENCY_TOLERANCE:.0%}; "
                         "give the frequency or the engine speed (the other follows it), not both")


def _plain(v: Any) -> Any:
    return v.tolist() if isinstance(v, np.ndarray) else v
