"""The model's own results as UFF datasets: ``modes --uff``, ``frf --uff`` and ``idle --uff`` (written by :func:`uff.write`)."""

from __future__ import annotations

import numpy as np

from ..model.excitation import drive_unit
from . import labtest, uff

__all__ = ["frf_datasets", "idle_datasets", "modes_datasets"]


def modes_datasets(model, sys, md, ids) -> list[dict]:
    """The nodes (dataset 15) and the mode shapes at them (dataset 55), mass-normalised, by frequency."""
    nodes = uff.nodes(model)
    shapes = labtest.model_shapes(model, sys, md.shapes, nodes)
    order = sorted(range(len(ids)), key=lambda k: md.frequency_hz[k])
    return [uff.geometry_set(nodes)] + uff.mode_sets(nodes, shapes[order], md.frequency_hz[order],
                                                     md.damping_ratio[order], [ids[k] for k in order])


def frf_datasets(models: dict, systems: dict, points, frequency_hz) -> list[dict]:
    """The nodes (15) and, per model (``baseline``, ``variant``), the seat and each axis-aligned ``--point`` FRF
    (58) per unit of the drive (N·m of gas torque, or N); a point along a vector that is no axis has no UFF direction and is left out."""
    base = models["baseline"]
    nodes = uff.nodes(base, points)
    by_num = {n.number: n for n in nodes}
    targets = [(uff.SEAT_NODE, 3)] + [(uff.SEAT_NODE + k, uff.direction_code(p.direction))
                                      for k, p in enumerate(points, start=1)]
    sets = [uff.geometry_set(nodes)]
    f = np.asarray(frequency_hz, float)
    for name, m in models.items():
        for num, d in targets:
            if d == 0:
                continue  # a vector direction has no UFF code; its level is in the JSON
            h = labtest.transfer(m, systems[name], by_num[num], d, None, 0, f)
            sets.append(uff.frf_set(f"{name} {by_num[num].label}"[:80], f, h, (num, d), uff.drive_reference(m),
                                    ref_unit=drive_unit(m.excitation, ascii=True)))
    return sets


def idle_datasets(model, run) -> list[dict]:
    """The nodes (15), the seat's vertical acceleration and the drive (the gas torque) as time histories (58, type 1)."""
    return [uff.geometry_set(uff.nodes(model)),
            uff.time_set("seat accel z", run.time, run.seat_accel[:, 2], (uff.SEAT_NODE, 3)),
            uff.time_set("gas torque", run.time, run.drive, uff.drive_reference(model), spec=13,
                         unit=drive_unit(model.excitation, ascii=True))]
