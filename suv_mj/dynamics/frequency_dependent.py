"""The frequency domain with frequency-dependent connectors: K*(ω) exactly at every frequency, and modes by iteration.

A connector group g with n instances enters the linear system as k_g·G_g (stiffness) and c_g·G_g (damping), with
G_g = Σ_i J_iᵀJ_i its unit matrix (J_i the instance's line-of-action Jacobian: the relative displacement of its two
sites along its direction per coordinate). With a characteristic K*_g(ω) (a table or a hydromount) the dynamic
stiffness becomes

    Z(ω) = K − ω²M + iωC + Σ_g (K*_g(ω) − k_g − iωc_g)·G_g,

exact at each ω, which every FRF, sweep point and idle order can solve. The undamped modes of a frequency-dependent
system are not defined by one eigenproblem; the documented approximation here is each mode at its own frequency:
mode j solves (K + Σ_g (Re K*_g(f_j) − k_g)·G_g) φ = (2πf_j)² M φ, iterated from the constant rates' mode j to a
fixed point (each mode followed by its place in the frequency order), the storage stiffness at the mode's own
frequency, the loss left out.
Its damping ratio is that of the damped system with every group's stiffness and equivalent viscous damping
(Im K*_g(ω_j)/ω_j) taken at the mode's own frequency (:func:`own_frequency_modes`).

A model's groups come from :func:`connector_groups` (the unit matrices from the linear system's connector rows);
:class:`~suv_mj.dynamics.linear.LinearSystem` carries them (``frequency_dependent``), so that its
:meth:`~suv_mj.dynamics.linear.LinearSystem.frf` and every level computed from it are exact at every frequency.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import linear
from ..util.mac import mac

__all__ = ["APPROXIMATION", "ConnectorGroup", "OwnFrequencyModes", "connector_groups", "frequency_dependent_stiffness",
           "modes_at_own_frequency", "own_frequency_modes", "unit_matrix"]

#: What the modes of a system with frequency-dependent connectors are (the mode table and its JSON say so).
APPROXIMATION = ("each mode at its own frequency: the frequency-dependent connectors' storage stiffness Re K*(f) "
                 "taken at the mode's frequency, found by fixed-point iteration; damping from Im K*(f)/ω there")


def unit_matrix(jacobians) -> np.ndarray:
    """G = Σ_i J_iᵀJ_i (n×n) from the instances' line-of-action Jacobians, an (instances × n) array."""
    J = np.atleast_2d(np.asarray(jacobians, dtype=float))
    return J.T @ J


@dataclass(frozen=True, eq=False)
class ConnectorGroup:
    """A group with a characteristic: its unit matrix G (n×n), the constant stiffness k (N/m) and damping c
    (N·s/m) per instance that K and C already hold, and the characteristic (``complex_stiffness(f)``, N/m)."""

    unit: np.ndarray
    stiffness: float
    damping: float
    characteristic: object
    key: str = ""

    def correction(self, frequency_hz) -> np.ndarray:
        """(K*(ω) − k − iωc), one value per frequency (N/m, complex).

        Raises
        ------
        suv_mj.model.ModelError
            A frequency outside a table whose rows the file says to refuse beyond (``outside = "refuse"``), naming
            the group's key.
        """
        f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
        try:
            k = np.asarray(self.characteristic.complex_stiffness(f), dtype=complex)
        except ValueError as exc:
            from ..model import ModelError

            raise ModelError(f"{self.key}.dynamic_stiffness.{exc}") from None
        return k - self.stiffness - 2j * np.pi * f * self.damping


def connector_groups(model, rows) -> tuple[ConnectorGroup, ...]:
    """The frequency-dependent connector groups of ``model`` (a table or a hydromount), each with its unit matrix
    from ``rows`` (instance name ``<key>.<i>`` → its elongation per coordinate: a linear system's
    ``connector_rows``) and its constant rates."""
    out = []
    for c in model.characterised:
        if c.characteristic.frequency_dependent:
            G = unit_matrix([rows[f"{c.key}.{i}"] for i in range(c.count)])
            out.append(ConnectorGroup(G, c.stiffness, c.damping, c.characteristic, c.key))
    return tuple(out)


def frequency_dependent_stiffness(M: np.ndarray, K: np.ndarray, C: np.ndarray, frequency_hz,
                                  groups: tuple[ConnectorGroup, ...]) -> np.ndarray:
    """Z(ω) of the module docstring: :func:`suv_mj.dynamics.linear.dynamic_stiffness` plus each group's correction.

    Parameters
    ----------
    M, K, C : (n, n) arrays
        The linear system (kg, N/m, N·s/m and their rotational units), each group's constant rates included.
    frequency_hz : float or array
        Hz; one frequency gives an n×n matrix, an array a (len × n × n) stack.
    groups : tuple of ConnectorGroup
        The groups whose characteristic replaces their constant rates.
    """
    Z = linear.dynamic_stiffness(M, K, C, frequency_hz)
    scalar = np.ndim(frequency_hz) == 0
    Z = Z[None] if scalar else Z
    Z = Z.astype(complex)
    for g in groups:
        Z = Z + g.correction(frequency_hz)[:, None, None] * g.unit[None]
    return Z[0] if scalar else Z


