"""The modal decomposition of a linear system's state matrix: the package's one modal formula.

With x = [q, v] and A = [[0, I], [−M⁻¹K, −M⁻¹C]] = V Λ V⁻¹ (one eigen-decomposition), the response of outputs
y = C_o x to generalised forces f = F u is

    H(s) = C_o (sI − A)⁻¹ B_u = Σ_k (C_o v_k)(w_k B_u) / (s − λ_k),   B_u = [0; M⁻¹F],

w_k the rows of V⁻¹: every frequency response, modal contribution and band level of the package is a sum of these
terms. Stacks of systems (…, 2n, 2n) decompose in one batched call, so a batch of designs costs one ``eig``.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from ..util.mac import mac as mass_mac

__all__ = ["StateSpaceModes"]


@dataclass(frozen=True, eq=False)
class StateSpaceModes:
    """``poles`` λ (…, 2n) and right eigenvectors ``vectors`` V (…, 2n, 2n) of a state matrix (columns)."""

    poles: np.ndarray
    vectors: np.ndarray

    @classmethod
    def of(cls, A: np.ndarray) -> "StateSpaceModes":
        """The decomposition of the state matrix (or stack of them) ``A``."""
        lam, V = np.linalg.eig(A)
        return cls(lam, V)

    def residues(self, outputs: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """(…, o, i, 2n): (C_o v_k)(w_k B_u) for output rows ``outputs`` (…, o, 2n) and input columns ``inputs``
        (…, 2n, i)."""
        left = outputs @ self.vectors  # (…, o, 2n)
        right = np.linalg.solve(self.vectors, inputs)  # (…, 2n, i)
        return left[..., :, None, :] * np.swapaxes(right, -1, -2)[..., None, :, :]

    def response(self, s: np.ndarray, outputs: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """(…, F, o, i): C_o (sI − A)⁻¹ B_u at each complex frequency of ``s`` (F,), summed over the poles."""
        r = self.residues(outputs, inputs)  # (…, o, i, 2n)
        g = 1.0 / (np.asarray(s)[:, None] - self.poles[..., None, :])  # (…, F, 2n)
        return np.einsum("...oik,...fk->...foi", r, g)

    def terms(self, s: complex, outputs: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """(…, o, i, 2n): each pole's term of the response at the one complex frequency ``s``."""
        return self.residues(outputs, inputs) / (s - self.poles)[..., None, None, :]

    def owners(self, shapes: np.ndarray, M: np.ndarray) -> np.ndarray:
        """(2n,) the undamped mode (column of ``shapes``) each pole's eigenvector resembles most (mass-weighted
        MAC of its displacement part): how the poles' terms are grouped into modes."""
        n = len(M)
        return np.argmax(mass_mac(shapes, self.vectors[:n], weight=M), axis=0)
