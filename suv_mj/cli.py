"""The ``suv-mj`` command line: parse, run, print; bad input exits with status 2 and one line on stderr."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

__all__ = ["main"]

class UsageError(Exception):
    """Bad command-line input (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not usage + message
        raise UsageError(message)


def _common() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--model", type=Path, default=None, help="model file (default: models/suv_idle.toml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], type=lambda s: ("set", s),
                   metavar="KEY=VALUE", help="override a value, with its unit: --set radiator.bushing.stiffness='60 N/mm'")
    p.add_argument("--scale", dest="overrides", action="append", type=lambda s: ("scale", s),
                   metavar="KEY=FACTOR", help="multiply a value (a mass scales its inertia too): --scale radiator.mass=1.2")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout, nothing else")
    return p


def _parser() -> argparse.ArgumentParser:
    common = _common()
    p = _Parser(prog="suv-mj", description="13-DOF idle-vibration model of a diesel SUV on MuJoCo")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    idle = sub.add_parser("idle", parents=[common], help="idle run: simulate, FFT at 27.7 Hz, modal cross-check")
    idle.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    idle.add_argument("--no-record", action="store_true", help="skip the Rerun recording")
    ex = sub.add_parser("export-mjcf", parents=[common], help="write the generated MJCF")
    ex.add_argument("--out", type=Path, required=True, help="path of the .xml to write")
    modes = sub.add_parser("modes", parents=[common], help="natural frequencies (MuJoCo, Lagrange) vs Table 3")
    modes.add_argument("--energy", action="store_true",
                       help="add energy shares per mode and modal contributions at the idle frequency")
    frf = sub.add_parser("frf", parents=[common],
                         help="seat acceleration per unit torque, 0.5-50 Hz (CSV + PNG); overrides give a second curve")
    frf.add_argument("--out", type=Path, default=None, help="output folder (default runs/<timestamp>)")
    frf.add_argument("--points", type=int, default=2000, help="number of frequencies (default 2000)")
    return p


def _load(args):
    from .model import load, parse_override

    overrides = [parse_override(op, text) for op, text in args.overrides]
    return load(args.model, overrides)


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _mode_rows(model, sys_=None):
    """Mode table rows (DESIGN.md keys) sorted by frequency, with the Lagrange and paper columns beside them."""
    from . import lagrange, linear, modeid, paper

    sys_ = linear.linearize(model) if sys_ is None else sys_
    md = linear.modes(sys_)
    ids = modeid.identify(model, sys_, md)
    ref = lagrange.natural_frequencies(lagrange.assemble(model))
    rows = []
    for k in np.argsort(md.frequency_hz):
        sim, exp = paper.TABLE3.get(ids[k], (None, None))
        rows.append({"id": ids[k], "frequency_hz": float(md.frequency_hz[k]), "damping_ratio": float(md.damping_ratio[k]),
                     "lagrange_frequency_hz": float(ref[len(rows)]), "paper_simulation_hz": sim,
                     "paper_experiment_hz": exp})
    return rows, sys_, md, ids


def cmd_idle(args) -> int:
    from . import linear, mjcf, record, simulate
    from .excitation import gas_torque_amplitude
    from .io import atomic_write_json, atomic_write_text
    from .runs import RunFolder, package_versions

    model = _load(args)
    folder = RunFolder(args.out)
    if not args.json:
        _progress(f"model {model.source} (digest {model.digest[:12]}); simulating the idle run from rest ...")
    mj_model = mjcf.compile_model(model)
    run = simulate.idle(model, mj_model)
    rows, sys_, _, _ = _mode_rows(model)
    fd_db, fd_amp = linear.seat_level(model, sys_)
    summary = {
        "seat_level_db": run.level_db,
        "seat_accel_amplitude": abs(run.amplitude),
        "frequency_hz": run.frequency_hz,
        "time_domain_db": run.level_db,
        "frequency_domain_db": fd_db,
        "converged": run.converged,
        "message": run.message,
    }
    with folder:
        atomic_write_text(folder.path / "model.xml", mjcf.generate(model))
        t = run.time
        table = np.column_stack([t, run.drive, run.seat_accel, run.seat_disp])
        header = "time_s,gas_torque_Nm,seat_accel_x_m_s2,seat_accel_y_m_s2,seat_accel_z_m_s2,seat_disp_z_m"
        atomic_write_text(folder.path / "seat.csv",
                          header + "\n" + "\n".join(",".join(f"{x:.9g}" for x in r) for r in table) + "\n")
        if not args.no_record:
            record.record_run(model, run, folder.path / "recording.rrd")
        atomic_write_json(folder.path / "summary.json", {
            **summary,
            "window_db": list(run.window_db),
            "simulated_time_s": run.duration,
            "timestep_s": run.dt,
            "integrator": model.solver.integrator,
            "gas_torque_amplitude_Nm": gas_torque_amplitude(model.excitation),
            "modes": rows,
            "model": {"path": model.source, "digest": model.digest, "values": model.to_dict(),
                      "provenance": dict(model.provenance)},
            "overrides": [f"--{op} {text}" for op, text in args.overrides],
            "versions": package_versions(),
        })
    summary["run_dir"] = str(folder.target)
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"seat level at {run.frequency_hz:g} Hz: {run.level_db:.2f} dB re 1 um/s^2 "
          f"(vertical, amplitude {abs(run.amplitude):.4g} m/s^2)")
    print(f"  time domain {run.level_db:.3f} dB, frequency domain {fd_db:.3f} dB "
          f"(difference {run.level_db - fd_db:+.3f} dB); {run.message}")
    low = sorted(rows, key=lambda r: r["frequency_hz"])[:6]
    print("  lowest modes: " + ", ".join(f"{r['id']} {r['frequency_hz']:.2f} Hz" for r in low))
    print(f"  run folder: {folder.target}")
    return 0


