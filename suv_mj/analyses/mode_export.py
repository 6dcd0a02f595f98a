"""Mode shapes outside the viewer: CSV of each coordinate and measurement point, the AutoMAC, a figure per mode.

``suv-mj modes --out DIR`` writes

- ``shapes.csv``: one row per mode (id, frequency, damping ratio) and a column per MuJoCo coordinate
  (m or rad per unit modal coordinate; the shapes are mass-normalised, φᵀMφ = 1, in kg^-1/2 units);
- ``points.csv``: one row per mode and measurement point: the point at rest and its displacement (x, y, z),
  u = J_p φ, with the point Jacobian of :func:`suv_mj.analyses.ods.point_jacobian`;
- ``mac.csv`` / ``mac.txt``: the AutoMAC of the shapes seen at the measurement points,
  MAC_ij = |u_iᵀ u_j|² / (u_iᵀ u_i · u_jᵀ u_j), as a modal test with accelerometers there would compute it:
  off-diagonal terms near 1 mean those points cannot tell the two modes apart;
- ``mode_<id>.png``: the shape on the vehicle outline, side view (x–z) and top view (x–y), rest in grey.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..dynamics import linear
from . import modeid, ods
from ..model import BODY_NAMES, Model
from ..util.numbers import fixed

__all__ = ["DISPLAY_AMPLITUDE", "ModeShapes", "mode_shapes"]

#: Peak displacement (m) drawn for the most-moving measurement point in each figure.
DISPLAY_AMPLITUDE = 0.15
_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]  # the 12 box edges


def _corners(com: np.ndarray, size: np.ndarray) -> np.ndarray:
    signs = np.array([[(i >> 0) & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)]) * 2.0 - 1.0
    return com + signs * size / 2


@dataclass(frozen=True, eq=False)
class ModeShapes:
    """The modes of a model at its coordinates and measurement points.

    ``ids`` (m,) mode ids by ascending frequency; ``frequency_hz``, ``damping_ratio`` (m,); ``coordinates``
    the 13 MuJoCo joint names; ``shapes`` (13, m) mass-normalised; ``points`` list of (body, index, name,
    rest position (3,) m); ``displacements`` (m, n_points, 3) of each point per unit modal coordinate;
    ``mac`` (m, m) AutoMAC at the measurement points.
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
    jacobians: dict

    def mac_table(self) -> str:
        """The AutoMAC as a text table (percent)."""
        w = max(len(i) for i in self.ids)
        head = " " * (w + 1) + " ".join(f"{k:>4d}" for k in range(len(self.ids)))
        rows = [f"{i:{w}s} " + " ".join(f"{100 * x:4.0f}" for x in row) + f"   {k} = {i}"
                for k, (i, row) in enumerate(zip(self.ids, self.mac))]
        return "\n".join(["AutoMAC (%) of the mode shapes at the measurement points", head, *rows])

    def figure(self, k: int):
        """Mode ``k`` (by frequency) on the vehicle outline: side view (x–z) and top view (x–y)."""
        from .plots import _pyplot

        plt = _pyplot()
        phi = self.shapes[:, k]
        peak = float(np.max(np.linalg.norm(self.displacements[k], axis=1)))
        scale = DISPLAY_AMPLITUDE / peak
        fig, axes = plt.subplots(2, 1, figsize=(9, 6.4), layout="constrained")
        for ax, (i, j, label) in zip(axes, ((0, 2, "z (m)"), (0, 1, "y (m), left +"))):
            for n, name in enumerate(BODY_NAMES):
                body = self.model.bodies[name]
                rest = _corners(body.com, body.size)
                moved = rest + scale * (self.jacobians[name] @ phi)
                colour = f"C{n}"
                for a, b in _EDGES:
                    ax.plot(rest[[a, b], i], rest[[a, b], j], color="0.75", lw=0.8)
                    ax.plot(moved[[a, b], i], moved[[a, b], j], color=colour, lw=1.4,
                            label=name if (a, b) == _EDGES[0] else None)
            pts = np.array([p[3] for p in self.points])
            u = self.displacements[k] * scale
            ax.plot(pts[:, i] + u[:, i], pts[:, j] + u[:, j], "k.", ms=4)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x (m), forward +")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"Mode {self.ids[k]}: {fixed(self.frequency_hz[k])} Hz, damping ratio "
                     f"{fixed(self.damping_ratio[k], 3)} (grey: rest; largest point motion drawn "
                     f"{DISPLAY_AMPLITUDE * 1e3:g} mm; dots: measurement points)", fontsize=10)
        axes[0].set_title("side view", fontsize=9)
        axes[1].set_title("top view", fontsize=9)
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside right center", fontsize=8)
        return fig

    def save(self, folder: str | Path) -> list[Path]:
        """Write shapes.csv, points.csv, mac.csv, mac.txt and one mode_<id>.png per mode into ``folder``."""
        from ..util.io import atomic_write_text
        from .plots import save_figure

        folder = Path(folder)
        written = []

        def text(name, body):
            atomic_write_text(folder / name, body)
            written.append(folder / name)

        head = "mode,frequency_hz,damping_ratio," + ",".join(self.coordinates)
        text("shapes.csv", head + "\n" + "".join(
            f"{i},{f:.9g},{z:.9g}," + ",".join(f"{x:.9g}" for x in self.shapes[:, k]) + "\n"
            for k, (i, f, z) in enumerate(zip(self.ids, self.frequency_hz, self.damping_ratio))))
        rows = ["mode,body,point,point_name,x_m,y_m,z_m,ux,uy,uz"]
        for k, i in enumerate(self.ids):
            for (body, n, name, p), u in zip(self.points, self.displacements[k]):
                rows.append(f"{i},{body},{n},{name},{p[0]:.6g},{p[1]:.6g},{p[2]:.6g},"
                            + ",".join(f"{x:.9g}" for x in u))
        text("points.csv", "\n".join(rows) + "\n")
        text("mac.csv", "mode," + ",".join(self.ids) + "\n" + "".join(
            f"{i}," + ",".join(f"{fixed(x, 6)}" for x in row) + "\n" for i, row in zip(self.ids, self.mac)))
        text("mac.txt", self.mac_table() + "\n")
        for k, i in enumerate(self.ids):
            written.append(save_figure(self.figure(k), folder / f"mode_{i}.png", dpi=100))
        return written


