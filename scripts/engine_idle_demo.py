"""The paper's SUV idling on a whole engine: every order of its wrench, the seat in three axes in both domains, the
ISO 2631-1 values, and how far MuJoCo's time domain departs from superposition at the engine's own amplitude.

    uv run python scripts/engine_idle_demo.py [--json]

The engine: the paper's eq. 6 cylinder (A, r, l), an inline four firing 1-3-4-2 on a crank along −y (so that its
reaction is the paper's +M_t on the pitch), with assumed masses, a Wiebe burn and one cylinder 4 % weak and another
2° late (the half orders). Every assumed number is marked below; none is the paper's. The paper's 1 % (eq. 6: the
share of the gas torque that excites vibration) scales the gas torque's reaction (``gas_share``), not the inertia
forces and torques. The time domain runs at 72 steps a 27.7 Hz period (24 a period of the sixth order) from the
frequency domain's steady state, over whole engine cycles; "departure" is its level less the frequency domain's.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

# assumed: a 2.0–2.2 L common-rail diesel at idle (the paper gives only A, r, l and P)
PITCH = 0.093  # m between bores (assumed: 85.4 mm bore + a 7.6 mm bridge)
RECIPROCATING = 1.1  # kg a cylinder (assumed: piston, pin, rings, rod small end of a passenger-car diesel)
ROTATING = 1.4  # kg a throw at the crank radius (assumed: big end and crank pin), fully counterweighted
BURN = dict(compression_ratio=16.5, intake_pressure=1.0e5, exhaust_pressure=1.1e5, heat_release=220.0,
            start=math.radians(-3.0), duration=math.radians(45.0))  # assumed: ≈ 2 bar IMEP at idle
VARIATION = dict(pressure_scale=(1.0, 0.96, 1.0, 1.0), phase_offset=(0.0, 0.0, math.radians(2.0), 0.0))  # assumed
SHARE = 0.01  # paper eq. 6: 1 % of the gas torque excites vibration at idle (the reaction's share)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    from suv_mj.analyses import iso2631
    from suv_mj.analyses.context import AnalysisContext
    from suv_mj.dynamics import drive, spectrum
    from suv_mj.model import Override, load
    from suv_mj.model.combustion import WiebeCombustion, imep
    from suv_mj.model.crank import engine_orders, eq6_comparison, inline_engine
    from suv_mj.model.engine import BalanceShaft

    model = load().with_overrides([Override("set", "solver.steps_per_period", 72)])
    ex = model.excitation
    ctx = AnalysisContext(model)
    sys_, mjm = ctx.system, ctx.mj_model
    pt = model.bodies["powertrain"]
    area, r, rod = ex.piston_area, ex.crank_radius, ex.rod_length
    speed = 2 * math.pi * ex.frequency / ex.order  # the crank speed whose second order is the model's 27.7 Hz
    curve = WiebeCombustion(**BURN).pressure_curve(area, r, rod)
    out = {"eq6": eq6_comparison(ex.pressure, area, r, rod).to_dict(), "imep_bar": imep(curve, area, r, rod) / 1e5,
           "peak_pressure_bar": curve.peak / 1e5, "cases": {}}
    for name, shafts in (("balance shaft (2nd order, all)", (BalanceShaft(2, 1.0),)), ("no balance shaft", ())):
        engine = inline_engine(4, (1, 3, 4, 2), area, r, rod, pitch=PITCH, crank_centre=tuple(pt.com),
                               crank_axis=(0, -1, 0), cylinder_axis=(0, 0, 1), reciprocating_mass=RECIPROCATING,
                               rotating_mass=ROTATING, balance_shafts=shafts, gas_share=SHARE, **VARIATION)
        o = engine_orders(engine, curve, speed, max_order=6)
        force, moment = o.force, o.moment_about(pt.com)
        seat = model.seat
        jac = drive.point_jacobian(sys_, model.bodies[seat.body].com, seat.body, seat.point)
        fd = drive.order_response(sys_, o.frequency_hz, force, moment, "powertrain", jac)
        dt = mjm.opt.timestep
        cycle = int(round(4 * math.pi / speed / dt))
        warm, window = 1, 12
        n = (warm + window) * cycle
        u = drive.hold_corrected(o.frequency_hz, np.hstack([force, moment]), dt, 0, n)
        start = drive.steady_start(sys_, o.frequency_hz, force, moment, "powertrain")
        _, sens = drive.rollout_wrench(mjm, start, drive.xfrc_controls(mjm, "powertrain", u[:, :3], u[:, 3:]))
        td = drive.seat_orders(mjm, sens[warm * cycle:], 2 * o.order * window)
        adr = mjm.sensor("seat.accel").adr[0]
        accel = sens[warm * cycle:, adr:adr + 3]
        ref = model.seat.level_reference
        sv = iso2631.seat_vibration(accel, dt, method="periodic")
        ls = spectrum.linear_spectrum(accel, dt, segment=6 * cycle)  # 0.87 s Hann segments, 50 % overlap: 3 averages
        case = {"orders": o.order.tolist(),
                "gas_torque_nm": np.abs(o.gas_torque).tolist(), "inertia_torque_nm": np.abs(o.inertia_torque).tolist(),
                "force_z_n": np.abs(o.force[:, 2]).tolist(), "roll_moment_nm": np.abs(o.moment[:, 0]).tolist(),
                "seat_fd_db": spectrum.level_db(fd, ref).tolist(), "seat_td_db": spectrum.level_db(td, ref).tolist(),
                "departure_db": spectrum.db_ratio(td, fd).tolist(),
                "spectrum_db": order_table(ls, o.frequency_hz, ref),
                "overall_rms_m_s2": spectrum.rms(accel).tolist(), **sv.to_dict()}
        out["cases"][name] = case
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    e = out["eq6"]
    print(f"eq. 6: 2PAr^2/l = {e['eq6_nm']:.1f} N*m; eq. 5's kinematics {e['approximate_nm']:.1f}; exact "
          f"{e['exact_nm']:.1f} ({e['difference_db']:+.3f} dB), and a 4th order of {e['fourth_order_nm']:.1f} N*m")
    print(f"Wiebe burn: IMEP {out['imep_bar']:.2f} bar, peak {out['peak_pressure_bar']:.1f} bar")
    for name, c in out["cases"].items():
        print(f"\n{name}, gas share {SHARE:g}: order, |gas torque| (whole), |inertia torque|, |F_z|, |M_x|; seat dB "
              "re 1 um/s^2 x/y/z, frequency domain; time-domain departure x/y/z (dB)")
        for k, order in enumerate(c["orders"]):
            fd = "/".join(f"{v:6.1f}" for v in c["seat_fd_db"][k])
            dep = "/".join(f"{v:+.3f}" for v in c["departure_db"][k])
            print(f"  {order:4.1f} {c['gas_torque_nm'][k]:8.1f} {c['inertia_torque_nm'][k]:7.1f} "
                  f"{c['force_z_n'][k]:7.1f} {c['roll_moment_nm'][k]:6.1f}   {fd}   {dep}")
        aw = c["weighted_rms_m_s2"]
        print(f"  a_w x/y/z {aw['x']:.2e}/{aw['y']:.2e}/{aw['z']:.2e} m/s^2, a_v ({c['factors']}) "
              f"{c['vibration_total_value_m_s2']:.2e}, overall rms z {c['overall_rms_m_s2'][2]:.2e} m/s^2")
    return 0


def order_table(ls, freqs, ref):
    from suv_mj.dynamics import spectrum

    return spectrum.order_levels(ls, freqs, ref).tolist()


if __name__ == "__main__":
    sys.exit(main())
