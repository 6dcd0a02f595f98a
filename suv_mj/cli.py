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
    cal = sub.add_parser("calibrate", parents=[common],
                         help="fit the unpublished geometry to Tables 3 and 5; or sample what the fit leaves free")
    cal.add_argument("--calibration", type=Path, default=None, help="calibration file (default models/calibration.toml)")
    cal.add_argument("--starts", type=int, default=None, help="multi-start count (default: the file's)")
    cal.add_argument("--max-evals", type=int, default=150, help="residual evaluations per start (default 150)")
    cal.add_argument("--dry-run", action="store_true", help="report only; do not rewrite the model file")
    cal.add_argument("--no-feasibility", action="store_true", help="skip the joint fit with excluded modes put back")
    cal.add_argument("--uncertainty", type=int, default=None, metavar="N",
                     help="no fit: sample N admitted geometries around the model as it is, report the spread")
    cal.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    cal.add_argument("--resume", action="store_true",
                     help="continue the interrupted calibration of --out DIR from its finished starts")
    cal.add_argument("--pareto", action="store_true",
                     help="no fit of the model: sweep the design claim's weight, write the Pareto front "
                          "(models/pareto.json, pareto.png, the section of CALIBRATION.md) unless --dry-run")
    modes = sub.add_parser("modes", parents=[common], help="natural frequencies (MuJoCo, Lagrange) vs Table 3")
    modes.add_argument("--energy", action="store_true",
                       help="add energy shares per mode and modal contributions at the idle frequency")
    frf = sub.add_parser("frf", parents=[common],
                         help="seat acceleration per unit torque, 0.5-50 Hz (CSV + PNG); overrides give a second curve")
    frf.add_argument("--out", type=Path, default=None, help="output folder (default runs/<timestamp>)")
    frf.add_argument("--points", type=int, default=2000, help="number of frequencies (default 2000)")
    sub.add_parser("ods", parents=[common],
                   help="operating deflection shape at 27.7 Hz: peak amplitude and dominant motion of each body")
    rep = sub.add_parser("reproduce", parents=[common],
                         help="regenerate reports/REPRODUCTION.md: the paper's tables and figures beside ours")
    rep.add_argument("--out", type=Path, default=None, help="report folder (default reports/)")
    rep.add_argument("--quick", action="store_true",
                     help="a few seconds: no figures, Sobol indices or time-domain runs (the same numbers otherwise)")
    rep.add_argument("--readme", type=Path, default=None,
                     help="README whose reproduction block to refresh (default README.md, only without --out/--set/--scale)")
    rep.add_argument("--no-readme", action="store_true", help="leave README.md alone")
    view = sub.add_parser("view", help="open a run's Rerun recording in the viewer")
    view.add_argument("recording", type=Path, metavar="RUN_OR_RRD", help="a run folder or an .rrd file")
    view.add_argument("--web", action="store_true", help="serve the web viewer and open it in the browser")
    from .cli_studies import add_parsers  # whatif and the studies: their own module keeps this one small

    add_parsers(sub, common, _Parser)
    return p


def _load(args):
    from .model import load, parse_override

    overrides = [parse_override(op, text) for op, text in args.overrides]
    return load(args.model, overrides)


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _mode_rows(model, sys_=None, with_lagrange: bool = True):
    """Mode table rows (DESIGN.md keys) sorted by frequency, with the Lagrange and paper columns beside them."""
    from . import lagrange, linear, modeid, paper

    sys_ = linear.linearize(model) if sys_ is None else sys_
    md = linear.modes(sys_)
    ids = modeid.identify(model, sys_, md)
    ref = lagrange.natural_frequencies(lagrange.assemble(model)) if with_lagrange else None
    rows = []
    for k in np.argsort(md.frequency_hz):
        sim, exp = paper.TABLE3.get(ids[k], (None, None))
        row = {"id": ids[k], "frequency_hz": float(md.frequency_hz[k]), "damping_ratio": float(md.damping_ratio[k])}
        if ref is not None:
            row["lagrange_frequency_hz"] = float(ref[len(rows)])
        rows.append({**row, "paper_simulation_hz": sim, "paper_experiment_hz": exp})
    return rows, sys_, md, ids