def mode_shapes(model: Model, sys: linear.LinearSystem | None = None) -> ModeShapes:
    """The mode shapes of ``model`` at its coordinates and measurement points, with their AutoMAC."""
    sys = linear.linearize(model) if sys is None else sys
    md = linear.modes(sys)
    ids = modeid.identify(model, sys, md)
    order = np.argsort(md.frequency_hz)
    points, jac = [], []
    for body in BODY_NAMES:
        pts = model.bodies[body].measurement_points
        for n, p in enumerate(pts):
            points.append((body, n, ods.point_name(pts, n), np.asarray(p, float)))
            jac.append(ods.point_jacobian(model, sys, body, p))
    jac = np.array(jac)  # (points, 3, 13)
    shapes = md.shapes[:, order]
    u = np.einsum("pcq,qm->mpc", jac, shapes)  # (modes, points, 3)
    flat = u.reshape(len(order), -1)
    cross = flat @ flat.T
    mac = cross**2 / np.outer(np.diag(cross), np.diag(cross))
    corner_jac = {b: np.array([ods.point_jacobian(model, sys, b, c) for c in
                               _corners(model.bodies[b].com, model.bodies[b].size)]) for b in BODY_NAMES}
    return ModeShapes(model, tuple(ids[k] for k in order), md.frequency_hz[order], md.damping_ratio[order],
                      tuple(sys.dof_names), shapes, tuple(points), u, mac, corner_jac)
