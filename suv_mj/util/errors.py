"""The one base of every error the package raises on purpose: a one-line message naming what is wrong."""

from __future__ import annotations

__all__ = ["SuvMjError"]


class SuvMjError(Exception):
    """An input, a file or a run that cannot be used as given.

    ``str(error)`` is one line that names the file, key or option and the problem; ``suv-mj`` prints it after
    ``suv-mj: error:`` and exits with status 2. Every error class of the package derives from this one (and
    from ``ValueError`` or ``RuntimeError`` where it always has), so ``except SuvMjError`` catches them all.
    """
