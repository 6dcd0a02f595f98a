"""One analysis per command: the model compiled once, linearised once, its modes named once, shared by every step.

An :class:`AnalysisContext` is the one way to hand state computed earlier to an analysis: every analysis, the
time-domain runs, the recording and the studies take it as ``context=`` (and build one from the model when none
is given). It holds a :class:`~suv_mj.model.Model` and builds, the first time each is asked for, its compiled
``MjModel``, its :class:`~suv_mj.dynamics.linear.LinearSystem` (linearised from a copy of that compiled model, so
a command compiles the MJCF once), the modes and their ids, and the
:class:`~suv_mj.dynamics.parametric.ParametricSystem`; all but the ids come from
:class:`suv_mj.dynamics.context.ModelContext`, the part the dynamics layer reads.

A variant that changes only masses, stiffnesses or dampings (:meth:`AnalysisContext.variant`) reuses the
Jacobians through the parametric system and a patched copy of the compiled model; a variant that moves geometry
gets a context of its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from ..dynamics.context import ModelContext

__all__ = ["AnalysisContext", "context_of"]


@dataclass(frozen=True, eq=False)
class AnalysisContext(ModelContext):
    """The analyses of one model, each built once, when first asked for: :class:`ModelContext` (``model``, and the
    ``system_given`` and ``compiled_given`` already known, as there) and the names of its modes."""

    @cached_property
    def mode_ids(self) -> tuple[str, ...]:
        """Id of each mode of ``modes`` (:func:`suv_mj.analyses.modeid.identify`), in the same order."""
        from . import modeid

        return modeid.identify(self.model, self.system, self.modes)


def context_of(model, context: ModelContext | None = None) -> AnalysisContext:
    """``context`` when given (a :class:`~suv_mj.dynamics.context.ModelContext` gains the mode names), else a new
    :class:`AnalysisContext` of ``model``: what every analysis does with its ``context=`` argument."""
    if context is None:
        return AnalysisContext(model)
    if isinstance(context, AnalysisContext):
        return context
    built = vars(context)  # what it has built so far (cached properties), handed over without building more
    return AnalysisContext(context.model, built.get("system", context.system_given),
                           built.get("mj_model", context.compiled_given),
                           built.get("parametric", context.parametric_given))
