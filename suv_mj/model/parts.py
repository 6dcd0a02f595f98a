"""The parts of a model, as the loader builds them from its values: bodies, connector groups, joints and their
hinges, the drive, the seat, the solver settings, and what the file declares for the studies.

They are plain frozen records in SI units; :class:`~suv_mj.model.model.Model` holds them beside the values they were
built from (:mod:`~suv_mj.model.build`), so that the two always agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping

import numpy as np

from . import schema1

__all__ = ["Body", "Characteristic", "Connector", "DesignVariable", "Excitation", "Hinge", "Joint", "KeyMapping",
           "ModeHint", "NamedDesign", "Seat", "Solver", "StaticLoad", "Study"]


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body: mass (kg), inertia tensor about the mass centre (kg·m², global axes), positions (m) and the
    motions it has (``dofs``, global axes, :data:`~suv_mj.model.structure.AXES` order)."""

    name: str
    mass: float
    inertia: np.ndarray
    com: np.ndarray
    size: np.ndarray
    measurement_points: np.ndarray
    dofs: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class Characteristic:
    """A connector group's characteristic as its maker specifies it (issue 35), beside the constant rates.

    ``table``: the model file's sub-table it comes from, ``dynamic_stiffness`` (a data sheet,
    :class:`~suv_mj.model.characteristics.StiffnessTable`), ``hydromount`` (the parametric hydraulic mount,
    :class:`~suv_mj.model.hydromount.Hydromount`) or ``force_curve`` (a force–deflection curve,
    :class:`~suv_mj.model.characteristics.ForceCurve`), held in ``law``. ``band`` (Hz): the band over which its
    time-domain realisation must match it (2 % in |K*|, 1° in δ); ``travel`` (m, compression limit < 0 < tension
    limit) and ``beyond_travel`` (``error`` or ``warn``): what a static deflection beyond the travel gets.
    """

    table: str
    law: Any = field(repr=False)
    band: tuple[float, float] | None = None
    travel: tuple[float, float] | None = None
    beyond_travel: str = "error"

    @property
    def frequency_dependent(self) -> bool:
        """A dynamic stiffness K*(ω) (a table or a hydromount), not a static curve."""
        return self.table != "force_curve"

    def complex_stiffness(self, frequency_hz):
        """K*(f) (N/m, complex) of a frequency-dependent characteristic."""
        return self.law.complex_stiffness(frequency_hz)

    def static_stiffness(self) -> float:
        """The stiffness (N/m) that carries a static load: a hydromount's K*(0), a table's storage stiffness at its
        first row (a data sheet starts near the static rate), a curve's slope at rest."""
        if self.table == "hydromount":
            return float(self.law.static_stiffness)
        if self.table == "dynamic_stiffness":
            return float(np.real(self.law.complex_stiffness(self.law.frequency[0])))
        return float(self.law.tangent_stiffness(0.0))


@dataclass(frozen=True, eq=False)
class Connector:
    """A group of identical spring-dampers (e.g. the 4 radiator bushings) of Table 2.

    ``stiffness`` (N/m) and ``damping`` (N·s/m) are per instance; instance i acts between ``body_a`` and
    ``body_b`` at ``points[i]`` (m) along the unit vector ``directions[i]``. ``characteristic``: the group's
    :class:`Characteristic` when the file declares one (the constant rates are then its constant-rate
    reference), else None.
    """

    key: str
    kind: str
    body_a: str
    body_b: str
    stiffness: float
    damping: float
    points: np.ndarray
    directions: np.ndarray
    characteristic: Characteristic | None = None

    @property
    def count(self) -> int:
        return len(self.points)


@dataclass(frozen=True)
class StaticLoad:
    """``[static]``: the loads of the static equilibrium: gravity (on or off, ``g`` m/s² along −z) and the mean drive
    torque (N·m, N on a translation) on the drive coordinate."""

    gravity: bool
    g: float
    mean_torque: float = 0.0

    @property
    def loaded(self) -> bool:
        """Whether anything loads the connectors at rest."""
        return (self.gravity and self.g > 0) or self.mean_torque != 0


@dataclass(frozen=True)
class Hinge:
    """One rotation a joint frees: its stiffness (N·m/rad) and damping (N·m·s/rad)."""

    stiffness: float
    damping: float


@dataclass(frozen=True, eq=False)
class Joint:
    """A joint: ``child`` hangs from ``parent`` (a body or ground) at ``point`` (m), turning relative to it by the
    ``hinges`` (axis → :class:`Hinge`, axes of ``rx``, ``ry``, ``rz``); every other relative motion is locked."""

    key: str
    parent: str
    child: str
    point: np.ndarray
    hinges: Mapping[str, Hinge]