@dataclass(frozen=True, eq=False)
class OwnFrequencyModes:
    """Each mode at its own frequency: ``frequency_hz`` (m,), ``shapes`` (n × m, mass-normalised at their own
    stiffness), ``iterations`` (m,) the fixed-point steps each took, ``constant_hz`` the constant rates' modes."""

    frequency_hz: np.ndarray
    shapes: np.ndarray
    iterations: np.ndarray
    constant_hz: np.ndarray


def modes_at_own_frequency(M: np.ndarray, K: np.ndarray, groups: tuple[ConnectorGroup, ...], *,
                           tolerance: float = 1e-9, max_iterations: int = 100) -> OwnFrequencyModes:
    """The modes of the module docstring's approximation: mode j (the j-th by frequency) solves
    f = f_j(K(f)), f_j the j-th natural frequency of the stiffness at frequency f.

    Each mode is followed by its place in the frequency order, not by its shape, so that two modes never end on one
    shape where a stiffening connector moves one past another. The fixed-point iteration f ← f_j(K(f)) from the
    constant rates' f_j is used while it contracts; otherwise the root of f_j(K(f)) − f is bracketed and found by
    Brent's method (f_j(K(f)) is continuous in f and bounded where the characteristic is).

    Parameters
    ----------
    M, K : (n, n) arrays
        Mass and stiffness with each group's constant stiffness k_g·G_g in K.
    groups : tuple of ConnectorGroup
        The frequency-dependent groups.
    tolerance : float
        Relative change of a mode's frequency at which its iteration stops.
    max_iterations : int
        Fixed-point steps tried per mode before the bracketed root.

    Raises
    ------
    ValueError
        When no frequency solves a mode's equation (naming the mode's index).
    """
    from scipy.optimize import brentq

    f0, shapes0 = linear.natural_modes(M, K)

    def stiffness_at(f: float) -> np.ndarray:
        out = K.copy()
        for g in groups:
            out = out + float(np.real(g.correction(f)[0])) * g.unit  # Re K*(f) − k: the storage stiffness
        return out

    def own(j: int, f: float):
        fj, sj = linear.natural_modes(M, stiffness_at(f))
        return float(fj[j]), sj[:, j]

    freqs, shapes, its = np.empty(len(f0)), np.empty_like(shapes0), np.zeros(len(f0), int)
    for j in range(len(f0)):
        f, steps, done = max(float(f0[j]), 1e-6), 0, False
        last = np.inf
        for steps in range(1, max_iterations + 1):
            f_new, _ = own(j, f)
            change = abs(f_new - f)
            done = change <= tolerance * max(f_new, 1e-12)
            if done or change >= last:  # settled, or not contracting: bracket the root instead
                f = f_new
                break
            f, last = f_new, change
        if not done:
            lo, hi = 1e-3 * max(float(f0[0]), 1e-3), max(f, float(f0[-1]), 1.0)
            for _ in range(60):
                if own(j, hi)[0] < hi:
                    break
                hi *= 2.0
            else:
                raise ValueError(f"mode {j + 1}: no frequency f solves f = f_{j + 1}(K(f)) below {hi:.4g} Hz")
            f = brentq(lambda x: own(j, x)[0] - x, lo, hi, xtol=tolerance * hi, rtol=4 * np.finfo(float).eps)
        freqs[j], its[j] = f, steps
        shapes[:, j] = own(j, f)[1]
    return OwnFrequencyModes(freqs, shapes, its, np.asarray(f0))


def own_frequency_modes(sys):
    """:class:`~suv_mj.dynamics.linear.Modes` of a system with frequency-dependent groups (``sys.frequency_dependent``)
    by the module docstring's approximation (:data:`APPROXIMATION`): frequencies and shapes from
    :func:`modes_at_own_frequency`; each mode's damping ratio, damped frequency and complex shape from the damped
    system with the groups' K*(ω_j) at its own frequency (the pole whose shape resembles the mode's most)."""
    from .linear import Modes
    from .state_space import StateSpaceModes

    groups = sys.frequency_dependent
    own = modes_at_own_frequency(sys.M, sys.K, groups)
    n = len(own.frequency_hz)
    zeta, damped_hz, damped = np.empty(n), np.empty(n), np.empty((n, n), complex)
    for j, f in enumerate(own.frequency_hz):
        w = 2 * np.pi * max(float(f), 1e-9)
        K, C = sys.K.copy(), sys.C.copy()
        for g in groups:
            corr = complex(g.correction(f)[0])
            K, C = K + corr.real * g.unit, C + corr.imag / w * g.unit
        ss = StateSpaceModes.of(_state_matrix(sys.M, K, C))
        keep = ss.poles.imag >= 0
        lam, vec = ss.poles[keep], ss.vectors[:n, keep]
        pick = int(np.argmax(mac(own.shapes[:, j], vec, sys.M)[0]))
        zeta[j], damped_hz[j], damped[:, j] = -lam[pick].real / abs(lam[pick]), abs(lam[pick].imag) / (2 * np.pi), \
            vec[:, pick]
    order = np.argsort(own.frequency_hz)
    return Modes(own.frequency_hz[order], own.shapes[:, order], zeta[order], damped_hz[order], damped[:, order],
                 APPROXIMATION)


def _state_matrix(M, K, C):
    n = len(M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.linalg.solve(M, K)
    A[n:, n:] = -np.linalg.solve(M, C)
    return A
