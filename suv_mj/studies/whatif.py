"""What-if runs: one variant (or a batch of named cases) against the baseline — seat level, Δ dB, mode shifts.

Each variant is built by the one variant rule (:meth:`suv_mj.dynamics.context.ModelContext.plan`): one that changes
no geometry is evaluated without any MJCF (the frequency-domain level and the modes from the parametric system's
matrices, the time-domain level from a patched copy of the baseline's compiled model); one that moves geometry (a
point, a direction, a mass centre) changes the Jacobians: it is linearised and compiled anew, and the result says
so. A batch of named cases (``whatif --cases``) is :mod:`suv_mj.studies.whatif_batch`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..dynamics import linear, order_run, simulate
from ..analyses import cabin, modeid
from ..analyses.context import AnalysisContext
from ..dynamics.spectrum import reference_text
from ..model import Model, ModelError, Override
from ..dynamics.parametric import ParametricSystem
from .cases import Case, read_cases
from ..util.numbers import fixed, signed

__all__ = ["Baseline", "Case", "WhatIf", "cabin_floor_levels", "evaluate", "read_cases", "run", "steady_level"]


@dataclass(frozen=True, eq=False)
class WhatIf:
    """Baseline vs variant at the idle frequency (the documented ``whatif`` JSON keys, plus mode shifts).

    Levels are dB re the model's reference (1 µm/s², ISO 1683). ``seat_level_db`` is the variant's
    time-domain level (as ``suv-mj idle`` reports), ``baseline_db`` the baseline's, ``delta_db`` their
    difference; ``frequency_domain_db`` / ``baseline_frequency_domain_db`` are the exact linear answers.
    ``modes``: (id, baseline Hz, variant Hz) for every mode, ids from :mod:`suv_mj.analyses.modeid`.
    ``changes``: {key: (baseline SI, variant SI)}; ``fast``: False if the geometry changed and the MJCF was rebuilt.
    """

    name: str
    label: str
    frequency_hz: float
    seat_level_db: float
    seat_accel_amplitude: float
    time_domain_db: float
    frequency_domain_db: float
    baseline_db: float
    baseline_frequency_domain_db: float
    delta_db: float
    frequency_domain_delta_db: float
    modes: tuple[tuple[str, float, float], ...]
    changes: Mapping[str, tuple] = field(repr=False)
    fast: bool = True
    converged: bool = True
    level_reference: float = 1e-6  # the variant's seat.level_reference (m/s²), for the printed label

    def to_dict(self) -> dict:
        td = bool(np.isfinite(self.time_domain_db))  # a batch without the time domain has none: null, never NaN
        return {
            "seat_level_db": self.seat_level_db,
            "seat_accel_amplitude": self.seat_accel_amplitude,
            "frequency_hz": self.frequency_hz,
            "time_domain_db": self.time_domain_db if td else None,
            "frequency_domain_db": self.frequency_domain_db,
            "baseline_db": self.baseline_db,
            "delta_db": self.delta_db,
            "baseline_frequency_domain_db": self.baseline_frequency_domain_db,
            "frequency_domain_delta_db": self.frequency_domain_delta_db,
            "name": self.name,
            "overrides": self.label,
            "fast_path": self.fast,
            "converged": self.converged if td else None,
            "changes": {k: {"baseline": _plain(a), "variant": _plain(b)} for k, (a, b) in self.changes.items()},
            "modes": [{"id": i, "baseline_hz": a, "variant_hz": b, "shift_hz": b - a} for i, a, b in self.modes],
        }

    def table(self, min_shift_hz: float = 0.01) -> str:
        lines = [
            f"what-if {self.name}: {self.label}",
            f"  seat level at {self.frequency_hz:g} Hz: {fixed(self.seat_level_db)} dB rms re "
            f"{reference_text(self.level_reference)} (present {fixed(self.baseline_db)} dB, change {signed(self.delta_db)} dB); "
            f"amplitude {self.seat_accel_amplitude:.4g} m/s^2 peak",
            f"  time domain {fixed(self.time_domain_db, 3)} dB, frequency domain {fixed(self.frequency_domain_db, 3)} dB"
            f" (change {signed(self.frequency_domain_delta_db, 3)} dB)"
            + ("" if self.fast else "; geometry changed: MJCF rebuilt and re-linearised"),
        ]
        moved = [(i, a, b) for i, a, b in self.modes if abs(b - a) >= min_shift_hz]
        if moved:
            lines.append("  mode shifts:")
            lines += [f"    {i:20s} {a:7.2f} -> {b:7.2f} Hz ({signed(b - a)})" for i, a, b in moved]
        else:
            lines.append(f"  no mode moved by {min_shift_hz} Hz or more")
        return "\n".join(lines)

    def plot(self, ax=None):
        """The mode shifts by mode id (Hz), the level change in the title."""
        from .figures import whatif_figure

        return whatif_figure(self, ax)

    def save(self, folder, extra: Mapping | None = None) -> Path:
        """Write ``whatif.json`` (:meth:`to_dict` and ``extra``) into ``folder`` (a path or a run folder,
        :class:`suv_mj.util.results.Output`) atomically. Returns the folder."""
        from ..util.io import atomic_write_json
        from ..util.results import Output

        out = Output(folder)
        with out as path:
            atomic_write_json(path / "whatif.json", {**self.to_dict(), **(extra or {})})
        return out.target


def _plain(v):
    return v.tolist() if isinstance(v, np.ndarray) else v


class Baseline:
    """What every case of a batch shares: the baseline's context (its compiled model, linear system and fast path,
    built once), its modes and its levels."""

    def __init__(self, model: Model, ps: ParametricSystem | None = None, context=None, *, from_rest: bool = True,
                 time_domain: bool = True):
        ctx = AnalysisContext(model, None if ps is None else ps.base, parametric_given=ps) if context is None \
            else context
        self.model = model
        self.context = ctx
        self.td_db = None  # without the time domain (a batch that did not ask for it): no MuJoCo run at all
        if time_domain and (from_rest or model.excitation.has_orders):  # an engine's orders: from steady state
            self.td_db = order_run.main_level(model, ctx).level_db
        elif time_domain:
            self.td_db = steady_level(model, ctx).level_db
        self.fd_db, _ = linear.seat_level(model, ctx.system)
        self.md = ctx.modes
        self.ids = ctx.mode_ids

    @property
    def ps(self) -> ParametricSystem:
        """The baseline's parametric path (built on first use)."""
        return self.context.parametric

    @property
    def mj(self):
        """The baseline's compiled model (compiled on first use): every fast case patches a copy of it."""
        return self.context.mj_model

    def plan(self, case: Case):
        """The case's :class:`~suv_mj.dynamics.context.VariantPlan` (the one variant rule), its errors naming it."""
        try:
            return self.context.plan(case.overrides)
        except ModelError as exc:
            raise ModelError(f"case {case.name!r}: {exc}") from None