def cmd_idle(args) -> int:
    from . import linear, mjcf, record, simulate
    from .excitation import gas_torque_amplitude
    from .io import atomic_write_json, atomic_write_text
    from .runs import RunFolder, package_versions

    model = _load(args)
    folder = RunFolder(args.out)
    # The linear path first: a degenerate model or an unstable time step is refused before anything runs.
    rows, sys_, _, _ = _mode_rows(model, with_lagrange=False)
    simulate.check_time_step(model, sys_)
    fd_db, fd_amp = linear.seat_level(model, sys_)
    if not args.json:
        _progress(f"model {model.source} (digest {model.digest[:12]}); simulating the idle run from rest ...")
    mj_model = mjcf.compile_model(model)
    run = simulate.idle(model, mj_model, sys=sys_)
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
    from .model import load
    from .plots import frf_figure
    from .runs import RunFolder

    variant = _load(args)
    base = load(args.model) if args.overrides else variant
    if not 10 <= args.points <= 10**6:
        raise UsageError(f"--points {args.points}: choose between 10 and 1000000")
    folder = RunFolder(args.out)
    f = np.linspace(0.5, 50.0, args.points)
    models = {"baseline": base, **({"variant": variant} if args.overrides else {})}
    systems = {name: linear.linearize(m) for name, m in models.items()}
    curves = {name: linear.frf(sys_, f) for name, sys_ in systems.items()}
    f_idle = base.excitation.frequency
    levels = {name: float(linear.seat_level(models[name], sys_)[0]) for name, sys_ in systems.items()}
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


def _kept_section(notes: Path) -> str:
    """The generated Pareto section of ``notes``, kept when the calibration report above it is rewritten."""
    from .tradeoff import SECTION

    text = notes.read_text() if notes.exists() else ""
    return text[text.index(SECTION):] if SECTION in text else ""


