"""The model against a modal test read from UFF: FRFs at the matching points, MAC matrix and frequency table of modes.

A test node is matched by the file's geometry (dataset 15 or 2411): a node at the position of one of this
project's own nodes (:func:`suv_mj.lab.uff.nodes`, within 1 mm, whatever its number) is on that node's body; any
other is fixed to the body whose box is nearest (:func:`suv_mj.analyses.points.box_distance`, within
:func:`suv_mj.analyses.points.box_tolerance`; boxes overlap where parts sit close, so a foreign file should put its nodes
on the intended body's box). A file without geometry is read with this project's node numbers. A measured FRF
is compared with the model's at its response node and direction, per unit of its reference: the gas torque (node 100, direction 5) or a force at the
reference node along its direction. Modes are compared by MAC over the translations the test gives at its nodes
(:func:`suv_mj.util.mac.mac`: real shapes against the undamped modes, complex ones against the damped system's) and
paired by the rule of :mod:`suv_mj.lab.pairing` (the one ``hammer`` and ``update`` use): within a frequency window
(±30 %) of the model's frequency of the same kind (the damped pole |λ|/2π, or the undamped natural frequency where
the file says so) and MAC ≥ 0.5, the assignment of greatest summed MAC; a test mode left unpaired says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..dynamics import linear
from . import uff
from ..model import Model
from ..analyses.points import box_distance, box_tolerance
from ..util.mac import mac as shape_mac
from ..util.numbers import fixed, signed

__all__ = ["FrfComparison", "ModePair", "TestComparison", "compare", "match_nodes", "model_shapes", "transfer"]


def match_nodes(model: Model, content: uff.UffContent) -> dict[int, uff.Node]:
    """Test node number → model :class:`~suv_mj.lab.uff.Node` (body and position); unmatched nodes are left out."""
    own = {n.number: n for n in uff.nodes(model)}
    if not content.geometry:
        return own
    out = {}
    for num, pos in content.geometry.items():
        same = [n for n in own.values() if np.linalg.norm(n.position - pos) < 1e-3]
        if same:  # at one of this project's own nodes (a file it wrote, or a test on its geometry): body known
            nd = own.get(num) if num in own and own[num] in same else same[0]
            out[num] = uff.Node(num, nd.body, nd.position, nd.label)
            continue
        gaps = {b: box_distance(model, b, pos) for b in model.bodies}
        body = min(gaps, key=gaps.get)
        if gaps[body] <= box_tolerance(model, body):
            out[num] = uff.Node(num, body, np.asarray(pos, float), f"test node {num}")
    return out


def model_shapes(model: Model, sys: linear.LinearSystem, shapes: np.ndarray, node_list) -> np.ndarray:
    """(n_modes, n_nodes, 3) translations (m) of each node in each mode of ``shapes`` (13×n_modes)."""
    from ..dynamics.kinematics import point_jacobian

    J = np.array([point_jacobian(model, nd.body, nd.position) for nd in node_list])  # (n, 3, 13)
    return np.einsum("nik,km->mni", J, shapes)


def transfer(model: Model, sys: linear.LinearSystem, rsp: uff.Node, rsp_dir: int, ref: uff.Node | None,
             ref_dir: int, frequency_hz) -> np.ndarray:
    """Model accelerance at ``rsp`` along ``rsp_dir``: per N·m of gas torque (``ref`` None) or per N at ``ref``."""
    from ..dynamics.kinematics import point_jacobian

    f = np.atleast_1d(np.asarray(frequency_hz, float))
    c = uff.direction_vector(rsp_dir) @ point_jacobian(model, rsp.body, rsp.position)
    if ref is None:
        b = sys.B
    else:
        b = uff.direction_vector(ref_dir) @ point_jacobian(model, ref.body, ref.position)
    w = 2 * math.pi * f
    return -(w**2) * (linear.steady_state(sys, f, b) @ c)


@dataclass(frozen=True, eq=False)
class FrfComparison:
    """One measured FRF beside the model's: ``frequency_hz``, ``measured``, ``model`` (complex), ``error_db``."""

    name: str
    rsp: tuple[int, int]
    ref: tuple[int, int]
    frequency_hz: np.ndarray
    measured: np.ndarray
    model: np.ndarray

    @property
    def error_db(self) -> float | None:
        """Median |20 log10(|measured| / |model|)| over the lines with both non-zero (dB); None if there is none
        (every line at 0 Hz, where an accelerance is zero)."""
        ok = (np.abs(self.measured) > 0) & (np.abs(self.model) > 0)
        return float(np.median(np.abs(20 * np.log10(np.abs(self.measured[ok]) / np.abs(self.model[ok]))))) if ok.any() \
            else None


