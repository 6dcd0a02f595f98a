"""The reproduction report's pictures of the model itself: the idle-speed band, the mode shapes, the ODS, a MAC
matrix and the calibration spread.

:func:`figure_data` computes what each figure draws, rounded as the report prints numbers; it is cheap and runs in
the quick rendering too, so that ``reports/figures.json`` (:func:`data_text`) can be compared with what the model
gives today, number by number, where comparing PNG bytes would fail on another machine's fonts or BLAS.
:func:`figures` draws them from the same inputs, :func:`sections` embeds them with a caption each. Any vehicle:
bodies, modes and design variables come from the model and its studies; the paper's optimum appears only where the
model is the paper's vehicle (:func:`suv_mj.paper.vehicle.paper_optimum`).
"""

from __future__ import annotations

import json
from typing import Mapping

import numpy as np

from ..util.numbers import fixed, shortest

__all__ = ["AUTOMAC_LIMIT", "DATA_NAME", "BAND_RPM", "data_text", "figure_data", "figures", "inseparable", "sections"]

DATA_NAME = "figures.json"  #: the committed data of the figures, beside REPRODUCTION.md
BAND_RPM = (780.0, 880.0)  #: the idle-speed band the report marks (rpm)
#: Two modes whose shapes at the measurement points have an AutoMAC above this cannot be told apart by those points:
#: a MAC between designs (or against a test) may pair either with either. A well-placed point set keeps the
#: off-diagonal AutoMAC near 0.1; above 0.5 a shape is more like the other mode than unlike it.
AUTOMAC_LIMIT = 0.5


def _round(values, digits: int) -> list:
    """Floats as the report prints them (``digits`` decimals, never −0), so another BLAS changes the last digit at
    most."""
    return [float(fixed(v, digits)) for v in np.ravel(values)]


def _unit_shape(v: np.ndarray) -> np.ndarray:
    """``v`` over its largest magnitude, its largest component positive: a shape independent of an eigensolver's
    sign and scale."""
    k = int(np.argmax(np.abs(v)))
    return v / v[k] if v[k] != 0 else v


def figure_data(r) -> dict:
    """What the report's figures draw, from the report's results ``r`` (:mod:`suv_mj.paper.report`): JSON-ready.

    ``band``: seat level (dB) against engine speed of the present design, our optimum and (on the paper's vehicle)
    the paper's optimum; ``modes``: frequencies (Hz) and unit shapes per coordinate; ``ods``: the deflection at the
    instant of largest motion (unit shape), the largest point motion over the cycle (µm) and the magnification it is
    drawn with; ``mac``: the modes of the present
    design against those of the paper's optimum (or our optimum) at the measurement points; ``spread``: the
    calibration's spread of each prediction (median, 5 %, 95 %).
    """
    from ..analyses.context import AnalysisContext
    from ..dynamics import linear
    from ..analyses.mode_export import mode_shapes
    from ..studies import robust
    from ..studies.design import DesignSpace
    from ..util.mac import mac

    m, o = r.model, r.optimum
    space = DesignSpace(o.keys, o.present, o.lower, o.upper)
    designs = {"present": np.ones(len(o.keys)), "our optimum": np.asarray(o.optimum_ratios)}
    if o.reference is not None:
        designs[o.reference.label] = np.asarray(o.reference_ratios)
    rpm = np.linspace(*robust.SWEEP_RPM[:2], robust.SWEEP_RPM[2])
    levels = linear.seat_level(r.ps.model, r.ps.stacked_system(space.keys, space.values(np.vstack(list(designs.values())))),
                               rpm=rpm)[0]
    ctx = AnalysisContext(m, r.sys)
    shapes = mode_shapes(m, context=ctx)
    other_name = o.reference.label if o.reference is not None else "our optimum"
    other = m.with_params(o.values(o.reference.name if o.reference is not None else "optimum"))
    other_shapes = mode_shapes(other)
    u0 = shapes.displacements.reshape(len(shapes.ids), -1).T
    u1 = other_shapes.displacements.reshape(len(other_shapes.ids), -1).T
    auto = mac(u0, u0)
    n = len(shapes.ids)
    close = [[shapes.ids[i], shapes.ids[j], float(fixed(auto[i, j], 3))] for i in range(n) for j in range(i + 1, n)
             if auto[i, j] > AUTOMAC_LIMIT]
    q = r.ods.shape()
    spread = r.spread  # the report's own calibration spread: the headline and the design-claim table use it too
    rows = spread.rows()
    return {
        "band": {"rpm": _round(rpm, 1), "band_rpm": list(BAND_RPM), "idle_rpm": float(m.excitation.rpm),
                 "levels_db": {name: _round(y, 2) for name, y in zip(designs, levels)}},
        "modes": {"ids": list(shapes.ids), "frequency_hz": _round(shapes.frequency_hz, 3),
                  "coordinates": list(shapes.coordinates),
                  "shapes": [_round(_unit_shape(shapes.shapes[:, k]), 4) for k in range(len(shapes.ids))]},
        "ods": {"frequency_hz": float(r.ods.frequency_hz), "peak_um": float(fixed(r.ods.peak_motion_m() * 1e6, 3)),
                "magnification": float(fixed(r.ods.magnification(), 1)), "shape": _round(_unit_shape(q), 4)},
        "mac": {"rows": list(shapes.ids), "columns": list(other_shapes.ids), "against": other_name,
                "rows_hz": _round(shapes.frequency_hz, 2), "columns_hz": _round(other_shapes.frequency_hz, 2),
                "mac": [_round(row, 3) for row in mac(u0, u1)],
                "automac_limit": AUTOMAC_LIMIT, "inseparable": sorted(close, key=lambda c: -c[2])},
        "spread": {"samples": len(spread),
                   "predictions": [{"label": row["label"], "unit": row["unit"],
                                    "model": None if row["model"] is None else float(fixed(row["model"], 3)),
                                    "lowest": float(fixed(row["lowest"], 3)), "highest": float(fixed(row["highest"], 3)),
                                    "below_model": row["below"]} for row in rows]},
        "_samples": {label: np.asarray(v) for label, v, _ in spread._rows()},  # drawn, not written (see data_text)
        "_shapes": shapes, "_ods": r.ods,
    }


