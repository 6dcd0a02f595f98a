"""The design guide printed with the studies: which variables matter, and where the part modes end up.

It is derived from results only — the ANOVA shares and main-effect means, the Sobol' ranking, the optimum's
values and modes, the transfer paths — never from numbers typed here; the idle frequency is the model's.
"""

from __future__ import annotations

import numpy as np

from ..dynamics.spectrum import level_db
from ..util.numbers import fixed, signed
from ._common import SEAT, level_name

__all__ = ["design_guide"]

_LEVELS = ("lower", "present", "upper")


def _side(f: float, idle: float) -> str:
    d = f - idle
    return f"{fixed(abs(d), 1)} Hz {'above' if d > 0 else 'below'} idle"


def _part_modes(keys, modes_hz) -> list[str]:
    """The modes of the parts the design varies: each mode named ``<body>.…`` for a body whose mass or connectors
    are variables (the first word of a key), body by body in the keys' order, each body's modes by frequency."""
    out = []
    for body in dict.fromkeys(k.split(".")[0] for k in keys if not k.startswith("joints.")):
        out += sorted((m for m in modes_hz if m.startswith(f"{body}.")), key=modes_hz.get)
    return out


def design_guide(*, anova=None, sobol=None, optimum=None, paths=None, top_share: float = 5.0,
                 objective: str = SEAT, no_anova: str = "", box: str | None = None) -> str:
    """Plain-text guide from any of: the factorial's :class:`~.anova.Anova`, :class:`~.sensitivity.SobolIndices`,
    an :class:`~.optimize.OptimizeResult` and a :class:`~.paths.PathsResult`.

    Parameters
    ----------
    anova, sobol, optimum, paths
        The study results to draw from; any may be None.
    top_share : float
        Variables with an ANOVA share at or above this (%) are named as the ones that matter.
    objective : str
        What the levels measure: "seat", or a ``--point``'s label (named in every line).
    no_anova : str
        Why there is no ANOVA (a line in its place), when ``anova`` is None on purpose.
    box : str, optional
        What the design box is called (:attr:`~suv_mj.studies.design.DesignSpace.label`); default the optimum's.
    """
    lines = ["Design guide"]
    what = level_name(objective)
    where = "seat" if objective == SEAT else f"point {objective}"  # whose response the paths carry
    if anova is None and no_anova:
        lines.append(f"- What matters: {no_anova}")
    if anova is not None:
        sh = anova.shares
        big = [k for k in anova.ranking if sh[k] >= top_share]
        small = [k for k in anova.ranking if sh[k] < top_share]
        box = box or (optimum.box if optimum is not None else "the design box")
        lines.append(
            f"- What matters: {', '.join(f'{k} ({fixed(sh[k], 1)} %)' for k in big)}: together "
            f"{fixed(sum(sh[k] for k in big), 0)} % of the variance of the {what} over {box} "
            f"(main effects of the 3^{len(anova.ranking)} factorial; interactions {fixed(anova.residual_percent, 0)} %)."
        )
        if small:
            lines.append(
                f"- Little effect: {', '.join(small)} (each under {top_share:g} %, "
                f"together {fixed(sum(sh[k] for k in small), 1)} %)."
            )
        for k in big:
            m = anova.level_means[anova.factors.index(k)]
            lines.append(
                f"  {k}: lowest on average at its {_LEVELS[int(np.argmin(m))]} level "
                f"({fixed(m[0])} / {fixed(m[1])} / {fixed(m[2])} dB at lower / present / upper)."
            )
        if sobol is not None:
            same = tuple(sobol.ranking[: len(big)]) == tuple(big)
            lines.append(
                f"- Sobol' total indices rank {', '.join(sobol.ranking[: max(2, len(big))])} first"
                + (" (the same order)." if same else " (another order than the ANOVA: interactions matter).")
            )
    if optimum is not None:
        o = optimum
        idle = o.frequency_hz
        change = (f"lowers the {what} by {fixed(-o.delta_db)} dB" if o.delta_db <= 0
                  else f"raises the {what} by {fixed(o.delta_db)} dB")
        ref = o.reference
        lines.append(
            f"- The optimum {change} ({fixed(o.baseline_db)} -> {fixed(o.optimum_db)} dB)"
            + (f"; {ref.label} changes it by {signed(o.reference_db - o.baseline_db)} dB in this model." if ref
               else ".")
        )
        seat = o.seat() if hasattr(o, "seat") else None
        if seat is not None:
            lines.append(
                f"  At the driver seat (not the objective) the optimum changes the level by {signed(seat['delta_db'])} dB "
                f"({fixed(seat['baseline_db'])} -> {fixed(seat['optimum_db'])} dB)"
                + (": the seat gets louder." if seat["delta_db"] > 0 else "."))
        bound = [
            f"{k} at its {'upper' if abs(r - hi) < 1e-3 else 'lower'} bound"
            for k, r, lo, hi in zip(o.keys, o.optimum_ratios, o.lower, o.upper)
            if min(abs(r - lo), abs(r - hi)) < 1e-3
        ]
        inside = [
            f"{k} {fixed(r)}"
            for k, r, lo, hi in zip(o.keys, o.optimum_ratios, o.lower, o.upper)
            if min(abs(r - lo), abs(r - hi)) >= 1e-3
        ]
        if bound:
            lines.append(
                "  " + "; ".join(bound) + (f"; inside the box: {', '.join(inside)} (ratio)." if inside else ".")
            )
        parts = _part_modes(o.keys, o.modes_hz["present"])
        if parts:
            lines.append(f"- Part modes against the idle frequency {idle:g} Hz (present -> optimum"
                         + (f"; {ref.short} in this model):" if ref else "):"))
        for mid in parts:
            p, q = (o.modes_hz[n].get(mid) for n in ("present", "optimum"))
            if p is not None:
                lines.append(
                    f"  {mid}: {fixed(p, 1)} Hz ({_side(p, idle)}) -> {fixed(q, 1)} Hz ({_side(q, idle)})"
                    + (f"; {ref.name}'s {fixed(o.modes_hz[ref.name].get(mid), 1)} Hz" if ref else "")
                )
    if paths is not None:
        first = paths.designs[0]
        g0 = first.groups()
        top = max(g0, key=lambda g: abs(g0[g]))
        lines.append(
            f"- Paths ({first.name}): {top} carry the most, {signed(first.share_percent(g0[top]), 0)} % of the "
            f"{where} response along it; "
            + ", ".join(f"{g} {signed(first.share_percent(c), 0)} %" for g, c in g0.items() if g != top)
            + "."
        )
        for d in paths.designs[1:]:
            g = d.groups()
            cut = {k: abs(g[k]) - abs(g0[k]) for k in g}
            most = min(cut, key=cut.get)
            lines.append(
                f"  {d.name}: {where} {signed(d.level_db - first.level_db)} dB; path magnitudes "
                + ", ".join(f"{k} {signed(level_db(g[k], 1.0) - level_db(g0[k], 1.0), 1)} dB" for k in g)
                + f"; the largest cut in m/s^2 is in the {most}."
            )
    return "\n".join(lines)
