"""Units and numbers of the model file: pint's conversions to SI (remembered between runs), a leaf's text or list
parsed into an SI array and checked against its descriptor (:mod:`~suv_mj.model.schema`).

Every number the model holds passes :func:`check_number` once, where its text enters (a file's leaf, a ``--set``
value); nothing downstream sees a unit.
"""

from __future__ import annotations

import functools
import json
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ModelError
from .schema import Names, Num, Str

__all__ = ["RPM_MESSAGE", "check_choice", "check_number", "frozen", "number_text", "parse_leaf", "parse_names",
           "parse_scalar_text", "parse_vector_text", "to_si", "unit_registry"]


def frozen(a: Any) -> np.ndarray:
    """``a`` as a read-only float array: the model's values are immutable."""
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@functools.lru_cache(maxsize=1)
def unit_registry():
    """pint's registry, built on first use."""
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

    ureg = unit_registry()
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


def to_si(magnitude: Any, unit: str, spec: Num, where: str) -> np.ndarray:
    """``magnitude`` in ``unit`` converted to the descriptor's SI unit (not yet checked)."""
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


def parse_scalar_text(text: str, spec: Num, where: str) -> np.ndarray:
    """``"<number> <unit>"`` in SI."""
    m = _NUMBER.match(text)
    if not m:
        raise ModelError(f"{where}: {text!r} is not '<number> <unit>'")
    return to_si(float(m.group(1)), m.group(2), spec, where)


def parse_vector_text(text: str, spec: Num, where: str) -> np.ndarray:
    """``"[numbers...] <unit>"`` in SI."""
    close = text.rfind("]")
    if not text.lstrip().startswith("[") or close < 0:
        raise ModelError(f"{where}: {text!r} is not '[numbers...] <unit>'")
    try:
        numbers = json.loads(text[: close + 1])
    except json.JSONDecodeError:
        raise ModelError(f"{where}: {text[:close + 1]!r} is not a list of numbers") from None
    return to_si(numbers, text[close + 1:].strip(), spec, where)


def parse_leaf(raw: Any, spec: Num | Str, where: str) -> tuple[Any, str]:
    """Parse one leaf of the file into (SI value, provenance)."""
    if isinstance(spec, Str):
        if not isinstance(raw, str):
            raise ModelError(f"{where}: expected a string, got {type(raw).__name__}")
        return check_choice(raw, spec, where), "file"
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
        si = parse_scalar_text(value, spec, where)
    elif isinstance(value, list):
        unit = raw.get("unit")
        if not isinstance(unit, str):
            raise ModelError(f"{where}: a list value needs a 'unit' string ('' for dimensionless)")
        if not all(isinstance(x, (int, float)) or (isinstance(x, list) and all(
                isinstance(y, (int, float)) and not isinstance(y, bool) for y in x)) for x in value) or any(
                isinstance(x, bool) for x in value):
            raise ModelError(f"{where}: value must be a list of numbers (or of lists of numbers)")
        si = to_si(value, unit, spec, where)
    else:
        raise ModelError(f"{where}: value must be a string '<number> <unit>' or a list, got {type(value).__name__}")
    return check_number(si, spec, where), source


def check_choice(text: str, spec: Str, where: str) -> str:
    """``text`` if it is one of the names ``spec`` allows (exactly: no case folding, no stripping)."""
    if spec.choices is not None and text not in spec.choices:
        raise ModelError(f"{where}: {text!r} is not one of {', '.join(spec.choices)}")
    return text


def check_number(si: np.ndarray, spec: Num, where: str) -> np.ndarray:
    """``si`` checked against its descriptor (shape, finite, sign rule, plausible range), as a read-only array."""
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
        raise ModelError(f"{where}: must be positive, got {number_text(si)}")
    if spec.check == "nonnegative" and (x < 0 if x is not None else np.any(si < 0)):
        raise ModelError(f"{where}: must not be negative, got {number_text(si)}")
    if spec.check == "unit_fraction" and not (0 < si <= 1):
        raise ModelError(f"{where}: must be in (0, 1], got {number_text(si)}")
    if spec.check == "integer" and (si < 1 or si != round(float(si))):
        raise ModelError(f"{where}: must be a positive whole number, got {number_text(si)}")
    unit = spec.si or "(dimensionless)"
    if abs(x) > spec.hi if x is not None else np.any(np.abs(si) > spec.hi):
        raise ModelError(f"{where}: {number_text(si)} {unit} is beyond the plausible range (|value| <= {spec.hi:g} {unit})")
    # an exact 0 of a nonnegative value is checked elsewhere
    if spec.lo > 0 and (0 < x < spec.lo if x is not None else np.any((si > 0) & (si < spec.lo))):
        raise ModelError(f"{where}: {number_text(si)} {unit} is below the plausible range (>= {spec.lo:g} {unit})")
    return frozen(si)


def number_text(si: np.ndarray) -> str:
    """A value as the messages print it."""
    return f"{float(si):g}" if si.ndim == 0 else str(si.tolist())


def parse_names(raw: Any, spec: Names, where: str) -> tuple[str, ...]:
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

