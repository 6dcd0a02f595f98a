"""Spectra and levels: the harmonic component at the idle frequency and its level in dB (ISO 1683).

The FFT window always spans a whole number of excitation periods sampled with a whole number of steps each,
so the idle frequency falls exactly on a bin and there is no leakage from the excitation itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..util.numbers import significant

__all__ = ["Spectrum", "amplitude_spectrum", "db_ratio", "harmonic", "level_db", "reference_text"]


def harmonic(signal: np.ndarray, periods: int) -> complex:
    """Complex amplitude (peak) of the component that completes ``periods`` cycles in ``signal``.

    ``len(signal)`` must be a multiple of ``periods``: the window is a whole number of periods.
    """
    n = len(signal)
    if periods < 1 or n % periods:
        raise ValueError(f"window of {n} samples is not a whole number of {periods} periods")
    return complex(2.0 * np.fft.rfft(signal)[periods] / n)


def level_db(amplitude, reference: float):
    """Level (dB) of a harmonic of peak ``amplitude``: 20·log10(rms / reference), rms = |amplitude|/√2 (ISO 1683).

    The one dB level of the package. ``amplitude``: a peak amplitude (complex or real, any unit) or an array of
    them; ``reference``: the reference rms value in the same unit (``seat.level_reference``, 1 µm/s²). Returns a
    float for one amplitude, an array for an array.
    """
    level = 20.0 * np.log10(np.abs(amplitude) / np.sqrt(2.0) / reference)
    return float(level) if np.ndim(level) == 0 else level


def db_ratio(value, reference):
    """20·log10(|value| / |reference|) (dB): a level change between two amplitudes, or a magnitude against a
    reference of the same kind (an FRF in dB re 1 (µm/s²)/(N·m)); no rms factor, as both sides share it.

    Floats give a float, arrays an array.
    """
    ratio = 20.0 * np.log10(np.abs(value) / np.abs(reference))
    return float(ratio) if np.ndim(ratio) == 0 else ratio


def reference_text(reference: float) -> str:
    """The dB reference of an acceleration level as printed: ``"1 um/s^2"``, ``"1 m/s^2"``, ``"0.5 mm/s^2"``.

    Parameters
    ----------
    reference : float
        The reference acceleration (m/s²), ``seat.level_reference``.
    """
    for unit, scale in (("m/s^2", 1.0), ("mm/s^2", 1e-3), ("um/s^2", 1e-6), ("nm/s^2", 1e-9)):
        if abs(reference) >= scale * (1 - 1e-12):
            return f"{significant(reference / scale, 6)} {unit}"
    return f"{significant(reference, 6)} m/s^2"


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
