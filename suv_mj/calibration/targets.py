"""What a fit aims at, handed in by its caller: tables of target frequencies by mode id, and extra residuals.

The engine knows no published table: a :class:`FrequencyTable` says which natural frequencies one design should
have (the model itself, or the model with mass and stiffness ratios applied) and within what tolerance; an
:class:`ExtraTarget` adds residuals a caller computes (a level change, say) with their weight. A fit's residual
is evaluated on one numpy assembly of the model: a ratio variant's matrices are sums of the model's per-part
matrices (:class:`~suv_mj.dynamics.parametric.ParametricSystem`), not a second assembly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np

from ..analyses import modeid
from ..dynamics import linear
from ..model import Model, ParamSet

__all__ = ["Evaluation", "ExtraTarget", "FrequencyTable", "Targets", "frequencies", "modal_frequencies"]


def modal_frequencies(model: Model, sys: linear.LinearSystem) -> dict[str, float]:
    """Undamped natural frequencies (Hz) by mode id of ``model`` with the linear system ``sys`` (eq. 26's roots)."""
    L = np.linalg.cholesky(sys.M)
    Linv = np.linalg.inv(L)
    w2, psi = np.linalg.eigh(Linv @ sys.K @ Linv.T)
    f = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
    md = linear.Modes(f, Linv.T @ psi, np.zeros_like(f), f, np.zeros((len(f), len(f)), complex))
    return dict(zip(modeid.identify(model, sys, md), f.tolist()))


def frequencies(model: Model, *, mujoco: bool = False) -> dict[str, float]:
    """Natural frequencies (Hz) by mode id: from the fast numpy assembly, or MuJoCo's linearisation.

    The two agree to about 1e-10 (``tests/test_assembly.py``); the fit uses the fast one.
    """
    from ..dynamics.assembly import assemble

    return modal_frequencies(model, linear.linearize(model) if mujoco else assemble(model))


@dataclass(frozen=True)
class FrequencyTable:
    """Target natural frequencies (Hz) of one design, by mode id, and the tolerance the fit aims within.

    ``name`` keys the errors in JSON (``<name>_error``), ``label`` heads the report's column; ``excluded`` modes
    are reported, not fitted; ``ratios`` (``{model key: variant / present}`` over masses and stiffnesses) make
    the design a variant of the model (empty: the model itself).
    """

    name: str
    label: str
    hz: Mapping[str, float]
    tolerance: float
    excluded: tuple[str, ...] = ()
    ratios: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def fitted(self) -> np.ndarray:
        """Boolean mask over ``hz``: the modes the fit uses."""
        return np.array([k not in self.excluded for k in self.hz])


@dataclass(frozen=True)
class ExtraTarget:
    """Residuals beyond the frequency tables, from the caller's functions (e.g. a design claim).

    ``residuals(model, sys)`` is in units of its own tolerance, before ``weight``; ``summary(model, sys)`` is what a
    result records (JSON-ready floats) and ``describe(summary)`` the report's paragraph on it; ``settings`` lists
    what the residuals depend on beside the model (it keys the checkpoints).
    """

    name: str
    weight: float
    residuals: Callable[[Model, linear.LinearSystem], np.ndarray]
    summary: Callable[[Model, linear.LinearSystem], dict]
    describe: Callable[[dict], str]
    settings: tuple = ()


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The targets evaluated on one model: log(f/f_target) per table (in its key order), the extra residuals
    (before their weight; empty without an extra target), and the model's linear system."""

    log_errors: tuple[np.ndarray, ...]
    extra: np.ndarray
    system: linear.LinearSystem

    def errors(self) -> tuple[np.ndarray, ...]:
        """f/f_target − 1 per table."""
        return tuple(np.expm1(e) for e in self.log_errors)


@dataclass(frozen=True)
class Targets:
    """Everything a fit aims at: frequency tables, an optional extra target, and the predictions the uncertainty
    sampler reports (``predict(model, sys)`` → ``{key: value}``, ``labels`` → ``{key: (row label, unit)}``)."""

    tables: tuple[FrequencyTable, ...]
    extra: ExtraTarget | None = None
    predict: Callable[[Model, linear.LinearSystem], Mapping[str, float]] | None = None
    labels: Mapping[str, tuple[str, str]] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def modes(self) -> tuple[str, ...]:
        """Every mode id a table names, in the order of first appearance."""
        out: list[str] = []
        for t in self.tables:
            out += [k for k in t.hz if k not in out]
        return tuple(out)

    @property
    def weighted(self) -> bool:
        """Whether the extra target enters the fit (a weight above 0)."""
        return self.extra is not None and self.extra.weight > 0

    def with_weight(self, weight: float) -> "Targets":
        """The same targets with the extra target's weight replaced."""
        return replace(self, extra=replace(self.extra, weight=float(weight)))

    def all_fitted(self) -> "Targets":
        """The same targets with every excluded mode put back in."""
        return replace(self, tables=tuple(replace(t, excluded=()) for t in self.tables))

    def key(self) -> list:
        """What a fit's result depends on in the targets (JSON-ready): tables, tolerances, exclusions, weight."""
        out = [[t.name, dict(t.hz), t.tolerance, list(t.excluded), dict(t.ratios)] for t in self.tables]
        if self.weighted:
            out.append([self.extra.name, self.extra.weight, list(self.extra.settings)])
        return out

    def evaluate(self, model: Model, *, extra: bool = True) -> Evaluation:
        """The tables' log errors and (with ``extra``, when weighted) the extra residuals of ``model``, on one
        numpy assembly."""
        from ..dynamics.assembly import assemble
        from ..dynamics.parametric import ParametricSystem

        sys = assemble(model)
        ps = None
        present = None
        out = []
        for t in self.tables:
            if t.ratios:
                ps = ParametricSystem.build(model, sys) if ps is None else ps
                hz = modal_frequencies(model.with_params(ParamSet.scaled(model, t.ratios)), ps.system(ps.ratios_to_values(t.ratios)))
            else:
                present = modal_frequencies(model, sys) if present is None else present
                hz = present
            out.append(np.array([math.log(hz[k] / v) for k, v in t.hz.items()]))
        more = self.extra.residuals(model, sys) if extra and self.weighted else np.zeros(0)
        return Evaluation(tuple(out), np.asarray(more, dtype=float), sys)

    def residuals(self, model: Model) -> np.ndarray:
        """The fitted modes' log errors in units of their tolerance, then the weighted extra residuals."""
        ev = self.evaluate(model)
        rows = [e[t.fitted] / t.tolerance for e, t in zip(ev.log_errors, self.tables)]
        if self.weighted:
            rows.append(self.extra.weight * ev.extra)
        return np.concatenate(rows)
