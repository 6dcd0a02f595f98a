"""A deflection shape drawn on the vehicle outline in four views: side, top, front and isometric.

Side (x–z) and top (x–y) views show bounce, pitch and yaw; roll and torsion (rotation about x) show only in the
front view (y–z, looking rearward) and the isometric view. Each body is drawn as its box where the recordings draw it
(:func:`suv_mj.model.boxes.body_boxes`: jointed segments meet at their joints; rest in grey, moved in its colour), each joint child's hinge point as a cross, each measurement point as a dot.
Any vehicle: the bodies come from ``model.bodies`` and the joints from ``model.structure``.

One rule sizes every drawn motion (the mode and ODS figures here, and the recordings' 3D scenes): the largest
motion of a measurement point is drawn :data:`DISPLAY_SHARE` of the vehicle's length (:func:`display_amplitude`),
where a motion's size is the peak distance a point moves from rest over what is shown (:func:`peak_point_motion`:
over the cycle of a harmonic shape, over the frames of a run), and its magnification is printed one way
(:func:`magnification_text`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..dynamics.kinematics import point_jacobian
from ..model import Model
from ..util.numbers import fixed, significant

__all__ = ["DISPLAY_SHARE", "VIEWS", "ShapeGeometry", "display_amplitude", "display_scale", "draw_view",
           "magnification_text", "peak_displacement", "peak_phase_shape", "peak_point_motion", "shape_figure",
           "shape_geometry", "vehicle_box"]

#: The largest motion of a measurement point is drawn this share of the vehicle's length (the longest edge of the
#: box around every body's box): 3 %, 0.14 m on the paper's 4.7 m SUV, visible at a glance and well inside a body.
DISPLAY_SHARE = 0.03
_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]  # the 12 box edges
_AZIMUTH, _ELEVATION = np.radians(-50.0), np.radians(25.0)  # the isometric camera: front right, above
_RIGHT = np.array([-np.sin(_AZIMUTH), np.cos(_AZIMUTH), 0.0])
_UP = np.array([-np.sin(_ELEVATION) * np.cos(_AZIMUTH), -np.sin(_ELEVATION) * np.sin(_AZIMUTH), np.cos(_ELEVATION)])
#: Each view: (title, horizontal axis, vertical axis, axis labels); an axis is a (3,) direction in vehicle axes.
VIEWS = {
    "side": ("side view (from the left)", np.eye(3)[0], np.eye(3)[2], ("x (m), forward +", "z (m)")),
    "top": ("top view", np.eye(3)[0], np.eye(3)[1], ("x (m), forward +", "y (m), left +")),
    "front": ("front view (looking rearward)", np.eye(3)[1], np.eye(3)[2], ("y (m), left +", "z (m)")),
    "iso": ("isometric view (front right, above)", _RIGHT, _UP, ("", "")),
}


def _edge_path(corners2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A box's 12 projected edges (``corners2``: (8, 2)) as one polyline, a NaN between edges."""
    seg = np.full((len(_EDGES), 3, 2), np.nan)
    seg[:, :2] = corners2[np.array(_EDGES)]
    return seg[:, :, 0].ravel(), seg[:, :, 1].ravel()


def _corners(com: np.ndarray, size: np.ndarray) -> np.ndarray:
    signs = np.array([[(i >> 0) & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)]) * 2.0 - 1.0
    return com + signs * size / 2


@dataclass(frozen=True, eq=False)
class ShapeGeometry:
    """Rest positions (m) and Jacobians (m per coordinate) of what the views draw.

    ``corners``: body → ((8, 3) box corners, (8, 3, n) their Jacobians); ``points``: (p, 3) measurement points
    and ``point_jacobians`` (p, 3, n); ``joints``: joint key → ((3,) hinge point, (3, n) its Jacobian on the
    child body); ``amplitude``: the vehicle's display amplitude (m, :func:`display_amplitude`).
    """

    corners: Mapping[str, tuple[np.ndarray, np.ndarray]]
    points: np.ndarray
    point_jacobians: np.ndarray
    joints: Mapping[str, tuple[np.ndarray, np.ndarray]]
    amplitude: float

    def displacements(self, q: np.ndarray) -> np.ndarray:
        """(p, 3) displacement (m) of the measurement points under the coordinates ``q`` (real or complex; rows of
        ``q`` give rows of (p, 3))."""
        return np.einsum("pcq,...q->...pc", self.point_jacobians, q)


def vehicle_box(model: Model):
    """The box (:class:`suv_mj.model.boxes.Box`) around every body's drawn box: the vehicle's extent at rest."""
    from ..model.boxes import Box, body_boxes

    boxes = list(body_boxes(model).values())
    return Box(np.min([b.lower for b in boxes], axis=0), np.max([b.upper for b in boxes], axis=0))


