"""Figures (matplotlib, no display needed): computing stays in the analysis modules, drawing is here."""

from __future__ import annotations

import numpy as np

__all__ = ["frf_figure"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def frf_figure(frequency_hz: np.ndarray, curves: dict, idle_hz: float, variant_label: str = ""):
    """Seat acceleration per unit gas torque on a log axis, the idle frequency marked (the paper's Fig. 21 style)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for name, h in curves.items():
        label = f"variant ({variant_label})" if name == "variant" and variant_label else name
        ax.semilogy(frequency_hz, np.abs(h), label=label, lw=1.6 if name == "baseline" else 1.2)
    ax.axvline(idle_hz, color="0.3", ls="--", lw=1)
    ax.text(idle_hz, ax.get_ylim()[1], f" idle {idle_hz:g} Hz", va="top", ha="left", fontsize=9)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("seat vertical acceleration / gas torque ((m/s²)/(N·m))")
    ax.set_xlim(frequency_hz[0], frequency_hz[-1])
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return fig


def uncertainty_figure(result):
    """Histograms of the predictions over the admitted geometries (``calibrate.UncertaintyResult``)."""
    plt = _pyplot()
    panels = [("seat level at 27.7 Hz (dB)", result.seat_level_db),
              ("paper optimum: level change (dB)", result.paper_optimum_delta_db),
              *((f"{k} (Hz)", v) for k, v in result.untabulated_hz.items())]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.2), constrained_layout=True)
    for ax, (label, v) in zip(np.atleast_1d(axes), panels):
        ax.hist(v, bins=max(5, min(30, len(v) // 4)), color="0.45")
        ax.axvline(np.median(v), color="C3", lw=1.2)
        ax.set_xlabel(label)
    np.atleast_1d(axes)[0].set_ylabel("admitted geometries")
    fig.suptitle(f"Spread over {len(result.seat_level_db)} geometries that meet the calibration targets")
    return fig
