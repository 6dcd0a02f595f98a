"""Figures, written once: new axes without switching a user's matplotlib backend, and one atomic PNG writer.

No module of the package calls ``matplotlib.use``: a Jupyter user keeps the inline backend, and where there is no
display matplotlib picks a non-interactive backend by itself. Figures are saved through :func:`save_figure` only,
which writes a hidden temporary file and renames it, so a reader never sees half a PNG.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["pyplot", "save_figure", "subplots", "to_png"]


def pyplot():
    """``matplotlib.pyplot``, imported on use (it is slow to import and most commands draw nothing)."""
    import matplotlib.pyplot as plt

    return plt


def subplots(ax=None, **kwargs):
    """``(figure, axes)``: ``ax``'s own figure when an axes is given (``plot(ax=...)``), else a new figure."""
    if ax is not None:
        return ax.figure, ax
    return pyplot().subplots(**kwargs)


def to_png(fig, dpi: int = 120, metadata: dict | None = None) -> bytes:
    """The figure as PNG bytes (for a report that writes its files itself); the figure is closed.

    ``metadata`` goes to the PNG's text chunks as matplotlib's ``savefig`` takes it: ``{"Software": None}`` leaves
    out the matplotlib version, so that a committed figure keeps its bytes across matplotlib releases.
    """
    import io

    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi, **({} if metadata is None else {"metadata": metadata}))
    finally:
        pyplot().close(fig)
    return buf.getvalue()


def save_figure(fig, path: str | Path, dpi: int = 120, metadata: dict | None = None) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically (a hidden temporary file, then a rename) and close it.

    ``dpi`` and ``metadata`` as :func:`to_png`.
    """
    from .io import atomic_write_bytes

    return atomic_write_bytes(Path(path), to_png(fig, dpi, metadata))
