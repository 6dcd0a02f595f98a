"""Build a connector group's characteristic and the static loads from the resolved values, checked.

One characteristic per group (:data:`~suv_mj.model.schema.CHARACTERISTICS`), on a connector kind that can take it
(:data:`~suv_mj.model.schema.CHARACTERISTIC_KINDS`); its law is a
:class:`~suv_mj.model.characteristics.StiffnessTable`, a :class:`~suv_mj.model.hydromount.Hydromount` or a
:class:`~suv_mj.model.characteristics.ForceCurve`, whose own checks (a table increasing in frequency, loss angles
within 0–90°, a curve through zero and increasing, ...) name the field; here the model-file key is put in front of
each message. Defaults: a table holds its end rows outside its band (``outside = "hold"``) and is realised over its
band; a hydromount is realised over 1–200 Hz; a curve's travel is its snubbers' gaps (else its end rows), and a
static deflection beyond it is an error.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .characteristics import ForceCurve, StiffnessTable
from .errors import ModelError
from .hydromount import Hydromount
from .parts import Characteristic, StaticLoad
from .schema import CHARACTERISTIC_KINDS, CHARACTERISTICS, HYDROMOUNT

__all__ = ["HYDROMOUNT_BAND", "characteristic_keys", "characteristic_of", "static_of"]

#: The band (Hz) over which a hydromount's realisation is reported when the file declares none.
HYDROMOUNT_BAND = (1.0, 200.0)
_NAMES = {"dynamic_stiffness": "dynamic-stiffness table", "hydromount": "hydromount", "force_curve": "force curve"}


def characteristic_keys(values: Mapping[str, Any], key: str) -> list[str]:
    """The characteristic tables connector group ``key`` declares, in schema order."""
    return [t for t in CHARACTERISTICS if any(k.startswith(f"{key}.{t}.") for k in values)]


def characteristic_of(values: Mapping[str, Any], key: str, kind: str, where: str) -> Characteristic | None:
    """Connector group ``key``'s :class:`~suv_mj.model.parts.Characteristic`, or None when it declares none.

    Raises
    ------
    ModelError
        A second characteristic, a kind that cannot take it, or a value its law refuses, naming the key.
    """
    tables = characteristic_keys(values, key)
    if not tables:
        return None
    table = tables[0]
    if len(tables) > 1:
        raise ModelError(f"{where}: {key}.{tables[1]}: one characteristic per connector group ({key}.{table} is "
                         "given too); split the part into two groups at the same points")
    if kind not in CHARACTERISTIC_KINDS[table]:
        kinds = " or ".join(f"kind = {k!r}" for k in CHARACTERISTIC_KINDS[table])
        raise ModelError(f"{where}: {key}.{table}: a {_NAMES[table]} is for connectors of {kinds}; {key} is a {kind}")
    p = f"{key}.{table}"
    if not float(values[f"{key}.stiffness"]) > 0:
        raise ModelError(f"{where}: {key}.stiffness: a group with a {_NAMES[table]} needs its constant-rate reference "
                         "above 0 (e.g. the rate at the frequency or deflection the paper's model would use)")
    get = lambda leaf, default=None: values.get(f"{p}.{leaf}", default)  # noqa: E731
    try:
        if table == "dynamic_stiffness":
            law = StiffnessTable(get("frequency"), get("magnitude"), np.degrees(get("loss_angle")),
                                 get("outside", "hold"))
        elif table == "hydromount":
            law = Hydromount(**{leaf: float(get(leaf)) for leaf in HYDROMOUNT if leaf != "band"
                                and get(leaf) is not None})
        else:
            gap = lambda leaf: None if get(leaf) is None else float(get(leaf))  # noqa: E731
            law = ForceCurve(get("deflection"), get("force"), gap("compression_gap"), gap("compression_rate"),
                             gap("tension_gap"), gap("tension_rate"))
    except ValueError as exc:
        raise ModelError(f"{where}: {p}.{exc}") from None
    band = _band(law, table, get("band"), p, where)
    travel = None
    if table == "force_curve":
        travel = law.travel if get("travel") is None else (float(get("travel")[0]), float(get("travel")[1]))
        if not travel[0] < 0 < travel[1]:
            raise ModelError(f"{where}: {p}.travel: {list(travel)} m must run from a compression limit below 0 to a "
                             "tension limit above 0")
    return Characteristic(table, law, band, travel, get("beyond_travel", "error"))


def _band(law, table: str, given, p: str, where: str) -> tuple[float, float] | None:
    if table == "force_curve":
        if given is not None:
            raise ModelError(f"{where}: {p}.band: a force curve has no band")
        return None
    if given is None:
        return law.band if table == "dynamic_stiffness" else HYDROMOUNT_BAND
    lo, hi = float(given[0]), float(given[1])
    if not lo < hi:
        raise ModelError(f"{where}: {p}.band: {[lo, hi]} Hz must rise (lower < upper)")
    if table == "dynamic_stiffness" and law.outside == "refuse" and (lo < law.band[0] or hi > law.band[1]):
        raise ModelError(f"{where}: {p}.band: {lo:g}–{hi:g} Hz reaches beyond the table's rows "
                         f"({law.band[0]:g}–{law.band[1]:g} Hz) and outside = \"refuse\"")
    return lo, hi


def static_of(values: Mapping[str, Any]) -> StaticLoad | None:
    """The ``[static]`` loads, or None when the file has no ``[static]`` table."""
    if "static.gravity" not in values:
        return None
    return StaticLoad(bool(values["static.gravity"]), float(values.get("static.g", 0.0)),
                      float(values.get("static.mean_torque", 0.0)))
