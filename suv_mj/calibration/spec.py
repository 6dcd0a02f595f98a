"""The calibration file: the quantities a fit may move (prior, bounds, reason) and its settings, checked in full.

Everything a fit could trip over later is refused on loading, with one line naming the file and the key: an
unknown table or key, a missing ``[settings]``, a value of the wrong type, a parameter given twice, a prior
outside its bounds, ``starts = 0``, a tolerance that is not a positive fraction, a weight that is not finite.
:func:`check_against` then checks the file against the model it will move (every key exists, every target
index is inside its array, no two parameters set the same element) before any work starts.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..model import Model, ModelError
from ..model import shipped
from ..model.schema1 import canonical_key

__all__ = ["DEFAULT_CALIBRATION", "KINDS", "Calibration", "CalibrationFileError", "Parameter", "check_against",
           "load_calibration"]

DEFAULT_CALIBRATION = shipped.models_dir() / "calibration.toml"  # package data, or the checkout's models/
#: How a parameter's value maps into the model (see :class:`Parameter`).
KINDS = ("component", "tilt_yz", "tilt_xz")


class CalibrationFileError(ModelError):
    """A calibration file that cannot be used; one line naming the file and the key."""


@dataclass(frozen=True)
class Parameter:
    """One unpublished quantity: where it goes in the model, its prior, bounds (SI; degrees for tilts) and why.

    ``kind``: ``component`` sets ``key[target]`` for each target index; ``tilt_yz``/``tilt_xz`` set the
    direction ``key[target]`` to the vertical turned by the angle (deg) in that plane, ``sign`` giving the side.
    ``fit`` False: not pinned by any natural frequency (seat point, damping); sampled in the uncertainty only.
    ``inert`` True: fitted although it moves no target in this model (declared, and checked, so that a parameter
    that moves nothing is never fitted by mistake; it stays at its prior).
    """

    name: str
    key: str
    kind: str
    targets: tuple[tuple[int, ...], ...]
    prior: float
    lower: float
    upper: float
    unit: str
    reason: str
    sign: float = 1.0
    fit: bool = True
    signs: tuple[float, ...] = ()
    inert: bool = False

    def target_signs(self) -> tuple[float, ...]:
        return self.signs or (self.sign,) * len(self.targets)


@dataclass(frozen=True)
class Calibration:
    """The parameters and the fit's settings of one calibration file (``source``)."""

    parameters: tuple[Parameter, ...]
    seed: int = 1
    starts: int = 6
    max_evals: int = 150
    regularization: float = 0.02
    table3_tolerance: float = 0.02
    table5_tolerance: float = 0.03
    exclude: tuple[str, ...] = ()
    exclude_table5: tuple[str, ...] = ()
    exclude_reason: str = ""
    claim_weight: float = 0.0
    claim_tolerance_db: float = 1.0
    floor_claim_db: float = -7.0
    source: str = ""

    @property
    def fitted(self) -> tuple[Parameter, ...]:
        return tuple(p for p in self.parameters if p.fit)

    def prior(self, which: Sequence[Parameter] | None = None) -> np.ndarray:
        return np.array([p.prior for p in (which or self.fitted)])

    def bounds(self, which: Sequence[Parameter] | None = None) -> tuple[np.ndarray, np.ndarray]:
        which = which or self.fitted
        return np.array([p.lower for p in which]), np.array([p.upper for p in which])


# --------------------------------------------------------------------------------------------- the schema
_INT, _NUMBER, _TEXT, _MODES = "an integer", "a number", "a string", "a list of mode ids"
#: [settings]: key → (what it must be, the range it must lie in (inclusive unless noted), required).
_SETTINGS: dict[str, tuple[str, tuple | None, bool]] = {
    "seed": (_INT, (0, 2**32 - 1), True),
    "starts": (_INT, (1, 1000), True),
    "max_evals": (_INT, (1, 100000), True),
    "regularization": (_NUMBER, (0.0, 1e3), True),
    "table3_tolerance": (_NUMBER, ("> 0", 0.5), True),
    "table5_tolerance": (_NUMBER, ("> 0", 0.5), True),
    "exclude": (_MODES, None, False),
    "exclude_table5": (_MODES, None, False),
    "exclude_reason": (_TEXT, None, False),
    "claim_weight": (_NUMBER, (0.0, 1e4), False),
    "claim_tolerance_db": (_NUMBER, ("> 0", 60.0), False),
    "floor_claim_db": (_NUMBER, (-60.0, 60.0), False),
}
_PARAMETER_KEYS = {"name", "key", "kind", "targets", "prior", "bounds", "unit", "reason", "sign", "signs", "fit", "inert"}
_REQUIRED = ("name", "key", "kind", "targets", "prior", "bounds", "unit", "reason")
#: The angles a tilt may take (deg): a lean toward y stays within ±90°, a tilt in x-z within ±180°.
_TILT_RANGE = {"tilt_yz": 90.0, "tilt_xz": 180.0}


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)) and math.isfinite(v)


