"""The ``suv-mj`` command line: parse, run, print; bad input exits with status 2 and one line on stderr."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["main"]

PAPER_TABLE3 = {  # paper Table 3: (simulation, experiment) Hz — the reference this model is judged against
    "powertrain.bounce": (6.7, 4.8), "powertrain.pitch": (15.3, 13.0), "powertrain.roll": (21.1, 18.5),
    "radiator.bounce": (19.4, 20.0), "radiator.roll": (30.3, 30.3), "intercooler.bounce": (31.0, 29.3),
    "floor.bounce": (1.2, 3.2), "floor.pitch": (1.7, 3.7), "floor.bending": (25.2, 23.8), "floor.torsion": (28.0, 28.4),
}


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
    sub.add_parser("modes", parents=[common], help="natural frequencies vs the paper's Table 3")
    return p


def _load(args):
    from .model import load, parse_override

    overrides = [parse_override(op, text) for op, text in args.overrides]
    return load(args.model, overrides)


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _mode_rows(model, sys_=None):
    from . import linear, modeid

    sys_ = linear.linearize(model) if sys_ is None else sys_
    md = linear.modes(sys_)
    ids = modeid.identify(model, sys_, md)
    return [{"id": i, "frequency_hz": float(f), "damping_ratio": float(z)}
            for i, f, z in zip(ids, md.frequency_hz, md.damping_ratio)], sys_


def cmd_idle(args) -> int:
    import numpy as np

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
    rows, sys_ = _mode_rows(model)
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
    model = _load(args)
    rows, _ = _mode_rows(model)
    if args.json:
        print(json.dumps({"modes": rows}))
        return 0
    print(f"{'mode':22s} {'ours Hz':>8s} {'zeta':>6s} {'paper sim':>9s} {'diff %':>7s} {'paper exp':>9s}")
    for r in sorted(rows, key=lambda r: r["frequency_hz"]):
        sim, exp = PAPER_TABLE3.get(r["id"], (None, None))
        diff = f"{100 * (r['frequency_hz'] / sim - 1):+7.1f}" if sim else " " * 7
        print(f"{r['id']:22s} {r['frequency_hz']:8.2f} {r['damping_ratio']:6.3f} "
              f"{sim if sim else '':>9} {diff} {exp if exp else '':>9}")
    return 0


COMMANDS = {"idle": cmd_idle, "export-mjcf": cmd_export_mjcf, "modes": cmd_modes}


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
