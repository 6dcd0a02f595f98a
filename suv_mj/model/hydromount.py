"""The parametric hydraulic engine mount: main rubber, fluid inertia track, chamber compliances and a decoupler.

The lumped linear model of Flower (1985, SAE 850975) and Singh, Kim & Ravindra (1992, J. Sound Vib. 158(2),
219–243; the decoupler's small-amplitude path as in Colgate et al. 1995, J. Sound Vib. 184(3), 503–528). The
rubber (k_r, c_r) carries the load beside a piston of area A_p that pumps fluid from the upper chamber (compliance
C₁, its bulge) through the inertia track (inertance I_t = ρL/A, resistance R_t) into the lower chamber (compliance
C₂, the bellows); the decoupler is a second fluid path beside the track (inertance I_d, resistance R_d, and the
compliance C_d of its membrane, or none for a free plate). With the decoupler at its stops (large amplitude) only
the track flows.

Every fluid quantity is referred to the piston (volume = A_p × displacement, pressure × A_p = force), which turns
the model into the mechanical network the time domain realises (:mod:`suv_mj.dynamics.realisation`):

    k₁ = A_p²/C₁, k₂ = A_p²/C₂, m_t = I_t·A_p², c_t = R_t·A_p², m_d = I_d·A_p², c_d = R_d·A_p², k_d = A_p²/C_d.

The chamber spring k₁ connects the piston to the fluid; the track (m_t, c_t) and the decoupler (m_d, c_d, k_d) carry
the same pressure (force) in series, the bellows k₂ beside them. With Z_t = m_t s² + c_t s, Z_d = m_d s² + c_d s + k_d
and Z = Z_t Z_d/(Z_t + Z_d) (Z = Z_t with the decoupler closed), the dynamic stiffness is

    K*(s) = k_r + c_r s + k₁ (k₂ + Z)/(k₁ + k₂ + Z),       s = iω,

(continuity of each chamber, momentum of each fluid column): static k_r + k₁k₂/(k₁ + k₂), the fluid column's
resonance near √((k₁ + k₂)/m_t) with its peak of loss angle, a dip of |K*| just below it, and the stiffer
k_r + k₁ above; an open decoupler relieves the upper chamber above its own resonance, a second dip of |K*|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["Hydromount"]

#: Each parameter's unit (the mechanical equivalents, referred to the piston).
UNITS = {"rubber_stiffness": "N/m", "rubber_damping": "N·s/m", "chamber_stiffness": "N/m", "bellows_stiffness": "N/m",
         "fluid_mass": "kg", "track_damping": "N·s/m", "decoupler_mass": "kg", "decoupler_damping": "N·s/m",
         "decoupler_stiffness": "N/m"}


@dataclass(frozen=True)
class Hydromount:
    """A hydraulic mount's parameters, mechanical equivalents referred to the piston (units in :data:`UNITS`).

    Attributes
    ----------
    rubber_stiffness, rubber_damping : k_r (N/m), c_r (N·s/m), the main rubber.
    chamber_stiffness : k₁ = A_p²/C₁ (N/m), the upper chamber's bulge.
    bellows_stiffness : k₂ = A_p²/C₂ (N/m), the lower chamber (≥ 0; 0 for a free bellows).
    fluid_mass, track_damping : m_t = I_t A_p² (kg), c_t = R_t A_p² (N·s/m), the fluid in the inertia track.
    decoupler_mass, decoupler_damping, decoupler_stiffness : m_d (kg), c_d (N·s/m), k_d (N/m, 0 for a free plate):
        the decoupler's path; ``decoupler_mass`` None: the decoupler is closed (at its stops, or none).
    """

    rubber_stiffness: float
    rubber_damping: float
    chamber_stiffness: float
    bellows_stiffness: float
    fluid_mass: float
    track_damping: float
    decoupler_mass: float | None = None
    decoupler_damping: float = 0.0
    decoupler_stiffness: float = 0.0

    def __post_init__(self):
        positive = ("rubber_stiffness", "chamber_stiffness", "fluid_mass")
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"{f.name}: {v!r} is not a finite number ({UNITS[f.name]})")
            if v < 0 or (v == 0 and (f.name in positive or f.name == "decoupler_mass")):
                need = "positive" if f.name in positive or f.name == "decoupler_mass" else "zero or positive"
                raise ValueError(f"{f.name}: {v} {UNITS[f.name]} must be {need}")
        if self.track_damping == 0 and self.rubber_damping == 0:
            raise ValueError("track_damping: a mount with no damping at all has an infinite loss peak; give the "
                             "track's damping")

    @classmethod
    def from_fluid(cls, *, rubber_stiffness: float, rubber_damping: float, piston_area: float,
                   upper_compliance: float, lower_compliance: float | None, track_length: float, track_area: float,
                   fluid_density: float, fluid_viscosity: float | None = None, track_resistance: float | None = None,
                   decoupler_inertance: float | None = None, decoupler_resistance: float = 0.0,
                   decoupler_compliance: float | None = None) -> "Hydromount":
        """The mount from its physical inputs (SI): areas m², compliances m⁵/N, length m, density kg/m³,
        viscosity Pa·s, resistances N·s/m⁵, inertance kg/m⁴.

        The track's inertance is ρL/A; its resistance, unless given (identified values are several times higher
        than laminar theory: entrance losses, unsteady flow), is Hagen–Poiseuille's 8πμL/A² for a circular
        passage. ``lower_compliance`` None is a free bellows (k₂ = 0); ``decoupler_compliance`` None a free plate.
        """
        for name, v in (("piston_area", piston_area), ("upper_compliance", upper_compliance),
                        ("track_length", track_length), ("track_area", track_area), ("fluid_density", fluid_density)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: {v} must be a positive finite number")
        if track_resistance is None:
            if fluid_viscosity is None or not (math.isfinite(fluid_viscosity) and fluid_viscosity > 0):
                raise ValueError(f"fluid_viscosity: {fluid_viscosity} must be a positive finite number "
                                 "(or give track_resistance)")
            track_resistance = 8.0 * math.pi * fluid_viscosity * track_length / track_area**2
        a2 = piston_area**2
        return cls(rubber_stiffness=rubber_stiffness, rubber_damping=rubber_damping,
                   chamber_stiffness=a2 / upper_compliance,
                   bellows_stiffness=0.0 if lower_compliance is None else a2 / lower_compliance,
                   fluid_mass=fluid_density * track_length / track_area * a2, track_damping=track_resistance * a2,
                   decoupler_mass=None if decoupler_inertance is None else decoupler_inertance * a2,
                   decoupler_damping=decoupler_resistance * a2,
                   decoupler_stiffness=0.0 if decoupler_compliance is None else a2 / decoupler_compliance)

    @property
    def decoupler_open(self) -> bool:
        """Whether the decoupler's path is part of the model."""
        return self.decoupler_mass is not None

    def transfer_function(self) -> tuple[np.ndarray, np.ndarray]:
        """K*(s) = num(s)/den(s) (N/m): the polynomial coefficients, highest power first (the module's equation)."""
        k1, k2 = self.chamber_stiffness, self.bellows_stiffness
        zt = np.array([self.fluid_mass, self.track_damping, 0.0])
        if self.decoupler_open:
            zd = np.array([self.decoupler_mass, self.decoupler_damping, self.decoupler_stiffness])
            both, prod = np.polyadd(zt, zd), np.polymul(zt, zd)
            p, q = np.polyadd(k2 * both, prod), np.polyadd((k1 + k2) * both, prod)
        else:
            p, q = np.polyadd(zt, [k2]), np.polyadd(zt, [k1 + k2])
        num = np.polyadd(np.polymul([self.rubber_damping, self.rubber_stiffness], q), k1 * p)
        return np.trim_zeros(num, "f"), np.trim_zeros(q, "f")

    def complex_stiffness(self, frequency_hz) -> np.ndarray | complex:
        """K*(f) (N/m, complex) from :meth:`transfer_function` at s = 2πi·f."""
        num, den = self.transfer_function()
        s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
        k = np.polyval(num, s) / np.polyval(den, s)
        return complex(k) if k.ndim == 0 else k

    @property
    def static_stiffness(self) -> float:
        """K*(0) = k_r + k₁k₂/(k₁ + k₂), N/m (the decoupler's membrane, if any, in series carries no static load)."""
        k1, k2 = self.chamber_stiffness, self.bellows_stiffness
        return self.rubber_stiffness + k1 * k2 / (k1 + k2)

    @property
    def track_frequency(self) -> float:
        """√((k₁ + k₂)/m_t)/2π (Hz): the fluid column's undamped resonance, decoupler closed, ends held."""
        return math.sqrt((self.chamber_stiffness + self.bellows_stiffness) / self.fluid_mass) / (2 * math.pi)

    @property
    def notch_frequency(self) -> float:
        """The undamped zero of K*(ω) with the decoupler closed (Hz): ω² = (k_r(k₁ + k₂) + k₁k₂)/(m_t(k_r + k₁)),
        below :attr:`track_frequency`; the loss angle peaks between the two, |K*| dips near the notch."""
        kr, k1, k2 = self.rubber_stiffness, self.chamber_stiffness, self.bellows_stiffness
        return math.sqrt((kr * (k1 + k2) + k1 * k2) / (self.fluid_mass * (kr + k1))) / (2 * math.pi)

    def to_dict(self) -> dict:
        """JSON-ready: each parameter with its unit in the key."""
        return {f"{f.name}_{UNITS[f.name].replace('·', '_').replace('/', '_per_')}": getattr(self, f.name)
                for f in fields(self)}
