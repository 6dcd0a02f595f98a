"""Mount realisations on the shipped vehicle: accuracy, integrator, time step and cost (issue 35, phase 1).

    uv run python scripts/mount_study.py            # printed
    uv run python scripts/mount_study.py --write    # also write reports/mount_study.json

Phase 1's study, kept as it was measured: it gives every connector group of kind ``mount`` a characteristic by
editing the generated MJCF (a model file now declares them itself, docs/model-file.md, and
``scripts/bench.py --only mounts`` measures the same through it): each instance's tendon is replaced by

- ``hydro``: the fitted network of a hydromount-shaped data sheet (loss peak 56° near 8 Hz), scaled so that its
  storage stiffness at the idle frequency is the group's constant stiffness;
- ``progressive``: a force–deflection curve with the group's stiffness to ±2 mm, twice it to ±5 mm, four times
  beyond, snubbers (10× the rate) at ±8 mm.

It reports the fit, the time-domain seat level of a 10 s idle against the exact frequency domain with K*(ω) of the
network (:mod:`suv_mj.dynamics.frequency_dependent`), for RK4, implicitfast and Euler at several steps per period,
and the wall time of the 10 s idle against the linear model's in the same process (medians of 5).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from lxml import etree

from suv_mj.dynamics import frequency_dependent as fd
from suv_mj.dynamics import linear, mjcf, simulate, spectrum
from suv_mj.dynamics.connector_mjcf import force_curve_elements, network_elements
from suv_mj.dynamics.realisation import fit_network
from suv_mj.model import GROUND, load
from suv_mj.model.characteristics import ForceCurve, StiffnessTable
from suv_mj.model.excitation import gas_torque_amplitude
from suv_mj.model.hydromount import Hydromount

ROWS = np.concatenate([np.arange(2.0, 60.0, 0.5), np.arange(60.0, 101.0, 2.0)])
SHAPE = Hydromount(rubber_stiffness=2.0e5, rubber_damping=100.0, chamber_stiffness=3.4e5, bellows_stiffness=4.0e3,
                   fluid_mass=80.0, track_damping=4000.0)
DURATION = 10.0


def hydro_table(k: float, f_idle: float) -> StiffnessTable:
    """The shape's data sheet scaled to storage stiffness ``k`` (N/m) at ``f_idle``."""
    shape = SHAPE.complex_stiffness(ROWS)
    return StiffnessTable.from_complex(ROWS, shape * k / SHAPE.complex_stiffness(f_idle).real)


def progressive_curve(k: float) -> ForceCurve:
    x = np.array([-0.008, -0.005, -0.002, 0.0, 0.002, 0.005, 0.008])
    F = np.array([-4 * 0.003 - 2 * 0.003 - 0.002, -2 * 0.003 - 0.002, -0.002, 0.0, 0.002, 0.002 + 2 * 0.003,
                  0.002 + 2 * 0.003 + 4 * 0.003]) * k
    return ForceCurve(x, F, compression_gap=0.008, compression_rate=10 * k, tension_gap=0.008, tension_rate=10 * k)


def augmented(model, kind: str, dt: float):
    """The shipped MJCF with every mount instance replaced (module docstring): (MjModel, {group: characteristic})."""
    root = etree.fromstring(mjcf.generate(model).encode())
    world = root.find("worldbody")
    elements = {GROUND: world, **{b: root.find(f".//body[@name='{b}']") for b in model.bodies}}
    origins = {GROUND: np.zeros(3), **{b: model.bodies[b].com for b in model.bodies}}
    tendon = root.find("tendon")
    used = {}
    for c in model.connectors:
        if c.kind != "mount":
            continue
        if kind == "hydro":
            used[c.key] = table = hydro_table(c.stiffness, model.excitation.frequency)
            network = fit_network(table, dt).network
        else:
            used[c.key] = curve = progressive_curve(c.stiffness)
        for i, (p, e) in enumerate(zip(c.points, c.directions)):
            name = f"{c.key}.{i}"
            tendon.remove(tendon.find(f"spatial[@name='{name}']"))
            for end in ("a", "b"):
                site = root.find(f".//site[@name='{name}.{end}']")
                site.getparent().remove(site)
            args = (tendon, elements, origins, name, c.body_a, c.body_b, p, e, model.solver.connector_length)
            if kind == "hydro":
                network_elements(*args, network)
            else:
                force_curve_elements(*args, curve, c.damping)
    mjm = mujoco.MjModel.from_xml_string(etree.tostring(root, encoding="unicode"))
    mjm.opt.timestep = dt
    return mjm, used


def run(model, mjm, spp: int, integrator: str, amplitude: float) -> tuple[float, float]:
    """(seat level dB of the last 28-period window of a 10 s idle from rest, wall s), at ``spp`` steps per period."""
    f = model.excitation.frequency
    dt = 1.0 / (f * spp)
    mjm.opt.timestep = dt
    mjm.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    n = int(round(DURATION * f)) * spp
    data = mujoco.MjData(mjm)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(mjm, spec))
    mujoco.mj_getState(mjm, data, state, spec)
    ctrl = simulate.zoh_samples(amplitude, f, dt, 0, n)
    t0 = time.perf_counter()
    _, sens = simulate.rollout(mjm, data, state, ctrl)
    wall = time.perf_counter() - t0
    a = sens[-28 * spp:, mjm.sensor(mjcf.SEAT_ACCEL).adr[0] + 2]
    amplitude = spectrum.harmonic(a, 28) if np.all(np.isfinite(a)) else 0j
    bad = sum(int(data.warning[w].number) for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                                                     mujoco.mjtWarning.mjWARN_BADQPOS))
    if bad or amplitude == 0:  # MuJoCo reset an unstable state, or it went non-finite
        return math.nan, wall
    return spectrum.level_db(amplitude, model.seat.level_reference), wall


