"""The README's performance table, rendered from ``reports/bench.json`` (written by ``scripts/bench.py``).

Nothing in that table is typed by hand: every timing comes from the benchmark file, every ratio names both
sides' settings, and the accuracy claims beside the timings (the coarsest steps per period within 0.1 dB, the
agreement of the fast paths) are recomputed by the tests with the functions here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..model import Model, Override
from ..util.numbers import fixed

__all__ = ["BENCH_PATH", "DURATIONS", "DURATION_BEGIN", "DURATION_END", "FAST_PATH_TOLERANCE_DB", "README_BEGIN",
           "README_END", "STEPS_PER_PERIOD_CANDIDATES", "STEPS_PER_PERIOD_TOLERANCE_DB", "durations",
           "fast_path_agreement", "load", "readme_block", "refresh_readme", "render", "steps_per_period_error"]

#: The benchmark file, relative to the repository root.
BENCH_PATH = Path("reports") / "bench.json"
README_BEGIN = "<!-- bench:begin -->"  #: README.md markers around the generated performance block
README_END = "<!-- bench:end -->"
#: README.md markers around the Calibration section's sentence on how long the calibration commands take.
DURATION_BEGIN, DURATION_END = "<!-- calibration-time:begin -->", "<!-- calibration-time:end -->"
#: The bench groups whose duration that sentence states, and the command each times.
DURATIONS = {"calibration": "`suv-mj calibrate --no-feasibility`", "pareto": "`suv-mj calibrate --pareto`"}
#: Steps per period tried, coarsest first, for the coarsest RK4 step that keeps the idle level within tolerance.
STEPS_PER_PERIOD_CANDIDATES = (8, 10, 12, 18, 24, 36)
STEPS_PER_PERIOD_TOLERANCE_DB = 0.1  #: dB
#: How close each fast path's seat level is to its reference path (dB); the tests hold the paths to these.
FAST_PATH_TOLERANCE_DB = {
    "parametric path vs full path (regenerate, compile, linearise)": 1e-3,
    "one rollout from steady states vs each run from rest": 0.05,
    "converged level from the steady state vs from rest": 0.05,
}


def steps_per_period_error(model: Model, steps_per_period: int, duration: float = 10.0) -> float:
    """Seat level (dB) of ``duration`` s of MuJoCo RK4 from rest at ``steps_per_period`` minus the linear level.

    The level is that of the last whole second of periods (the start-up transient has decayed by then); the
    reference is the frequency-domain level of the same model (:func:`suv_mj.dynamics.linear.seat_level`).
    """
    import mujoco

    from ..dynamics import linear, mjcf, simulate, spectrum
    from ..model.excitation import gas_torque_amplitude

    fd_db = linear.seat_level(model)[0]
    m = model.with_overrides([Override("set", "solver.steps_per_period", steps_per_period)])
    mjm = mjcf.compile_model(m)
    f = model.excitation.frequency
    n = int(round(duration / mjm.opt.timestep))
    ctrl = simulate.zoh_samples(gas_torque_amplitude(model.excitation), f, mjm.opt.timestep, 0, n)
    data = mujoco.MjData(mjm)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(mjm, spec))
    mujoco.mj_getState(mjm, data, x0, spec)
    _, sens = simulate.rollout(mjm, data, x0, ctrl)
    periods = int(f)
    a = sens[-periods * steps_per_period:, mjm.sensor(mjcf.SEAT_ACCEL).adr[0] + 2]
    return float(spectrum.level_db(spectrum.harmonic(a, periods), model.seat.level_reference) - fd_db)


def fast_path_agreement(model: Model, designs: int = 5, seed: int = 0) -> dict[str, float]:
    """Largest |level difference| (dB) between each fast path and its reference, on ``designs`` random designs.

    Keys are those of :data:`FAST_PATH_TOLERANCE_DB`. The designs scale Table 4's eight variables by factors in
    0.5–2 (fixed seed).
    """
    import copy

    from ..analyses.context import AnalysisContext
    from ..dynamics import linear, mjcf, simulate
    from ..model.excitation import gas_torque_amplitude
    from ..dynamics.parametric import ParametricSystem

    keys = tuple(d.key for d in model.design)  # Table 4's eight, as the paper's model file declares them
    ps = ParametricSystem.build(model)
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.5, 2.0, (designs, len(keys))) * np.array([ps.present[k] for k in keys])
    fast = ps.seat_levels(keys, X)
    variants = [model.with_overrides([Override("set", k, x) for k, x in zip(keys, row)]) for row in X]
    full = np.array([linear.seat_level(v)[0] for v in variants])
    base = mjcf.compile_model(model)
    mjms, systems = [], []
    for row, v in zip(X, variants):
        m = copy.copy(base)
        mjcf.patch_model(m, v)
        mjms.append(m)
        systems.append(ps.system(dict(zip(keys, row))))
    amp = gas_torque_amplitude(model.excitation)
    batch = np.array([b.level_db for b in simulate.batch_levels(model, mjms, systems, amp)])
    rest = np.array([simulate.idle(v, context=AnalysisContext(v, s, m)).level_db
                     for v, m, s in zip(variants, mjms, systems)])
    ctx0 = AnalysisContext(model, ps.base)
    steady = simulate.harmonic_run(model, mjcf.compile_model(model), amp, min_windows=2, window_periods=4,
                                   initial=simulate.steady_state(model, amp, context=ctx0)).level_db
    from_rest = simulate.idle(model, context=ctx0).level_db
    keys = list(FAST_PATH_TOLERANCE_DB)
    return {keys[0]: float(np.max(np.abs(fast - full))), keys[1]: float(np.max(np.abs(batch - rest))),
            keys[2]: float(abs(steady - from_rest))}


def load(path: str | Path = BENCH_PATH) -> dict:
    """The benchmark file (``scripts/bench.py`` writes it)."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


