"""The engine as data: cylinders, firing order and crank phasing, crank train, masses, balance shafts (frozen, SI).

Frame and angles. The powertrain's frame is the global frame at rest. The crank axis passes through
``crank_centre`` along the unit vector ``crank_axis`` e_a; the crank turns positively about e_a (right-hand rule).
``cylinder_axis`` e_c is the bore's direction from the crank towards the cylinder head of a cylinder at bank angle 0
(perpendicular to e_a); e_t = e_a × e_c completes the triad. The crank angle θ is the angle the crank has turned
since cylinder ``firing_order[0]`` was at its firing top dead centre (TDC). Cylinder i fires ``firing_angle[i]``
later (the sum of the firing intervals before it), so its own angle from its firing TDC is θ_i = θ − φ_i (over
720°: 4-stroke), and its crank pin points along R(β_i + θ_i)·e_c, β_i its bank angle: the crank throw of cylinder
i is at β_i − φ_i. An inline engine has every β_i = 0 and even intervals 720°/n; a V engine declares the two banks'
β and its (possibly uneven) intervals.

Masses, in the usual two-mass equivalent of the connecting rod: ``reciprocating_mass`` (piston, pin, rings and
the rod's small-end share) moves with the piston; ``rotating_mass`` (crank pin, webs and the rod's big-end share)
turns at the crank radius, and ``counterweight_share`` of it is balanced by the crank's counterweights. The rod's
own moment of inertia beyond the two masses is neglected.

Every validation raises ValueError whose message starts with the field's name, so that a loader can prefix its
key (``excitation.engine.``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["CYCLE", "BalanceShaft", "EngineSpec", "table_columns", "unit_vector"]

#: The crank angle of one 4-stroke cycle (rad): 720°.
CYCLE = 4.0 * math.pi


def _finite(value, name: str) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}: {value!r} is not a finite number")
    return v


def _non_negative(value, name: str, unit: str) -> float:
    v = _finite(value, name)
    if v < 0:
        raise ValueError(f"{name}: {v:g} {unit} is negative")
    return v


def _positive(value, name: str, unit: str) -> float:
    v = _finite(value, name)
    if v <= 0:
        raise ValueError(f"{name}: {v:g} {unit} must be positive")
    return v


def _vector(value, name: str) -> tuple[float, float, float]:
    a = np.asarray(value, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected three finite numbers, got {value!r}")
    return tuple(float(x) for x in a)


def unit_vector(value, name: str) -> tuple[float, float, float]:
    """``value`` (three numbers) scaled to unit length; ValueError naming ``name`` for a zero or malformed vector."""
    v = np.asarray(_vector(value, name))
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        raise ValueError(f"{name}: the direction {list(v)} has zero length")
    return tuple(float(x) for x in v / n)


def table_columns(x, y, name: str, columns: tuple[str, str], min_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Two columns of a table (``x`` increasing strictly, ``y`` ≥ 0), both finite, as float arrays; ValueError
    naming ``name`` and the ``columns`` (e.g. ("crank angle", "pressure")) otherwise."""
    a = np.asarray(x, dtype=float).ravel()
    b = np.asarray(y, dtype=float).ravel()
    if a.size != b.size or a.size < min_points:
        raise ValueError(f"{name}: expected matching {columns[0]} and {columns[1]} columns of at least "
                         f"{min_points} points")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"{name}: every {columns[0]} and {columns[1]} must be a finite number")
    if np.any(np.diff(a) <= 0):
        raise ValueError(f"{name}: the {columns[0]}s must increase strictly")
    if np.any(b < 0):
        raise ValueError(f"{name}: a {columns[1]} is below zero ({float(b.min()):g})")
    return a, b


def _per_cylinder(value, n: int, name: str, default: float) -> tuple[float, ...]:
    if value is None:
        return (default,) * n
    a = np.asarray(value, dtype=float).ravel()
    if a.size != n:
        raise ValueError(f"{name}: {a.size} values for {n} cylinders")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: every value must be a finite number")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class BalanceShaft:
    """An ideal balancer of one engine order: it cancels ``share`` of that order of the shaking force and of the
    rocking moment of the reciprocating and rotating masses (a Lanchester pair for the second order, a counter-
    rotating shaft with the crank's counterweights for the first).

    Attributes
    ----------
    order : engine order (a multiple of 0.5: 1 turns at crank speed, 2 at twice; a pair turns in opposite senses).
    share : the share cancelled, 0 to 1 (1: that order's shaking force and rocking moment vanish).
    position : (3,) m, global at rest, where its cancelling force acts; None: at the crank axis centre. A position
        off the centre adds that force's moment about the centre (a Lanchester pair offset sideways from the bore
        also trims the second-order roll torque; one offset along the crank leaves a rocking couple).
    """

    order: float
    share: float = 1.0
    position: tuple[float, float, float] | None = None

    def __post_init__(self):
        self.validate()

    def validate(self, prefix: str = "") -> None:
        """Raise ValueError naming ``prefix`` + the field that is wrong."""
        order = _positive(self.order, f"{prefix}order", "")
        if abs(2 * order - round(2 * order)) > 1e-9:
            raise ValueError(f"{prefix}order: {order:g} is not an engine order of a 4-stroke (a multiple of 0.5)")
        share = _finite(self.share, f"{prefix}share")
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"{prefix}share: {share:g} must lie between 0 and 1")
        if self.position is not None:
            object.__setattr__(self, "position", _vector(self.position, f"{prefix}position"))
        object.__setattr__(self, "order", order)
        object.__setattr__(self, "share", share)