def cmd_calibrate(args) -> int:
    from . import calibrate as cal
    from . import mjcf
    from .io import atomic_write_text
    from .model import DEFAULT_MODEL_PATH, load
    from .runs import RunFolder

    model = _load(args)
    calib = cal.load_calibration(args.calibration)
    folder = RunFolder(args.out)
    if args.uncertainty is not None:
        if not 1 <= args.uncertainty <= 100000:
            raise UsageError(f"--uncertainty {args.uncertainty}: choose between 1 and 100000")
        res = cal.uncertainty(model, calib, args.uncertainty,
                              progress=None if args.json else lambda i, n: _progress(f"  sample {i}/{n}"))
        with folder:
            atomic_write_text(folder.path / "uncertainty.md", res.table())
            cols = ["seat_level_db", "paper_optimum_delta_db", "paper_optimum_floor_delta_db", *res.untabulated_hz,
                    *res.names]
            data = np.column_stack([res.seat_level_db, res.paper_optimum_delta_db, res.paper_optimum_floor_delta_db,
                                    *res.untabulated_hz.values(), res.samples])
            atomic_write_text(folder.path / "uncertainty.csv", ",".join(cols) + "\n" + "\n".join(
                ",".join(f"{v:.8g}" for v in row) for row in data) + "\n")
            res.plot().savefig(folder.path / ".uncertainty.png.tmp", format="png", dpi=110)
            (folder.path / ".uncertainty.png.tmp").rename(folder.path / "uncertainty.png")
        summary = {"samples": len(res.seat_level_db), "acceptance": res.acceptance,
                   "seat_level_db": _spread(res.seat_level_db),
                   "paper_optimum_delta_db": _spread(res.paper_optimum_delta_db),
                   "paper_optimum_floor_delta_db": _spread(res.paper_optimum_floor_delta_db),
                   "untabulated_hz": {k: _spread(v) for k, v in res.untabulated_hz.items()},
                   "run_dir": str(folder.target)}
        print(json.dumps(summary) if args.json else res.table() + f"\nrun folder: {folder.target}")
        return 0
    say = (lambda m: None) if args.json else (lambda m: _progress(f"  {m}"))
    if args.pareto:
        from .tradeoff import write_front

        second = (Path(args.model) if args.model else DEFAULT_MODEL_PATH).with_name("suv_idle_modal.toml")
        out = write_front(model, calib, folder, write_models=not args.dry_run, progress=say,
                          modal=load(second) if second.exists() else None)
        print(json.dumps(out) if args.json else out["table"] + f"\nrun folder: {folder.target}")
        return 0
    # Each finished start is kept in a staging folder beside the run folder until the run folder exists.
    from .cli_studies import _staging

    if args.resume and args.out is None:
        raise UsageError("--resume needs --out DIR: the run folder of the interrupted calibration")
    staging = _staging(folder.target)
    if staging.exists() and not args.resume:
        raise UsageError(f"--out {folder.target}: an interrupted calibration is kept in {staging}; add --resume")
    staging.mkdir(parents=True, exist_ok=True)
    checkpoint = staging / "calibration_starts.jsonl"
    say(f"calibrating {len(calib.fitted)} parameters against Tables 3 and 5 ...")
    res = cal.calibrate(model, calib, starts=args.starts, max_nfev=args.max_evals, progress=say,
                        checkpoint=checkpoint, bar=not args.json)
    report = res.report()
    if calib.exclude and not args.no_feasibility:
        say(f"feasibility: the joint fit with {', '.join(calib.exclude)} put back ...")
        joint = cal.feasibility(model, calib, starts=1, max_nfev=args.max_evals)
        report += ("\n## Feasibility of the excluded modes\n\n" + f"Excluded: {', '.join(calib.exclude)} — "
                   f"{calib.exclude_reason}. The same fit with them put back:\n\n"
                   + joint.report().split("\n", 2)[2] + "\nParameters on a bound in that fit: "
                   f"{', '.join(joint.on_bound) or 'none'}.\n")
    model_path = Path(args.model) if args.model else DEFAULT_MODEL_PATH
    written = None
    with folder:
        atomic_write_text(folder.path / "calibration_report.md", report)
        atomic_write_text(folder.path / "calibration_starts.jsonl", checkpoint.read_text())
        if not args.dry_run and not args.overrides:
            text = cal.write_calibrated(model_path, model, res)
            check = folder.path / "calibrated.toml"
            atomic_write_text(check, text)
            load(check)  # the rewritten file must load before it replaces the model file
            atomic_write_text(model_path, text)
            calibrated = load(model_path)  # the MJCF names the model file it came from
            if model_path.with_suffix(".xml").exists():
                mjcf.write(calibrated, model_path.with_suffix(".xml"))
            from .tradeoff import calibration_notes

            notes = calibration_notes(Path(calib.source))
            atomic_write_text(notes, report + _kept_section(notes))
            written = str(model_path)
    import shutil

    shutil.rmtree(staging, ignore_errors=True)  # the run folder now holds the starts
    out = {"cost": res.cost, "missed": list(res.missed()), "excluded": list(calib.exclude),
           "table3_error": res.table3_error, "table5_error": res.table5_error, "on_bound": list(res.on_bound),
           "pinned": list(res.pinned), "free": list(res.free), "written": written, "run_dir": str(folder.target)}
    if args.json:
        print(json.dumps(out))
    else:
        print(report)
        print(f"model file {'rewritten: ' + written if written else 'unchanged (--dry-run or overrides given)'}; "
              f"run folder: {folder.target}")
    return 0


def _spread(v) -> dict:
    return {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)), "p95": float(np.percentile(v, 95)),
            "min": float(np.min(v)), "max": float(np.max(v))}


COMMANDS = {"idle": cmd_idle, "export-mjcf": cmd_export_mjcf, "modes": cmd_modes, "frf": cmd_frf,
            "calibrate": cmd_calibrate}


