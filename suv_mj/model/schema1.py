"""Schema 1 of the model file, the format before the file declared its structure: read by converting it to schema 2.

A schema-1 file always described the paper's vehicle: six bodies with the paper's 13 coordinates, two floor
joints c1 and c2 (bending about y, torsion about x), the gas torque on the powertrain pitch, Table 4's eight design
variables, the paper's added-mass blocks and the names of its modes; the code held that structure. :func:`convert`
writes it into the document as schema 2 declares it, so a schema-1 file loads as the same model as its schema-2 copy:
the same digest, design variables, added-mass blocks and mode names (and so Table 3's columns beside them).
:func:`canonical_key` maps the schema-1 spelling of the joint keys (``floor_joints.c1.bending_stiffness``), which the
CLI and the README use, to schema 2's (``joints.c1.ry.stiffness``) for any model.
"""

from __future__ import annotations

import copy
import re
from typing import Any

__all__ = ["PAPER_DOFS", "PAPER_DRIVE", "canonical_key", "convert", "legacy_key"]

# What schema 1 left to the code (its format, not a vehicle the code assumes): the structure every schema-1 file had,
# the paper's (sec. 3): each body's coordinates and the drive. :mod:`suv_mj.paper.vehicle` recognises the paper's
# vehicle by it.
PAPER_DOFS = {"powertrain": ["z", "rx", "ry"], "radiator": ["z", "rx"], "intercooler": ["z"],
         "front_floor": ["z", "rx", "ry"], "middle_floor": ["rx", "ry"], "rear_floor": ["rx", "ry"]}
PAPER_DRIVE = "powertrain.ry"
_HINGE = {"bending": "ry", "torsion": "rx"}
_DESIGN = {"radiator.mass": (0.8, 1.2), "radiator.bushing.stiffness": (0.5, 2.0),
           "radiator.hose_upper.stiffness": (0.5, 2.0), "radiator.hose_lower.stiffness": (0.5, 2.0),
           "intercooler.mass": (0.8, 1.2), "intercooler.bushing.stiffness": (0.5, 2.0),
           "intercooler.hose_upper.stiffness": (0.5, 2.0), "intercooler.hose_lower.stiffness": (0.5, 2.0)}
_ADDED_MASS = {"radiator": [1.0, 2.0, 3.0, 4.0], "intercooler": [0.5, 1.0, 1.5, 2.0]}
# The names of the paper's modes (Table 3's ids), which the code gave them before schema 2 wrote them down as
# [mode_names] hints: by the coordinate each moves most (kinetic) or the joints and springs it strains most, the
# suspension's four springs in their file order (front left, front right, rear left, rear right).
_SUSPENSION = ["suspension.front", "suspension.rear"]
_MODE_NAMES = {
    "powertrain.bounce": {"kinetic": "powertrain.z"}, "powertrain.pitch": {"kinetic": "powertrain.ry"},
    "powertrain.roll": {"kinetic": "powertrain.rx"}, "radiator.bounce": {"kinetic": "radiator.z"},
    "radiator.roll": {"kinetic": "radiator.rx"}, "intercooler.bounce": {"kinetic": "intercooler.z"},
    "floor.bounce": {"strain": _SUSPENSION, "pattern": [1, 1, 1, 1]},
    "floor.pitch": {"strain": _SUSPENSION, "pattern": [1, 1, -1, -1]},
    "floor.roll": {"strain": _SUSPENSION, "pattern": [1, -1, 1, -1]},
    "floor.bending": {"strain": ["joints.c1.ry", "joints.c2.ry"]},
    "floor.torsion": {"strain": ["joints.c1.rx", "joints.c2.rx"]},
    "floor.bending_2": {"strain": ["joints.c1.ry", "joints.c2.ry"], "order": 2},
    "floor.torsion_2": {"strain": ["joints.c1.rx", "joints.c2.rx"], "order": 2},
}
_CONVERTED = "schema 1 (converted on load)"

_LEGACY = re.compile(r"^floor_joints\.([^.]+)\.(?:(bending|torsion)_(stiffness|damping)|(point|parent|child))$")
_CANONICAL = re.compile(r"^joints\.([^.]+)\.(?:(rx|ry)\.(stiffness|damping)|(point|parent|child))$")


def canonical_key(key: str) -> str:
    """Schema 2's spelling of a model key: ``floor_joints.<j>.<bending|torsion>_<stiffness|damping>`` →
    ``joints.<j>.<ry|rx>.<stiffness|damping>`` and ``floor_joints.<j>.<point|parent|child>`` → ``joints.<j>.…``;
    any other key as it is."""
    if not key.startswith("floor_joints."):  # the fast path: every lookup of a model value passes here
        return key
    m = _LEGACY.match(key)
    if not m:
        return key
    joint, kind, quantity, plain = m.groups()
    return f"joints.{joint}.{plain}" if plain else f"joints.{joint}.{_HINGE[kind]}.{quantity}"


def legacy_key(key: str) -> str | None:
    """Schema 1's spelling of a joint key of schema 2 (the inverse of :func:`canonical_key`), or None."""
    m = _CANONICAL.match(key)
    if not m:
        return None
    joint, axis, quantity, plain = m.groups()
    if plain:
        return f"floor_joints.{joint}.{plain}"
    kind = next(k for k, a in _HINGE.items() if a == axis)
    return f"floor_joints.{joint}.{kind}_{quantity}"


def convert(doc: dict[str, Any]) -> dict[str, Any]:
    """The schema-2 document of a schema-1 document (parsed TOML); every number and provenance as it was.

    Only the structure the code used to hold is added; anything a schema-1 file could not have (an unknown table)
    is left for the schema-2 checks to name.
    """
    out = copy.deepcopy(doc)
    out["meta"] = {**out.get("meta", {}), "schema": 2}
    for body, dofs in PAPER_DOFS.items():
        if isinstance(out.get(body), dict):
            out[body] = {"dofs": list(dofs), **out[body]}
    if isinstance(out.get("excitation"), dict):
        out["excitation"] = {"drive": PAPER_DRIVE, **out["excitation"]}
    joints = out.pop("floor_joints", None)
    if isinstance(joints, dict):
        new = {}
        for key, j in joints.items():
            if not isinstance(j, dict):
                new[key] = j
                continue
            table = {k: v for k, v in j.items() if k in ("parent", "child", "point")}
            for kind, axis in (("torsion", "rx"), ("bending", "ry")):
                hinge = {q: j[f"{kind}_{q}"] for q in ("stiffness", "damping") if f"{kind}_{q}" in j}
                if hinge:
                    table[axis] = hinge
            table.update({k: v for k, v in j.items() if k not in table and not re.match(r"(bending|torsion)_", k)})
            new[key] = table
        out["joints"] = new
    if "mode_names" not in out:  # the names the code gave the paper's modes: Table 3's columns and update match them
        out["mode_names"] = copy.deepcopy(_MODE_NAMES)
    if "design" not in out:
        out["design"] = {
            "variables": {k: {"value": list(b), "unit": "", "source": f"paper:Table 4, erratum:4; {_CONVERTED}"}
                          for k, b in _DESIGN.items()},
            "added_mass": {k: {"value": v, "unit": "kg", "source": f"paper:sec.4 (Fig. 18); {_CONVERTED}"}
                           for k, v in _ADDED_MASS.items()},
        }
    return out