def display_amplitude(model: Model) -> float:
    """The distance (m) the most-moving measurement point of any drawn motion is drawn from rest: :data:`DISPLAY_SHARE`
    of the vehicle's length (:func:`vehicle_box`'s longest edge), to the millimetre."""
    return round(DISPLAY_SHARE * float(np.max(vehicle_box(model).size)), 3)


def peak_displacement(u: np.ndarray) -> np.ndarray:
    """Peak of |Re(u e^{iθ})| over θ: the semi-major axis (m) of the ellipse a complex vector traces.

    ``u`` (..., 3) complex; returns (...,). With a = Re u, b = Im u, |u(θ)|² = ½(a² + b²) + ½(a² − b²)cos 2θ
    − (a·b) sin 2θ, whose maximum is ½(a² + b²) + √(¼(a² − b²)² + (a·b)²).
    """
    a, b = u.real, u.imag
    aa, bb, ab = (a * a).sum(-1), (b * b).sum(-1), (a * b).sum(-1)
    return np.sqrt(0.5 * (aa + bb) + np.sqrt(0.25 * (aa - bb) ** 2 + ab**2))


def peak_point_motion(geometry: ShapeGeometry, q: np.ndarray) -> float:
    """The largest distance (m) a measurement point moves from rest under ``q``: over the cycle of a complex
    amplitude (its ellipse's semi-major axis, :func:`peak_displacement`), at a real shape, or over the rows (frames)
    of real coordinates relative to rest."""
    u = geometry.displacements(np.asarray(q))
    return float(np.max(peak_displacement(u) if np.iscomplexobj(u) else np.linalg.norm(u, axis=-1), initial=0.0))


def magnification_text(magnification: float) -> str:
    """How every figure, recording tab and note prints a magnification: ×7533, ×864, ×12.5."""
    return f"×{fixed(magnification, 0) if magnification >= 100 else significant(magnification, 3)}"


def shape_geometry(model: Model) -> ShapeGeometry:
    """The boxes, measurement points and hinge points of ``model`` with their Jacobians, and its display
    amplitude."""
    from ..model.boxes import body_boxes

    corners = {}
    for name, box in body_boxes(model).items():  # where the recording draws them: jointed segments meet
        c = _corners(box.centre, box.size)
        corners[name] = (c, np.array([point_jacobian(model, name, p) for p in c]))
    pts = [np.asarray(p, float) for b in model.bodies.values() for p in b.measurement_points]
    jac = [point_jacobian(model, name, p) for name, b in model.bodies.items() for p in b.measurement_points]
    s = model.structure
    joints = {s.joint_of[b]: (np.asarray(s.pivot[b], float), point_jacobian(model, b, s.pivot[b]))
              for b in s.bodies if s.is_joint_child(b)}
    n = len(s.coordinates)
    return ShapeGeometry(corners, np.array(pts).reshape(-1, 3), np.array(jac).reshape(-1, 3, n), joints,
                         display_amplitude(model))


def peak_phase_shape(geometry: ShapeGeometry, q: np.ndarray) -> np.ndarray:
    """The real shape Re(q e^{iθ}) at the instant θ when the measurement points are furthest from rest.

    With u = J q, |Re(u e^{iθ})|² summed over the points is ½(a² + b²) + ½(a² − b²) cos 2θ − (a·b) sin 2θ
    (a = Re u, b = Im u), largest at 2θ = atan2(−2a·b, a² − b²).
    """
    u = geometry.displacements(np.asarray(q, complex))
    a, b = u.real.ravel(), u.imag.ravel()
    theta = 0.5 * np.arctan2(-2 * (a @ b), a @ a - b @ b)
    return (np.asarray(q, complex) * np.exp(1j * theta)).real


