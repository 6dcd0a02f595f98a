"""Superposition (issue 34's acceptance): on every shipped vehicle MuJoCo's time domain with every order at once
matches the frequency domain's orders one by one within 0.05 dB for each order and axis, where the linear model
holds: small forces (mN·m) on the paper-drive vehicles, and on the engine models their own amplitude for every component
within 20 dB of its axis's largest (smaller ones depart by MuJoCo's geometric nonlinearity, which the idle reports:
at 1 % of the amplitude they match too)."""

from pathlib import Path

import numpy as np
import pytest

from suv_mj.analyses.context import AnalysisContext
from suv_mj.dynamics import order_run, orders, spectrum
from suv_mj.model import Override, loads

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted(ROOT.glob("models/*.toml")) + sorted(ROOT.glob("models/examples/*.toml"))
SHIPPED = [p for p in SHIPPED if "calibration" not in p.name]
ORDERS = np.arange(1, 13) / 2  # 0.5 … 6


def _steady(text: str) -> str:
    """An engine file without its cyclic irregularity: the steady idle the frequency domain describes."""
    start = text.index("[excitation.speed]")
    return text[:start] + text[text.index("\n[", start + 1) + 1:]


def _with_components(text: str, model) -> str:
    """A paper-drive file with small harmonic components (2-10 mN·m or mN) of every order on its drive and two more
    coordinates of the drive's body, random phases (its amplitude, if any, dropped: the components are the drive).
    At 0.2-1 N·m the compact car's tendons already mix the orders (its 0.5th order's response, near the powertrain's
    5.8 Hz lateral mode, puts 1.1 dB into its 1st in x: the quadratic terms of the spatial tendons' lengths)."""
    body = model.structure.drive.rpartition(".")[0]
    coords = [model.structure.drive] + [c for c in model.structure.coordinates
                                        if c.startswith(body + ".") and c != model.structure.drive][:2]
    rng = np.random.default_rng(7)
    lines = []
    for j, c in enumerate(coords):
        unit = "N" if c.rpartition(".")[2] in ("x", "y", "z") else "N*m"
        for k in (ORDERS if j == 0 else (1.0, 2.0, 3.0)):
            lines += [f"[excitation.components.c{j}_{int(2 * k)}]", f'coordinate = "{c}"',
                      f'order = {{ value = "{k:g}", source = "t" }}',
                      f'amplitude = {{ value = "{rng.uniform(2.0, 10.0):.3f} m{unit}", source = "t" }}',
                      f'phase = {{ value = "{rng.uniform(0, 360):.1f} deg", source = "t" }}', ""]
    out = "\n".join(line for line in text.splitlines() if not line.startswith("amplitude = "))
    # 48 steps a period of the 6th order: at the default 24, RK4's truncation leaves up to 0.1 dB on components
    # 60-75 dB below their axis's largest (the SUV's seat y at orders 3.5-6), within 0.02 dB at 48
    out = out.replace("\n[excitation]\n", '\n[excitation]\nsteps_per_order_period = { value = "48", source = "t" }\n', 1)
    return out.replace("[seat]", "\n".join(lines) + "\n[seat]", 1)


def _departure(model):
    """(time-domain orders, frequency-domain orders), (K, 3) complex m/s², of a short steady run; the frequency
    domain of the system MuJoCo integrates: on a model with realised mounts, their networks' (their fit to the
    maker's data is issue 35's test), so that the comparison is of superposition alone."""
    from suv_mj.dynamics.mjcf import coordinate_columns

    ctx = AnalysisContext(model)
    run = order_run.run_orders(model, context=ctx, window_cycles=4, min_windows=2)
    seat = model.structure.point_jacobian(model.seat.body, model.seat.point)
    system = ctx.time_domain_system
    if len(system.M) != len(seat[0]):  # the nodes do not move the seat
        rows = np.zeros((3, len(system.M)))
        rows[:, coordinate_columns(ctx.mj_model, model)] = seat
        seat = rows
    fd = orders.order_drive(model, system).response(system, outputs=seat)
    return run.seat_orders, fd


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_order_and_axis_of_the_time_domain_is_the_frequency_domains_superposition(path):
    text = path.read_text()
    model = loads(text, str(path), folder=path.parent)
    if model.excitation.engine is None:
        model = loads(_with_components(text, model), str(path), folder=path.parent)
        td, fd = _departure(model)
        err = spectrum.db_ratio(td, fd)
        assert np.max(np.abs(err)) < 0.05, np.round(err, 3)
        return
    steady = loads(_steady(text), str(path), folder=path.parent)
    td, fd = _departure(steady)
    err = spectrum.db_ratio(td, fd)
    level = spectrum.level_db(fd, 1.0)
    near = level >= level.max(axis=0) - 20.0  # within 20 dB of each axis's largest order
    assert near.sum() >= 3
    assert np.max(np.abs(err[near])) < 0.05, np.round(err, 3)
    if path.stem == "suv_full_idle":  # the rest departs by the geometric nonlinearity: gone at 1 % of the amplitude
        assert np.max(np.abs(err[~near])) > 0.05
        small = steady.with_overrides([Override("scale", k, 0.01) for k in (
            "excitation.fraction", "excitation.engine.reciprocating_mass", "excitation.engine.rotating_mass")])
        td, fd = _departure(small)
        level = spectrum.level_db(fd, 1.0)
        near = level >= level.max(axis=0) - 40.0
        assert np.max(np.abs(spectrum.db_ratio(td, fd)[near])) < 0.05
