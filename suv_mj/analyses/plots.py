"""Figures of the analyses (matplotlib, never a backend switch: :mod:`suv_mj.util.figures`): computing stays in the
analysis modules, drawing is here; every PNG is written by :func:`suv_mj.util.figures.save_figure`."""

from __future__ import annotations

import textwrap

import numpy as np

from ..dynamics.spectrum import db_ratio
from ..util.figures import save_figure
from ..util.numbers import fixed, shortest

__all__ = ["DESIGN_LABELS", "FRF_REFERENCE", "MAX_LEGEND_LABEL", "frf_figure", "idle_figure", "mark_modes",
           "save_figure", "second_harmonic", "spread_labels", "variant_legend"]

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


def spread_labels(x: np.ndarray, gap: float, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """Positions for labels wanted at ``x`` (any order) that keep at least ``gap`` between neighbours inside
    [``lo``, ``hi``], each moved as little as this greedy pass allows (labels too many to fit are packed at ``gap``
    from ``lo``)."""
    x = np.asarray(x, float)
    order = np.argsort(x, kind="stable")
    y = np.clip(x[order], lo, hi)
    for i in range(1, len(y)):
        y[i] = max(y[i], y[i - 1] + gap)
    if len(y) and y[-1] > hi:  # pushed past the end: pack from the end backwards, then from the start
        y[-1] = hi
        for i in range(len(y) - 2, -1, -1):
            y[i] = min(y[i], y[i + 1] - gap)
        if y[0] < lo:
            y = lo + gap * np.arange(len(y))
    out = np.empty_like(y)
    out[order] = y
    return out


def mark_modes(ax, strip, modes, *, gap_in: float = 0.17, others=()) -> None:
    """Natural frequencies as dotted lines in ``ax`` and named in ``strip`` (an axes above ``ax`` sharing its x):
    each name stands at its frequency or, where names would touch, beside it with a leader line to it.

    ``modes``: (name, frequency in Hz) pairs; ``others``: (design name, colour, frequencies) of other designs'
    modes, drawn as small triangles at the strip's foot and named in the strip's label; ``gap_in``: the least
    distance between names (inches).
    """
    lo, hi = ax.get_xlim()
    shown = [(n, f) for n, f in modes if lo <= f <= hi]
    for _, f in shown:
        ax.axvline(f, color="0.55", ls=":", lw=0.8)
    width_in = ax.get_position().width * ax.figure.get_figwidth()
    frac = np.array([(f - lo) / (hi - lo) for _, f in shown])
    at = spread_labels(frac, gap_in / width_in, 0.01, 0.99)
    for (name, f), x, x0 in zip(shown, at, frac):
        strip.annotate(name, xy=(x0, 0.0), xycoords="axes fraction", xytext=(x, 0.1 + 0.07 * len(others)), textcoords="axes fraction",
                       rotation=90, ha="center", va="bottom", fontsize=7,
                       arrowprops={"arrowstyle": "-", "color": "0.5", "lw": 0.6, "shrinkA": 0, "shrinkB": 0})
    for k, (_, colour, freqs) in enumerate(others):  # one row of triangles per design, so that none hides another
        inside = [f for f in freqs if lo <= f <= hi]
        strip.plot(inside, np.full(len(inside), 0.05 + 0.07 * k), "^", color=colour, ms=4, transform=strip.get_xaxis_transform(),
                   clip_on=False)
    strip.set_ylim(0, 1)
    strip.set_yticks([])
    for side in ("top", "right", "left"):
        strip.spines[side].set_visible(False)
    strip.tick_params(axis="x", labelbottom=False, length=0)
    strip.set_ylabel("modes" + ("\n(▲: " + ", ".join(n for n, _, _ in others) + ")" if others else ""),
                     fontsize=8, rotation=0, ha="right", va="center")


def variant_legend(label: str) -> str:
    """A variant's legend entry from its overrides: ``--scale K=F`` as "K ×F", ``--set K=V`` as "K = V",
    shortened with "…" past :data:`MAX_LEGEND_LABEL` characters (the full text goes in the note below)."""
    parts = []
    for op, text in (w.split(" ", 1) for w in _split_overrides(label)):
        key, _, value = text.partition("=")
        parts.append(f"{key} ×{value}" if op == "--scale" else f"{key} = {value.strip(chr(39)).strip(chr(34))}")
    text = "; ".join(parts) or label or "variant"
    return text if len(text) <= MAX_LEGEND_LABEL else text[:MAX_LEGEND_LABEL - 1] + "…"


def _split_overrides(label: str) -> list[str]:
    """``"--scale a=1 --set b='2 N'"`` → ``["--scale a=1", "--set b='2 N'"]`` (an option and its value each)."""
    import re

    return [m.strip() for m in re.findall(r"--(?:set|scale) .*?(?= --(?:set|scale) |$)", label.strip())]


def _db(h: np.ndarray) -> np.ndarray:
    """|h| in dB re :data:`FRF_REFERENCE` (a zero drawn at −6000 dB instead of −inf)."""
    return db_ratio(np.maximum(np.abs(h), 1e-300), FRF_REFERENCE)


def frf_figure(frequency_hz: np.ndarray, curves: dict, idle_hz: float, variant_label: str = "", *,
               db: bool = True, phase: bool = True, zoom_hz: float | None = 5.0, ax=None, modes: dict | None = None):
    """Seat acceleration per unit gas torque (the paper's Fig. 21): magnitude, phase, and a zoom on idle ± 5 Hz.

    Parameters
    ----------
    frequency_hz : (n,) array
        Frequencies (Hz).
    curves : dict
        ``{name: complex FRF (n,)}`` in (m/s²)/(N·m); ``"baseline"`` is drawn as "present", and ``"variant"``
        is labelled with what changed (:func:`variant_legend`), its overrides in full in a note below the axes.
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
        Draw the full-band magnitude alone into ``ax`` (no phase, no zoom, no note, no mode names); its figure
        is returned.
    modes : dict, optional
        ``{curve name: [(mode id, frequency in Hz), ...]}``: the first curve's modes are dotted lines named in a
        strip above the magnitude (and the zoom); the others' are triangles in their curve's colour.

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
        strip = 1 if modes else 0
        fig = plt.figure(figsize=(10 if zoom else 8, (6.2 if phase else 4.2) + 1.5 * strip), layout="constrained")
        gs = fig.add_gridspec(rows + strip, cols, height_ratios=([1.5] * strip) + ([3.1, 2.1] if phase else [4.2]))
        ax = fig.add_subplot(gs[strip, :2])
        ax_ph = fig.add_subplot(gs[strip + 1, :2], sharex=ax) if phase else None
        ax_z = fig.add_subplot(gs[strip, 2]) if zoom else None
        ax_zph = fig.add_subplot(gs[strip + 1, 2], sharex=ax_z) if zoom and phase else None
    else:
        fig, phase, zoom, ax_ph, ax_z, ax_zph = ax.figure, False, False, None, None, None
    labels = {}
    for name, h in curves.items():
        label = variant_legend(variant_label) if name == "variant" and variant_label else DESIGN_LABELS.get(name, name)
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
        ax.tick_params(axis="x", labelbottom=False)  # (not setp on get_xticklabels: that places the ticks now)
    else:
        ax.set_xlabel("frequency (Hz)")
    if zoom:
        ax_z.set_title(f"idle ± {shortest(zoom_hz)} Hz", fontsize=10)
        ax_z.set_xlim(idle_hz - zoom_hz, idle_hz + zoom_hz)
        (ax_zph or ax_z).set_xlabel("frequency (Hz)")
        if phase:
            ax_zph.set_yticks([-180, -90, 0, 90, 180])
            ax_z.tick_params(axis="x", labelbottom=False)
    if db:  # room below the curves for the legend, so that it covers no data
        lo, hi = min(np.min(line.get_ydata()) for line in ax.get_lines()[:len(curves)]), ax.get_ylim()[1]
        ax.set_ylim(lo - (0.12 + 0.07 * len(curves)) * (hi - lo), hi)
    ax.legend(loc="lower left", fontsize=9, framealpha=0.9)
    ax.set_title("Seat vertical acceleration per unit gas torque")
    if own and modes:
        first, *rest = list(modes)
        colours = {name: line.get_color() for name, line in zip(curves, ax.get_lines())}
        others = [(n if n == "variant" else labels.get(n, n).split(" (")[0], colours.get(n, "0.3"),
                   [f for _, f in modes[n]]) for n in rest]
        for a in (ax, ax_z):
            if a is not None:
                s = fig.add_subplot(gs[0, :2] if a is ax else gs[0, 2], sharex=a)
                mark_modes(a, s, modes[first], others=others)
                if a is ax_z:
                    s.set_ylabel("")
        ax.set_title("")
        fig.axes[-2 if zoom else -1].set_title("Seat vertical acceleration per unit gas torque; natural frequencies "
                                               f"of the {labels.get(first, first)} design named", fontsize=10)
        if zoom:
            fig.axes[-1].set_title(ax_z.get_title(), fontsize=10)
            ax_z.set_title("")
    if own and variant_label and "variant" in curves:
        fig.text(0.01, 0.0, "\n".join(textwrap.wrap(f"variant: {variant_label}", 130)), fontsize=8, va="bottom",
                 ha="left")
        fig.get_layout_engine().set(rect=(0, 0.05, 1, 0.95))
    return fig


def second_harmonic(frequency_hz: np.ndarray, level_db: np.ndarray, idle_hz: float,
                    stands_out_db: float = 6.0) -> tuple[int, float] | None:
    """The spectrum's line at twice the idle frequency, where it stands ``stands_out_db`` above its neighbours:
    (index, dB below the idle line), else None. The time domain has it and the linear model has not: MuJoCo's exact
    kinematics (finite rotations, tendon lengths) make the response slightly nonlinear, and its second harmonic
    grows as the square of the motion (README, The recording); idle.png and the recording name it."""
    if 2 * idle_hz > frequency_hz[-1]:
        return None
    k = int(np.argmin(np.abs(frequency_hz - 2 * idle_hz)))
    near = np.r_[level_db[max(0, k - 4):max(0, k - 1)], level_db[k + 2:k + 5]]
    if not len(near) or level_db[k] < np.median(near) + stands_out_db:
        return None
    idle = int(np.argmin(np.abs(frequency_hz - idle_hz)))
    return k, float(level_db[idle] - level_db[k])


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
    harmonic = second_harmonic(spec.frequency_hz[band], level, run.frequency_hz)
    if harmonic is not None:  # the time domain's own line at 2 × idle: named, so that it is not taken for a mode
        k, below = harmonic
        a3.annotate(f"2 × idle, {fixed(below, 0)} dB below it:\nthe exact kinematics' nonlinearity",
                    xy=(spec.frequency_hz[band][k], level[k]), xytext=(8, 6), textcoords="offset points",
                    fontsize=7, color="C1", ha="left", va="bottom")
    a3.set_xlim(0, max_hz)
    a3.set_xlabel("frequency (Hz)")
    a3.set_ylabel(f"seat level\n(dB re {shortest(level_reference * 1e6)} µm/s² rms)")
    a3.set_title(f"Seat spectrum of the last window ({fixed(w * run.dt)} s, rectangular)", fontsize=10)
    a3.grid(True, alpha=0.3)
    return fig
