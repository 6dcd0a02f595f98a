"""Integrator and time-step study: time-domain seat level vs the exact frequency-domain level.

    uv run python scripts/integrator_study.py

For each MuJoCo integrator and steps per excitation period, runs the idle simulation from rest to
convergence and prints the level error against the linear (frequency-domain) level and the wall time.
"""

from __future__ import annotations

import time

from suv_mj import linear, mjcf, simulate
from suv_mj.model import Override, load


def main() -> None:
    base = load()
    exact, _ = linear.seat_level(base)
    print(f"frequency-domain level: {exact:.4f} dB")
    print(f"{'integrator':14s} {'steps/period':>12s} {'dt ms':>7s} {'level dB':>9s} {'error dB':>9s} {'wall s':>7s}")
    for integrator in ("RK4", "implicitfast", "implicit", "Euler"):
        for spp in (12, 18, 24, 36, 72, 144):
            m = base.with_overrides([Override("set", "solver.integrator", integrator),
                                     Override("set", "solver.steps_per_period", spp)])
            mjm = mjcf.compile_model(m)
            t0 = time.perf_counter()
            try:
                run = simulate.idle(m, mjm)
                level, note = f"{run.level_db:9.4f}", f"{run.level_db - exact:+9.4f}"
            except simulate.DivergedError:
                level, note = f"{'diverged':>9s}", ""
            wall = time.perf_counter() - t0
            print(f"{integrator:14s} {spp:12d} {1e3 * m.solver.max_duration * 0 + 1e3 / (27.7 * spp):7.3f} "
                  f"{level} {note} {wall:7.3f}")


if __name__ == "__main__":
    main()
