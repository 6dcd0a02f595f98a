"""ISO 2631-1:1997 evaluation of whole-body vibration: the frequency weightings Wk (z) and Wd (x, y), the weighted
r.m.s., the vibration total value and the maximum transient vibration value (MTVV).

The weightings are the standard's Annex A definitions (the same parameters as ISO 8041:2005 Table 3.1): a band
limitation (second-order Butterworth high pass at f1 = 0.4 Hz and low pass at f2 = 100 Hz), an acceleration–
velocity transition H_t(s) = (1 + s/ω3)/(1 + s/(Q4 ω4) + s²/ω4²) and, for Wk, an upward step
H_s(s) = (1 + s/(Q5 ω5) + s²/ω5²)/(1 + s/(Q6 ω6) + s²/ω6²)·(ω5/ω6)². Two realisations for a sampled record:

- ``"fft"`` (default): the exact analogue weighting, applied in the frequency domain to the record padded with
  zeros (the record is taken as zero before and after; the padding outlasts the 0.4 Hz high pass's impulse
  response, so nothing wraps around). Magnitude and phase are the analogue filter's at every bin.
- ``"periodic"``: the same exact weighting on a record that is one period of a periodic signal (a steady idle
  recorded over whole engine cycles): no padding, no edges, no start-up.
- ``"iir"``: a causal digital filter as an instrument would run it, each second-order section by the bilinear
  transform pre-warped at its own corner frequency. Its start-up transient lasts a few seconds (the 0.4 Hz high
  pass): run it on records that start at rest, or discard their first seconds.

The vibration total value a_v = √(k_x² a_wx² + k_y² a_wy² + k_z² a_wz²) (eq. 10) takes the seat-surface factors of
clause 8.2.2 for **comfort** (k = 1, 1, 1) by default: idle shake is a comfort question, and the health factors of
clause 7.2.2 (k_x = k_y = 1.4, k_z = 1) belong to daily exposures well above idle levels; both are offered, and the
factors at the feet (0.25, 0.25, 0.4) for a point on the floor under the feet. The running r.m.s. is the linear
integration of eq. 2 (τ = 1 s), MTVV its maximum (eq. 3); the standard calls for its additional methods where
MTVV/a_w exceeds 1.5 (clause 6.3.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["AXIS_WEIGHTINGS", "FACTORS", "SeatVibration", "WEIGHTINGS", "Weighting", "mtvv", "running_rms",
           "seat_vibration", "third_octave_centres", "vibration_total_value", "weight", "weighted_rms"]


@dataclass(frozen=True)
class Weighting:
    """One ISO 2631-1 frequency weighting (Annex A): corner frequencies (Hz) and quality factors; ``inf`` drops a
    section (Wd has no upward step)."""

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float = math.inf
    q5: float = 1.0
    f6: float = math.inf
    q6: float = 1.0

    def sections(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """The analogue sections as (numerator, denominator in descending powers of s, pre-warping ω rad/s)."""
        w1, w2, w3, w4 = (2 * math.pi * f for f in (self.f1, self.f2, self.f3, self.f4))
        q1 = 1 / math.sqrt(2)
        out = [(np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / q1, w1**2]), w1),
               (np.array([0.0, 0.0, w2**2]), np.array([1.0, w2 / q1, w2**2]), w2),
               (np.array([0.0, 1 / w3 if math.isfinite(w3) else 0.0, 1.0]),
                np.array([1 / w4**2, 1 / (self.q4 * w4), 1.0]), w4)]
        if math.isfinite(self.f5):
            w5, w6 = 2 * math.pi * self.f5, 2 * math.pi * self.f6
            out.append((np.array([1 / w5**2, 1 / (self.q5 * w5), 1.0]) * (w5 / w6) ** 2,
                        np.array([1 / w6**2, 1 / (self.q6 * w6), 1.0]), math.sqrt(w5 * w6)))
        return out

    def response(self, frequency_hz) -> np.ndarray:
        """The analogue weighting W(i2πf), complex, at ``frequency_hz``."""
        s = 2j * math.pi * np.asarray(frequency_hz, dtype=float)
        h = np.ones_like(s)
        for b, a, _ in self.sections():
            h = h * np.polyval(b, s) / np.polyval(a, s)
        return h

    def sos(self, dt: float) -> np.ndarray:
        """Second-order sections (scipy's ``sosfilt`` layout) of the ``"iir"`` realisation at step ``dt`` (s)."""
        from scipy.signal import bilinear, tf2sos

        rows = []
        for b, a, w0 in self.sections():
            # Pre-warped bilinear transform: s = w0/tan(w0 dt/2)·(z − 1)/(z + 1), exact at w0.
            fs = w0 / (2 * math.tan(w0 * dt / 2))
            bz, az = bilinear(b, a, fs)
            rows.append(tf2sos(bz, az)[0])
        return np.vstack(rows)


#: ISO 2631-1:1997 Annex A, Table A.2 (= ISO 8041:2005 Table 3.1): Wk vertical (z), Wd horizontal (x, y).
WEIGHTINGS = {"Wk": Weighting("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
              "Wd": Weighting("Wd", 0.4, 100.0, 2.0, 2.0, 0.63)}
#: The weighting of each axis of a seated person's seat surface (clause 8.2.2): x, y horizontal, z vertical.
AXIS_WEIGHTINGS = ("Wd", "Wd", "Wk")
#: Multiplying factors k_x, k_y, k_z of eq. 10: comfort on the seat surface (8.2.2.2), health (7.2.2), the feet
#: of a seated person for comfort (8.2.2.2).
FACTORS = {"comfort": (1.0, 1.0, 1.0), "health": (1.4, 1.4, 1.0), "feet": (0.25, 0.25, 0.4)}


def third_octave_centres(low: float = 0.5, high: float = 80.0) -> tuple[np.ndarray, np.ndarray]:
    """(nominal, exact) one-third-octave band centres (Hz) from ``low`` to ``high``: exact 10^(n/10) (IEC 61260),
    nominal as printed in the standard's tables."""
    n = np.arange(round(10 * math.log10(low)), round(10 * math.log10(high)) + 1)
    exact = 10.0 ** (n / 10.0)
    mantissa = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)
    nominal = np.array([mantissa[k % 10] * 10.0 ** (k // 10) for k in n])
    return nominal, exact


def _weighting(weighting) -> Weighting:
    if isinstance(weighting, Weighting):
        return weighting
    try:
        return WEIGHTINGS[weighting]
    except KeyError:
        raise ValueError(f"weighting: {weighting!r} is not one of {', '.join(WEIGHTINGS)}") from None


def weight(signal, dt: float, weighting, method: str = "fft") -> np.ndarray:
    """The frequency-weighted time history of ``signal`` (axis 0 is time, step ``dt`` s) under ``weighting`` (a
    :class:`Weighting` or its name), by ``method`` ``"fft"``, ``"periodic"`` or ``"iir"`` (module docstring)."""
    w = _weighting(weighting)
    x = np.asarray(signal, dtype=float)
    if method == "iir":
        from scipy.signal import sosfilt

        return sosfilt(w.sos(dt), x, axis=0)
    if method not in ("fft", "periodic"):
        raise ValueError(f"method: {method!r} is not 'fft', 'periodic' or 'iir'")
    n = x.shape[0]
    pad = n + int(math.ceil(20.0 / dt))  # 20 s of zeros: the 0.4 Hz high pass's response has died out by then
    size = n if method == "periodic" else 1 << int(math.ceil(math.log2(pad)))
    h = w.response(np.fft.rfftfreq(size, dt))
    h = h.reshape(h.shape + (1,) * (x.ndim - 1))
    return np.fft.irfft(np.fft.rfft(x, n=size, axis=0) * h, n=size, axis=0)[:n]


def weighted_rms(signal, dt: float, weighting, method: str = "fft") -> np.ndarray | float:
    """a_w (eq. 1): the r.m.s. of the weighted history over the record (per column for a 2-D ``signal``)."""
    aw = np.sqrt(np.mean(weight(signal, dt, weighting, method) ** 2, axis=0))
    return float(aw) if np.ndim(aw) == 0 else aw


def running_rms(signal, dt: float, tau: float = 1.0) -> np.ndarray:
    """a_w(t₀) = [1/τ ∫_{t₀−τ}^{t₀} a_w²(t) dt]^½ (eq. 2, linear integration) at every sample of ``signal`` (axis
    0), the record taken as zero before its start; each sample stands for its step (rectangle rule)."""
    x = np.asarray(signal, dtype=float)
    if not (math.isfinite(tau) and tau > 0):
        raise ValueError(f"tau: {tau!r} s must be positive")
    k = max(1, int(round(tau / dt)))
    c = np.cumsum(x**2, axis=0)
    shifted = np.concatenate([np.zeros((k,) + x.shape[1:]), c[:-k]]) if k < len(x) else np.zeros_like(c)
    return np.sqrt(np.clip(c - shifted[: len(c)], 0.0, None) * dt / tau)


def mtvv(signal, dt: float, tau: float = 1.0) -> np.ndarray | float:
    """The maximum transient vibration value, max over t₀ of :func:`running_rms` (eq. 3), per column."""
    m = np.max(running_rms(signal, dt, tau), axis=0)
    return float(m) if np.ndim(m) == 0 else m


def vibration_total_value(aw, factors="comfort") -> float:
    """a_v = √(Σ k_j² a_wj²) (eq. 10) of the three axes' weighted r.m.s. ``aw`` (x, y, z), with ``factors`` a name
    of :data:`FACTORS` or three numbers."""
    k = np.asarray(FACTORS[factors] if isinstance(factors, str) else factors, dtype=float)
    a = np.asarray(aw, dtype=float)
    if k.shape != (3,) or a.shape[-1:] != (3,):
        raise ValueError("factors: expected three factors for three axes (x, y, z)")
    return float(np.sqrt(np.sum((k * a) ** 2)))


@dataclass(frozen=True, eq=False)
class SeatVibration:
    """The ISO 2631-1 values of a three-axis history: ``weighted_rms`` (3,) m/s² (x, y, z; Wd, Wd, Wk),
    ``total`` a_v (m/s²) with ``factors`` (their name and values), ``mtvv`` (3,) m/s² (τ = ``tau`` s), ``method``."""

    weighted_rms: np.ndarray
    total: float
    factors: str
    factor_values: tuple[float, float, float]
    mtvv: np.ndarray
    tau: float
    method: str

    @property
    def mtvv_ratio(self) -> np.ndarray:
        """(3,) MTVV/a_w per axis: above 1.5 the basic method underestimates (clause 6.3.3)."""
        return np.divide(self.mtvv, self.weighted_rms, out=np.full(3, np.nan), where=self.weighted_rms > 0)

    def to_dict(self) -> dict:
        axes = ("x", "y", "z")
        return {"weighted_rms_m_s2": dict(zip(axes, map(float, self.weighted_rms))),
                "weightings": dict(zip(axes, AXIS_WEIGHTINGS)), "vibration_total_value_m_s2": self.total,
                "factors": self.factors, "factor_values": list(self.factor_values),
                "mtvv_m_s2": dict(zip(axes, map(float, self.mtvv))), "tau_s": self.tau, "method": self.method}


def seat_vibration(accel, dt: float, factors="comfort", *, method: str = "fft", tau: float = 1.0) -> SeatVibration:
    """ISO 2631-1 values of ``accel`` (n, 3) m/s² in x, y, z at step ``dt`` (s): weighted r.m.s. per axis (Wd, Wd,
    Wk), the vibration total value with ``factors`` and the MTVV per axis."""
    a = np.asarray(accel, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError("accel: expected an (n, 3) history in x, y, z")
    weighted = np.column_stack([weight(a[:, j], dt, AXIS_WEIGHTINGS[j], method) for j in range(3)])
    aw = np.sqrt(np.mean(weighted**2, axis=0))
    k = tuple(float(x) for x in (FACTORS[factors] if isinstance(factors, str) else factors))
    name = factors if isinstance(factors, str) else "declared"
    return SeatVibration(aw, vibration_total_value(aw, k), name, k, np.asarray(mtvv(weighted, dt, tau)), tau, method)
