"""Seat level against engine speed, exact in the frequency domain: the idle-speed band and the Campbell view.

At N rpm the gas torque excites the ``excitation.order``-th order, f = order × N / 60 Hz (830 rpm → 27.67 Hz);
its amplitude (eq. 6, 1 %) is taken as the same at every speed (the assumption stated in the model file). The
seat level at each speed is 20 log10(|H(f)| M / √2 / a_ref) with H the seat FRF of the linearised model
(:func:`suv_mj.dynamics.linear.frf`: one eigen-decomposition for all speeds; the level is
:func:`suv_mj.dynamics.spectrum.level_db`), so a sweep costs one linearisation and
a matrix product, and every point is what ``whatif``'s frequency-domain level would give at that speed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .context import AnalysisContext, context_of
from ..dynamics import linear
from ..dynamics.spectrum import level_db
from ..model.excitation import gas_torque_amplitude
from ..model import Model
from ..model.speed import default_band, order_frequency
from ..util.numbers import fixed, shortest, signed, significant
from ..util.results import Output, save_result

__all__ = ["BandSummary", "SweepResult", "band_levels", "band_summary", "beats_width", "sweep"]

#: The harmonics of the exciting order the Campbell view draws beside it, as multiples k of the model's order (the
#: second and third: orders 4 and 6 of a four-cylinder's 2, orders 3 and 4.5 of a three-cylinder's 1.5).
CAMPBELL_HARMONICS = (2, 3)
#: Frequency axis of the Campbell view (Hz): the FRF background and the natural frequencies drawn on it.
CAMPBELL_HZ = (0.5, 50.0, 400)
#: Speeds per band evaluation (``band_levels``): 1 rpm steps over a 100 rpm band.
BAND_POINTS = 101


def band_levels(model: Model, sys: linear.LinearSystem, band: Sequence[float], points: int = BAND_POINTS) -> tuple:
    """(rpm, levels dB) on ``points`` evenly spaced speeds over ``band`` = (low, high) rpm, ends included."""
    rpm = np.linspace(float(band[0]), float(band[1]), points)
    return rpm, linear.seat_level(model, sys, rpm=rpm)[0]


def beats_width(rpm: np.ndarray, delta_db: np.ndarray, idle_rpm: float, margin_db: float = 3.0) -> tuple:
    """The speed interval around ``idle_rpm`` where ``delta_db`` ≤ −``margin_db`` throughout: (low, high, width) rpm.

    The interval is the connected run of grid points containing the point nearest idle; (nan, nan, 0) if the
    design does not beat the present one by ``margin_db`` at idle.
    """
    ok = np.asarray(delta_db) <= -margin_db
    i = int(np.argmin(np.abs(rpm - idle_rpm)))
    if not ok[i]:
        return float("nan"), float("nan"), 0.0
    lo = i
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = i
    while hi < len(ok) - 1 and ok[hi + 1]:
        hi += 1
    return float(rpm[lo]), float(rpm[hi]), float(rpm[hi] - rpm[lo])


@dataclass(frozen=True)
class BandSummary:
    """Worst case and mean of the seat level over an idle-speed band, for a variant and its baseline (dB).

    The mean is the arithmetic mean of the dB levels over evenly spaced speeds (each speed of the band
    equally likely); the worst case is the maximum over them (1 rpm steps by default).
    """

    band_rpm: tuple[float, float]
    band_max_db: float
    band_mean_db: float
    worst_rpm: float
    baseline_band_max_db: float
    baseline_band_mean_db: float
    baseline_worst_rpm: float

    def to_dict(self) -> dict:
        """The ``whatif --rpm-band`` keys (README, The idle-speed band)."""
        return {"rpm_band": list(self.band_rpm), "band_max_db": self.band_max_db, "band_mean_db": self.band_mean_db,
                "band_worst_rpm": self.worst_rpm, "baseline_band_max_db": self.baseline_band_max_db,
                "baseline_band_mean_db": self.baseline_band_mean_db, "baseline_band_worst_rpm": self.baseline_worst_rpm}

    def table(self) -> str:
        """The line ``whatif --rpm-band`` prints: worst case and mean over the band, beside the baseline's."""
        lo, hi = self.band_rpm
        return (f"  over {shortest(lo)}-{shortest(hi)} rpm: worst {fixed(self.band_max_db)} dB at "
                f"{shortest(self.worst_rpm)} rpm (baseline {fixed(self.baseline_band_max_db)} dB at "
                f"{shortest(self.baseline_worst_rpm)} rpm, change {signed(self.band_max_db - self.baseline_band_max_db)} dB); "
                f"mean {fixed(self.band_mean_db)} dB (baseline {fixed(self.baseline_band_mean_db)} dB, change "
                f"{signed(self.band_mean_db - self.baseline_band_mean_db)} dB)")

    def plot(self, ax=None):
        """Worst case and mean over the band (dB), the variant beside the baseline."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(5, 3.5), layout="constrained")
        x = np.arange(2)
        ax.bar(x - 0.2, [self.baseline_band_max_db, self.baseline_band_mean_db], 0.4, label="baseline")
        ax.bar(x + 0.2, [self.band_max_db, self.band_mean_db], 0.4, label="variant")
        ax.set_xticks(x, ["worst case", "mean"])
        ax.set_ylabel("seat level (dB re 1 µm/s²)")
        ax.set_title(f"Over {shortest(self.band_rpm[0])}-{shortest(self.band_rpm[1])} rpm", fontsize=10)
        ax.legend(fontsize=8)
        return fig

    def save(self, folder) -> Path:
        """Write ``band.json``, ``band.txt`` and ``band.png`` into ``folder`` (a path or a run folder;
        :func:`suv_mj.util.results.save_result`). Returns the folder."""
        return save_result(self, folder, "band")


def band_summary(base: Model, variant: Model, band: Sequence[float], *, points: int = BAND_POINTS) -> BandSummary:
    """Worst case and mean over ``band`` (rpm) of ``variant`` and ``base``, in the frequency domain."""
    rb, yb = band_levels(base, linear.linearize(base), band, points)
    rv, yv = band_levels(variant, linear.linearize(variant), band, points)
    return BandSummary((float(band[0]), float(band[1])), float(yv.max()), float(yv.mean()), float(rv[np.argmax(yv)]),
                       float(yb.max()), float(yb.mean()), float(rb[np.argmax(yb)]))


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Seat level against engine speed (frequency domain), optionally a variant's and a MuJoCo run-up beside it.

    Attributes
    ----------
    rpm, frequency_hz, seat_level_db : (n,) arrays
        Engine speed (rpm), order frequency (Hz), the present design's seat level (dB re 1 µm/s²).
    variant_db : (n,) array or None
        The ``--set``/``--scale`` variant's level; ``variant_label`` its overrides.
    band_rpm : (low, high)
        The idle-speed band that figures mark (rpm); ``idle_rpm`` the model's idle speed, ``order`` the engine order.
    modes : tuple of (mode id, natural frequency Hz)
        The present design's modes, for the Campbell view.
    campbell_hz, campbell_db : (m,) arrays
        Seat level (dB) the order's gas torque would give at each frequency: the Campbell view's background.
    runup : RunUp or None
        The time-domain run-up (:mod:`suv_mj.analyses.runup`), if one was run.
    response : str
        What the levels measure, as the table and figures name it: ``"seat"``, or ``"point BODY:x,y,z"`` when the
        systems' output was moved to a ``--point`` (the keys stay ``seat_level_db``).
    """

    rpm: np.ndarray
    frequency_hz: np.ndarray
    seat_level_db: np.ndarray
    variant_db: np.ndarray | None
    variant_label: str
    band_rpm: tuple[float, float]
    idle_rpm: float
    order: float
    modes: tuple[tuple[str, float], ...]
    campbell_hz: np.ndarray = field(repr=False)
    campbell_db: np.ndarray = field(repr=False)
    runup: object | None = None
    response: str = "seat"

    @property
    def delta_db(self) -> np.ndarray | None:
        return None if self.variant_db is None else self.variant_db - self.seat_level_db

    def crossings(self) -> list[dict]:
        """Modes whose natural frequency the order line crosses within the sweep: id, Hz and the speed (rpm)."""
        lo, hi = self.frequency_hz[0], self.frequency_hz[-1]
        return [{"id": i, "frequency_hz": f, "rpm": 60.0 * f / self.order,
                 "in_band": bool(self.band_rpm[0] <= 60.0 * f / self.order <= self.band_rpm[1])}
                for i, f in self.modes if lo <= f <= hi]

    def _band(self, y: np.ndarray) -> dict:
        inside = (self.rpm >= self.band_rpm[0]) & (self.rpm <= self.band_rpm[1])
        if not inside.any():
            return {"max_db": None, "mean_db": None, "worst_rpm": None}
        k = np.flatnonzero(inside)[np.argmax(y[inside])]
        return {"max_db": float(y[k]), "mean_db": float(y[inside].mean()), "worst_rpm": float(self.rpm[k])}

    def to_dict(self) -> dict:
        """The ``suv-mj sweep --json`` keys (README, The idle-speed band) without ``run_dir``."""
        out = {"rpm": self.rpm.tolist(), "frequency_hz": self.frequency_hz.tolist(),
               "seat_level_db": self.seat_level_db.tolist(), "order": self.order, "idle_rpm": self.idle_rpm,
               "rpm_band": list(self.band_rpm), "band": self._band(self.seat_level_db),
               "crossings": self.crossings()}
        if self.variant_db is not None:
            out.update({"variant_db": self.variant_db.tolist(), "delta_db": self.delta_db.tolist(),
                        "variant": self.variant_label, "variant_band": self._band(self.variant_db)})
        if self.runup is not None:
            out["time_domain"] = self.runup.to_dict()
        return out

    def rows(self) -> list[dict]:
        """``sweep.csv``'s rows: speed, frequency, level (and the variant's level and change)."""
        rows = []
        for k in range(len(self.rpm)):
            r = {"rpm": float(self.rpm[k]), "frequency_hz": float(self.frequency_hz[k]),
                 "seat_level_db": float(self.seat_level_db[k])}
            if self.variant_db is not None:
                r.update(variant_db=float(self.variant_db[k]), delta_db=float(self.delta_db[k]))
            rows.append(r)
        return rows

    def table(self) -> str:
        """The lines ``suv-mj sweep`` prints."""
        b = self._band(self.seat_level_db)
        lines = [f"{self.response} level vs engine speed, {shortest(self.rpm[0])}-{shortest(self.rpm[-1])} rpm "
                 f"({len(self.rpm)} speeds, order {shortest(self.order)}: {fixed(self.frequency_hz[0])}-"
                 f"{fixed(self.frequency_hz[-1])} Hz), frequency domain"]
        k = int(np.argmax(self.seat_level_db))
        lines.append(f"  present: {fixed(self.seat_level_db.min())} to {fixed(self.seat_level_db.max())} dB "
                     f"(peak at {shortest(self.rpm[k])} rpm, {fixed(self.frequency_hz[k])} Hz)")
        if b["max_db"] is not None:
            lines.append(f"  band {shortest(self.band_rpm[0])}-{shortest(self.band_rpm[1])} rpm: worst "
                         f"{fixed(b['max_db'])} dB at {shortest(b['worst_rpm'])} rpm, mean {fixed(b['mean_db'])} dB")
        if self.variant_db is not None:
            v = self._band(self.variant_db)
            lines.append(f"  variant ({self.variant_label}): change {signed(self.delta_db.min())} to "
                         f"{signed(self.delta_db.max())} dB over the sweep"
                         + (f"; band worst {fixed(v['max_db'])} dB, mean {fixed(v['mean_db'])} dB" if v["max_db"] is not None else ""))
        cross = self.crossings()
        if cross:
            lines.append("  the order line crosses: " + ", ".join(
                f"{c['id']} {fixed(c['frequency_hz'])} Hz at {fixed(c['rpm'], 0)} rpm" + (" (in band)" if c["in_band"] else "")
                for c in cross))
        if self.runup is not None:
            lines.append(self.runup.table())
        return "\n".join(lines)

    def plot(self, ax=None):
        """Seat level against engine speed (present, variant, run-up), the band shaded and the idle speed marked."""
        from ..util.figures import subplots

        own = ax is None
        fig, ax = subplots(ax, figsize=(10, 4.5), constrained_layout=True)
        ax.axvspan(*self.band_rpm, color="0.9",
                   label=f"idle band {shortest(self.band_rpm[0])}-{shortest(self.band_rpm[1])} rpm")
        ax.plot(self.rpm, self.seat_level_db, lw=1.8, label="present (frequency domain)")
        if self.variant_db is not None:
            from .plots import variant_legend

            ax.plot(self.rpm, self.variant_db, lw=1.4, label=variant_legend(self.variant_label))
        if self.runup is not None:
            r = self.runup
            ax.plot(r.rpm, r.seat_level_db, "k.", ms=2.5,
                    label=f"MuJoCo run-up, {significant(r.rate_rpm_s, 3)} rpm/s (order tracked)")
        ax.axvline(self.idle_rpm, color="0.3", ls="--", lw=1)
        ax.text(self.idle_rpm, ax.get_ylim()[1], f" idle {shortest(self.idle_rpm)} rpm", va="top", ha="left",
                fontsize=9)
        ax.set_xlabel("engine speed (rpm)")
        ax.set_ylabel(f"{self.response[:40]} level, order {shortest(self.order)} (dB re 1 µm/s²)")
        ax.set_xlim(self.rpm[0], self.rpm[-1])
        top = ax.secondary_xaxis("top", functions=(lambda r: self.order * r / 60.0, lambda f: 60.0 * f / self.order))
        top.set_xlabel("order frequency (Hz)")
        ax.grid(True, alpha=0.3)
        if own:  # beside the axes, so that it covers no curve
            fig.legend(loc="outside right upper", fontsize=8)
        else:
            ax.legend(fontsize=8)
        return fig

    def campbell(self):
        """The Campbell view: seat level over frequency × engine speed, the order line and the modes by id."""
        from ..util.figures import subplots

        fig, ax = subplots(figsize=(9, 6.5), constrained_layout=True)
        # The level a harmonic torque of the gas torque's amplitude would give at each frequency: the
        # background is the same at every speed; the order line picks the level that speed gets.
        r = np.linspace(self.rpm[0], self.rpm[-1], 2)
        img = ax.pcolormesh(r, self.campbell_hz, np.tile(self.campbell_db[:, None], (1, 2)), shading="gouraud",
                            cmap="viridis")
        fig.colorbar(img, ax=ax, label=f"{self.response[:40]} level under a torque of the\ngas-torque amplitude "
                                       "(dB re 1 µm/s²)")
        ax.plot(self.rpm, self.frequency_hz, color="w", lw=2.2, label=f"order {shortest(self.order)} (gas torque)")
        for k, ls in zip(CAMPBELL_HARMONICS, (":", (0, (1, 3)))):  # the exciting order's harmonics (k × order)
            if k * self.order * self.rpm[0] / 60.0 <= self.campbell_hz[-1]:  # the line enters the view
                ax.plot(self.rpm, k * self.order * self.rpm / 60.0, color="w", lw=0.9, ls=ls, alpha=0.8,
                        label=f"order {shortest(k * self.order)} ({k} × {shortest(self.order)})")
        shown = [(i, f) for i, f in self.modes if self.campbell_hz[0] <= f <= self.campbell_hz[-1]]
        gap, last = 0.028 * (self.campbell_hz[-1] - self.campbell_hz[0]), {True: -np.inf, False: -np.inf}
        # A mode is named at the right edge, or at the left where its crossing circle sits near the right edge.
        near_right = {c["id"] for c in self.crossings() if c["rpm"] > self.rpm[-1] - 0.22 * np.ptp(self.rpm)}
        for n, (i, f) in enumerate(shown):  # labels pushed apart so that close modes stay readable
            ax.axhline(f, color="C1", lw=0.7, alpha=0.8, label="natural frequency (named)" if n == 0 else None)
            right = i not in near_right
            last[right] = max(f, last[right] + gap)
            ax.text(self.rpm[-1 if right else 0], last[right], f" {i} {fixed(f, 1)} Hz ", color="w", fontsize=7,
                    va="center", ha="right" if right else "left", bbox=dict(fc="k", alpha=0.35, lw=0, pad=0.8))
        for n, c in enumerate(self.crossings()):  # each crossing named by its speed, left of the circle
            ax.plot([c["rpm"]], [c["frequency_hz"]], "o", mfc="none", mec="r", ms=7,
                    label="order line crosses a mode (rpm)" if n == 0 else None)
            ax.annotate(f"{fixed(c['rpm'], 0)}", xy=(c["rpm"], c["frequency_hz"]), xytext=(-6, 4),
                        textcoords="offset points", ha="right", va="bottom", color="w", fontsize=7,
                        bbox=dict(fc="k", alpha=0.35, lw=0, pad=0.6))
        lo, hi = self.band_rpm
        ax.axvspan(lo, hi, color="w", alpha=0.15, label=f"idle band {shortest(lo)}-{shortest(hi)} rpm")
        ax.axvline(self.idle_rpm, color="w", ls="--", lw=1, label=f"idle {shortest(self.idle_rpm)} rpm")
        ax.set_xlabel("engine speed (rpm)")
        ax.set_ylabel("frequency (Hz)")
        ax.set_ylim(self.campbell_hz[0], self.campbell_hz[-1])
        ax.set_xlim(self.rpm[0], self.rpm[-1])
        ax.set_title("Campbell view: order line crossing the natural frequencies (circles)", fontsize=10)
        legend = fig.legend(loc="outside lower center", ncols=3, fontsize=8, facecolor="0.35", labelcolor="w")
        legend.get_frame().set_alpha(1)
        return fig

    def save(self, folder) -> Path:
        """Write ``sweep.csv``, ``sweep.json``, ``sweep.png`` and ``campbell.png`` (and ``runup.csv``) into ``folder``
        (a path or a run folder, :class:`suv_mj.util.results.Output`). Returns the folder."""
        from ..util.figures import save_figure
        from ..util.io import atomic_write_json, atomic_write_text, csv_text

        out = Output(folder)
        with out as path:
            atomic_write_text(path / "sweep.csv", csv_text(self.rows()))
            atomic_write_json(path / "sweep.json", self.to_dict())
            if self.runup is not None:
                atomic_write_text(path / "runup.csv", csv_text(self.runup.rows()))
            for name, make in (("sweep.png", self.plot), ("campbell.png", self.campbell)):
                save_figure(make(), path / name, dpi=110)
        return out.target


