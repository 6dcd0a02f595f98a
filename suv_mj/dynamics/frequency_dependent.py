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
The groups, their unit matrices and the modes at their own frequency are defined in :mod:`suv_mj.dynamics.linear`
(which attaches and uses them) and exported here beside :func:`frequency_dependent_stiffness`, the stand-alone
dynamic stiffness of given matrices.
"""

from __future__ import annotations

import numpy as np

from . import linear
from .linear import (APPROXIMATION, ConnectorGroup, OwnFrequencyModes, connector_groups, modes_at_own_frequency,
                     own_frequency_modes, unit_matrix)

__all__ = ["APPROXIMATION", "ConnectorGroup", "OwnFrequencyModes", "connector_groups", "frequency_dependent_stiffness",
           "modes_at_own_frequency", "own_frequency_modes", "unit_matrix"]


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