def inseparable(data: Mapping) -> dict[str, list[tuple[str, float]]]:
    """Each present mode the measurement points cannot separate from others: mode id → [(other id, AutoMAC)]."""
    out: dict[str, list[tuple[str, float]]] = {}
    for a, b, v in data["mac"]["inseparable"]:
        out.setdefault(a, []).append((b, v))
        out.setdefault(b, []).append((a, v))
    return out


def data_text(data: Mapping) -> str:
    """``figures.json``: the figures' data without the drawn-only parts (one number a line)."""
    return json.dumps({k: v for k, v in data.items() if not k.startswith("_")}, indent=1, ensure_ascii=False) + "\n"


# ------------------------------------------------------------------------------------------ drawing
def _band_figure(d: Mapping):
    from ..util.figures import pyplot

    b = d["band"]
    fig, ax = pyplot().subplots(figsize=(10, 4.8), layout="constrained")
    lo, hi = b["band_rpm"]
    ax.axvspan(lo, hi, color="0.9", label=f"idle band {shortest(lo)}–{shortest(hi)} rpm")
    ax.axvline(b["idle_rpm"], color="0.3", ls="--", lw=1, label=f"idle {shortest(b['idle_rpm'])} rpm")
    styles = {"present": {"color": "k", "lw": 1.8}, "our optimum": {"color": "C0", "lw": 1.4}}
    for n, (name, y) in enumerate(b["levels_db"].items()):
        ax.plot(b["rpm"], y, label=name, **styles.get(name, {"color": f"C{n + 1}", "lw": 1.4, "ls": "-."}))
    ax.set_xlim(b["rpm"][0], b["rpm"][-1])
    ax.set_xlabel("engine speed (rpm)")
    ax.set_ylabel("seat level (dB re 1 µm/s²)")
    ax.grid(True, alpha=0.3)
    ax.set_title("Seat level over engine speed: the idle band and 830 rpm marked", fontsize=10)
    fig.legend(loc="outside right upper", fontsize=8)
    return fig


