"""The model's geometry, built and checked once per geometry: the structure, where each body sits, each connector's
points and lines of action, each joint's point and hinges, the seat.

Every variant that changes only values (masses, inertias, stiffnesses, dampings, the drive, the solver) shares its
model's :class:`Geometry` object (:meth:`suv_mj.model.Model.with_params`): the structure, the restraint check,
the duplicate-connector check and the connectors' arms about each mass centre are computed once per object, never
per variant.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import Any, Iterable, Mapping

import numpy as np

from .errors import ModelError
from .placement import placement_message
from .restraint import free_motion
from .structure import AXES, GROUND, ROTATIONS, TRANSLATIONS, Structure, StructureError
from .structure import build as build_structure
from .units import frozen

__all__ = ["BodyPlace", "ConnectorLine", "GEOMETRY_LEAVES", "Geometry", "JointPlace", "MEASUREMENT_BOX_MARGIN",
           "SEAT_BOX_MARGIN",
           "arm_squares", "bodies_of", "is_geometry_key"]

#: The leaves that are geometry (the structure, places, points and lines of action), by the table they belong to;
#: a variant that changes one of them gets a geometry of its own.
GEOMETRY_LEAVES = {"body": ("dofs", "com", "size", "measurement_points"),
                   "connector": ("kind", "body_a", "body_b", "points", "directions"),
                   "joint": ("parent", "child", "point"),
                   "seat": ("body", "point"), "excitation": ("drive",)}
#: A seat point farther than this (m) outside its body's box (mass centre ± size/2) is on the wrong body. The boxes
#: are for display and centred on the calibrated mass centre, so the shipped seat lies 0.25 m outside its box and a
#: 5 cm move of it (the design claim's robustness check) must still pass.
SEAT_BOX_MARGIN = 0.4
#: A measurement point farther outside its body's box (mass centre ± size/2) than this share of the body's largest
#: size is on the wrong body or in the wrong unit. The boxes are centred on the calibrated mass centre, which the
#: calibration moves by up to 0.8 m within a floor segment, so the shipped points lie up to 0.72 m (0.40 of the rear
#: floor's 1.8 m) outside them with the mass centres anywhere in their calibration bounds; a point typed in mm, or
#: with another body's coordinates, lies metres outside.
MEASUREMENT_BOX_MARGIN = 0.5


def bodies_of(values: Mapping[str, Any]) -> list[str]:
    """The body names of a values mapping, in file order (each body has a ``dofs`` key)."""
    return [k[: -len(".dofs")] for k in values if k.endswith(".dofs")]


def is_geometry_key(key: str, values: Mapping[str, Any]) -> bool:
    """Whether the resolved key ``key`` of a model with ``values`` is part of its geometry (:data:`GEOMETRY_LEAVES`)."""
    head, _, leaf = key.rpartition(".")
    if head in ("seat", "excitation"):
        return leaf in GEOMETRY_LEAVES[head]
    if head.startswith("joints."):
        return head.count(".") == 1 and leaf in GEOMETRY_LEAVES["joint"]
    if f"{head}.dofs" in values:
        return leaf in GEOMETRY_LEAVES["body"]
    return f"{head}.kind" in values and leaf in GEOMETRY_LEAVES["connector"]


@dataclass(frozen=True, eq=False)
class BodyPlace:
    """Where a body is and how it may move: its ``dofs`` (global axes), mass centre, display box and measurement
    points (m, global at rest)."""

    name: str
    dofs: tuple[str, ...]
    com: np.ndarray
    size: np.ndarray
    measurement_points: np.ndarray


@dataclass(frozen=True, eq=False)
class ConnectorLine:
    """A connector group's geometry: its kind, ends and, per instance, its point (m) and unit line of action."""

    key: str
    kind: str
    body_a: str
    body_b: str
    points: np.ndarray
    directions: np.ndarray

    @property
    def count(self) -> int:
        return len(self.points)


@dataclass(frozen=True, eq=False)
class JointPlace:
    """A joint's geometry: ``child`` hangs from ``parent`` at ``point`` (m) by the rotations ``hinges``."""

    key: str
    parent: str
    child: str
    point: np.ndarray
    hinges: tuple[str, ...]


def _body_name(name: str, known: Iterable[str], key: str, where: str, ground: bool) -> str:
    if name in known or (ground and name == GROUND):
        return name
    choices = ", ".join(known) + ("; or ground" if ground else "")
    raise ModelError(f"{where}: {key}: {name!r} is not one of the model's bodies ({choices})")


