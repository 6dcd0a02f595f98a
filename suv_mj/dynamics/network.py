"""A connector as a small mechanical network: internal nodes on the line of action, springs, dampers and inerters.

Terminals are numbered 0 (end a, on ``body_a``), 1 (end b, on ``body_b``) and 2, 3, … (the internal nodes). Each
internal node hangs from a parent terminal (an end or an earlier node) on a slide along the line of action; that
joint carries an *inerter* (its armature: a force m·(ü_node − ü_parent), which loads no body's own inertia), a damper
and a spring between the node and its parent. Links are further spring–dampers between any two terminals. Every
element acts on a relative displacement, so the network is a two-terminal element: the force at b is minus the
force at a, and its dynamic stiffness K*(ω) = F_b/u_b with a held is exact, node masses included (condensation of
the nodal impedance matrix, :meth:`Network.complex_stiffness`). MuJoCo realises it as written
(:mod:`suv_mj.dynamics.connector_mjcf`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Link", "Network", "Node"]


@dataclass(frozen=True)
class Node:
    """An internal node on a slide joint along the line of action, hanging from terminal ``parent`` (0 a, 1 b,
    or an earlier node): the joint's ``inertance`` (kg, armature), ``damping`` (N·s/m) and ``stiffness`` (N/m)."""

    parent: int
    inertance: float
    damping: float = 0.0
    stiffness: float = 0.0


@dataclass(frozen=True)
class Link:
    """A spring–damper between terminals ``i`` and ``j``: ``stiffness`` (N/m, negative allowed), ``damping`` (N·s/m)."""

    i: int
    j: int
    stiffness: float
    damping: float = 0.0


@dataclass(frozen=True)
class Network:
    """The nodes and links of one connector instance (see the module docstring)."""

    nodes: tuple[Node, ...]
    links: tuple[Link, ...]

    def __post_init__(self):
        n = 2 + len(self.nodes)
        for k, node in enumerate(self.nodes):
            if not 0 <= node.parent < 2 + k:
                raise ValueError(f"nodes[{k}].parent: {node.parent} is not an end or an earlier node")
            if not node.inertance > 0:
                raise ValueError(f"nodes[{k}].inertance: {node.inertance} kg must be positive (MuJoCo integrates "
                                 "a node as a mass)")
            if node.damping < 0 or node.stiffness < 0:
                raise ValueError(f"nodes[{k}]: damping and stiffness must not be negative")
        for k, link in enumerate(self.links):
            if not (0 <= link.i < n and 0 <= link.j < n) or link.i == link.j:
                raise ValueError(f"links[{k}]: terminals {link.i}, {link.j} are not two of 0…{n - 1}")
            if link.damping < 0:
                raise ValueError(f"links[{k}].damping: {link.damping} must not be negative")

    @property
    def size(self) -> int:
        """Number of terminals: the two ends and the internal nodes."""
        return 2 + len(self.nodes)

    def root(self, terminal: int) -> int:
        """The end (0 or 1) a terminal's chain of slides starts from."""
        while terminal >= 2:
            terminal = self.nodes[terminal - 2].parent
        return terminal

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, C, K) over all terminals' displacements along the line (size × size): Σ over the elements of
        [[1, −1], [−1, 1]]·(inertance, damping, stiffness)."""
        n = self.size
        M, C, K = (np.zeros((n, n)) for _ in range(3))
        elements = [(2 + k, nd.parent, nd.inertance, nd.damping, nd.stiffness) for k, nd in enumerate(self.nodes)]
        elements += [(ln.i, ln.j, 0.0, ln.damping, ln.stiffness) for ln in self.links]
        for i, j, m, c, k in elements:
            for A, v in ((M, m), (C, c), (K, k)):
                A[i, i] += v
                A[j, j] += v
                A[i, j] -= v
                A[j, i] -= v
        return M, C, K

    def complex_stiffness(self, frequency_hz) -> np.ndarray | complex:
        """K*(f) = F_b/u_b (N/m) with end a held: Z_bb − Z_bn Z_nn⁻¹ Z_nb, Z = K + iωC − ω²M (nodes condensed)."""
        f = np.asarray(frequency_hz, dtype=float)
        w = 2 * np.pi * f.ravel()
        M, C, K = self.matrices()
        Z = K[None] + 1j * w[:, None, None] * C[None] - (w**2)[:, None, None] * M[None]
        out = Z[:, 1, 1]
        if self.nodes:
            Znn, Znb = Z[:, 2:, 2:], Z[:, 2:, 1:2]
            out = out - (Z[:, 1:2, 2:] @ np.linalg.solve(Znn, Znb))[:, 0, 0]
        out = out.reshape(f.shape)
        return complex(out) if out.ndim == 0 else out

    def node_eigenvalues(self) -> np.ndarray:
        """Eigenvalues (rad/s, complex) of the internal nodes with both ends held: the fastest sets the time step
        the network needs (|λ|·dt within the integrator's stability region)."""
        if not self.nodes:
            return np.zeros(0, complex)
        M, C, K = (A[2:, 2:] for A in self.matrices())
        n = len(self.nodes)
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
        return np.linalg.eigvals(A)

    def to_dict(self) -> dict:
        """JSON-ready: the nodes and links with their values (SI)."""
        return {"nodes": [{"parent": n.parent, "inertance_kg": n.inertance, "damping_n_s_per_m": n.damping,
                           "stiffness_n_per_m": n.stiffness} for n in self.nodes],
                "links": [{"i": ln.i, "j": ln.j, "stiffness_n_per_m": ln.stiffness, "damping_n_s_per_m": ln.damping}
                          for ln in self.links]}
