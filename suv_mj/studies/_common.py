"""What the studies share: building the evaluator, the objective's name in labels, and a result's run-folder files."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

from ..util.io import csv_text  # noqa: F401  (re-exported for the studies)
from ..model import Model
from ..dynamics.parametric import ParametricSystem
from .runner import Evaluator
from .store import Store

__all__ = ["SEAT", "csv_text", "evaluator", "level_key", "level_name", "objective_label", "save_result"]

SEAT = "seat"  #: the default objective: the driver seat's vertical acceleration (``[seat]`` of the model file)


def evaluator(
    model: Model,
    *,
    store: Store | str | Path | None,
    workers: int,
    scheduler: str | None,
    progress: bool,
    study: str,
    ps: ParametricSystem | None = None,
    **kw,
) -> Evaluator:
    """The chunked, stored evaluator of ``model``'s fast path (``keys=``: the varied keys, default the model file's
    design variables)."""
    ps = ParametricSystem.build(model) if ps is None else ps
    return Evaluator(ps, store=store, workers=workers, scheduler=scheduler, progress=progress, study=study, **kw)


def objective_label(point=None) -> str:
    """The objective's name: :data:`SEAT`, or the label of a ``--point`` (a :class:`~suv_mj.analyses.points.Point`,
    or a (body, position, direction) tuple)."""
    if point is None:
        return SEAT
    label = getattr(point, "label", None)
    if label:
        return label
    body, position, *_ = point
    return f"{body}:" + ",".join(f"{float(x):g}" for x in position)


def level_name(objective: str) -> str:
    """What a level measures, for labels: "seat level", "level at point BODY:x,y,z", or the level of an
    ``--objective`` (:attr:`suv_mj.studies.objectives.Objective.label`: "level of order 4 at the seat")."""
    if objective == SEAT:
        return "seat level"
    return f"level of {objective}" if objective.endswith(" at the seat") else f"level at point {objective}"


def level_key(objective: str) -> str:
    """The key of a level in rows and JSON: ``seat_level_db`` at the seat, ``point_level_db`` at a ``--point``,
    ``order_level_db`` or ``weighted_rms_db`` for an ``--objective``."""
    if objective == SEAT:
        return "seat_level_db"
    if objective.endswith(" at the seat"):
        return "order_level_db" if objective.startswith("order ") else "weighted_rms_db"
    return "point_level_db"


def save_result(result, folder, stem: str, extra: Mapping | None = None) -> Path:
    """The run folder's files of a study result, each written atomically into ``folder``.

    ``folder``: a path (a new or empty folder, written whole or not at all) or a run folder, open or not
    (:class:`suv_mj.util.results.Output`, the one rule of every ``save``). ``<stem>.csv`` (``rows()``), the further
    tables a result has (``anova_rows`` → ``<stem>_anova.csv``, ``factorial_rows``, ``mode_rows``, ``band_rows``,
    and ``<stem>_frf.csv`` from ``frf``), ``<stem>.json`` (``to_dict()``, with the design guide where the
    result has one, and ``extra``: the objective, the provenance), ``<stem>.txt`` (``table()`` and the guide) and ``<stem>.png`` (``plot()``).
    Returns the folder the files end up in.
    """
    import numpy as np

    from ..util.figures import save_figure
    from ..util.io import atomic_write_json, atomic_write_text
    from ..util.results import Output

    extra = dict(extra or {})
    out = Output(folder)
    with out as path:
        atomic_write_text(path / f"{stem}.csv", csv_text(result.rows()))
        for attr, suffix in (("anova_rows", "anova"), ("factorial_rows", "factorial"), ("mode_rows", "modes"),
                             ("band_rows", "band")):
            if hasattr(result, attr):
                atomic_write_text(path / f"{stem}_{suffix}.csv", csv_text(getattr(result, attr)()))
        if hasattr(result, "frf"):
            cols = [result.frf_hz] + [x for h in result.frf.values() for x in (np.abs(h), np.degrees(np.angle(h)))]
            header = "frequency_hz," + ",".join(f"{n}_abs_m_s2_per_Nm,{n}_phase_deg" for n in result.frf)
            atomic_write_text(
                path / f"{stem}_frf.csv",
                header + "\n" + "\n".join(",".join(f"{x:.9g}" for x in row) for row in np.column_stack(cols)) + "\n",
            )
        guide = getattr(result, "guide", "")  # the result's own design guide, where its study writes one
        atomic_write_text(path / f"{stem}.txt", result.table() + (f"\n\n{guide}" if guide else "") + "\n")
        atomic_write_json(path / f"{stem}.json", {**result.to_dict(), **extra})
        save_figure(result.plot(), path / f"{stem}.png", dpi=110)
    return out.target
