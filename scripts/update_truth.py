"""Known-truth tests of ``suv-mj update`` on three vehicles: the factors recovered, and the coverage of the 95 % intervals.

    uv run python scripts/update_truth.py                      # run (or resume) and print the README block
    uv run python scripts/update_truth.py --write              # ... and write it into README.md and reports/
    uv run python scripts/update_truth.py --seeds 20 --workers 2

Each vehicle's model is perturbed by known factors (``TRUTHS``), the virtual hammer (lab/hammer: MuJoCo, 3 ms pulses
at the driver seat, H1 FRFs) tests the perturbed model, its FRFs go through UFF and the EMA path, and the
unperturbed model is updated against them (``calibration.known_truth``). Once without noise (one hit), then for
each of ``--seeds`` seeds at 0.5 % and 2 % measurement noise (four hits averaged). A variable counts toward the
coverage where the update labelled it identified or weakly identified (a variable not identified is held at its
prior and has no interval); the coverage is the share of those (seed, variable) pairs whose truth lies inside the
reported 95 % interval. Every result is a line of ``<out>/results.jsonl`` as it completes: a run that is stopped
resumes where it was. ``--write`` puts the table between the README's update-truth markers and the figures into
``reports/update_truth.json``; every number there is computed here.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small matrices: one BLAS thread a process (see README)


BEGIN, END = "<!-- update-truth:begin -->", "<!-- update-truth:end -->"
ROOT = Path(__file__).resolve().parent.parent
README, REPORT = ROOT / "README.md", ROOT / "reports" / "update_truth.json"
#: vehicle (model file) → the factors its test vehicle differs by.
TRUTHS = {
    "models/suv_idle.toml": {"powertrain.engine_mount.stiffness": 1.15, "radiator.bushing.stiffness": 0.88,
                             "suspension.front.stiffness": 1.2},
    "models/examples/compact_3cyl.toml": {"cooling_module.bushing_lower.stiffness": 0.9,
                                          "powertrain.torque_rod.stiffness": 1.15,
                                          "joints.b_pillar.ry.stiffness": 1.1},
    "models/tests/pickup_ladder_frame.toml": {"cab.mount.stiffness": 1.12, "powertrain.front_mount.stiffness": 0.9,
                                              "suspension.rear.stiffness": 1.1, "joints.frame_2.rx.stiffness": 0.92},
}
NOISES = (0.005, 0.02)


def one(job: tuple) -> dict:
    """One known-truth test: (vehicle, noise, seed) → its recovery as a JSON-ready dict."""
    from suv_mj.calibration import known_truth as kt
    from suv_mj.model import load

    vehicle, noise, seed = job
    t0 = time.perf_counter()
    model = load(ROOT / vehicle)
    factors = TRUTHS[vehicle]
    test = kt.hammer_truth(model, factors, noise=noise, seed=seed)
    rec = kt.recover(model, test, factors)
    return {"vehicle": vehicle, "noise": noise, "seed": seed, **rec.to_dict(), "test_modes": len(test.modes),
            "wall_s": time.perf_counter() - t0}


def run(out: Path, seeds: int, workers: int) -> list[dict]:
    """Every job not yet in ``out/results.jsonl``, on ``workers`` processes; all the results."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.jsonl"
    done = [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []
    have = {(d["vehicle"], d["noise"], d["seed"]) for d in done}
    jobs = [(v, 0.0, 0) for v in TRUTHS] + [(v, n, s) for n in NOISES for v in TRUTHS for s in range(seeds)]
    todo = [j for j in jobs if j not in have]
    print(f"{len(jobs) - len(todo)} of {len(jobs)} known-truth tests done; {len(todo)} to run", file=sys.stderr)
    if todo:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers) as pool, open(path, "a", encoding="utf-8") as fh:
            for k, res in enumerate(pool.map(one, todo), 1):
                fh.write(json.dumps(res) + "\n")
                fh.flush()
                done.append(res)
                print(f"[{k}/{len(todo)}] {Path(res['vehicle']).stem} noise {100 * res['noise']:g} % seed "
                      f"{res['seed']}: {res['wall_s']:.0f} s", file=sys.stderr, flush=True)
    keep = {(v, n, s) for v, n, s in jobs}
    return [d for d in done if (d["vehicle"], d["noise"], d["seed"]) in keep]