def _time(s: float) -> str:
    if s >= 1.0:
        return f"{fixed(s)} s"
    if s >= 0.01:
        return f"{fixed(1e3 * s, 0)} ms"
    return f"{1e3 * s:.2g} ms"


def _target(row: dict, ratio: float | None) -> str:
    if "target_ratio" in row:
        return f"≤ {row['target_ratio']:g}× {'✓' if ratio is not None and ratio <= row['target_ratio'] else '✗'}"
    if "target_s" in row:
        return f"≤ {_time(row['target_s'])} {'✓' if row['median_s'] <= row['target_s'] else '✗'}"
    return ""


def render(data: dict) -> str:
    """The README's performance block (markdown) from the benchmark file's contents ``data``."""
    lines = []
    for name, bench in data["benches"].items():
        m = bench["machine"]
        versions = ", ".join(f"{k} {v}" for k, v in bench["versions"].items() if k != "suv-mj")
        lines += [f"**{name}**: {bench['doc']}", "",
                  f"Measured {bench['date'][:10]} by `uv run python scripts/bench.py --only {name}` on {m['cpus']} "
                  f"CPUs ({m['processor'] or m['machine']}), Python {m['python']}, {versions}.", "",
                  "| benchmark | median of runs | vs baseline | target |", "|---|---|---|---|"]
        times = {r["name"]: r["median_s"] for r in bench["rows"]}
        for r in bench["rows"]:
            note = ", ".join(f"{k.replace('_', ' ')} {v:d}" if isinstance(v, int)  # a count whole: "passed 1575"
                             else f"{k.replace('_', ' ')} {v:.3g}" for k, v in r.get("extra", {}).items()
                             if isinstance(v, (int, float)) and not isinstance(v, bool))
            median = f"{_time(r['median_s'])} ({r['runs']})" + (f"; {note}" if note else "")
            ratio = r["median_s"] / times[r["baseline"]] if r.get("baseline") else None
            vs = f"{ratio:.2g}× {r['baseline']}" if ratio is not None else ""
            lines.append(f"| {r['name']} | {median} | {vs} | {_target(r, ratio)} |")
        for claim in bench.get("claims", []):
            lines += ["", claim]
        lines.append("")
    return "\n".join(lines).strip() + "\n"


def durations(data: dict) -> str:
    """The Calibration section's sentence: how long each command of :data:`DURATIONS` took in its bench group."""
    parts = []
    for name, command in DURATIONS.items():
        bench = data["benches"].get(name)
        if bench is None:
            parts.append(f"{command}: not measured yet (`uv run python scripts/bench.py --only {name}`)")
            continue
        row = bench["rows"][0]
        parts.append(f"{command} took {fixed(row['median_s'] / 60, 1)} min ({row['name']}; measured "
                     f"{bench['date'][:10]} on {bench['machine']['cpus']} CPUs, the `{name}` group of the performance "
                     "table)")
    return "Duration: " + "; ".join(parts) + "."


def readme_block(text: str, where: str = "README.md") -> str:
    """The current content between :data:`README_BEGIN` and :data:`README_END` in ``text`` (stripped).

    Parameters
    ----------
    text : str
        The README's text.
    where : str
        Names the file in the error message (:class:`suv_mj.util.blocks.BlockError` if the markers are missing).
    """
    from ..util.blocks import read_block

    return read_block(text, where, markers=(README_BEGIN, README_END))


def refresh_readme(path: str | Path, data: dict) -> bool:
    """Rewrite the performance block of the README at ``path`` from ``data``, and the Calibration section's
    durations (:func:`durations`) where the README has their markers (atomically); True if either changed.

    Parameters
    ----------
    path : str or Path
        The README (it must hold the markers).
    data : dict
        The benchmark file's contents.
    """
    from ..util.blocks import refresh_block

    changed = refresh_block(path, render(data), markers=(README_BEGIN, README_END))
    if DURATION_BEGIN in Path(path).read_text(encoding="utf-8"):
        changed = refresh_block(path, durations(data), markers=(DURATION_BEGIN, DURATION_END)) or changed
    return changed
