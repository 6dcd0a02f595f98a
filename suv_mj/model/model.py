"""The validated model in SI units — its geometry and its parameters — and the one way to make a variant of it.

A :class:`Model` is built from resolved values (:func:`build`: the loader's last step), with its geometry
(:class:`~suv_mj.model.geometry.Geometry`) checked once and its parts (:mod:`~suv_mj.model.parts`) made from the
values. :meth:`Model.with_params` makes a variant from a :class:`~suv_mj.model.params.ParamSet`: a variant that
changes no geometry shares its model's geometry object and rebuilds only the parts whose values changed, so that
its values, parts, provenance and digest always agree at the cost of a few dictionary copies and the value checks.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any, Collection, Iterable, Mapping

from . import schema1
from .characteristic_parts import characteristic_of, static_of
from .checks import (check_inertia, check_part_frequencies, check_study, check_zero_stiffness, excitation_of,
                     inertia_tensor, solver_of)
from .geometry import Geometry, bodies_of
from .params import Override, ParamSet, ParamTable
from .parts import (Body, Connector, DesignVariable, Excitation, Hinge, Joint, KeyMapping, ModeHint, NamedDesign,
                    Seat, Solver, StaticLoad, Study)
from .structure import Structure
from .units import frozen

__all__ = ["Model", "build"]


@dataclass(frozen=True, eq=False)
class Model:
    """The validated model in SI units. Build with :func:`suv_mj.model.load`; derive variants with
    :meth:`with_params`.

    ``geometry`` holds the structure (:attr:`structure`: the bodies' coordinates in MJCF order, the kinematic tree
    of ``joints``, the drive coordinate), the places and the lines of action; ``values`` every resolved leaf (SI)
    by key, ``provenance`` its source; ``study`` the file's design variables, added-mass blocks, named designs and
    mode-name hints; ``static`` the ``[static]`` loads (gravity, the mean drive torque), None without that table.
    """

    bodies: Mapping[str, Body]
    connectors: tuple[Connector, ...]
    joints: tuple[Joint, ...]
    excitation: Excitation
    seat: Seat
    solver: Solver
    values: Mapping[str, Any] = field(repr=False)
    provenance: Mapping[str, str] = field(repr=False)
    decisions: Mapping[str, str] = field(repr=False)
    source: str = ""
    geometry: Geometry | None = field(default=None, repr=False)
    study: Study = field(default_factory=Study, repr=False)
    static: StaticLoad | None = field(default=None, repr=False)

    @property
    def characterised(self) -> tuple[Connector, ...]:
        """The connector groups that declare a characteristic (a table, a hydromount or a force curve)."""
        return tuple(c for c in self.connectors if c.characteristic is not None)

    @property
    def structure(self) -> Structure:
        """The bodies' coordinates in MJCF order, the kinematic tree of the joints and the drive coordinate."""
        return self.geometry.structure

    @property
    def design(self) -> tuple[DesignVariable, ...]:
        """The design variables the file declares (``[design.variables]``), in file order."""
        return self.study.design

    @property
    def added_mass(self) -> Mapping[str, tuple[float, ...]]:
        """The added-mass blocks (kg) per body (``[design.added_mass]``)."""
        return self.study.added_mass

    @property
    def designs(self) -> Mapping[str, NamedDesign]:
        """The named designs the file declares (``[designs.<name>]``), in file order: name → :class:`NamedDesign`."""
        return self.study.designs

    @property
    def mode_hints(self) -> tuple[ModeHint, ...]:
        """The file's mode-name hints (``[mode_names]``), in file order."""
        return self.study.mode_hints

    @property
    def name(self) -> str:
        """``meta.name`` of the file."""
        return self.study.name

    def joint(self, key: str) -> Joint:
        for j in self.joints:
            if j.key == key:
                return j
        raise KeyError(key)

    def connector(self, key: str) -> Connector:
        for c in self.connectors:
            if c.key == key:
                return c
        raise KeyError(key)

    @staticmethod
    def canonical_key(key: str) -> str:
        """Schema 2's spelling of a model key (schema 1's joint keys are aliases, :mod:`~suv_mj.model.schema1`)."""
        return schema1.canonical_key(key)

    @cached_property
    def params(self) -> ParamTable:
        """Every parameter of the model by resolved key (:class:`~suv_mj.model.params.Param` handles)."""
        return ParamTable(self.values, self.provenance, self.source)

    @cached_property
    def digest(self) -> str:
        """SHA-256 of the resolved SI values: two models with the same digest are the same model."""
        canon = json.dumps({k: _jsonable(self.values[k]) for k in sorted(self.values)}, sort_keys=True,
                           separators=(",", ":"))
        return hashlib.sha256(canon.encode()).hexdigest()

    def to_dict(self) -> dict[str, Any]:
        """Resolved values (SI) keyed by dotted path, JSON-ready."""
        return {k: _jsonable(v) for k, v in self.values.items()}

    def with_params(self, params: ParamSet | Mapping[str, Any] | None = None) -> "Model":
        """The variant of this model with ``params`` (a :class:`~suv_mj.model.params.ParamSet`, or SI values by
        key, read as :meth:`ParamSet.of <suv_mj.model.params.ParamSet.of>`): the one way to make a variant.

        Its values are this model's with the set's; the provenance of each value the set gives is the set's. A set
        that changes no geometry shares this model's geometry object; one that does gets a geometry of its own,
        checked as a loaded file's is.

        Raises
        ------
        ModelError
            A value the model's checks refuse, naming the key.
        """
        if params is None or not len(params):
            return self
        p = params if isinstance(params, ParamSet) else ParamSet.of(self, params)
        values = {**self.values, **p.data}
        provenance = {**self.provenance, **p.sources}
        roles = {self.params[k].role for k in p}
        if "geometry" in roles:
            return build(values, provenance, dict(self.decisions), self.source, self.study)
        return build(values, provenance, dict(self.decisions), self.source, self.study, base=self, changed=set(p))

    def with_overrides(self, overrides: Iterable[Override]) -> "Model":
        """The variant of ``--set``/``--scale`` overrides applied in order (:meth:`ParamSet.from_overrides
        <suv_mj.model.params.ParamSet.from_overrides>`, then :meth:`with_params`)."""
        overrides = list(overrides)
        return self.with_params(ParamSet.from_overrides(self, overrides)) if overrides else self


