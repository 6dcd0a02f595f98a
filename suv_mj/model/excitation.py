"""The engine's gas torque (paper eqs. 5–6): one cylinder, the four-cylinder sum, and the idle excitation.

With ω the crankshaft speed, one cylinder gives M = P A r (sin ωt + (r/2l) sin 2ωt) (eq. 5). Four cylinders
firing in two pairs 180° apart cancel the first order and leave M_t = (2 P A r² / l) sin 2ωt (eq. 6). The
paper excites the model with 1 % of that at the idle frequency 2ω = 2π·27.7 Hz (erratum 1).
"""

from __future__ import annotations

import numpy as np

from . import Excitation

__all__ = ["cylinder_torque", "drive_name", "drive_unit", "engine_torque", "gas_torque", "gas_torque_amplitude",
           "full_gas_torque_amplitude"]


def cylinder_torque(t, crank_speed: float, pressure: float, piston_area: float, crank_radius: float,
                    rod_length: float, phase: float = 0.0):
    """Gas torque of one cylinder, eq. 5 (N·m); ``crank_speed`` ω in rad/s, ``phase`` in crank radians."""
    theta = crank_speed * np.asarray(t, dtype=float) + phase
    return pressure * piston_area * crank_radius * (
        np.sin(theta) + crank_radius / (2.0 * rod_length) * np.sin(2.0 * theta))


def engine_torque(t, crank_speed: float, pressure: float, piston_area: float, crank_radius: float,
                  rod_length: float):
    """Sum of eq. 5 over four cylinders in two pairs 180° apart (cylinders 1, 4 at 0; 2, 3 at π), N·m."""
    return sum(cylinder_torque(t, crank_speed, pressure, piston_area, crank_radius, rod_length, phase)
               for phase in (0.0, np.pi, np.pi, 0.0))


def full_gas_torque_amplitude(ex: Excitation) -> float:
    """2 P A r² / l of eq. 6 (N·m): the second-order amplitude of the whole gas torque.

    Raises
    ------
    ValueError
        When the file gives the drive's amplitude instead of eq. 6's inputs.
    """
    if ex.pressure is None:
        raise ValueError("the model gives excitation.amplitude, not the gas-torque inputs of eq. 6")
    return 2.0 * ex.pressure * ex.piston_area * ex.crank_radius ** 2 / ex.rod_length


def gas_torque_amplitude(ex: Excitation) -> float:
    """The drive's amplitude (N·m, or N on a translation): ``excitation.amplitude`` when the file gives it, else the
    exciting share of eq. 6, ``fraction`` × 2PAr²/l (the paper: 1 % → 17.2 N·m)."""
    if ex.has_orders:
        raise ValueError("the excitation is its components' and engine's orders (issue 34): their main-order drive "
                         "is suv_mj.dynamics.orders.main_force, not the paper's single amplitude")
    if ex.amplitude is not None:
        return ex.amplitude
    return ex.fraction * full_gas_torque_amplitude(ex)


def gas_torque(t, ex: Excitation):
    """Excitation M(t) = amplitude · sin(2π f t), f = ``ex.frequency`` (27.7 Hz = 2ω), N·m (N on a translation)."""
    return gas_torque_amplitude(ex) * np.sin(2.0 * np.pi * ex.frequency * np.asarray(t, dtype=float))


def drive_unit(ex: Excitation, ascii: bool = False) -> str:
    """The drive's unit: ``N·m`` on a rotation (a torque), ``N`` on a translation (a force); ``ascii``: ``N*m``."""
    if ex.drive.rpartition(".")[2].startswith("r"):
        return "N*m" if ascii else "N·m"
    return "N"


def drive_name(ex: Excitation) -> str:
    """What the drive is called in the lines the commands print: the ``gas torque`` on a rotation, the ``drive
    force`` on a translation."""
    return "gas torque" if drive_unit(ex) == "N·m" else "drive force"
