"""The idle of a model that declares an engine or harmonic components (issue 34): every order at the seat in three
axes, in both domains, with the spectra, the overall r.m.s. and the ISO 2631-1 values; :func:`idle_axes` returns
an :class:`AxesIdleResult` that saves itself.

The frequency domain gives each order by superposition (:meth:`suv_mj.dynamics.orders.OrderDrive.response` at the
seat's three displacement rows, times (iω)²); MuJoCo's time domain (:func:`suv_mj.dynamics.order_run.run_orders`)
runs every order at once and each order's level is read from the bins of a window of whole 720° cycles, so that
the two can be set side by side per order and axis: the departure is MuJoCo's geometric nonlinearity (and, with a
cyclic irregularity, the speed's modulation, which only the time domain has). The linear spectrum is Hann-windowed
and power-averaged over the record (:func:`suv_mj.dynamics.spectrum.linear_spectrum`), its segments whole cycles;
the ISO 2631-1 weighted r.m.s. (Wd on x and y, Wk on z) and the vibration total value with the seat-surface
comfort factors are :func:`suv_mj.analyses.iso2631.seat_vibration`'s on the record (whole cycles: the periodic
realisation), and the frequency domain's estimate a_w² = Σ_k |W(f_k)·â_k|²/2 is given beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from . import iso2631
from .context import AnalysisContext, context_of
from .reference import ReferenceColumn
from ..dynamics import spectrum
from ..model import Model
from ..util.numbers import fixed, shortest, signed, significant

__all__ = ["AXES", "AxesIdleResult", "PointAxes", "SEGMENT_CYCLES", "idle_axes", "weighted_rms_estimate"]

AXES = ("x", "y", "z")
#: 720° cycles per Hann segment of the linear spectrum (0.58 s, 1.7 Hz bins at 830 rpm), when the record holds
#: at least twice as many; a shorter record is one segment.
SEGMENT_CYCLES = 4
#: The columns of ``seat.csv`` of a three-axis idle.
AXES_CSV_HEADER = ("time_s,drive_{unit},seat_accel_x_m_s2,seat_accel_y_m_s2,seat_accel_z_m_s2,crank_speed_rpm")


def _finite(x) -> float | None:
    """``x`` as a float, or None where an order has no response at all (its level −∞ dB: never NaN in JSON)."""
    return float(x) if np.isfinite(x) else None


def weighted_rms_estimate(frequency_hz, amplitudes) -> np.ndarray:
    """(3,) m/s²: the frequency domain's ISO 2631-1 weighted r.m.s. per axis of orders at ``frequency_hz`` (K,) with
    peak complex amplitudes ``amplitudes`` (K, 3): √(Σ_k |W(f_k)·â_k|² / 2), Wd on x and y, Wk on z."""
    f = np.asarray(frequency_hz, dtype=float)
    a = np.asarray(amplitudes)
    w = np.column_stack([np.abs(iso2631.WEIGHTINGS[name].response(f)) for name in iso2631.AXIS_WEIGHTINGS])
    return np.sqrt(np.sum(np.abs(w * a) ** 2, axis=0) / 2.0)


@dataclass(frozen=True, eq=False)
class PointAxes:
    """A ``--point`` in three axes: each order's complex acceleration (K, 3) in the frequency domain (``fd``) and
    in the time domain (``td``, from the run's displacements), and its main order along its own direction."""

    point: object
    fd: np.ndarray
    td: np.ndarray
    main: int
    reference: float
    frequency_hz: float

    def to_dict(self) -> dict:
        """The ``--point`` row of the seat's keys (``level_db`` along the point's direction at the main order,
        frequency domain; ``time_domain_db``) and ``axes``: each order's level per axis, both domains."""
        d = np.asarray(self.point.direction, dtype=float)
        fd, td = complex(self.fd[self.main] @ d), complex(self.td[self.main] @ d)
        return {**self.point.to_dict(), "frequency_hz": self.frequency_hz,
                "level_db": spectrum.level_db(fd, self.reference), "accel_amplitude_m_s2": abs(fd),
                "time_domain_db": spectrum.level_db(td, self.reference),
                "axes": {a: {"level_db": [_finite(x) for x in spectrum.level_db(self.td[:, j], self.reference)],
                             "frequency_domain_db": [_finite(x) for x in spectrum.level_db(self.fd[:, j],
                                                                                          self.reference)]}
                         for j, a in enumerate(AXES)}}


@dataclass(frozen=True, eq=False)
class AxesIdleResult:
    """The three-axis idle (module docstring): ``run`` (:class:`~suv_mj.dynamics.order_run.OrderRun`), ``fd`` and
    ``td`` (K, 3) complex m/s² per order and axis, ``spectrum`` (the record's Hann linear spectrum, three columns),
    ``vibration`` (:class:`~suv_mj.analyses.iso2631.SeatVibration` of the record), ``fd_weighted`` (3,) the
    frequency domain's weighted r.m.s., ``modes`` and ``points`` (:class:`PointAxes`)."""

    model: Model
    run: object
    fd: np.ndarray
    td: np.ndarray
    spectrum: spectrum.LinearSpectrum
    vibration: iso2631.SeatVibration
    fd_weighted: np.ndarray
    overall_rms: np.ndarray
    modes: tuple
    overrides: tuple[str, ...] = ()
    context: AnalysisContext | None = field(default=None, repr=False)
    references: tuple[ReferenceColumn, ...] = ()
    points: tuple[PointAxes, ...] = ()

    # ------------------------------------------------------------------ numbers
    @property
    def orders(self) -> np.ndarray:
        return self.run.orders

    @property
    def frequency_hz(self) -> np.ndarray:
        return self.run.frequency_hz

    @property
    def main(self) -> int:
        """Index of the main order (``excitation.order``)."""
        return int(np.flatnonzero(np.isclose(self.orders, self.model.excitation.order))[0])

    def levels_db(self, domain: str = "td") -> np.ndarray:
        """(K, 3) dB re the model's reference of each order and axis (``"td"`` or ``"fd"``)."""
        return spectrum.level_db(self.td if domain == "td" else self.fd, self.model.seat.level_reference)

    @property
    def departure_db(self) -> np.ndarray:
        """(K, 3) dB: the time domain's level less the frequency domain's superposition, per order and axis."""
        return spectrum.db_ratio(self.td, self.fd)

    @property
    def fd_total(self) -> float:
        """The frequency domain's vibration total value (m/s²) with the same factors."""
        return iso2631.vibration_total_value(self.fd_weighted, self.vibration.factor_values)

    def summary(self) -> dict:
        """The ``suv-mj idle --json`` keys of an engine model: the seat's keys at the main order (vertical) and, per
        axis, every order's level, the overall r.m.s. and the ISO 2631-1 values."""
        ref = self.model.seat.level_reference
        m, run = self.main, self.run
        td, fd, dep = self.levels_db("td"), self.levels_db("fd"), self.departure_db
        v = self.vibration
        ls = self.spectrum
        sp = self.model.excitation.speed
        axes = {}
        for j, a in enumerate(AXES):
            axes[a] = {"orders": [{"order": float(o), "frequency_hz": float(f), "level_db": _finite(td[k, j]),
                                   "frequency_domain_db": _finite(fd[k, j]), "departure_db": _finite(dep[k, j]),
                                   "amplitude_m_s2": float(abs(self.td[k, j]))}
                                  for k, (o, f) in enumerate(zip(self.orders, self.frequency_hz))],
                       "overall_rms_m_s2": float(self.overall_rms[j]),
                       "weighted_rms_m_s2": float(v.weighted_rms[j]), "weighting": iso2631.AXIS_WEIGHTINGS[j],
                       "frequency_domain_weighted_rms_m_s2": float(self.fd_weighted[j])}
        return {"seat_level_db": float(td[m, 2]), "seat_accel_amplitude": float(abs(self.td[m, 2])),
                "frequency_hz": float(self.frequency_hz[m]), "time_domain_db": float(td[m, 2]),
                "frequency_domain_db": float(fd[m, 2]), "converged": run.converged, "message": run.message,
                "main_order": float(self.orders[m]), "axes": axes,
                "vibration_total_value_m_s2": v.total, "frequency_domain_vibration_total_value_m_s2": self.fd_total,
                "factors": v.factors, "factor_values": list(v.factor_values),
                "spectrum": {"window": ls.window, "segment_s": ls.segment * ls.dt, "overlap": ls.overlap,
                             "averages": ls.averages, "resolution_hz": ls.resolution_hz,
                             "record_s": (len(run.time) - run.warmup) * run.dt},
                "speed": {"fluctuation": "cyclic" if sp is not None and sp.cyclic else "steady",
                          "min_rpm": float(np.min(run.speed)) * 30 / math.pi,
                          "max_rpm": float(np.max(run.speed)) * 30 / math.pi,
                          "irregularity": float(np.ptp(run.speed[run.record]) / np.mean(run.speed[run.record]))},
                "reference_m_s2": ref}

    def to_dict(self) -> dict:
        """The run folder's ``summary.json``: the summary, the run's settings, modes, model and versions."""
        from ..util.runs import package_versions

        m, run = self.model, self.run
        return {**self.summary(), "window_db": list(run.window_db), "simulated_time_s": run.duration,
                "timestep_s": run.dt, "steps_per_cycle": run.steps_per_cycle, "integrator": m.solver.integrator,
                "modes": list(self.modes),
                "model": {"path": m.source, "digest": m.digest, "values": m.to_dict(),
                          "provenance": dict(m.provenance)},
                "overrides": list(self.overrides), "versions": package_versions()}

    def seat_csv(self) -> str:
        """``seat.csv``: time, the drive on its coordinate, the seat's acceleration in x, y, z, the crank's speed."""
        from ..model.excitation import drive_unit
        from ..util.io import csv_lines

        run = self.run
        table = np.column_stack([run.time, run.drive, run.seat_accel, run.speed * 30 / math.pi]) + 0.0
        head = AXES_CSV_HEADER.format(unit=drive_unit(self.model.excitation, ascii=True).replace("*", ""))
        return head + "\n" + csv_lines(table, 9) + "\n"

    # ------------------------------------------------------------------ the contract
    def table(self) -> str:
        """The lines ``suv-mj idle`` prints of an engine model (without the run folder)."""
        from ..dynamics.spectrum import reference_text

        ref = reference_text(self.model.seat.level_reference)
        m, run, v = self.main, self.run, self.vibration
        td, fd, dep = self.levels_db("td"), self.levels_db("fd"), self.departure_db
        f = self.frequency_hz[m]
        lines = [
            f"seat level at {shortest(round(float(f), 2))} Hz (order {shortest(self.orders[m])}): {fixed(td[m, 2])} dB "
            f"rms re {ref} (vertical, amplitude {significant(abs(self.td[m, 2]), 4)} m/s^2 peak)",
            f"  time domain {fixed(td[m, 2], 3)} dB, frequency domain {fixed(fd[m, 2], 3)} dB (difference "
            f"{signed(td[m, 2] - fd[m, 2], 3)} dB); {run.message}",
            f"  seat in three axes, dB rms re {ref}: time domain (its departure from the frequency domain's "
            "superposition, dB)",
            f"  {'order':>5s} {'Hz':>6s}  " + "  ".join(f"{a:>16s}" for a in AXES)]
        for k, (o, hz) in enumerate(zip(self.orders, self.frequency_hz)):
            cells = "  ".join(f"{fixed(td[k, j], 1):>7s} ({signed(dep[k, j], 2):>6s})" for j in range(3))
            lines.append(f"  {shortest(o):>5s} {fixed(hz, 1):>6s}  {cells}")
        lines += [
            "  overall rms (m/s^2):          " + "  ".join(f"{a} {significant(self.overall_rms[j], 3)}"
                                                         for j, a in enumerate(AXES)),
            "  ISO 2631-1 weighted rms (m/s^2): " + "  ".join(
                f"{a} {significant(v.weighted_rms[j], 3)} ({iso2631.AXIS_WEIGHTINGS[j]})" for j, a in enumerate(AXES))
            + f"; frequency domain " + "/".join(significant(x, 3) for x in self.fd_weighted),
            f"  vibration total value a_v = {significant(v.total, 3)} m/s^2 (sqrt of the sum of k^2 a_w^2, {v.factors}"
            f" factors on the seat surface, ISO 2631-1 clause 8.2.2: kx = {shortest(v.factor_values[0])}, ky = "
            f"{shortest(v.factor_values[1])}, kz = {shortest(v.factor_values[2])}); frequency domain "
            f"{significant(self.fd_total, 3)} m/s^2",
            f"  spectrum: linear, {self.spectrum.window} window, segments of {fixed(self.spectrum.segment * run.dt, 3)} s "
            f"(whole cycles), {self.spectrum.overlap:.0%} overlap, {self.spectrum.averages} averages; order levels "
            f"from the bins of the last window ({run.window_cycles} cycles)"]
        low = sorted(self.modes, key=lambda r: r["frequency_hz"])[:6]
        lines.append("  lowest modes: " + ", ".join(f"{r['id']} {fixed(r['frequency_hz'])} Hz" for r in low))
        return "\n".join(lines)

    def plot(self, ax=None):
        """The seat spectra in three axes, dB against Hz, the orders marked (the paper's Fig. 4 manner): the
        record's Hann linear spectrum, each order's time-domain level (dots) and frequency-domain level (rings).
        With ``ax`` (an axes) only the vertical axis is drawn into it."""
        from ..dynamics.spectrum import reference_text
        from ..util.figures import pyplot

        ref = self.model.seat.level_reference
        ls = self.spectrum
        if ax is None:
            fig, axes = pyplot().subplots(3, 1, figsize=(8, 7.5), sharex=True, layout="constrained")
        else:
            fig, axes = ax.figure, [None, None, ax]
        top_hz = 1.08 * float(self.frequency_hz[-1])
        band = ls.frequency_hz <= top_hz
        td, fd = self.levels_db("td"), self.levels_db("fd")
        peak = float(np.max(td))
        for j, a in enumerate(AXES):
            axis = axes[j]
            if axis is None:
                continue
            level = spectrum.level_db(np.maximum(ls.amplitude[band, j], 1e-300), ref)
            axis.plot(ls.frequency_hz[band], level, color="C0", lw=1.0, label="linear spectrum (time domain, Hann)")
            for k, hz in enumerate(self.frequency_hz):
                axis.axvline(hz, color="0.85", lw=0.8, zorder=0)
            axis.plot(self.frequency_hz, td[:, j], "o", color="C3", ms=4, label="order level, time domain")
            axis.plot(self.frequency_hz, fd[:, j], "o", mfc="none", color="k", ms=7, mew=0.8,
                      label="order level, frequency domain (superposition)")
            axis.set_ylim(peak - 90, peak + 12)
            axis.set_ylabel(f"{a}: dB re {reference_text(ref)}")
            for k, (o, hz) in enumerate(zip(self.orders, self.frequency_hz)):
                if float(o).is_integer() or len(self.orders) <= 12:
                    axis.annotate(shortest(o), xy=(hz, 1), xycoords=("data", "axes fraction"), xytext=(0, -2),
                                  textcoords="offset points", ha="center", va="top", fontsize=7, color="0.4")
            axis.set_title(f"seat {a} ({iso2631.AXIS_WEIGHTINGS[j]}): weighted rms "
                           f"{significant(self.vibration.weighted_rms[j], 3)} m/s², overall rms "
                           f"{significant(self.overall_rms[j], 3)} m/s²", fontsize=9, loc="left")
        last = axes[2]
        last.set_xlim(0, top_hz)
        last.set_xlabel("frequency (Hz); engine orders marked")
        last.legend(loc="lower left", fontsize=7, ncols=3)
        if ax is None:
            fig.suptitle(f"Seat acceleration spectra in three axes at {shortest(round(self.model.excitation.rpm))} rpm "
                         f"(order {shortest(self.orders[self.main])} at {fixed(self.frequency_hz[self.main], 1)} Hz); "
                         f"a_v {significant(self.vibration.total, 3)} m/s²", fontsize=10)
        return fig

    def save(self, folder, *, record: bool = True, extra: dict | None = None,
             recorder: Callable[["AxesIdleResult", Path], None] | None = None) -> Path:
        """Write the run folder: ``model.xml``, ``seat.csv``, ``seat_spectra.png`` (unless not ``record``),
        ``summary.json``, and what ``recorder`` writes (the three-axis recording,
        :func:`suv_mj.recording.axes.save_axes_recording`); atomically (:class:`suv_mj.util.results.Output`)."""
        from .idle_common import save_run_folder

        return save_run_folder(self, folder, "seat_spectra.png", record=record, extra=extra, recorder=recorder)


def idle_axes(model: Model, *, context: AnalysisContext | None = None, overrides: Sequence[str] = (),
              progress: Callable[[str], None] | None = None, references: Sequence[ReferenceColumn] = (),
              points: Sequence = (), max_duration: float | None = None, window_cycles: int | None = None
              ) -> AxesIdleResult:
    """The three-axis idle of an engine model (module docstring); no file is written.

    Parameters
    ----------
    model : Model
        A model whose excitation declares an engine or components.
    context : AnalysisContext, optional
        Its analyses, if already built.
    overrides : sequence of str
        The options that made ``model``, for ``summary.json``.
    progress : callable, optional
        Called with one line before the time-domain run.
    references : sequence of ReferenceColumn
        Published frequencies beside the modes.
    points : sequence of Point
        ``--point``: each in three axes.
    max_duration : float, optional
        Simulated seconds at most (default ``solver.max_duration``).
    window_cycles : int, optional
        Cycles per window (default from ``solver.window_periods``).
    """
    from ..dynamics import order_run, orders
    from .idle_common import mode_rows

    ctx = context_of(model, context)
    rows = mode_rows(model, context=ctx, with_lagrange=False, references=references)
    sys_ = ctx.system
    d = orders.order_drive(model, sys_)
    seat = model.structure.point_jacobian(model.seat.body, model.seat.point)
    fd = d.response(sys_, outputs=seat)
    if progress is not None:
        progress(f"model {model.source} (digest {model.digest[:12]}); simulating {len(d.orders)} engine orders in "
                 "three axes from the frequency domain's steady state ...")
    run = order_run.run_orders(model, context=ctx, max_duration=max_duration, window_cycles=window_cycles)
    rec = run.seat_accel[run.record]
    cycles = (len(rec)) // run.steps_per_cycle
    seg = SEGMENT_CYCLES if cycles >= 2 * SEGMENT_CYCLES else max(1, cycles)
    ls = spectrum.linear_spectrum(rec, run.dt, segment=seg * run.steps_per_cycle)
    vib = iso2631.seat_vibration(rec, run.dt, method="periodic")
    td = run.seat_orders
    main = d.at(model.excitation.order)
    pts = []
    for p in points:
        jac = model.structure.point_jacobian(p.body, p.position)
        pts.append(PointAxes(p, d.response(sys_, outputs=jac), run.point_orders(jac), main,
                             model.seat.level_reference, float(run.frequency_hz[main])))
    return AxesIdleResult(model, run, fd, td, ls, vib, weighted_rms_estimate(run.frequency_hz, fd),
                          np.asarray(spectrum.rms(rec)), tuple(rows), tuple(overrides), ctx, tuple(references),
                          tuple(pts))