@dataclass(frozen=True)
class ModePair:
    """A test mode and the model mode of largest MAC with it."""

    test_name: str
    test_frequency_hz: float
    test_damping_ratio: float
    model_id: str
    model_frequency_hz: float
    model_damping_ratio: float
    mac: float

    def to_dict(self) -> dict:
        return {"test_name": self.test_name, "test_frequency_hz": self.test_frequency_hz,
                "test_damping_ratio": self.test_damping_ratio, "matched_id": self.model_id,
                "model_frequency_hz": self.model_frequency_hz, "model_damping_ratio": self.model_damping_ratio,
                "mac": self.mac, "frequency_error_percent": 100 * (self.test_frequency_hz / self.model_frequency_hz - 1)}


@dataclass(frozen=True, eq=False)
class TestComparison:
    """Result of :func:`compare`: ``frfs``, ``mac`` (test × model), ``model_ids``, ``pairs``, unmatched nodes."""

    __test__ = False  # not a pytest class

    source: str
    frfs: tuple
    mac: np.ndarray
    test_names: tuple
    model_ids: tuple
    pairs: tuple
    unmatched_nodes: tuple
    skipped: tuple
    dropped: tuple = ()
    unpaired: tuple = ()  # (test mode, why) of the test modes no model mode took

    def to_dict(self) -> dict:
        return {"source": self.source,
                "frfs": [{"name": c.name, "response": list(c.rsp), "reference": list(c.ref), "points": len(c.frequency_hz),
                          "median_abs_error_db": c.error_db} for c in self.frfs],
                "modes": [p.to_dict() for p in self.pairs],
                "mac": {"test": list(self.test_names), "model": list(self.model_ids),
                        "matrix": [[float(x) for x in r] for r in self.mac]},
                "unmatched_nodes": list(self.unmatched_nodes), "skipped_datasets": list(self.skipped),
                "dropped_functions": list(self.dropped),
                "unpaired_modes": [{"test_name": n, "reason": why} for n, why in self.unpaired]}

    def table(self) -> str:
        lines = [f"compare-test {self.source}: {len(self.frfs)} FRFs, {len(self.pairs)} modes"
                 + (f"; {len(self.unmatched_nodes)} nodes on no body: {self.unmatched_nodes[:8]}" if self.unmatched_nodes else "")]
        for c in self.frfs:
            err = "-" if c.error_db is None else fixed(c.error_db, 3)
            lines.append(f"  FRF {c.name} (node {c.rsp[0]} dir {c.rsp[1]} / ref {c.ref[0]} dir {c.ref[1]}): "
                         f"median |error| {err} dB over {len(c.frequency_hz)} lines")
        if self.pairs:
            lines.append(f"  {'test mode':22s} {'test Hz':>8s} {'model id':20s} {'model Hz':>8s} {'diff %':>7s} "
                         f"{'zeta test':>9s} {'zeta model':>10s} {'MAC':>6s}")
            for p in self.pairs:
                d = p.to_dict()["frequency_error_percent"]
                lines.append(f"  {p.test_name[:22]:22s} {fixed(p.test_frequency_hz, 3):>8s} {p.model_id:20s} "
                             f"{fixed(p.model_frequency_hz, 3):>8s} {signed(d):>7s} {fixed(p.test_damping_ratio, 4):>9s} "
                             f"{fixed(p.model_damping_ratio, 4):>10s} {fixed(p.mac, 3):>6s}")
        for n, why in self.unpaired:
            lines.append(f"  test mode {n[:40]}: unpaired, {why}")
        if self.dropped:
            lines.append(f"  left out, zero at every frequency: {len(self.dropped)} FRFs ({'; '.join(self.dropped[:4])}"
                         + ("; ..." if len(self.dropped) > 4 else "") + ")")
        return "\n".join(lines)

    def plot(self, ax=None):
        """FRF overlay (measured vs model) and the MAC matrix side by side; into ``ax``: the first of them."""
        from ..util.figures import subplots

        panels = [k for k, there in (("frf", self.frfs), ("mac", self.pairs)) if there] or ["frf"]
        if ax is None:
            fig, axes = subplots(nrows=1, ncols=len(panels), figsize=(6.5 * len(panels), 4.5), squeeze=False)
            axes = list(axes[0])
        else:
            fig, ax = subplots(ax)
            axes, panels = [ax], panels[:1]
        for ax, panel in zip(axes, panels):
            if panel == "frf":
                for i, c in enumerate(self.frfs[:12]):
                    col = f"C{i % 10}"
                    ax.semilogy(c.frequency_hz, np.abs(c.measured), color=col, lw=1.0, label=f"{c.name[:24]} test")
                    ax.semilogy(c.frequency_hz, np.abs(c.model), color=col, lw=1.0, ls="--")
                ax.set(xlabel="frequency (Hz)", ylabel="|accelerance| (m/s² per N·m or N)",
                       title="FRFs: test (solid) and model (dashed)")
                if self.frfs:
                    ax.legend(fontsize=6)
            else:
                im = ax.imshow(self.mac, vmin=0, vmax=1, cmap="viridis", aspect="auto")
                ax.set_yticks(range(len(self.test_names)), [n[:18] for n in self.test_names], fontsize=6)
                ax.set_xticks(range(len(self.model_ids)), self.model_ids, rotation=90, fontsize=6)
                ax.set_title("MAC: test modes × model modes")
                fig.colorbar(im, ax=ax)
        fig.tight_layout()
        return fig

    def save(self, folder) -> Path:
        """Write ``compare_test.json``, ``.txt`` and ``.png`` into ``folder`` (a path or a run folder;
        :func:`suv_mj.util.results.save_result`), each atomically. Returns the folder."""
        from ..util.results import save_result

        return save_result(self, folder, "compare_test", dpi=110)


