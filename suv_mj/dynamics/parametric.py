"""The fast what-if path: M, K, C as sums of per-part matrices, built once from MuJoCo's Jacobians.

With the geometry fixed, the linear model is affine in every mass, stiffness and damping:
M = Σ_b s_b M_b (a body's mass and inertia scale together), K = Σ_g k_g G_g + Σ_h k_h e_h e_hᵀ and
C likewise, where G_g = Σ_i r_iᵀ r_i sums the elongation rows of a connector group's instances and e_h picks
a joint hinge. So a variant costs a few n×n sums and one complex solve at the idle frequency — no MJCF, no
compile, no finite differences — and thousands of variants are one batched ``numpy.linalg.solve`` of the dynamic
stiffness :func:`suv_mj.dynamics.linear.dynamic_stiffness` (:meth:`ParametricSystem.responses`).
A change of geometry (a point, a direction, a mass centre) changes the Jacobians: build a new system.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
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
    spelling of the joint keys (``floor_joints.<c>.<bending|torsion>_<stiffness|damping>``).
    """

    model: Model
    base: linear.LinearSystem
    mass_parts: Mapping[str, np.ndarray]
    stiffness_parts: Mapping[str, np.ndarray]
    damping_parts: Mapping[str, np.ndarray]
    present: Mapping[str, float]

    @classmethod
    def build(cls, model: Model, sys: linear.LinearSystem | None = None) -> "ParametricSystem":
        sys = linear.linearize(model) if sys is None else sys
        mass, stiff, damp, present = {}, {}, {}, {}
        for name, body in model.bodies.items():
            jp, jr = sys.body_jacobians[name]
            mass[f"{name}.mass"] = body.mass * jp.T @ jp + jr.T @ body.inertia @ jr
            present[f"{name}.mass"] = body.mass
        for c in model.connectors:
            rows = np.array([sys.connector_rows[f"{c.key}.{i}"] for i in range(c.count)])
            G = rows.T @ rows
            stiff[f"{c.key}.stiffness"], damp[f"{c.key}.damping"] = G, G
            present[f"{c.key}.stiffness"], present[f"{c.key}.damping"] = c.stiffness, c.damping
        for j in model.joints:
            for axis, h in j.hinges.items():
                e = np.zeros(len(sys.M))
                e[sys.dof_names.index(f"{j.child}.{axis}")] = 1.0
                p = f"joints.{j.key}.{axis}"
                stiff[f"{p}.stiffness"], damp[f"{p}.damping"] = np.outer(e, e), np.outer(e, e)
                present[f"{p}.stiffness"], present[f"{p}.damping"] = h.stiffness, h.damping
        return cls(model, sys, KeyMapping(mass), KeyMapping(stiff), KeyMapping(damp), KeyMapping(present))

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(self.present)

    def _check(self, keys: Sequence[str]) -> None:
        for k in keys:
            if k not in self.present:
                raise ModelError(f"{k}: not a mass, stiffness or damping of this model (the fast path varies only those)")

    def matrices(self, values: Mapping[str, float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M, K, C (n×n, SI) with ``values`` (SI, by key) replacing the present ones."""
        values = {canonical_key(k): v for k, v in (values or {}).items()}
        self._check(list(values))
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
        Z = linear.dynamic_stiffness(*self.stacked(keys, values, mass_delta), f)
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

