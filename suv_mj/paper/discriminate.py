"""Measurable quantities that tell two calibrations apart: what a test engineer could measure on the car.

The two shipped models meet Table 3 alike and differ in the unpublished lines of action; these are the
predictions where they part most: the paper's own added-mass test (seat level with blocks on the
radiator or intercooler, at idle), part accelerations at idle, the hoses' stiffness along x and z, and
the optimal design's part frequencies (a hammer test on a prototype).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..util.numbers import fixed, signed

__all__ = ["Predictions", "decisive", "predictions", "table"]


@dataclass(frozen=True)
class Predictions:
    """``values``: quantity → (value, unit), in a fixed order."""

    values: dict

    def to_dict(self) -> dict:
        return {k: v for k, (v, _) in self.values.items()}


def _point_level(model: Model, sys, body: str, point) -> float:
    """Vertical acceleration level (dB re the seat reference) of a material point of ``body`` at idle."""
    from ..dynamics.kinematics import point_jacobian
    from ..analyses.cabin import level_of, response

    q = response(model, sys.M, sys.K, sys.C, sys.B)
    w2 = (2 * np.pi * model.excitation.frequency) ** 2
    return level_of(np.array([w2 * point_jacobian(model, body, point)[2] @ q]), model.seat.level_reference)


def predictions(model: Model) -> Predictions:
    """The measurable predictions of ``model`` (present design unless stated)."""
    from . import tables as paper
    from ..dynamics.assembly import assemble
    from ..calibration.targets import frequencies
    from .targets import optimal_design
    from .claim import claim

    sys = assemble(model)
    base = claim(model, sys).seat_db
    out = {}
    for body, dm in (("radiator", 2.0), ("intercooler", 1.0)):  # the paper's added-mass check
        m = model.bodies[body].mass
        c = claim(model, sys, {f"{body}.mass": (m + dm) / m})
        out[f"seat level change with +{dm:g} kg on the {body} (added-mass test)"] = (c.seat_delta_db, "dB")
    out["seat level at idle"] = (base, "dB")
    # Relative to the seat, so that the unpublished torque share (1 %) and dB reference cancel.
    mount = model.connector("powertrain.engine_mount").points[0]
    out["engine-mount active side (powertrain) minus seat, vertical acceleration at idle"] = (
        _point_level(model, sys, "powertrain", mount) - base, "dB")
    for body in ("radiator", "intercooler"):
        out[f"{body} (mass centre) minus seat, vertical acceleration at idle"] = (
            _point_level(model, sys, body, model.bodies[body].com) - base, "dB")
    for key in ("radiator.hose_upper", "radiator.hose_lower"):
        c = model.connector(key)
        e = np.asarray(c.directions[0])
        out[f"{key} stiffness along x"] = (c.stiffness * e[0] ** 2 / 1e3, "N/mm")
        out[f"{key} stiffness along z"] = (c.stiffness * e[2] ** 2 / 1e3, "N/mm")
    opt = frequencies(optimal_design(model))
    for k in ("radiator.bounce", "intercooler.bounce"):
        out[f"{k}, optimal design (Table 5: {paper.TABLE5_OPTIMAL[k]} Hz)"] = (opt[k], "Hz")
    return Predictions(out)


def table(a: Model, b: Model, names: tuple[str, str] = ("default", "modal")) -> str:
    """Markdown table of both models' predictions and their difference, largest |difference| first per unit."""
    pa, pb = predictions(a).values, predictions(b).values
    lines = [f"| quantity | {names[0]} | {names[1]} | difference | unit |", "|---|---|---|---|---|"]
    for k, (va, unit) in pa.items():
        vb = pb[k][0]
        lines.append(f"| {k} | {fixed(va)} | {fixed(vb)} | {signed(va - vb)} | {unit} |")
    return "\n".join(lines) + "\n"


def decisive(a: Model, b: Model) -> tuple[str, float, float]:
    """The relative level (dB, independent of the torque share and the dB reference) the two models put furthest
    apart: (quantity, value in ``a``, value in ``b``)."""
    pa, pb = predictions(a).values, predictions(b).values
    rel = [k for k, (_, unit) in pa.items() if unit == "dB" and "minus seat" in k]
    k = max(rel, key=lambda q: abs(pa[q][0] - pb[q][0]))
    return k, pa[k][0], pb[k][0]
