"""Figures of the studies (matplotlib, no display): each takes a study result and returns a Figure.

Drawing only: every number is computed by the study modules. The FRF comparison reuses
:func:`suv_mj.analyses.plots.frf_figure`.
"""

from __future__ import annotations

import numpy as np
from ..util.numbers import signed

__all__ = [
    "added_mass_figure",
    "anova_figure",
    "optimize_figure",
    "parametric_figure",
    "paths_figure",
    "sensitivity_figure",
]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _short(key: str) -> str:
    return (
        key.replace(".stiffness", " k")
        .replace(".mass", " mass")
        .replace("intercooler", "IC")
        .replace("radiator", "rad")
    )


def added_mass_figure(result):
    """Seat level against the added block mass, radiator and intercooler (Fig. 18)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4), constrained_layout=True)
    for body, kg in result.added_kg.items():
        ax.plot(np.r_[0.0, kg], np.r_[result.baseline_db, result.levels_db[body]], "o-", label=body)
    ax.set_xlabel("added mass (kg)")
    ax.set_ylabel(f"seat level at {result.frequency_hz:g} Hz (dB re 1 µm/s²)")
    ax.set_title("Added-mass check (Fig. 18)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def parametric_figure(result):
    """One panel per variable: level against the ratio to present, 0.5–1.5 and the Table 4 bounds (Fig. 19)."""
    plt = _pyplot()
    p = len(result.keys)
    cols = 4
    rows = int(np.ceil(p / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.7 * rows), sharey=True, constrained_layout=True)
    for j, ax in enumerate(np.ravel(axes)):
        if j >= p:
            ax.axis("off")
            continue
        ax.plot(result.span_ratios, result.span_db[j], lw=1.6, label="0.5–1.5")
        ax.plot(result.bound_ratios[j], result.bound_db[j], "--", lw=1.2, label="Table 4 bounds")
        ax.axvspan(result.bound_ratios[j, 0], result.bound_ratios[j, -1], color="0.9", zorder=0)
        ax.axhline(result.baseline_db, color="0.5", lw=0.8)
        ax.set_title(result.keys[j], fontsize=9)
        ax.grid(True, alpha=0.3)
        if j % cols == 0:
            ax.set_ylabel("seat level (dB)")
        if j >= p - cols:
            ax.set_xlabel("ratio to present")
    np.ravel(axes)[0].legend(fontsize=8)
    fig.suptitle(f"One-at-a-time study at {result.frequency_hz:g} Hz (Fig. 19)")
    return fig


def _bars(ax, labels, series: dict, ylabel: str):
    x = np.arange(len(labels))
    w = 0.8 / len(series)
    for i, (name, v) in enumerate(series.items()):
        ax.bar(x + (i - (len(series) - 1) / 2) * w, v, w, label=name)
    ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)


def anova_figure(result):
    """ANOVA share of each variable, L27 and full factorial side by side (Fig. 20)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2), constrained_layout=True)
    order = list(result.factorial_anova.ranking)
    idx = [result.keys.index(k) for k in order]
    labels = [_short(k) for k in order] + ["interactions + error"]
    _bars(
        ax,
        labels,
        {
            "L27": np.r_[result.l27_anova.share_percent[idx], result.l27_anova.residual_percent],
            "full 3^8": np.r_[result.factorial_anova.share_percent[idx], result.factorial_anova.residual_percent],
        },
        "share of the variance (%)",
    )
    ax.set_title(f"ANOVA of the seat level at {result.frequency_hz:g} Hz (Fig. 20)")
    return fig


def sensitivity_figure(result):
    """ANOVA shares beside Sobol' first-order and total indices (scaled to %)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2), constrained_layout=True)
    s = result.sobol
    idx = [s.names.index(k) for k in result.ranking]
    _bars(
        ax,
        [_short(k) for k in result.ranking],
        {
            "ANOVA share (%)": [result.shares[k] for k in result.ranking],
            "Sobol S1 (×100)": 100 * s.S1[idx],
            "Sobol ST (×100)": 100 * s.ST[idx],
        },
        "%",
    )
    ax.set_title("Sensitivity over Table 4's box: ANOVA of 3^8 and Sobol' indices")
    return fig


def optimize_figure(result):
    """Seat FRF of the present design, our optimum and the paper's optimum (Fig. 21)."""
    from ..analyses.plots import frf_figure

    curves = {
        "present": result.frf["present"],
        f"optimum ({signed(result.delta_db)} dB)": result.frf["optimum"],
        f"paper's optimum ({signed(result.paper_db - result.baseline_db)} dB)": result.frf["paper"],
    }
    fig = frf_figure(result.frf_hz, curves, result.frequency_hz)
    fig.axes[0].set_title("Present vs optimal design (Fig. 21)")
    return fig


def paths_figure(result):
    """Each path's contribution along the total (% of it) per design, and each connector's force."""
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.4), constrained_layout=True)
    rank = {"present": 0, "optimum": 1, "paper": 2}  # the order of the tables: present, optimum, paper
    designs = sorted(result.designs, key=lambda d: rank.get(d.name, 3))
    groups = list(result.designs[0].groups())
    _bars(
        a1,
        groups,
        {d.name: [d.share_percent(d.groups()[g]) for g in groups] for d in designs},
        "contribution along the seat response (%)",
    )
    a1.axhline(0, color="0.3", lw=0.8)
    a1.set_title(f"Transfer paths at {result.frequency_hz:g} Hz")
    labels = [f"{p.connector}.{p.instance}" for p in result.designs[0].paths]
    _bars(
        a2,
        [_short(x) for x in labels],
        {d.name: [abs(p.force) for p in d.paths] for d in designs},
        "connector force amplitude (N)",
    )
    a2.set_yscale("log")
    a2.set_title("Forces into the floor")
    return fig
