"""Added-mass check (the paper's Fig. 18): the model file's blocks on its bodies (``[design.added_mass]``).

Each block is added to the body's mass, and the body's inertia grows in proportion (the block is taken to
be spread like the part itself, as ``--set``/``--scale`` of a mass do); the seat level at the idle frequency
and the modes of the bodies that carry blocks are reported against the baseline. The paper's file declares
blocks of 1–4 kg on the radiator and 0.5–2 kg on the intercooler; a file without blocks is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from typing import Mapping, Sequence

from ..model import Model
from ..dynamics.parametric import ParametricSystem
from . import StudyError
from ._common import SEAT, evaluator, level_key, level_name, save_result
from .design import named_modes
from .store import Store
from ..util.numbers import fixed, signed

__all__ = ["AddedMassResult", "blocks", "run"]


def blocks(model: Model, given: Mapping[str, Sequence[float]] | None = None) -> Mapping[str, Sequence[float]]:
    """The added-mass blocks (kg) by body: ``given``, else the model file's ``[design.added_mass]``.

    Raises
    ------
    StudyError
        There are none (one line saying how to declare them).
    """
    out = model.added_mass if given is None else given
    if not out:
        raise StudyError(f"study added-mass: {model.source} declares no added-mass blocks ([design.added_mass]: "
                         "<body> = { value = [...], unit = \"kg\", source = ... }); declare them in the model file")
    return out


def _part_modes(bodies, modes_hz: Mapping[str, float]) -> tuple[str, ...]:
    """The modes named ``<body>.…`` of the bodies that carry blocks, body by body, each body's by frequency."""
    return tuple(m for b in bodies for m in sorted((m for m in modes_hz if m.startswith(f"{b}.")), key=modes_hz.get))


@dataclass(frozen=True, eq=False)
class AddedMassResult:
    """Seat level (dB) with each block, by body.

    Attributes
    ----------
    baseline_db : float
        Seat level of the unchanged model at ``frequency_hz``.
    added_kg : {body: (n,) kg}; levels_db : {body: (n,) dB}; modes_hz : {body: [{mode id: Hz}, ...]}
    of the modes :attr:`modes` (those named after a body that carries blocks)
    """

    frequency_hz: float
    baseline_db: float
    baseline_modes_hz: dict
    added_kg: dict
    levels_db: dict
    modes_hz: dict
    evaluations: dict
    objective: str = SEAT

    @property
    def modes(self) -> tuple[str, ...]:
        """The modes reported: those of the bodies that carry blocks."""
        return tuple(self.baseline_modes_hz)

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
                        **{f"{k}_hz": md[k] for k in self.modes},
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
        width = max([12, *(len(body) for body in self.added_kg)])
        lines = [
            f"Added mass at {self.frequency_hz:g} Hz (Fig. 18), {level_name(self.objective)}: present "
            f"{fixed(self.baseline_db)} dB; " + ", ".join(f"{k} {fixed(b[k], 1)} Hz" for k in self.modes),
            f"{'body':{width}s} {'added kg':>8s} {'level dB':>9s} {'change dB':>10s} "
            + " ".join(f"{k:>19s}" for k in self.modes),
        ]
        for r in self.rows():
            lines.append(
                f"{r['body']:{width}s} {fixed(r['added_mass_kg'], 1):>8s} {fixed(r[key]):>9s} "
                f"{signed(r['delta_db']):>10s} " + " ".join(f"{fixed(r[k + '_hz']):>16s} Hz" for k in self.modes)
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
    blocks_kg: Mapping[str, Sequence[float]] | None = None,
    ps: ParametricSystem | None = None,
    objective: str = SEAT,
) -> AddedMassResult:
    """Seat level (or the ``objective`` point's, ``ps`` retargeted to it) with each added block (Fig. 18).

    ``blocks_kg``: {body: masses (kg)}, default the model file's ``[design.added_mass]``.

    Raises
    ------
    StudyError
        No blocks: the model declares none and none are given.
    """
    ps = ParametricSystem.build(model) if ps is None else ps
    added = {body: np.asarray(kg, float) for body, kg in blocks(model, blocks_kg).items()}
    keys = tuple(f"{body}.mass" for body in added)
    present = np.array([ps.present[k] for k in keys])
    rows = []
    for j, kg in enumerate(added.values()):
        for m in kg:
            x = present.copy()
            x[j] += m
            rows.append(x)
    X = np.vstack([present] + rows)
    with evaluator(
        model, store=store, workers=workers, scheduler=scheduler, progress=progress, study="added-mass", ps=ps,
        keys=keys,
    ) as ev:
        y = ev.levels(X)
        stats = ev.stats.to_dict()
    base_modes, _ = named_modes(ps)
    part = _part_modes(added, base_modes.frequency_hz)
    levels, modes, i = {}, {}, 1
    for body, kg in added.items():
        levels[body] = y[i : i + len(kg)]
        modes[body] = []
        prev = None
        for x in X[i : i + len(kg)]:
            nm, prev = named_modes(ps, dict(zip(keys, x)), prev)
            modes[body].append({k: nm.frequency_hz[k] for k in part})
        i += len(kg)
    return AddedMassResult(
        model.excitation.frequency,
        float(y[0]),
        {k: base_modes.frequency_hz[k] for k in part},
        added,
        levels,
        modes,
        stats,
        objective,
    )
