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
