"""The ``suv-mj modes`` pipeline as a library call: :func:`mode_table` returns a :class:`ModeTable` that prints,
serialises and saves itself (the mode shapes beside it)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .context import AnalysisContext
from .energy import ModalEnergy
from ..model import Model

__all__ = ["ModeTable", "mode_table"]


@dataclass(frozen=True, eq=False)
class ModeTable:
    """The natural frequencies of one model beside the Lagrange formulation and Table 3 (``suv-mj modes``).

    Attributes
    ----------
    model : Model
        The model analysed.
    rows : tuple of dict
        One row per mode, ascending in frequency (Hz): ``id``, ``frequency_hz``, ``damping_ratio``,
        ``lagrange_frequency_hz`` (eq. 26), ``paper_simulation_hz``, ``paper_experiment_hz`` (Table 3, or None).
    energy : ModalEnergy or None
        Energy shares per mode and modal contributions at the idle frequency (``--energy``).
    context : AnalysisContext
        The compiled model, linear system, modes and ids the table was computed from.
    """

    model: Model
    rows: tuple
    energy: ModalEnergy | None = None
    context: AnalysisContext | None = field(default=None, repr=False)

    def to_json(self) -> dict:
        """The ``suv-mj modes --json`` object: ``modes`` and, with energies, ``energy`` (README, Commands)."""
        out = {"modes": list(self.rows)}
        e = self.energy
        if e is not None:
            out["energy"] = {
                "bodies": list(e.bodies), "elements": list(e.elements),
                "modes": {e.ids[i]: {
                    "kinetic": dict(zip(e.bodies, e.kinetic[i].tolist())),
                    "strain": dict(zip(e.elements, e.strain[i].tolist())),
                    "dissipation": dict(zip(e.elements, e.dissipation[i].tolist())),
                    "contribution": [e.contribution[i].real, e.contribution[i].imag]}
                    for i in range(len(e.ids))}}
        return out

    def table(self) -> str:
        """The lines ``suv-mj modes`` prints: frequency (Hz), damping ratio, differences (%) to Table 3."""
        lines = [f"{'mode':20s} {'MuJoCo Hz':>9s} {'Lagrange':>9s} {'zeta':>6s} {'paper sim':>9s} {'diff %':>7s} "
                 f"{'paper exp':>9s} {'diff %':>7s}"]
        for r in self.rows:
            cols = []
            for ref in (r["paper_simulation_hz"], r["paper_experiment_hz"]):
                cols += [f"{ref:9.1f}" if ref else " " * 9,
                         f"{100 * (r['frequency_hz'] / ref - 1):+7.1f}" if ref else " " * 7]
            lines.append(f"{r['id']:20s} {r['frequency_hz']:9.3f} {r['lagrange_frequency_hz']:9.3f} "
                         f"{r['damping_ratio']:6.3f} " + " ".join(cols))
        if self.energy is not None:
            lines += ["", self.energy.table()]
        return "\n".join(lines)

    def save(self, folder: str | Path) -> Path:
        """Write the mode shapes into ``folder`` (CSV per coordinate and measurement point, the AutoMAC, a PNG per
        mode; :class:`suv_mj.analyses.mode_export.ModeShapes`). Returns ``folder``."""
        from .mode_export import mode_shapes

        mode_shapes(self.model, self.context.system).save(Path(folder))
        return Path(folder)


def mode_table(model: Model, *, energy: bool = False, context: AnalysisContext | None = None) -> ModeTable:
    """The modes of ``model`` as ``suv-mj modes`` computes them (compiled and linearised once); no file is written.

    Parameters
    ----------
    model : Model
        The model to analyse.
    energy : bool
        Add the energy shares and modal contributions (:func:`suv_mj.analyses.energy.modal_energy`).
    context : AnalysisContext, optional
        ``model``'s analyses if already built.
    """
    from .energy import modal_energy
    from .idle_run import mode_rows

    ctx = AnalysisContext(model) if context is None else context
    rows = tuple(mode_rows(model, ctx))
    e = modal_energy(model, ctx.system, ctx.modes, ctx.mode_ids) if energy else None
    return ModeTable(model, rows, e, ctx)
