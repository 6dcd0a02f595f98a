"""Name every mode of any vehicle from its energy, and keep the names on the same shapes through a sweep.

A mode's name comes from the model file's ``[mode_names]`` hints where it gives them, else from its dominant
energy. Each candidate name stands for a share of one kind of energy, a number in [0, 1] per mode:

- a **kinetic** name (a hint's ``kinetic``, or a body coordinate ``<body>.<axis>`` itself): the share of the mode's
  kinetic energy in those body coordinates, each the body's mass times its mass centre's motion along the axis
  squared, or its moment of inertia about the axis times its rotation squared (global axes);
- a **strain** name (a hint's ``strain``, or a joint hinge ``joints.<j>.<axis>`` itself): the share of the strain
  energy in those joint hinges and connector groups, optionally projected on a deflection ``pattern`` of the
  groups' instances (a hint's; the rigid modes of a body on its springs).

The hints are assigned first, all at once (the assignment of greatest summed share, one mode per hint; of several
hints of the same kind, ``order`` 1 goes to the lowest of their modes); the modes left are named by the body
coordinates and joint hinges no hint already stands for, again by one assignment. So every mode has a name, no
name is given twice, and a model with the same structure gets the same names. The paper's model files give a hint
per mode, which names its 13 modes ``powertrain.bounce`` … ``floor.torsion_2``.

A name without a hint follows the hints' convention, ``<part>.<motion>`` (:func:`plain_name`): a body coordinate
is named by the body and its rigid motion (``powertrain.roll`` for ``powertrain.rx``, ``front_floor.bounce`` for
``front_floor.z``: :data:`BODY_MOTIONS`), a joint hinge by the joint and its deformation (``b_pillar.torsion`` for
``joints.b_pillar.rx``: :data:`JOINT_MOTIONS`; a joint to the ground turns its body, so roll, pitch and yaw). The
words are the paper's, so a vehicle without hints reads like one with them, and the floor's roll and the engine's
roll are told apart by their part.

Through a sweep (:func:`track`), the names of the previous step are kept: the new modes are assigned to them by
energy share plus a small weight of the mass-weighted MAC against the previous shapes, so a name stays on its
physical character where two modes veer and MAC decides between modes of the same kind.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics.linear import LinearSystem, Modes
from ..model import Model
from ..model.structure import ROTATIONS, TRANSLATIONS
from ..util.mac import mac

__all__ = ["BODY_MOTIONS", "JOINT_MOTIONS", "Candidate", "candidates", "identify", "names", "plain_name", "track"]

#: The word for a body's rigid motion along or about each axis (vehicle axes: x forward, y left, z up).
BODY_MOTIONS = {"x": "fore_aft", "y": "lateral", "z": "bounce", "rx": "roll", "ry": "pitch", "rz": "yaw"}
#: The word for the deformation a joint's hinge about each axis takes (floor segments in a row along x): twist
#: about the length, bending in the vertical plane, bending in the horizontal plane.
JOINT_MOTIONS = {"rx": "torsion", "ry": "bending", "rz": "lateral_bending"}


def plain_name(model: Model, element: str) -> str:
    """The name a mode gets from ``element`` without a hint: ``<body>.<motion>`` for a body coordinate
    ``<body>.<axis>``, ``<joint>.<motion>`` for a joint hinge ``joints.<joint>.<axis>`` (module docstring)."""
    head, _, axis = element.rpartition(".")
    if head.startswith("joints.") and head.removeprefix("joints.") in {j.key for j in model.joints}:
        joint = next(j for j in model.joints if j.key == head.removeprefix("joints."))
        words = BODY_MOTIONS if joint.parent not in model.bodies else JOINT_MOTIONS
        return f"{joint.key}.{words[axis]}"
    return f"{head}.{BODY_MOTIONS[axis]}"


@dataclass(frozen=True)
class Candidate:
    """A name a mode can be given and the energy it stands for (see the module's docstring).

    ``kinetic``: body coordinates; ``strain``: joint hinges (``joints.<j>.<axis>``) and connector groups;
    ``pattern``: one sign per connector instance of ``strain`` (empty: none); ``order``: the n-th mode of that kind;
    ``hint``: from the model file's ``[mode_names]`` (else a body coordinate or a joint hinge).
    """

    name: str
    kinetic: tuple[str, ...] = ()
    strain: tuple[str, ...] = ()
    pattern: tuple[float, ...] = ()
    order: int = 1
    hint: bool = False

    @property
    def kind(self) -> tuple:
        """What it measures, without its order: hints of one kind share this."""
        return self.kinetic, self.strain, self.pattern


def candidates(model: Model) -> tuple[Candidate, ...]:
    """Every name the modes of ``model`` can be given: the file's hints in file order, then each body coordinate
    (MJCF order) and joint hinge (file order) that no hint already stands for, named by :func:`plain_name` (by
    the element itself where that name is a hint's or another element's)."""
    hints = tuple(Candidate(h.name, tuple(h.kinetic), tuple(h.strain), tuple(h.pattern), h.order, True)
                  for h in model.mode_hints)
    covered = {h.kinetic[0] for h in hints if len(h.kinetic) == 1}
    covered |= {h.strain[0] for h in hints if len(h.strain) == 1 and not h.pattern}
    elements = [(c, "kinetic") for c in model.structure.coordinates]
    elements += [(f"joints.{j.key}.{a}", "strain") for j in model.joints for a in j.hinges]
    elements = [(e, kind) for e, kind in elements if e not in covered and e not in {h.name for h in hints}]
    readable = [plain_name(model, e) for e, _ in elements]
    taken = {h.name for h in hints}
    plain = []
    for (e, kind), name in zip(elements, readable):
        name = name if name not in taken and readable.count(name) == 1 else e
        taken.add(name)
        plain.append(Candidate(name, **{kind: (e,)}))
    return hints + tuple(plain)


def names(model: Model) -> tuple[str, ...]:
    """The names of :func:`candidates`: every id :func:`identify` can give a mode of ``model``."""
    return tuple(c.name for c in candidates(model))


def _scores(model: Model, sys: LinearSystem, shapes: np.ndarray, cands) -> np.ndarray:
    """(n_modes × n_candidates) share of energy each candidate stands for, per mode."""
    kinetic = np.einsum("im,ij,jm->m", shapes, sys.M, shapes)
    strain = np.maximum(np.einsum("im,ij,jm->m", shapes, sys.K, shapes), 1e-300)
    dofs = tuple(sys.dof_names)
    hinges = {f"joints.{j.key}.{a}": (j, a) for j in model.joints for a in j.hinges}
    groups = {c.key: c for c in model.connectors}
    S = np.zeros((shapes.shape[1], len(cands)))
    for col, c in enumerate(cands):
        if c.kinetic:
            part = 0.0
            for coord in c.kinetic:
                body, _, axis = coord.rpartition(".")
                jp, jr = sys.body_jacobians[body]
                b = model.bodies[body]
                if axis in TRANSLATIONS:
                    part = part + b.mass * (jp[TRANSLATIONS.index(axis)] @ shapes) ** 2
                else:
                    k = ROTATIONS.index(axis)
                    part = part + b.inertia[k, k] * (jr[k] @ shapes) ** 2
            S[:, col] = part / kinetic
            continue
        springs = [groups[t] for t in c.strain if t in groups]
        part = 0.0
        for t in c.strain:
            if t in hinges:
                j, a = hinges[t]
                name = f"{j.child}.{a}"
                if name in dofs:
                    part = part + j.hinges[a].stiffness * shapes[dofs.index(name)] ** 2
        if springs:
            rows = np.array([sys.connector_rows[f"{g.key}.{i}"] for g in springs for i in range(g.count)])
            k = np.array([g.stiffness for g in springs for _ in range(g.count)])
            defl = rows @ shapes  # per instance, in the order the name lists its groups and each group its points
            share = np.sum(k[:, None] * defl ** 2, axis=0)
            if c.pattern:
                p = np.asarray(c.pattern, float)
                unit = defl / np.maximum(np.linalg.norm(defl, axis=0), 1e-300)
                share = share / strain * (p / np.linalg.norm(p) @ unit) ** 2
                S[:, col] = share + part / strain
                continue
            part = part + share
        S[:, col] = part / strain
    return S


def _assign(S: np.ndarray) -> np.ndarray:
    """Column given to each row of the score matrix (rows ≤ columns), or row given to each column (more rows):
    as (rows, columns) index pairs of the assignment of greatest summed score."""
    from ..util.assignment import linear_sum_assignment

    if S.shape[0] <= S.shape[1]:
        rows, cols = linear_sum_assignment(-S)
        return np.column_stack([rows, cols])
    cols, rows = linear_sum_assignment(-S.T)
    return np.column_stack([rows, cols])


def identify(model: Model, sys: LinearSystem, md: Modes, previous: tuple[np.ndarray, tuple[str, ...]] | None = None,
             mac_weight: float = 0.1) -> tuple[str, ...]:
    """Name of each mode of ``md`` (same order as ``md.frequency_hz``).

    Parameters
    ----------
    model, sys, md
        The model, its linear system and its modes (:func:`suv_mj.dynamics.linear.modes`).
    previous : (shapes, ids), optional
        The previous step of a sweep: the modes get exactly these names back, assigned by energy share plus
        ``mac_weight`` times the mass-weighted MAC (:func:`suv_mj.util.mac.mac`) against the previous shapes.
    mac_weight : float
        Weight of the MAC against the energy shares (each in [0, 1]).
    """
    cands = candidates(model)
    n = md.shapes.shape[1]
    if previous is not None:
        shapes, ids_prev = previous
        known = {c.name: c for c in cands}
        cols = [known.get(i, Candidate(i)) for i in ids_prev]
        order = sorted(range(len(cols)), key=lambda k: cands.index(cols[k]) if cols[k] in cands else len(cands) + k)
        cols = [cols[k] for k in order]  # the candidates' order: the same matrix for the same names
        S = _scores(model, sys, md.shapes, cols)
        S += mac_weight * mac(shapes, md.shapes, weight=sys.M).T[:, order]
        ids = [""] * n
        for r, c in _assign(S):
            ids[r] = cols[c].name
        return tuple(ids)
    hints = [c for c in cands if c.hint]
    plain = [c for c in cands if not c.hint]
    ids = [""] * n
    if hints:
        for r, c in _assign(_scores(model, sys, md.shapes, hints)):
            ids[r] = hints[c].name
        # Of several hints of one kind, the lowest of their modes takes order 1, the next order 2, ...
        by_name = {h.name: h for h in hints}
        for kind in dict.fromkeys(h.kind for h in hints):
            members = [k for k in range(n) if ids[k] in by_name and by_name[ids[k]].kind == kind]
            if len(members) > 1:
                names_ = sorted((ids[k] for k in members), key=lambda i: by_name[i].order)
                for k, name in zip(sorted(members, key=lambda k: md.frequency_hz[k]), names_):
                    ids[k] = name
    rest = [k for k in range(n) if not ids[k]]
    if rest:
        for r, c in _assign(_scores(model, sys, md.shapes[:, rest], plain)):
            ids[rest[r]] = plain[c].name
    return tuple(ids)


def track(model: Model, sys: LinearSystem, previous_shapes: np.ndarray, previous_ids, md: Modes) -> tuple[str, ...]:
    """Names for ``md``, the next step of a sweep after (``previous_shapes``, ``previous_ids``)."""
    return identify(model, sys, md, previous=(previous_shapes, tuple(previous_ids)))
