"""Generated blocks in hand-written documents, written once: README blocks between markers, generated sections.

A block is located by its markers ``(begin, end)``:

- both given (``<!-- x:begin -->``, ``<!-- x:end -->``): the text between them, markers kept;
- ``end`` None: a generated section that starts at its heading ``begin`` and runs to the end of the document
  (the heading is part of the block; a document without it gets the block appended after a blank line);
- ``begin`` None: everything before ``end`` (a generated head above a generated section; ``end`` and what follows
  are kept, a document without ``end`` is replaced whole).

Every README block and generated Markdown section of the project is read and rewritten here, each rewrite
atomic, the rest of the document untouched.
"""

from __future__ import annotations

import re
from pathlib import Path

from .errors import SuvMjError

__all__ = ["BlockError", "read_block", "refresh_block", "replace_block", "words"]

#: A number as a generated document prints it (optional sign, ASCII or U+2212; decimals; exponent).
_NUMBER = re.compile(r"(?<![\w.])[-+\u2212]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w])")

Markers = tuple[str | None, str | None]


class BlockError(SuvMjError, ValueError):
    """A document without the markers of the block to read or refresh, or one that cannot be read."""


def words(text: str) -> str:
    """``text`` with every number replaced by ``#``: two renderings whose words agree differ only in numbers."""
    return _NUMBER.sub("#", text)


def _span(text: str, markers: Markers, where: str, error: type[Exception], verb: str) -> tuple[int, int]:
    """(start, stop) of the block's content in ``text`` (between two markers)."""
    begin, end = markers
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        raise error(f"{where}: no '{begin}' ... '{end}' block{verb}")
    return i + len(begin), j


def read_block(text: str, where: str = "README.md", *, markers: Markers, error: type[Exception] = BlockError) -> str:
    """The current content of the block (stripped); ``error`` names ``where`` if the markers are missing.

    Parameters
    ----------
    text : str
        The document.
    where : str
        Names the document in the error message.
    markers : (str or None, str or None)
        The block's markers (module docstring).
    error : exception class
        Raised when the block is not in ``text``.
    """
    begin, end = markers
    if begin is not None and end is not None:
        i, j = _span(text, markers, where, error, "")
        return text[i:j].strip()
    if end is None:
        i = text.find(begin)
        if i < 0:
            raise error(f"{where}: no '{begin}' section")
        return text[i:].strip()
    j = text.find(end)
    return (text if j < 0 else text[:j]).strip()


def replace_block(text: str, block: str, where: str = "README.md", *, markers: Markers,
                  error: type[Exception] = BlockError) -> str:
    """``text`` with the block located by ``markers`` replaced by ``block`` (module docstring).

    Parameters
    ----------
    text : str
        The document.
    block : str
        The generated block (with both markers: its content; a section: from its heading; a head: the whole head).
    where : str
        Names the document in the error message.
    markers : (str or None, str or None)
        The block's markers.
    error : exception class
        Raised when a block between two markers is not in ``text``.
    """
    begin, end = markers
    if begin is not None and end is not None:
        i, j = _span(text, markers, where, error, " to refresh")
        return text[:i] + "\n" + block.strip() + "\n" + text[j:]
    if end is None:
        i = text.find(begin)
        head = text if i < 0 else text[:i]
        return head.rstrip("\n") + "\n\n" + block
    j = text.find(end)
    return block + ("" if j < 0 else text[j:])


def refresh_block(path: str | Path, block: str, *, markers: Markers, error: type[Exception] = BlockError,
                  create: bool = False) -> bool:
    """Rewrite the block of the document at ``path`` (atomically, the rest untouched); True if it changed.

    Parameters
    ----------
    path : str or Path
        The document.
    block : str
        The generated block (:func:`replace_block`).
    markers : (str or None, str or None)
        The block's markers.
    error : exception class
        Raised when the document cannot be read or lacks a block between two markers.
    create : bool
        A missing document counts as empty (a generated section or head makes a new one).
    """
    from .io import atomic_write_text

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        if not create:
            raise error(f"{path}: cannot read (FileNotFoundError)") from None
        text = ""
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.__class__.__name__})") from None
    new = replace_block(text, block, str(path), markers=markers, error=error)
    if new == text:
        return False
    atomic_write_text(path, new)
    return True
