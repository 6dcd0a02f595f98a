"""The excitation's parts as a model's values declare them (issue 34): harmonic components on coordinates, the
engine (crank train, cylinders, pressure curve, balance shafts) on the drive's body, the crank's speed, and the
transients; built and checked for every model and variant (:func:`drive_parts_of`).

The engine's wrench on its body is the exact slider-crank's (:mod:`~suv_mj.model.crank`): at a steady speed ω its
orders are the gas part (independent of ω: the pressure curve is taken as the same at every speed of an idle band)
plus ω² times the inertia part (the reciprocating and rotating masses and the balancers), both computed once per
engine; in time, :meth:`EngineDrive.wrench` at any crank angle, speed and acceleration. Moments are about the
body's mass centre, global axes, as MuJoCo's ``xfrc_applied`` takes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Mapping

import numpy as np

from .errors import ModelError
from .structure import Structure

__all__ = ["Component", "DEFAULT_MAX_ORDER", "DEFAULT_STEPS_PER_ORDER_PERIOD", "DriveParts", "EngineDrive",
           "SpeedProfile", "TRANSIENT_DEFAULTS", "Transient", "default_transient", "drive_parts_of", "is_order"]

#: The highest engine order an engine's idle keeps by default (0.5, 1, …, 6: 83 Hz at 830 rpm).
DEFAULT_MAX_ORDER = 6.0
#: Time steps per period of the highest order kept: RK4 holds every order within 0.05 dB at 24 (issue 34, phase 1).
DEFAULT_STEPS_PER_ORDER_PERIOD = 24
#: A crank train's engine out of the box of its body by more than this (m) is on the wrong body or mistyped.
ENGINE_BOX_MARGIN = 0.5
#: The transients ``suv-mj transient`` runs on any engine, by name, when the file does not declare them.
TRANSIENT_DEFAULTS = ("start", "stop", "ac-on")


def is_order(order: float) -> bool:
    """Whether ``order`` is an engine order of a four-stroke (a multiple of 0.5: whole over one 720° cycle)."""
    return order > 0 and abs(2 * order - round(2 * order)) < 1e-9


@dataclass(frozen=True)
class Component:
    """``[excitation.components.<name>]``: amplitude·cos(order·θ + phase) on ``coordinate`` (N·m on a rotation,
    N on a translation), θ the crank angle (ω t at a steady speed)."""

    name: str
    coordinate: str
    order: float
    amplitude: float
    phase: float = 0.0

    @property
    def complex_amplitude(self) -> complex:
        """The peak complex amplitude in the convention w(t) = Re(ŵ e^{iωt})."""
        return self.amplitude * complex(math.cos(self.phase), math.sin(self.phase))


@dataclass(frozen=True, eq=False)
class EngineDrive:
    """The engine on ``body`` (the drive's body, mass centre ``com``): its data (:class:`~suv_mj.model.engine.EngineSpec`),
    its cylinder pressure (:class:`~suv_mj.model.combustion.PressureCurve`) and its kinematics (``exact``: the exact
    slider-crank, else eq. 5's first order)."""

    spec: Any
    pressure: Any
    body: str
    com: np.ndarray
    exact: bool = True

    def __eq__(self, other) -> bool:  # by value (two loads of one file are the same engine), arrays exactly
        return isinstance(other, EngineDrive) and (self.spec, self.body, self.exact) == (
            other.spec, other.body, other.exact) and all(np.array_equal(a, b) for a, b in (
                (self.com, other.com), (self.pressure.angle, other.pressure.angle),
                (self.pressure.pressure, other.pressure.pressure)))

    def __hash__(self) -> int:
        return hash((self.body, self.spec.cylinders, float(self.pressure.peak)))

    @cached_property
    def mean_gas_torque(self) -> float:
        """N·m, the cycle's mean gas torque (all cylinders, before ``gas_share``): the idle's load."""
        from .crank import mean_gas_torque

        return mean_gas_torque(self.spec, self.pressure, self.exact)

    @cached_property
    def _parts(self) -> tuple:
        """(orders, gas force, gas moment, inertia force per ω², inertia moment per ω²), moments about ``com``,
        for the orders up to 24: W(ω) = gas + ω²·inertia (exact: the inertia forces scale with ω² at α = 0)."""
        from .crank import engine_orders

        one, two = (engine_orders(self.spec, self.pressure, w, max_order=24.0, exact=self.exact) for w in (1.0, 2.0))
        f1, m1 = one.force, one.moment_about(self.com)
        f2, m2 = two.force, two.moment_about(self.com)
        fi, mi = (f2 - f1) / 3.0, (m2 - m1) / 3.0
        return one.order, f1 - fi, m1 - mi, fi, mi

    def orders(self, speed, max_order: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(orders (K,), force (…, K, 3) complex N, moment (…, K, 3) complex N·m about the mass centre) of the
        orders 0.5 … ``max_order`` at the steady crank ``speed`` (rad/s; an array gives a leading axis)."""
        order, fg, mg, fi, mi = self._parts
        keep = order <= max_order + 1e-9
        w2 = np.asarray(speed, dtype=float)[..., None, None] ** 2
        return order[keep], fg[keep] + w2 * fi[keep], mg[keep] + w2 * mi[keep]

    def wrench(self, theta, omega, alpha, *, scale=1.0, load=None) -> tuple[np.ndarray, np.ndarray]:
        """(force (n, 3) N, moment (n, 3) N·m about the mass centre) at crank angles ``theta``, speeds ``omega``
        and accelerations ``alpha`` (arrays or numbers).

        ``scale`` (n,) or a number: the cylinder pressure's part above the crankcase pressure times this (a
        transient's torque profile); ``load`` (n,) or a number: the steady load on the crank (N·m; default the
        cycle's mean gas torque times ``scale``), so that the mean reaction stays zero while the speed holds.
        """
        from .crank import engine_wrench

        w = engine_wrench(self.spec, self.pressure, theta, omega, alpha, exact=self.exact, load_torque=0.0)
        s = np.broadcast_to(np.asarray(scale, dtype=float), w.gas_torque.shape)
        load = self.mean_gas_torque * s if load is None else np.broadcast_to(np.asarray(load, float), s.shape)
        ea = np.asarray(self.spec.crank_axis)
        # engine_wrench's moment holds −gas_share·T_g (load 0): the gas torque scaled and its load taken off
        moment = w.moment + (self.spec.gas_share * ((1.0 - s) * w.gas_torque + load))[:, None] * ea
        return w.force, moment + np.cross(w.centre - self.com, w.force)


@dataclass(frozen=True, eq=False)
class SpeedProfile:
    """``[excitation.speed]``: the crank's cyclic irregularity (from ``crank_inertia`` J, or a declared
    ``irregularity`` δ), a slow wander across ``wander_band`` (rad/s) at ``wander_rate`` (rad/s²), or a measured
    speed–time table (``time`` s, ``speed`` rad/s)."""

    crank_inertia: float | None = None
    irregularity: float | None = None
    wander_band: tuple[float, float] | None = None
    wander_rate: float | None = None
    time: np.ndarray | None = None
    speed: np.ndarray | None = None

    def __eq__(self, other) -> bool:  # by value, the table exactly
        return isinstance(other, SpeedProfile) and (self.crank_inertia, self.irregularity, self.wander_band,
                                                    self.wander_rate) == (other.crank_inertia, other.irregularity,
                                                                          other.wander_band, other.wander_rate) and \
            all((a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))
                for a, b in ((self.time, other.time), (self.speed, other.speed)))

    def __hash__(self) -> int:
        return hash((self.crank_inertia, self.irregularity, self.wander_band, self.wander_rate))

    @property
    def periodic(self) -> bool:
        """The mean speed holds (no wander, no table): the motion is periodic over one 720° cycle."""
        return self.wander_band is None and self.time is None

    @property
    def cyclic(self) -> bool:
        """Whether the speed fluctuates within each cycle (an inertia or an irregularity is declared)."""
        return self.crank_inertia is not None or self.irregularity is not None

    def mean_speed(self, time, idle_speed: float) -> np.ndarray:
        """The mean speed ω̄(t) (rad/s) at ``time``: the table's, the wander's, or ``idle_speed``."""
        from .crank_speed import wander

        t = np.asarray(time, dtype=float)
        if self.time is not None:
            return np.interp(t, self.time, self.speed)
        if self.wander_band is not None:
            return wander(t, self.wander_band, self.wander_rate)
        return np.full(t.shape, float(idle_speed))


@dataclass(frozen=True, eq=False)
class Transient:
    """``[transients.<name>]`` (or a default, :func:`default_transient`): the crank's speed ``speed`` (rad/s) and the
    engine's mean torque ``torque`` (N·m) at ``time`` (s); ``declared``: the file gives it."""

    name: str
    time: np.ndarray
    speed: np.ndarray
    torque: np.ndarray
    declared: bool = True

    @property
    def duration(self) -> float:
        return float(self.time[-1])


@dataclass(frozen=True, eq=False)
class DriveParts:
    """What a model's excitation declares beyond the paper's single drive (all empty for a file without it)."""

    components: tuple[Component, ...] = ()
    engine: EngineDrive | None = None
    speed: SpeedProfile | None = None
    transients: Mapping[str, Transient] | None = None
    max_order: float | None = None
    steps_per_order_period: int = DEFAULT_STEPS_PER_ORDER_PERIOD


def _prefixed(exc: ValueError, prefix: str, where: str) -> ModelError:
    return ModelError(f"{where}: {prefix}{exc}")


def _get(values: Mapping[str, Any], key: str, default=None):
    return values[key] if key in values else default


def _names(values: Mapping[str, Any], head: str) -> list[str]:
    """The names of the tables ``[<head>.<name>]`` among ``values``' keys, in file order."""
    out = []
    for k in values:
        if k.startswith(head + "."):
            name = k[len(head) + 1:].split(".")[0]
            if name not in out:
                out.append(name)
    return out


def _pressure(values, where: str, area: float, radius: float, rod: float):
    """The cylinder pressure of ``[excitation.engine.pressure]`` (a table, a constant, the Wiebe burn) or eq. 6's
    P; and the crankcase pressure's default for it (0 for a constant, one atmosphere for an absolute curve)."""
    from .combustion import PressureCurve, WiebeCombustion

    p = "excitation.engine.pressure"
    table = ("angle", "pressure")
    wiebe = ("compression_ratio", "intake_pressure", "exhaust_pressure", "heat_release", "start", "duration")
    forms = {"table": [k for k in table if f"{p}.{k}" in values], "constant": [k for k in ("constant",)
             if f"{p}.{k}" in values], "wiebe": [k for k in wiebe + ("efficiency", "form", "gamma")
                                                 if f"{p}.{k}" in values]}
    given = [f for f, keys in forms.items() if keys]
    if len(given) > 1:
        a, b = (forms[f][0] for f in given[:2])
        raise ModelError(f"{where}: {p}.{b}: give one pressure curve: a table (angle, pressure), a constant or the "
                         f"Wiebe inputs (the file gives {p}.{a} too)")
    if not given:
        if "excitation.pressure" not in values:
            raise ModelError(f"{where}: {p}: missing: give [excitation.engine.pressure] (a table, a file, a constant "
                             "or the Wiebe inputs), or eq. 6's excitation.pressure")
        return PressureCurve.constant(float(values["excitation.pressure"])), 0.0
    form = given[0]
    for key in {"table": table, "wiebe": wiebe}.get(form, ()):
        if f"{p}.{key}" not in values:
            raise ModelError(f"{where}: {p}.{key}: missing (the {'table' if form == 'table' else 'Wiebe burn'} "
                             f"needs {', '.join(f'{p}.{k}' for k in (table if form == 'table' else wiebe))})")
    try:
        if form == "table":
            angle, pressure = values[f"{p}.angle"], values[f"{p}.pressure"]
            if np.shape(angle) != np.shape(pressure):
                raise ModelError(f"{where}: {p}.pressure: {np.size(pressure)} pressures for {np.size(angle)} angles")
            return PressureCurve.from_table(angle, pressure, name=f"{p}.angle"), 101325.0
        if form == "constant":
            return PressureCurve.constant(float(values[f"{p}.constant"])), 0.0
        kw = {k: float(values[f"{p}.{k}"]) for k in wiebe + ("efficiency", "form", "gamma") if f"{p}.{k}" in values}
        burn = WiebeCombustion(**kw)
    except ValueError as exc:
        raise _prefixed(exc, "" if str(exc).startswith(p) else f"{p}.", where) from None
    return burn.pressure_curve(area, radius, rod), 101325.0


def _scaled_to_peak(curve, peak: float, crankcase: float, where: str):
    """``curve`` with its part above ``crankcase`` scaled so that its highest pressure is ``peak``."""
    from .combustion import PressureCurve

    top = curve.peak
    if top <= crankcase or peak <= crankcase:
        raise ModelError(f"{where}: excitation.engine.pressure.peak: {peak:g} Pa and the curve's {top:g} Pa must "
                         f"both exceed the crankcase pressure {crankcase:g} Pa")
    return PressureCurve(curve.angle, crankcase + (curve.pressure - crankcase) * (peak - crankcase) / (top - crankcase))


def _engine(values, structure: Structure, where: str) -> EngineDrive:
    from .engine import BalanceShaft, EngineSpec

    e = "excitation.engine"
    body = structure.drive.rpartition(".")[0]
    crank = {}
    for key in ("piston_area", "crank_radius", "rod_length"):
        v = _get(values, f"{e}.{key}", _get(values, f"excitation.{key}"))
        if v is None:
            raise ModelError(f"{where}: {e}.{key}: missing (give it here, or eq. 6's excitation.{key})")
        crank[key] = float(v)
    curve, crankcase = _pressure(values, where, crank["piston_area"], crank["crank_radius"], crank["rod_length"])
    crankcase = float(_get(values, f"{e}.crankcase_pressure", crankcase))
    if f"{e}.pressure.peak" in values:
        curve = _scaled_to_peak(curve, float(values[f"{e}.pressure.peak"]), crankcase, where)
    shafts = []
    for name in _names(values, f"{e}.balance_shafts"):
        b = f"{e}.balance_shafts.{name}"
        position = _get(values, f"{b}.position")
        try:
            shafts.append(BalanceShaft(float(values[f"{b}.order"]), float(_get(values, f"{b}.share", 1.0)),
                                       None if position is None else tuple(position)))
        except ValueError as exc:
            raise _prefixed(exc, f"{b}.", where) from None
    n = int(values[f"{e}.cylinders"])
    arrays = {k: _get(values, f"{e}.{k}") for k in ("firing_intervals", "bank_angles", "pressure_scale",
                                                    "phase_offset")}
    fraction = _get(values, "excitation.fraction", 1.0)
    try:
        spec = EngineSpec(
            n, tuple(int(x) if float(x).is_integer() else float(x) for x in values[f"{e}.firing_order"]),
            crank["piston_area"], crank["crank_radius"],
            crank["rod_length"], tuple(_get(values, f"{e}.cylinder_positions", np.zeros(n))),
            tuple(values[f"{e}.crank_centre"]), tuple(values[f"{e}.crank_axis"]), tuple(values[f"{e}.cylinder_axis"]),
            float(_get(values, f"{e}.reciprocating_mass", 0.0)), float(_get(values, f"{e}.rotating_mass", 0.0)),
            float(_get(values, f"{e}.counterweight_share", 1.0)),
            **{k: None if v is None else tuple(float(x) for x in v) for k, v in arrays.items()},
            crankcase_pressure=crankcase, balance_shafts=tuple(shafts),
            gas_share=float(_get(values, f"{e}.gas_share", fraction)))
    except ValueError as exc:
        raise _prefixed(exc, f"{e}.", where) from None
    com, size = values[f"{body}.com"], values[f"{body}.size"]
    gap = float(np.linalg.norm(np.maximum(np.abs(np.asarray(spec.crank_centre) - com) - size / 2, 0.0)))
    if gap > ENGINE_BOX_MARGIN:
        raise ModelError(f"{where}: {e}.crank_centre: {gap:.3g} m outside the box of {body!r}, the body the engine "
                         f"drives (the drive {structure.drive}); more than {ENGINE_BOX_MARGIN:g} m")
    return EngineDrive(spec, curve, body, np.asarray(com, dtype=float),
                       _get(values, f"{e}.kinematics", "exact") == "exact")


def _components(values, structure: Structure, where: str) -> tuple[Component, ...]:
    out = []
    for name in _names(values, "excitation.components"):
        c = f"excitation.components.{name}"
        coordinate = values[f"{c}.coordinate"]
        if coordinate not in structure.coordinates:
            raise ModelError(f"{where}: {c}.coordinate: {coordinate!r} is not a coordinate of the model "
                             f"({', '.join(structure.coordinates)})")
        order = float(values[f"{c}.order"])
        if not is_order(order):
            raise ModelError(f"{where}: {c}.order: {order:g} is not an engine order of a four-stroke (a multiple of "
                             "0.5, whole over one 720° cycle)")
        out.append(Component(name, coordinate, order, float(values[f"{c}.amplitude"]),
                             float(_get(values, f"{c}.phase", 0.0))))
    return tuple(out)


def _speed(values, where: str) -> SpeedProfile | None:
    s = "excitation.speed"
    if not any(k.startswith(s + ".") for k in values):
        return None
    inertia, delta = _get(values, f"{s}.crank_inertia"), _get(values, f"{s}.irregularity")
    if inertia is not None and delta is not None:
        raise ModelError(f"{where}: {s}.irregularity: give the crank train's inertia or the irregularity, not both "
                         f"({s}.crank_inertia is given too)")
    band, rate = _get(values, f"{s}.wander_band"), _get(values, f"{s}.wander_rate")
    if (band is None) != (rate is None):
        raise ModelError(f"{where}: {s}.{'wander_rate' if rate is None else 'wander_band'}: missing (a wander needs "
                         "its band and its rate)")
    if band is not None and not band[0] <= band[1]:
        raise ModelError(f"{where}: {s}.wander_band: {np.asarray(band).tolist()} rad/s must rise (low, high)")
    time, speed = _get(values, f"{s}.time"), _get(values, f"{s}.speed")
    if (time is None) != (speed is None):
        raise ModelError(f"{where}: {s}.{'speed' if speed is None else 'time'}: missing (a speed table needs both "
                         "columns)")
    if time is not None:
        _check_profile(time, speed, None, s, where)
        if band is not None:
            raise ModelError(f"{where}: {s}.wander_band: give a wander or a speed table, not both")
    return SpeedProfile(None if inertia is None else float(inertia), None if delta is None else float(delta),
                        None if band is None else (float(band[0]), float(band[1])),
                        None if rate is None else float(rate), time, speed)


def _check_profile(time, speed, torque, prefix: str, where: str) -> None:
    if len(time) < 2 or np.any(np.diff(time) <= 0):
        raise ModelError(f"{where}: {prefix}.time: the times must increase strictly (at least two)")
    if time[0] < 0:
        raise ModelError(f"{where}: {prefix}.time: starts at {time[0]:g} s, before 0")
    for name, col in (("speed", speed), ("torque", torque)):
        if col is not None and len(col) != len(time):
            raise ModelError(f"{where}: {prefix}.{name}: {len(col)} values for {len(time)} times")


def _transients(values, where: str) -> dict[str, Transient]:
    out = {}
    for name in _names(values, "transients"):
        t = f"transients.{name}"
        time, speed = values[f"{t}.time"], values[f"{t}.speed"]
        torque = _get(values, f"{t}.torque")
        _check_profile(time, speed, torque, t, where)
        out[name] = Transient(name, time, speed, np.full(len(time), np.nan) if torque is None else torque)
    return out


def default_transient(name: str, idle_speed: float, idle_torque: float) -> Transient:
    """The documented default profile ``name`` (start, stop, ac-on) of an engine idling at ``idle_speed`` (rad/s)
    whose mean gas torque is ``idle_torque`` (N·m); docs/model-file.md, "Transients", gives the numbers."""
    n, t0 = float(idle_speed), float(idle_torque)
    rpm = 2 * math.pi / 60
    if name == "start":  # the starter cranks at 200 rpm, the engine fires at 0.5 s, flares to 1.3 x idle, settles
        time = [0.0, 0.15, 0.5, 0.8, 1.3, 2.5]
        speed = [0.0, 200 * rpm, 250 * rpm, 1.3 * n, n, n]
        torque = [0.0, 0.0, 0.0, 2.5 * t0, t0, t0]
    elif name == "stop":  # the fuel is cut at 0.3 s and the engine runs down through the mount resonances
        time = [0.0, 0.3, 0.5, 1.0, 1.4, 2.5]
        speed = [n, n, 0.75 * n, 0.3 * n, 0.0, 0.0]
        torque = [t0, t0, 0.0, 0.0, 0.0, 0.0]
    elif name == "ac-on":  # the compressor's clutch engages at 0.5 s: a 15 N·m load step, a 50 rpm dip
        time = [0.0, 0.5, 0.6, 0.9, 1.6, 3.0]
        speed = [n, n, n - 20 * rpm, n - 50 * rpm, n, n]
        torque = [t0, t0, t0 + 15.0, t0 + 15.0, t0 + 15.0, t0 + 15.0]
    else:
        raise KeyError(name)
    return Transient(name, np.array(time), np.array(speed), np.array(torque), declared=False)


def drive_parts_of(values: Mapping[str, Any], structure: Structure, where: str) -> DriveParts:
    """The components, engine, speed and transients the resolved ``values`` declare, checked (one line naming the
    key otherwise); an empty :class:`DriveParts` for a file without them."""
    keys = [k for k in values if k.startswith(("excitation.components.", "excitation.engine.", "excitation.speed.",
                                               "transients."))]
    if not keys:
        return DriveParts()
    components = _components(values, structure, where)
    engine = _engine(values, structure, where) if f"excitation.engine.cylinders" in values else None
    if engine is None and "excitation.speed" in {k.rsplit(".", 1)[0] for k in keys}:
        raise ModelError(f"{where}: excitation.speed: the crank's speed drives an engine: declare [excitation.engine]")
    transients = _transients(values, where)
    if transients and engine is None:
        raise ModelError(f"{where}: transients.{next(iter(transients))}: a transient runs an engine: declare "
                         "[excitation.engine]")
    order = float(values["excitation.order"])
    if (components or engine is not None) and not is_order(order):
        raise ModelError(f"{where}: excitation.order: {order:g} is not an engine order of a four-stroke (a multiple "
                         "of 0.5); with an engine or components it names the main order the seat level reports")
    highest = max([c.order for c in components] + ([DEFAULT_MAX_ORDER] if engine is not None else []) + [order])
    max_order = float(_get(values, "excitation.max_order", highest))
    if not is_order(max_order):
        raise ModelError(f"{where}: excitation.max_order: {max_order:g} is not an engine order (a multiple of 0.5)")
    if max_order < order:
        raise ModelError(f"{where}: excitation.max_order: {max_order:g} is below the main order excitation.order "
                         f"{order:g}")
    steps = int(_get(values, "excitation.steps_per_order_period", DEFAULT_STEPS_PER_ORDER_PERIOD))
    if steps < 8:
        raise ModelError(f"{where}: excitation.steps_per_order_period: at least 8 steps per period of the highest "
                         "order kept are needed")
    return DriveParts(components, engine, _speed(values, where), transients, max_order, steps)
