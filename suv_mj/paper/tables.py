"""The paper's published results, for comparison only: nothing here feeds the model (the model file does).

Values are typed from the paper's Tables 3–5 (errata in docs/errata.md); mode ids as in modeid.
"""

from __future__ import annotations

__all__ = ["EQ6", "TABLE3", "TABLE4", "TABLE4_RATIOS", "TABLE5_OPTIMAL"]

#: Table 3 — natural frequencies (Hz): id → (simulation, experiment).
TABLE3 = {
    "powertrain.bounce": (6.7, 4.8), "powertrain.pitch": (15.3, 13.0), "powertrain.roll": (21.1, 18.5),
    "radiator.bounce": (19.4, 20.0), "radiator.roll": (30.3, 30.3), "intercooler.bounce": (31.0, 29.3),
    "floor.bounce": (1.2, 3.2), "floor.pitch": (1.7, 3.7), "floor.bending": (25.2, 23.8), "floor.torsion": (28.0, 28.4),
}

#: Table 4 as printed, in its units (kg, N/mm): key → (present, lower, upper, optimised). The radiator's present
#: mass is missing from the table (erratum 5: 11.5 kg from Table 1); the hose and intercooler-bushing "present"
#: values disagree with Table 2 (erratum 3). For the report's comparison only; TABLE4_RATIOS is what the studies use.
TABLE4 = {
    "radiator.mass": (None, 9.2, 13.8, 11.2),
    "radiator.bushing.stiffness": (53.3, 26.7, 106.6, 106.6),
    "radiator.hose_upper.stiffness": (57.1, 28.6, 114.2, 54.8),
    "radiator.hose_lower.stiffness": (79.9, 40.0, 159.8, 40.0),
    "intercooler.mass": (5.0, 4.0, 6.0, 6.0),
    "intercooler.bushing.stiffness": (98.1, 49.1, 196.2, 102.2),
    "intercooler.hose_upper.stiffness": (65.5, 32.8, 131.0, 32.8),
    "intercooler.hose_lower.stiffness": (63.0, 31.5, 126.0, 31.5),
}

#: Eq. 6 as printed: 2PAr²/l (N·mm), its 1 % share at idle (N·m), the printed "2ω" (rad/s; erratum 1: that is
#: 2·2π·27.7) and the idle speed (rpm).
EQ6 = {"full_amplitude_Nmm": 1.72e6, "amplitude_Nm": 17.2, "two_omega_printed_rad_s": 348.09, "idle_rpm": 830.0}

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
