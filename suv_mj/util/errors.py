"""The one base of every error the package raises on purpose: a one-line message naming what is wrong."""

from __future__ import annotations

__all__ = ["SuvMjError"]

#: The characters that end a line (``str.splitlines``).
_LINE_BREAKS = "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"


class SuvMjError(Exception):
    """An input, a file or a run that cannot be used as given.

    ``str(error)`` is one line that names the file, key or option and the problem; ``suv-mj`` prints it after
    ``suv-mj: error:`` and exits with status 2. Every error class of the package derives from this one (and
    from ``ValueError`` or ``RuntimeError`` where it always has), so ``except SuvMjError`` catches them all.
    """

    def __str__(self) -> str:
        # A message quotes what the user wrote (a key, a name); a line break in it is shown escaped, so that the
        # message stays one line.
        text = super().__str__()
        return "".join(c.encode("unicode_escape").decode("ascii") if c in _LINE_BREAKS else c for c in text)