def _modes_figure(d: Mapping):
    from ..analyses.shape_views import display_scale, draw_view
    from ..util.figures import pyplot

    shapes = d["_shapes"]
    n = len(shapes.ids)
    cols = 4
    rows = -(-n // cols)
    fig, axes = pyplot().subplots(rows, cols, figsize=(12, 2.7 * rows), layout="constrained")
    for k, ax in enumerate(np.ravel(axes)):
        if k >= n:
            ax.set_visible(False)
            continue
        q = shapes.shapes[:, k]
        draw_view(ax, shapes.geometry, q, display_scale(shapes.geometry, q), "iso")
        ax.set_title(f"{shapes.ids[k]}  {fixed(shapes.frequency_hz[k])} Hz", fontsize=9)
    fig.suptitle(f"Mode shapes, isometric view (front right, above); grey: rest, largest point motion drawn "
                 f"{fixed(shapes.geometry.amplitude * 1e3, 0)} mm", fontsize=10)
    fig.legend(*np.ravel(axes)[0].get_legend_handles_labels(), loc="outside lower center", ncols=4, fontsize=8)
    return fig


def _mac_figure(d: Mapping):
    from ..util.figures import pyplot

    c = d["mac"]
    a = np.array(c["mac"])
    fig, ax = pyplot().subplots(figsize=(8.5, 7.5), layout="constrained")
    img = ax.imshow(a, vmin=0, vmax=1, cmap="Greys")
    fig.colorbar(img, ax=ax, label="MAC", shrink=0.8)
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if a[i, j] >= 0.1:
                ax.text(j, i, fixed(a[i, j], 2), ha="center", va="center", fontsize=6,
                        color="w" if a[i, j] > 0.6 else "k")
    ax.set_xticks(range(a.shape[1]), [f"{i} {fixed(f, 1)}" for i, f in zip(c["columns"], c["columns_hz"])],
                  rotation=90, fontsize=7)
    close = inseparable(d)
    ax.set_yticks(range(a.shape[0]), [f"{'* ' if i in close else ''}{i} {fixed(f, 1)}"
                                      for i, f in zip(c["rows"], c["rows_hz"])], fontsize=7)
    for label in ax.get_yticklabels():
        if label.get_text().startswith("* "):
            label.set_color("C3")
    ax.set_xlabel(f"{c['against']} (Hz)")
    ax.set_ylabel("present design (Hz)")
    ax.set_title(f"MAC at the measurement points: the present design's modes (rows)\nagainst those of "
                 f"{c['against']} (columns)", fontsize=10)
    pairs = "\n".join(f"{x} and {y} (AutoMAC {fixed(v, 2)})" for x, y, v in c["inseparable"]) or "none"
    fig.suptitle(f"* the points cannot separate (AutoMAC above {shortest(c['automac_limit'])}):\n{pairs}",
                 fontsize=8, color="C3", x=0.02, ha="left")
    return fig


def _spread_figure(d: Mapping):
    from matplotlib.ticker import MaxNLocator

    from ..util.figures import pyplot

    s, samples = d["spread"], d["_samples"]
    n = len(s["predictions"])
    cols = 3
    rows = -(-n // cols)
    fig, axes = pyplot().subplots(rows, cols, figsize=(11, 3.0 * rows), layout="constrained")
    for ax, p in zip(np.ravel(axes), s["predictions"]):
        v = samples[p["label"]]
        ax.hist(v, bins=max(5, min(30, len(v) // 4)), color="0.45", label="other geometries")
        if p["model"] is not None:  # the default model itself, where the walk started
            ax.axvline(p["model"], color="C3", lw=1.6, ls="--", label="the default model")
        ax.set_xlabel(f"{p['label']} ({p['unit']})", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        where = ("" if p["model"] is None else
                 f"default {fixed(p['model'], 2)}, {p['below_model']} of {len(v)} below it; ")
        ax.set_title(f"{where}range {fixed(p['lowest'], 2)} to {fixed(p['highest'], 2)}", fontsize=8)
    for ax in np.ravel(axes)[n:]:
        ax.set_visible(False)
    np.ravel(axes)[0].set_ylabel("geometries", fontsize=8)
    fig.suptitle(f"The default model (dashed) beside {s['samples']} other geometries that fit the tables as well\n"
                 "(a bounded random walk from it, correlated steps: suv-mj calibrate --uncertainty)", fontsize=10)
    fig.legend(*np.ravel(axes)[0].get_legend_handles_labels(), loc="outside lower center", ncols=2, fontsize=8)
    return fig


#: Each figure: file name, drawing function, title, caption.
_FIGURES = (
    ("band.png", _band_figure, "The idle-speed band",
     "Seat level against engine speed (frequency domain, 1 rpm steps, gas torque held constant) for the present "
     "design and the optima; the idle band shaded, the idle speed dashed."),
    ("mode_shapes.png", _modes_figure, "Mode shapes",
     "Every mode of the present design in the isometric view, so that roll and torsion show "
     "(`suv-mj modes --out DIR` draws each in side, top, front and isometric views)."),
    ("ods_shape.png", lambda d: d["_ods"].shape_plot(), "Operating deflection shape",
     "The steady response to the gas torque at the excitation frequency, at the instant of largest motion "
     "(`suv-mj ods --out DIR`)."),
    ("mac.png", _mac_figure, "MAC matrix",
     "The present design's modes against those of the paper's optimum (Table 4's ratios; our optimum on another "
     "vehicle) at the measurement points: which modes the optimum keeps, moves or mixes. Rows marked * (red) are modes "
     "the measurement points cannot separate from another (their shapes' AutoMAC at the points above the limit in "
     "the figure, listed beneath it): a MAC of such a row may pair it with either mode, so its column match says "
     "nothing about which one moved (Table 5 flags them too)."),
    ("calibration_spread.png", _spread_figure, "Calibration spread",
     "The default model's predictions (dashed) beside those of the other geometries that fit the tables as well "
     "(the table in the design-claim section): how far the tables pin each number, and where the default, fitted "
     "to the design claim too, sits among them."),
)


def figures(data: Mapping) -> dict:
    """The figures, file name → matplotlib Figure, drawn from :func:`figure_data`."""
    return {name: draw(data) for name, draw, _, _ in _FIGURES}


def sections(section_type, figure_section) -> list:
    """The report's sections that embed the figures: a heading, then each figure with its caption.

    ``section_type`` and ``figure_section`` are :class:`suv_mj.paper.report.Section` and its figure helper
    (passed in, so this module does not import the report it is part of).
    """
    out = [section_type("pictures", "## Pictures of the model\n\nGenerated with the report "
                        f"(their data in [{DATA_NAME}]({DATA_NAME}), which a test compares with the model).",
                        quick=False)]
    for name, _, title, caption in _FIGURES:
        out.append(figure_section(name.removesuffix(".png") + "_fig", title, name, caption))
    return out