@dataclass(frozen=True)
class EngineSpec:
    """A reciprocating 4-stroke engine's crank train and cylinders, SI (see the module docstring for the frame).

    Attributes
    ----------
    cylinders : number of cylinders n.
    firing_order : the cylinders (numbered 1..n along the crank) in the order they fire; a permutation of 1..n.
    piston_area : m², one piston's crown area (bore² π/4).
    crank_radius : m, r (half the stroke). rod_length : m, l (centre to centre), longer than r.
    cylinder_positions : (n,) m, each cylinder's position along e_a from the crank axis centre, cylinder 1 first.
    crank_centre : (3,) m, the crank axis centre in the powertrain frame (global at rest).
    crank_axis : (3,) the direction e_a the crank turns about (normalised here).
    cylinder_axis : (3,) the bore direction e_c at bank angle 0, perpendicular to e_a (normalised here).
    reciprocating_mass : kg per cylinder. rotating_mass : kg per throw at the crank radius.
    counterweight_share : share of the rotating mass the counterweights balance (0 to 1; default 1).
    firing_intervals : (n,) rad between each firing and the next in ``firing_order`` (the last closes the cycle);
        default 4π/n each (even firing). They sum to 4π.
    bank_angles : (n,) rad, each bore's angle about e_a from e_c (V engines); default 0 (inline).
    pressure_scale : (n,) each cylinder's share of the cylinder pressure above the crankcase pressure (cylinder-to-
        cylinder variation: 0.97 is a cylinder with 3 % less peak pressure); default 1.
    phase_offset : (n,) rad, each cylinder's combustion delay against its nominal firing angle; default 0.
    crankcase_pressure : Pa, the pressure under the pistons (the gas force is (p − p_crankcase)·A); default one
        standard atmosphere for absolute pressure curves. The paper's eq. 5 takes P as the pressure difference
        itself: declare 0 there.
    balance_shafts : the engine's ideal balancers (:class:`BalanceShaft`).
    gas_share : the share of the gas torque's reaction that reaches the powertrain (0 to 1; default 1). The paper
        takes 1 % (eq. 6: "only 1–5 % of the gas torque excites vibration"); the inertia forces and torques are
        never scaled, and the crank's own speed always follows the whole gas torque.
    """

    cylinders: int
    firing_order: tuple[int, ...]
    piston_area: float
    crank_radius: float
    rod_length: float
    cylinder_positions: tuple[float, ...]
    crank_centre: tuple[float, float, float]
    crank_axis: tuple[float, float, float]
    cylinder_axis: tuple[float, float, float]
    reciprocating_mass: float = 0.0
    rotating_mass: float = 0.0
    counterweight_share: float = 1.0
    firing_intervals: tuple[float, ...] | None = None
    bank_angles: tuple[float, ...] | None = None
    pressure_scale: tuple[float, ...] | None = None
    phase_offset: tuple[float, ...] | None = None
    crankcase_pressure: float = 101325.0
    balance_shafts: tuple[BalanceShaft, ...] = field(default_factory=tuple)
    gas_share: float = 1.0

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Check every field and normalise it (tuples of floats, unit vectors); ValueError names the field."""
        set_ = object.__setattr__
        n = self.cylinders
        if isinstance(n, bool) or not float(n).is_integer() or int(n) < 1:
            raise ValueError(f"cylinders: {n!r} is not a whole number of cylinders (at least 1)")
        n = int(n)
        set_(self, "cylinders", n)
        order = tuple(self.firing_order)
        if sorted(order) != list(range(1, n + 1)) or any(isinstance(c, bool) for c in order):
            raise ValueError(f"firing_order: {list(order)} is not a permutation of the cylinders 1..{n}")
        set_(self, "firing_order", tuple(int(c) for c in order))
        set_(self, "piston_area", _positive(self.piston_area, "piston_area", "m^2"))
        r = _positive(self.crank_radius, "crank_radius", "m")
        rod = _positive(self.rod_length, "rod_length", "m")
        if rod <= r:
            raise ValueError(f"rod_length: {rod:g} m must exceed crank_radius {r:g} m (the slider-crank would lock)")
        set_(self, "crank_radius", r)
        set_(self, "rod_length", rod)
        set_(self, "cylinder_positions", _per_cylinder(self.cylinder_positions, n, "cylinder_positions", 0.0))
        set_(self, "crank_centre", _vector(self.crank_centre, "crank_centre"))
        ea = unit_vector(self.crank_axis, "crank_axis")
        ec = unit_vector(self.cylinder_axis, "cylinder_axis")
        if abs(float(np.dot(ea, ec))) > 1e-6:
            raise ValueError(f"cylinder_axis: {list(ec)} is not perpendicular to crank_axis {list(ea)}")
        set_(self, "crank_axis", ea)
        set_(self, "cylinder_axis", ec)
        set_(self, "reciprocating_mass", _non_negative(self.reciprocating_mass, "reciprocating_mass", "kg"))
        set_(self, "rotating_mass", _non_negative(self.rotating_mass, "rotating_mass", "kg"))
        cw = _finite(self.counterweight_share, "counterweight_share")
        if not 0.0 <= cw <= 1.0:
            raise ValueError(f"counterweight_share: {cw:g} must lie between 0 and 1")
        set_(self, "counterweight_share", cw)
        gaps = _per_cylinder(self.firing_intervals, n, "firing_intervals", CYCLE / n)
        if min(gaps) <= 0:
            raise ValueError("firing_intervals: every interval must be positive")
        if abs(sum(gaps) - CYCLE) > 1e-9 * CYCLE:
            raise ValueError(f"firing_intervals: they sum to {math.degrees(sum(gaps)):g} deg, not 720 deg (one cycle)")
        set_(self, "firing_intervals", gaps)
        set_(self, "bank_angles", _per_cylinder(self.bank_angles, n, "bank_angles", 0.0))
        scale = _per_cylinder(self.pressure_scale, n, "pressure_scale", 1.0)
        if min(scale) < 0:
            raise ValueError("pressure_scale: a cylinder's share of the pressure cannot be negative")
        set_(self, "pressure_scale", scale)
        offset = _per_cylinder(self.phase_offset, n, "phase_offset", 0.0)
        if max(abs(x) for x in offset) >= CYCLE:
            raise ValueError("phase_offset: an offset must lie within one cycle (720 deg)")
        set_(self, "phase_offset", offset)
        set_(self, "crankcase_pressure", _non_negative(self.crankcase_pressure, "crankcase_pressure", "Pa"))
        share = _finite(self.gas_share, "gas_share")
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"gas_share: {share:g} must lie between 0 and 1")
        set_(self, "gas_share", share)
        shafts = tuple(self.balance_shafts)
        for i, s in enumerate(shafts):
            if not isinstance(s, BalanceShaft):
                raise ValueError(f"balance_shafts[{i}]: expected a BalanceShaft, got {type(s).__name__}")
            s.validate(f"balance_shafts[{i}].")
        set_(self, "balance_shafts", shafts)

    @property
    def firing_angles(self) -> np.ndarray:
        """(n,) rad, cylinder i's (1..n, in that order) firing TDC after that of ``firing_order[0]``: φ_i."""
        phi = np.zeros(self.cylinders)
        at = 0.0
        for cyl, gap in zip(self.firing_order, self.firing_intervals):
            phi[cyl - 1] = at
            at += gap
        return phi

    @property
    def throw_angles(self) -> np.ndarray:
        """(n,) rad in [0, 2π): where each crank pin points at θ = 0, from e_c about e_a (β_i − φ_i)."""
        return np.mod(np.asarray(self.bank_angles) - self.firing_angles, 2 * math.pi)

    @property
    def frame(self) -> np.ndarray:
        """(3, 3) rows e_a, e_c, e_t = e_a × e_c: the crank's frame in the powertrain frame."""
        ea, ec = np.asarray(self.crank_axis), np.asarray(self.cylinder_axis)
        ec = ec - np.dot(ec, ea) * ea  # exactly perpendicular (validated to 1e-6)
        ec /= np.linalg.norm(ec)
        return np.vstack([ea, ec, np.cross(ea, ec)])

    @property
    def displacement(self) -> float:
        """m³, one cylinder's swept volume A·2r."""
        return self.piston_area * 2.0 * self.crank_radius

    @property
    def unbalanced_rotating_mass(self) -> float:
        """kg per throw at the crank radius left after the counterweights: m_rot·(1 − counterweight_share)."""
        return self.rotating_mass * (1.0 - self.counterweight_share)
