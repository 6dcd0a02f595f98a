"""Operating deflection shape (ODS) at the idle frequency: how far each body's measurement points move, and how.

The steady-state response of the linear system to the gas torque is q̂ = (K − ω²M + iωC)⁻¹ B M_t
(:func:`suv_mj.dynamics.linear.steady_state`). A point fixed
to a body moves by u = J_p q̂ (complex, global axes), with the point Jacobian J_p = J_com − [r]× J_ω built from
the body's mass-centre Jacobians (r = point − mass centre, at rest). Over one cycle u traces an ellipse;
its peak displacement is the ellipse's semi-major axis, which is what an accelerometer array at that point
would report as the largest excursion.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .context import AnalysisContext, context_of
from .shape_views import (ShapeGeometry, display_scale, magnification_text, peak_displacement, peak_phase_shape,
                          shape_figure, shape_geometry)
from ..dynamics import linear
from ..dynamics.orders import drive_amplitude, main_force
from ..model.speed import rpm_for_frequency
from ..model import Model
from ..util.numbers import fixed, shortest, significant
from ..util.results import save_result

__all__ = ["MOTIONS", "BodyDeflection", "OperatingDeflection", "operating_deflection", "peak_displacement",
           "point_name", "response"]

#: Rigid-body motion components of a body, in vehicle axes: translations x, y, z (bounce) and rotations
#: about x (roll), y (pitch), z (yaw).
MOTIONS = ("x", "y", "bounce", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class BodyDeflection:
    """One body's share of the ODS.

    Attributes
    ----------
    peak_amplitude_m : float
        Largest peak displacement (m) over the body's measurement points.
    dominant_motion : str
        The rigid-body component (one of :data:`MOTIONS`) that moves the measurement points most.
    point : int
        Index of the measurement point with the peak (into ``Body.measurement_points``).
    motion_amplitudes : Mapping[str, float]
        Peak displacement (m) each motion component alone gives at the measurement points: the translation
        amplitude for x/y/bounce, the rotation amplitude times the largest lever arm for roll/pitch/yaw.
    segment : str
        The body this entry describes (differs from the key only for ``floor``).
    """

    peak_amplitude_m: float
    dominant_motion: str
    point: int
    motion_amplitudes: Mapping[str, float]
    segment: str


@dataclass(frozen=True, eq=False)
class OperatingDeflection:
    """The ODS at ``frequency_hz`` under a gas torque of ``torque_amplitude`` (N·m, peak).

    ``response`` (n,) complex peak amplitudes of MuJoCo's coordinates (m, rad); ``bodies`` every body and
    ``floor`` (the largest-moving body of the floor that carries the seat, :func:`suv_mj.analyses.cabin.floor_bodies`);
    ``point_displacement`` per body, (n_points, 3) complex displacement of
    each measurement point (m, global axes).
    """

    frequency_hz: float
    torque_amplitude: float
    response: np.ndarray
    bodies: Mapping[str, BodyDeflection]
    point_displacement: Mapping[str, np.ndarray]
    #: Each entry's peak measurement point, named where it sits among its body's points (:func:`point_name`).
    point_names: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    #: The floor body that moves most (the ``floor`` entry; a body named ``floor`` keeps its own entry instead).
    floor_segment: str = ""
    #: What drives it and in which unit: the gas torque in N·m, or a force (N) on a translation.
    drive: str = "gas torque"
    unit: str = "N·m"
    #: What :meth:`shape_plot` draws (the model's boxes, points and joints); None: no shape figure.
    geometry: ShapeGeometry | None = None

    def table(self) -> str:
        """The lines ``suv-mj ods`` prints: each body's peak displacement (µm), its acceleration (m/s²), where."""
        w2 = (2 * np.pi * self.frequency_hz) ** 2
        lines = [f"operating deflection shape at {shortest(self.frequency_hz)} Hz "
                 f"({self.drive} {significant(self.torque_amplitude, 4)} {self.unit} peak; peak over each body's measurement "
                 "points)",
                 f"{'body':26s} {'peak (um)':>10s} {'accel (m/s^2)':>13s}  {'at measurement point':24s} dominant motion"]
        for name, b in self.bodies.items():
            label = f"floor ({b.segment})" if name == "floor" and b.segment != name else name
            where = f"{b.point} {self.point_names.get(name, '')}"
            lines.append(f"{label:26s} {fixed(b.peak_amplitude_m * 1e6, 3):>10s} "
                         f"{significant(b.peak_amplitude_m * w2, 4):>13s}  {where:24s} {b.dominant_motion}")
        return "\n".join(lines)

    def plot(self, ax=None):
        """Each body's peak displacement (µm) over its measurement points, named with its dominant motion."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(8, 4), layout="constrained")
        names = [k for k in self.bodies if k != "floor" or self.bodies[k].segment == k]
        peaks = [self.bodies[k].peak_amplitude_m * 1e6 for k in names]
        bars = ax.bar(range(len(names)), peaks, color="C0")
        ax.bar_label(bars, labels=[self.bodies[k].dominant_motion for k in names], fontsize=8)
        ax.set_xticks(range(len(names)), names, fontsize=8)
        ax.set_ylabel("peak displacement (µm)")
        ax.set_title(f"Operating deflection shape at {shortest(self.frequency_hz)} Hz "
                     f"({self.drive} {significant(self.torque_amplitude, 4)} {self.unit} peak)", fontsize=10)
        ax.margins(y=0.15)
        return fig

    def shape(self) -> np.ndarray:
        """The real deflection (m, rad per coordinate) at the instant of the cycle when the measurement points are
        furthest from rest (:func:`suv_mj.analyses.shape_views.peak_phase_shape`)."""
        return peak_phase_shape(self.geometry, self.response)

    def peak_motion_m(self) -> float:
        """The largest distance a measurement point moves from rest over the cycle (m): the largest of the bodies'
        peak displacements, what :meth:`magnification` draws the vehicle's display amplitude."""
        return max(b.peak_amplitude_m for b in self.bodies.values())

    def magnification(self) -> float:
        """The one magnification the ODS is drawn with, in the shape figure and in the recording: the vehicle's
        display amplitude over :meth:`peak_motion_m` (:func:`suv_mj.analyses.shape_views.display_scale`)."""
        return display_scale(self.geometry, self.response)

    def display_note(self) -> str:
        """The ODS's size and magnification in words, as the shape figure and the recording print them."""
        return (f"largest point motion {significant(self.peak_motion_m() * 1e6, 3)} µm over the cycle, drawn "
                f"{fixed(self.geometry.amplitude * 1e3, 0)} mm ({magnification_text(self.magnification())})")

    def shape_plot(self):
        """The deflection shape on the vehicle outline in side, top, front and isometric views, drawn at the
        instant of largest motion with :meth:`magnification` (the most-moving point's peak over the cycle drawn the
        vehicle's display amplitude)."""
        q = self.shape()
        return shape_figure(self.geometry, q,
                            f"Operating deflection shape at {shortest(self.frequency_hz)} Hz ({self.drive} "
                            f"{significant(self.torque_amplitude, 4)} {self.unit} peak), at the instant of largest "
                            "motion",
                            f"{self.display_note()}; grey: rest; dots: measurement points; crosses: joints",
                            scale=self.magnification())

    def save(self, folder) -> Path:
        """Write ``ods.json`` (:meth:`to_dict`), ``ods.txt`` (:meth:`table`), ``ods.png`` (:meth:`plot`) and, with
        a geometry, ``ods_shape.png`` (:meth:`shape_plot`) into ``folder`` (a path or a run folder;
        :func:`suv_mj.util.results.save_result`). Returns the folder."""
        return save_result(self, folder, "ods",
                           figures={"ods_shape.png": self.shape_plot} if self.geometry is not None else None)

    def to_dict(self) -> dict:
        """The ``suv-mj ods --json`` object (the documented JSON keys)."""
        return {"frequency_hz": self.frequency_hz,
                "bodies": {k: {"peak_amplitude_m": v.peak_amplitude_m, "dominant_motion": v.dominant_motion}
                           for k, v in self.bodies.items()},
                "floor_segment": self.floor_segment,
                "gas_torque_amplitude_Nm": self.torque_amplitude}


