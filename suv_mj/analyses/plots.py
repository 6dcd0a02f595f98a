"""Figures of the analyses (matplotlib, never a backend switch: :mod:`suv_mj.util.figures`): computing stays in the
analysis modules, drawing is here; every PNG is written by :func:`suv_mj.util.figures.save_figure`."""

from __future__ import annotations

import textwrap

import numpy as np

from ..dynamics.spectrum import db_ratio
from ..util.figures import save_figure
from ..util.numbers import fixed, shortest

__all__ = ["DESIGN_LABELS", "FRF_REFERENCE", "MAX_LEGEND_LABEL", "frf_figure", "idle_figure", "save_figure"]

#: The label every figure gives a design: one name for one design ("present", never "baseline").
DESIGN_LABELS = {"baseline": "present", "present": "present", "optimum": "optimum", "paper": "paper's optimum"}
#: Reference of the FRF in dB: 1 µm/s² of seat acceleration per N·m of gas torque, as the seat level's 1 µm/s².
FRF_REFERENCE = 1e-6
#: Longest legend label a figure prints; longer text (a variant's overrides) goes into a note below the axes.
MAX_LEGEND_LABEL = 40


def _pyplot():
    from ..util.figures import pyplot

    return pyplot()


def _mark_idle(ax, idle_hz: float, label: bool = True) -> None:
    """A dashed line at the idle frequency, named inside the top of the axes (never clipped by the frame)."""
    ax.axvline(idle_hz, color="0.3", ls="--", lw=1)
    if label:
        ax.annotate(f"idle {shortest(idle_hz)} Hz", xy=(idle_hz, 1), xycoords=("data", "axes fraction"),
                    xytext=(3, -3), textcoords="offset points", va="top", ha="left", fontsize=9,
                    annotation_clip=True)


def _db(h: np.ndarray) -> np.ndarray:
    """|h| in dB re :data:`FRF_REFERENCE` (a zero drawn at −6000 dB instead of −inf)."""
    return db_ratio(np.maximum(np.abs(h), 1e-300), FRF_REFERENCE)


