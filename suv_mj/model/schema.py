"""The model file's schema: the descriptor of every leaf (its SI unit, shape, sign rule and plausible range) by table.

The loader (:mod:`~suv_mj.model.file`) walks a file against these tables, :mod:`~suv_mj.model.units` converts and
checks each leaf against its descriptor, and :mod:`~suv_mj.model.params` gives every resolved key its descriptor
back (:func:`spec_for`): a key's unit and checks are written here once.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Mapping

from .structure import AXES, TRANSLATIONS

__all__ = ["ADDED_MASS", "AMPLITUDE", "BALANCE_SHAFT", "BODY", "CHARACTERISTIC_KINDS", "CHARACTERISTICS",
           "COMPONENT", "CONNECTOR", "CONNECTOR_KINDS", "DECISION_KEYS", "DESIGN_BOUNDS", "DESIGN_NAME",
           "DESIGN_RATIO", "DYNAMIC_STIFFNESS", "ENGINE", "EXCITATION", "EXCITATION_TABLES", "Flag", "FORCE_CURVE",
           "GAS_TORQUE_KEYS", "HINGE", "HINT_KEYS", "HYDROMOUNT", "INTEGRATORS", "JOINT", "KINEMATICS", "MODE_NAME",
           "Names", "Num", "PRESSURE", "SCHEMA", "SECTION_SPECS", "SECTIONS", "spec_for", "SPEED", "STATIC", "Str",
           "TRANSIENT", "TRANSIENT_NAME"]

#: The schema this version writes; schema 1 is converted on load.
SCHEMA = 2
INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
CONNECTOR_KINDS = ("mount", "bushing", "hose", "suspension")
#: The choices the paper leaves open that a model file's ``[decisions]`` table records (any other key is refused).
DECISION_KEYS = ("suspension_stiffness", "products_of_inertia", "seat_segment", "level", "excitation_axis", "hoses")
#: Top-level tables that are not bodies or connector groups.
SECTIONS = ("meta", "decisions", "excitation", "seat", "solver", "joints", "design", "designs", "mode_names",
            "static", "transients", "plausibility")
#: The gas-torque inputs of the paper's eq. 6; a file gives these or ``excitation.amplitude``.
GAS_TORQUE_KEYS = ("pressure", "piston_area", "crank_radius", "rod_length", "fraction")


@dataclass(frozen=True)
class Num:
    """A numeric leaf: the SI unit its value converts to, its shape (None = any length), its sign rule and
    the plausible range of its magnitude in SI (``lo`` applies to positive quantities: smaller is refused)."""

    si: str
    shape: tuple[int | None, ...] = ()
    check: str = "finite"  # finite | positive | nonnegative | unit_fraction | integer
    hi: float = math.inf
    lo: float = 0.0


@dataclass(frozen=True)
class Str:
    """A name leaf, one of ``choices`` when they are given."""

    choices: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Flag:
    """A true/false leaf (TOML's ``true`` or ``false``; ``--set KEY=true|false``)."""


@dataclass(frozen=True)
class Names:
    """A list of names, each one of ``choices``, none twice (a body's ``dofs``): part of the structure, not
    overridable."""

    choices: tuple[str, ...]


# Plausible ranges keep hostile or mistyped magnitudes (a mass of 1e30 kg, a unit off by 10^9) from reaching
# the solvers; they are wide: a vehicle part, not this vehicle.
_POSITION = Num("m", (3,), hi=50.0)
_POINTS = Num("m", (None, 3), hi=50.0)
BODY = {
    "dofs": Names(AXES),
    "mass": Num("kg", (), "positive", hi=1e5, lo=1e-3),
    "inertia": Num("kg*m^2", (6,), hi=1e6),
    "com": _POSITION,
    "size": Num("m", (3,), "positive", hi=50.0, lo=1e-4),
    "measurement_points": _POINTS,
}
CONNECTOR = {
    "kind": Str(CONNECTOR_KINDS),
    "body_a": Str(),
    "body_b": Str(),
    "stiffness": Num("N/m", (), "nonnegative", hi=1e10, lo=1.0),  # 0.001 N/mm; exactly 0: a rigid-body mode
    "damping": Num("N*s/m", (), "nonnegative", hi=1e8),
    "points": _POINTS,
    "directions": Num("", (None, 3), hi=1e3),
}
JOINT = {
    "parent": Str(),
    "child": Str(),
    "point": _POSITION,
}
HINGE = {
    "stiffness": Num("N*m/rad", (), "nonnegative", hi=1e12, lo=1.0),  # exactly 0: a free hinge, a rigid-body mode
    "damping": Num("N*m*s/rad", (), "nonnegative", hi=1e10),
}
EXCITATION = {
    "drive": Str(),
    "frequency": Num("Hz", (), "positive", hi=1e3, lo=0.1),
    "pressure": Num("Pa", (), "positive", hi=1e9, lo=1.0),
    "piston_area": Num("m^2", (), "positive", hi=1.0, lo=1e-6),
    "crank_radius": Num("m", (), "positive", hi=10.0, lo=1e-4),
    "rod_length": Num("m", (), "positive", hi=10.0, lo=1e-4),
    "fraction": Num("", (), "unit_fraction"),
    # Crank speed in rad/s (pint reads "830 rpm" as 86.9 rad/s); 60-20000 rpm.
    "engine_speed": Num("rad/s", (), "positive", hi=2100.0, lo=6.0),
    "order": Num("", (), "positive", hi=48.0),
    # With components or an engine (issue 34): the highest order the idle keeps, and the time step it takes.
    "max_order": Num("", (), "positive", hi=24.0),
    "steps_per_order_period": Num("", (), "integer", hi=1e4),
}
#: The engine's kinematics: the exact slider-crank, or eq. 5's first order in r/l.
KINEMATICS = ("exact", "eq5")
#: ``[excitation.components.<name>]``: a harmonic generalised force of one engine order on one coordinate.
COMPONENT = {
    "coordinate": Str(),
    "order": Num("", (), "positive", hi=48.0),
    "amplitude": Num("N*m", (), "positive", hi=1e6, lo=1e-9),  # a force (N) on a translation: spec_for
    "phase": Num("rad", (), "finite", hi=1e3),
}
_ANGLES = Num("rad", (None,), "finite", hi=1e3)
#: ``[excitation.engine]``: the crank train, cylinders and masses (:class:`suv_mj.model.engine.EngineSpec`).
ENGINE = {
    "cylinders": Num("", (), "integer", hi=24.0),
    "firing_order": Num("", (None,), "positive", hi=24.0),
    "piston_area": EXCITATION["piston_area"],
    "crank_radius": EXCITATION["crank_radius"],
    "rod_length": EXCITATION["rod_length"],
    "cylinder_positions": Num("m", (None,), "finite", hi=10.0),
    "crank_centre": _POSITION,
    "crank_axis": Num("", (3,), "finite", hi=1e3),
    "cylinder_axis": Num("", (3,), "finite", hi=1e3),
    "reciprocating_mass": Num("kg", (), "nonnegative", hi=1e3),
    "rotating_mass": Num("kg", (), "nonnegative", hi=1e3),
    "counterweight_share": Num("", (), "nonnegative", hi=1.0),
    "firing_intervals": _ANGLES,
    "bank_angles": _ANGLES,
    "pressure_scale": Num("", (None,), "nonnegative", hi=10.0),
    "phase_offset": _ANGLES,
    "crankcase_pressure": Num("Pa", (), "nonnegative", hi=1e7),
    "gas_share": Num("", (), "nonnegative", hi=1.0),
    "kinematics": Str(KINEMATICS),
}
#: ``[excitation.engine.balance_shafts.<name>]``: an ideal balancer of one order.
BALANCE_SHAFT = {
    "order": Num("", (), "positive", hi=24.0),
    "share": Num("", (), "nonnegative", hi=1.0),
    "position": _POSITION,
}
#: ``[excitation.engine.pressure]``: a table (or ``file``), a constant, or the Wiebe burn's inputs.
PRESSURE = {
    "angle": _ANGLES,
    "pressure": Num("Pa", (None,), "nonnegative", hi=1e9),
    "constant": Num("Pa", (), "nonnegative", hi=1e9),
    "peak": Num("Pa", (), "positive", hi=1e9, lo=1.0),
    "compression_ratio": Num("", (), "positive", hi=100.0),
    "intake_pressure": Num("Pa", (), "positive", hi=1e8),
    "exhaust_pressure": Num("Pa", (), "positive", hi=1e8),
    "heat_release": Num("J", (), "nonnegative", hi=1e6),
    "start": Num("rad", (), "finite", hi=10.0),
    "duration": Num("rad", (), "positive", hi=20.0),
    "efficiency": Num("", (), "positive", hi=100.0),
    "form": Num("", (), "finite", hi=100.0),
    "gamma": Num("", (), "positive", hi=3.0),
}
#: ``[excitation.speed]``: the crank's cyclic irregularity, a slow wander, or a measured speed–time table.
SPEED = {
    "crank_inertia": Num("kg*m^2", (), "positive", hi=1e3, lo=1e-6),
    "irregularity": Num("", (), "positive", hi=1.0),
    "wander_band": Num("rad/s", (2,), "positive", hi=2100.0),
    "wander_rate": Num("rad/s^2", (), "positive", hi=1e5),
    "time": Num("s", (None,), "finite", hi=1e5),
    "speed": Num("rad/s", (None,), "nonnegative", hi=2100.0),
}
#: ``[transients.<name>]``: speed–time and torque–time profiles (``suv-mj transient <name>``).
TRANSIENT = {
    "time": Num("s", (None,), "finite", hi=600.0),
    "speed": Num("rad/s", (None,), "nonnegative", hi=2100.0),
    "torque": Num("N*m", (None,), "finite", hi=1e5),
}
TRANSIENT_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")
#: The excitation's sub-tables and the transients, by the head of their keys: the descriptors :func:`spec_for` gives.
EXCITATION_TABLES = {"excitation.engine": ENGINE, "excitation.engine.pressure": PRESSURE,
                     "excitation.speed": SPEED}
#: The drive's amplitude when it is given directly: a torque on a rotation, a force on a translation.
AMPLITUDE = {"rotation": Num("N*m", (), "positive", hi=1e6, lo=1e-9),
             "translation": Num("N", (), "positive", hi=1e7, lo=1e-9)}
SECTION_SPECS = {
    "excitation": EXCITATION,
    "seat": {
        "body": Str(),
        "point": _POSITION,
        "level_reference": Num("m/s^2", (), "positive", hi=1e3, lo=1e-12),
    },
    "solver": {
        "integrator": Str(INTEGRATORS),
        "steps_per_period": Num("", (), "integer", hi=1e5),
        "window_periods": Num("", (), "integer", hi=1e4),
        "tolerance_db": Num("", (), "positive", hi=10.0, lo=1e-12),
        "max_duration": Num("s", (), "positive", hi=3600.0, lo=1e-3),
        "connector_length": Num("m", (), "positive", hi=10.0, lo=1e-4),
    },
}
# ---------------------------------------------------------------------------- connector characteristics (issue 35)
# A connector group may declare one characteristic beside its constant stiffness and damping (which stay the
# default and the constant-rate reference): a sub-table [<group>.<name>] of one of these, each leaf a key
# <group>.<name>.<leaf>; a table's columns and a curve's points are array leaves (or a CSV file beside the model).
_BAND = Num("Hz", (2,), "positive", hi=1e5, lo=1e-3)
DYNAMIC_STIFFNESS = {
    "frequency": Num("Hz", (None,), "positive", hi=1e5, lo=1e-3),
    "magnitude": Num("N/m", (None,), "positive", hi=1e10, lo=1.0),
    "loss_angle": Num("rad", (None,), hi=2 * math.pi),  # 0-90° is checked by the table, naming the row
    "outside": Str(("hold", "refuse")),
    "band": _BAND,
}
HYDROMOUNT = {
    "rubber_stiffness": Num("N/m", (), "positive", hi=1e10, lo=1.0),
    "rubber_damping": Num("N*s/m", (), "nonnegative", hi=1e8),
    "chamber_stiffness": Num("N/m", (), "positive", hi=1e10, lo=1.0),
    "bellows_stiffness": Num("N/m", (), "nonnegative", hi=1e10),
    "fluid_mass": Num("kg", (), "positive", hi=1e5, lo=1e-6),
    "track_damping": Num("N*s/m", (), "nonnegative", hi=1e8),
    "decoupler_mass": Num("kg", (), "positive", hi=1e5, lo=1e-6),
    "decoupler_damping": Num("N*s/m", (), "nonnegative", hi=1e8),
    "decoupler_stiffness": Num("N/m", (), "nonnegative", hi=1e10),
    "band": _BAND,
}
FORCE_CURVE = {
    "deflection": Num("m", (None,), hi=10.0),
    "force": Num("N", (None,), hi=1e8),
    "compression_gap": Num("m", (), "positive", hi=10.0, lo=1e-6),
    "compression_rate": Num("N/m", (), "positive", hi=1e10, lo=1.0),
    "tension_gap": Num("m", (), "positive", hi=10.0, lo=1e-6),
    "tension_rate": Num("N/m", (), "positive", hi=1e10, lo=1.0),
    "travel": Num("m", (2,), hi=10.0),
    "beyond_travel": Str(("error", "warn")),
}
#: The characteristic tables a connector group may hold, by sub-table name.
CHARACTERISTICS = {"dynamic_stiffness": DYNAMIC_STIFFNESS, "hydromount": HYDROMOUNT, "force_curve": FORCE_CURVE}
#: The connector kinds each characteristic is for: a data-sheet table on the rubber parts, a hydromount on an
#: engine mount, a force curve on any spring along a line of action.
CHARACTERISTIC_KINDS = {"dynamic_stiffness": ("mount", "bushing", "hose"), "hydromount": ("mount",),
                        "force_curve": CONNECTOR_KINDS}
#: ``[static]``: the loads of the static equilibrium the linear analyses linearise about.
STATIC = {
    "gravity": Flag(),
    "g": Num("m/s^2", (), "positive", hi=100.0, lo=0.01),
    "mean_torque": Num("N*m", (), hi=1e6),  # N on a translation drive (spec_for)
}
_MEAN_FORCE = Num("N", (), hi=1e7)

DESIGN_BOUNDS = Num("", (2,), "positive", hi=1e3, lo=1e-6)
DESIGN_RATIO = Num("", (), "positive", hi=1e3, lo=1e-6)
DESIGN_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")
ADDED_MASS = Num("kg", (None,), "positive", hi=1e4, lo=1e-6)
HINT_KEYS = ("kinetic", "strain", "pattern", "order")
MODE_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*$")


def spec_for(key: str, values: Mapping[str, Any]) -> Num | Str | Names | Flag:
    """The descriptor of the resolved key ``key`` (schema 2's spelling) of a model whose values are ``values``."""
    head, _, leaf = key.rpartition(".")
    section = head.split(".")[0]
    if head == "excitation" and leaf == "amplitude":
        axis = str(values.get("excitation.drive", "")).rpartition(".")[2]
        return AMPLITUDE["translation" if axis in TRANSLATIONS else "rotation"]
    if head == "static":
        axis = str(values.get("excitation.drive", "")).rpartition(".")[2]
        return _MEAN_FORCE if leaf == "mean_torque" and axis in TRANSLATIONS else STATIC[leaf]
    group, _, table = head.rpartition(".")
    if table in CHARACTERISTICS and f"{group}.kind" in values:
        return CHARACTERISTICS[table][leaf]
    if section in ("excitation", "transients") and head != "excitation":
        return _drive_spec(head, leaf, values)
    if head in SECTION_SPECS:
        return SECTION_SPECS[head][leaf]
    if section == "joints":
        return HINGE[leaf] if head.count(".") == 2 else JOINT[leaf]
    if f"{head}.dofs" in values:
        return BODY[leaf]
    return CONNECTOR[leaf]


def _drive_spec(head: str, leaf: str, values: Mapping[str, Any]) -> Num | Str:
    """The descriptor of a leaf of the excitation's sub-tables (components, engine, balance shafts, pressure,
    speed) or of a transient."""
    if head in EXCITATION_TABLES:
        return EXCITATION_TABLES[head][leaf]
    if head.startswith("excitation.components."):
        if leaf == "amplitude":
            axis = str(values.get(f"{head}.coordinate", "")).rpartition(".")[2]
            return AMPLITUDE["translation" if axis in TRANSLATIONS else "rotation"]
        return COMPONENT[leaf]
    if head.startswith("excitation.engine.balance_shafts."):
        return BALANCE_SHAFT[leaf]
    if head.startswith("transients."):
        return TRANSIENT[leaf]
    raise KeyError(f"{head}.{leaf}")
