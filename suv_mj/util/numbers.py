"""Numbers as text, written once for every printed table and generated document: −0 is never printed.

A value that rounds to zero prints as ``0.00``, never ``-0.00`` or ``+-0.00``, so that a quantity of about ±1e-16
cannot flip sign between two machines whose BLAS round differently.
"""

from __future__ import annotations

import math

__all__ = ["MINUS", "fixed", "percent", "shortest", "signed", "significant"]

#: The minus sign of the generated documents (U+2212); plain ``-`` where a terminal or CSV reads the text.
MINUS = "\u2212"


def _rounded(x: float, digits: int) -> float:
    v = round(float(x), digits)
    return 0.0 if v == 0 else v  # -0.0 == 0: normalised here, once


def fixed(x: float, digits: int = 2) -> str:
    """``x`` in fixed point with ``digits`` decimals (``-0.004`` → ``0.00``); ``nan``/``inf`` as Python writes them."""
    if not math.isfinite(float(x)):
        return f"{float(x)}"
    return f"{_rounded(x, digits):.{digits}f}"


def signed(x: float, digits: int = 2, minus: str = "-") -> str:
    """``x`` with its sign always shown (``+1.20``, ``-0.35``; zero as ``+0.00``); ``minus`` replaces ``-``."""
    if not math.isfinite(float(x)):
        return f"{float(x):+}".replace("-", minus)
    return f"{_rounded(x, digits):+.{digits}f}".replace("-", minus)


def percent(ours: float, ref: float, digits: int = 1, minus: str = "-") -> str:
    """The change of ``ours`` against ``ref`` in per cent, signed (``+0.3 %``)."""
    return signed(100.0 * (float(ours) / float(ref) - 1.0), digits, minus) + " %"


def significant(x: float, digits: int = 4) -> str:
    """``x`` to ``digits`` significant digits (Python's ``g``), −0 written 0."""
    v = float(x)
    if v == 0:
        return "0"
    if math.isfinite(v):
        v = float(f"{v:.{digits}g}")
        if v == 0:
            return "0"
    return f"{v:.{digits}g}"


def shortest(x: float) -> str:
    """``x`` in its shortest form (``g``): counts, settings, the model's round inputs; −0 written 0."""
    v = float(x)
    return "0" if v == 0 else f"{v:g}"