def frf_figure(frequency_hz: np.ndarray, curves: dict, idle_hz: float, variant_label: str = "", *,
               db: bool = True, phase: bool = True, zoom_hz: float | None = 5.0, ax=None):
    """Seat acceleration per unit gas torque (the paper's Fig. 21): magnitude, phase, and a zoom on idle ± 5 Hz.

    Parameters
    ----------
    frequency_hz : (n,) array
        Frequencies (Hz).
    curves : dict
        ``{name: complex FRF (n,)}`` in (m/s²)/(N·m); ``"baseline"`` is drawn as "present", and ``"variant"``
        keeps its short name with ``variant_label`` (its overrides) in a note below the axes.
    idle_hz : float
        The idle frequency, marked in every panel.
    variant_label : str
        Text describing the variant (the command line's overrides).
    db : bool
        Magnitude in dB re 1 (µm/s²)/(N·m) (default); otherwise a log axis in (m/s²)/(N·m).
    phase : bool
        Add the phase panels (deg).
    zoom_hz : float or None
        Half-width (Hz) of the panel zoomed on the idle frequency, where a 1 dB design change is visible;
        None leaves it out.
    ax : matplotlib Axes, optional
        Draw the full-band magnitude alone into ``ax`` (no phase, no zoom, no note); its figure is returned.

    Returns
    -------
    matplotlib.figure.Figure
        ``fig.axes[0]`` is the full-band magnitude; the curves are its first lines, in ``curves`` order.
    """
    own = ax is None
    if own:
        plt = _pyplot()
        zoom = zoom_hz is not None
        rows, cols = (2 if phase else 1), (3 if zoom else 2)
        fig = plt.figure(figsize=(10 if zoom else 8, 6.2 if phase else 4.2), layout="constrained")
        gs = fig.add_gridspec(rows, cols, height_ratios=[3, 2] if phase else [1])
        ax = fig.add_subplot(gs[0, :2])
        ax_ph = fig.add_subplot(gs[1, :2], sharex=ax) if phase else None
        ax_z = fig.add_subplot(gs[0, 2]) if zoom else None
        ax_zph = fig.add_subplot(gs[1, 2], sharex=ax_z) if zoom and phase else None
    else:
        fig, phase, zoom, ax_ph, ax_z, ax_zph = ax.figure, False, False, None, None, None
    labels = {}
    for name, h in curves.items():
        label = DESIGN_LABELS.get(name, name)
        if len(label) > MAX_LEGEND_LABEL:
            label = label[:MAX_LEGEND_LABEL - 1] + "…"
        labels[name] = label
        lw = 1.6 if label == "present" else 1.2
        mag = _db(h) if db else np.abs(h)
        (line,) = (ax.plot if db else ax.semilogy)(frequency_hz, mag, label=label, lw=lw)
        style = {"color": line.get_color(), "lw": lw, "ls": line.get_linestyle()}
        if zoom:
            band = np.abs(frequency_hz - idle_hz) <= zoom_hz
            (ax_z.plot if db else ax_z.semilogy)(frequency_hz[band], mag[band], **style)
        if phase:
            ax_ph.plot(frequency_hz, np.degrees(np.angle(h)), **style)
            if zoom:
                ax_zph.plot(frequency_hz[band], np.degrees(np.angle(h[band])), **style)
    unit = "dB re 1 (µm/s²)/(N·m)" if db else "(m/s²)/(N·m)"
    ax.set_ylabel(f"seat accel. / gas torque ({unit})" if not db else f"seat accel. / gas torque\n({unit})")
    ax.set_xlim(frequency_hz[0], frequency_hz[-1])
    for a in (ax, ax_ph, ax_z, ax_zph):
        if a is not None:
            a.grid(True, which="both", alpha=0.3)
            _mark_idle(a, idle_hz, label=a in (ax, ax_z))
    if phase:
        ax_ph.set_ylabel("phase (deg)")
        ax_ph.set_yticks([-180, -90, 0, 90, 180])
        ax_ph.set_xlabel("frequency (Hz)")
        plt.setp(ax.get_xticklabels(), visible=False)
    else:
        ax.set_xlabel("frequency (Hz)")
    if zoom:
        ax_z.set_title(f"idle ± {shortest(zoom_hz)} Hz", fontsize=10)
        ax_z.set_xlim(idle_hz - zoom_hz, idle_hz + zoom_hz)
        (ax_zph or ax_z).set_xlabel("frequency (Hz)")
        if phase:
            ax_zph.set_yticks([-180, -90, 0, 90, 180])
            plt.setp(ax_z.get_xticklabels(), visible=False)
    if db:  # room below the curves for the legend, so that it covers no data
        lo, hi = min(np.min(line.get_ydata()) for line in ax.get_lines()[:len(curves)]), ax.get_ylim()[1]
        ax.set_ylim(lo - (0.12 + 0.07 * len(curves)) * (hi - lo), hi)
    ax.legend(loc="lower left", fontsize=9, framealpha=0.9)
    ax.set_title("Seat vertical acceleration per unit gas torque")
    if own and variant_label and "variant" in curves:
        fig.text(0.01, 0.0, "\n".join(textwrap.wrap(f"variant: {variant_label}", 130)), fontsize=8, va="bottom",
                 ha="left")
        fig.get_layout_engine().set(rect=(0, 0.05, 1, 0.95))
    return fig


def _shade_windows(ax, run, *, levels: bool) -> None:
    """Shade the FFT windows of ``run`` (the last two, compared for convergence, darker; green once converged);
    with ``levels``, name each window's level inside the top of ``ax``."""
    t, n_win = run.time, len(run.window_db)
    w = len(t) // n_win if n_win else len(t)
    start = len(t) - n_win * w
    for i, level in enumerate(run.window_db):
        t0, t1 = t[start + i * w], t[start + (i + 1) * w - 1] + run.dt
        last = i >= n_win - 2
        ax.axvspan(t0, t1, color="C2" if last and run.converged else "0.5", alpha=0.18 if last else 0.07, lw=0)
        if levels:
            ax.annotate(f"{fixed(level)} dB", xy=((t0 + t1) / 2, 1), xycoords=("data", "axes fraction"),
                        xytext=(0, -3), textcoords="offset points", ha="center", va="top", fontsize=8)