def point_name(points: np.ndarray, index: int) -> str:
    """Where measurement point ``index`` of ``points`` (n, 3) m sits among them: "front left upper" and so on.

    Vehicle axes: +x forward, +y left, +z up; each word compares the point with the middle of the points along
    one axis and is left out where the points do not differ along it (the radiator's points share one x).
    """
    p = np.asarray(points, float)
    mid = (p.min(axis=0) + p.max(axis=0)) / 2
    words = []
    for axis, (plus, minus) in enumerate((("front", "rear"), ("left", "right"), ("upper", "lower"))):
        if np.ptp(p[:, axis]) > 1e-9:
            words.append(plus if p[index, axis] > mid[axis] else minus)
    return " ".join(words) or "centre"


def response(sys: linear.LinearSystem, frequency_hz: float, torque_amplitude: float) -> np.ndarray:
    """Complex peak amplitude q̂ (n,) of the coordinates (m, rad) under a harmonic gas torque (N·m, peak):
    :func:`suv_mj.dynamics.linear.steady_state` under the drive B·``torque_amplitude``."""
    return linear.steady_state(sys, frequency_hz, sys.B * torque_amplitude)


def _body(model: Model, sys: linear.LinearSystem, q: np.ndarray, name: str) -> tuple[BodyDeflection, np.ndarray]:
    from ..dynamics.kinematics import point_jacobian

    body = model.bodies[name]
    u = np.array([point_jacobian(model, name, p) @ q for p in body.measurement_points])
    peaks = peak_displacement(u)
    jp, jr = sys.body_jacobians[name]
    trans, rot = np.abs(jp @ q), np.abs(jr @ q)
    r = body.measurement_points - body.com
    # Lever arm of each point about each axis through the mass centre: its distance from that axis.
    lever = np.sqrt(np.sum(r**2, axis=1)[:, None] - r**2).max(axis=0)
    amps = dict(zip(MOTIONS, [float(x) for x in np.concatenate([trans, rot * lever])]))
    k = int(np.argmax(peaks))
    return BodyDeflection(float(peaks[k]), max(amps, key=amps.get), k, MappingProxyType(amps), name), u


