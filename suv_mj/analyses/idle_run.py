"""The ``suv-mj idle`` pipeline as a library call: :func:`idle` returns an :class:`IdleResult` that saves itself.

One :class:`~suv_mj.analyses.context.AnalysisContext` carries the compiled model and its linear system through every step:
the mode table, the time-step check and the frequency-domain level first (a degenerate model or an unstable step
is refused before anything runs), then the time-domain run from rest; :meth:`IdleResult.save` writes the run
folder (``model.xml``, ``seat.csv``, ``summary.json``, ``recording.rrd``) from the same context.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .context import AnalysisContext, context_of
from .idle_common import mode_rows, save_run_folder
from .reference import ReferenceColumn
from ..model import Model
from ..dynamics.simulate import HarmonicRun
from ..util.numbers import fixed, shortest, signed, significant

__all__ = ["IdleResult", "idle", "mode_rows"]

#: Columns of ``seat.csv``.
SEAT_CSV_HEADER = "time_s,gas_torque_Nm,seat_accel_x_m_s2,seat_accel_y_m_s2,seat_accel_z_m_s2,seat_disp_z_m"


@dataclass(frozen=True, eq=False)
class IdleResult:
    """An idle run with its frequency-domain cross-check and mode table (the ``suv-mj idle`` numbers).

    Attributes
    ----------
    model : Model
        The model that ran.
    run : HarmonicRun
        The time-domain run from rest (seat level in dB re the model's reference, 1 µm/s²).
    frequency_domain_db : float
        The linear path's seat level at the idle frequency (dB).
    modes : tuple of dict
        Mode rows (id, frequency_hz, damping_ratio, a column per reference), ascending.
    overrides : tuple of str
        The ``--set``/``--scale`` options that made ``model``, as given (for ``summary.json``).
    """

    model: Model
    run: HarmonicRun
    frequency_domain_db: float
    modes: tuple
    overrides: tuple[str, ...] = ()
    context: AnalysisContext | None = field(default=None, repr=False)
    references: tuple[ReferenceColumn, ...] = ()

    def summary(self) -> dict:
        """The ``suv-mj idle --json`` keys (README, Commands), without ``run_dir``."""
        run = self.run
        return {"seat_level_db": run.level_db, "seat_accel_amplitude": abs(run.amplitude),
                "frequency_hz": run.frequency_hz, "time_domain_db": run.level_db,
                "frequency_domain_db": self.frequency_domain_db, "converged": run.converged, "message": run.message}

    def to_dict(self) -> dict:
        """The run folder's ``summary.json``: the summary, the run's settings, modes, model and versions."""
        from ..model.excitation import gas_torque_amplitude
        from ..util.runs import package_versions

        m, run = self.model, self.run
        return {
            **self.summary(),
            "window_db": list(run.window_db),
            "simulated_time_s": run.duration,
            "timestep_s": run.dt,
            "integrator": m.solver.integrator,
            "gas_torque_amplitude_Nm": gas_torque_amplitude(m.excitation),
            "modes": list(self.modes),
            "model": {"path": m.source, "digest": m.digest, "values": m.to_dict(), "provenance": dict(m.provenance)},
            "overrides": list(self.overrides),
            "versions": package_versions(),
        }

    def seat_csv(self) -> str:
        """``seat.csv``: time, gas torque, seat acceleration (x, y, z) and vertical displacement at every step."""
        run = self.run
        from ..util.io import csv_lines

        # + 0.0 turns -0.0 into 0.0, so that the %g digits are significant(x, 9)'s
        table = np.column_stack([run.time, run.drive, run.seat_accel, run.seat_disp]) + 0.0
        return SEAT_CSV_HEADER + "\n" + csv_lines(table, 9) + "\n"

    def table(self) -> str:
        """The lines ``suv-mj idle`` prints (without the run folder)."""
        run, fd_db = self.run, self.frequency_domain_db
        low = sorted(self.modes, key=lambda r: r["frequency_hz"])[:6]
        from ..dynamics.spectrum import reference_text

        return "\n".join([
            f"seat level at {shortest(run.frequency_hz)} Hz: {fixed(run.level_db)} dB rms re "
            f"{reference_text(self.model.seat.level_reference)} (vertical, amplitude "
            f"{significant(abs(run.amplitude), 4)} m/s^2 peak)",
            f"  time domain {fixed(run.level_db, 3)} dB, frequency domain {fixed(fd_db, 3)} dB "
            f"(difference {signed(run.level_db - fd_db, 3)} dB); {run.message}",
            "  lowest modes: " + ", ".join(f"{r['id']} {fixed(r['frequency_hz'])} Hz" for r in low)])

    def plot(self, ax=None):
        """The run at a glance (``idle.png``: :func:`suv_mj.analyses.plots.idle_figure`); into ``ax``, its first panel:
        the seat acceleration against time with the FFT windows and their levels."""
        from .plots import idle_figure

        m = self.model
        return idle_figure(self.run, m.seat.level_reference, m.solver.tolerance_db, ax=ax)

    def save(self, folder, *, record: bool = True, extra: dict | None = None,
             recorder: Callable[["IdleResult", Path], None] | None = None) -> Path:
        """Write the run folder: ``model.xml``, ``seat.csv``, ``idle.png`` (unless not ``record``), ``summary.json``;
        atomically (:class:`suv_mj.util.results.Output`). Returns the folder.

        ``folder``: a new or empty folder (path), or a :class:`~suv_mj.util.runs.RunFolder`;
        ``extra``: keys added to ``summary.json`` (``--point`` levels, say); ``recorder``: called with the result
        and the folder being written, when ``record`` (the recording layer's
        :func:`~suv_mj.recording.record.save_idle_recording` writes ``recording.rrd``; this layer does not know it).
        """
        return save_run_folder(self, folder, "idle.png", record=record, extra=extra, recorder=recorder)


def idle(model: Model, *, context: AnalysisContext | None = None, overrides: Sequence[str] = (),
         progress: Callable[[str], None] | None = None, references: Sequence[ReferenceColumn] = ()) -> IdleResult:
    """The idle run of ``model`` with its cross-checks, as ``suv-mj idle`` computes it; no file is written.

    Parameters
    ----------
    model : Model
        The model to run (see :func:`suv_mj.model.load`).
    context : AnalysisContext, optional
        ``model``'s analyses if already built; built here otherwise (compiled and linearised once).
    overrides : sequence of str
        The command-line options that made ``model``, kept for ``summary.json``.
    progress : callable, optional
        Called with one line before the time-domain run starts.
    references : sequence of ReferenceColumn
        Published frequencies set beside the modes in ``summary.json`` and the recording (the command composes
        the paper's Table 3 for the paper's vehicle, :func:`suv_mj.paper.vehicle.mode_references`).

    Raises
    ------
    suv_mj.dynamics.linear.DegenerateModelError, suv_mj.dynamics.simulate.TimeStepError
        Before anything is simulated.
    """
    from ..dynamics import linear, simulate

    if model.excitation.has_orders:  # an engine or components (issue 34): every order, the seat in three axes
        from .idle_axes import idle_axes

        return idle_axes(model, context=context, overrides=overrides, progress=progress, references=references)
    ctx = context_of(model, context)
    # The linear path first: a degenerate model or an unstable time step is refused before anything runs.
    rows = mode_rows(model, context=ctx, with_lagrange=False, references=references)
    simulate.check_time_step(model, context=ctx)
    fd_db, _ = linear.seat_level(model, context=ctx)
    if progress is not None:
        progress(f"model {model.source} (digest {model.digest[:12]}); simulating the idle run from rest ...")
    run = simulate.idle(model, context=ctx)
    return IdleResult(model, run, float(fd_db), tuple(rows), tuple(overrides), ctx, tuple(references))
