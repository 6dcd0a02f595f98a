"""What the paper's 3-DOF powertrain hides: the paper's model beside the same car with all six powertrain motions free.

The paper's model gives the powertrain bounce, roll and pitch only (sec. 3); ``models/examples/suv_6dof_powertrain.toml``
is the shipped model with every number and provenance the same and the powertrain's fore-aft, lateral and yaw
motions freed, held by the same mounts' and hoses' lines of action. Both are analysed the same way: modes named by
the model files' hints (:mod:`suv_mj.analyses.modeid`), the seat level at the idle frequency on the linear path, and
the paper's optimum (Table 4's ratios, erratum 3) on the fast path as ``study optimize`` applies it. Each of the
paper's modes is set beside the six-motion mode of the same shape: the assignment of greatest summed MAC over the
paper's 13 coordinates, which both models have (mass-weighted by the paper's model); the six-motion modes left over
are the ones the locked motions hide. The table is a section of the reproduction report and a block of the README,
both written by ``suv-mj reproduce --update``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..model import DEFAULT_MODEL_PATH, Model, load
from ..util.numbers import MINUS, fixed, signed

__all__ = ["EXAMPLE_PATH", "README_BEGIN", "README_END", "SideBySide", "markdown", "readme_block", "side_by_side"]

#: The six-motion example, beside the shipped models.
EXAMPLE_PATH = DEFAULT_MODEL_PATH.parent / "examples" / "suv_6dof_powertrain.toml"
#: README.md markers around the generated side-by-side block.
README_BEGIN, README_END = "<!-- six-dof:begin -->", "<!-- six-dof:end -->"


@dataclass(frozen=True)
class Column:
    """One model's numbers: its mode frequencies (Hz, undamped) by name, its seat level (dB) at the idle frequency
    and the seat change (dB) of the paper's optimum in it."""

    source: str
    coordinates: tuple[str, ...]
    modes_hz: dict
    seat_db: float
    paper_optimum_delta_db: float
    frequency_hz: float
    shapes: dict  # name → (n,) mode shape over ``coordinates``
    mass: object  # (n, n) mass matrix


@dataclass(frozen=True)
class SideBySide:
    """The paper's model (``paper``) beside the six-motion example (``free``); ``pairs``: the paper's mode name →
    the six-motion mode of the same shape and their MAC."""

    paper: Column
    free: Column
    pairs: dict


def _column(model: Model) -> Column:
    from ..analyses.context import AnalysisContext
    from ..dynamics import linear
    from ..studies.design import DesignSpace
    from . import tables

    ctx = AnalysisContext(model)
    md, ids = ctx.modes, ctx.mode_ids
    ps = ctx.parametric
    space = DesignSpace.declared(ps)
    ratios = [tables.TABLE4_RATIOS.get(k, 1.0) for k in space.keys]
    base, opt = ps.seat_levels(space.keys, space.values([[1.0] * len(space.keys), ratios]))
    order = sorted(range(len(ids)), key=lambda k: md.frequency_hz[k])
    return Column(Path(model.source).name, model.structure.coordinates,
                  {ids[k]: float(md.frequency_hz[k]) for k in order},
                  float(linear.seat_level(model, context=ctx)[0]), float(opt - base), model.excitation.frequency,
                  {ids[k]: md.shapes[:, k] for k in order}, ctx.system.M)


def side_by_side(paper_model: Model, free_model: Model | None = None) -> SideBySide:
    """The numbers of both models; ``free_model`` default the six-motion example (:data:`EXAMPLE_PATH`)."""
    import numpy as np

    from ..util.assignment import linear_sum_assignment
    from ..util.mac import mac

    p, f = _column(paper_model), _column(load(EXAMPLE_PATH) if free_model is None else free_model)
    shared = [f.coordinates.index(c) for c in p.coordinates]
    a = np.column_stack(list(p.shapes.values()))
    b = np.column_stack(list(f.shapes.values()))[shared]
    m = mac(a, b, weight=p.mass)  # (paper's modes, six-motion modes)
    rows, cols = linear_sum_assignment(-m)
    names, free = list(p.shapes), list(f.shapes)
    return SideBySide(p, f, {names[r]: (free[c], float(m[r, c])) for r, c in zip(rows, cols)})