def compare(model: Model, content: uff.UffContent, *, source: str = "", sys: linear.LinearSystem | None = None,
            window: float | None = None, min_mac: float | None = None) -> TestComparison:
    """Compare the FRFs (dataset 58, type 4) and modes (dataset 55) of ``content`` with ``model``.

    ``window`` and ``min_mac``: the pairing rule (default ±30 %, 0.5).

    Raises
    ------
    UffError
        If the file holds no FRF and no mode, or no FRF/mode node lies on a body of the model.
    """
    from ..analyses import modeid
    from .pairing import FREQUENCY_WINDOW, MIN_MAC, pair_modes

    sys = linear.linearize(model) if sys is None else sys
    nodes = match_nodes(model, content)
    used = {f.rsp[0] for f in content.functions if f.func_type == 4} | {int(n) for m in content.modes for n in m.node_nums}
    unmatched = tuple(sorted(n for n in used if n not in nodes))
    frfs = []
    for f in content.functions:
        if f.func_type != 4 or f.rsp[0] not in nodes or abs(f.rsp[1]) not in (1, 2, 3):
            continue
        gas = f.ref == uff.drive_reference(model)
        if not gas and (f.ref[0] not in nodes or abs(f.ref[1]) not in (1, 2, 3)):
            continue
        h = transfer(model, sys, nodes[f.rsp[0]], f.rsp[1], None if gas else nodes[f.ref[0]], f.ref[1], f.x)
        frfs.append(FrfComparison(f.name, f.rsp, f.ref, f.x, np.asarray(f.data, complex), h))
    md = linear.modes(sys)
    ids = modeid.identify(model, sys, md)
    pairs, mac, names, unpaired = [], np.zeros((0, len(ids))), [], []
    zeta = np.clip(md.damping_ratio, 0.0, 0.999999)
    pole = md.damped_frequency_hz / np.sqrt(1 - zeta**2)
    if content.modes:
        rows, recs = [], []
        for m in content.modes:
            keep = [i for i, n in enumerate(m.node_nums) if int(n) in nodes]
            if not keep:
                continue
            sub = [nodes[int(m.node_nums[i])] for i in keep]
            complex_mode = np.iscomplexobj(m.shape) and np.any(np.imag(m.shape) != 0)
            phi = model_shapes(model, sys, md.damped_shapes if complex_mode else md.shapes, sub)
            phi = phi.reshape(len(ids), -1).T  # (3n, modes)
            test = m.shape[keep].reshape(-1)
            scale = np.max(np.abs(test))  # MAC does not see the scale; a file's 1e300 must not overflow it
            rows.append(shape_mac(test / scale if scale > 0 else test, phi)[0])
            names.append(m.name or f"mode {len(names) + 1}")
            recs.append(m)
        mac = np.array(rows) if rows else mac
        # like with like: a model frequency of the kind each test mode gives
        for kind in ("damped", "undamped"):
            mine = [i for i, m in enumerate(recs) if m.frequency == kind]
            if not mine:
                continue
            model_hz = pole if kind == "damped" else md.frequency_hz
            rule = pair_modes([recs[i].frequency_hz for i in mine], model_hz, mac[mine],
                              window=FREQUENCY_WINDOW if window is None else window,
                              min_mac=MIN_MAC if min_mac is None else min_mac, model_names=ids)
            for r, j in rule.pairs:
                m = recs[mine[r]]
                pairs.append(ModePair(names[mine[r]], m.frequency_hz, m.damping_ratio, ids[j], float(model_hz[j]),
                                      float(md.damping_ratio[j]), float(mac[mine[r], j])))
            unpaired += [(names[mine[r]], why) for r, why in rule.test_reasons.items()]
    if not frfs and not pairs and not unpaired:
        raise uff.UffError(f"{source or 'the file'}: no FRF (dataset 58) or mode (dataset 55) at a point on the model "
                           f"({len(content.functions)} functions, {len(content.modes)} modes, "
                           f"{len(content.dropped)} FRFs zero at every frequency, {len(unmatched)} unmatched nodes)")
    return TestComparison(source, tuple(frfs), mac, tuple(names), tuple(ids), tuple(pairs), unmatched,
                          tuple(content.skipped), tuple(content.dropped), tuple(unpaired))
