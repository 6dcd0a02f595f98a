"""The paper's published results, for comparison only: nothing here feeds the model (the model file does).

Values are typed from the paper's Tables 3–5 (see shared/PAPER.md); mode ids as in DESIGN.md.
"""

from __future__ import annotations

__all__ = ["TABLE3", "TABLE4_RATIOS", "TABLE5_OPTIMAL"]

#: Table 3 — natural frequencies (Hz): id → (simulation, experiment).
TABLE3 = {
    "powertrain.bounce": (6.7, 4.8), "powertrain.pitch": (15.3, 13.0), "powertrain.roll": (21.1, 18.5),
    "radiator.bounce": (19.4, 20.0), "radiator.roll": (30.3, 30.3), "intercooler.bounce": (31.0, 29.3),
    "floor.bounce": (1.2, 3.2), "floor.pitch": (1.7, 3.7), "floor.bending": (25.2, 23.8), "floor.torsion": (28.0, 28.4),
}

#: Table 4 — the paper's optimum as ratios to its "present" column (erratum 3: applied to Table 2's values).
TABLE4_RATIOS = {
    "radiator.mass": 11.2 / 11.5,
    "radiator.bushing.stiffness": 106.6 / 53.3,
    "radiator.hose_upper.stiffness": 54.8 / 57.1,
    "radiator.hose_lower.stiffness": 40.0 / 79.9,
    "intercooler.mass": 6.0 / 5.0,
    "intercooler.bushing.stiffness": 102.2 / 98.1,
    "intercooler.hose_upper.stiffness": 32.8 / 65.5,
    "intercooler.hose_lower.stiffness": 31.5 / 63.0,
}

#: Table 5 — natural frequencies of the optimal design (Hz).
TABLE5_OPTIMAL = {
    "powertrain.bounce": 6.6, "powertrain.pitch": 15.3, "powertrain.roll": 20.9,
    "radiator.bounce": 26.7, "radiator.roll": 34.1, "intercooler.bounce": 28.9,
    "floor.bounce": 1.2, "floor.pitch": 1.7, "floor.bending": 24.1, "floor.torsion": 28.1,
}