def exact_level(model, sys_, groups, amplitude: float) -> float:
    """The frequency-domain seat level with each group's K*(ω) exactly."""
    f = model.excitation.frequency
    Z = fd.frequency_dependent_stiffness(sys_.M, sys_.K, sys_.C, f, groups)
    q = np.linalg.solve(Z, sys_.B * amplitude)
    return spectrum.level_db(-(2 * np.pi * f) ** 2 * (sys_.Jz_seat @ q), model.seat.level_reference)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="write reports/mount_study.json")
    args = p.parse_args(argv)
    model = load()
    f, spp0 = model.excitation.frequency, model.solver.steps_per_period
    dt0 = 1.0 / (f * spp0)
    amp = gas_torque_amplitude(model.excitation)
    sys_ = linear.linearize(model)
    out = {"model": Path(model.source).name, "idle_hz": f, "duration_s": DURATION}

    mj_hydro, tables = augmented(model, "hydro", dt0)
    fits = {key: fit_network(t, dt0) for key, t in tables.items()}
    out["fits"] = {key: {"nodes": r.branches, "magnitude_error": r.magnitude_error,
                         "loss_angle_error_deg": r.loss_angle_error, "seconds": r.seconds} for key, r in fits.items()}
    for key, r in fits.items():
        print(f"fit {key}: {r.table()}, {r.seconds:.2f} s")
    connectors = {c.key: c for c in model.connectors}
    groups = tuple(fd.ConnectorGroup(fd.unit_matrix([sys_.connector_rows[f"{key}.{i}"]
                                                     for i in range(connectors[key].count)]),
                                     connectors[key].stiffness, connectors[key].damping, fits[key].network)
                   for key in fits)
    exact_net = exact_level(model, sys_, groups, amp)
    exact_table = exact_level(model, sys_, tuple(fd.ConnectorGroup(g.unit, g.stiffness, g.damping, tables[k])
                                                 for g, k in zip(groups, fits)), amp)
    linear_db, _ = linear.seat_level(model, sys_)
    print(f"frequency domain: linear {linear_db:.4f} dB, hydro (table) {exact_table:.4f} dB, "
          f"hydro (network) {exact_net:.4f} dB")
    out["frequency_domain_db"] = {"linear": linear_db, "hydro_table": exact_table, "hydro_network": exact_net}
    sys_h = linear.linearize(model, mj_model=mj_hydro)
    lam = linear.fastest_decay_or_oscillation(sys_h)
    out["hydro_fastest_lambda_dt"] = lam * dt0
    print(f"hydro vehicle: nv {mj_hydro.nv} (linear {sys_.M.shape[0]}), fastest |λ|·dt = {lam * dt0:.3f} at "
          f"{spp0} steps/period (RK4 stable to 2.8)")

    rows = []
    for integrator, spp in (("RK4", 12), ("RK4", 24), ("RK4", 36), ("RK4", 72), ("implicitfast", 36),
                            ("implicitfast", 72), ("Euler", 36), ("Euler", 144)):
        level, wall = run(model, mj_hydro, spp, integrator, amp)
        error = None if math.isnan(level) else level - exact_net
        rows.append({"integrator": integrator, "steps_per_period": spp, "error_db": error, "wall_s": wall})
        text = "diverged (the nodes were made for 36)" if error is None else f"error {error:+.4f} dB"
        print(f"  {integrator:12s} {spp:4d} steps/period: {text} vs the network's frequency domain, "
              f"{wall:.3f} s for {DURATION:g} s")
    out["hydro_integrators"] = rows

    mj_lin = mjcf.compile_model(model)
    mj_prog, _ = augmented(model, "progressive", dt0)
    walls = {"linear": [], "hydro": [], "progressive": []}
    levels = {}
    for _ in range(5):
        for name, mjm in (("linear", mj_lin), ("hydro", mj_hydro), ("progressive", mj_prog)):
            levels[name], wall = run(model, mjm, spp0, "RK4", amp)
            walls[name].append(wall)
    med = {k: statistics.median(v) for k, v in walls.items()}
    out["cost_10s_idle"] = {k: {"median_s": med[k], "ratio": med[k] / med["linear"]} for k in med}
    out["levels_db"] = levels
    for k in med:
        print(f"10 s idle, RK4 {spp0} steps/period, {k:11s}: {med[k]:.4f} s median of 5 ({med[k] / med['linear']:.2f}× "
              f"linear), seat {levels[k]:.4f} dB")
    print(f"progressive at 1× drive vs linear frequency domain: {levels['progressive'] - linear_db:+.4f} dB "
          "(deflections stay in the linear ±2 mm)")
    out["progressive_vs_linear_db"] = levels["progressive"] - linear_db
    if args.write:
        path = Path(__file__).resolve().parent.parent / "reports" / "mount_study.json"
        path.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