@dataclass(frozen=True, eq=False)
class Geometry:
    """The geometry of one model, checked when built (:meth:`from_values`); immutable, shared by its value variants.

    ``bodies`` in MJCF order (``structure.bodies``), ``connectors`` in the loader's order (sorted group keys),
    ``joints`` in file order.
    """

    structure: Structure
    bodies: Mapping[str, BodyPlace]
    connectors: tuple[ConnectorLine, ...]
    joints: tuple[JointPlace, ...]
    seat_body: str
    seat_point: np.ndarray

    @classmethod
    def from_values(cls, values: Mapping[str, Any], where: str) -> "Geometry":
        """The geometry the resolved ``values`` declare, checked: the connectors' ends and lines, the joints' tree,
        every motion restrained and no connector group pasted twice.

        Raises
        ------
        ModelError
            One line naming the file ``where`` and the key.
        """
        names = bodies_of(values)
        places = {n: BodyPlace(n, tuple(a for a in AXES if a in values[f"{n}.dofs"]), values[f"{n}.com"],
                               values[f"{n}.size"], values[f"{n}.measurement_points"]) for n in names}
        lines = []
        for g in sorted({k.rsplit(".", 1)[0] for k in values if k.endswith(".kind")}):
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
            lines.append(ConnectorLine(g, values[f"{g}.kind"], a, b, points, frozen(dirs / norms[:, None])))
        joints = []
        for key in [k[len("joints."): -len(".parent")] for k in values if k.startswith("joints.") and k.endswith(".parent")]:
            p = f"joints.{key}"
            joints.append(JointPlace(key, values[f"{p}.parent"], values[f"{p}.child"], values[f"{p}.point"],
                                     tuple(a for a in ROTATIONS if f"{p}.{a}.stiffness" in values)))
        try:
            structure = build_structure({n: places[n].dofs for n in names},
                                        [(j.key, j.parent, j.child, j.hinges, j.point) for j in joints],
                                        {n: places[n].com for n in names}, values["excitation.drive"])
        except StructureError as exc:
            raise ModelError(f"{where}: {exc}") from None
        geometry = cls(structure, MappingProxyType({n: places[n] for n in structure.bodies}), tuple(lines),
                       tuple(joints), _body_name(values["seat.body"], names, "seat.body", where, ground=False),
                       values["seat.point"])
        message = placement_message(geometry.bodies, geometry.connectors, geometry.joints,
                                    (geometry.seat_body, geometry.seat_point))
        if message:
            raise ModelError(f"{where}: {message}")
        geometry._check_restrained(where)
        geometry._check_duplicates(where)
        return geometry

    def check_seat(self, where: str) -> None:
        """Refuse a seat point more than :data:`SEAT_BOX_MARGIN` outside its body's box, naming ``seat.point``."""
        body = self.bodies[self.seat_body]
        gap = float(np.linalg.norm(np.maximum(np.abs(self.seat_point - body.com) - body.size / 2, 0.0)))
        if gap > SEAT_BOX_MARGIN:
            raise ModelError(f"{where}: seat.point: {gap:.3g} m outside the box of seat.body {self.seat_body!r} "
                             f"(more than {SEAT_BOX_MARGIN:g} m); is it on another body?")

    def check_measurement_points(self, where: str) -> None:
        """Refuse a measurement point more than :data:`MEASUREMENT_BOX_MARGIN` of its body's largest size outside the
        body's box, naming ``<body>.measurement_points[i]``."""
        for name, body in self.bodies.items():
            margin = MEASUREMENT_BOX_MARGIN * float(np.max(body.size))
            for i, p in enumerate(np.asarray(body.measurement_points, float).reshape(-1, 3)):
                gap = float(np.linalg.norm(np.maximum(np.abs(p - body.com) - body.size / 2, 0.0)))
                if gap > margin:
                    raise ModelError(f"{where}: {name}.measurement_points[{i}]: {gap:.3g} m outside the box of {name!r} "
                                     f"(mass centre ± size/2; more than {margin:.3g} m, {MEASUREMENT_BOX_MARGIN:g} of "
                                     "its largest size); is it on another body, or in mm?")

    @cached_property
    def arms(self) -> Mapping[str, tuple[tuple[int, str, float], ...]]:
        """Body name → (connector index, axis, Σ (d·a)² or Σ ((r × d)·a)² over its instances), for the parts' own
        frequencies (:func:`suv_mj.model.checks.part_frequencies`): computed once per geometry."""
        return arm_squares(self.bodies.values(), self.connectors)

    def _check_restrained(self, where: str) -> None:
        """Refuse a motion that no connector or joint restrains, naming the body and the direction.

        Each connector instance and each joint hinge counts with unit stiffness: the structure, not its values, must
        hold every combination of the coordinates (a stiffness set to zero is the linear analysis's rigid-body mode).
        """
        st = self.structure
        n = st.size
        scale = np.ones(n)  # rotations in metres at the body's size, so that both kinds of column weigh alike
        for i, c in enumerate(st.coordinates):
            body, _, axis = c.rpartition(".")
            if axis in ROTATIONS:
                scale[i] = max(float(np.linalg.norm(self.bodies[body].size)), 1e-3)
        rows = [e @ (st.point_jacobian(c.body_b, p) - st.point_jacobian(c.body_a, p))
                for c in self.connectors for p, e in zip(c.points, c.directions)]
        for body in st.joint_of:  # each hinge of a joint child: its own coordinate
            for axis in st.dofs[body]:
                rows.append(np.eye(n)[st.index(f"{body}.{axis}")])
        R = np.array(rows).reshape(-1, n) / scale[None, :] if rows else np.zeros((0, n))
        w, v = np.linalg.eigh(R.T @ R)
        if w[0] <= 1e-9 * max(w[-1], 1e-300) or len(rows) == 0:
            raise ModelError(f"{where}: {self._free_motion(v[:, 0] / scale)}")

    def _free_motion(self, q: np.ndarray) -> str:
        """The free motion ``q`` named by the coordinates that move in it (``frame_front.x is free: …``,
        :func:`suv_mj.model.restraint.free_motion`): a body carried by a free parent moves as much as the parent, so
        its name would point at the wrong table."""
        return free_motion(self.structure, self.bodies, q)

    def _check_duplicates(self, where: str) -> None:
        """Refuse a connector group that repeats an earlier one under a new name (same kind and bodies, either way
        round, the same points and lines of action in any order): a pasted copy that would double its stiffness."""
        def lines(c: ConnectorLine) -> np.ndarray:  # each instance as its point and its line (d and -d: one line)
            d = c.directions * np.where(c.directions[np.arange(c.count), np.argmax(np.abs(c.directions), 1)] < 0,
                                        -1.0, 1.0)[:, None]
            rows = np.round(np.hstack([c.points, d]), 9)
            return rows[np.lexsort(rows.T[::-1])]

        memo: dict[int, np.ndarray] = {}  # each connector's lines computed once, not once per pair
        for i, c in enumerate(self.connectors):
            for h, other in enumerate(self.connectors[:i]):
                if (c.kind, {c.body_a, c.body_b}, c.count) != (other.kind, {other.body_a, other.body_b}, other.count):
                    continue
                if np.array_equal(memo.setdefault(i, lines(c)), memo.setdefault(h, lines(other))):
                    raise ModelError(f"{where}: {c.key}: duplicates {other.key} (the same kind, bodies, points and "
                                     "directions under another name, which would double its stiffness); remove one")


