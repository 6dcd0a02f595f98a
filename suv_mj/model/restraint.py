"""Motions nothing holds: a free motion named by its coordinates, and a zero stiffness that alone holds one.

The loader's restraint check (:mod:`~suv_mj.model.file`) counts every connector instance and joint hinge with unit
stiffness: the structure must hold every combination of the coordinates. A stiffness given as exactly zero is
allowed by the schema, and where it is the only thing that holds a motion it leaves a rigid-body mode that every
analysis would refuse later without knowing the key; :func:`zero_stiffness` says so on load, naming the key(s) and
the coordinate (the loader raises it).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from .structure import ROTATIONS, TRANSLATIONS, Structure

__all__ = ["free_motion", "restraint_rows", "zero_stiffness"]


def _scale(structure: Structure, bodies: Mapping) -> np.ndarray:
    """Per coordinate: 1 for a translation, the body's size (m) for a rotation, so that both kinds weigh alike."""
    scale = np.ones(structure.size)
    for i, c in enumerate(structure.coordinates):
        body, _, axis = c.rpartition(".")
        if axis in ROTATIONS:
            scale[i] = max(float(np.linalg.norm(bodies[body].size)), 1e-3)
    return scale


def _motion(structure: Structure, bodies: Mapping, q: np.ndarray, prefer=()) -> tuple[list[str], str]:
    """The coordinates that move most in ``q`` (rotations weighed at the body's size; those within half of the
    largest, the bodies in ``prefer`` first among equals), and what the first one's body does ("can move along x")."""
    weight = np.abs(q) * _scale(structure, bodies)
    top = weight.max()
    rank = sorted(range(structure.size), key=lambda i: (-round(weight[i] / top, 6),
                                                        structure.coordinates[i].rpartition(".")[0] not in prefer, i))
    coords = [structure.coordinates[i] for i in rank if weight[i] >= 0.5 * top]
    body, _, axis = coords[0].rpartition(".")
    return coords, f"{body} can {'move along ' + axis if axis in TRANSLATIONS else 'turn about ' + axis[1]}"


def _with(coords: list[str]) -> str:
    """", with b.z and c.z" for the coordinates after the first (three at most named)."""
    if len(coords) < 2:
        return ""
    named = coords[1:3] + ([f"{len(coords) - 3} more"] if len(coords) > 3 else [])
    return ", with " + (" and ".join(named) if len(named) < 3 else f"{', '.join(named[:-1])} and {named[-1]}")


def free_motion(structure: Structure, bodies: Mapping, q: np.ndarray) -> str:
    """'`coordinate` is free: …' for a motion ``q`` (coordinates in their own units) that nothing restrains: named
    by its coordinate, the one the file declares, and what its body does."""
    coords, does = _motion(structure, bodies, q)
    return f"{coords[0]} is free: no connector or joint restrains it ({does}{_with(coords)})"


def restraint_rows(structure: Structure, connectors, hinges) -> tuple[np.ndarray, list[str]]:
    """The unit-stiffness restraint of each connector instance (its line of action's relative motion) and each
    joint hinge (its coordinate), with the stiffness key of each row: ``hinges`` are ``(joint key, child, axis)``."""
    n = structure.size
    rows, keys = [], []
    for c in connectors:
        for p, e in zip(c.points, c.directions):
            rows.append(e @ (structure.point_jacobian(c.body_b, p) - structure.point_jacobian(c.body_a, p)))
            keys.append(f"{c.key}.stiffness")
    for joint, child, axis in hinges:
        rows.append(np.eye(n)[structure.index(f"{child}.{axis}")])
        keys.append(f"joints.{joint}.{axis}.stiffness")
    return np.array(rows).reshape(-1, n), keys


def zero_stiffness(structure: Structure, bodies: Mapping, connectors, joints) -> str | None:
    """The message refusing a stiffness of exactly zero that alone holds a motion (its key(s) and the coordinate it
    frees), or None. Only computes where some connector or hinge stiffness is exactly zero."""
    hinges = [(j.key, j.child, a, h.stiffness) for j in joints for a, h in j.hinges.items()]
    if all(c.stiffness > 0 for c in connectors) and all(h[3] > 0 for h in hinges):
        return None
    rows, keys = restraint_rows(structure, connectors, [h[:3] for h in hinges])
    k = np.array([c.stiffness for c in connectors for _ in c.points] + [h[3] for h in hinges])
    scale = _scale(structure, bodies)
    held = rows[k > 0] / scale[None, :]
    if len(held):
        w, v = np.linalg.eigh(held.T @ held)
        if w[0] > 1e-9 * max(w[-1], 1e-300):
            return None
        q = v[:, 0] / scale
    else:
        q = np.eye(structure.size)[0]
    acting = np.abs(rows @ q)
    zero = list(dict.fromkeys(key for key, kk, a in zip(keys, k, acting) if kk == 0 and a > 1e-9 * acting.max()))
    named = " and ".join(zero) if len(zero) < 3 else f"{', '.join(zero[:-1])} and {zero[-1]}"
    touched = {b for c in connectors if c.stiffness == 0 for b in (c.body_a, c.body_b)}
    touched |= {h[1] for h in hinges if h[3] == 0}
    coords, does = _motion(structure, bodies, q, prefer=touched)
    return (f"{named} {'is' if len(zero) == 1 else 'are'} 0, which leaves {coords[0]} free: a rigid-body mode "
            f"({does}{_with(coords)}; nothing else restrains it); give {'it' if len(zero) == 1 else 'them'} a "
            "stiffness")
