"""Each connector's deflection and force along its line of action over a run: the force–deflection loops.

From a run's joint history (qpos, and qvel or the time step to differentiate it) on the compiled model it ran on,
MuJoCo's own kinematics give, per connector instance, the extension x(t) = |b − a| − L₀ of its two end sites
(``<group>.<i>.a``, ``.b``) and the tension F(t) its tendons carry into end b: each spatial tendon that ends at
site b contributes k·(L − L_spring) + c·dL/dt (a deadband spring only beyond its two lengths), which covers a plain
connector, a realised network (its links into end b; every internal node hangs from end a) and a force curve's
deadband tendons. The static operating point (:mod:`suv_mj.dynamics.operating_point`) is added back, so that the
loop sits where the mount sits under its static load: x₀ + x(t), F₀ + F(t). What it reads is the run's compiled
model, any run's: the idle run's, a transient's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..model import Model

__all__ = ["ConnectorLoops", "connector_loops"]


@dataclass(frozen=True, eq=False)
class ConnectorLoops:
    """Per connector group (key → arrays of shape (steps, instances)): ``deflection`` (m, extension; compression
    < 0) and ``force`` (N, tension) about the static operating point, at the run's instants ``time`` (s); ``kinds``
    each group's connector kind, ``static_deflection`` and ``static_force`` its operating point per instance."""

    time: np.ndarray
    deflection: Mapping[str, np.ndarray]
    force: Mapping[str, np.ndarray]
    kinds: Mapping[str, str]
    static_deflection: Mapping[str, np.ndarray] = field(repr=False, default_factory=dict)
    static_force: Mapping[str, np.ndarray] = field(repr=False, default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready: per group and instance, the range of deflection (m) and force (N) over the run and the
        static point."""
        out = {}
        for k, x in self.deflection.items():
            F = self.force[k]
            out[k] = {"kind": self.kinds[k], "deflection_min_m": x.min(axis=0).tolist(),
                      "deflection_max_m": x.max(axis=0).tolist(), "force_min_n": F.min(axis=0).tolist(),
                      "force_max_n": F.max(axis=0).tolist(),
                      "static_deflection_m": np.asarray(self.static_deflection.get(k, np.zeros(x.shape[1]))).tolist(),
                      "static_force_n": np.asarray(self.static_force.get(k, np.zeros(x.shape[1]))).tolist()}
        return {"duration_s": float(self.time[-1] - self.time[0]) if len(self.time) else 0.0, "groups": out}

    def table(self) -> str:
        """One line per group: the deflection and force ranges over its instances."""
        lines = ["force-deflection along each line of action (static point included):"]
        for k, x in self.deflection.items():
            F = self.force[k]
            lines.append(f"  {k}: deflection {1e3 * x.min():+.3f} to {1e3 * x.max():+.3f} mm, force {F.min():+.1f} to "
                         f"{F.max():+.1f} N")
        return "\n".join(lines)

    def plot(self, ax=None, *, groups: Sequence[str] | None = None, last: float | None = None):
        """The loops, force against deflection: one panel per group (``groups``, default all), every instance; the
        last ``last`` seconds of the run only, where given (the steady state without the start)."""
        from matplotlib.ticker import MaxNLocator

        from ..util.figures import subplots

        keys = list(self.deflection) if groups is None else list(groups)
        keep = slice(None) if last is None else self.time >= self.time[-1] - last
        if ax is not None:
            fig, axes = ax.figure, [ax] * len(keys)
        else:
            cols = min(3, max(1, len(keys)))
            rows = -(-len(keys) // cols)
            fig, grid = subplots(nrows=rows, ncols=cols, figsize=(4.2 * cols, 3.4 * rows), layout="constrained", squeeze=False)
            axes = list(grid.ravel())
            for extra in axes[len(keys):]:
                extra.set_visible(False)
        for a, k in zip(axes, keys):
            x, F = self.deflection[k][keep], self.force[k][keep]
            for i in range(x.shape[1]):
                a.plot(1e3 * x[:, i], F[:, i], lw=0.9, label=f"{k}.{i}" if x.shape[1] > 1 else None)
            if k in self.static_deflection:
                a.plot(1e3 * np.asarray(self.static_deflection[k]), self.static_force[k], "k+", ms=8,
                       label="static point")
            a.set_title(k, fontsize=9)
            a.xaxis.set_major_locator(MaxNLocator(4))  # long tick labels (µm motions about a static point) apart
            a.set_xlabel("deflection (mm, extension > 0)")
            a.set_ylabel("force (N, tension > 0)")
            a.grid(True, alpha=0.3)
            a.legend(fontsize=7)
        return fig

    def save(self, folder) -> Path:
        """Write ``mount_loops.json``, ``mount_loops.txt`` and ``mount_loops.png`` into ``folder``
        (:func:`suv_mj.util.results.save_result`). Returns the folder."""
        from ..util.results import save_result

        return save_result(self, folder, "mount_loops")


def _spring(length: np.ndarray, lo: float, hi: float, k: float) -> np.ndarray:
    """A tendon spring's tension (N) at ``length``: k·(L − hi) beyond hi, k·(L − lo) below lo, 0 between."""
    return k * (np.maximum(length - hi, 0.0) + np.minimum(length - lo, 0.0))


def connector_loops(model: Model, mj_model, qpos: np.ndarray, qvel: np.ndarray | None = None, *,
                    dt: float | None = None, groups: Sequence[str] | None = None) -> ConnectorLoops:
    """Each connector instance's extension and tension over a run (module docstring).

    Parameters
    ----------
    model : Model
        The model the run is of (its connector groups and operating point).
    mj_model : mujoco.MjModel
        The compiled model that ran (:func:`suv_mj.dynamics.mjcf.compile_model`, or the context's).
    qpos : (steps, nq) array
        Its whole joint state at each instant (a realised characteristic's nodes included:
        :attr:`~suv_mj.dynamics.simulate.HarmonicRun.state_qpos` where the run has one).
    qvel : (steps, nv) array, optional
        The joint velocities at the same instants; differentiated from ``qpos`` with ``dt`` when not given.
    dt : float, optional
        The time between samples (s); default ``mj_model.opt.timestep``.
    groups : sequence of str, optional
        The connector groups to follow (default: every group).
    """
    import mujoco

    from .operating_point import operating_point

    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    dt = float(mj_model.opt.timestep if dt is None else dt)
    if qpos.shape[1] != mj_model.nq:
        raise ValueError(f"qpos: {qpos.shape[1]} columns for a compiled model of {mj_model.nq} joints")
    qvel = np.gradient(qpos, dt, axis=0) if qvel is None else np.atleast_2d(np.asarray(qvel, dtype=float))
    wanted = [c for c in model.connectors if groups is None or c.key in groups]
    names = {mj_model.site(s).name: s for s in range(mj_model.nsite)}
    # per instance: its end sites, and the spatial tendons that end at its site b
    plan = []
    for c in wanted:
        for i in range(c.count):
            name = f"{c.key}.{i}"
            a, b = names[f"{name}.a"], names[f"{name}.b"]
            tendons = [t for t in range(mj_model.ntendon) if _ends_at(mj_model, t, b)]
            plan.append((c.key, i, a, b, tendons))
    length0 = model.solver.connector_length
    steps = len(qpos)
    ext = np.empty((steps, len(plan)))
    ten_len = np.empty((steps, mj_model.ntendon))
    ten_vel = np.empty((steps, mj_model.ntendon))
    data = mujoco.MjData(mj_model)
    site_a = [p[2] for p in plan]
    site_b = [p[3] for p in plan]
    for k in range(steps):
        data.qpos[:], data.qvel[:] = qpos[k], qvel[k]
        mujoco.mj_fwdPosition(mj_model, data)
        mujoco.mj_fwdVelocity(mj_model, data)
        ten_len[k], ten_vel[k] = data.ten_length, data.ten_velocity
        ext[k] = np.linalg.norm(data.site_xpos[site_b] - data.site_xpos[site_a], axis=1) - length0
    tension = np.zeros((steps, mj_model.ntendon))
    for t in range(mj_model.ntendon):
        lo, hi = mj_model.tendon_lengthspring[t]
        tension[:, t] = _spring(ten_len[:, t], lo, hi, mj_model.tendon_stiffness[t]) + \
            mj_model.tendon_damping[t] * ten_vel[:, t]
    point = operating_point(model)
    deflection, force, static_x, static_f = {}, {}, {}, {}
    for c in wanted:
        rows = [j for j, p in enumerate(plan) if p[0] == c.key]
        st = point.connectors[c.key]
        static_x[c.key], static_f[c.key] = st.deflection, st.force
        F = np.column_stack([tension[:, plan[j][4]].sum(axis=1) for j in rows])
        deflection[c.key] = st.deflection[None, :] + ext[:, rows]
        # a force curve is realised about its operating point (its tendons carry F(x₀ + δ) − F(x₀)); a linear
        # tendon's free length is the declared spacing: it carries k·δ, the static force k·x₀ added back
        force[c.key] = st.force[None, :] + F
    time = np.arange(steps) * dt
    return ConnectorLoops(time, deflection, force, {c.key: c.kind for c in wanted}, static_x, static_f)


def _ends_at(mj_model, tendon: int, site: int) -> bool:
    """Whether spatial tendon ``tendon`` has ``site`` as one of its two ends."""
    import mujoco

    adr, num = mj_model.tendon_adr[tendon], mj_model.tendon_num[tendon]
    kinds = mj_model.wrap_type[adr:adr + num]
    if not np.all(kinds == mujoco.mjtWrap.mjWRAP_SITE):
        return False
    ends = mj_model.wrap_objid[adr:adr + num][[0, -1]]
    return site in ends