def _jsonable(v: Any) -> Any:
    return v.tolist() if hasattr(v, "tolist") else v


def build(values: Mapping[str, Any], prov: Mapping[str, str], decisions: Mapping[str, str], where: str, study: Study,
          *, base: Model | None = None, changed: Collection[str] = ()) -> Model:
    """The :class:`Model` of resolved ``values`` and their provenance, every check run (``where`` names the file).

    ``base`` (a model with the same geometry) and ``changed`` (the keys in which ``values`` differ from it): the
    geometry is ``base``'s and only the parts whose values changed are made again, the value checks run as for a
    loaded file.

    Raises
    ------
    ModelError
        One line naming the file and the key.
    """
    if base is None:
        for name in bodies_of(values):  # the inertias first, in file order
            check_inertia(name, inertia_tensor(values[f"{name}.inertia"]), where)
        geometry = Geometry.from_values(values, where)
    else:
        geometry = base.geometry
    bodies = _bodies(values, geometry, where, base, changed)
    connectors = _connectors(values, geometry, base, changed, where)
    joints = _joints(values, geometry, base, changed)
    check_zero_stiffness(geometry.structure, bodies, connectors, joints, where)
    check_part_frequencies(bodies, connectors, joints, geometry.arms, where, study.allowed)
    keep = base is not None and not any(k.startswith(("excitation.", "solver.", "transients.")) for k in changed)
    ex = base.excitation if keep else excitation_of(values, geometry.structure, where)
    if base is None:
        geometry.check_seat(where)
        geometry.check_measurement_points(where)
    seat = base.seat if base is not None and "seat.level_reference" not in changed else \
        Seat(geometry.seat_body, geometry.seat_point, float(values["seat.level_reference"]))
    solver = base.solver if keep else solver_of(values, ex, where)
    if base is None:
        check_study(study, bodies, connectors, joints, geometry.structure, where)
    static = base.static if base is not None and not any(k.startswith("static.") for k in changed) else \
        static_of(values)
    return Model(MappingProxyType(bodies), connectors, joints, ex, seat, solver, KeyMapping(MappingProxyType(dict(values))),
                 KeyMapping(MappingProxyType(dict(prov))), MappingProxyType(dict(decisions)), where, geometry, study,
                 static)


def _bodies(values, geometry: Geometry, where: str, base: Model | None, changed) -> dict[str, Body]:
    out = {}
    for name, place in geometry.bodies.items():
        if base is not None and f"{name}.mass" not in changed and f"{name}.inertia" not in changed:
            out[name] = base.bodies[name]
            continue
        tensor = inertia_tensor(values[f"{name}.inertia"])
        if base is not None:
            check_inertia(name, tensor, where)
        out[name] = Body(name, float(values[f"{name}.mass"]), frozen(tensor), place.com, place.size,
                         place.measurement_points, place.dofs)
    return out


def _connectors(values, geometry: Geometry, base: Model | None, changed, where: str) -> tuple[Connector, ...]:
    out = []
    for i, c in enumerate(geometry.connectors):
        if base is not None and not any(k.startswith(c.key + ".") and k.count(".") > c.key.count(".")
                                        for k in changed):
            out.append(base.connectors[i])
            continue
        out.append(Connector(c.key, c.kind, c.body_a, c.body_b, float(values[f"{c.key}.stiffness"]),
                             float(values[f"{c.key}.damping"]), c.points, c.directions,
                             characteristic_of(values, c.key, c.kind, where)))
    return tuple(out)


def _joints(values, geometry: Geometry, base: Model | None, changed) -> tuple[Joint, ...]:
    out = []
    for i, j in enumerate(geometry.joints):
        p = f"joints.{j.key}"
        if base is not None and not any(k.startswith(p + ".") for k in changed):
            out.append(base.joints[i])
            continue
        hinges = {a: Hinge(float(values[f"{p}.{a}.stiffness"]), float(values[f"{p}.{a}.damping"])) for a in j.hinges}
        out.append(Joint(j.key, j.parent, j.child, j.point, MappingProxyType(hinges)))
    return tuple(out)
