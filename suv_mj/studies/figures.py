"""Figures of the studies: each takes a study result (and optionally an axes) and returns its Figure.

Drawing only: every number is computed by the study modules. Axes come from :mod:`suv_mj.util.figures`, which
never switches a user's backend; given ``ax``, a figure of one panel draws into it (a figure of several panels
draws its main panel there). The FRF comparison reuses :func:`suv_mj.analyses.plots.frf_figure`.
"""

from __future__ import annotations

import numpy as np

from ..util.figures import subplots
from ..util.numbers import fixed, signed
from ._common import level_name

__all__ = [
    "added_mass_figure",
    "anova_figure",
    "optimize_figure",
    "parametric_figure",
    "paths_figure",
    "robust_figure",
    "sensitivity_figure",
    "whatif_batch_figure",
    "whatif_figure",
]


def _short(key: str) -> str:
    return key.replace(".stiffness", " k").replace(".damping", " c").replace(".mass", " mass")


def _level_label(result) -> str:
    return f"{level_name(getattr(result, 'objective', 'seat'))} at {result.frequency_hz:g} Hz (dB re 1 µm/s²)"


def added_mass_figure(result, ax=None):
    """Level against the added block mass on each body of the model's blocks (Fig. 18)."""
    fig, ax = subplots(ax, figsize=(6.5, 4), constrained_layout=True)
    for body, kg in result.added_kg.items():
        ax.plot(np.r_[0.0, kg], np.r_[result.baseline_db, result.levels_db[body]], "o-", label=body)
    ax.set_xlabel("added mass (kg)")
    ax.set_ylabel(_level_label(result))
    ax.set_title("Added-mass check (Fig. 18)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def parametric_figure(result, ax=None):
    """One panel per variable: level against the ratio to present, 0.5–1.5 and the Table 4 bounds (Fig. 19).

    Given ``ax``, every variable's 0.5–1.5 sweep is drawn into it.
    """
    if ax is not None:
        fig, ax = subplots(ax)
        for j, k in enumerate(result.keys):
            ax.plot(result.span_ratios, result.span_db[j], lw=1.4, label=_short(k))
        ax.axhline(result.baseline_db, color="0.5", lw=0.8)
        ax.set_xlabel("ratio to present")
        ax.set_ylabel(_level_label(result))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        return fig
    p = len(result.keys)
    cols = 4
    rows = int(np.ceil(p / cols))
    fig, axes = subplots(None, nrows=rows, ncols=cols, figsize=(3.2 * cols, 2.7 * rows), sharey=True,
                         constrained_layout=True, squeeze=False)
    for j, a in enumerate(np.ravel(axes)):
        if j >= p:
            a.axis("off")
            continue
        a.plot(result.span_ratios, result.span_db[j], lw=1.6, label="0.5–1.5")
        a.plot(result.bound_ratios[j], result.bound_db[j], "--", lw=1.2, label="design bounds")
        a.axvspan(result.bound_ratios[j, 0], result.bound_ratios[j, -1], color="0.9", zorder=0)
        a.axhline(result.baseline_db, color="0.5", lw=0.8)
        a.set_title(result.keys[j], fontsize=9)
        a.grid(True, alpha=0.3)
        if j % cols == 0:
            a.set_ylabel(f"{level_name(result.objective)} (dB)")
        if j >= p - cols:
            a.set_xlabel("ratio to present")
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


def anova_figure(result, ax=None):
    """ANOVA share of each variable, L27 and full factorial side by side (Fig. 20)."""
    fig, ax = subplots(ax, figsize=(8, 4.2), constrained_layout=True)
    order = list(result.factorial_anova.ranking)
    idx = [result.keys.index(k) for k in order]
    labels = [_short(k) for k in order] + ["interactions + error"]
    _bars(
        ax,
        labels,
        {
            "L27": np.r_[result.l27_anova.share_percent[idx], result.l27_anova.residual_percent],
            f"full 3^{len(result.keys)}": np.r_[result.factorial_anova.share_percent[idx],
                                                result.factorial_anova.residual_percent],
        },
        "share of the variance (%)",
    )
    ax.set_title(f"ANOVA of the {level_name(result.objective)} at {result.frequency_hz:g} Hz (Fig. 20)")
    return fig


def sensitivity_figure(result, ax=None):
    """ANOVA shares beside Sobol' first-order and total indices (scaled to %)."""
    fig, ax = subplots(ax, figsize=(8, 4.2), constrained_layout=True)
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
    ax.set_title(f"Sensitivity of the {level_name(result.objective)}: ANOVA of 3^{len(result.keys)} and "
                 "Sobol' indices")
    return fig


def optimize_figure(result, ax=None):
    """FRF of the present design, our optimum and the reference design (the paper's optimum) at the objective
    (Fig. 21).

    Given ``ax``, the magnitudes (m/s² per N·m, log axis) are drawn into it.
    """
    curves = {
        "present": result.frf["present"],
        f"optimum ({signed(result.delta_db)} dB)": result.frf["optimum"],
    }
    if result.reference is not None:
        name = result.reference.short.removeprefix("the ")
        curves[f"{name} ({signed(result.reference_db - result.baseline_db)} dB)"] = result.frf[result.reference.name]
    if ax is not None:
        fig, ax = subplots(ax)
        for name, h in curves.items():
            ax.semilogy(result.frf_hz, np.abs(h), label=name)
        ax.axvline(result.frequency_hz, color="0.3", ls="--", lw=1)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"{level_name(result.objective).removesuffix(' level')} acceleration per gas torque "
                      "((m/s²)/(N·m))")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        return fig
    from ..analyses.plots import frf_figure

    # the present design's modes named above the curves, the other designs' as triangles in their colours
    keys = ["present", "optimum"] + ([result.reference.name] if result.reference is not None else [])
    modes = {label: sorted(result.modes_hz[k].items(), key=lambda t: t[1]) for label, k in zip(curves, keys)}
    fig = frf_figure(result.frf_hz, curves, result.frequency_hz, modes=modes)
    title = "Present vs optimal design (Fig. 21)"
    if result.objective != "seat":
        title += f": FRF at point {result.objective}"
    strip = [a for a in fig.axes if a.get_ylabel().startswith("modes")][0]  # the title stands above the names
    strip.set_title(title + "; natural frequencies of the present design named", fontsize=10)
    return fig