def _num(x: float, digits: int = 2) -> str:
    return fixed(x, digits).replace("-", MINUS)


def _sig(x: float, digits: int = 2) -> str:
    return signed(x, digits, MINUS)


def table(s: SideBySide) -> str:
    """The Markdown table: each mode of either model, then the seat level and the paper's optimum's change."""
    p, f = s.paper, s.free
    paired = {free: (name, mac) for name, (free, mac) in s.pairs.items()}
    rows = [f"| mode of the paper's model, and the six-motion mode of its shape (MAC) | paper's model: 3 powertrain "
            f"motions, {len(p.coordinates)} coordinates (Hz) | all 6 powertrain motions, {len(f.coordinates)} "
            "coordinates (Hz) | change |", "|---|---:|---:|---:|"]
    for n, hz in f.modes_hz.items():
        if n in paired:
            name, mac = paired[n]
            label = f"`{name}` (MAC {_num(mac)}" + (f"; named `{n}` in the six-motion model)" if n != name else ")")
            a = p.modes_hz[name]
            rows.append(f"| {label} | {_num(a)} | {_num(hz)} | {_sig(100 * (hz / a - 1), 1)} % |")
        else:
            rows.append(f"| — (the six-motion model's `{n}`) | — | {_num(hz)} | new |")
    rows.append(f"| seat level at {p.frequency_hz:g} Hz (dB re 1 µm/s²) | {_num(p.seat_db)} | {_num(f.seat_db)} "
                f"| {_sig(f.seat_db - p.seat_db)} dB |")
    rows.append(f"| the paper's optimum (Table 4 ratios): seat change (dB) | {_sig(p.paper_optimum_delta_db)} | "
                f"{_sig(f.paper_optimum_delta_db)} | {_sig(f.paper_optimum_delta_db - p.paper_optimum_delta_db)} dB |")
    return "\n".join(rows)


def summary(s: SideBySide) -> str:
    """One paragraph of what the table shows, every number from it."""
    p, f = s.paper, s.free
    paired = {free for free, _ in s.pairs.values()}
    new = [n for n in f.modes_hz if n not in paired]
    shift = {name: f.modes_hz[free] / p.modes_hz[name] - 1 for name, (free, _) in s.pairs.items()}
    big = sorted((n for n in shift if abs(shift[n]) >= 0.05), key=lambda n: -abs(shift[n]))
    parts = [f"Freed, the powertrain has {len(new)} modes more (by the six-motion model's names: "
             + ", ".join(f"`{n}` {_num(f.modes_hz[n])} Hz" for n in new) + ")"]
    if big:
        parts.append(", and " + ", ".join(f"`{n}` moves from {_num(p.modes_hz[n])} to "
                                          f"{_num(f.modes_hz[s.pairs[n][0]])} Hz" for n in big[:4]))
    return ("".join(parts) + f". At the seat the level changes by {_sig(f.seat_db - p.seat_db)} dB, and the paper's "
            f"optimum changes it by {_sig(f.paper_optimum_delta_db)} dB instead of {_sig(p.paper_optimum_delta_db)} "
            "dB. The mounts' lines of action were calibrated with those three motions locked (`models/calibration.toml`): "
            "the six-motion model is the same parts, not a car calibrated anew.")


def markdown(s: SideBySide) -> str:
    """The report's section."""
    return (f"## What the paper's 3-DOF powertrain hides\n\n"
            f"The paper's model gives the powertrain bounce, roll and pitch only (sec. 3). `{s.free.source}` "
            f"(`models/examples/`) is `{s.paper.source}` with every number the same and the powertrain's fore-aft, "
            "lateral and yaw motions freed, held by the same mounts and hoses (`suv_mj/paper/six_dof.py`; "
            "`suv-mj modes --model models/examples/suv_6dof_powertrain.toml`). Modes by name, undamped:\n\n"
            f"{table(s)}\n\n{summary(s)}\n")


def readme_block(s: SideBySide) -> str:
    """The README's block: the same table and paragraph."""
    return f"{table(s)}\n\n{summary(s)}"
