"""The one contract of the library's results: what an analysis or a study hands back to its caller.

Every analysis and study returns a small frozen object with four methods (python-control's ``*_response()``
objects and SALib's results are the model)::

    result.to_dict()       # JSON-ready (the command's ``--json`` keys and more); no NaN or infinity in it
    result.table()         # fixed-width text, what the command prints
    result.plot(ax=None)   # a matplotlib Figure (into ``ax`` where the figure has one axes); never switches backend
    result.save(folder)    # the files the command writes, each atomically; returns the folder

The command line only parses, calls, prints ``table()`` or ``to_dict()`` and calls ``save``.

``save`` takes a path or a :class:`~suv_mj.util.runs.RunFolder`. A path is a new (or empty) folder, written whole
or not at all: the files go into a hidden temporary folder renamed into place at the end. A run folder not yet
open is opened and closed the same way; one already open (``with RunFolder(out) as folder:``) receives the
files beside those the caller writes, and becomes the folder when the caller's block ends. :class:`Output` is
that rule, written once for every ``save``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol, runtime_checkable

__all__ = ["Output", "Result", "save_result"]


@runtime_checkable
class Result(Protocol):
    """The four methods of every result object (``isinstance(r, Result)`` checks that they exist)."""

    def to_dict(self) -> dict[str, Any]: ...

    def table(self) -> str: ...

    def plot(self, ax=None): ...

    def save(self, folder: str | Path) -> Path: ...


class Output:
    """Where a result's ``save(folder)`` writes: ``with Output(folder) as path:`` yields the folder to write into.

    Parameters
    ----------
    folder : str, Path or RunFolder
        A new or empty folder (refused before anything is written when it exists with files in it, or may not
        be written: :func:`suv_mj.util.io.check_output_path`), or a run folder, open or not.

    Attributes
    ----------
    target : Path
        The folder the files end up in: what ``save`` returns.
    """

    def __init__(self, folder):
        from .runs import RunFolder

        opened = isinstance(folder, RunFolder) and folder.path is not None
        self._run = None if opened else folder if isinstance(folder, RunFolder) else RunFolder(folder)
        self._path = folder.path if opened else None
        self.target = Path(folder.target if isinstance(folder, RunFolder) else self._run.target)

    def __enter__(self) -> Path:
        if self._run is None:  # the caller's open run folder: it renames the folder when its block ends
            return Path(self._path)
        return Path(self._run.__enter__().path)

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._run is not None:
            self._run.__exit__(exc_type, exc, tb)


def save_result(result: Result, folder, stem: str, extra: dict[str, str] | None = None, dpi: int = 120,
                figures: dict | None = None) -> Path:
    """The common ``save``: ``<stem>.json`` (:meth:`~Result.to_dict`), ``<stem>.txt`` (:meth:`~Result.table`),
    ``<stem>.png`` (:meth:`~Result.plot`, at ``dpi``), each ``extra`` file (name → text) and each of ``figures``
    (PNG name → a callable that returns the figure) into ``folder``, a path or a run folder (:class:`Output`),
    each written atomically. Returns the folder."""
    from .figures import save_figure
    from .io import atomic_write_json, atomic_write_text

    out = Output(folder)
    with out as path:
        for name, text in (extra or {}).items():
            atomic_write_text(path / name, text)
        atomic_write_json(path / f"{stem}.json", result.to_dict())
        atomic_write_text(path / f"{stem}.txt", result.table() + "\n")
        save_figure(result.plot(), path / f"{stem}.png", dpi=dpi)
        for name, draw in (figures or {}).items():
            save_figure(draw(), path / name, dpi=dpi)
    return out.target