def _what(v: Any) -> str:
    """How a wrong value is named in a message: its type, or that it is not finite."""
    if isinstance(v, float) and not math.isfinite(v):
        return f"{v} (not finite)"
    return {bool: "a boolean", str: "a string", list: "a list", dict: "a table"}.get(type(v), type(v).__name__)


def _setting(where: str, key: str, v: Any) -> Any:
    kind, limits, _ = _SETTINGS[key]
    if kind == _INT and not _is_int(v):
        raise CalibrationFileError(f"{where}: must be {kind}, not {_what(v)}")
    if kind == _NUMBER and not _is_number(v):
        raise CalibrationFileError(f"{where}: must be a finite number, not {_what(v)}")
    if kind == _TEXT:
        if not isinstance(v, str):
            raise CalibrationFileError(f"{where}: must be {kind}, not {_what(v)}")
        return v
    if kind == _MODES:
        if not isinstance(v, list) or not all(isinstance(k, str) for k in v):
            raise CalibrationFileError(f"{where}: must be {kind} (strings), not {_what(v)}")
        if len(set(v)) != len(v):
            raise CalibrationFileError(f"{where}: a mode is listed twice")
        return tuple(v)
    lo, hi = limits
    if lo == "> 0":
        if not 0 < v <= hi:
            raise CalibrationFileError(f"{where}: {v} must be above 0 and at most {hi:g}"
                                       + (" (a fraction: 0.02 is 2 %)" if key.endswith("_tolerance") else ""))
    elif not lo <= v <= hi:
        raise CalibrationFileError(f"{where}: {v} must be between {lo:g} and {hi:g}")
    return float(v) if kind == _NUMBER else int(v)


