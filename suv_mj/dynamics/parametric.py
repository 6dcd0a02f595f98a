"""The fast what-if path: M, K, C as sums of per-part matrices, built once from MuJoCo's Jacobians.

With the geometry fixed, the linear model is affine in every mass, stiffness and damping:
M = Σ_b s_b M_b (a body's mass and inertia scale together), K = Σ_g k_g G_g + Σ_h k_h e_h e_hᵀ and
C likewise, where G_g = Σ_i r_iᵀ r_i sums the elongation rows of a connector group's instances and e_h picks
a joint hinge. So a variant costs a few n×n sums and one complex solve at the idle frequency — no MJCF, no
compile, no finite differences — and thousands of variants are one batched ``numpy.linalg.solve`` of the dynamic
stiffness :func:`suv_mj.dynamics.linear.dynamic_stiffness` (:meth:`ParametricSystem.responses`).
A change of geometry (a point, a direction, a mass centre) changes the Jacobians: build a new system.

With connector characteristics (issue 35) the base system's frequency-dependent groups stay in every variant's
system and response (their K*(ω) at each frequency); the parameters of a characterised group, and where a force
curve carries a static load every mass and stiffness (they move its operating point), are not affine: the fast path
refuses them (:meth:`ParametricSystem.refused`), and a variant of them is built afresh.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from . import linear
from .orders import main_force
from ..model import Model, ModelError
from ..model.parts import KeyMapping
from ..model.schema1 import canonical_key

__all__ = ["ParametricSystem"]


@dataclass(frozen=True, eq=False)
class ParametricSystem:
    """Per-part matrices of ``model`` and the present value of each parameter they scale.

    Build with :meth:`build`. Parameters are model keys: ``<body>.mass``, ``<group>.stiffness``,
    ``<group>.damping``, ``joints.<j>.<axis>.<stiffness|damping>``; the four mappings also accept schema 1's
    spelling of the joint keys (``floor_joints.<c>.<bending|torsion>_<stiffness|damping>``). ``refused``: the
    parameters this path cannot vary on this model, each with the reason (module docstring); :meth:`check` refuses
    them in one line.
    """

    model: Model
    base: linear.LinearSystem
    mass_parts: Mapping[str, np.ndarray]
    stiffness_parts: Mapping[str, np.ndarray]
    damping_parts: Mapping[str, np.ndarray]
    present: Mapping[str, float]
    refused: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def build(cls, model: Model, sys: linear.LinearSystem | None = None, *,
              keys: Sequence[str] | None = None) -> "ParametricSystem":
        """The per-part matrices of every parameter, or with ``keys`` of those only (a fit of a few variables on a
        large model: every key keeps its present value, the batch methods add the chosen parts' changes to the
        system's own M, K, C, and :meth:`matrices` takes only ``keys``)."""
        sys = linear.linearize(model) if sys is None else sys
        want = None if keys is None else {canonical_key(k) for k in keys}
        mass, stiff, damp, present = {}, {}, {}, {}
        for name, body in model.bodies.items():
            present[f"{name}.mass"] = body.mass
            if want is None or f"{name}.mass" in want:
                jp, jr = sys.body_jacobians[name]
                mass[f"{name}.mass"] = body.mass * jp.T @ jp + jr.T @ body.inertia @ jr
        point = None
        for c in model.connectors:
            present[f"{c.key}.stiffness"], present[f"{c.key}.damping"] = c.stiffness, c.damping
            if want is not None and not {f"{c.key}.stiffness", f"{c.key}.damping"} & want:
                continue
            rows = np.array([sys.connector_rows[f"{c.key}.{i}"] for i in range(c.count)])
            G = rows.T @ rows
            stiff[f"{c.key}.stiffness"], damp[f"{c.key}.damping"] = G, G
            if c.characteristic is not None and not c.characteristic.frequency_dependent:
                from .operating_point import operating_point  # a curve's tangents at its operating point, as sys has

                point = operating_point(model) if point is None else point
                stiff[f"{c.key}.stiffness"] = rows.T @ (point.tangent(c.key)[:, None] / c.stiffness * rows)
        for j in model.joints:
            for axis, h in j.hinges.items():
                p = f"joints.{j.key}.{axis}"
                present[f"{p}.stiffness"], present[f"{p}.damping"] = h.stiffness, h.damping
                if want is None or {f"{p}.stiffness", f"{p}.damping"} & want:
                    e = np.zeros(len(sys.M))
                    e[sys.dof_names.index(f"{j.child}.{axis}")] = 1.0
                    stiff[f"{p}.stiffness"], damp[f"{p}.damping"] = np.outer(e, e), np.outer(e, e)
        out = cls(model, sys, KeyMapping(mass), KeyMapping(stiff), KeyMapping(damp), KeyMapping(present),
                  KeyMapping(_refused(model, present)))  # picklable: a study ships it to its workers
        if want is not None:  # the parts left out are in the system's own matrices: start every batch from them
            object.__setattr__(out, "present_matrices", (sys.M, sys.K, sys.C))
            object.__setattr__(out, "_partial", True)
        return out

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(self.present)

    def check(self, keys: Sequence[str]) -> None:
        """Refuse (:class:`~suv_mj.model.ModelError`, one line) a key that is not a parameter of this path or that it
        cannot vary on this model (:attr:`refused`)."""
        self._check(keys)

    def _check(self, keys: Sequence[str]) -> None:
        for k in keys:
            if k not in self.present:
                raise ModelError(f"{k}: not a mass, stiffness or damping of this model (the fast path varies only those)")
            if canonical_key(k) in self.refused:
                raise ModelError(f"{k}: {self.refused[canonical_key(k)]}")

    def matrices(self, values: Mapping[str, float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M, K, C (n×n, SI) with ``values`` (SI, by key) replacing the present ones."""
        values = {canonical_key(k): v for k, v in (values or {}).items()}
        self._check(list(values))
        if getattr(self, "_partial", False):  # built for a few keys: the system's matrices plus their changes
            keys = list(values)
            M, K, C = self.stacked(keys, np.array([[values[k] for k in keys]])) if keys else self.present_matrices
            return (M[0], K[0], C[0]) if keys else tuple(A.copy() for A in self.present_matrices)
        v = {**self.present, **values}
        M = sum(v[k] / self.present[k] * P for k, P in self.mass_parts.items())
        K = sum(v[k] * P for k, P in self.stiffness_parts.items())
        C = sum(v[k] * P for k, P in self.damping_parts.items())
        return M, K, C

    @functools.cached_property
    def present_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M, K, C (n×n, SI) of the present design, summed once (every batch starts from them)."""
        matrices = self.matrices()
        for A in matrices:  # shared by every batch: never written into
            A.setflags(write=False)
        return matrices

    def system(self, values: Mapping[str, float] | None = None) -> linear.LinearSystem:
        """A :class:`~suv_mj.dynamics.linear.LinearSystem` of the variant, for modes, FRFs and energy tables."""
        M, K, C = self.matrices(values)
        return self.base.with_matrices(M, K, C)

    def stacked(self, keys: Sequence[str], values: np.ndarray,
                mass_delta: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M, K, C of a batch of b designs, each (b, n, n) SI (n coordinates): the present matrices plus each part times its change.

        Parameters
        ----------
        keys : sequence of str
            The p parameters that vary.
        values : (b, p) array
            SI values, one design per row; parameters not in ``keys`` stay at present.
        mass_delta : (b, n, n) array, optional
            Added to each design's M: an inertia that no longer scales with its mass (Jωᵀ ΔI Jω).
        """
        keys = [canonical_key(k) for k in keys]
        self._check(keys)
        X = np.atleast_2d(np.asarray(values, dtype=float))
        if X.shape[1] != len(keys):
            raise ValueError(f"values has {X.shape[1]} columns for {len(keys)} keys")
        M0, K0, C0 = self.present_matrices
        shape = (len(X), *M0.shape)
        M, K, C = (np.broadcast_to(A, shape).copy() for A in (M0, K0, C0))
        for j, k in enumerate(keys):
            delta = X[:, j] - self.present[k]
            if k in self.mass_parts:  # a mass and its inertia scale together: the part is per unit of ratio
                M += (delta / self.present[k])[:, None, None] * self.mass_parts[k]
            elif k in self.stiffness_parts:
                K += delta[:, None, None] * self.stiffness_parts[k]
            else:
                C += delta[:, None, None] * self.damping_parts[k]
        if mass_delta is not None:
            M += mass_delta
        return M, K, C

    def responses(self, keys: Sequence[str], values: np.ndarray, frequency_hz: float | None = None,
                  mass_delta: np.ndarray | None = None) -> np.ndarray:
        """Complex coordinate amplitudes q̂ (b, n) (m, rad) under the gas torque for a batch of designs.

        One batched solve of Z(ω) q̂ = Q with Q the main order's drive (:func:`suv_mj.dynamics.orders.main_force`:
        B·M_t for the paper's drive) and Z from :func:`suv_mj.dynamics.linear.dynamic_stiffness`
        (``frequency_hz`` default: the idle frequency); ``keys``, ``values`` and ``mass_delta`` as :meth:`stacked`.
        """
        f = self.model.excitation.frequency if frequency_hz is None else frequency_hz
        Z = self.base.with_matrices(*self.stacked(keys, values, mass_delta)).dynamic_stiffness_at(f)
        rhs = np.broadcast_to(main_force(self.model, self.base, rpm=None if frequency_hz is None else
                                         60.0 * f / self.model.excitation.order), Z.shape[:2])
        return np.linalg.solve(Z, rhs[..., None])[..., 0]

    def stacked_system(self, keys: Sequence[str], values: np.ndarray,
                       mass_delta: np.ndarray | None = None) -> linear.LinearSystem:
        """The batch of designs of :meth:`stacked` as one stacked :class:`~suv_mj.dynamics.linear.LinearSystem`
        (it evaluates all of them at once: :meth:`~suv_mj.dynamics.linear.LinearSystem.frf`,
        :func:`~suv_mj.dynamics.linear.seat_level`)."""
        return self.base.with_matrices(*self.stacked(keys, values, mass_delta))

    def seat_amplitudes(self, keys: Sequence[str], values: np.ndarray) -> np.ndarray:
        """Complex seat acceleration amplitudes (m/s²) at the idle frequency for a batch of designs
        (:func:`~suv_mj.dynamics.linear.seat_level` of :meth:`stacked_system`)."""
        return linear.seat_level(self.model, self.stacked_system(keys, values))[1]

    def seat_levels(self, keys: Sequence[str], values: np.ndarray) -> np.ndarray:
        """Seat levels (dB re the model's reference) at the idle frequency for a batch of designs
        (:func:`~suv_mj.dynamics.linear.seat_level` of :meth:`stacked_system`)."""
        return linear.seat_level(self.model, self.stacked_system(keys, values))[0]

    def seat_level(self, values: Mapping[str, float] | None = None) -> float:
        """Seat level (dB) of one design given as ``{key: SI value}``."""
        return float(linear.seat_level(self.model, self.system(values))[0])

    def ratios_to_values(self, ratios: Mapping[str, float]) -> dict[str, float]:
        """``{key: ratio to present}`` → ``{key: SI value}``."""
        self._check(list(ratios))
        return {k: r * self.present[k] for k, r in ratios.items()}



def _refused(model: Model, present: Mapping[str, float]) -> dict[str, str]:
    """The parameters the fast path cannot vary on ``model`` (module docstring), each with the reason."""
    out = {}
    for c in model.characterised:
        for q in ("stiffness", "damping"):
            out[f"{c.key}.{q}"] = (f"the group has a characteristic ({c.key}.{c.characteristic.table}) that follows "
                                   "it; the fast path varies constant rates only")
    static = model.static
    if static is not None and static.loaded and any(not c.characteristic.frequency_dependent
                                                    for c in model.characterised):
        for k in present:
            if k.endswith((".mass", ".stiffness")) and k not in out:
                out[k] = ("a force curve carries the static load: this value moves its operating point and its "
                          "tangent stiffness; vary it with whatif (each case built afresh)")
    return out
