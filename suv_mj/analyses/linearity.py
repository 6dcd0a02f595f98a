"""The linearity check of an idle run: the seat level at 0.5×, 1× and 2× the drive amplitude in MuJoCo's time domain.

A linear model's level rises by 20 log10(factor) dB with the drive (+6.02 dB at 2×, −6.02 dB at 0.5×); what a
model's progressive mounts, snubbers or any other amplitude-dependent part do shows as the departure from that
scaling (:attr:`LinearityCheck.departure_db`), at the amplitudes around the declared one. The 1× level is the idle
run's own (from rest); the other two start from their linear steady state
(:func:`suv_mj.dynamics.simulate.steady_state`) and run until two windows agree, as every idle run does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..util.numbers import fixed, signed

from .context import AnalysisContext, context_of
from ..model import Model

__all__ = ["FACTORS", "LinearityCheck", "linearity"]

#: The drive amplitudes of the check, as factors on the declared one.
FACTORS = (0.5, 1.0, 2.0)


@dataclass(frozen=True, eq=False)
class LinearityCheck:
    """The seat level (dB re the model's reference) at each ``factor`` × the drive amplitude (N·m, or N), each
    run's convergence, and the model's tolerance (dB) for reading a departure as real."""

    factors: tuple[float, ...]
    amplitude: float
    levels_db: tuple[float, ...]
    converged: tuple[bool, ...]
    tolerance_db: float

    @property
    def departure_db(self) -> np.ndarray:
        """Each level minus the linear scaling of the 1× level: L(a) − L(1) − 20 log10 a (0 for a linear model)."""
        one = self.levels_db[self.factors.index(1.0)]
        return np.array([lv - one - 20 * math.log10(a) for a, lv in zip(self.factors, self.levels_db)])

    @property
    def linear(self) -> bool:
        """Whether every departure is within ten times the convergence tolerance."""
        return bool(np.all(np.abs(self.departure_db) <= 10 * self.tolerance_db))

    def to_dict(self) -> dict:
        """The ``"linearity"`` key of ``suv-mj idle --json``."""
        return {"factors": list(self.factors), "drive_amplitude": self.amplitude,
                "seat_level_db": list(self.levels_db), "departure_db": self.departure_db.tolist(),
                "converged": list(self.converged), "linear": self.linear}

    def table(self) -> str:
        """The line ``suv-mj idle`` prints."""
        levels = ", ".join(fixed(lv) for lv in self.levels_db)
        factors = ", ".join(f"{a:g}x" for a in self.factors)
        departures = ", ".join(signed(d, 3) for a, d in zip(self.factors, self.departure_db) if a != 1.0)
        verdict = "linear" if self.linear else "NOT linear: the mounts' characteristics depend on amplitude"
        return (f"  linearity: seat level at {factors} drive {levels} dB; departure from linear scaling "
                f"{departures} dB ({verdict})")

    def plot(self, ax=None):
        """Level against drive factor, beside the linear scaling of the 1× level."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(5, 3.5), layout="constrained")
        a = np.geomspace(min(self.factors), max(self.factors), 50)
        one = self.levels_db[self.factors.index(1.0)]
        ax.semilogx(a, one + 20 * np.log10(a), color="0.5", lw=1, label="linear scaling")
        ax.semilogx(self.factors, self.levels_db, "o", label="MuJoCo")
        ax.set_xlabel("drive amplitude (× declared)")
        ax.set_ylabel("seat level (dB)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        return fig

    def save(self, folder) -> Path:
        """Write ``linearity.json``, ``linearity.txt`` and ``linearity.png`` into ``folder``. Returns the folder."""
        from ..util.results import save_result

        return save_result(self, folder, "linearity")


def linearity(model: Model, *, context: AnalysisContext | None = None, run=None,
              factors: Sequence[float] = FACTORS) -> LinearityCheck:
    """The seat level at each factor × the drive amplitude (module docstring).

    Parameters
    ----------
    model : Model
        The model (its compiled realisations run as declared).
    context : AnalysisContext, optional
        ``model``'s analyses, if already built (the compiled model and its linear systems).
    run : HarmonicRun, optional
        The idle run at the declared amplitude, if already made (its level is the 1× level).
    factors : sequence of float
        The drive factors; 1 must be one of them.
    """
    from ..dynamics import simulate
    from ..model.excitation import gas_torque_amplitude

    factors = tuple(float(a) for a in factors)
    if 1.0 not in factors or any(not a > 0 for a in factors):
        raise ValueError(f"factors: {factors} must be positive and include 1")
    ctx = context_of(model, context)
    amp = gas_torque_amplitude(model.excitation)
    levels, converged = [], []
    for a in factors:
        if a == 1.0 and run is not None:
            r = run
        elif a == 1.0:
            r = simulate.idle(model, context=ctx)
        else:
            start = simulate.steady_state(model, a * amp, context=ctx)
            r = simulate.harmonic_run(model, ctx.mj_model, a * amp, initial=start, min_windows=2)
        levels.append(float(r.level_db))
        converged.append(bool(r.converged))
    return LinearityCheck(factors, amp, tuple(levels), tuple(converged), model.solver.tolerance_db)