def _parameter(where: str, p: Any) -> Parameter:
    if not isinstance(p, dict):
        raise CalibrationFileError(f"{where}: must be a table, not {_what(p)}")
    name = p.get("name")
    if isinstance(name, str) and name:
        where = f"{where} ({name})"
    for k in p:
        if k not in _PARAMETER_KEYS:
            raise CalibrationFileError(f"{where}.{k}: unknown key (a parameter has {', '.join(sorted(_PARAMETER_KEYS))})")
    for k in _REQUIRED:
        if k not in p:
            raise CalibrationFileError(f"{where}.{k}: missing")
    for k in ("name", "key", "kind", "unit", "reason"):
        if not isinstance(p[k], str) or not p[k].strip():
            raise CalibrationFileError(f"{where}.{k}: must be a non-empty string, not {_what(p[k])}")
    kind = p["kind"]
    if kind not in KINDS:
        raise CalibrationFileError(f"{where}.kind: unknown kind {kind!r} (one of {', '.join(KINDS)})")
    targets = p["targets"]
    if (not isinstance(targets, list) or not targets
            or not all(isinstance(t, list) and all(_is_int(i) and i >= 0 for i in t) for t in targets)):
        raise CalibrationFileError(f"{where}.targets: must be a non-empty list of index lists ([[0]], [[0, 2]], "
                                   "[[]] for a scalar) of non-negative integers")
    if len({tuple(t) for t in targets}) != len(targets):
        raise CalibrationFileError(f"{where}.targets: an index is listed twice")
    for k in ("prior",):
        if not _is_number(p[k]):
            raise CalibrationFileError(f"{where}.{k}: must be a finite number, not {_what(p[k])}")
    b = p["bounds"]
    if not isinstance(b, list) or len(b) != 2 or not all(_is_number(v) for v in b):
        raise CalibrationFileError(f"{where}.bounds: must be [lower, upper], two finite numbers")
    lo, hi, prior = float(b[0]), float(b[1]), float(p["prior"])
    if not lo < hi:
        raise CalibrationFileError(f"{where}.bounds: [{lo:g}, {hi:g}]: the lower bound must be below the upper")
    if not lo <= prior <= hi:
        raise CalibrationFileError(f"{where}.prior: {prior:g} is not inside the bounds [{lo:g}, {hi:g}]")
    if kind != "component":
        if p["unit"] != "deg":
            raise CalibrationFileError(f"{where}.unit: a {kind} is an angle in 'deg', not {p['unit']!r}")
        limit = _TILT_RANGE[kind]
        if lo < -limit or hi > limit:
            raise CalibrationFileError(f"{where}.bounds: a {kind} lies within [-{limit:g}, {limit:g}] deg")
    sign, signs = p.get("sign", 1.0), p.get("signs", [])
    if "sign" in p and "signs" in p:
        raise CalibrationFileError(f"{where}.signs: give sign or signs, not both")
    if not (_is_number(sign) and abs(sign) == 1):
        raise CalibrationFileError(f"{where}.sign: must be 1 or -1, not {sign!r}")
    if not isinstance(signs, list) or not all(_is_number(s) and abs(s) == 1 for s in signs):
        raise CalibrationFileError(f"{where}.signs: must be a list of 1 and -1")
    if signs and len(signs) != len(targets):
        raise CalibrationFileError(f"{where}.signs: {len(signs)} signs for {len(targets)} targets")
    fit, inert = p.get("fit", True), p.get("inert", False)
    for k, v in (("fit", fit), ("inert", inert)):
        if not isinstance(v, bool):
            raise CalibrationFileError(f"{where}.{k}: must be true or false, not {_what(v)}")
    if inert and not fit:
        raise CalibrationFileError(f"{where}.inert: only a fitted parameter is declared inert (this one has fit = false)")
    # Schema 1's spelling of a joint key (floor_joints.c1.bending_damping) is schema 2's (joints.c1.ry.damping): one
    # spelling, so that the same element under the two is seen as given twice and is written into the model once.
    return Parameter(p["name"], canonical_key(p["key"]), kind, tuple(tuple(t) for t in targets), prior, lo, hi, p["unit"],
                     p["reason"], float(sign), fit, tuple(float(s) for s in signs), inert)


def load_calibration(path: str | Path | None = None) -> Calibration:
    """Read the calibration file and check it completely (:class:`CalibrationFileError` naming file and key).

    Parameters
    ----------
    path : str or Path, optional
        The calibration file (default ``models/calibration.toml``).
    """
    from ..util.io import read_text

    path = Path(path) if path is not None else DEFAULT_CALIBRATION
    try:
        doc = tomllib.loads(read_text(path, str(path), CalibrationFileError))
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationFileError(f"{path}: malformed TOML: {exc}") from None
    if "parameter" not in doc:
        raise CalibrationFileError(f"{path}: no [[parameter]] tables: nothing to calibrate (is it a model file?)")
    for k in doc:
        if k not in ("settings", "parameter"):
            raise CalibrationFileError(f"{path}: {k}: unknown table or key (a calibration file has [settings] "
                                       "and [[parameter]] tables)")
    settings = doc.get("settings")
    if not isinstance(settings, dict):
        raise CalibrationFileError(f"{path}: [settings]: missing (seed, starts, max_evals, regularization and the "
                                   "tolerances say how the fit runs)" if settings is None
                                   else f"{path}: settings: must be a table, not {_what(settings)}")
    values = {}
    for k, v in settings.items():
        if k not in _SETTINGS:
            raise CalibrationFileError(f"{path}: settings.{k}: unknown key (known: {', '.join(_SETTINGS)})")
        values[k] = _setting(f"{path}: settings.{k}", k, v)
    for k, (_, _, required) in _SETTINGS.items():
        if required and k not in values:
            raise CalibrationFileError(f"{path}: settings.{k}: missing")
    if values.get("exclude") or values.get("exclude_table5"):
        if not values.get("exclude_reason", "").strip():
            raise CalibrationFileError(f"{path}: settings.exclude_reason: missing: say why the modes are not fitted")
    overlap = set(values.get("exclude", ())) & set(values.get("exclude_table5", ()))
    if overlap:
        raise CalibrationFileError(f"{path}: settings.exclude_table5: {sorted(overlap)[0]!r} is already in exclude")
    raw = doc["parameter"]
    if not isinstance(raw, list) or not raw:
        raise CalibrationFileError(f"{path}: parameter: must be [[parameter]] tables")
    params = tuple(_parameter(f"{path}: parameter[{i}]", p) for i, p in enumerate(raw))
    seen: dict[str, int] = {}
    for i, par in enumerate(params):
        if par.name in seen:
            raise CalibrationFileError(f"{path}: parameter[{i}] ({par.name}).name: given twice "
                                       f"(parameter[{seen[par.name]}] has the same name)")
        seen[par.name] = i
    _check_overlaps(path, params)
    return Calibration(params, source=str(path), **values)


