"""The one contract of the library's results: what an analysis or a study hands back to its caller.

Every analysis and study returns a small frozen object with four methods (python-control's ``*_response()``
objects and SALib's results are the model)::

    result.to_dict()       # JSON-ready (the command's ``--json`` keys and more); no NaN or infinity in it
    result.table()         # fixed-width text, what the command prints
    result.plot(ax=None)   # a matplotlib Figure (into ``ax`` where the figure has one axes); never switches backend
    result.save(folder)    # the files the command writes, each atomically; returns the folder

The command line only parses, calls, prints ``table()`` or ``to_dict()`` and calls ``save``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol, runtime_checkable

__all__ = ["Result", "save_files"]


@runtime_checkable
class Result(Protocol):
    """The four methods of every result object (``isinstance(r, Result)`` checks that they exist)."""

    def to_dict(self) -> dict[str, Any]: ...

    def table(self) -> str: ...

    def plot(self, ax=None): ...

    def save(self, folder: str | Path) -> Path: ...


def save_files(result: Result, folder: str | Path, stem: str, *, dpi: int = 110) -> Path:
    """The usual files of a result, each written atomically into ``folder``: ``<stem>.json`` (``to_dict()``, finite
    numbers only), ``<stem>.txt`` (``table()``) and ``<stem>.png`` (``plot()``); returns ``folder``."""
    from .figures import save_figure
    from .io import atomic_write_json, atomic_write_text

    folder = Path(folder)
    atomic_write_json(folder / f"{stem}.json", result.to_dict())
    atomic_write_text(folder / f"{stem}.txt", result.table() + "\n")
    save_figure(result.plot(), folder / f"{stem}.png", dpi=dpi)
    return folder
