"""Is each part's own natural frequency one a vehicle part has? Judged both ways, for every part, on load.

A unit slip shows as a part that would vibrate far outside what vehicle parts do: ``"11.5 g"`` for a radiator, a
stiffness in N/m where N/mm was meant. Each part is judged alone, by its own frequency:

- a body on all its connectors and joint hinges, the other bodies held still (the loader's ``part_frequencies``),
  along and about each of its motions: sqrt(K / m) and sqrt(K / I) over 2π;
- a connector group alone carrying the mass it holds: sqrt(λ / m)/2π with λ the largest eigenvalue of the group's
  stiffness k Σ d dᵀ and m the mass of the body it holds against the ground, or the reduced mass of the two bodies
  it joins (a 28.9 N/m suspension instead of 28.9 N/mm carries the floor at 0.04 Hz; the body check, which sums the
  floor's engine mounts with it, does not see it);
- a joint hinge alone carrying its child about the joint's point: sqrt(k / I)/2π, I the child's moment of inertia
  about the hinge axis through the point;

and each body's mass against its inertia: its radius of gyration sqrt(I/m) about each axis within
:data:`GYRATION_RATIO` times that of a solid box of its ``size`` (a mass in t for kg leaves the frequencies plausible
and the body a point).

Outside the plausible band (the loader's ``PART_FREQUENCY_BAND``, 0.1-200 Hz) the part is refused, naming its keys,
unless the model file accepts it: ``[plausibility]`` maps a part (a body, a connector group, or a joint hinge
``joints.<j>.<axis>``) to the reason it is real (``"battery.mount" = "a stiff rubber-metal mount: 255 Hz on its
own, measured"``). A part accepted so is accepted in every check that names it (a body and the stiffest connector
its message names, a connector and the body it carries, a hinge and its joint's child).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .structure import TRANSLATIONS

__all__ = ["GYRATION_RATIO", "SECTION", "allowed_message", "connector_frequencies", "hinge_frequencies", "parse_allowed",
           "part_message"]

#: The model file's table of accepted parts: part → the reason it is real.
SECTION = "plausibility"


def parse_allowed(table: Any) -> tuple[dict[str, str], str | None]:
    """``[plausibility]``: part → reason, and the message refusing its form (None when it is well formed)."""
    if not isinstance(table, dict):
        return {}, f"{SECTION}: expected a table of \"<part>\" = \"<why it is real>\""
    for key, reason in table.items():
        if not isinstance(reason, str) or not reason.strip():
            return {}, (f"{SECTION}.{key}: expected the reason the part is real, as text (\"{key}\" = \"a stiff "
                        "mount, measured on the rig\")")
    return {k: v.strip() for k, v in table.items()}, None


def allowed_message(allowed: Mapping[str, str], bodies, connectors, joints) -> str | None:
    """The message refusing a ``[plausibility]`` key that names no part of the model, or None."""
    parts = set(bodies) | {c.key for c in connectors} | {f"joints.{j.key}" for j in joints}
    parts |= {f"joints.{j.key}.{a}" for j in joints for a in j.hinges}
    for key in allowed:
        if key not in parts:
            return (f"{SECTION}.{key}: not a part of the model (a body, a connector group or a joint hinge "
                    "joints.<j>.<axis>)")
    return None


def _line_eigen(directions: np.ndarray) -> float:
    """The largest eigenvalue of Σ d dᵀ over a group's lines of action."""
    d = np.asarray(directions, dtype=float)
    return float(np.linalg.eigvalsh(d.T @ d)[-1])


def connector_frequencies(bodies: Mapping, connectors) -> dict[str, tuple[float, str, float]]:
    """Connector group → (its own frequency in Hz, the body it carries, that mass in kg): the group alone holding
    that body (against the ground, or the lighter of two bodies through their reduced mass) along its stiffest
    direction. Groups of zero stiffness are left out."""
    out = {}
    for c in connectors:
        if c.stiffness <= 0:
            continue
        mb = bodies[c.body_b].mass
        if c.body_a in bodies:
            ma = bodies[c.body_a].mass
            carried, mass = (c.body_a if ma < mb else c.body_b), ma * mb / (ma + mb)
        else:
            carried, mass = c.body_b, mb
        k = c.stiffness * _line_eigen(c.directions)
        out[c.key] = (math.sqrt(k / mass) / (2 * math.pi), carried, mass)
    return out


def hinge_frequencies(bodies: Mapping, joints) -> dict[str, tuple[float, str, float]]:
    """``joints.<j>.<axis>`` → (its own frequency in Hz, the child, the child's moment of inertia about the hinge
    axis through the joint's point in kg·m²: I_aa + m (|r|² − r_a²) with r from the point to the mass centre).
    Hinges of zero stiffness are left out."""
    out = {}
    for j in joints:
        b = bodies[j.child]
        arm = (b.com - j.point).tolist()
        r2 = sum(x * x for x in arm)
        for axis, h in j.hinges.items():
            if h.stiffness <= 0:
                continue
            k = "xyz".index(axis[-1])
            inertia = float(b.inertia[k, k]) + b.mass * (r2 - arm[k] ** 2)
            out[f"joints.{j.key}.{axis}"] = (math.sqrt(h.stiffness / inertia) / (2 * math.pi), j.child, inertia)
    return out


