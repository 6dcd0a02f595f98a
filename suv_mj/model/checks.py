"""The checks of a model's values, run for every model and variant: a body's inertia a rigid body can have, each
part's own frequency within a plausible band, the drive consistent with the engine, solver settings that can run,
and the study declarations naming what the model has.

They read the parts (:mod:`~suv_mj.model.parts`) and the geometry (:mod:`~suv_mj.model.geometry`), and raise
:class:`~suv_mj.model.errors.ModelError` with one line naming the file and the key.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping

import numpy as np

from types import MappingProxyType

from . import plausibility, restraint, schema1
from .errors import ModelError
from .drive_parts import drive_parts_of
from .geometry import BodyPlace, arm_squares
from .parts import Body, Connector, Excitation, Joint, Solver, Study
from .schema import GAS_TORQUE_KEYS
from .structure import TRANSLATIONS, Structure, axis_vector

__all__ = ["FREQUENCY_TOLERANCE", "MAX_TIME_STEPS", "PART_FREQUENCY_BAND", "check_inertia", "check_part_frequencies",
           "check_study", "check_zero_stiffness", "excitation_of", "inertia_tensor", "part_frequencies", "solver_of"]

#: excitation.frequency may differ from order × engine_speed by this fraction (the paper rounds 27.67 Hz to
#: 27.7 Hz, 0.12 %); more is an inconsistent file or override, refused.
FREQUENCY_TOLERANCE = 0.01
#: A part's own natural frequency on its connectors (the others held still) outside this band (Hz) is a unit slip.
PART_FREQUENCY_BAND = (0.1, 200.0)
#: The most time steps the shortest converged idle run (three FFT windows) may take (36 steps per period: 3024).
MAX_TIME_STEPS = 2_000_000


def inertia_tensor(v: np.ndarray) -> np.ndarray:
    """Table 1 order [Ix, Iy, Iz, Ixy, Iyz, Izx] → symmetric 3×3 (products used as tensor elements)."""
    ix, iy, iz, ixy, iyz, izx = v
    return np.array([[ix, ixy, izx], [ixy, iy, iyz], [izx, iyz, iz]])


def check_inertia(name: str, tensor: np.ndarray, where: str) -> None:
    """Refuse an inertia tensor no rigid body has: not positive definite, or against the triangle inequality."""
    eig = np.linalg.eigvalsh(tensor)
    if eig[0] <= 0:
        raise ModelError(f"{where}: {name}.inertia: not positive definite (principal moments {np.round(eig, 6).tolist()})")
    if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
        raise ModelError(f"{where}: {name}.inertia: principal moments {np.round(eig, 6).tolist()} "
                         "violate the triangle inequality (no rigid body has them)")


def part_frequencies(bodies: Mapping[str, Body], connectors: Iterable[Connector], joints: Iterable[Joint] = (), *,
                     arms: Mapping[str, tuple] | None = None) -> dict[str, dict[str, float]]:
    """Each part's own natural frequencies (Hz) on its connectors with every other part held still.

    Along a translation axis a: sqrt(Σ k (d·a)² / m)/2π over the connectors' instances; about a rotation axis:
    sqrt(K/I)/2π with K = Σ k ((r × d)·a)² about the mass centre plus the stiffness of the joint hinges about that
    axis of the joints the body is part of. Computed for the body's own motions (``dofs``; a body with none given,
    for the bounce and the two tilts); a motion with no stiffness is left out. ``arms``: the geometry's
    (:attr:`suv_mj.model.geometry.Geometry.arms`), computed here when not given.

    Returns
    -------
    dict
        Body name → axis (``"z"``, ``"rx"``, …) → frequency in Hz (only the motions that have a stiffness).
    """
    out: dict[str, dict[str, float]] = {}
    connectors, joints = list(connectors), list(joints)
    if arms is None:
        arms = arm_squares((BodyPlace(n, b.dofs, b.com, b.size, b.measurement_points) for n, b in bodies.items()),
                           connectors)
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


def check_part_frequencies(bodies: Mapping[str, Body], connectors, joints, arms, where: str,
                           allowed: Mapping[str, str] = MappingProxyType({})) -> None:
    """Refuse a part whose own frequency shows a unit slip (``"11.5 g"``, ``"53.3 kN/mm"``, a suspension in N/m),
    naming its keys, before the time-step guard would blame ``solver.steps_per_period`` for it: bodies, connector
    groups and hinges, both ways (:mod:`~suv_mj.model.plausibility`; ``[plausibility]`` accepts a real part); and a
    stiffness of exactly zero that alone holds a motion (:func:`suv_mj.model.restraint.zero_stiffness`)."""
    message = plausibility.part_message(part_frequencies(bodies, connectors, joints, arms=arms), bodies, connectors,
                                        joints, allowed, PART_FREQUENCY_BAND)
    if message:
        raise ModelError(f"{where}: {message}")


def check_zero_stiffness(structure: Structure, bodies: Mapping[str, Body], connectors, joints, where: str) -> None:
    """Refuse a stiffness of exactly zero that alone holds a motion, naming its keys and the coordinate it frees
    (:func:`suv_mj.model.restraint.zero_stiffness`)."""
    message = restraint.zero_stiffness(structure, bodies, connectors, joints)
    if message:
        raise ModelError(f"{where}: {message}")


def excitation_of(values: Mapping[str, Any], structure: Structure, where: str) -> Excitation:
    """The drive of the resolved ``values``, refused when its frequency is not order × engine speed."""
    g = {k: float(values[f"excitation.{k}"]) if f"excitation.{k}" in values else None for k in GAS_TORQUE_KEYS}
    amplitude = float(values["excitation.amplitude"]) if "excitation.amplitude" in values else None
    orders = drive_parts_of(values, structure, where)  # components, engine, speed, transients (issue 34)
    if amplitude is None and g["pressure"] is None and orders.engine is None and not orders.components:
        raise ModelError(f"{where}: excitation.amplitude: missing (or eq. 6's gas-torque inputs)")
    if amplitude is None and structure.drive.rpartition(".")[2] in TRANSLATIONS and orders.engine is None \
            and not orders.components:
        raise ModelError(f"{where}: excitation.drive: {structure.drive!r} is a translation, and the gas torque of eq. 6 "
                         "is a torque: drive a rotation, or give excitation.amplitude as a force (N)")
    ex = Excitation(float(values["excitation.frequency"]), g["pressure"], g["piston_area"], g["crank_radius"],
                    g["rod_length"], g["fraction"], float(values["excitation.engine_speed"]),
                    float(values["excitation.order"]), structure.drive, amplitude, orders.components, orders.engine,
                    orders.speed, dict(orders.transients or {}), orders.max_order,
                    orders.steps_per_order_period)
    if abs(ex.frequency - ex.order_frequency) > FREQUENCY_TOLERANCE * ex.order_frequency:
        raise ModelError(f"{where}: excitation.frequency: {ex.frequency:g} Hz is not order × engine speed "
                         f"({ex.order:g} × {ex.rpm:.6g} rpm / 60 = {ex.order_frequency:.4g} Hz) within "
                         f"{FREQUENCY_TOLERANCE:.0%}; a file gives both, so set excitation.engine_speed = "
                         f"\"{ex.frequency * 60 / ex.order:.6g} rpm\" too (an override of one moves the other), or use --rpm")
    return ex


def solver_of(values: Mapping[str, Any], excitation: Excitation, where: str) -> Solver:
    """The solver settings of the resolved ``values``, refused when the idle run could not run with them."""
    s = "solver."
    solver = Solver(values[s + "integrator"], int(values[s + "steps_per_period"]), int(values[s + "window_periods"]),
                    float(values[s + "tolerance_db"]), float(values[s + "max_duration"]),
                    float(values[s + "connector_length"]))
    if solver.steps_per_period < 8:
        raise ModelError(f"{where}: solver.steps_per_period: at least 8 steps per excitation period are needed")
    if solver.max_duration < 3 * solver.window_periods / excitation.frequency:
        raise ModelError(f"{where}: solver.max_duration: shorter than three FFT windows")
    least = 3 * solver.window_periods * solver.steps_per_period  # three windows: the shortest converged run
    if least > MAX_TIME_STEPS:
        raise ModelError(f"{where}: solver.steps_per_period: {solver.steps_per_period} steps per period make at least "
                         f"{least:.3g} time steps (3 windows of {solver.window_periods} periods), more than the "
                         f"{MAX_TIME_STEPS:.0e} a run may take; use fewer steps per period")
    return solver


_VARIABLE_KINDS = ("not a mass, stiffness or damping of the model "
                   "(<body>.mass, <connector>.stiffness|damping, joints.<j>.<axis>.stiffness|damping)")


def check_study(study: Study, bodies, connectors, joints, structure: Structure, where: str) -> None:
    """The design variables, the named designs, the added-mass blocks and the mode-name hints name things the model
    has."""
    variable_keys = {f"{b}.mass" for b in bodies}
    variable_keys |= {f"{c.key}.{q}" for c in connectors for q in ("stiffness", "damping")}
    variable_keys |= {f"joints.{j.key}.{a}.{q}" for j in joints for a in j.hinges for q in ("stiffness", "damping")}
    seen: dict[str, str] = {}
    for d in study.design:
        key = schema1.canonical_key(d.key)
        if key not in variable_keys:
            raise ModelError(f"{where}: design.variables.{d.key}: {_VARIABLE_KINDS}")
        if key in seen:
            raise ModelError(f"{where}: design.variables.{d.key}: the same variable as design.variables.{seen[key]}")
        seen[key] = d.key
    for d in study.designs.values():
        for key in d.ratios:
            if schema1.canonical_key(key) not in variable_keys:
                raise ModelError(f"{where}: designs.{d.name}.{key}: {_VARIABLE_KINDS}")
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