def operating_deflection(model: Model, *, frequency_hz: float | None = None, torque_amplitude: float | None = None,
                         context: AnalysisContext | None = None) -> OperatingDeflection:
    """The ODS of ``model`` at the idle frequency under the idle gas torque (eq. 6), from the linear path.

    Parameters
    ----------
    model : Model
        Supplies the measurement points, the excitation and the geometry.
    frequency_hz : float, optional
        Default ``model.excitation.frequency`` (27.7 Hz).
    torque_amplitude : float, optional
        Peak gas torque (N·m); default the model's idle gas torque.
    context : AnalysisContext, optional
        ``model``'s analyses (its linear system), if already built (:class:`suv_mj.analyses.context.AnalysisContext`).
    """
    sys = context_of(model, context).system
    f = model.excitation.frequency if frequency_hz is None else float(frequency_hz)
    if torque_amplitude is None:  # the model's own drive at its main order (an engine's wrench, or B·M_t)
        mt = drive_amplitude(model, sys)
        q = linear.steady_state(sys, f, main_force(model, sys, rpm=None if frequency_hz is None else
                                                   rpm_for_frequency(model, f)))
    else:
        mt = float(torque_amplitude)
        q = response(sys, f, mt)
    bodies, points = {}, {}
    from .cabin import floor_bodies

    for name in model.bodies:
        bodies[name], points[name] = _body(model, sys, q, name)
    largest = max(floor_bodies(model), key=lambda s: bodies[s].peak_amplitude_m)
    if "floor" not in model.bodies:
        bodies["floor"] = bodies[largest]
    q.setflags(write=False)
    for u in points.values():
        u.setflags(write=False)
    names = {k: point_name(model.bodies[b.segment].measurement_points, b.point) for k, b in bodies.items()}
    from ..model.excitation import drive_name, drive_unit

    return OperatingDeflection(f, mt, q, MappingProxyType(bodies), MappingProxyType(points), MappingProxyType(names),
                               largest, drive_name(model.excitation), drive_unit(model.excitation),
                               shape_geometry(model))