def arm_squares(bodies: Iterable[BodyPlace], connectors: Iterable) -> dict[str, tuple[tuple[int, str, float], ...]]:
    """Body name → (connector index, axis, Σ (d·a)² along a translation a, or Σ ((r × d)·a)² about a rotation a,
    r the arm from the mass centre) over the instances of each connector on it, for the body's own motions (its
    ``dofs``; a body with none given: the bounce and the two tilts). ``connectors``: anything with ``body_a``,
    ``body_b``, ``points`` and ``directions``."""
    connectors = list(connectors)
    out = {}
    for b in bodies:
        terms = []
        for i, c in enumerate(connectors):
            if b.name not in (c.body_a, c.body_b):
                continue
            r, d = np.asarray(c.points, float) - b.com, np.asarray(c.directions, float)
            for a in b.dofs or ("z", "rx", "ry"):
                # the axis's component of d, or of the arm r × d (np.cross's own products, without its overhead)
                ax = AXES.index(a) % 3
                j, m = (ax + 1) % 3, (ax + 2) % 3
                along = d[:, ax] if a in TRANSLATIONS else r[:, j] * d[:, m] - r[:, m] * d[:, j]
                terms.append((i, a, float(np.sum(along ** 2))))
        out[b.name] = tuple(terms)
    return out
