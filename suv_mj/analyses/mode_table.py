"""The ``suv-mj modes`` pipeline as a library call: :func:`mode_table` returns a :class:`ModeTable` that prints,
serialises and saves itself (the mode shapes beside it)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .context import AnalysisContext, context_of
from .energy import ModalEnergy
from .reference import ReferenceColumn
from ..model import Model
from ..util.numbers import fixed, signed

__all__ = ["ModeTable", "mode_table"]


@dataclass(frozen=True, eq=False)
class ModeTable:
    """The natural frequencies of one model beside the Lagrange formulation and any references (``suv-mj modes``).

    Attributes
    ----------
    model : Model
        The model analysed.
    rows : tuple of dict
        One row per mode, ascending in frequency (Hz): ``id``, ``frequency_hz``, ``damping_ratio``,
        ``lagrange_frequency_hz`` (eq. 26), and a key per reference (its frequency, or None).
    energy : ModalEnergy or None
        Energy shares per mode and modal contributions at the idle frequency (``--energy``).
    context : AnalysisContext
        The compiled model, linear system, modes and ids the table was computed from.
    references : tuple of ReferenceColumn
        The reference columns printed beside the modes (the paper's Table 3 for the paper's vehicle).
    """

    model: Model
    rows: tuple
    energy: ModalEnergy | None = None
    context: AnalysisContext | None = field(default=None, repr=False)
    references: tuple[ReferenceColumn, ...] = ()

    def to_dict(self) -> dict:
        """The ``suv-mj modes --json`` object: ``modes`` and, with energies, ``energy`` (README, Commands)."""
        out = {"modes": list(self.rows)}
        if self.energy is not None:
            out["energy"] = self.energy.to_dict()
        if self.approximation:
            out["approximation"] = self.approximation
        return out

    @property
    def approximation(self) -> str:
        """What the modes approximate, "" for a linear model's exact modes (with frequency-dependent connectors:
        each mode at its own frequency, :data:`~suv_mj.dynamics.frequency_dependent.APPROXIMATION`)."""
        return self.context.modes.approximation if self.context is not None else ""

    def table(self) -> str:
        """The lines ``suv-mj modes`` prints: frequency (Hz), damping ratio, and each reference with the difference
        (%) to it."""
        width = max([20, *(len(r["id"]) for r in self.rows)])
        # Without a reference the lines end at the damping ratio; with one, each column keeps its width.
        end = (lambda line: line) if self.references else str.rstrip
        lines = [end(f"{'mode':{width}s} {'MuJoCo Hz':>9s} {'Lagrange':>9s} {'zeta':>6s} "
                     + " ".join(f"{c.title:>9s} {'diff %':>7s}" for c in self.references))]
        for r in self.rows:
            cols = []
            for ref in (r[c.key] for c in self.references):
                cols += [f"{fixed(ref, 1):>9s}" if ref else " " * 9,
                         f"{signed(100 * (r['frequency_hz'] / ref - 1), 1):>7s}" if ref else " " * 7]
            lines.append(end(f"{r['id']:{width}s} {fixed(r['frequency_hz'], 3):>9s} "
                             f"{fixed(r['lagrange_frequency_hz'], 3):>9s} {fixed(r['damping_ratio'], 3):>6s} "
                             + " ".join(cols)))
        if self.approximation:
            lines.append(f"modes: {self.approximation}")
        if self.model.characterised:
            lines.append("Lagrange column: the connectors' constant rates (the reference of their characteristics)")
        if self.energy is not None:
            lines += ["", self.energy.table()]
        return "\n".join(lines)

    def plot(self, ax=None):
        """Each mode's frequency (Hz): MuJoCo, the Lagrange formulation (eq. 26) and each reference column."""
        from ..util.figures import subplots

        fig, ax = subplots(ax, figsize=(8, 4.5), layout="constrained")
        y = range(len(self.rows))
        ax.plot([r["frequency_hz"] for r in self.rows], y, "o", label="MuJoCo")
        ax.plot([r["lagrange_frequency_hz"] for r in self.rows], y, "x", label="Lagrange (eq. 26)")
        for c, mark in zip(self.references, "s^vD<>"):
            key, label = c.key, c.label
            pts = [(r[key], k) for k, r in enumerate(self.rows) if r[key]]
            ax.plot([p[0] for p in pts], [p[1] for p in pts], mark, mfc="none", label=label)
        ax.set_yticks(list(y), [r["id"] for r in self.rows], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("natural frequency (Hz, undamped)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        return fig

    def save(self, folder) -> Path:
        """Write the mode shapes into ``folder`` (a path or a run folder: CSV per coordinate and measurement point,
        the AutoMAC, a PNG per mode; :meth:`suv_mj.analyses.mode_export.ModeShapes.save`). Returns the folder."""
        from .mode_export import mode_shapes

        return mode_shapes(self.model, context=self.context).save(folder)


def mode_table(model: Model, *, energy: bool = False, context: AnalysisContext | None = None,
               references=()) -> ModeTable:
    """The modes of ``model`` as ``suv-mj modes`` computes them (compiled and linearised once); no file is written.

    Parameters
    ----------
    model : Model
        The model to analyse.
    energy : bool
        Add the energy shares and modal contributions (:func:`suv_mj.analyses.energy.modal_energy`).
    context : AnalysisContext, optional
        ``model``'s analyses if already built.
    references : sequence of ReferenceColumn
        Columns to print beside the modes (the command gives the paper's Table 3 for the paper's vehicle).
    """
    from .energy import modal_energy
    from .idle_run import mode_rows

    ctx = context_of(model, context)
    rows = tuple(mode_rows(model, context=ctx, references=references))
    e = modal_energy(model, ctx.system, ctx.modes, ctx.mode_ids) if energy else None
    return ModeTable(model, rows, e, ctx, tuple(references))
