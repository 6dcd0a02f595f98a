"""What the idle results share: the mode table's rows they carry (``summary.json``'s ``modes``: id, frequency,
damping, the Lagrange column and a column per reference) and the run folder they write."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .context import AnalysisContext, context_of
from .reference import ReferenceColumn
from ..model import Model

__all__ = ["mode_rows", "save_run_folder"]


def mode_rows(model: Model, *, context: AnalysisContext | None = None, with_lagrange: bool = True,
              references: Sequence[ReferenceColumn] = ()) -> list[dict]:
    """Mode table rows (the documented JSON keys) sorted by frequency, with the Lagrange column and a column per
    reference (:class:`~suv_mj.analyses.reference.ReferenceColumn`, ``None`` where it has no such mode) beside them."""
    from ..dynamics import lagrange

    ctx = context_of(model, context)
    md, ids = ctx.modes, ctx.mode_ids
    ref = lagrange.natural_frequencies(lagrange.assemble(model)) if with_lagrange else None
    rows = []
    for k in np.argsort(md.frequency_hz):
        row = {"id": ids[k], "frequency_hz": float(md.frequency_hz[k]), "damping_ratio": float(md.damping_ratio[k])}
        if ref is not None:
            row["lagrange_frequency_hz"] = float(ref[len(rows)])
        rows.append({**row, **{c.key: c.get(ids[k]) for c in references}})
    return rows


def save_run_folder(result, folder, figure: str, *, record: bool = True, extra: dict | None = None,
                    recorder: Callable | None = None) -> Path:
    """Write an idle result's run folder: ``model.xml``, ``seat.csv`` (``result.seat_csv()``), the figure ``figure``
    (``result.plot()``) and what ``recorder`` writes (unless not ``record``), ``summary.json`` (``result.to_dict()``
    and ``extra``); atomically (:class:`suv_mj.util.results.Output`). Returns the folder."""
    from ..dynamics import mjcf
    from ..util.figures import save_figure
    from ..util.io import atomic_write_json, atomic_write_text
    from ..util.results import Output

    out = Output(folder)
    with out as path:
        atomic_write_text(path / "model.xml", mjcf.generate(result.model))
        atomic_write_text(path / "seat.csv", result.seat_csv())
        if record:
            if recorder is not None:
                recorder(result, path)
            save_figure(result.plot(), path / figure)  # the run at a glance, for a machine without a viewer
            from .mount_loops import save_mount_loops

            save_mount_loops(result, path)  # each mount's force-deflection loop, for a model with characteristics
        atomic_write_json(path / "summary.json", {**result.to_dict(), **(extra or {})})
    return out.target