def cmd_ods(args) -> int:
    from .ods import operating_deflection

    model = _load(args)
    result = operating_deflection(model)
    if args.json:
        print(json.dumps(result.to_json()))
        return 0
    w2 = (2 * np.pi * result.frequency_hz) ** 2
    print(f"operating deflection shape at {result.frequency_hz:g} Hz "
          f"(gas torque {result.torque_amplitude:.4g} N·m peak; peak over each body's measurement points)")
    print(f"{'body':18s} {'peak (um)':>10s} {'accel (m/s^2)':>13s} {'point':>5s}  dominant motion")
    for name, b in result.bodies.items():
        label = f"floor ({b.segment})" if name == "floor" else name
        print(f"{label:18s} {b.peak_amplitude_m * 1e6:10.3f} {b.peak_amplitude_m * w2:13.4g} {b.point:5d}  "
              f"{b.dominant_motion}")
    return 0


def cmd_view(args) -> int:
    from . import record

    try:
        path = record.find_recording(args.recording)
    except record.RecordingError as exc:
        raise UsageError(str(exc)) from None
    _progress(f"opening {path} in the Rerun {'web ' if args.web else ''}viewer ...")
    return record.open_viewer(path, web=args.web)


COMMANDS.update({"ods": cmd_ods, "view": cmd_view})


def cmd_whatif(args) -> int:
    from .cli_studies import cmd_whatif as run

    return run(args)


def cmd_study(args) -> int:
    from .cli_studies import cmd_study as run

    return run(args)


COMMANDS.update({"whatif": cmd_whatif, "study": cmd_study})


def cmd_reproduce(args) -> int:
    from . import report

    if args.readme is not None and args.no_readme:
        raise UsageError("--readme and --no-readme: give one")
    readme = args.readme
    if readme is None and not (args.no_readme or args.out is not None or args.overrides):
        readme = Path("README.md") if Path("README.md").is_file() else None  # the checkout's, run from its root
    if readme is not None:  # refuse a README without the markers before anything runs
        try:
            report.readme_block(readme.read_text(encoding="utf-8"), str(readme))
        except OSError as exc:
            raise UsageError(f"--readme {readme}: cannot read ({exc.__class__.__name__})") from None
        except report.ReportError as exc:
            if args.readme is not None:
                raise UsageError(str(exc)) from None
            _progress(f"suv-mj: {exc}; README left alone")
            readme = None
    out_dir = Path("reports") if args.out is None else args.out
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out {out_dir}: exists and is not a folder")
    model = _load(args)
    rep = report.build(model, quick=args.quick, progress=None if args.json else lambda m: _progress(f"  {m}"))
    try:
        path = rep.write(out_dir)
        changed = report.refresh_readme(readme, rep.readme_block) if readme is not None else False
    except report.ReportError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"--out {out_dir}: cannot write the report ({exc.strerror or exc})") from None
    out = {**rep.headline, "report": str(path), "figures": [str(out_dir / n) for n in rep.figures],
           "quick": rep.quick, "readme": str(readme) if readme is not None else None, "readme_changed": changed}
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"seat level at {out['frequency_hz']:g} Hz: {out['seat_level_db']:.2f} dB; our optimum "
          f"{out['optimum_db']:.2f} dB ({out['optimum_delta_db']:+.2f} dB); the paper's optimum in this model "
          f"{out['paper_optimum_db']:.2f} dB ({out['paper_optimum_delta_db']:+.2f} dB)")
    print(f"  report: {path} ({len(rep.figures)} figures{', quick' if rep.quick else ''})")
    if readme is not None:
        print(f"  {readme}: reproduction block {'refreshed' if changed else 'already current'}")
    return 0


COMMANDS.update({"reproduce": cmd_reproduce})


def main(argv: list[str] | None = None) -> int:
    """Run ``suv-mj`` with ``argv`` (default: the process arguments); returns the exit status (2: bad input)."""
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
