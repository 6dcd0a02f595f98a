"""The dynamics of one model, each built once when first asked for: its compiled MuJoCo model, its linear system,
its modes and its fast what-if path.

:class:`ModelContext` is the part of the analysis context (:class:`suv_mj.analyses.context.AnalysisContext`,
which adds the mode names) that the dynamics layer reads. The time-domain runs of :mod:`suv_mj.dynamics.simulate`
take it as ``context=`` and build one from the model when none is given; callers above pass the analysis context.

A variant that changes only masses, stiffnesses or dampings (:meth:`ModelContext.variant`) reuses the Jacobians
through the parametric system and a patched copy of the compiled model; a variant that moves geometry gets a
context of its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from ..model import Model, Override

__all__ = ["ModelContext"]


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
    """

    model: Model
    system_given: object = None
    compiled_given: object = None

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

        return linear.linearize(self.model, mj_model=self.mj_model)

    @cached_property
    def modes(self):
        """:func:`suv_mj.dynamics.linear.modes` of ``system``."""
        from . import linear

        return linear.modes(self.system)

    @cached_property
    def parametric(self):
        """The :class:`~suv_mj.dynamics.parametric.ParametricSystem` on ``system``'s Jacobians."""
        from .parametric import ParametricSystem

        return ParametricSystem.build(self.model, self.system)

    def variant(self, overrides: Sequence[Override]):
        """The context (of this context's class) of ``model`` with ``overrides`` applied.

        When they change only masses (with their inertias scaled alike), stiffnesses or dampings, the variant's
        system comes from :attr:`parametric` (no linearisation) and its compiled model is a patched copy of
        :attr:`mj_model` (no compile); otherwise the variant is compiled and linearised afresh.
        """
        import copy

        from . import mjcf

        variant = self.model.with_overrides(overrides)
        values = {}
        for key in self.model.values:
            if np.array_equal(np.asarray(self.model.values[key]), np.asarray(variant.values[key])):
                continue
            body = key[: -len(".inertia")] if key.endswith(".inertia") else None
            if body in self.model.bodies and self._inertia_scaled(variant, body):
                continue  # follows its mass, as the parametric path scales it
            if key not in self.parametric.present:
                return type(self)(variant)
            values[key] = float(variant.values[key])
        mjm = copy.copy(self.mj_model)
        try:
            mjcf.patch_model(mjm, variant)
        except ValueError:  # an inertia whose principal axes turned: the compiled frame no longer fits
            return type(self)(variant)
        return type(self)(variant, self.parametric.system(values), mjm)

    def _inertia_scaled(self, variant: Model, body: str) -> bool:
        ratio = variant.bodies[body].mass / self.model.bodies[body].mass
        return bool(np.allclose(variant.bodies[body].inertia, ratio * self.model.bodies[body].inertia,
                                rtol=1e-12, atol=0.0))
