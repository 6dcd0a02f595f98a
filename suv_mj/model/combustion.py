"""Cylinder pressure over the 4-stroke cycle: a table (periodic over 720°), a constant (eq. 5's P), or a single-zone
combustion model with a Wiebe heat release, and the indicated work and IMEP of a curve.

Angles are crank angles after the cylinder's firing TDC (rad), over any 720° span (e.g. −360°…360°); pressures are
absolute (Pa). The single-zone model (Heywood, *Internal Combustion Engine Fundamentals*, McGraw-Hill 1988,
§9.2: the Wiebe function, eq. 9.23, and the first-law heat-release analysis of §10.3, eq. 10.5 without heat loss)
takes one ideal gas of constant γ with ideal valve events at the dead centres (the air-standard cycle of ch. 5):
the intake stroke at the intake pressure, compression and expansion closed, blow-down at BDC to the exhaust
pressure, the exhaust stroke at that pressure. With no heat loss the first law dQ = γ/(γ−1)·p dV + 1/(γ−1)·V dp
integrates exactly to p V^γ = p₀ V₀^γ + (γ−1) ∫ V^(γ−1) dQ, evaluated here as a midpoint Stieltjes sum over the
burnt fraction on a fine grid (it holds for an instantaneous release as well as for a gradual one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .crank import piston_motion
from .engine import CYCLE, table_columns

__all__ = ["REFINE", "PressureCurve", "WiebeCombustion", "burnt_fraction", "cylinder_volume", "imep",
           "indicated_work"]

#: The heat release is summed on a grid this many times finer than the curve's (its error falls as the square).
REFINE = 10


@dataclass(frozen=True, eq=False)
class PressureCurve:
    """Cylinder pressure against crank angle over one cycle, periodic (linear interpolation between points).

    Attributes
    ----------
    angle : (m,) rad after firing TDC, strictly increasing, spanning less than 720° (the wrap-around closes it).
    pressure : (m,) Pa, absolute.
    """

    angle: np.ndarray
    pressure: np.ndarray

    @classmethod
    def from_table(cls, angle, pressure, name: str = "pressure") -> "PressureCurve":
        """A curve from a table: ``angle`` (rad, increasing) against ``pressure`` (Pa, ≥ 0).

        The table covers the cycle when its span is 720° with the same pressure at both ends (the closing point,
        dropped here), or less than 720° with a wrap-around gap no wider than its widest step (a measured cycle
        sampled every 0.5° from −360° to 359.5°). ValueError names ``name`` otherwise.
        """
        a, p = table_columns(angle, pressure, name, ("crank angle", "pressure"), 3)
        span = a[-1] - a[0]
        tol = 1e-9 * CYCLE
        if span > CYCLE + tol:
            raise ValueError(f"{name}: the table spans {math.degrees(span):g} deg, more than one cycle (720 deg)")
        if span >= CYCLE - tol:
            if not math.isclose(p[0], p[-1], rel_tol=1e-6, abs_tol=1e-6 * max(1.0, float(np.max(p)))):
                raise ValueError(f"{name}: the table spans 720 deg but its ends differ ({p[0]:g} and {p[-1]:g} Pa)")
            a, p = a[:-1], p[:-1]
        elif CYCLE - span > np.max(np.diff(a)) * (1 + 1e-9):
            raise ValueError(f"{name}: the table covers {math.degrees(span):g} deg of the 720 deg cycle "
                             f"(a gap of {math.degrees(CYCLE - span):g} deg, wider than its steps)")
        return cls(a.copy(), p.copy())

    @classmethod
    def constant(cls, pressure: float) -> "PressureCurve":
        """The same pressure at every angle: eq. 5's constant P (with a crankcase pressure of 0)."""
        p = float(pressure)
        if not math.isfinite(p) or p < 0:
            raise ValueError(f"pressure: {pressure!r} must be a finite, non-negative pressure (Pa)")
        return cls(np.array([0.0, CYCLE / 3, 2 * CYCLE / 3]), np.full(3, p))

    def __call__(self, angle) -> np.ndarray:
        """Pressure (Pa) at crank angles ``angle`` (rad after firing TDC, any value: periodic over 720°)."""
        return np.interp(np.asarray(angle, dtype=float), self.angle, self.pressure, period=CYCLE)

    @property
    def peak(self) -> float:
        """Pa, the highest pressure of the table."""
        return float(np.max(self.pressure))

    @property
    def peak_angle(self) -> float:
        """rad, where it is reached, wrapped to (−360°, 360°]."""
        a = float(self.angle[np.argmax(self.pressure)])
        return a - CYCLE * math.ceil((a - CYCLE / 2) / CYCLE)


def cylinder_volume(angle, piston_area: float, crank_radius: float, rod_length: float,
                    compression_ratio: float) -> np.ndarray:
    """m³: V(θ) = V_c + A·(l + r − x(θ)), V_c = V_d/(r_c − 1), V_d = 2rA (Heywood eq. 2.4), exact slider-crank."""
    x = piston_motion(angle, crank_radius, rod_length)[0]
    vd = 2.0 * crank_radius * piston_area
    return vd / (compression_ratio - 1.0) + piston_area * (rod_length + crank_radius - x)


