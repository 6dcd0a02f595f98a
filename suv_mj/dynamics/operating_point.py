"""The operating point: the static equilibrium under the model's ``[static]`` loads and each connector's state there.

The loads are gravity (when declared on, g along −z on every body's mass centre) and the mean drive torque on the
drive coordinate. The declared geometry is the loaded one (the paper's convention, "linear about static
equilibrium"): the small-displacement equilibrium K q + Σ_i J_iᵀ F_i(J_i q) = W
(:func:`suv_mj.dynamics.equilibrium.preload`) on the declared geometry's Jacobians gives each connector's static
deflection x_i = J_i q and force, and the linear analyses linearise about it: a force curve's instance has the
tangent stiffness dF/dx at x_i. What carries the static load: the constant rates, a frequency-dependent group's
static stiffness (:meth:`~suv_mj.model.parts.Characteristic.static_stiffness`), a curve itself, the joint
hinges. MuJoCo then runs the dynamics about that point with gravity off, each curve realised about its operating
point, F(x_i + δ) − F(x_i): the same motion as gravity on with each tendon's free length offset by its static
deflection, without the spurious sideways stiffness a preloaded tendon across a short site spacing would add.

A static deflection beyond a curve's travel (its snubbers' gaps, or the declared ``travel``) is refused, naming
the key, or reported as a warning where the file says ``beyond_travel = "warn"``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..model import Model, ModelError
from ..model.parts import StaticLoad

__all__ = ["ConnectorState", "OperatingPoint", "describe", "operating_point", "static_load"]

#: Operating points already solved, by model digest (a command asks for its model's several times).
_CACHE: dict[str, "OperatingPoint"] = {}


@dataclass(frozen=True, eq=False)
class ConnectorState:
    """One connector group at the operating point, per instance: ``deflection`` (m, extension; compression < 0),
    ``force`` (N, tension) and ``tangent`` stiffness (N/m); ``travel`` (m) of a force curve, else None."""

    key: str
    kind: str
    deflection: np.ndarray
    force: np.ndarray
    tangent: np.ndarray
    travel: tuple[float, float] | None = None

    @property
    def beyond(self) -> np.ndarray:
        """The instances whose static deflection lies beyond the travel."""
        if self.travel is None:
            return np.zeros(0, int)
        lo, hi = self.travel
        slack = 1e-9 * max(abs(lo), abs(hi))
        return np.flatnonzero((self.deflection < lo - slack) | (self.deflection > hi + slack))

    def to_dict(self) -> dict:
        """JSON-ready: per instance, the static deflection (m), force (N) and tangent stiffness (N/m)."""
        return {"kind": self.kind, "deflection_m": self.deflection.tolist(), "force_n": self.force.tolist(),
                "tangent_stiffness_n_per_m": self.tangent.tolist(),
                "travel_m": None if self.travel is None else list(self.travel)}


@dataclass(frozen=True, eq=False)
class OperatingPoint:
    """The static equilibrium of :func:`operating_point`: ``q`` (n,) coordinates under the load relative to the
    unloaded state (m, rad), ``load`` (n,) the generalized static load (N, N·m), ``connectors`` by group key,
    ``static`` the model's ``[static]`` loads (None: none declared), ``warnings`` lines for deflections beyond a
    travel the file accepts."""

    q: np.ndarray
    load: np.ndarray
    connectors: Mapping[str, ConnectorState]
    static: StaticLoad | None
    iterations: int = 0
    warnings: tuple[str, ...] = field(default=())
    drive_unit: str = "N*m"

    @property
    def loaded(self) -> bool:
        """Whether anything loads the connectors at rest."""
        return self.static is not None and self.static.loaded

    def tangent(self, key: str) -> np.ndarray:
        """Group ``key``'s tangent stiffness per instance (N/m)."""
        return self.connectors[key].tangent

    def to_dict(self) -> dict:
        """JSON-ready: the loads and each group's state."""
        s = self.static
        return {"gravity": bool(s and s.gravity), "g_m_per_s2": s.g if s and s.gravity else 0.0,
                "mean_torque": s.mean_torque if s else 0.0,
                "connectors": {k: c.to_dict() for k, c in self.connectors.items()}, "warnings": list(self.warnings)}

    def table(self, kinds: tuple[str, ...] = ("mount",)) -> str:
        """One line per group of ``kinds`` (and every group with a force curve): its static deflection."""
        lines = [f"static equilibrium under {describe(self.static, self.drive_unit)}:"]
        for c in self.connectors.values():
            if c.kind not in kinds and c.travel is None:
                continue
            x = ", ".join(f"{1e3 * v:+.2f}" for v in c.deflection)
            travel = "" if c.travel is None else f" (travel {1e3 * c.travel[0]:g} to {1e3 * c.travel[1]:g} mm)"
            lines.append(f"  {c.key}: static deflection {x} mm{travel}")
        return "\n".join(lines + [f"  warning: {w}" for w in self.warnings])


