"""The calibration report in Markdown: the errors per table with their verdicts, the parameters, identifiability."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..util.numbers import shortest, signed, significant

__all__ = ["FIT_LINE", "render"]

#: How the line that states the fit's settings and cost starts (an appendix quotes a report from it on).
FIT_LINE = "The fit: calibration file"


def render(result) -> str:
    """The report of a :class:`~suv_mj.calibration.fit.CalibrationResult` (the first part of CALIBRATION.md)."""
    from .reproducibility import verdict

    c, targets = result.calibration, result.targets
    aims = [f"{t.label} (±{shortest(100 * t.tolerance)} %)" for t in targets.tables]
    if targets.extra is not None and targets.extra.weight > 0:
        aims.append(f"the {targets.extra.name} target (weight {shortest(targets.extra.weight)}, below)")
    lines = ["# Calibration report", "",
             f"What this is: the model's unpublished quantities (the {len(c.fitted)} fitted parameters of "
             f"{Path(c.source).name}) fitted by least squares to {', '.join(aims[:-1]) + ' and ' if len(aims) > 1 else ''}"
             f"{aims[-1]}. Every error below is a fitted target, not a prediction: ok means the fit meets its "
             "tolerance, MISSED that it does not; a mode marked (not fitted) is left out of the fit.", "",
             f"{FIT_LINE} {Path(c.source).name}; seed {c.seed}; "
             f"{len(result.starts)} starts; best cost {significant(result.cost, 4)} (costs of the starts: "
             f"{', '.join(significant(s, 3) for s in result.starts)})", ""]
    head = ["mode"] + [h for t in targets.tables for h in (f"{t.label} error", f"target {shortest(100 * t.tolerance)} %")]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for k in targets.modes:
        cells = [k]
        for t, err in zip(targets.tables, result.errors):
            if k not in t.hz:
                cells += ["", ""]
                continue
            cells += [f"{signed(100 * err[k])} %",
                      verdict(err[k], t.tolerance) + ("" if k not in t.excluded else " (not fitted)")]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "| parameter | prior | calibrated | bounds | unit |", "|---|---|---|---|---|"]
    for p, v in zip(c.fitted, result.x):
        flag = " (on a bound)" if p.name in result.on_bound else ""
        lines.append(f"| {p.name} | {shortest(p.prior)} | {significant(v, 4)}{flag} | "
                     f"[{shortest(p.lower)}, {shortest(p.upper)}] | {p.unit} |")
    sv = result.singular_values
    lines += ["", "Singular values of the Jacobian of the targeted log-frequency errors (in tolerance units, per "
              f"whole parameter range): {', '.join(significant(s, 3) for s in sv)}; "
              f"{int(np.sum(sv > 1))} combinations are confined by the data (value > 1).", "",
              f"Pinned by the data (weight > 0.5 in those combinations): {', '.join(result.pinned) or 'none'}.", "",
              f"Left free by the data (held by the prior): {', '.join(result.free) or 'none'}."]
    if result.extra and targets.extra is not None:
        lines += ["", targets.extra.describe(result.extra)]
    return "\n".join(lines) + "\n"