def draw_view(ax, geometry: ShapeGeometry, q: np.ndarray, scale: float, view: str, *, labels: bool = True,
              colours: Mapping[str, str] | None = None) -> None:
    """Draw the shape ``q`` (real coordinates, m and rad) magnified ``scale`` times into ``ax`` as ``view``.

    ``labels``: the axes' labels and ticks (the isometric view has neither: its axes are drawn as a triad);
    ``colours``: body → colour (default the matplotlib cycle in body order). Lines are labelled by body, so
    ``ax.get_legend_handles_labels()`` gives one entry per body (and the joints and the points).
    """
    title, h, v, (hl, vl) = VIEWS[view]
    proj = np.column_stack([h, v])
    for n, (name, (rest, jac)) in enumerate(geometry.corners.items()):
        moved = rest + scale * (jac @ q)
        r2, m2 = rest @ proj, moved @ proj
        colour = (colours or {}).get(name, f"C{n % 10}")
        # each box as one line of its 12 edges (NaN between them): two artists a body, not 24
        ax.plot(*_edge_path(r2), color="0.78", lw=0.7)
        ax.plot(*_edge_path(m2), color=colour, lw=1.3, label=name)
    pts = (geometry.points + scale * geometry.displacements(q)) @ proj
    ax.plot(pts[:, 0], pts[:, 1], "k.", ms=3.5, label="measurement points")
    if geometry.joints:
        hinge = np.array([(p + scale * (j @ q)) @ proj for p, j in geometry.joints.values()])
        ax.plot(hinge[:, 0], hinge[:, 1], "kx", ms=6, mew=1.5, label="joints (hinges)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=9)
    if view == "iso":
        ax.set_xticks([])
        ax.set_yticks([])
        _triad(ax)
    elif labels:
        ax.set_xlabel(hl, fontsize=8)
        ax.set_ylabel(vl, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    else:
        ax.tick_params(labelsize=7)


def _triad(ax) -> None:
    """The vehicle axes x, y, z as arrows in the isometric view's lower left corner (axes fraction)."""
    origin = np.array([0.12, 0.16])
    for axis, name in zip(np.eye(3), "xyz"):
        d = 0.11 * np.array([axis @ _RIGHT, axis @ _UP])
        ax.annotate("", xy=origin + d, xytext=origin, xycoords="axes fraction",
                    arrowprops={"arrowstyle": "->", "lw": 1})
        ax.annotate(name, xy=origin + 1.3 * d, xycoords="axes fraction", ha="center", va="center", fontsize=8,
                    color="0.2")


def display_scale(geometry: ShapeGeometry, q: np.ndarray, amplitude: float | None = None) -> float:
    """The magnification that draws the largest motion of a measurement point under ``q`` (:func:`peak_point_motion`:
    a real shape, a complex amplitude over its cycle, or frames of coordinates) ``amplitude`` m from rest (default
    the vehicle's, ``geometry.amplitude``; 0 for a motion that moves no point)."""
    peak = peak_point_motion(geometry, q)
    return (geometry.amplitude if amplitude is None else amplitude) / peak if peak > 0 else 0.0


def shape_figure(geometry: ShapeGeometry, q: np.ndarray, title: str, note: str = "", scale: float | None = None):
    """A real shape ``q`` in the four views: side and top on the left, front and isometric on the right.

    The shape is magnified by ``scale`` (default :func:`display_scale`: its most-moving measurement point drawn the
    vehicle's display amplitude from rest); ``title`` and ``note`` (the drawing's key) go on two lines above the
    views.
    """
    from matplotlib.backends.backend_agg import RendererAgg

    from ..util.figures import pyplot

    scale = display_scale(geometry, q) if scale is None else scale
    width, height = _FIGURE_SIZE
    # A fixed layout, not matplotlib's constrained one: the four views' decorations are the same for every shape,
    # and a constrained figure is laid out in a drawing pass of its own before it is drawn (a mode figure took
    # twice as long). Only the legend's width depends on the vehicle (its body names); it is measured below.
    fig = pyplot().figure(figsize=_FIGURE_SIZE)
    fig.suptitle(title + ("\n" + note if note else ""), fontsize=10, y=1 - 0.12 / height, va="top")
    gs = fig.add_gridspec(2, 2, width_ratios=[2.2, 1], left=_MARGIN["left"] / width,
                          bottom=_MARGIN["bottom"] / height, top=1 - _MARGIN["top"] / height)
    side = fig.add_subplot(gs[0, 0])
    axes = {"side": side, "top": fig.add_subplot(gs[1, 0], sharex=side),
            "front": fig.add_subplot(gs[0, 1]), "iso": fig.add_subplot(gs[1, 1])}
    for view, ax in axes.items():
        draw_view(ax, geometry, q, scale, view)
    legend = fig.legend(*side.get_legend_handles_labels(), loc="center right", fontsize=8,
                        bbox_to_anchor=(1 - 0.08 / width, 0.5))
    legend_in = legend.get_window_extent(RendererAgg(width * fig.dpi, height * fig.dpi, fig.dpi)).width / fig.dpi
    right = width - 0.08 - legend_in - _MARGIN["legend_gap"]
    axes_w = (right - _MARGIN["left"] - _MARGIN["wspace"]) / 2  # gridspec spacing: a fraction of the mean width
    axes_h = (height - _MARGIN["top"] - _MARGIN["bottom"] - _MARGIN["hspace"]) / 2
    gs.update(right=right / width, wspace=_MARGIN["wspace"] / axes_w, hspace=_MARGIN["hspace"] / axes_h)
    return fig


_FIGURE_SIZE = (12.0, 7.2)  # inches
#: The shape figure's margins (inches): room for the two-line title and a view's title above the top row, tick
#: labels and axis labels left of and below each view, and the gap between the views and the legend.
_MARGIN = {"left": 0.62, "bottom": 0.5, "top": 0.85, "wspace": 0.72, "hspace": 0.72, "legend_gap": 0.15}
