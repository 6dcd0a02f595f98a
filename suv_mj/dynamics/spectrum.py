"""Spectra and levels: the harmonic component at the idle frequency and its level in dB (ISO 1683).

The FFT window always spans a whole number of excitation periods sampled with a whole number of steps each,
so the idle frequency falls exactly on a bin and there is no leakage from the excitation itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Spectrum", "amplitude_spectrum", "harmonic", "level_db", "reference_text"]


def harmonic(signal: np.ndarray, periods: int) -> complex:
    """Complex amplitude (peak) of the component that completes ``periods`` cycles in ``signal``.

    ``len(signal)`` must be a multiple of ``periods``: the window is a whole number of periods.
    """
    n = len(signal)
    if periods < 1 or n % periods:
        raise ValueError(f"window of {n} samples is not a whole number of {periods} periods")
    return complex(2.0 * np.fft.rfft(signal)[periods] / n)


def level_db(amplitude, reference: float):
    """Level of a harmonic of peak ``amplitude``: 20·log10(rms / reference), rms = amplitude/√2.

    A scalar gives a float; an array of amplitudes (a batch of designs) gives an array of levels.
    """
    out = 20.0 * np.log10(np.abs(amplitude) / np.sqrt(2.0) / reference)
    return float(out) if np.ndim(out) == 0 else out


def reference_text(reference: float) -> str:
    """The dB reference of an acceleration level as printed: ``"1 um/s^2"``, ``"1 m/s^2"``, ``"0.5 mm/s^2"``.

    Parameters
    ----------
    reference : float
        The reference acceleration (m/s²), ``seat.level_reference``.
    """
    for unit, scale in (("m/s^2", 1.0), ("mm/s^2", 1e-3), ("um/s^2", 1e-6), ("nm/s^2", 1e-9)):
        if abs(reference) >= scale * (1 - 1e-12):
            return f"{reference / scale:.6g} {unit}"
    return f"{reference:.6g} m/s^2"


@dataclass(frozen=True, eq=False)
class Spectrum:
    """One-sided amplitude (peak) spectrum: ``frequency_hz`` and ``amplitude`` (signal units)."""

    frequency_hz: np.ndarray
    amplitude: np.ndarray


def amplitude_spectrum(signal: np.ndarray, dt: float) -> Spectrum:
    """Peak-amplitude spectrum of ``signal`` sampled at ``dt`` (rectangular window)."""
    n = len(signal)
    amp = 2.0 * np.abs(np.fft.rfft(signal)) / n
    amp[0] /= 2.0
    return Spectrum(np.fft.rfftfreq(n, dt), amp)