@dataclass(frozen=True)
class Excitation:
    """The drive: the coordinate it acts on (``drive``, ``<body>.<axis>``), its frequency (Hz), the engine speed
    ω (rad/s) and order, and its amplitude: ``amplitude`` (N·m, or N on a translation) when the file gives it,
    else the gas-torque inputs of the paper's eqs. 5–6 in SI (Pa, m², m, m, fraction)."""

    frequency: float
    pressure: float | None
    piston_area: float | None
    crank_radius: float | None
    rod_length: float | None
    fraction: float | None
    engine_speed: float
    order: float
    drive: str = ""
    amplitude: float | None = None
    # Issue 34 (opt-in per file): harmonic components, the engine, its speed, the transients, and the orders the idle
    # keeps (:mod:`~suv_mj.model.drive_parts`); empty for a file with the paper's single drive.
    components: tuple = ()
    engine: Any = None
    speed: Any = None
    transients: Mapping[str, Any] = field(default_factory=dict, compare=False)
    max_order: float | None = None
    steps_per_order_period: int = 24

    @property
    def has_orders(self) -> bool:
        """Whether the file declares components or an engine: the excitation is then their engine orders (the seat
        in three axes), not the paper's single drive on ``drive``."""
        return bool(self.components) or self.engine is not None

    @property
    def order_frequency(self) -> float:
        """order × ω / 2π (Hz): the excitation frequency the engine speed gives (2 × 830/60 = 27.67 Hz)."""
        return self.order * self.engine_speed / (2.0 * math.pi)

    @property
    def rpm(self) -> float:
        """The engine speed in rpm."""
        return self.engine_speed * 60.0 / (2.0 * math.pi)


@dataclass(frozen=True, eq=False)
class Seat:
    """The driver-seat point on a body and the dB reference of its acceleration level (m/s²)."""

    body: str
    point: np.ndarray
    level_reference: float


@dataclass(frozen=True)
class Solver:
    """Time-domain settings: integrator, steps per excitation period, FFT window, tolerance (dB), limits."""

    integrator: str
    steps_per_period: int
    window_periods: int
    tolerance_db: float
    max_duration: float
    connector_length: float


@dataclass(frozen=True)
class DesignVariable:
    """A design variable of the studies: a model key (a mass, stiffness or damping) and its bounds as ratios to
    its present value, with their provenance."""

    key: str
    lower: float
    upper: float
    source: str


@dataclass(frozen=True)
class NamedDesign:
    """A named design of the file's ``[designs.<name>]``: factors on present values (``--design <name>`` applies
    them as ``--scale``), each with its provenance, and a one-line description."""

    name: str
    ratios: Mapping[str, float]
    sources: Mapping[str, str]
    description: str = ""


@dataclass(frozen=True)
class ModeHint:
    """A hint naming a mode: the mode ``name`` is the ``order``-th mode whose energy is mostly ``kinetic`` in the
    listed body coordinates or ``strain`` in the listed joint hinges (``joints.<j>.<axis>``) and connector groups,
    optionally with the deflection ``pattern`` (one sign per connector instance of ``strain``, in file order)."""

    name: str
    kinetic: tuple[str, ...] = ()
    strain: tuple[str, ...] = ()
    pattern: tuple[float, ...] = ()
    order: int = 1


class KeyMapping(Mapping):
    """A read-only mapping by model key that also accepts schema 1's spelling of the joint keys
    (:func:`~suv_mj.model.schema1.canonical_key`); it lists the schema-2 keys."""

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[str, Any]):
        self._data = data

    def __getitem__(self, key: str) -> Any:
        try:
            return self._data[key]
        except KeyError:
            return self._data[schema1.canonical_key(key)]

    def __contains__(self, key: object) -> bool:
        return isinstance(key, str) and (key in self._data or schema1.canonical_key(key) in self._data)

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return f"KeyMapping({dict(self._data)!r})"


@dataclass(frozen=True, eq=False)
class Study:
    """What the file declares for the studies and the naming, carried unchanged through overrides."""

    design: tuple[DesignVariable, ...] = ()
    added_mass: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    added_mass_source: Mapping[str, str] = field(default_factory=dict)
    mode_hints: tuple[ModeHint, ...] = ()
    name: str = ""
    description: str = ""
    designs: Mapping[str, NamedDesign] = field(default_factory=dict)
    allowed: Mapping[str, str] = field(default_factory=dict)  # [plausibility]: part → why it is real
