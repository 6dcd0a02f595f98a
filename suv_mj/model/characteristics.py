"""Connector characteristics as suppliers give them: a dynamic-stiffness table and a force–deflection curve.

Both are frozen, SI, checked when built: a bad value raises ``ValueError`` whose message starts with the field's name
(``frequency: …``), so that the loader can put the model-file key in front of it. The parametric hydraulic mount is
in :mod:`~suv_mj.model.hydromount`; the time-domain realisations of all three are in ``suv_mj.dynamics``.

Sign convention, along the connector's line of action (``direction``, from ``body_a`` to ``body_b``): the deflection
x is the extension of the connector (body_b moving away from body_a, m), the force F its tension (N); compression is
x < 0, F < 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ForceCurve", "StiffnessTable", "OUTSIDE_RULES"]

#: What a table gives outside its band: ``refuse`` (a ValueError that names the band) or ``hold`` (the end row's
#: |K*| and δ, constant beyond it).
OUTSIDE_RULES = ("refuse", "hold")


def _array(name: str, values, *, rows: int | None = None) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"{name}: expected a list of numbers, got an array of shape {a.shape}")
    if rows is not None and len(a) != rows:
        raise ValueError(f"{name}: {len(a)} rows, but the first column has {rows}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ValueError(f"{name}: row {bad[0] + 1} is not a finite number ({a[bad[0]]})")
    return a


def _increasing(name: str, a: np.ndarray, unit: str) -> None:
    step = np.flatnonzero(np.diff(a) <= 0)
    if step.size:
        i = step[0] + 1
        raise ValueError(f"{name}: not increasing at row {i + 1} ({a[i]:.6g} {unit} after {a[i - 1]:.6g} {unit})")


@dataclass(frozen=True, eq=False)
class StiffnessTable:
    """A data sheet's dynamic stiffness: |K*| (N/m) and loss angle δ (degrees) against frequency (Hz).

    K*(f) = |K*|·(cos δ + i sin δ) = K' + iK''. Between rows it is interpolated linearly in log-frequency, in log |K*|
    and in δ (a power law in |K*| and a loss angle linear in log f between the measured points, the shape rubber's
    data sheets have); outside the band [first, last] row the rule ``outside`` applies (:data:`OUTSIDE_RULES`).

    Attributes
    ----------
    frequency : (n,) Hz, strictly increasing, positive; magnitude : (n,) |K*| N/m, positive;
    loss_angle : (n,) δ in degrees, 0–90; outside : ``refuse`` or ``hold``.
    """

    frequency: np.ndarray
    magnitude: np.ndarray
    loss_angle: np.ndarray
    outside: str = "refuse"

    def __post_init__(self):
        f = _array("frequency", self.frequency)
        if len(f) < 2:
            raise ValueError(f"frequency: a table needs at least 2 rows, got {len(f)}")
        k = _array("magnitude", self.magnitude, rows=len(f))
        d = _array("loss_angle", self.loss_angle, rows=len(f))
        if f[0] <= 0:
            raise ValueError(f"frequency: row 1 is {f[0]:.6g} Hz; frequencies must be positive")
        _increasing("frequency", f, "Hz")
        if np.any(k <= 0):
            i = int(np.flatnonzero(k <= 0)[0])
            raise ValueError(f"magnitude: row {i + 1} is {k[i]:.6g} N/m; |K*| must be positive")
        out = np.flatnonzero((d < 0) | (d > 90))
        if out.size:
            i = int(out[0])
            raise ValueError(f"loss_angle: row {i + 1} is {d[i]:.6g}°, outside 0–90°")
        if self.outside not in OUTSIDE_RULES:
            raise ValueError(f"outside: {self.outside!r} is not one of {', '.join(OUTSIDE_RULES)}")
        for name, a in (("frequency", f), ("magnitude", k), ("loss_angle", d)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @classmethod
    def from_complex(cls, frequency, stiffness, outside: str = "refuse") -> "StiffnessTable":
        """The table of complex stiffnesses K* (N/m) sampled at ``frequency`` (Hz), e.g. from a parametric model."""
        k = np.asarray(stiffness, dtype=complex)
        return cls(np.asarray(frequency, float), np.abs(k), np.degrees(np.angle(k)), outside)

    @property
    def band(self) -> tuple[float, float]:
        """The first and last row's frequency (Hz)."""
        return float(self.frequency[0]), float(self.frequency[-1])

    def complex_stiffness(self, frequency_hz) -> np.ndarray | complex:
        """K*(f) (N/m, complex) at ``frequency_hz`` (a number or an array), by the table's interpolation rule.

        Raises ``ValueError`` for a frequency outside the band when ``outside`` is ``refuse``.
        """
        f = np.asarray(frequency_hz, dtype=float)
        lo, hi = self.band
        if self.outside == "refuse" and (np.any(f < lo * (1 - 1e-12)) or np.any(f > hi * (1 + 1e-12))):
            bad = f[(f < lo) | (f > hi)].ravel()[0]
            raise ValueError(f"frequency: {bad:.6g} Hz is outside the table's band {lo:.6g}–{hi:.6g} Hz "
                             "(declare outside = \"hold\" to hold its end rows)")
        x = np.log(np.clip(f, lo, hi))
        lf = np.log(self.frequency)
        mag = np.exp(np.interp(x, lf, np.log(self.magnitude)))
        delta = np.radians(np.interp(x, lf, self.loss_angle))
        k = mag * np.exp(1j * delta)
        return complex(k) if k.ndim == 0 else k

    def to_dict(self) -> dict:
        """JSON-ready: the three columns and the rule."""
        return {"frequency_hz": self.frequency.tolist(), "magnitude_n_per_m": self.magnitude.tolist(),
                "loss_angle_deg": self.loss_angle.tolist(), "outside": self.outside}


