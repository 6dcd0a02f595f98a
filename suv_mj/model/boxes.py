"""Where each body and joint is drawn at rest (recordings, mode figures), from the geometry the model file declares.

A body's box is not centred on its calibrated mass centre (the calibration moves mass centres and joint points, not
the parts): it spans the points the model places on that body (its measurement points, the points of the joints it
takes part in, the seat on the seat's body), grown to the body's declared ``size`` along any axis where those points
span less, as near to centred on the mass centre as still holds every point. Two bodies joined by a joint then
meet at the joint's point: along the axis on which their boxes lie farthest apart, the parent's face towards the
child and the child's face towards the parent are both put through the joint's point (the next axis if that would
leave either box less than a tenth of its size along it, or cut another of their joints' points off; neither,
should every axis do so). (Connectors are drawn
between their MJCF sites, read from the compiled model: :func:`suv_mj.recording.record.connector_anchors`.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Model
from ..model.structure import GROUND, axis_vector

__all__ = ["Box", "HINGE_HALF_LENGTH", "body_boxes", "hinge_axes"]

#: The least share of its declared size a box keeps along the axis where a joint's face is put through its point.
_MIN_SHARE = 0.1
#: Half length (m) of the line drawn along each hinge axis through a joint's point.
HINGE_HALF_LENGTH = 0.3


@dataclass(frozen=True, eq=False)
class Box:
    """An axis-aligned box at rest: ``lower`` and ``upper`` corners (m, global)."""

    lower: np.ndarray
    upper: np.ndarray

    @property
    def centre(self) -> np.ndarray:
        return (self.lower + self.upper) / 2

    @property
    def size(self) -> np.ndarray:
        return self.upper - self.lower


def _declared_points(model: Model, name: str) -> np.ndarray:
    """The points (m) the model places on body ``name``: measurement points, its joints' points, the seat."""
    pts = [*np.asarray(model.bodies[name].measurement_points, float).reshape(-1, 3)]
    pts += [np.asarray(j.point, float) for j in model.joints if name in (j.parent, j.child)]
    if model.seat.body == name:
        pts.append(np.asarray(model.seat.point, float))
    return np.array(pts, float).reshape(-1, 3)


def body_boxes(model: Model) -> dict[str, Box]:
    """Each body's box at rest (module docstring): from its declared points and size, faces through its joints."""
    out = {}
    for name, body in model.bodies.items():
        pts = _declared_points(model, name)
        size = np.asarray(body.size, float)
        com = np.asarray(body.com, float)
        if len(pts):
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            short = hi - lo < size
            # as near the mass centre as the points allow: every point stays inside the grown box
            centre = np.clip(com, hi - size / 2, lo + size / 2)
            lo, hi = np.where(short, centre - size / 2, lo), np.where(short, centre + size / 2, hi)
        else:
            lo, hi = com - size / 2, com + size / 2
        out[name] = [lo.copy(), hi.copy()]
    for j in model.joints:
        if j.parent == GROUND or j.parent not in out or j.child not in out:
            continue
        parent, child = out[j.parent], out[j.child]
        apart = (child[0] + child[1]) / 2 - (parent[0] + parent[1]) / 2
        for a in np.argsort(-np.abs(apart), kind="stable"):  # the axis they lie farthest apart on, if it can be
            p = float(j.point[a])
            sign = 1.0 if apart[a] >= 0 else -1.0  # the child lies on the parent's +a (or -a) side
            up, down = (1, 0) if sign > 0 else (0, 1)  # the parent's face towards the child; the child's towards it
            keep = _MIN_SHARE * min(model.bodies[j.parent].size[a], model.bodies[j.child].size[a])
            others = {b: [o.point[a] for o in model.joints if o is not j and b in (o.parent, o.child)]
                      for b in (j.parent, j.child)}
            holds = (all(sign * (q - p) <= 1e-9 for q in others[j.parent])  # no other joint of theirs cut off
                     and all(sign * (q - p) >= -1e-9 for q in others[j.child]))
            if holds and sign * (p - parent[down][a]) >= keep and sign * (child[up][a] - p) >= keep:
                parent[up][a], child[down][a] = p, p
                break
        # no axis leaves both boxes a share of their size: they stay as they are, both holding the joint's point
    return {name: Box(np.minimum(lo, hi), np.maximum(lo, hi)) for name, (lo, hi) in out.items()}


def hinge_axes(model: Model) -> dict[str, np.ndarray]:
    """Per joint key, the segments (k, 2, 3) (m) drawn along each hinge axis it frees, through its point."""
    return {j.key: np.array([[j.point - HINGE_HALF_LENGTH * axis_vector(h),
                              j.point + HINGE_HALF_LENGTH * axis_vector(h)] for h in j.hinges], float).reshape(-1, 2, 3)
            for j in model.joints}
