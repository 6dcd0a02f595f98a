"""The vehicle's structure as the model file declares it: bodies and their motions, the kinematic tree of joints,
the coordinates in MJCF order, the drive coordinate and the connectors' ends; with the tree's rigid-body
kinematics at rest (the one point Jacobian, re-exported by :mod:`suv_mj.dynamics.kinematics`).

Every body moves in global axes: a root body (no joint above it) by the translations and rotations its ``dofs``
name, about its mass centre; a joint's child turns relative to its parent about the joint's point by the hinges
the joint frees (its ``dofs``). A body's coordinates are named ``<body>.<axis>`` with axis one of
:data:`AXES`; the coordinates are ordered as MuJoCo numbers them: the bodies depth first (roots and children in
file order), each body's axes in :data:`AXES` order.

Linearised about rest, a material point p of body b moves by u = J_p q with J_p = Σ over the chain from b's
root to b of (translations + θ × (p − pivot)): the one point Jacobian of the package.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np

__all__ = ["AXES", "GROUND", "ROTATIONS", "TRANSLATIONS", "Structure", "StructureError", "axis_vector", "build"]

#: Ground: the fixed end of a connector or the parent of a joint hung from the world.
GROUND = "ground"
#: The motions a body may have, in global axes: translations along x, y, z and rotations about x, y, z.
AXES = ("x", "y", "z", "rx", "ry", "rz")
TRANSLATIONS = AXES[:3]
ROTATIONS = AXES[3:]


def axis_vector(axis: str) -> np.ndarray:
    """Unit vector of a translation or rotation axis (``"x"`` and ``"rx"`` both give (1, 0, 0))."""
    v = np.zeros(3)
    v[AXES.index(axis) % 3] = 1.0
    return v


class StructureError(ValueError):
    """A structure that cannot be built; the message names the key (wrapped in ``ModelError`` by the loader)."""


@dataclass(frozen=True, eq=False)
class Structure:
    """Names and the kinematic tree of a vehicle, with the pivot each body turns about.

    Attributes
    ----------
    bodies : tuple of str
        Body names in MJCF order (depth first, roots and children in file order).
    dofs : {body: tuple of str}
        Each body's coordinates' axes, in :data:`AXES` order.
    parent : {body: str}
        The body each joint's child hangs from (or :data:`GROUND`); roots are absent.
    joint_of : {body: str}
        The joint key each child hangs by.
    pivot : {body: (3,) array}
        The point (m, global) its own rotations turn about: its mass centre, or its joint's point.
    coordinates : tuple of str
        ``<body>.<axis>`` in MJCF order.
    drive : str
        The coordinate the excitation acts on.
    """

    bodies: tuple[str, ...]
    dofs: Mapping[str, tuple[str, ...]]
    parent: Mapping[str, str]
    joint_of: Mapping[str, str]
    pivot: Mapping[str, np.ndarray]
    coordinates: tuple[str, ...]
    drive: str

    @property
    def size(self) -> int:
        """The number of coordinates (MuJoCo's nv)."""
        return len(self.coordinates)

    def index(self, coordinate: str) -> int:
        """Position of ``<body>.<axis>`` among :attr:`coordinates`."""
        return self._index[coordinate]

    @property
    def _index(self) -> dict[str, int]:
        cache = self.__dict__.get("_index_cache")
        if cache is None:
            cache = {c: i for i, c in enumerate(self.coordinates)}
            object.__setattr__(self, "_index_cache", cache)
        return cache

    def chain(self, body: str) -> tuple[str, ...]:
        """The bodies from ``body``'s root down to ``body``: those whose coordinates move it."""
        out = [body]
        while out[-1] in self.parent and self.parent[out[-1]] != GROUND:
            out.append(self.parent[out[-1]])
        return tuple(out[::-1])

    def children(self, body: str) -> tuple[str, ...]:
        """The bodies that hang from ``body`` by a joint, in MJCF order."""
        return tuple(b for b in self.bodies if self.parent.get(b) == body)

    def roots(self) -> tuple[str, ...]:
        """The bodies that are children of the world (no joint above them, or a joint to the ground)."""
        return tuple(b for b in self.bodies if self.parent.get(b, GROUND) == GROUND)

    def is_joint_child(self, body: str) -> bool:
        return body in self.joint_of

    def rotation_jacobian(self, body: str) -> np.ndarray:
        """(3 × n) rotation (rad, global axes) of ``body`` per coordinate; :data:`GROUND` gives zeros."""
        J = np.zeros((3, self.size))
        if body == GROUND:
            return J
        for b in self.chain(body):
            for axis in self.dofs[b]:
                if axis in ROTATIONS:
                    J[ROTATIONS.index(axis), self._index[f"{b}.{axis}"]] = 1.0
        return J

    def point_jacobian(self, body: str, point) -> np.ndarray:
        """(3 × n) displacement (m) of the material point ``point`` (global at rest, m) of ``body`` per coordinate.

        :data:`GROUND` gives zeros. u = J(0) − [p]× J_r: the Jacobian is affine in the point, so each body's two
        parts are built once per structure.
        """
        if body == GROUND:
            return np.zeros((3, self.size))
        origin, rotation = self._maps(body)
        return origin - _skew(np.asarray(point, dtype=float)) @ rotation

    def _maps(self, body: str) -> tuple[np.ndarray, np.ndarray]:
        """(J(0), J_r) of ``body``: its point Jacobian at the global origin and its rotation Jacobian."""
        cache = self.__dict__.setdefault("_maps_cache", {})
        if body not in cache:
            J = np.zeros((3, self.size))
            for b in self.chain(body):
                for axis in self.dofs[b]:
                    i = self._index[f"{b}.{axis}"]
                    if axis in TRANSLATIONS:
                        J[TRANSLATIONS.index(axis), i] = 1.0
                    else:
                        J[:, i] = _unit_cross(ROTATIONS.index(axis), -self.pivot[b])  # θ × (0 − pivot)
            J.setflags(write=False)
            rotation = self.rotation_jacobian(body)
            rotation.setflags(write=False)
            cache[body] = (J, rotation)
        return cache[body]


def _unit_cross(k: int, w: np.ndarray) -> np.ndarray:
    """e_k × w for the unit axis e_k: np.cross's own products and differences, bit for bit (signed zeros too),
    without its per-call overhead (a structure is built for every model a study or a fit makes)."""
    e = (1.0 if k == 0 else 0.0, 1.0 if k == 1 else 0.0, 1.0 if k == 2 else 0.0)
    return np.array([e[1] * w[2] - e[2] * w[1], e[2] * w[0] - e[0] * w[2], e[0] * w[1] - e[1] * w[0]])


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def build(dofs: Mapping[str, Iterable[str]], joints: Iterable[tuple[str, str, str, Iterable[str], np.ndarray]],
          com: Mapping[str, np.ndarray], drive: str) -> Structure:
    """The structure of bodies ``dofs`` (file order) hung by ``joints`` (key, parent, child, hinge axes, point).

    Raises
    ------
    StructureError
        A joint to an unknown body, a body hanging from two joints, a loop, a joint child whose ``dofs`` are not
        its joint's hinges, a drive on a coordinate its body does not have; the message names the key.
    """
    order = list(dofs)
    axes = {b: tuple(a for a in AXES if a in set(v)) for b, v in dofs.items()}
    parent, joint_of, pivot = {}, {}, {b: np.asarray(com[b], dtype=float) for b in order}
    for key, par, child, hinges, point in joints:
        where = f"joints.{key}"
        for role, name in (("parent", par), ("child", child)):
            if name not in axes and not (role == "parent" and name == GROUND):
                raise StructureError(f"{where}.{role}: {name!r} is not one of the model's bodies "
                                     f"({', '.join(order)}{'; or ground' if role == 'parent' else ''})")
        if par == child:
            raise StructureError(f"{where}: parent and child are both {child!r}")
        if child in joint_of:
            raise StructureError(f"{where}.child: {child!r} already hangs from joints.{joint_of[child]}; a body "
                                 "hangs from one joint at most (two would close a loop)")
        hinges = tuple(hinges)
        if set(axes[child]) != set(hinges):
            raise StructureError(f"{child}.dofs: {child!r} hangs from {where}, so its dofs are that joint's hinges "
                                 f"({', '.join(a for a in ROTATIONS if a in hinges)}), not "
                                 f"{', '.join(axes[child]) or 'none'}")
        parent[child], joint_of[child], pivot[child] = par, key, np.asarray(point, dtype=float)
    for body in order:  # every chain must end at a root: a cycle of joints never does
        seen = [body]
        while seen[-1] in parent and parent[seen[-1]] != GROUND:
            nxt = parent[seen[-1]]
            if nxt in seen:
                loop = seen[seen.index(nxt):] + [nxt]
                raise StructureError(f"joints.{joint_of[body]}: the joints form a loop "
                                     f"({' -> '.join(loop[::-1])}); the joints must form a tree")
            seen.append(nxt)
    ordered: list[str] = []

    def visit(b: str) -> None:
        ordered.append(b)
        for c in order:
            if parent.get(c) == b:
                visit(c)

    for b in order:
        if parent.get(b, GROUND) == GROUND:
            visit(b)
    coordinates = tuple(f"{b}.{a}" for b in ordered for a in axes[b])
    body, _, axis = drive.rpartition(".")
    if body not in axes:
        raise StructureError(f"excitation.drive: {drive!r}: {body!r} is not one of the model's bodies "
                             f"(expected <body>.<axis>, e.g. {coordinates[0]})")
    if axis not in axes[body]:
        raise StructureError(f"excitation.drive: {drive!r}: {body} has no {axis!r} coordinate "
                             f"(its dofs: {', '.join(axes[body])})")
    return Structure(tuple(ordered), {b: axes[b] for b in ordered}, parent, joint_of, pivot, coordinates, drive)
