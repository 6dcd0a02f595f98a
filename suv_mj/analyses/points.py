"""Responses anywhere: the acceleration level at any point fixed to a body, in any direction, from the linear system.

A point p fixed to body b moves by u = J_p q with J_p = J_com − [r]× J_ω (r = p − mass centre, at rest;
:func:`suv_mj.dynamics.kinematics.point_jacobian`); its acceleration along the unit vector d is d·J_p q̈. So a point is one row
``d @ J_p`` (n,), the same kind of row as the seat's vertical displacement row of
:class:`~suv_mj.dynamics.linear.LinearSystem` (``Jz_seat``), and a system whose output is moved to the point
(:func:`retarget`) gives that point's FRF, level and fast-path studies with no other change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .context import AnalysisContext, context_of
from ..dynamics import linear
from ..dynamics.orders import main_force
from ..model.speed import rpm_for_frequency
from ..model import Model, ModelError
from ..dynamics.spectrum import level_db
from ..util.numbers import fixed, shortest, significant
from ..util.results import save_result

__all__ = ["BOX_TOLERANCE", "DIRECTION_LENGTH", "Point", "PointLevel", "PointLevels", "box_distance", "box_tolerance",
           "levels", "parse_point", "retarget", "row", "run_level", "seat_point", "time_domain_level"]

#: How far (m) outside its body's box a point may always lie. The boxes are for display (edges ``size`` about the
#: mass centre, which calibration moves), and the model file's own measurement points lie up to 0.45 m outside
#: them, so a point may also lie up to half the box's largest edge outside: a gross check (the wrong body, a
#: typing error of metres), not a surface test.
BOX_TOLERANCE = 0.10
#: Lengths a ``dx,dy,dz`` direction may have: it is normalised, so its scale means nothing, and beyond these its
#: length overflows or underflows (1e308,1e308,0 would become the zero vector and a level of −inf dB).
DIRECTION_LENGTH = (1e-6, 1e6)
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True, eq=False)
class Point:
    """A response point: ``body``, ``position`` (3,) global at rest (m), unit ``direction`` (3,), ``label``."""

    body: str
    position: np.ndarray
    direction: np.ndarray
    label: str

    def to_dict(self) -> dict:
        """``label``, ``body``, ``position_m``, ``direction``: the point as the JSON outputs name it."""
        return {"label": self.label, "body": self.body, "position_m": [float(x) for x in self.position],
                "direction": [float(x) for x in self.direction]}


@dataclass(frozen=True)
class PointLevel:
    """Frequency-domain response at one point: ``level_db`` (re the model's reference), peak ``amplitude`` (m/s²)."""

    point: Point
    frequency_hz: float
    amplitude: complex
    level_db: float

    def to_dict(self) -> dict:
        """The point's keys, ``frequency_hz``, ``level_db`` and ``accel_amplitude_m_s2`` (a ``--point`` JSON row)."""
        return {**self.point.to_dict(), "frequency_hz": self.frequency_hz, "level_db": self.level_db,
                "accel_amplitude_m_s2": abs(self.amplitude)}


@dataclass(frozen=True, eq=False)
class PointLevels:
    """The levels at several points (:func:`levels`), in the order asked for; iterable and indexable as a tuple.

    ``reference`` is the dB reference of the levels (m/s², ``seat.level_reference``).
    """

    levels: tuple[PointLevel, ...]
    reference: float

    def __iter__(self):
        return iter(self.levels)

    def __len__(self) -> int:
        return len(self.levels)

    def __getitem__(self, index):
        return self.levels[index]

    def to_dict(self) -> dict:
        """``{"points": [...]}``: one :meth:`PointLevel.to_dict` row per point (the ``--point`` JSON key)."""
        return {"points": [lv.to_dict() for lv in self.levels]}

    def table(self) -> str:
        """One line per point: its level (dB) and peak acceleration (m/s²) at its frequency."""
        from ..dynamics.spectrum import reference_text

        ref = reference_text(self.reference)
        return "\n".join(f"  point {lv.point.label}: {fixed(lv.level_db)} dB rms re {ref} at "
                         f"{shortest(lv.frequency_hz)} Hz (amplitude {significant(abs(lv.amplitude), 4)} m/s^2)"
                         for lv in self.levels)

    def plot(self, ax=None):
        """The level at each point (dB), one bar per point, labelled as given."""
        from ..dynamics.spectrum import reference_text
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(7, 3.5), layout="constrained")
        bars = ax.bar(range(len(self.levels)), [lv.level_db for lv in self.levels], color="C0")
        ax.bar_label(bars, labels=[fixed(lv.level_db) for lv in self.levels], fontsize=8)
        ax.set_xticks(range(len(self.levels)), [lv.point.label for lv in self.levels], fontsize=8, rotation=15)
        ax.set_ylabel(f"level (dB re {reference_text(self.reference)})")
        ax.margins(y=0.15)
        return fig

    def save(self, folder) -> Path:
        """Write ``points.json``, ``points.txt`` and ``points.png`` into ``folder`` (a path or a run folder;
        :func:`suv_mj.util.results.save_result`). Returns the folder."""
        return save_result(self, folder, "points")