def sweep(model: Model, rpm: Sequence[float] = (650.0, 1100.0), points: int = 451, *, variant: Model | None = None,
          variant_label: str = "", band: Sequence[float] | None = None, context: AnalysisContext | None = None,
          variant_context: AnalysisContext | None = None, modes: bool = True) -> SweepResult:
    """Seat level of ``model`` (and ``variant``) at ``points`` engine speeds evenly spaced over ``rpm``.

    Parameters
    ----------
    model : Model
        The present design.
    rpm : (low, high)
        Engine speeds (rpm), ends included; a sequence of more than two values is taken as the speeds themselves.
    points : int
        Number of speeds (with a (low, high) range).
    variant : Model, optional
        A ``--set``/``--scale`` variant, swept beside (``variant_db``, ``delta_db``).
    variant_label : str
        Names the variant in tables and figures (its overrides).
    band : (low, high), optional
        The idle-speed band (rpm) to mark; default the model's idle speed ± 50 rpm.
    context, variant_context : AnalysisContext, optional
        The analyses of ``model`` and ``variant`` (their linear systems, modes and ids), if already built; a
        system retargeted to a point (:func:`suv_mj.analyses.points.retarget`) sweeps that point's level.
    modes : bool
        Compute the natural frequencies and mode ids (for the Campbell view and the crossings).
    """
    rpm = np.asarray(rpm, dtype=float)
    speeds = np.linspace(rpm[0], rpm[1], int(points)) if rpm.size == 2 else rpm
    ctx = context_of(model, context)
    sys = ctx.system
    y = linear.seat_level(model, sys, rpm=speeds)[0]
    yv = None
    if variant is not None:
        yv = linear.seat_level(variant, context_of(variant, variant_context).system, rpm=speeds)[0]
    named: tuple = ()
    if modes:
        named = tuple(sorted(zip(ctx.mode_ids, map(float, ctx.modes.frequency_hz)), key=lambda x: x[1]))
    fc = np.linspace(*CAMPBELL_HZ[:2], CAMPBELL_HZ[2])
    if model.excitation.has_orders:  # the main order's drive at the speed whose order falls at each frequency
        dbc = linear.seat_level(model, sys, rpm=60.0 * fc / model.excitation.order)[0]
    else:
        dbc = level_db(np.abs(sys.frf(fc)) * gas_torque_amplitude(model.excitation), model.seat.level_reference)
    band = default_band(model) if band is None else (float(band[0]), float(band[1]))
    return SweepResult(speeds, order_frequency(model, speeds), y, yv, variant_label, band, model.excitation.rpm,
                       model.excitation.order, named, fc, dbc)