def describe(static: StaticLoad | None, unit: str = "N*m") -> str:
    """The static loads in words: "gravity (9.81 m/s^2) and the mean drive torque 40 N*m" (``unit``: the drive's,
    N on a translation)."""
    parts = []
    if static is not None and static.gravity:
        parts.append(f"gravity ({static.g:g} m/s^2)")
    if static is not None and static.mean_torque:
        parts.append(f"the mean drive torque {static.mean_torque:g} {unit}")
    return " and ".join(parts) if parts else "no static load"


def static_load(model: Model) -> np.ndarray:
    """W (n,): the generalized static load of ``model``'s ``[static]`` (N, N·m) on its coordinates: −g Σ_b m_b J_b,z
    (the mass centres' vertical rows) and the mean drive torque on the drive coordinate."""
    from .kinematics import point_jacobian

    st = model.structure
    W = np.zeros(st.size)
    s = model.static
    if s is None:
        return W
    if s.gravity:
        for name, body in model.bodies.items():
            W -= s.g * body.mass * point_jacobian(model, name, body.com)[2]
    W[st.index(st.drive)] += s.mean_torque  # the drive acts on its coordinate's joint, as MuJoCo's motor does
    return W


def operating_point(model: Model) -> OperatingPoint:
    """The static equilibrium of ``model`` (module docstring), solved once per model (by digest).

    Raises
    ------
    ModelError
        A static deflection beyond a force curve's travel (unless the file accepts it), or loads the connectors
        cannot carry, naming the key.
    """
    hit = _CACHE.get(model.digest)
    if hit is not None:
        return hit
    from .equilibrium import preload
    from .kinematics import connector_rows

    st = model.structure
    by_instance = connector_rows(model)  # the declared geometry's lines of action
    rows = {c.key: np.array([by_instance[f"{c.key}.{i}"] for i in range(c.count)]) for c in model.connectors}
    K = np.zeros((st.size, st.size))  # what carries the static load linearly: constant rates, static rates, hinges
    curves, curve_rows = [], []
    for c in model.connectors:
        ch = c.characteristic
        if ch is not None and not ch.frequency_dependent:
            curves += [ch.law] * c.count
            curve_rows += list(rows[c.key])
            continue
        K += (c.stiffness if ch is None else ch.static_stiffness()) * rows[c.key].T @ rows[c.key]
    for j in model.joints:
        for axis, h in j.hinges.items():
            i = st.index(f"{j.child}.{axis}")
            K[i, i] += h.stiffness
    W = static_load(model)
    where = f"{model.source}: static"
    unit = "N" if model.structure.drive.rpartition(".")[2] in ("x", "y", "z") else "N*m"
    try:
        if curves:
            state = preload(K, np.array(curve_rows), curves, W)
            q, iterations = state.q, state.iterations
        else:
            q, iterations = (np.linalg.solve(K, W) if np.any(W) else np.zeros(len(W))), 0
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ModelError(f"{where}: no static equilibrium under {describe(model.static, unit)} ({exc}); a motion the load "
                         "drives may have no stiffness") from None
    states, warnings = {}, []
    for c in model.connectors:
        x = rows[c.key] @ q
        ch = c.characteristic
        if ch is not None and not ch.frequency_dependent:
            F, kt = np.asarray(ch.law.force_at(x), float), np.asarray(ch.law.tangent_stiffness(x), float)
        else:
            k = ch.static_stiffness() if ch is not None else c.stiffness
            F, kt = k * x, np.full(c.count, k)
        st = ConnectorState(c.key, c.kind, x, F, kt, None if ch is None else ch.travel)
        states[c.key] = st
        for i in st.beyond:
            lo, hi = st.travel
            line = (f"{c.key}.force_curve.travel: the static deflection of instance {i + 1} under "
                    f"{describe(model.static, unit)} is {1e3 * x[i]:+.3g} mm, beyond the travel {1e3 * lo:g} to {1e3 * hi:g} mm")
            if ch.beyond_travel == "error":
                raise ModelError(f"{model.source}: {line} (it would sit on its snubber; declare beyond_travel = "
                                 "\"warn\" to run it there)")
            warnings.append(line)
    out = OperatingPoint(q, W, states, model.static, iterations, tuple(warnings), unit)
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[model.digest] = out
    return out
