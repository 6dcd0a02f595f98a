"""Added-mass check (the paper's Fig. 18): blocks of 1–4 kg on the radiator and 0.5–2 kg on the intercooler.

Each block is added to the body's mass, and the body's inertia grows in proportion (the block is taken to
be spread like the part itself, as ``--set``/``--scale`` of a mass do); the seat level at the idle frequency
and the radiator and intercooler modes are reported against the baseline.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model import DESIGN_VARIABLES, Model
from ..dynamics.parametric import ParametricSystem
from ._common import SEAT, evaluator, level_key, level_name, save_result
from .design import DesignSpace, named_modes
from .store import Store
from ..util.numbers import fixed, signed

__all__ = ["AddedMassResult", "RADIATOR_BLOCKS_KG", "INTERCOOLER_BLOCKS_KG", "run"]

RADIATOR_BLOCKS_KG = (1.0, 2.0, 3.0, 4.0)  #: the paper's blocks on the radiator (sec. 4)
INTERCOOLER_BLOCKS_KG = (0.5, 1.0, 1.5, 2.0)  #: and on the intercooler
_MODES = ("radiator.bounce", "radiator.roll", "intercooler.bounce")


@dataclass(frozen=True, eq=False)
class AddedMassResult:
    """Seat level (dB) with each block, by body.

    Attributes
    ----------
    baseline_db : float
        Seat level of the unchanged model at ``frequency_hz``.
    added_kg : {body: (n,) kg}; levels_db : {body: (n,) dB}; modes_hz : {body: [{mode id: Hz}, ...]}
    """

    frequency_hz: float
    baseline_db: float
    baseline_modes_hz: dict
    added_kg: dict
    levels_db: dict
    modes_hz: dict
    evaluations: dict
    objective: str = SEAT

    def rows(self) -> list[dict]:
        rows, key = [], level_key(self.objective)
        for body in self.added_kg:
            for m, lv, md in zip(self.added_kg[body], self.levels_db[body], self.modes_hz[body]):
                rows.append(
                    {
                        "body": body,
                        "added_mass_kg": float(m),
                        key: float(lv),
                        "delta_db": float(lv - self.baseline_db),
                        **{f"{k}_hz": md[k] for k in _MODES},
                    }
                )
        return rows

    def to_dict(self) -> dict:
        return {
            "frequency_hz": self.frequency_hz,
            "baseline_db": self.baseline_db,
            "baseline_modes_hz": self.baseline_modes_hz,
            "cases": self.rows(),
            "evaluations": self.evaluations,
        }

    def table(self) -> str:
        b = self.baseline_modes_hz
        key = level_key(self.objective)
        lines = [
            f"Added mass at {self.frequency_hz:g} Hz (Fig. 18), {level_name(self.objective)}: present "
            f"{fixed(self.baseline_db)} dB; " + ", ".join(f"{k} {fixed(b[k], 1)} Hz" for k in _MODES),
            f"{'body':12s} {'added kg':>8s} {'level dB':>9s} {'change dB':>10s} "
            + " ".join(f"{k:>19s}" for k in _MODES),
        ]
        for r in self.rows():
            lines.append(
                f"{r['body']:12s} {fixed(r['added_mass_kg'], 1):>8s} {fixed(r[key]):>9s} {signed(r['delta_db']):>10s} "
                + " ".join(f"{fixed(r[k + '_hz']):>16s} Hz" for k in _MODES)
            )
        return "\n".join(lines)

    def plot(self, ax=None):
        from .figures import added_mass_figure

        return added_mass_figure(self, ax)

    def save(self, folder, extra=None):
        """``added_mass.csv``, ``added_mass.json``, ``added_mass.txt``, ``added_mass.png`` into ``folder``."""
        return save_result(self, folder, "added_mass", extra)


def run(
    model: Model,
    *,
    store: Store | str | Path | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    radiator_kg=RADIATOR_BLOCKS_KG,
    intercooler_kg=INTERCOOLER_BLOCKS_KG,
    ps: ParametricSystem | None = None,
    objective: str = SEAT,
) -> AddedMassResult:
    """Seat level (or the ``objective`` point's, ``ps`` retargeted to it) with each added block (Fig. 18)."""
    ps = ParametricSystem.build(model) if ps is None else ps
    space = DesignSpace.table4(ps)
    added = {"radiator": np.asarray(radiator_kg, float), "intercooler": np.asarray(intercooler_kg, float)}
    rows, where = [], []
    for body, kg in added.items():
        j = DESIGN_VARIABLES.index(f"{body}.mass")
        for m in kg:
            x = space.present.copy()
            x[j] += m
            rows.append(x)
            where.append(body)
    X = np.vstack([space.present] + rows)
    with evaluator(
        model, store=store, workers=workers, scheduler=scheduler, progress=progress, study="added-mass", ps=ps
    ) as ev:
        y = ev.levels(X)
        stats = ev.stats.to_dict()
    base_modes, _ = named_modes(ps)
    levels, modes, i = {}, {}, 1
    for body, kg in added.items():
        levels[body] = y[i : i + len(kg)]
        modes[body] = []
        prev = None
        for x in X[i : i + len(kg)]:
            nm, prev = named_modes(ps, space.as_dict(x), prev)
            modes[body].append({k: nm.frequency_hz[k] for k in _MODES})
        i += len(kg)
    return AddedMassResult(
        model.excitation.frequency,
        float(y[0]),
        {k: base_modes.frequency_hz[k] for k in _MODES},
        added,
        levels,
        modes,
        stats,
        objective,
    )
