"""Modal energy tables, as commercial vibration tools print them, and modal contributions to the seat response.

Per undamped mode φ: the share of kinetic energy in each body (½ φᵀ M_b φ), of strain energy in each
connector group and joint hinge (½ k Δ²) and of energy dissipated per cycle in each (π ω c Δ²). Each kind
sums to 100 % over its elements because M, K and C are exactly the sums of those elements.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..dynamics import linear
from ..model import Model
from ..util.numbers import fixed, shortest
from ..util.results import save_result

__all__ = ["ModalEnergy", "modal_energy"]


@dataclass(frozen=True, eq=False)
class ModalEnergy:
    """Energy shares (fractions, rows = modes) and modal contributions at the idle frequency.

    ``kinetic`` (n_modes × n_bodies) over ``bodies``; ``strain`` and ``dissipation`` (n_modes × n_elements) over
    ``elements`` (connector groups, then each joint's hinges ``joints.<j>.<axis>``, the model file's keys);
    ``contribution`` (n_modes,) complex seat acceleration per N·m of gas torque at ``frequency_hz``.
    """

    ids: tuple[str, ...]
    frequency_hz: np.ndarray
    bodies: tuple[str, ...]
    elements: tuple[str, ...]
    kinetic: np.ndarray
    strain: np.ndarray
    dissipation: np.ndarray
    contribution: np.ndarray
    idle_frequency_hz: float

    def to_dict(self) -> dict:
        """The ``energy`` object of ``suv-mj modes --energy --json``: shares by body and element per mode id, and
        each mode's contribution [re, im] ((m/s²)/(N·m))."""
        return {"bodies": list(self.bodies), "elements": list(self.elements),
                "modes": {self.ids[i]: {
                    "kinetic": dict(zip(self.bodies, self.kinetic[i].tolist())),
                    "strain": dict(zip(self.elements, self.strain[i].tolist())),
                    "dissipation": dict(zip(self.elements, self.dissipation[i].tolist())),
                    "contribution": [self.contribution[i].real, self.contribution[i].imag]}
                    for i in range(len(self.ids))}}

    def plot(self, ax=None):
        """Kinetic energy share of each body per mode (stacked bars, modes by frequency)."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(9, 4.5), layout="constrained")
        order = np.argsort(self.frequency_hz)
        bottom = np.zeros(len(order))
        for j, body in enumerate(self.bodies):
            share = 100 * self.kinetic[order, j]
            ax.bar(range(len(order)), share, bottom=bottom, label=body)
            bottom += share
        ax.set_xticks(range(len(order)), [f"{self.ids[i]}\n{fixed(self.frequency_hz[i])} Hz" for i in order],
                      rotation=90, fontsize=7)
        ax.set_ylabel("kinetic energy share (%)")
        ax.set_ylim(0, 100)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        return fig

    def save(self, folder) -> Path:
        """Write ``modal_energy.json``, ``modal_energy.txt`` and ``modal_energy.png`` into ``folder`` (a path or a
        run folder; :func:`suv_mj.util.results.save_result`). Returns the folder."""
        return save_result(self, folder, "modal_energy")

    def table(self) -> str:
        """A fixed-width text table of the dominant shares of every mode."""
        lines = []
        total = self.contribution.sum()
        for i in np.argsort(self.frequency_hz):
            share = abs(self.contribution[i]) / abs(total) * 100 if total else 0.0
            lines.append(f"{self.ids[i]} {fixed(self.frequency_hz[i])} Hz — contribution at "
                         f"{shortest(self.idle_frequency_hz)} Hz: |{fixed(share, 1)} %| of the seat response")
            for label, names, row in (("kinetic", self.bodies, self.kinetic[i]),
                                      ("strain", self.elements, self.strain[i]),
                                      ("dissipated", self.elements, self.dissipation[i])):
                top = np.argsort(row)[::-1][:4]
                parts = ", ".join(f"{names[j]} {fixed(100 * row[j], 1)}%" for j in top if row[j] >= 0.005)
                lines.append(f"    {label:10s} {parts}")
        return "\n".join(lines)


def modal_energy(model: Model, sys: linear.LinearSystem, md: linear.Modes, ids) -> ModalEnergy:
    """Energy shares of the modes ``md`` (named ``ids``) and their contributions at the idle frequency."""
    phi = md.shapes
    kin = []
    bodies = tuple(model.bodies)
    for body in bodies:
        jp, jr = sys.body_jacobians[body]
        b = model.bodies[body]
        kin.append(b.mass * np.sum((jp @ phi) ** 2, axis=0) + np.einsum("im,ij,jm->m", jr @ phi, b.inertia, jr @ phi))
    kinetic = np.array(kin).T
    names, k_list, c_list = [], [], []
    for c in model.connectors:
        rows = np.array([sys.connector_rows[f"{c.key}.{i}"] for i in range(c.count)])
        d2 = np.sum((rows @ phi) ** 2, axis=0)
        names.append(c.key)
        k_list.append(c.stiffness * d2)
        c_list.append(c.damping * d2)
    dofs = sys.dof_names
    for j in model.joints:
        for axis in model.structure.dofs[j.child]:  # the hinges the joint frees, rx, ry, rz in that order
            d2 = phi[dofs.index(f"{j.child}.{axis}")] ** 2
            names.append(f"joints.{j.key}.{axis}")
            k_list.append(j.hinges[axis].stiffness * d2)
            c_list.append(j.hinges[axis].damping * d2)
    strain, diss = np.array(k_list).reshape(len(names), -1).T, np.array(c_list).reshape(len(names), -1).T
    norm = lambda a: a / np.maximum(a.sum(axis=1, keepdims=True), 1e-300)  # noqa: E731
    f = model.excitation.frequency
    return ModalEnergy(tuple(ids), md.frequency_hz, bodies, tuple(names), norm(kinetic), norm(strain),
                       norm(diss), sys.modal_contributions(md, f), f)
