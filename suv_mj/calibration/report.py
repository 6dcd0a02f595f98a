"""The calibration report in Markdown: the errors per table with their verdicts, the parameters, identifiability."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..util.numbers import shortest, signed, significant

__all__ = ["render"]


def render(result) -> str:
    """The report of a :class:`~suv_mj.calibration.fit.CalibrationResult` (the first part of CALIBRATION.md)."""
    from .reproducibility import verdict

    c, targets = result.calibration, result.targets
    lines = ["# Calibration report", "", f"calibration file: {Path(c.source).name}; seed {c.seed}; "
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