def box_distance(model: Model, body: str, position) -> float:
    """Distance (m) of ``position`` from ``body``'s box (edges ``size`` about its mass centre); 0 inside."""
    b = model.bodies[body]
    excess = np.clip(np.abs(np.asarray(position, float) - b.com) - np.asarray(b.size, float) / 2, 0.0, None)
    scale = float(np.max(excess))
    return scale * float(np.linalg.norm(excess / scale)) if 0 < scale < math.inf else scale  # no overflow


def box_tolerance(model: Model, body: str) -> float:
    """How far (m) outside ``body``'s box a point fixed to it may lie (see :data:`BOX_TOLERANCE`)."""
    return max(BOX_TOLERANCE, 0.5 * float(np.max(model.bodies[body].size)))


def parse_point(text: str, model: Model, *, option: str = "--point") -> Point:
    """Parse ``BODY:x,y,z[:DIRECTION]`` (m; DIRECTION ``x``, ``y``, ``z`` or ``dx,dy,dz``; default ``z``).

    Raises
    ------
    ModelError
        One line naming ``option``: unknown body, malformed numbers, a zero direction, or a point more than
        :func:`box_tolerance` outside the body's box.
    """
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise ModelError(f"{option} {text}: expected BODY:x,y,z[:DIRECTION]")
    body, where = parts[0].strip(), parts[1]
    if body not in model.bodies:
        raise ModelError(f"{option} {text}: unknown body {body!r} (one of {', '.join(model.bodies)})")
    try:
        pos = np.array([float(v) for v in where.split(",")])
    except ValueError:
        raise ModelError(f"{option} {text}: the position must be three numbers x,y,z in metres") from None
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise ModelError(f"{option} {text}: the position must be three finite numbers x,y,z in metres")
    dtext = parts[2].strip().lower() if len(parts) == 3 else "z"
    if dtext in _AXES:
        d = np.array(_AXES[dtext])
    else:
        try:
            d = np.array([float(v) for v in dtext.split(",")])
        except ValueError:
            d = np.zeros(0)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise ModelError(f"{option} {text}: the direction must be x, y, z or a non-zero vector dx,dy,dz")
        scale = float(np.max(np.abs(d)))
        length = scale * float(np.linalg.norm(d / scale))  # without overflow: 1e308,1e308,0 has a length
        if not DIRECTION_LENGTH[0] <= length <= DIRECTION_LENGTH[1]:  # normalised, 1e308,1e308,0 would be zero
            raise ModelError(f"{option} {text}: the direction vector's length must lie between "
                             f"{DIRECTION_LENGTH[0]:g} and {DIRECTION_LENGTH[1]:g} (it is normalised)")
        d = d / length
    gap, limit = box_distance(model, body, pos), box_tolerance(model, body)
    if not gap <= limit:  # a gap that overflows (1e308 m) is refused as well
        far = f"{fixed(gap, 3)} m" if gap < 1e3 else f"{significant(gap, 3)} m, far"
        raise ModelError(f"{option} {text}: the point is {far} outside the {body} box "
                         f"(at most {fixed(limit)} m): is it on that body?")
    return Point(body, pos, d, text)


