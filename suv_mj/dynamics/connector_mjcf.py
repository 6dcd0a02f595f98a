"""MJCF fragments (lxml) of one connector instance with a characteristic: its network, or its force curve.

The generator (:mod:`suv_mj.dynamics.mjcf`) calls these with the two bodies' elements, their frames' global origins
at rest (bodies are axis-aligned with the global frame there), the instance's point and unit direction (global) and
the site spacing ``length``. Both builders put the two end sites where the generator puts a plain connector's
(``<name>.a`` at point − length/2·e on body a, ``<name>.b`` at point + length/2·e on body b).

- :func:`network_elements`: each internal node is a body on a slide along e, child of its parent terminal's body
  (end a's, end b's, or the parent node's) at that end's site, with the joint's armature as the node's inerter, its
  damping and stiffness; its body keeps only a token mass (:data:`NODE_MASS`, MuJoCo refuses a massless moving
  body), so the node loads neither body's inertia. A link between two terminals of one chain of slides is a fixed
  tendon on their joints (exactly linear); a link across the two ends is a spatial tendon between their sites
  (rest length ``length``), as a plain connector is, and the first such carries the instance's own name
  (``<group key>.<i>``, as a plain connector's tendon: its elongation, its colour), a force-free one added where the
  network has none.
- :func:`force_curve_elements`: the curve as a sum of spatial tendons between the end sites, each a deadband
  spring (MuJoCo's two-valued ``springlength``: no force between the two lengths, the tendon's stiffness beyond
  them): one linear tendon of the slope at zero (carrying the connector's damping) and one a kink
  (:meth:`~suv_mj.model.characteristics.ForceCurve.kinks`). Along the line of action the force is the curve exactly;
  a softening kink is a tendon of negative stiffness, which MuJoCo accepts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
from lxml import etree

from .network import Network
from ..model.characteristics import ForceCurve

__all__ = ["ConnectorMjcf", "NODE_MASS", "OPEN_LENGTH", "force_curve_elements", "network_elements"]

#: Mass (kg) and principal inertia (kg·m²) of a node's body: the least MuJoCo takes, the node's inertia is the
#: joint's armature.
NODE_MASS = 1e-9
NODE_INERTIA = 1e-12
#: Tendon length (m) standing for "never reached" at the open end of a compression-side deadband.
OPEN_LENGTH = 1e3


@dataclass(frozen=True)
class ConnectorMjcf:
    """The names of what a builder wrote: the two end sites, node bodies, node joints and tendons."""

    sites: tuple[str, str]
    bodies: tuple[str, ...]
    joints: tuple[str, ...]
    tendons: tuple[str, ...]


def _f(x: float) -> str:
    return format(float(x), ".15g")


def _v(a) -> str:
    return " ".join(_f(x) for x in a)


def _end_sites(elements, origins, name, body_a, body_b, point, e, length):
    ends = []
    for end, body, sign in (("a", body_a, -1.0), ("b", body_b, 1.0)):
        pos = point + sign * length / 2 * e
        etree.SubElement(elements[body], "site", name=f"{name}.{end}", pos=_v(pos - origins[body]))
        ends.append(pos)
    return ends


def _check(point, direction, length):
    p = np.asarray(point, dtype=float)
    e = np.asarray(direction, dtype=float)
    if p.shape != (3,) or e.shape != (3,) or not np.all(np.isfinite(p)) or not np.all(np.isfinite(e)):
        raise ValueError("point, direction: three finite numbers each")
    n = np.linalg.norm(e)
    if not n > 0:
        raise ValueError("direction: must not be zero")
    if not length > 0:
        raise ValueError(f"length: {length} m must be positive")
    return p, e / n


def network_elements(tendon: etree._Element, elements: Mapping[str, etree._Element], origins: Mapping[str, np.ndarray],
                     name: str, body_a: str, body_b: str, point, direction, length: float, network: Network,
                     *, rgba: str = "0.9 0.6 0.1 1") -> ConnectorMjcf:
    """Write one instance's network (module docstring) into the MJCF tree.

    Parameters
    ----------
    tendon : lxml element
        The model's ``<tendon>`` section.
    elements : mapping
        Body name → its ``<body>`` element (the world's ``<worldbody>`` for the ground).
    origins : mapping
        Body name → its frame's global position at rest (m).
    name : str
        The instance's name (``<group key>.<i>``): prefix of every element written.
    body_a, body_b : str
        The bodies of ends a and b (terminal 0 and 1).
    point, direction : array (3,)
        The instance's point (m) and line of action (from a to b), global.
    length : float
        Site spacing along the line (m), the spatial tendons' rest length.
    network : Network
        The instance's network.
    rgba : str
        Colour of the spatial tendons.
    """
    p, e = _check(point, direction, length)
    site_pos = _end_sites(elements, origins, name, body_a, body_b, p, e, length)
    terminal_body = {0: elements[body_a], 1: elements[body_b]}
    terminal_site = {0: f"{name}.a", 1: f"{name}.b"}
    chain: dict[int, list[str]] = {0: [], 1: []}  # terminal → the node joints from its end to it
    bodies, joints = [], []
    for k, node in enumerate(network.nodes):
        t = 2 + k
        parent_el = terminal_body[node.parent]
        if node.parent < 2:  # at its end's site, in that body's frame
            origin = origins[body_a if node.parent == 0 else body_b]
            pos = site_pos[node.parent] - origin
        else:
            pos = np.zeros(3)
        body = etree.SubElement(parent_el, "body", name=f"{name}.node{k}", pos=_v(pos))
        joint = f"{name}.node{k}"
        etree.SubElement(body, "joint", name=joint, type="slide", axis=_v(e), armature=_f(node.inertance),
                         damping=_f(node.damping), stiffness=_f(node.stiffness), springref="0")
        etree.SubElement(body, "inertial", pos="0 0 0", mass=_f(NODE_MASS), diaginertia=_v([NODE_INERTIA] * 3))
        etree.SubElement(body, "site", name=f"{name}.node{k}", pos="0 0 0")
        terminal_body[t], terminal_site[t] = body, f"{name}.node{k}"
        chain[t] = chain[node.parent] + [joint]
        bodies.append(body.get("name"))
        joints.append(joint)
    tendons = []
    across = next((k for k, ln in enumerate(network.links) if {ln.i, ln.j} == {0, 1}), None)
    if across is None:  # the instance's own tendon between its end sites, as a plain connector has (no force)
        el = etree.SubElement(tendon, "spatial", name=name, stiffness="0", damping="0", springlength=_f(length),
                              width="0.006", rgba=rgba)
        for end in ("a", "b"):
            etree.SubElement(el, "site", site=f"{name}.{end}")
        tendons.append(name)
    for k, link in enumerate(network.links):
        tname = name if k == across else f"{name}.link{k}"
        attrs = {"name": tname, "stiffness": _f(link.stiffness), "damping": _f(link.damping)}
        if network.root(link.i) == network.root(link.j):
            el = etree.SubElement(tendon, "fixed", springlength="0", **attrs)
            coef = {j: 0.0 for j in chain[link.i] + chain[link.j]}
            for j in chain[link.j]:
                coef[j] += 1.0
            for j in chain[link.i]:
                coef[j] -= 1.0
            for j, c in coef.items():
                if c:
                    etree.SubElement(el, "joint", joint=j, coef=_f(c))
        else:
            el = etree.SubElement(tendon, "spatial", springlength=_f(length), width="0.006", rgba=rgba, **attrs)
            for t in (link.i, link.j):
                etree.SubElement(el, "site", site=terminal_site[t])
        tendons.append(tname)
    return ConnectorMjcf((f"{name}.a", f"{name}.b"), tuple(bodies), tuple(joints), tuple(tendons))


def force_curve_elements(tendon: etree._Element, elements: Mapping[str, etree._Element],
                         origins: Mapping[str, np.ndarray], name: str, body_a: str, body_b: str, point, direction,
                         length: float, curve: ForceCurve, damping: float = 0.0, *,
                         rgba: str = "0.9 0.6 0.1 1") -> ConnectorMjcf:
    """Write one instance's force–deflection curve (module docstring) into the MJCF tree.

    Parameters
    ----------
    tendon, elements, origins, name, body_a, body_b, point, direction, length, rgba
        As :func:`network_elements`.
    curve : ForceCurve
        Tension (N) against extension (m) along the line of action.
    damping : float
        The connector's viscous damping (N·s/m), on the linear tendon.
    """
    p, e = _check(point, direction, length)
    _end_sites(elements, origins, name, body_a, body_b, p, e, length)
    k0, pts, dks = curve.kinks()
    if pts.size and pts[0] <= -length:
        raise ValueError(f"length: the curve's kink at {pts[0]:.6g} m is beyond the site spacing {length:.6g} m; "
                         "the spacing must exceed the compression travel")
    springs = [(name, k0, damping, (length, length))]
    for j, (b, dk) in enumerate(zip(pts, dks)):
        lengths = (0.0, length + b) if b > 0 else (length + b, length + OPEN_LENGTH)
        springs.append((f"{name}.kink{j}", dk, 0.0, lengths))
    for tname, k, c, lengths in springs:
        el = etree.SubElement(tendon, "spatial", name=tname, stiffness=_f(k), damping=_f(c),
                              springlength=_v(lengths), width="0.006", rgba=rgba)
        etree.SubElement(el, "site", site=f"{name}.a")
        etree.SubElement(el, "site", site=f"{name}.b")
    return ConnectorMjcf((f"{name}.a", f"{name}.b"), (), (), tuple(s[0] for s in springs))
