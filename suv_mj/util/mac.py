"""The modal assurance criterion, written once: between shapes, real or complex, plain or weighted (mass MAC)."""

from __future__ import annotations

import numpy as np

__all__ = ["mac"]


def mac(a: np.ndarray, b: np.ndarray, weight: np.ndarray | None = None) -> np.ndarray:
    """MAC between the columns of ``a`` (n×p) and ``b`` (n×q): a (p×q) matrix in [0, 1].

    MAC_ij = |a_iᴴ W b_j|² / ((a_iᴴ W a_i)(b_jᴴ W b_j)), with W = ``weight`` (the mass matrix for the mass-weighted
    MAC of the modes of one model) or the identity (shapes measured at points, as a lab compares them).
    A column of zeros has no direction: its MAC is 0 against every other shape, never NaN.

    Parameters
    ----------
    a, b : ndarray
        Shapes as columns (n×p and n×q, real or complex); 1-D arrays are one shape each.
    weight : ndarray, optional
        Symmetric positive (semi-)definite n×n weighting matrix.
    """
    a = np.asarray(a)
    b = np.asarray(b)
    a = a[:, None] if a.ndim == 1 else a
    b = b[:, None] if b.ndim == 1 else b
    wb = b if weight is None else weight @ b
    wa = a if weight is None else weight @ a
    num = np.abs(a.conj().T @ wb) ** 2
    den = np.outer(np.real(np.einsum("ij,ij->j", a.conj(), wa)), np.real(np.einsum("ij,ij->j", b.conj(), wb)))
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return out