def _check_overlaps(path: Path, params: Sequence[Parameter]) -> None:
    """No element set by two parameters (a parameter given twice under another name): a component once, each of a
    direction's two angles once (a tilt in x-z and a lean toward y compose), never a component and an angle of one
    direction."""
    components: dict[tuple, str] = {}  # (key, index) → parameter
    component_rows: dict[tuple, str] = {}  # (key, index of the row holding it) → parameter
    angles: dict[tuple, str] = {}  # (key, row, kind) → parameter
    tilted_rows: dict[tuple, str] = {}  # (key, row) → parameter
    for i, p in enumerate(params):
        for t in p.targets:
            if p.kind == "component":
                other = components.get((p.key, t)) or (tilted_rows.get((p.key, t[:-1])) if t else None)
            else:
                other = angles.get((p.key, t, p.kind)) or component_rows.get((p.key, t))
            if other is not None:
                index = "".join(f"[{j}]" for j in t)
                raise CalibrationFileError(f"{path}: parameter[{i}] ({p.name}).targets: {p.key}{index} is set by "
                                           f"parameter {other!r} too (a parameter given twice)")
            if p.kind == "component":
                components[(p.key, t)] = p.name
                if t:
                    component_rows.setdefault((p.key, t[:-1]), p.name)
            else:
                angles[(p.key, t, p.kind)] = p.name
                tilted_rows.setdefault((p.key, t), p.name)


def check_against(calib: Calibration, model: Model) -> None:
    """Check ``calib`` against the model it moves, before any work: every key is a numeric value of the model,
    every target index lies inside it (a component indexes one number, a tilt one direction row of 3).

    Raises
    ------
    CalibrationFileError
        Naming the calibration file, the parameter and its key, or the setting and the mode id.
    """
    from ..analyses import modeid

    ids = modeid.names(model)
    for key in ("exclude", "exclude_table5"):
        for k in getattr(calib, key):
            if k not in ids:
                raise CalibrationFileError(f"{calib.source}: settings.{key}: {k!r} is not a mode id of the model "
                                           f"({model.source}: one of {', '.join(ids)})")
    for i, p in enumerate(calib.parameters):
        where = f"{calib.source}: parameter[{i}] ({p.name})"
        if p.key not in model.values:
            raise CalibrationFileError(f"{where}.key: {p.key!r} is not a key of the model ({model.source})")
        value = model.values[p.key]
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise CalibrationFileError(f"{where}.key: {p.key} is not a number or an array of numbers") from None
        for t in p.targets:
            index = "".join(f"[{j}]" for j in t) or "(scalar)"
            want = arr.ndim if p.kind == "component" else arr.ndim - 1
            if len(t) != want or any(j >= n for j, n in zip(t, arr.shape)):
                shape = "x".join(map(str, arr.shape)) or "a scalar"
                what = "one number" if p.kind == "component" else "one direction (a row of 3)"
                raise CalibrationFileError(f"{where}.targets: {p.key}{index} does not pick {what} of {p.key} "
                                           f"({shape})")
            if p.kind != "component" and arr.shape[-1] != 3:
                raise CalibrationFileError(f"{where}.kind: {p.key} holds no directions (rows of 3) to tilt")
