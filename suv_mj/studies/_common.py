"""What the studies share: the call-shape arguments, building the fast path, and rows → CSV text."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Sequence

from ..model import Model
from ..parametric import ParametricSystem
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


def csv_text(rows: Sequence[dict]) -> str:
    """Rows (dicts with the same keys) as CSV text, floats with 9 significant digits."""
    if not rows:
        return ""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()
