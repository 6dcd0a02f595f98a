"""What a model's connector characteristics become when it loads: each realisation's error and each static deflection.

For every frequency-dependent group (a data-sheet table, a hydromount) the time-domain realisation MuJoCo integrates
(:func:`suv_mj.dynamics.realisation.realisations`: made at the model's time step, refused in one line when it cannot
meet 2 % in |K*| and 1° in δ over the declared band) and its error; for a model with ``[static]`` loads or force
curves, the operating point (:func:`suv_mj.dynamics.operating_point.operating_point`: each mount's static
deflection, refused beyond its travel unless the file accepts it). The commands print :meth:`MountReport.table` on
stderr when the model loads and put :meth:`MountReport.to_dict` in their JSON (``"mounts"``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from ..model import Model

__all__ = ["MountReport", "mount_report"]


@dataclass(frozen=True, eq=False)
class MountReport:
    """The characterised groups of one model: ``realisations`` (group key →
    :class:`~suv_mj.dynamics.realisation.Realisation`), ``tables`` (group key → its characteristic's table name),
    ``point`` the operating point (None: no static load and no force curve)."""

    model: Model
    realisations: Mapping[str, object]
    tables: Mapping[str, str]
    point: object | None

    def to_dict(self) -> dict:
        """The ``"mounts"`` key of the commands' JSON: per group its characteristic and realisation error, and the
        static state."""
        groups = {}
        for key, table in self.tables.items():
            entry = {"characteristic": table}
            r = self.realisations.get(key)
            if r is not None:
                entry.update({"band_hz": list(r.band), "nodes_per_instance": r.branches,
                              "magnitude_error": r.magnitude_error, "loss_angle_error_deg": r.loss_angle_error,
                              "worst_frequency_hz": r.worst_frequency, "fit_seconds": r.seconds,
                              "timestep_s": r.timestep})
            groups[key] = entry
        return {"groups": groups, "static": None if self.point is None else self.point.to_dict()}

    def table(self) -> str:
        """The lines a command prints when the model loads."""
        lines = []
        names = {"dynamic_stiffness": "dynamic-stiffness table", "hydromount": "hydromount",
                 "force_curve": "force curve"}
        for key, table in self.tables.items():
            r = self.realisations.get(key)
            what = names[table]
            if r is not None:
                lines.append(f"{key}: {what} realised in MuJoCo with {r.table()}")
            else:
                lines.append(f"{key}: {what} realised in MuJoCo as deadband tendons about its operating point")
        if self.point is not None and (self.point.loaded or self.point.warnings):
            lines += self.point.table().splitlines()
        return "\n".join(lines)

    def plot(self, ax=None):
        """Each frequency-dependent group's |K*| and loss angle over its band: the characteristic beside its
        realisation (into ``ax``: the magnitudes only)."""
        from ..util.figures import subplots

        keys = list(self.realisations)
        if ax is not None:
            fig = ax.figure
        else:
            fig, grid = subplots(nrows=2, ncols=max(1, len(keys)), figsize=(4.2 * max(1, len(keys)), 5.5), layout="constrained",
                                 squeeze=False)
        for j, key in enumerate(keys):
            r = self.realisations[key]
            law = self.model.connector(key).characteristic
            f = np.geomspace(*r.band, 400)
            k_ref, k_net = law.complex_stiffness(f), r.network.complex_stiffness(f)
            top = ax if ax is not None else grid[0, j]
            top.loglog(f, np.abs(k_ref), lw=2, label="as declared")
            top.loglog(f, np.abs(k_net), "--", lw=1.2, label="MuJoCo realisation")
            top.set_title(key, fontsize=9)
            top.set_ylabel("|K*| (N/m)")
            top.legend(fontsize=7)
            if ax is None:
                grid[1, j].semilogx(f, np.degrees(np.angle(k_ref)), lw=2)
                grid[1, j].semilogx(f, np.degrees(np.angle(k_net)), "--", lw=1.2)
                grid[1, j].set_xlabel("frequency (Hz)")
                grid[1, j].set_ylabel("loss angle δ (°)")
        return fig

    def save(self, folder) -> Path:
        """Write ``mounts.json``, ``mounts.txt`` and ``mounts.png`` into ``folder``
        (:func:`suv_mj.util.results.save_result`). Returns the folder."""
        from ..util.results import save_result

        return save_result(self, folder, "mounts")


def mount_report(model: Model) -> MountReport | None:
    """The :class:`MountReport` of ``model``, or None when it declares no characteristic and no ``[static]`` loads.

    Raises
    ------
    suv_mj.model.ModelError
        A characteristic MuJoCo cannot realise within the tolerance, or a static deflection beyond a travel, in one
        line naming the key.
    """
    if not model.characterised and model.static is None:
        return None
    from ..dynamics.operating_point import operating_point
    from ..dynamics.realisation import realisations

    made = realisations(model)
    tables = {c.key: c.characteristic.table for c in model.characterised}
    return MountReport(model, made, tables, operating_point(model))