def seat_point(model: Model) -> Point:
    """The driver seat of the model file, vertical: the default response point and study objective."""
    return Point(model.seat.body, np.asarray(model.seat.point, float), np.array(_AXES["z"]), "seat")


def row(model: Model, sys: linear.LinearSystem, point: Point) -> np.ndarray:
    """(n,) displacement (m) of ``point`` along its direction per coordinate (m, rad)."""
    from ..dynamics.kinematics import point_jacobian

    return point.direction @ point_jacobian(model, point.body, point.position)


def retarget(model: Model, sys: linear.LinearSystem, point: Point) -> linear.LinearSystem:
    """``sys`` with its output (the ``Jz_seat`` row) moved to ``point``."""
    return replace(sys, Jz_seat=row(model, sys, point))


def levels(model: Model, points, frequency_hz: float | None = None, *,
           context: AnalysisContext | None = None) -> PointLevels:
    """Level of each point's acceleration under the gas torque at ``frequency_hz`` (default the idle frequency).

    The steady-state response q̂ = (K − ω²M + iωC)⁻¹ B M_t (eq. 6; :func:`suv_mj.analyses.ods.response`) once,
    then a = −ω² (row · q̂) per point. ``context``: ``model``'s analyses (its linear system), if already built.
    """

    sys = context_of(model, context).system
    f = model.excitation.frequency if frequency_hz is None else float(frequency_hz)
    q = linear.steady_state(sys, f, main_force(model, sys, rpm=None if frequency_hz is None else
                                               rpm_for_frequency(model, f)))
    w2 = (2 * math.pi * f) ** 2
    out = []
    for p in points:
        a = complex(-w2 * row(model, sys, p) @ q)
        out.append(PointLevel(p, f, a, level_db(a, model.seat.level_reference)))
    return PointLevels(tuple(out), model.seat.level_reference)


def time_domain_level(model: Model, point: Point, run, periods: int | None = None, *,
                      context: AnalysisContext | None = None) -> float:
    """Level (dB) at ``point`` from a time-domain run (:class:`~suv_mj.dynamics.simulate.HarmonicRun`).

    The point's displacement is row · q over the run's last ``periods`` excitation periods (default
    ``solver.window_periods``; linear kinematics, as the model); its harmonic at the drive frequency times −ω²
    is the acceleration amplitude. ``context``: ``model``'s analyses (the point's row), if already built.
    """
    from ..dynamics.spectrum import harmonic

    sys = context_of(model, context).system
    periods = model.solver.window_periods if periods is None else int(periods)
    samples = int(round(periods / (run.frequency_hz * run.dt)))
    x = np.asarray(run.qpos)[-samples:] @ row(model, sys, point)
    a = -((2 * math.pi * run.frequency_hz) ** 2) * harmonic(x, periods)
    return level_db(a, model.seat.level_reference)


def run_level(model: Model, run, direction, periods: int | None = None) -> float:
    """Level (dB) along ``direction`` of a time-domain run's accelerometer (``run.seat_accel``, global axes at rest).

    The harmonic at the drive frequency over the last ``periods`` periods (default ``solver.window_periods``).
    """
    from ..dynamics.spectrum import harmonic

    periods = model.solver.window_periods if periods is None else int(periods)
    samples = int(round(periods / (run.frequency_hz * run.dt)))
    a = harmonic(np.asarray(run.seat_accel)[-samples:] @ np.asarray(direction, float), periods)
    return level_db(a, model.seat.level_reference)