def cmd_export_mjcf(args) -> int:
    from . import mjcf

    model = _load(args)
    path = mjcf.write(model, args.out)
    if args.json:
        print(json.dumps({"path": str(path), "digest": model.digest}))
    else:
        print(f"wrote {path}")
    return 0


def cmd_modes(args) -> int:
    from .energy import modal_energy

    model = _load(args)
    rows, sys_, md, ids = _mode_rows(model)
    energy = modal_energy(model, sys_, md, ids) if args.energy else None
    if args.json:
        out = {"modes": rows}
        if energy is not None:
            out["energy"] = {
                "bodies": list(energy.bodies), "elements": list(energy.elements),
                "modes": {energy.ids[i]: {
                    "kinetic": dict(zip(energy.bodies, energy.kinetic[i].tolist())),
                    "strain": dict(zip(energy.elements, energy.strain[i].tolist())),
                    "dissipation": dict(zip(energy.elements, energy.dissipation[i].tolist())),
                    "contribution": [energy.contribution[i].real, energy.contribution[i].imag]}
                    for i in range(len(energy.ids))}}
        print(json.dumps(out))
        return 0
    print(f"{'mode':20s} {'MuJoCo Hz':>9s} {'Lagrange':>9s} {'zeta':>6s} {'paper sim':>9s} {'diff %':>7s} "
          f"{'paper exp':>9s} {'diff %':>7s}")
    for r in rows:
        cols = []
        for ref in (r["paper_simulation_hz"], r["paper_experiment_hz"]):
            cols += [f"{ref:9.1f}" if ref else " " * 9, f"{100 * (r['frequency_hz'] / ref - 1):+7.1f}" if ref else " " * 7]
        print(f"{r['id']:20s} {r['frequency_hz']:9.3f} {r['lagrange_frequency_hz']:9.3f} {r['damping_ratio']:6.3f} "
              + " ".join(cols))
    if energy is not None:
        print()
        print(energy.table())
    return 0


def cmd_frf(args) -> int:
    from . import linear
    from .excitation import gas_torque_amplitude
    from .io import atomic_write_text
    from .plots import frf_figure
    from .runs import RunFolder

    from .model import load

    variant = _load(args)
    base = load(args.model) if args.overrides else variant
    if not 10 <= args.points <= 10**6:
        raise UsageError(f"--points {args.points}: choose between 10 and 1000000")
    folder = RunFolder(args.out)
    f = np.linspace(0.5, 50.0, args.points)
    curves = {"baseline": linear.frf(linear.linearize(base), f)}
    if args.overrides:
        curves["variant"] = linear.frf(linear.linearize(variant), f)
    f_idle = base.excitation.frequency
    levels = {name: float(linear.seat_level(m)[0]) for name, m in (("baseline", base), ("variant", variant))
              if name in curves}
    with folder:
        cols = [f] + [x for h in curves.values() for x in (np.abs(h), np.degrees(np.angle(h)))]
        header = "frequency_hz," + ",".join(f"{n}_abs_m_s2_per_Nm,{n}_phase_deg" for n in curves)
        atomic_write_text(folder.path / "frf.csv", header + "\n" + "\n".join(
            ",".join(f"{x:.9g}" for x in row) for row in np.column_stack(cols)) + "\n")
        label = " ".join(f"--{op} {t}" for op, t in args.overrides)
        fig = frf_figure(f, curves, f_idle, variant_label=label)
        fig.savefig(folder.path / ".frf.png.tmp", format="png", dpi=120)
        (folder.path / ".frf.png.tmp").rename(folder.path / "frf.png")
    out = {"frequency_hz": f_idle, "gas_torque_amplitude_Nm": gas_torque_amplitude(base.excitation),
           **{f"{k}_db": v for k, v in levels.items()}, "run_dir": str(folder.target)}
    if "variant_db" in out:
        out["delta_db"] = out["variant_db"] - out["baseline_db"]
    if args.json:
        print(json.dumps(out))
    else:
        print(f"FRF seat acceleration / gas torque, 0.5-50 Hz, {args.points} points: {folder.target}/frf.png, frf.csv")
        for k, v in levels.items():
            print(f"  {k}: seat level at {f_idle:g} Hz {v:.2f} dB")
    return 0


COMMANDS = {"idle": cmd_idle, "export-mjcf": cmd_export_mjcf, "modes": cmd_modes, "frf": cmd_frf}


def main(argv: list[str] | None = None) -> int:
    from .model import ModelError
    from .simulate import DivergedError

    try:
        args = _parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (UsageError, ModelError, DivergedError, FileExistsError) as exc:
        print(f"suv-mj: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("suv-mj: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