def _idle_time_panel(ax, run, level_reference: float, tolerance_db: float | None) -> None:
    """The seat acceleration against time with its FFT windows and their levels (the first panel of idle.png)."""
    ax.plot(run.time, run.seat_accel[:, 2], color="C3", lw=0.6)
    _shade_windows(ax, run, levels=True)
    state = "converged" if run.converged else "NOT converged"
    tol = f" within {shortest(tolerance_db)} dB" if tolerance_db is not None else ""
    ax.set_title(f"Idle run at {shortest(run.frequency_hz)} Hz: seat level {fixed(run.level_db)} dB re "
                 f"{shortest(level_reference * 1e6)} µm/s² ({state}{tol})\nFFT windows shaded with their levels; "
                 f"the last two, compared for convergence, {'green' if run.converged else 'darker'}", fontsize=10)
    ax.set_ylabel("seat vertical\nacceleration (m/s²)")


def idle_figure(run, level_reference: float, tolerance_db: float | None = None, max_hz: float = 100.0, *, ax=None):
    """The idle run at a glance: seat acceleration and gas torque against time, the seat spectrum in dB.

    Parameters
    ----------
    run : simulate.HarmonicRun
        The time-domain run; its FFT windows (``window_db``, equal lengths at the end of the run) are shaded,
        the last two (the pair that met the tolerance) darker, each labelled with its level.
    level_reference : float
        dB reference of the seat level (m/s²): 1e-6 for the model's ISO 1683 level.
    tolerance_db : float, optional
        The convergence tolerance, quoted in the title.
    max_hz : float
        Upper end of the spectrum (Hz).
    ax : matplotlib Axes, optional
        Draw only the first panel (the seat acceleration with its windows) into ``ax``; its figure is returned.
    """
    from ..dynamics import spectrum

    if ax is not None:
        _idle_time_panel(ax, run, level_reference, tolerance_db)
        ax.set_xlabel("time (s)")
        ax.set_xlim(0, run.time[-1] + run.dt)
        ax.grid(True, alpha=0.3)
        return ax.figure
    plt = _pyplot()
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(9, 8), layout="constrained",
                                     gridspec_kw={"height_ratios": [3, 2, 3]})
    t, z = run.time, run.seat_accel[:, 2]
    n_win = len(run.window_db)
    w = len(t) // n_win if n_win else len(t)
    _idle_time_panel(a1, run, level_reference, tolerance_db)
    a2.plot(t, run.drive, color="0.35", lw=0.6)
    _shade_windows(a2, run, levels=False)
    a2.set_ylabel("gas torque (N·m)")
    a2.set_xlabel("time (s)")
    for a in (a1, a2):
        a.set_xlim(0, t[-1] + run.dt)
        a.grid(True, alpha=0.3)
        a.margins(y=0.25)
    spec = spectrum.amplitude_spectrum(z[-w:], run.dt)
    band = spec.frequency_hz <= max_hz
    level = spectrum.level_db(np.maximum(spec.amplitude[band], 1e-300), level_reference)
    a3.plot(spec.frequency_hz[band], level, color="C0", lw=1.2, marker=".", ms=3)
    a3.set_ylim(max(level.max() - 100, level.min()) - 5, level.max() + 10)
    _mark_idle(a3, run.frequency_hz)
    a3.set_xlim(0, max_hz)
    a3.set_xlabel("frequency (Hz)")
    a3.set_ylabel(f"seat level\n(dB re {shortest(level_reference * 1e6)} µm/s² rms)")
    a3.set_title(f"Seat spectrum of the last window ({fixed(w * run.dt)} s, rectangular)", fontsize=10)
    a3.grid(True, alpha=0.3)
    return fig