@dataclass(frozen=True, eq=False)
class ForceCurve:
    """A force–deflection curve along the line of action: a table through (0, 0), strictly increasing, possibly
    asymmetric, with optional snubbers.

    Between rows the force is linear in the deflection; beyond the end rows the end segments continue. A snubber
    adds its rate beyond its gap: in compression k·(x + gap) for x < −gap, in tension k·(x − gap) for x > gap (its
    contact is a kink, a piecewise-linear curve all the same). See the module docstring for the signs.

    Attributes
    ----------
    deflection : (n,) m, strictly increasing, with one row at 0; force : (n,) N, strictly increasing, 0 at x = 0.
    compression_gap, tension_gap : m, > 0 (distance from rest to the snubber), or None (no snubber).
    compression_rate, tension_rate : N/m, > 0, each snubber's rate (given exactly when its gap is).
    """

    deflection: np.ndarray
    force: np.ndarray
    compression_gap: float | None = None
    compression_rate: float | None = None
    tension_gap: float | None = None
    tension_rate: float | None = None

    def __post_init__(self):
        x = _array("deflection", self.deflection)
        if len(x) < 2:
            raise ValueError(f"deflection: a curve needs at least 2 rows, got {len(x)}")
        F = _array("force", self.force, rows=len(x))
        zero = np.flatnonzero(x == 0)
        if not zero.size:
            raise ValueError("deflection: the curve must pass through zero (a row with deflection 0)")
        _increasing("deflection", x, "m")
        if F[zero[0]] != 0:
            raise ValueError(f"force: the curve must pass through zero (the force at deflection 0 is "
                             f"{F[zero[0]]:.6g} N)")
        _increasing("force", F, "N")
        for side in ("compression", "tension"):
            gap, rate = getattr(self, f"{side}_gap"), getattr(self, f"{side}_rate")
            if (gap is None) != (rate is None):
                given, missing = (f"{side}_gap", f"{side}_rate") if rate is None else (f"{side}_rate", f"{side}_gap")
                raise ValueError(f"{missing}: a snubber needs both its gap and its rate ({given} is given)")
            for name, v in ((f"{side}_gap", gap), (f"{side}_rate", rate)):
                if v is not None and not (np.isfinite(v) and v > 0):
                    raise ValueError(f"{name}: {v} must be a positive finite number")
        for name, a in (("deflection", x), ("force", F)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def kinks(self) -> tuple[float, np.ndarray, np.ndarray]:
        """The curve as a sum of deadband springs: (k₀, breakpoints b (m), slope changes Δ (N/m)).

        F(x) = k₀·x + Σ_{b>0} Δ_b·max(0, x − b) + Σ_{b≤0} Δ_b·min(0, x − b): k₀ is the slope just above zero, each
        Δ the change of slope going outward from zero at b (b = 0 itself when the two sides' slopes differ there),
        the snubbers included. A Δ may be negative where the curve softens. The MuJoCo realisation is this sum.
        """
        x, F = self.deflection, self.force
        slopes = np.diff(F) / np.diff(x)
        i0 = int(np.flatnonzero(x == 0)[0])
        k_up = float(slopes[min(i0, len(slopes) - 1)])
        k_down = float(slopes[max(i0 - 1, 0)])
        pts, dks = [], []
        if k_down != k_up:
            pts.append(0.0)
            dks.append(k_down - k_up)
        tiny = 1e-9 * float(np.max(np.abs(slopes)))  # collinear rows computed in floating point are no kink
        if abs(k_down - k_up) <= tiny:
            pts, dks = [], []
        for i in range(1, len(x) - 1):
            if x[i] == 0:
                continue
            outer, inner = (slopes[i], slopes[i - 1]) if x[i] > 0 else (slopes[i - 1], slopes[i])
            if abs(outer - inner) > tiny:
                pts.append(float(x[i]))
                dks.append(float(outer - inner))
        if self.compression_gap is not None:
            pts.append(-self.compression_gap)
            dks.append(self.compression_rate)
        if self.tension_gap is not None:
            pts.append(self.tension_gap)
            dks.append(self.tension_rate)
        order = np.argsort(pts, kind="stable")
        return k_up, np.asarray(pts, float)[order], np.asarray(dks, float)[order]

    def force_at(self, deflection) -> np.ndarray | float:
        """F(x), N: the tension at extension ``deflection`` (m), snubbers included."""
        x = np.asarray(deflection, dtype=float)
        k0, pts, dks = self.kinks()
        F = k0 * x
        for b, dk in zip(pts, dks):
            F = F + (dk * np.maximum(0.0, x - b) if b > 0 else dk * np.minimum(0.0, x - b))
        return float(F) if F.ndim == 0 else F

    def tangent_stiffness(self, deflection) -> np.ndarray | float:
        """dF/dx (N/m) at ``deflection`` (m); at a kink, the mean of the slopes either side."""
        x = np.asarray(deflection, dtype=float)
        k0, pts, dks = self.kinks()

        def slope(right: bool) -> np.ndarray:  # the derivative from the right (or the left) of x
            k = np.full(x.shape, k0)
            for b, dk in zip(pts, dks):
                if b > 0:
                    k = k + dk * ((x >= b) if right else (x > b))
                else:
                    k = k + dk * ((x < b) if right else (x <= b))
            return k

        k = 0.5 * (slope(True) + slope(False))
        return float(k) if k.ndim == 0 else k

    def deflection_at(self, force) -> np.ndarray | float:
        """x(F), m: the curve's inverse, the deflection under a static tension ``force`` (N, < 0 in compression)."""
        F = np.asarray(force, dtype=float)
        _, pts, _ = self.kinks()
        xs = np.unique(np.concatenate([pts, [0.0], self.deflection]))
        Fs = self.force_at(xs)
        x = np.interp(F, Fs, xs)
        x = np.where(F < Fs[0], xs[0] + (F - Fs[0]) / self.tangent_stiffness(xs[0] - 1.0), x)
        x = np.where(F > Fs[-1], xs[-1] + (F - Fs[-1]) / self.tangent_stiffness(xs[-1] + 1.0), x)
        return float(x) if x.ndim == 0 else x

    def about(self, deflection: float) -> "ForceCurve":
        """The curve about the operating point x₀ = ``deflection`` (m): δ ↦ F(x₀ + δ) − F(x₀), itself a curve through
        zero with the snubbers folded into its rows (the time domain realises a preloaded mount as this)."""
        x0 = float(deflection)
        _, pts, _ = self.kinks()
        xs = np.unique(np.concatenate([pts, [x0]]))
        span = max(float(xs[-1] - xs[0]), abs(x0), 1e-3)  # one row beyond each end: the end slopes continue
        xs = np.concatenate([[xs[0] - span], xs, [xs[-1] + span]])
        return ForceCurve(xs - x0, self.force_at(xs) - self.force_at(x0))

    @property
    def travel(self) -> tuple[float, float]:
        """The free travel (m): from the compression limit (< 0) to the tension limit (> 0), each the snubber's gap
        where one is declared, else the table's end row."""
        lo = -self.compression_gap if self.compression_gap else float(self.deflection[0])
        hi = self.tension_gap if self.tension_gap else float(self.deflection[-1])
        return lo, hi

    def to_dict(self) -> dict:
        """JSON-ready: the table and the snubbers."""
        return {"deflection_m": self.deflection.tolist(), "force_n": self.force.tolist(),
                "compression_gap_m": self.compression_gap, "compression_rate_n_per_m": self.compression_rate,
                "tension_gap_m": self.tension_gap, "tension_rate_n_per_m": self.tension_rate}
