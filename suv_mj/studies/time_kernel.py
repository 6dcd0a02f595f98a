"""Designs evaluated in MuJoCo's time domain in batches (issue 34): a chunk of designs is a stack of patched copies of
the compiled model, run in one ``mujoco.rollout`` call on several threads, each design from its own
frequency-domain steady state; the kernel is picklable, so that the studies' evaluator ships it to local worker
processes and to a Dask cluster (``--workers``, ``--scheduler``) as it ships the fast path.

A design's value per key is patched in directly (a body's mass and, by the same factor, its principal inertias;
each connector instance's tendon stiffness or damping; a joint hinge's), as
:func:`suv_mj.dynamics.mjcf.patch_model` patches a variant model, without building one. An engine model's designs
run every order (:func:`suv_mj.dynamics.order_run.batch_orders`); a model with the paper's single drive runs it
through its motor (:func:`suv_mj.dynamics.simulate.batch_levels`).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

__all__ = ["BATCH", "TimeKernel", "time_kernel"]

#: Designs per rollout call of a time-domain batch.
BATCH = 32


@dataclass(frozen=True)
class _TimePhysics:
    """What a time-domain batch reads of a model (a Model itself does not pickle)."""

    excitation: object
    seat: object
    solver: object
    source: str


@dataclass(frozen=True, eq=False)
class TimeKernel:
    """The picklable time-domain evaluation of designs: ``ps`` (the fast path, for each design's steady start),
    ``keys``, the compiled ``mj_model`` (at the time step of the orders), each key's ``patches`` (what it sets in
    the compiled model), the objective (``quantity``; None: the seat level) and the rollout's ``threads``."""

    ps: object
    keys: tuple[str, ...]
    mj_model: object
    patches: dict
    physics: _TimePhysics
    quantity: object = None
    seat_rows: np.ndarray | None = None
    threads: int = 2
    window_cycles: int = 2

    def _patched(self, x: np.ndarray):
        m = copy.copy(self.mj_model)
        for key, value in zip(self.keys, x):
            kind, targets, present = self.patches[key]
            ratio = float(value) / present
            for t in targets:
                if kind == "mass":
                    b = m.body(t)
                    b.mass[0] *= ratio
                    b.inertia[:] = b.inertia * ratio
                elif kind == "tendon_stiffness":
                    m.tendon_stiffness[m.tendon(t).id] = float(value)
                elif kind == "tendon_damping":
                    m.tendon_damping[m.tendon(t).id] = float(value)
                elif kind == "joint_stiffness":
                    m.jnt_stiffness[m.joint(t).id] = float(value)
                else:
                    m.dof_damping[m.joint(t).dofadr[0]] = float(value)
        import mujoco

        mujoco.mj_setConst(m, mujoco.MjData(m))
        return m

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(levels dB, complex amplitudes) of the designs ``X`` (n×p SI) in the time domain, :data:`BATCH` designs a
        rollout (a rollout keeps every state of every step: 32 designs × 3 s are some 60 MB)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        parts = [self._batch(X[i:i + BATCH]) for i in range(0, len(X), BATCH)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def _batch(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from ..dynamics import simulate
        from ..dynamics.spectrum import level_db

        models = [self._patched(x) for x in X]
        systems = [self.ps.system(dict(zip(self.keys, x))) for x in X]
        ph = self.physics
        ref = ph.seat.level_reference
        ex = ph.excitation
        if not ex.has_orders:
            from ..model.excitation import gas_torque_amplitude

            out = simulate.batch_levels(ph, models, systems, gas_torque_amplitude(ex))
            amp = np.array([b.amplitude for b in out])
            return np.array([b.level_db for b in out]), amp
        from ..dynamics.order_run import batch_orders
        from ..dynamics.orders import order_drive

        td = batch_orders(ph, models, systems, window_cycles=self.window_cycles, threads=self.threads)
        d = order_drive(ph, systems[0])
        if self.quantity is None or self.quantity.kind == "order":  # the seat's vertical accelerometer
            amp = td[:, d.at(ex.order if self.quantity is None else self.quantity.order), 2]
            return level_db(amp, ref), amp
        from ..analyses.idle_axes import weighted_rms_estimate

        aw = np.stack([weighted_rms_estimate(d.frequency_hz, t) for t in td])
        av = np.sqrt(np.sum((np.asarray(self.quantity.factors) * aw) ** 2, axis=1))
        return 20 * np.log10(av / ref), (av * math.sqrt(2)).astype(complex)


def time_kernel(model, ps, keys: Sequence[str], *, quantity=None, threads: int = 2, context=None) -> TimeKernel:
    """The :class:`TimeKernel` of ``model`` (compiled once, at the orders' time step for an engine model) over
    ``keys`` (masses, stiffnesses and dampings)."""
    from ..analyses.context import context_of
    from ..dynamics import order_run

    ctx = context_of(model, context)
    mjm = copy.copy(ctx.mj_model)
    if model.excitation.has_orders:
        mjm = order_run.order_model(mjm, order_run.order_timestep(model)[0])
    patches = {}
    for key in keys:
        present = float(ps.present[key])
        if key.endswith(".mass"):
            patches[key] = ("mass", (key[: -len(".mass")],), present)
        elif key.startswith("joints."):
            _, j, axis, leaf = key.split(".")
            child = model.joint(j).child
            patches[key] = (f"joint_{leaf}", (f"{child}.{axis}",), present)
        else:
            group, _, leaf = key.rpartition(".")
            n = model.connector(group).count
            patches[key] = (f"tendon_{leaf}", tuple(f"{group}.{i}" for i in range(n)), present)
    rows = model.structure.point_jacobian(model.seat.body, model.seat.point)
    physics = _TimePhysics(model.excitation, model.seat, model.solver, model.source)
    from .runner import Kernel

    fast = Kernel.from_system(ps, keys).ps  # the fast path without the Model (it does not pickle)
    return TimeKernel(replace(fast), tuple(keys), mjm, patches, physics, quantity, rows, int(threads))
