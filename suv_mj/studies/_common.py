"""What the studies share: the call-shape arguments, building the fast path, and rows → CSV text."""

from __future__ import annotations

from pathlib import Path

from ..util.io import csv_text  # noqa: F401  (re-exported for the studies)
from ..model import Model
from ..dynamics.parametric import ParametricSystem
from .runner import Evaluator
from .store import Store

__all__ = ["csv_text", "evaluator"]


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
    """The chunked, stored evaluator of ``model``'s fast path over Table 4's eight variables."""
    ps = ParametricSystem.build(model) if ps is None else ps
    return Evaluator(ps, store=store, workers=workers, scheduler=scheduler, progress=progress, study=study, **kw)