def summary(results: list[dict]) -> dict:
    """Per vehicle: the noise-free errors and labels, and per noise level the coverage and the errors."""
    out = {}
    for vehicle in TRUTHS:
        rows = [r for r in results if r["vehicle"] == vehicle]
        clean = next(r for r in rows if r["noise"] == 0)
        v = {"keys": clean["keys"], "truth": clean["truth"], "noise_free": {
            "ratio": clean["ratio"], "labels": clean["labels"],
            "error_percent": [100 * (r / t - 1) for r, t in zip(clean["ratio"], clean["truth"])]}}
        for noise in NOISES:
            noisy = [r for r in rows if r["noise"] == noise]
            counted = inside = 0
            errors = []
            for r in noisy:
                for lab, ratio, truth, (lo, hi) in zip(r["labels"], r["ratio"], r["truth"], r["interval"]):
                    if lab == "not identified":
                        continue
                    counted += 1
                    inside += lo <= truth <= hi
                    errors.append(100 * (ratio / truth - 1))
            labels = {k: sum(r["labels"][i] != "not identified" for r in noisy) for i, k in enumerate(clean["keys"])}
            v[f"noise_{noise}"] = {"seeds": len(noisy), "counted": counted, "inside": inside,
                                   "coverage_percent": 100 * inside / counted if counted else None,
                                   "largest_error_percent": max(errors, key=abs) if errors else None,
                                   "seen": labels}
        out[vehicle] = v
    return out


def block(s: dict) -> str:
    from suv_mj.util.numbers import fixed, signed

    lines = ["Generated by `uv run python scripts/update_truth.py --write`; do not edit by hand.", "",
             "| vehicle | variable | true factor | noise-free: recovered (label) | 0.5 % noise: seen in | "
             "2 % noise: seen in |", "|---|---|---:|---|---:|---:|"]
    for vehicle, v in s.items():
        for i, k in enumerate(v["keys"]):
            nf = v["noise_free"]
            cells = [f"{fixed(nf['ratio'][i], 4)} ({nf['labels'][i]}, {signed(nf['error_percent'][i], 2)} %)"]
            for noise in NOISES:
                d = v[f"noise_{noise}"]
                cells.append(f"{d['seen'][k]} of {d['seeds']} seeds")
            lines.append(f"| `{Path(vehicle).stem}` | `{k}` | {fixed(v['truth'][i], 3)} | " + " | ".join(cells) + " |")
    lines += ["", "| vehicle | noise | (seed, variable) pairs seen | truth inside the 95 % interval | largest error |",
              "|---|---:|---:|---:|---:|"]
    for vehicle, v in s.items():
        for noise in NOISES:
            d = v[f"noise_{noise}"]
            cov = "" if d["coverage_percent"] is None else f"{d['inside']} ({fixed(d['coverage_percent'], 0)} %)"
            big = "" if d["largest_error_percent"] is None else f"{signed(d['largest_error_percent'], 2)} %"
            lines.append(f"| `{Path(vehicle).stem}` | {fixed(100 * noise, 1)} % | {d['counted']} | {cov} | {big} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="replace the README block and write reports/update_truth.json")
    p.add_argument("--seeds", type=int, default=20, help="noisy tests per vehicle and noise level (default 20)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--out", type=Path, default=ROOT / "runs" / "update_truth", help="results folder (resumable)")
    args = p.parse_args(argv)
    s = summary(run(args.out, args.seeds, args.workers))
    text = block(s)
    print(text)
    if args.write:
        from suv_mj.paper.report import refresh_readme
        from suv_mj.util.io import atomic_write_text

        atomic_write_text(REPORT, json.dumps({"seeds": args.seeds, "noises": list(NOISES), "vehicles": s}, indent=1)
                          + "\n")
        changed = refresh_readme(README, text, markers=(BEGIN, END))
        print(f"README.md {'refreshed' if changed else 'current'}; wrote {REPORT.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