def indicated_work(curve, piston_area: float, crank_radius: float, rod_length: float, samples: int = 28800) -> float:
    """J per cylinder per cycle: ∮ p dV = ∮ p(θ)·A·(−dx/dθ) dθ over 720° (the gross-plus-pumping, net work).

    ``curve`` is any callable pressure (Pa) of the crank angle; the integral is a periodic rectangle sum on
    ``samples`` points (spectrally accurate for a smooth curve, second order across a jump).
    """
    theta = np.arange(samples) * (CYCLE / samples)
    dxdt = piston_motion(theta, crank_radius, rod_length)[1]
    return float(np.sum(np.asarray(curve(theta)) * piston_area * -dxdt) * (CYCLE / samples))


def imep(curve, piston_area: float, crank_radius: float, rod_length: float) -> float:
    """Pa: net indicated mean effective pressure, ∮ p dV / V_d (Heywood eq. 2.19)."""
    return indicated_work(curve, piston_area, crank_radius, rod_length) / (2.0 * crank_radius * piston_area)


def burnt_fraction(angle, start: float, duration: float, a: float = 5.0, m: float = 2.0) -> np.ndarray:
    """Wiebe function x_b = 1 − exp(−a·((θ − θ_s)/Δθ)^(m+1)) for θ ≥ θ_s, 0 before (Heywood eq. 9.23).

    It is not cut at θ_s + Δθ: with a = 5, 99.3 % has burnt there and the rest burns on.
    """
    y = np.clip((np.asarray(angle, dtype=float) - start) / duration, 0.0, None)
    return -np.expm1(-a * y ** (m + 1.0))


@dataclass(frozen=True)
class WiebeCombustion:
    """Single-zone combustion with a Wiebe heat release (module docstring), one cylinder, SI.

    Attributes
    ----------
    compression_ratio : r_c = (V_d + V_c)/V_c, above 1.
    intake_pressure : Pa, in the cylinder during the intake stroke and at the start of compression.
    exhaust_pressure : Pa, during the exhaust stroke.
    heat_release : J per cycle the charge receives (fuel energy × combustion efficiency, net of wall heat loss):
        at idle a diesel burns some 8–12 mg of fuel a cycle in a 0.5 L cylinder, about 0.4 kJ at 42.5 MJ/kg.
    start : rad after firing TDC at which the burn starts (negative: before TDC).
    duration : rad, the Wiebe duration Δθ. efficiency : Wiebe a (5). form : Wiebe m (2): Heywood's values.
    gamma : ratio of specific heats of the charge, one value for the cycle (1.3–1.35: Heywood §10.3).
    """

    compression_ratio: float
    intake_pressure: float
    exhaust_pressure: float
    heat_release: float
    start: float
    duration: float
    efficiency: float = 5.0
    form: float = 2.0
    gamma: float = 1.35

    def __post_init__(self):
        self.validate()

    def validate(self, prefix: str = "") -> None:
        """ValueError naming ``prefix`` + the field that is wrong."""
        checks = (("compression_ratio", 1.0, False), ("intake_pressure", 0.0, False),
                  ("exhaust_pressure", 0.0, False), ("heat_release", 0.0, True), ("duration", 0.0, False),
                  ("efficiency", 0.0, False), ("form", -1.0, False), ("gamma", 1.0, False))
        for name, low, inclusive in checks:
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < low or (v == low and not inclusive):
                raise ValueError(f"{prefix}{name}: {v:g} must be {'at least' if inclusive else 'above'} {low:g}")
        start = float(self.start)
        if not math.isfinite(start) or not -math.pi < start < math.pi:
            raise ValueError(f"{prefix}start: {math.degrees(start):g} deg must lie within the closed part of "
                             "the cycle (-180 to 180 deg after firing TDC)")

    def heat_released(self) -> float:
        """J the charge has received by BDC of the expansion stroke: Q·x_b(180°)."""
        return self.heat_release * float(burnt_fraction(math.pi, self.start, self.duration, self.efficiency,
                                                        self.form))

    def pressure_curve(self, piston_area: float, crank_radius: float, rod_length: float,
                       step: float = math.radians(0.1)) -> PressureCurve:
        """The cycle's pressure on a grid of ``step`` (rad) from −360° to 360°, as a :class:`PressureCurve`."""
        g = self.gamma
        n = int(round(CYCLE / step))
        theta = -CYCLE / 2 + np.arange(n) * (CYCLE / n)
        p = np.where(theta < -math.pi, self.intake_pressure, self.exhaust_pressure).astype(float)
        closed = (theta >= -math.pi - 1e-12) & (theta <= math.pi + 1e-12)
        th = theta[closed]
        fine = np.linspace(th[0], th[-1], REFINE * (th.size - 1) + 1)
        vol = cylinder_volume(fine, piston_area, crank_radius, rod_length, self.compression_ratio)
        q = self.heat_release * burnt_fraction(fine, self.start, self.duration, self.efficiency, self.form)
        v_mid = cylinder_volume((fine[1:] + fine[:-1]) / 2, piston_area, crank_radius, rod_length,
                                self.compression_ratio)
        # p V^γ = p₀V₀^γ + (γ−1)·Σ V_mid^(γ−1)·ΔQ: the first law without heat loss (midpoint Stieltjes sum).
        invariant = self.intake_pressure * vol[0] ** g + (g - 1.0) * np.concatenate(
            [[0.0], np.cumsum(v_mid ** (g - 1.0) * np.diff(q))])
        p[closed] = (invariant / vol ** g)[::REFINE]
        return PressureCurve(theta, p)
