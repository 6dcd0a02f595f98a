"""Parameter values into a model and back out: the components and tilted lines of action a calibration moves."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..model import Model, ParamSet
from .spec import Parameter

__all__ = ["angles", "apply", "current"]


def apply(model: Model, params: Sequence[Parameter], x: Sequence[float]) -> Model:
    """The model with parameter values ``x`` written into it (geometry changes: fast, no unit parsing)."""
    changes: dict[str, np.ndarray] = {}
    # A direction is e = (sin a cos b, sin b, cos a cos b): a = tilt in x-z, b = lean toward y. A tilt the
    # parameters leave out keeps the angle the model has, so a lone tilt_yz or tilt_xz is the plain
    # vertical turned in its plane, as before, and the two compose when both are freed.
    turned: dict[tuple[str, tuple[int, ...]], list[float]] = {}
    for p, v in zip(params, x):
        arr = changes.get(p.key)
        if arr is None:
            arr = changes[p.key] = np.array(model.values[p.key], dtype=float)
        for t, sign in zip(p.targets, p.target_signs()):
            if p.kind == "component":
                arr[t] = sign * v
                continue
            ab = turned.get((p.key, t))
            if ab is None:
                ab = turned[(p.key, t)] = list(angles(arr[t]))
            ab[0 if p.kind == "tilt_xz" else 1] = sign * math.radians(v)
    for (key, t), (a, b) in turned.items():
        changes[key][t] = [math.sin(a) * math.cos(b), math.sin(b), math.cos(a) * math.cos(b)]
    return model.with_params(ParamSet.of(model, changes, source="calibration"))


def angles(e: np.ndarray) -> tuple[float, float]:
    """(tilt in x-z, lean toward y) of the unit direction ``e``, radians (inverse of :func:`apply`'s map)."""
    e = np.asarray(e, dtype=float) / np.linalg.norm(e)
    return math.atan2(e[0], e[2]), math.asin(max(-1.0, min(1.0, e[1])))


def current(model: Model, p: Parameter) -> float:
    """The value ``p`` has in ``model`` now (inverse of :func:`apply` for its first target)."""
    arr = np.asarray(model.values[p.key], dtype=float)
    v, sign = arr[p.targets[0]], p.target_signs()[0]
    if p.kind == "component":
        return float(sign * v)
    a, b = angles(v)
    return math.degrees(sign * (b if p.kind == "tilt_yz" else a))
