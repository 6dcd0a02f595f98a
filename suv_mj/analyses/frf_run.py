"""The ``suv-mj frf`` pipeline as a library call: :func:`frf_run` returns an :class:`FrfResult` that prints,
serialises and saves itself (``frf.csv``, ``frf.png``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from .context import AnalysisContext, context_of
from ..model import Model
from ..util.numbers import fixed, shortest, significant
from ..util.results import Output

__all__ = ["FrfResult", "frf_run"]


@dataclass(frozen=True, eq=False)
class FrfResult:
    """Seat acceleration per unit gas torque of the present design and, with overrides, a variant.

    Attributes
    ----------
    frequency_hz : ndarray
        The frequencies (Hz), 0.5-50 Hz.
    models : Mapping[str, Model]
        ``baseline`` and, if any, ``variant``.
    contexts : Mapping[str, AnalysisContext]
        Each model's analyses (one compile and one linearisation per model); ``systems`` their linear systems.
    curves : Mapping[str, ndarray]
        Complex FRF (m/s² per N·m) per model at ``frequency_hz``.
    levels_db : Mapping[str, float]
        Seat level at the idle frequency per model (dB re the model's reference, 1 µm/s²).
    variant_label : str
        The ``--set``/``--scale`` options that made the variant (the figure's legend).
    """

    frequency_hz: np.ndarray
    models: Mapping[str, Model]
    contexts: Mapping[str, AnalysisContext] = field(repr=False)
    curves: Mapping[str, np.ndarray] = field(repr=False)
    levels_db: Mapping[str, float]
    variant_label: str = ""

    @property
    def idle_hz(self) -> float:
        """The idle (excitation) frequency of the baseline (Hz)."""
        return self.models["baseline"].excitation.frequency

    @property
    def systems(self) -> dict:
        """Each model's :class:`~suv_mj.dynamics.linear.LinearSystem`, by name (``baseline``, ``variant``)."""
        return {name: ctx.system for name, ctx in self.contexts.items()}

    def to_dict(self) -> dict:
        """The ``suv-mj frf --json`` keys without ``run_dir`` (README, Commands)."""
        from ..dynamics.orders import drive_amplitude

        out = {"frequency_hz": self.idle_hz,
               "gas_torque_amplitude_Nm": drive_amplitude(self.models["baseline"], self.contexts["baseline"].system),
               **{f"{k}_db": v for k, v in self.levels_db.items()}}
        if "variant_db" in out:
            out["delta_db"] = out["variant_db"] - out["baseline_db"]
        return out

    def csv(self) -> str:
        """``frf.csv``: frequency, then magnitude (m/s² per N·m) and phase (degrees) per model."""
        cols = [self.frequency_hz] + [x for h in self.curves.values() for x in (np.abs(h), np.degrees(np.angle(h)))]
        header = "frequency_hz," + ",".join(f"{n}_abs_m_s2_per_Nm,{n}_phase_deg" for n in self.curves)
        return header + "\n" + "\n".join(",".join(significant(x, 9) for x in row) for row in np.column_stack(cols)) + "\n"

    def plot(self, ax=None):
        """The magnitude, phase and idle-zoom figure (:func:`suv_mj.analyses.plots.frf_figure`), the present
        design's natural frequencies named above it and the variant's marked; into ``ax``, the full-band magnitude
        alone."""
        from .plots import frf_figure

        modes = {name: list(zip(c.mode_ids, c.modes.frequency_hz)) for name, c in self.contexts.items()}
        return frf_figure(self.frequency_hz, dict(self.curves), self.idle_hz, variant_label=self.variant_label, ax=ax,
                          modes=modes)

    def save(self, folder) -> Path:
        """Write ``frf.csv`` and ``frf.png`` (120 dpi) into ``folder`` (a path or a run folder,
        :class:`suv_mj.util.results.Output`), each atomically. Returns the folder."""
        from ..util.figures import save_figure
        from ..util.io import atomic_write_text

        out = Output(folder)
        with out as path:
            atomic_write_text(path / "frf.csv", self.csv())
            save_figure(self.plot(), path / "frf.png", dpi=120)
        return out.target

    def table(self, n_points: int | None = None, target: str = "") -> str:
        """The lines ``suv-mj frf`` prints; ``target``: the run folder named in the first line."""
        from ..dynamics.spectrum import reference_text

        n = len(self.frequency_hz) if n_points is None else n_points
        from ..model.excitation import drive_name

        drive = drive_name(self.models["baseline"].excitation)
        lines = [f"FRF seat acceleration / {drive}, 0.5-50 Hz, {n} points: {target}/frf.png, frf.csv"]
        for k, v in self.levels_db.items():
            lines.append(f"  {'present' if k == 'baseline' else k}: seat level at {shortest(self.idle_hz)} Hz "
                         f"{fixed(v)} dB rms re {reference_text(self.models[k].seat.level_reference)}")
        return "\n".join(lines)


def frf_run(baseline: Model, variant: Model | None = None, *, points: int = 2000, variant_label: str = "",
            context: AnalysisContext | None = None) -> FrfResult:
    """The seat FRF, 0.5-50 Hz, of ``baseline`` and (if given) ``variant``, linearised once each; no file is written.

    Parameters
    ----------
    baseline : Model
        The present design.
    variant : Model, optional
        The design with ``--set``/``--scale`` overrides.
    points : int
        Number of frequencies, evenly spaced.
    variant_label : str
        How the variant was made, for the figure.
    context : AnalysisContext, optional
        ``baseline``'s analyses, if already built.
    """
    from ..dynamics import linear

    f = np.linspace(0.5, 50.0, points)
    models = {"baseline": baseline, **({"variant": variant} if variant is not None else {})}
    contexts = {"baseline": context_of(baseline, context),
                **({"variant": AnalysisContext(variant)} if variant is not None else {})}
    curves = {name: c.system.frf(f) for name, c in contexts.items()}
    levels = {name: float(linear.seat_level(models[name], c.system)[0]) for name, c in contexts.items()}
    return FrfResult(f, models, contexts, curves, levels, variant_label)
