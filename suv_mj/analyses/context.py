"""One analysis per command: the model compiled once, linearised once, its modes named once, shared by every step.

An :class:`AnalysisContext` holds a :class:`~suv_mj.model.Model` and builds, the first time each is asked for,
its compiled ``MjModel``, its :class:`~suv_mj.dynamics.linear.LinearSystem` (linearised from a copy of that compiled
model, so a command compiles the MJCF once), the modes and their ids, and the
:class:`~suv_mj.dynamics.parametric.ParametricSystem`. The simulation, the time-step check, the recording, the ODS, the
seat level and the studies accept it (``context=``) instead of building their own.

A variant that changes only masses, stiffnesses or dampings (:meth:`AnalysisContext.variant`) reuses the
Jacobians through the parametric system and a patched copy of the compiled model; a variant that moves geometry
gets a context of its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from ..model import Model, Override

__all__ = ["AnalysisContext"]


@dataclass(frozen=True, eq=False)
class AnalysisContext:
    """The analyses of one model, each built once, when first asked for.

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
        from ..dynamics import mjcf

        return mjcf.compile_model(self.model)

    @cached_property
    def system(self):
        """The :class:`~suv_mj.dynamics.linear.LinearSystem` (:func:`suv_mj.dynamics.linear.linearize` of a copy of ``mj_model``)."""
        if self.system_given is not None:
            return self.system_given
        from ..dynamics import linear

        return linear.linearize(self.model, mj_model=self.mj_model)

    @cached_property
    def modes(self):
        """:func:`suv_mj.dynamics.linear.modes` of ``system``."""
        from ..dynamics import linear

        return linear.modes(self.system)

    @cached_property
    def mode_ids(self) -> tuple[str, ...]:
        """Id of each mode of ``modes`` (:func:`suv_mj.analyses.modeid.identify`), in the same order."""
        from . import modeid

        return modeid.identify(self.model, self.system, self.modes)

    @cached_property
    def parametric(self):
        """The :class:`~suv_mj.dynamics.parametric.ParametricSystem` on ``system``'s Jacobians."""
        from ..dynamics.parametric import ParametricSystem

        return ParametricSystem.build(self.model, self.system)

    def variant(self, overrides: Sequence[Override]) -> "AnalysisContext":
        """The context of ``model`` with ``overrides`` applied.

        When they change only masses (with their inertias scaled alike), stiffnesses or dampings, the variant's
        system comes from :attr:`parametric` (no linearisation) and its compiled model is a patched copy of
        :attr:`mj_model` (no compile); otherwise the variant is compiled and linearised afresh.
        """
        import copy

        from ..dynamics import mjcf

        variant = self.model.with_overrides(overrides)
        values = {}
        for key in self.model.values:
            if np.array_equal(np.asarray(self.model.values[key]), np.asarray(variant.values[key])):
                continue
            body = key[: -len(".inertia")] if key.endswith(".inertia") else None
            if body in self.model.bodies and self._inertia_scaled(variant, body):
                continue  # follows its mass, as the parametric path scales it
            if key not in self.parametric.present:
                return AnalysisContext(variant)
            values[key] = float(variant.values[key])
        mjm = copy.copy(self.mj_model)
        try:
            mjcf.patch_model(mjm, variant)
        except ValueError:  # an inertia whose principal axes turned: the compiled frame no longer fits
            return AnalysisContext(variant)
        return AnalysisContext(variant, self.parametric.system(values), mjm)

    def _inertia_scaled(self, variant: Model, body: str) -> bool:
        ratio = variant.bodies[body].mass / self.model.bodies[body].mass
        return bool(np.allclose(variant.bodies[body].inertia, ratio * self.model.bodies[body].inertia,
                                rtol=1e-12, atol=0.0))
