"""Spectra and levels: the harmonic component at the idle frequency and its level in dB (ISO 1683), and the
averaged linear spectrum of a record with the level of each excitation order.

The FFT window of the harmonic runs always spans a whole number of excitation periods sampled with a whole number
of steps each, so the idle frequency falls exactly on a bin and there is no leakage from the excitation itself.
The linear spectrum (:func:`linear_spectrum`) is a Hann-windowed, averaged (Welch) amplitude spectrum for records
whose tones need not fall on bins: its amplitudes are scaled by the window's coherent gain, and an order's
amplitude sums the power of the bins around it divided by the window's noise bandwidth, which recovers a tone's
amplitude wherever it falls between bins (:meth:`LinearSpectrum.tone_amplitude`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..util.numbers import significant

__all__ = ["LinearSpectrum", "Spectrum", "amplitude_spectrum", "bin_amplitudes", "db_ratio", "harmonic", "level_db",
           "linear_spectrum", "order_levels", "reference_text", "rms"]


def harmonic(signal: np.ndarray, periods: int) -> complex:
    """Complex amplitude (peak) of the component that completes ``periods`` cycles in ``signal``.

    ``len(signal)`` must be a multiple of ``periods``: the window is a whole number of periods.
    """
    n = len(signal)
    if periods < 1 or n % periods:
        raise ValueError(f"window of {n} samples is not a whole number of {periods} periods")
    return complex(bin_amplitudes(signal, [periods])[0])


def bin_amplitudes(signal, bins) -> np.ndarray:
    """Complex amplitudes (peak) of the components completing each of ``bins`` whole cycles in ``signal`` (axis 0:
    a window of whole cycles of every one, e.g. whole engine cycles for every order): 2·X[bin]/n."""
    x = np.asarray(signal, dtype=float)
    return 2.0 * np.fft.rfft(x, axis=0)[np.asarray(bins, dtype=int)] / x.shape[0]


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


def rms(signal) -> np.ndarray | float:
    """The overall r.m.s. of a record (axis 0 is time; per column for a 2-D record)."""
    r = np.sqrt(np.mean(np.asarray(signal, dtype=float) ** 2, axis=0))
    return float(r) if np.ndim(r) == 0 else r


@dataclass(frozen=True, eq=False)
class LinearSpectrum:
    """An averaged, Hann-windowed one-sided linear spectrum (peak amplitude, signal units) of a record.

    Attributes
    ----------
    frequency_hz : (m,) bin frequencies. amplitude : (m,) or (m, k) peak amplitude per bin (per column), the power
    average of the segments' magnitudes scaled by the window's coherent gain (a tone on a bin reads its amplitude).
    segment : samples per segment; overlap : share of a segment the next one overlaps (0.5); averages : segments
    averaged; dt : s; window : ``"hann"``; enbw_bins : the window's equivalent noise bandwidth in bins (1.5).
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    segment: int
    overlap: float
    averages: int
    dt: float
    window: str = "hann"
    enbw_bins: float = 1.5

    @property
    def resolution_hz(self) -> float:
        """Hz between bins: 1/(segment·dt)."""
        return 1.0 / (self.segment * self.dt)

    def tone_amplitude(self, frequency_hz: float, bins: int = 3):
        """Peak amplitude of a tone at ``frequency_hz`` (per column): √(Σ A_k² / ENBW) over the bins within
        ``bins`` of it. Hann's leakage beyond three bins holds under 1e-4 of the power (0.0005 dB)."""
        centre = frequency_hz / self.resolution_hz
        k = np.arange(max(0, int(np.floor(centre)) - bins + 1),
                      min(len(self.frequency_hz), int(np.ceil(centre)) + bins))
        return np.sqrt(np.sum(self.amplitude[k] ** 2, axis=0) / self.enbw_bins)


def linear_spectrum(signal, dt: float, segment: int | None = None, overlap: float = 0.5) -> LinearSpectrum:
    """The averaged linear spectrum of ``signal`` (axis 0 is time, step ``dt``): Hann segments of ``segment``
    samples (default the whole record: one average), overlapping by ``overlap``, power-averaged."""
    x = np.asarray(signal, dtype=float)
    n = x.shape[0]
    seg = n if segment is None else int(segment)
    if not 4 <= seg <= n:
        raise ValueError(f"segment: {seg} samples must lie between 4 and the record's {n}")
    if not 0.0 <= overlap < 1.0:
        raise ValueError(f"overlap: {overlap!r} must lie in [0, 1)")
    hop = max(1, int(round(seg * (1.0 - overlap))))
    starts = range(0, n - seg + 1, hop)
    w = np.hanning(seg + 1)[:seg]  # periodic Hann: the DFT-even window, exact gain 0.5 and bandwidth 1.5 bins
    w = w.reshape((seg,) + (1,) * (x.ndim - 1))
    power = sum(np.abs(np.fft.rfft(x[s:s + seg] * w, axis=0)) ** 2 for s in starts) / len(starts)
    amp = np.sqrt(power) * 2.0 / np.sum(w)
    amp[0] /= 2.0
    enbw = seg * float(np.sum(w**2)) / float(np.sum(w)) ** 2
    return LinearSpectrum(np.fft.rfftfreq(seg, dt), amp, seg, float(overlap), len(starts), float(dt), "hann", enbw)


def order_levels(spectrum: LinearSpectrum, frequencies_hz, reference: float, bins: int = 3) -> np.ndarray:
    """dB re ``reference`` (r.m.s., :func:`level_db`) of the tone at each of ``frequencies_hz`` (the excitation
    orders), from :meth:`LinearSpectrum.tone_amplitude`: (len(frequencies),) or (len, k) for k columns."""
    return np.array([level_db(spectrum.tone_amplitude(f, bins), reference) for f in np.atleast_1d(frequencies_hz)])