def steady_level(model: Model, context) -> simulate.BatchLevel:
    """``model``'s time-domain level from its linear steady state (:func:`suv_mj.dynamics.simulate.batch_levels`),
    with ``context``'s compiled model and linear system.

    MuJoCo still integrates the dynamics: a start that is not MuJoCo's harmonic solution (a linearisation that
    disagrees with it) leaves a transient, the two windows then differ and the run is redone from rest.
    """
    simulate.check_time_step(model, context=context)
    return order_run.batch_main_levels(model, [context.mj_model], [context.system])[0]


def evaluate(base: Baseline, case: Case, td: simulate.BatchLevel | None = None, *, from_rest: bool = True) -> WhatIf:
    """One case against ``base``; ``td`` is its time-domain level when a batch has already run it; ``from_rest``:
    otherwise the case runs from rest (else from its linear steady state, :func:`steady_level`)."""
    plan = base.plan(case)
    variant = plan.model
    ctx = base.context.variant(plan)
    if td is None and (from_rest or variant.excitation.has_orders):
        td = order_run.main_level(variant, ctx)
    elif td is None:
        td = steady_level(variant, ctx)
    fd_db, _ = linear.seat_level(variant, ctx.system)
    md = ctx.modes
    ids = modeid.track(variant, ctx.system, base.md.shapes, base.ids, md)
    base_hz = {i: float(f) for i, f in zip(base.ids, base.md.frequency_hz)}
    var_hz = {i: float(f) for i, f in zip(ids, md.frequency_hz)}
    modes = tuple((i, base_hz[i], var_hz[i]) for i in sorted(base_hz, key=base_hz.get))
    return WhatIf(name=case.name, label=case.label, frequency_hz=variant.excitation.frequency,
                  seat_level_db=td.level_db, seat_accel_amplitude=abs(td.amplitude), time_domain_db=td.level_db,
                  frequency_domain_db=fd_db, baseline_db=base.td_db, baseline_frequency_domain_db=base.fd_db,
                  delta_db=td.level_db - base.td_db, frequency_domain_delta_db=fd_db - base.fd_db, modes=modes,
                  changes=dict(plan.changes), fast=plan.fast, converged=td.converged,
                  level_reference=variant.seat.level_reference)


def run(
    model: Model,
    overrides: Sequence[Override],
    *,
    name: str = "variant",
    ps: ParametricSystem | None = None,
    progress: bool = False,
    context=None,
    from_rest: bool = False,
) -> WhatIf:
    """Baseline ``model`` vs ``model`` with ``overrides`` (``--set``/``--scale``), in both domains.

    Parameters
    ----------
    model : Model
        The baseline.
    name : str
        The case's name in the results.
    overrides : sequence of Override
        Applied in order; see :func:`suv_mj.model.parse_override`.
    ps : ParametricSystem, optional
        The baseline's fast path, if already built.
    progress : bool
        Accepted for the studies' common call shape; one what-if takes well under a second, so no bar.
    context : AnalysisContext, optional
        The baseline's analyses (:class:`suv_mj.analyses.context.AnalysisContext`), if already built.
    from_rest : bool
        Run both time-domain levels from rest (3 s of idle each, as ``suv-mj idle``) instead of from their
        linear steady states (two short windows each; a start that MuJoCo's dynamics do not hold is redone
        from rest). The two agree within the convergence tolerance; ``suv-mj whatif`` starts from the steady
        state, so that one case costs little more than the process start.
    """
    return evaluate(Baseline(model, ps, context, from_rest=from_rest), Case(name, tuple(overrides)),
                    from_rest=from_rest)


def cabin_floor_levels(model: Model, q: np.ndarray) -> np.ndarray:
    """Cabin-floor levels (dB) of coordinate amplitudes ``q`` (n, coordinates) over the seat's body
    (:func:`suv_mj.analyses.cabin.cabin_floor_levels`)."""
    return cabin.cabin_floor_levels(model, q)


def cabin_floor_change(model: Model, overrides, base_db: float) -> dict:
    """The cabin floor of one variant (its geometry assembled anew), as a single ``whatif --json`` reports it."""
    return cabin.cabin_floor_change(model, overrides, base_db=base_db)


def cabin_floor_db(model: Model) -> float:
    """The present design's cabin-floor level (dB) over the seat's body."""
    return cabin.cabin_floor(model).level_db
