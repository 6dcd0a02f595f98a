"""Mode shapes outside the viewer: CSV of each coordinate and measurement point, the AutoMAC, a figure per mode.

``suv-mj modes --out DIR`` writes

- ``shapes.csv``: one row per mode (id, frequency, damping ratio) and a column per MuJoCo coordinate
  (m or rad per unit modal coordinate; the shapes are mass-normalised, φᵀMφ = 1, in kg^-1/2 units);
- ``points.csv``: one row per mode and measurement point: the point at rest and its displacement (x, y, z),
  u = J_p φ, with the point Jacobian of :func:`suv_mj.dynamics.kinematics.point_jacobian`;
- ``mac.csv`` / ``mac.txt``: the AutoMAC of the shapes seen at the measurement points,
  MAC_ij = |u_iᵀ u_j|² / (u_iᵀ u_i · u_jᵀ u_j) (:func:`suv_mj.util.mac.mac`), as a modal test with accelerometers
  there would compute it: off-diagonal terms near 1 mean those points cannot tell the two modes apart;
- ``mode_<id>.png``: the shape on the vehicle outline in side, top, front and isometric views, rest in grey
  (:mod:`suv_mj.analyses.shape_views`: roll and torsion show in the front and isometric views).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import ods
from .context import AnalysisContext, context_of
from .shape_views import ShapeGeometry, shape_figure, shape_geometry
from ..dynamics.kinematics import point_jacobian
from ..model import Model
from ..util.mac import mac
from ..util.numbers import fixed, significant
from ..util.results import Output

__all__ = ["INLINE_SHAPE_NUMBERS", "ModeShapes", "mode_shapes"]

#: ``modes --json`` carries the shapes at the measurement points inline up to this many numbers (points × 3 ×
#: modes); beyond, it names the file ``--shapes FILE`` would write them to instead.
INLINE_SHAPE_NUMBERS = 20000



@dataclass(frozen=True, eq=False)
class ModeShapes:
    """The modes of a model at its coordinates and measurement points.

    ``ids`` (m,) mode ids by ascending frequency; ``frequency_hz``, ``damping_ratio`` (m,); ``coordinates``
    the MuJoCo joint names; ``shapes`` (n, m) mass-normalised; ``points`` list of (body, index, name,
    rest position (3,) m); ``displacements`` (m, n_points, 3) of each point per unit modal coordinate;
    ``mac`` (m, m) AutoMAC at the measurement points; ``geometry`` what the figures draw.
    """

    model: Model
    ids: tuple[str, ...]
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    coordinates: tuple[str, ...]
    shapes: np.ndarray
    points: tuple
    displacements: np.ndarray
    mac: np.ndarray
    geometry: ShapeGeometry

    def mac_table(self) -> str:
        """The AutoMAC as a text table (percent)."""
        w = max(len(i) for i in self.ids)
        head = " " * (w + 1) + " ".join(f"{k:>4d}" for k in range(len(self.ids)))
        rows = [f"{i:{w}s} " + " ".join(f"{fixed(100 * x, 0):>4s}" for x in row) + f"   {k} = {i}"
                for k, (i, row) in enumerate(zip(self.ids, self.mac))]
        return "\n".join(["AutoMAC (%) of the mode shapes at the measurement points", head, *rows])

    def table(self) -> str:
        """Each mode's frequency (Hz) and damping ratio, then the AutoMAC (:meth:`mac_table`)."""
        w = max(len(i) for i in self.ids)
        lines = [f"{'mode':{w}s} {'Hz':>8s} {'zeta':>6s}"]
        lines += [f"{i:{w}s} {fixed(f, 3):>8s} {fixed(z, 3):>6s}"
                  for i, f, z in zip(self.ids, self.frequency_hz, self.damping_ratio)]
        return "\n".join(lines + ["", self.mac_table()])

    def to_dict(self) -> dict:
        """Ids, frequencies (Hz), damping ratios, the coordinates, the shapes (one list per mode, over
        ``coordinates``) and the AutoMAC (rows by mode), as JSON-ready lists."""
        return {"modes": [{"id": i, "frequency_hz": float(f), "damping_ratio": float(z),
                           "shape": self.shapes[:, k].tolist()}
                          for k, (i, f, z) in enumerate(zip(self.ids, self.frequency_hz, self.damping_ratio))],
                "coordinates": list(self.coordinates), "mac": self.mac.tolist()}

    def point_shapes(self) -> dict:
        """The shapes at the measurement points, JSON-ready, for correlating outside the tool: ``points`` (body,
        index, name, rest position in m) and per mode id its ``frequency_hz`` (undamped, eq. 26), ``damping_ratio``
        and ``shape`` ([ux, uy, uz] per point, m per unit modal coordinate, mass-normalised)."""
        return {"units": "m per unit modal coordinate (mass-normalised, φᵀMφ = 1); frequency_hz undamped (eq. 26)",
                "points": [{"body": b, "index": n, "name": name, "position_m": [float(x) for x in p]}
                           for b, n, name, p in self.points],
                "modes": [{"id": i, "frequency_hz": float(f), "damping_ratio": float(z),
                           "shape": [[float(x) for x in u] for u in self.displacements[k]]}
                          for k, (i, f, z) in enumerate(zip(self.ids, self.frequency_hz, self.damping_ratio))]}

    def plot(self, ax=None):
        """The AutoMAC at the measurement points as an image (%), modes by frequency."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(7, 6), layout="constrained")
        img = ax.imshow(100 * self.mac, vmin=0, vmax=100, cmap="Greys")
        fig.colorbar(img, ax=ax, label="MAC (%)")
        ticks = range(len(self.ids))
        ax.set_xticks(ticks, self.ids, rotation=90, fontsize=7)
        ax.set_yticks(ticks, self.ids, fontsize=7)
        ax.set_title("AutoMAC of the mode shapes at the measurement points", fontsize=10)
        return fig

    def figure(self, k: int):
        """Mode ``k`` (by frequency) on the vehicle outline: side, top, front and isometric views."""
        return shape_figure(self.geometry, self.shapes[:, k],
                            f"Mode {self.ids[k]}: {fixed(self.frequency_hz[k])} Hz, damping ratio "
                            f"{fixed(self.damping_ratio[k], 3)}",
                            f"grey: rest; largest point motion drawn {fixed(self.geometry.amplitude * 1e3, 0)} mm; "
                            "dots: measurement points; crosses: joints")

    def save(self, folder) -> Path:
        """Write shapes.csv, points.csv, mac.csv, mac.txt and one mode_<id>.png per mode into ``folder`` (a path or
        a run folder, :class:`suv_mj.util.results.Output`). Returns the folder."""
        from ..util.figures import save_figure
        from ..util.io import atomic_write_text

        out = Output(folder)
        with out as path:
            head = "mode,frequency_hz,damping_ratio," + ",".join(self.coordinates)
            atomic_write_text(path / "shapes.csv", head + "\n" + "".join(
                f"{i},{significant(f, 9)},{significant(z, 9)}," + ",".join(significant(x, 9) for x in self.shapes[:, k])
                + "\n" for k, (i, f, z) in enumerate(zip(self.ids, self.frequency_hz, self.damping_ratio))))
            rows = ["mode,body,point,point_name,x_m,y_m,z_m,ux,uy,uz"]
            for k, i in enumerate(self.ids):
                for (body, n, name, p), u in zip(self.points, self.displacements[k]):
                    rows.append(f"{i},{body},{n},{name}," + ",".join(significant(x, 6) for x in p) + ","
                                + ",".join(significant(x, 9) for x in u))
            atomic_write_text(path / "points.csv", "\n".join(rows) + "\n")
            atomic_write_text(path / "mac.csv", "mode," + ",".join(self.ids) + "\n" + "".join(
                f"{i}," + ",".join(f"{fixed(x, 6)}" for x in row) + "\n" for i, row in zip(self.ids, self.mac)))
            atomic_write_text(path / "mac.txt", self.mac_table() + "\n")
            for k, i in enumerate(self.ids):
                save_figure(self.figure(k), path / f"mode_{i}.png", dpi=100)
        return out.target


def mode_shapes(model: Model, *, context: AnalysisContext | None = None) -> ModeShapes:
    """The mode shapes of ``model`` at its coordinates and measurement points, with their AutoMAC.

    ``context``: ``model``'s analyses (linear system, modes and their ids), if already built.
    """
    ctx = context_of(model, context)
    sys, md, ids = ctx.system, ctx.modes, ctx.mode_ids
    order = np.argsort(md.frequency_hz)
    points, jac = [], []
    for body in model.bodies:
        pts = model.bodies[body].measurement_points
        for n, p in enumerate(pts):
            points.append((body, n, ods.point_name(pts, n), np.asarray(p, float)))
            jac.append(point_jacobian(model, body, p))
    jac = np.array(jac)  # (points, 3, coordinates)
    shapes = md.shapes[:, order]
    u = np.einsum("pcq,qm->mpc", jac, shapes)  # (modes, points, 3)
    auto_mac = mac(u.reshape(len(order), -1).T, u.reshape(len(order), -1).T)
    return ModeShapes(model, tuple(ids[k] for k in order), md.frequency_hz[order], md.damping_ratio[order],
                      tuple(sys.dof_names), shapes, tuple(points), u, auto_mac,
                      shape_geometry(model))
