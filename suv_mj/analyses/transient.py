"""The transients a driver feels (issue 34): the engine starting, stopping, the A/C compressor's clutch engaging, run
in MuJoCo from the speed–time and torque–time profiles of ``[transients.<name>]`` (or the documented defaults,
:func:`suv_mj.model.drive_parts.default_transient`); :func:`transient` returns a :class:`TransientResult`.

The seat's three-axis histories give the peak of each axis, the ISO 2631-1 weighted histories (Wd on x and y, Wk on
z; the record taken as zero before its start: the ``fft`` realisation), their running r.m.s. with τ = 1 s (eq. 2)
and its maximum, the maximum transient vibration value MTVV (eq. 3), per axis and as the running vibration total
value √Σ k² a_w(t)² with the comfort factors. In a transient the time domain is the reference: no frequency-domain
answer is given beside it.

The run is saved as it goes: each chunk of steps is written to a checkpoint beside the run folder
(:class:`Checkpoint`), so that an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import iso2631
from .context import AnalysisContext, context_of
from ..model import Model, ModelError
from ..util.numbers import fixed, shortest, significant
from ..util.results import Output

__all__ = ["Checkpoint", "TransientResult", "transient", "transient_of"]

AXES = ("x", "y", "z")
TAU = 1.0  #: s, the running r.m.s.'s integration time (ISO 2631-1 eq. 2, the MTVV's)


def transient_of(model: Model, name: str):
    """The transient ``name`` of ``model``: the file's ``[transients.<name>]``, else the documented default (start,
    stop, ac-on) at its idle speed and mean gas torque.

    Raises
    ------
    ModelError
        The model declares no engine, or the name is neither declared nor a default (one line naming both).
    """
    from ..model.drive_parts import TRANSIENT_DEFAULTS, default_transient

    ex = model.excitation
    if ex.engine is None:
        raise ModelError(f"{model.source}: excitation.engine: missing: transient {name} runs the engine's speed and "
                         "torque profiles; the model declares no [excitation.engine]")
    if name in ex.transients:
        return ex.transients[name]
    if name in TRANSIENT_DEFAULTS:
        return default_transient(name, 2 * math.pi * ex.frequency / ex.order, ex.engine.mean_gas_torque)
    known = sorted(set(ex.transients) | set(TRANSIENT_DEFAULTS))
    raise ModelError(f"{model.source}: transients.{name}: not a transient of the model (transients: {', '.join(known)})")


class Checkpoint:
    """The checkpoint of a transient run beside its run folder (``.<folder>.transient.npz``): the state and the
    histories after each chunk, keyed by what the run depends on (the model's digest, the transient, the step)."""

    def __init__(self, folder: Path, key: dict):
        folder = Path(folder)
        self.path = folder.parent / f".{folder.name}.transient.npz"
        self.key = json.dumps(key, sort_keys=True)

    def load(self) -> dict | None:
        """The checkpoint's arrays if it exists and belongs to this run, else None."""
        if not self.path.is_file():
            return None
        try:
            with np.load(self.path, allow_pickle=False) as z:
                if str(z["key"]) != self.key:
                    return None
                return {k: z[k] for k in z.files if k != "key"}
        except (OSError, ValueError, KeyError):
            return None

    def save(self, data: dict) -> None:
        """Write ``data`` (the state and histories so far) atomically."""
        import io

        from ..util.io import atomic_write_bytes

        buf = io.BytesIO()
        np.savez(buf, key=np.array(self.key), **data)
        atomic_write_bytes(self.path, buf.getvalue())

    def remove(self) -> None:
        self.path.unlink(missing_ok=True)


@dataclass(frozen=True, eq=False)
class TransientResult:
    """A transient's seat in three axes (module docstring): ``run`` (:class:`~suv_mj.dynamics.order_run.TransientRun`),
    ``weighted`` (n, 3) the ISO-weighted histories, ``running_rms`` (n, 3) their 1 s running r.m.s., ``factors`` the
    vibration total value's factors (name, values)."""

    model: Model
    run: object
    transient: object
    weighted: np.ndarray
    running_rms: np.ndarray
    factors: tuple[str, tuple[float, float, float]]
    overrides: tuple[str, ...] = ()
    context: AnalysisContext | None = field(default=None, repr=False)

    @property
    def peak(self) -> np.ndarray:
        """(3,) m/s²: the largest |a| of each axis (unweighted)."""
        return np.max(np.abs(self.run.seat_accel), axis=0)

    @property
    def mtvv(self) -> np.ndarray:
        """(3,) m/s²: the maximum transient vibration value of each axis (ISO 2631-1 eq. 3, τ = 1 s)."""
        return np.max(self.running_rms, axis=0)

    @property
    def running_total(self) -> np.ndarray:
        """(n,) m/s²: the running vibration total value √Σ k² a_w(t)² (the running r.m.s. of each axis)."""
        k = np.asarray(self.factors[1])
        return np.sqrt(np.sum((k * self.running_rms) ** 2, axis=1))

    def to_dict(self) -> dict:
        """The ``suv-mj transient --json`` keys: per axis the peak, the MTVV and when, the weighted r.m.s.; the
        largest running vibration total value; the profiles' ranges."""
        run, t = self.run, self.run.time
        aw = np.sqrt(np.mean(self.weighted ** 2, axis=0))
        total = self.running_total
        return {
            "transient": run.name, "declared": bool(self.transient.declared), "duration_s": run.duration,
            "timestep_s": run.dt, "start": run.start,
            "axes": {a: {"peak_m_s2": float(self.peak[j]),
                         "peak_time_s": float(t[np.argmax(np.abs(run.seat_accel[:, j]))]),
                         "mtvv_m_s2": float(self.mtvv[j]), "mtvv_time_s": float(t[np.argmax(self.running_rms[:, j])]),
                         "weighted_rms_m_s2": float(aw[j]), "weighting": iso2631.AXIS_WEIGHTINGS[j]}
                     for j, a in enumerate(AXES)},
            "max_running_vibration_total_value_m_s2": float(np.max(total)),
            "max_running_vibration_total_value_time_s": float(t[np.argmax(total)]),
            "factors": self.factors[0], "factor_values": list(self.factors[1]), "tau_s": TAU,
            "speed_rpm": {"min": float(np.min(run.speed)) * 30 / math.pi, "max": float(np.max(run.speed)) * 30 / math.pi},
            "torque_Nm": {"min": float(np.min(run.torque)), "max": float(np.max(run.torque))},
        }

    def table(self) -> str:
        """The lines ``suv-mj transient`` prints (without the run folder)."""
        d = self.to_dict()
        lines = [f"transient {d['transient']} ({'declared in the model file' if d['declared'] else 'the documented default'}"
                 f"): {fixed(d['duration_s'])} s from {d['start']}, crank {fixed(d['speed_rpm']['min'], 0)}-"
                 f"{fixed(d['speed_rpm']['max'], 0)} rpm, mean torque {fixed(d['torque_Nm']['min'], 1)}-"
                 f"{fixed(d['torque_Nm']['max'], 1)} N*m (time step {significant(d['timestep_s'] * 1e3, 3)} ms)",
                 f"  {'axis':4s} {'peak m/s^2':>11s} {'at s':>6s} {'MTVV m/s^2':>11s} {'at s':>6s} "
                 f"{'weighted rms':>12s}"]
        for a in AXES:
            r = d["axes"][a]
            lines.append(f"  {a:4s} {significant(r['peak_m_s2'], 3):>11s} {fixed(r['peak_time_s'], 2):>6s} "
                         f"{significant(r['mtvv_m_s2'], 3):>11s} {fixed(r['mtvv_time_s'], 2):>6s} "
                         f"{significant(r['weighted_rms_m_s2'], 3):>12s} ({r['weighting']})")
        k = d["factor_values"]
        lines.append(f"  largest running vibration total value {significant(d['max_running_vibration_total_value_m_s2'], 3)}"
                     f" m/s^2 at {fixed(d['max_running_vibration_total_value_time_s'], 2)} s (ISO 2631-1 running r.m.s., "
                     f"tau = {shortest(TAU)} s; {d['factors']} factors kx = {shortest(k[0])}, ky = {shortest(k[1])}, "
                     f"kz = {shortest(k[2])})")
        return "\n".join(lines)

    def csv(self) -> str:
        """``transient.csv``: time, crank speed, mean torque, the drive, the seat's acceleration and running r.m.s."""
        from ..util.io import csv_lines

        run = self.run
        head = ("time_s,crank_speed_rpm,mean_torque_Nm,drive,seat_accel_x_m_s2,seat_accel_y_m_s2,seat_accel_z_m_s2,"
                "running_rms_x_m_s2,running_rms_y_m_s2,running_rms_z_m_s2")
        table = np.column_stack([run.time, run.speed * 30 / math.pi, run.torque, run.drive, run.seat_accel,
                                 self.running_rms]) + 0.0
        return head + "\n" + csv_lines(table, 9) + "\n"

    def plot(self, ax=None):
        """The transient at a glance: crank speed and torque, the seat's three axes, their running r.m.s. with each
        MTVV marked. With ``ax`` only the running r.m.s. is drawn into it."""
        from ..util.figures import pyplot

        run, t = self.run, self.run.time
        colours = ("C0", "C2", "C3")
        if ax is None:
            fig, axes = pyplot().subplots(3, 1, figsize=(8, 7.5), sharex=True, layout="constrained")
            top, mid, low = axes
            top.plot(t, run.speed * 30 / math.pi, color="0.3")
            top.set_ylabel("crank speed (rpm)")
            tw = top.twinx()
            tw.plot(t, run.torque, color="C1", lw=1)
            tw.set_ylabel("mean torque (N·m)", color="C1")
            for j, a in enumerate(AXES):
                mid.plot(t, run.seat_accel[:, j], color=colours[j], lw=0.6, label=f"seat {a}")
            mid.set_ylabel("seat acceleration (m/s²)")
            mid.legend(loc="upper right", fontsize=8, ncols=3)
        else:
            fig, low = ax.figure, ax
        for j, a in enumerate(AXES):
            k = int(np.argmax(self.running_rms[:, j]))
            low.plot(t, self.running_rms[:, j], color=colours[j], label=f"{a} ({iso2631.AXIS_WEIGHTINGS[j]}): MTVV "
                                                                         f"{significant(self.mtvv[j], 3)} m/s²")
            low.plot([t[k]], [self.running_rms[k, j]], "v", color=colours[j])
        low.set_ylabel("running r.m.s., τ = 1 s (m/s²)")
        low.set_xlabel("time (s)")
        low.legend(loc="upper right", fontsize=8)
        if ax is None:
            fig.suptitle(f"Transient {run.name}: the seat in three axes (ISO 2631-1 running r.m.s., MTVV marked)",
                         fontsize=10)
        return fig

    def save(self, folder, *, record: bool = True, recorder: Callable | None = None, extra: dict | None = None) -> Path:
        """``model.xml``, ``transient.csv``, ``transient.json``, ``transient.txt``, ``transient.png`` (unless not
        ``record``) and what ``recorder`` writes (:func:`suv_mj.recording.axes.save_transient_recording`)."""
        from ..dynamics import mjcf
        from ..util.figures import save_figure
        from ..util.io import atomic_write_json, atomic_write_text

        out = Output(folder)
        with out as path:
            atomic_write_text(path / "model.xml", mjcf.generate(self.model))
            atomic_write_text(path / "transient.csv", self.csv())
            atomic_write_text(path / "transient.txt", self.table() + "\n")
            if record:
                if recorder is not None:
                    recorder(self, path)
                save_figure(self.plot(), path / "transient.png")
            atomic_write_json(path / "transient.json", {**self.to_dict(), "model": {
                "path": self.model.source, "digest": self.model.digest}, "overrides": list(self.overrides),
                **(extra or {})})
        return out.target


def transient(model: Model, name: str, *, context: AnalysisContext | None = None, factors="comfort",
              overrides=(), progress: Callable[[float, float], None] | None = None,
              checkpoint: Checkpoint | None = None, resume: bool = False) -> TransientResult:
    """The transient ``name`` of ``model`` in MuJoCo and its ISO 2631-1 values (module docstring).

    Parameters
    ----------
    model : Model
        A model that declares an engine.
    name : str
        ``start``, ``stop``, ``ac-on`` or a transient the file declares (:func:`transient_of`).
    context : AnalysisContext, optional
        Its analyses, if already built.
    factors : str or three numbers
        The vibration total value's factors (:data:`suv_mj.analyses.iso2631.FACTORS`; comfort by default).
    overrides : sequence of str
        The options that made ``model``, for the run folder.
    progress : callable, optional
        Called with (simulated s, duration s) after each chunk of steps.
    checkpoint : Checkpoint, optional
        Where the run is saved as it goes (the caller removes it once the run folder is written).
    resume : bool
        Continue from ``checkpoint`` (a ModelError when it holds nothing of this run).
    """
    from ..dynamics import order_run

    tr = transient_of(model, name)
    ctx = context_of(model, context)
    done = None
    if checkpoint is not None and resume:
        done = checkpoint.load()
        if done is None:
            raise ModelError(f"transient {name}: nothing to resume in {checkpoint.path.parent} (no checkpoint of this "
                             "model and transient)")
    run = order_run.transient_run(model, tr, context=ctx, progress=progress, resume=done,
                                  checkpoint=checkpoint.save if checkpoint is not None else None)
    weighted = np.column_stack([iso2631.weight(run.seat_accel[:, j], run.dt, iso2631.AXIS_WEIGHTINGS[j])
                                for j in range(3)])
    rrms = iso2631.running_rms(weighted, run.dt, TAU)
    k = tuple(float(x) for x in (iso2631.FACTORS[factors] if isinstance(factors, str) else factors))
    return TransientResult(model, run, tr, weighted, rrms, (factors if isinstance(factors, str) else "declared", k),
                           tuple(overrides), ctx)
