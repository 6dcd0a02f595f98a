"""Where the file puts things (checked once per geometry, :class:`~suv_mj.model.geometry.Geometry`): every joint and connector point near a box of a body it belongs to, and each mass
centre among the points the file places on its body; a point metres away is a typing error, or on another body.

A body's box is its mass centre ± ``size``/2 (the seat's check, :data:`~suv_mj.model.geometry.SEAT_BOX_MARGIN`). The
boxes are for display and centred on the calibrated mass centre, so a real point may lie outside its body's box: a
suspension point at the wheel lies 0.35 m outside the floor's box on the paper's vehicle. A point is refused when it
lies more than :func:`margin` outside the box of every body it belongs to (a joint's parent and child, a connector's
two ends; the ground is no box). A mass centre is refused, before those, when every point on its body lies more
than that outside its box: the box moved with a mistyped mass centre (``0.65`` typed ``6.5``), which would otherwise
show as a part vibrating at an implausible frequency, and read as a unit slip.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

__all__ = ["MIN_MARGIN", "box_gap", "margin", "placement_message"]

#: The least distance (m) a joint or connector point may lie outside its body's box: 0.5 m, more than the 0.35 m of
#: the paper's calibrated suspension points (the seat's own check allows 0.4 m).
MIN_MARGIN = 0.5


def margin(body) -> float:
    """How far (m) a point may lie outside ``body``'s box: half the box's largest edge, at least :data:`MIN_MARGIN`."""
    return max(MIN_MARGIN, 0.5 * float(np.max(body.size)))


def box_gap(point, body) -> float:
    """The distance (m) from ``point`` to ``body``'s box (mass centre ± size/2); 0 inside."""
    return float(np.linalg.norm(np.maximum(np.abs(np.asarray(point) - body.com) - body.size / 2, 0.0)))


def _fmt(p) -> str:
    return "[" + ", ".join(f"{float(x):.4g}" for x in p) + "] m"


def _far(gaps, bodies) -> str:
    """"2.57 m outside the box of a (more than 0.5 m) and 2.28 m outside that of b (more than 0.847 m)"."""
    parts = [f"{g:.3g} m outside {'the box of' if k == 0 else 'that of'} {x} (more than {margin(bodies[x]):.3g} m)"
             for k, (g, x) in enumerate(gaps)]
    return " and ".join(parts)


def _points_on(name: str, connectors, joints, seat) -> list[tuple[str, np.ndarray]]:
    """Every point the file places on body ``name`` (its connector points, joint points, measurement points are
    added by the caller, the seat), with the key that places it."""
    out = [(f"{c.key}.points[{i}]", p) for c in connectors if name in (c.body_a, c.body_b)
           for i, p in enumerate(c.points)]
    out += [(f"joints.{j.key}.point", j.point) for j in joints if name in (j.parent, j.child)]
    if seat is not None and seat[0] == name:
        out.append(("seat.point", np.asarray(seat[1])))
    return out


def placement_message(bodies: Mapping, connectors, joints, seat=None) -> str | None:
    """The message refusing the first mass centre or point placed far from its body (see the module), or None.

    ``bodies``: anything with ``com``, ``size`` and ``measurement_points`` by name; ``seat``: ``(body name, point)``
    of the seat, one more point on its body for the mass-centre check. It depends on the geometry alone: the loader
    runs it once per geometry (:class:`suv_mj.model.geometry.Geometry`).
    """
    for name, b in bodies.items():
        points = _points_on(name, connectors, joints, seat)
        points += [(f"{name}.measurement_points[{i}]", p) for i, p in enumerate(b.measurement_points)]
        gaps = [box_gap(p, b) for _, p in points]
        m = margin(b)
        if points and min(gaps) > m:
            lo, hi = np.min([p for _, p in points], axis=0), np.max([p for _, p in points], axis=0)
            return (f"{name}.com: {_fmt(b.com)} puts the box of {name} {min(gaps):.3g} m or more from every point "
                    f"the file places on it ({len(points)}, between {_fmt(lo)} and {_fmt(hi)}; more than "
                    f"{m:.3g} m): a typing error in the mass centre?")
    for j in joints:
        ends = [x for x in (j.parent, j.child) if x in bodies]
        gaps = [(box_gap(j.point, bodies[x]), x) for x in ends]
        if all(g > margin(bodies[x]) for g, x in gaps):
            return f"joints.{j.key}.point: {_fmt(j.point)} lies {_far(gaps, bodies)}; is it on another body, or mistyped?"
    for c in connectors:
        ends = [x for x in (c.body_a, c.body_b) if x in bodies]
        for i, p in enumerate(c.points):
            gaps = [(box_gap(p, bodies[x]), x) for x in ends]
            if all(g > margin(bodies[x]) for g, x in gaps):
                return f"{c.key}.points[{i}]: {_fmt(p)} lies {_far(gaps, bodies)}; is it on another body, or mistyped?"
    return None