def _accept(allowed: Mapping[str, str], *parts: str) -> bool:
    return any(p in allowed for p in parts)


def _hint(part: str) -> str:
    return f"or, for a real part, say why in [{SECTION}] (\"{part}\" = \"<why it is real>\")"


def part_message(body_frequencies: Mapping[str, Mapping[str, float]], bodies: Mapping, connectors, joints,
                 allowed: Mapping[str, str], band: tuple[float, float]) -> str | None:
    """The message refusing the first part whose own frequency lies outside ``band`` (Hz) and that ``allowed``
    does not accept, or None: the bodies (``body_frequencies``: body → motion → Hz), then the connector groups,
    then the joint hinges; before them, a key of ``allowed`` that names no part."""
    lo, hi = band
    connectors = list(connectors)
    if allowed and (unknown := allowed_message(allowed, bodies, connectors, joints)):
        return unknown
    for name, freqs in body_frequencies.items():
        for motion, f in freqs.items():
            if lo <= f <= hi:
                continue
            own = [c for c in connectors if name in (c.body_a, c.body_b)]
            stiffest = max(own, key=lambda c: c.stiffness).key if own else None
            if _accept(allowed, name, *([stiffest] if stiffest else [])):
                continue
            stiff = f"{stiffest}.stiffness" if stiffest else "its joints"
            inert = f"{name}.mass" if motion in TRANSLATIONS else f"{name}.inertia"
            return (f"{inert} or {stiff}: the {name} alone on its connectors would vibrate at {f:.4g} Hz in "
                    f"{motion}, outside the plausible {lo:g}-{hi:g} Hz; check their units ({name}.mass "
                    f"{bodies[name].mass:.4g} kg), {_hint(name)}")
    by_key = {c.key: c for c in connectors}
    for key, (f, carried, mass) in connector_frequencies(bodies, connectors).items():
        if lo <= f <= hi or _accept(allowed, key, carried):
            continue
        c = by_key[key]
        return (f"{key}.stiffness: {c.stiffness:.4g} N/m a line, {c.count} line{'s' if c.count > 1 else ''}: alone "
                f"it would carry {carried} ({mass:.4g} kg) at {f:.4g} Hz, outside the plausible {lo:g}-{hi:g} Hz; "
                f"check its unit, {_hint(key)}")
    for key, (f, child, inertia) in hinge_frequencies(bodies, joints).items():
        if lo <= f <= hi or _accept(allowed, key, key.rpartition(".")[0], child):
            continue
        return (f"{key}.stiffness: alone it would turn {child} ({inertia:.4g} kg*m^2 about the hinge) at {f:.4g} Hz, "
                f"outside the plausible {lo:g}-{hi:g} Hz; check its unit (N*m/rad), {_hint(key)}")
    return _gyration_message(bodies, allowed)


#: A body's radius of gyration about an axis, sqrt(I/m), may be this many times larger or smaller than that of a solid
#: box of its size (the shipped bodies: 0.43-2.5); a mass or an inertia a unit off (t for kg) is 30 times off.
GYRATION_RATIO = 10.0


def _gyration_message(bodies: Mapping, allowed: Mapping[str, str]) -> str | None:
    """A mass and an inertia that cannot belong together (a 6.5 t compressor of 0.2 m, whose own frequencies stay
    plausible): the radius of gyration about an axis against that of a solid box of the body's size."""
    for name, b in bodies.items():
        if _accept(allowed, name):
            continue
        s2 = [float(x) ** 2 for x in b.size]
        inertia = b.inertia.diagonal().tolist()
        for i, axis in enumerate("xyz"):
            box = math.sqrt((sum(s2) - s2[i]) / 12.0)  # about x: sqrt((b² + c²)/12)
            r = math.sqrt(max(inertia[i], 0.0) / b.mass)
            ratio = r / box if box > 0 else math.inf
            if 1 / GYRATION_RATIO <= ratio <= GYRATION_RATIO:
                continue
            dims = " x ".join(f"{x:.3g}" for x in b.size)
            return (f"{name}.mass or {name}.inertia: about {axis} the {name} turns with a radius of gyration "
                    f"sqrt(I/m) of {r * 1e3:.3g} mm, {ratio:.3g} times that of a solid box of its size ({dims} m), "
                    f"outside the plausible {1 / GYRATION_RATIO:g}-{GYRATION_RATIO:g}; check their units ({name}.mass "
                    f"{b.mass:.4g} kg), {_hint(name)}")
    return None
