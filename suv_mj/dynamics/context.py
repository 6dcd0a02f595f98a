"""The dynamics of one model, each built once when first asked for: its compiled MuJoCo model, its linear system,
its modes and its fast what-if path; and the one rule that decides how a variant of it is built.

:class:`ModelContext` is the part of the analysis context (:class:`suv_mj.analyses.context.AnalysisContext`,
which adds the mode names) that the dynamics layer reads. The time-domain runs of :mod:`suv_mj.dynamics.simulate`
take it as ``context=`` and build one from the model when none is given; callers above pass the analysis context.

:meth:`ModelContext.plan` is the variant rule, written once: a variant that changes no geometry (only masses,
inertias, stiffnesses, dampings, the drive, the solver's settings or the dB reference) takes its linear system
from the parametric path (an inertia that no longer scales with its mass added as Jωᵀ ΔI Jω) and its compiled model
is a patched copy (:func:`suv_mj.dynamics.mjcf.patch_model`); any other is compiled and linearised afresh.
:meth:`ModelContext.variant` builds the variant's context by that rule; what-if batches read the same plan.

A model with connector characteristics (issue 35) is built afresh, not on the fast path, for a variant that changes
anything of a characterised group (its stiffness or damping, which its characteristic follows, or the
characteristic itself), its ``[static]`` loads, or the time step a realised network was made for; and, where a
force curve carries a static load, any mass or stiffness (they move its operating point, and with it its tangent
stiffness). Its frequency-domain system is the one :func:`suv_mj.dynamics.linear.linearize` makes without a compiled
model (every connector one linear tendon, the groups' K*(ω) attached), :attr:`ModelContext.time_domain_system` the
linearisation of the compiled model itself, realisations' nodes included: what the time step is checked on and what
a run starts from.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Mapping, Sequence

import numpy as np

from ..model import Model, Override, ParamSet

__all__ = ["ModelContext", "VariantPlan"]

#: A change of one of these keys moves the compiled model's sites: not patchable, the variant is compiled anew.
_SITE_KEYS = ("solver.connector_length",)


@dataclass(frozen=True, eq=False)
class VariantPlan:
    """How a variant of a context's model is built (:meth:`ModelContext.plan`).

    ``model``: the variant; ``changes``: {key: (present value, variant value)} of every key that differs;
    ``fast``: its linear system comes from the parametric path (no geometry changed), else it is rebuilt;
    ``values``: the parametric path's SI values (masses, stiffnesses, dampings) that differ; ``inertia``: the bodies
    whose inertia no longer scales with their mass; ``shares_drive``: the drive, the solver's settings and the dB
    reference are the present ones (the variant can join the present design's batches).
    """

    model: Model
    changes: Mapping[str, tuple]
    fast: bool
    values: Mapping[str, float]
    inertia: tuple[str, ...]
    shares_drive: bool

@dataclass(frozen=True, eq=False)
class ModelContext:
    """The dynamics of one model, each built once, when first asked for.

    Parameters
    ----------
    model : Model
        The model every analysis describes.
    system_given : LinearSystem, optional
        Its linear system when already known (a variant's, from the parametric path); linearised otherwise.
    compiled_given : mujoco.MjModel, optional
        Its compiled MuJoCo model when already known (a patched copy for a variant); compiled otherwise.
    parametric_given : ParametricSystem, optional
        Its parametric path when already built; built from ``system`` otherwise.
    """

    model: Model
    system_given: object = None
    compiled_given: object = None
    parametric_given: object = None

    @cached_property
    def mj_model(self):
        """The compiled ``mujoco.MjModel`` (:func:`suv_mj.dynamics.mjcf.compile_model`); the steps only read it."""
        if self.compiled_given is not None:
            return self.compiled_given
        from . import mjcf

        return mjcf.compile_model(self.model)

    @cached_property
    def system(self):
        """The :class:`~suv_mj.dynamics.linear.LinearSystem` (:func:`suv_mj.dynamics.linear.linearize` of a copy of ``mj_model``)."""
        if self.system_given is not None:
            return self.system_given
        from . import linear

        if self.model.characterised:  # every connector one linear tendon, the K*(ω) attached (not the nodes)
            return linear.linearize(self.model)
        return linear.linearize(self.model, mj_model=self.mj_model)

    @cached_property
    def time_domain_system(self):
        """The linearisation of :attr:`mj_model` itself, in its own coordinates (the realised networks' internal
        nodes among the model's): what the time step is checked on and what a run's steady state starts from;
        :attr:`system` for a model without frequency-dependent connectors."""
        if not any(c.characteristic.frequency_dependent for c in self.model.characterised):
            return self.system
        from . import linear

        return linear.linearize(self.model, mj_model=self.mj_model)

    @cached_property
    def modes(self):
        """:func:`suv_mj.dynamics.linear.modes` of ``system``."""
        from . import linear

        return linear.modes(self.system)

    @cached_property
    def parametric(self):
        """The :class:`~suv_mj.dynamics.parametric.ParametricSystem` on ``system``'s Jacobians."""
        if self.parametric_given is not None:
            return self.parametric_given
        from .parametric import ParametricSystem

        return ParametricSystem.build(self.model, self.system)

    def plan(self, variant: "VariantPlan | ParamSet | Mapping[str, Any] | Sequence[Override] | Model") -> VariantPlan:
        """The variant rule: how the variant (a :class:`~suv_mj.model.ParamSet`, SI values by key, ``--set``/
        ``--scale`` overrides, or the variant :class:`~suv_mj.model.Model` itself) is built from this context."""
        base = self.model
        if isinstance(variant, VariantPlan):
            return variant
        if isinstance(variant, Model):
            keys, model = tuple(base.values), variant
        else:
            p = variant if isinstance(variant, ParamSet) else (
                ParamSet.of(base, variant) if isinstance(variant, Mapping) else ParamSet.from_overrides(base, variant))
            keys, model = tuple(p), base.with_params(p)
        changes = {k: (base.values[k], model.values[k]) for k in keys
                   if not np.array_equal(np.asarray(base.values[k]), np.asarray(model.values[k]))}
        roles = {base.params[k].role for k in changes}
        fast = "geometry" not in roles and not any(k in changes for k in _SITE_KEYS) and \
            not _moves_characteristics(base, model, changes, roles)
        present = self.parametric.present if fast and "part" in roles else {}
        values = {k: float(new) for k, (_, new) in changes.items() if k in present}
        inertia = tuple(b for b in base.bodies if f"{b}.inertia" in changes and not self._inertia_scaled(model, b))
        return VariantPlan(model, changes, fast, values, inertia, not roles & {"drive", "solver", "seat"})

    def variant(self, variant: "VariantPlan | ParamSet | Mapping[str, Any] | Sequence[Override] | Model"):
        """The context (of this context's class) of the variant, built as :meth:`plan` decides: on the fast path
        its system is the parametric one and its compiled model a patched copy of :attr:`mj_model` (no compile, no
        linearisation); otherwise it is compiled and linearised afresh."""
        import copy

        from . import mjcf

        plan = self.plan(variant)
        if not plan.fast:
            return type(self)(plan.model)
        mjm = copy.copy(self.mj_model)
        try:
            mjcf.patch_model(mjm, plan.model)
        except ValueError:  # an inertia whose principal axes turned: the compiled frame no longer fits
            return type(self)(plan.model)
        return type(self)(plan.model, self.variant_system(plan), mjm)

    def variant_system(self, plan: VariantPlan):
        """The linear system of a fast ``plan`` (:meth:`plan`): the parametric path's matrices, with the inertia of a
        body that no longer scales with its mass added (Jωᵀ ΔI Jω)."""
        if not plan.values and not plan.inertia:
            return self.system
        ps = self.parametric
        M, K, C = ps.matrices(plan.values)
        return ps.base.with_matrices(M + self.inertia_delta(plan), K, C) if plan.inertia else \
            ps.base.with_matrices(M, K, C)

    def inertia_delta(self, plan: VariantPlan) -> np.ndarray:
        """Jωᵀ ΔI Jω (kg·m², n×n) over ``plan.inertia``: what the variant's inertias differ by from those the
        parametric path scales with the masses."""
        dM = np.zeros_like(self.system.M)
        for body in plan.inertia:
            ratio = plan.model.bodies[body].mass / self.model.bodies[body].mass
            dI = plan.model.bodies[body].inertia - ratio * self.model.bodies[body].inertia
            jr = self.system.body_jacobians[body][1]
            dM += jr.T @ dI @ jr
        return dM

    def _inertia_scaled(self, variant: Model, body: str) -> bool:
        ratio = variant.bodies[body].mass / self.model.bodies[body].mass
        return bool(np.allclose(variant.bodies[body].inertia, ratio * self.model.bodies[body].inertia,
                                rtol=1e-12, atol=0.0))


def _moves_characteristics(base: Model, variant: Model, changes: Mapping[str, tuple], roles: set) -> bool:
    """Whether a variant changes what a characterised connector group is realised as (module docstring): then it
    is compiled and linearised afresh."""
    if not base.characterised:
        return False
    if roles & {"characteristic", "static"}:
        return True
    groups = {c.key for c in base.characterised}
    if any(k.rpartition(".")[0] in groups for k in changes):
        return True
    from .realisation import timestep_of

    if any(c.characteristic.frequency_dependent for c in base.characterised) and \
            timestep_of(base) != timestep_of(variant):
        return True
    curves = any(not c.characteristic.frequency_dependent for c in base.characterised)
    loaded = base.static is not None and base.static.loaded
    return curves and loaded and any(k.endswith((".mass", ".stiffness")) for k in changes)