def robust_figure(result, ax=None):
    """Level against engine speed of the four designs of a robust optimum, the band shaded."""
    fig, ax = subplots(ax, figsize=(8, 4.5), constrained_layout=True)
    ax.axvspan(*result.band_rpm, color="0.9", label=f"band {result.band_rpm[0]:g}-{result.band_rpm[1]:g} rpm")
    names = {"present": "present", "nominal": "nominal optimum (idle)",
             "robust": f"robust optimum ({result.objective})"}
    ref = result.nominal.reference
    if ref is not None:
        names[ref.name] = ref.label.removeprefix("the ")
    for d, label in names.items():
        ax.plot(result.sweep_rpm, result.sweep_levels[d], lw=1.8 if d in ("present", "robust") else 1.2, label=label)
    ax.axvline(result.idle_rpm, color="0.3", ls="--", lw=1)
    ax.set_xlabel("engine speed (rpm)")
    ax.set_ylabel(f"{level_name(result.nominal.objective)} (dB re 1 µm/s²)")
    ax.set_xlim(result.sweep_rpm[0], result.sweep_rpm[-1])
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def paths_figure(result, ax=None):
    """Each path's contribution along the total (% of it) per design, and each connector's force.

    Given ``ax``, the contributions alone are drawn into it.
    """
    if ax is None:
        fig, (a1, a2) = subplots(None, ncols=2, figsize=(12, 4.4), constrained_layout=True)
    else:
        (fig, a1), a2 = subplots(ax), None
    rank = {"present": 0, "optimum": 1}  # the order of the tables: present, optimum, then the reference
    designs = sorted(result.designs, key=lambda d: rank.get(d.name, 3))
    groups = list(result.designs[0].groups())
    _bars(
        a1,
        groups,
        {d.name: [d.share_percent(d.groups()[g]) for g in groups] for d in designs},
        f"contribution along the {level_name(result.objective).removesuffix(' level')} response (%)",
    )
    a1.axhline(0, color="0.3", lw=0.8)
    a1.set_title(f"Transfer paths at {result.frequency_hz:g} Hz")
    if a2 is not None:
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


def whatif_figure(result, ax=None):
    """A what-if's mode shifts (Hz) by mode id, its level change in the title."""
    fig, ax = subplots(ax, figsize=(7, 4), constrained_layout=True)
    ids = [i for i, _, _ in result.modes]
    ax.bar(np.arange(len(ids)), [b - a for _, a, b in result.modes])
    ax.set_xticks(np.arange(len(ids)), ids, rotation=40, ha="right", fontsize=8)
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_ylabel("mode shift (Hz)")
    ax.grid(True, axis="y", alpha=0.3)
    ax.set_title(f"what-if {result.name}: seat level {signed(result.delta_db)} dB at {result.frequency_hz:g} Hz")
    return fig


def whatif_batch_figure(result, ax=None):
    """Each case's seat level change (dB) against the present design, in the cases' order."""
    fig, ax = subplots(ax, figsize=(8, 4), constrained_layout=True)
    delta = result.delta_db
    ax.plot(np.arange(1, len(delta) + 1), delta, "o" if len(delta) <= 200 else ",", ms=3)
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xlabel("case (row of the cases file)")
    ax.set_ylabel(f"seat level change ({result.domain} domain, dB)")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"{len(delta)} what-if cases against the present {fixed(result.baseline_db)} dB")
    return fig
