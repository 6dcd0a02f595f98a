"""The ``suv-mj`` command line: parse, run, print; bad input exits with status 2 and one line on stderr."""

from __future__ import annotations

import argparse
import functools
import os
import sys
from pathlib import Path

__all__ = ["entry", "main"]

from .common import OPTIONS_GIVEN, UsageError, load_model, Parser, progress_line  # shared with cli_studies, which imports nothing here
from .common import add_design_option, apply_design, override_words, report_mounts
from ..util.numbers import fixed, shortest, signed


def _common() -> argparse.ArgumentParser:
    p = Parser(add_help=False)
    p.add_argument("--model", type=Path, default=None, metavar="FILE_OR_NAME",
                   help="a model file, or a shipped model by name (suv-mj models lists them); default: the shipped "
                        "suv_idle")
    p.add_argument("--set", dest="overrides", action="append", default=[], type=lambda s: ("set", s),
                   metavar="KEY=VALUE", help="override a value, with its unit: --set <body>.<connector>.stiffness='60 N/mm'")
    p.add_argument("--scale", dest="overrides", action="append", type=lambda s: ("scale", s),
                   metavar="KEY=FACTOR", help="multiply a value (a mass scales its inertia too): --scale <body>.mass=1.2")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout, nothing else")
    return p


#: What ``suv-mj --help`` says the tool is: no vehicle's numbers, which the model file decides.
DESCRIPTION = ("Idle vibration of a vehicle on MuJoCo, from a model file with units and provenance: the seat level "
               "at the idle frequency, modes, FRFs, what-ifs, design studies and a virtual modal test. Without "
               "--model the commands run the shipped default (a reproduction of a published diesel SUV); "
               "suv-mj models lists the shipped models, suv-mj init starts a file for your own vehicle.")


class _Version(argparse.Action):
    """``--version``: the installed version, looked up only when asked."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        from .shipped import version

        print(version())
        parser.exit()


@functools.cache
def _parser() -> argparse.ArgumentParser:
    """The ``suv-mj`` parser, built once per process: building it costs about 35 ms (two dozen sub-commands), as
    much as a quick command's work, and parsing leaves it as it was (a namespace of its own each time, list
    defaults copied by :func:`main`)."""
    common = _common()
    p = Parser(prog="suv-mj", description=DESCRIPTION)
    p.add_argument("--version", action=_Version, help="print the version and exit")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    from . import shipped as cli_shipped  # models, init: the shipped models, for a package installed anywhere

    COMMANDS.update(cli_shipped.add_parsers(sub))
    idle = sub.add_parser("idle", parents=[common], help="idle run at the model's excitation frequency: simulate, FFT, modal cross-check")
    idle.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    idle.add_argument("--no-record", action="store_true", help="skip the Rerun recording and idle.png")
    from ..model.speed import add_rpm_option

    add_rpm_option(idle)
    add_design_option(idle)
    ex = sub.add_parser("export-mjcf", parents=[common], help="write the generated MJCF")
    ex.add_argument("--out", type=Path, required=True, help="path of the .xml to write (a new file)")
    ex.add_argument("--force", action="store_true",
                    help="replace an existing regular .xml file (never a symlink, a device or a .toml)")
    from .calibrate import add_parser as add_calibrate

    add_calibrate(sub, common)
    modes = sub.add_parser("modes", parents=[common],
                           help="natural frequencies (MuJoCo, Lagrange), named; beside Table 3 on the paper's vehicle")
    add_design_option(modes)
    modes.add_argument("--energy", action="store_true",
                       help="add energy shares per mode and modal contributions at the idle frequency")
    modes.add_argument("--out", type=Path, default=None, metavar="DIR",
                       help="also write the shapes (CSV per coordinate and measurement point), the AutoMAC and a "
                            "PNG per mode into this new folder")
    modes.add_argument("--shapes", type=Path, default=None, metavar="FILE",
                       help="write the mode shapes at the measurement points as JSON into this new file (--json "
                            "carries them inline where they are small)")
    frf = sub.add_parser("frf", parents=[common],
                         help="seat acceleration per unit of the drive (torque or force), 0.5-50 Hz (CSV + PNG); "
                              "overrides give a second curve")
    frf.add_argument("--out", type=Path, default=None, help="output folder (default runs/<timestamp>)")
    frf.add_argument("--points", type=int, default=2000, help="number of frequencies (default 2000)")
    add_rpm_option(frf)
    add_design_option(frf)
    ods = sub.add_parser("ods", parents=[common],
                         help="operating deflection shape at the model's excitation frequency: peak amplitude and dominant "
                              "motion of each body")
    ods.add_argument("--out", type=Path, default=None, metavar="DIR",
                     help="also write ods.json, ods.txt, ods.png (peaks per body) and ods_shape.png (the shape in "
                          "side, top, front and isometric views) into this new folder")
    add_rpm_option(ods)
    add_design_option(ods)
    rep = sub.add_parser("reproduce", parents=[common],
                         help="regenerate reports/REPRODUCTION.md: the paper's tables and figures beside ours")
    rep.add_argument("--out", type=Path, default=None, help="report folder, a new one (default runs/<timestamp>)")
    rep.add_argument("--update", action="store_true",
                     help="rewrite the committed reports/ and README.md's block (full rendering of the shipped model only)")
    rep.add_argument("--quick", action="store_true",
                     help="a few seconds: no figures, Sobol indices or time-domain runs (the same numbers otherwise)")
    rep.add_argument("--readme", type=Path, default=None,
                     help="README whose reproduction block to refresh (with --update: README.md)")
    rep.add_argument("--no-readme", action="store_true", help="leave README.md alone")
    view = sub.add_parser("view", help="open a run's Rerun recording in the viewer")
    view.add_argument("recording", type=Path, metavar="RUN_OR_RRD", help="a run folder or an .rrd file")
    view.add_argument("--web", action="store_true", help="serve the web viewer and open it in the browser")
    view.add_argument("--port", type=int, default=None,
                      help="the viewer's server port (default: 9876, or a free one when that is taken)")
    view.add_argument("--web-port", type=int, default=None,
                      help="--web: the HTTP port of the web viewer (default: 9090, or a free one when that is taken)")
    from .studies import add_parsers  # whatif and the studies: their own module keeps this one small

    studies = add_parsers(sub, common, Parser)
    from .sweep import add_parser as add_sweep

    add_sweep(sub, common)
    from .options import add_options  # --point, --vars, --uff on the commands above

    add_options(sub, studies)
    from . import lab as cli_lab  # hammer, compare-test, compare: the NVH lab's commands

    cli_lab.add_parsers(sub, common, Parser)
    COMMANDS.update(cli_lab.COMMANDS)
    from . import update as cli_update  # suv-mj update: the model against a modal test
    COMMANDS.update(cli_update.add_parser(sub, common))
    from . import transient as cli_transient  # suv-mj transient: start, stop, ac-on on an engine model
    COMMANDS.update(cli_transient.add_parser(sub, common))
    return p


def cmd_idle(args) -> int:
    from ..analyses.idle_run import idle
    from ..util.io import json_text
    from ..util.runs import RunFolder

    from . import options

    model = load_model(args)
    folder = RunFolder(args.out)  # refuses a non-empty folder, or one another run is writing, before anything runs
    uff = options.check_uff_destination(args)
    pts = options.points_from(args, model)
    from ..paper.vehicle import mode_references  # Table 3 beside the modes in summary.json, on the paper's vehicle

    check = None
    if model.excitation.has_orders:  # an engine or components (issue 34): every order, the seat in three axes
        from ..analyses.idle_axes import idle_axes
        from ..recording.axes import save_axes_recording as recorder

        result = idle_axes(model, overrides=override_words(args), progress=None if args.json else progress_line,
                           references=mode_references(model), points=pts)
        points = {"points": [p.to_dict() for p in result.points]} if result.points else {}
    else:
        from ..analyses.linearity import linearity  # the seat level at 0.5x, 1x, 2x the drive
        from ..recording.record import save_idle_recording as recorder

        result = idle(model, overrides=override_words(args),
                      progress=None if args.json else progress_line, references=mode_references(model))
        points = options.point_summary(model, result.context, pts, result.run)
        check = linearity(model, context=result.context, run=result.run)
        points["linearity"] = check.to_dict()
    mounts = report_mounts(model, quiet=True)
    points = {**points, **({"mounts": mounts.to_dict()} if mounts else {})}
    json_text({**result.summary(), **points})  # a level that is not finite is refused before anything is written
    if args.no_record:
        result.save(folder, record=False, extra=points)
    else:  # the recording is written by a child process beside the figures and the rest (util/beside.py)
        from ..util.beside import Beside

        with folder, Beside(lambda: recorder(result, folder.path), scratch=folder.path):
            result.save(folder, extra=points)  # the figures, model.xml, seat.csv, summary.json
    summary = {**result.summary(), **points, "run_dir": str(folder.target)}
    if uff is not None:
        summary["uff"] = _write_uff(uff, "idle_datasets", model, result.run)
    if args.json:
        print(json_text(summary))
        return 0
    print(result.table())
    if check is not None:
        print(check.table())
    for line in options.point_lines(summary):
        print(line)
    print(f"  run folder: {folder.target}")
    return 0


def cmd_export_mjcf(args) -> int:
    from ..dynamics import mjcf
    from ..util.io import check_output_path, protected_roots

    if args.out.suffix.lower() == ".toml":
        raise UsageError(f"--out {args.out}: a .toml is a model file, not an MJCF target; give a .xml path")
    if args.out.suffix.lower() != ".xml":
        raise UsageError(f"--out {args.out}: an MJCF file name ends in .xml")
    # Refreshing models/<name>.xml is this command's documented job, when asked for with --force.
    models = protected_roots().get("models/")
    inside = models is not None and args.out.resolve().parent == models  # models/<name>.xml, nothing deeper
    if inside and not args.force:
        raise UsageError(f"--out {args.out}: models/ holds the committed MJCF; add --force to refresh it")
    check_output_path(args.out, "--out", "file", force=args.force, allow=(models,) if inside else ())
    model = load_model(args)
    path = mjcf.write(model, args.out)
    if args.json:
        print(_json({"path": str(path), "digest": model.digest}))
    else:
        print(f"wrote {path}")
    return 0


def cmd_modes(args) -> int:
    from ..analyses.mode_table import mode_table
    from ..util.runs import RunFolder

    from . import options

    model = load_model(args)
    folder = RunFolder(args.out) if args.out is not None else None  # checked and claimed before the work
    uff = options.check_uff_destination(args)
    shapes_file = options.check_output_file(args.shapes, "--shapes") if getattr(args, "shapes", None) else None
    from ..paper.vehicle import mode_references  # Table 3 beside the modes, on the paper's vehicle only

    result = mode_table(model, energy=args.energy, references=mode_references(model))
    if folder is not None:  # shapes outside the viewer: mode_export.py says what each file holds
        progress_line(f"mode shapes, AutoMAC and figures: {result.save(folder)}")
    if uff is not None:
        ctx = result.context
        uff = _write_uff(uff, "modes_datasets", model, ctx.system, ctx.modes, ctx.mode_ids)
    extra = options.mode_shapes_output(model, result.context, shapes_file, args.json)
    if args.json:
        out = result.to_dict()
        print(_json({"modes": out.pop("modes"), **({"uff": uff} if uff is not None else {}), **out, **extra}))
        return 0
    print(result.table())
    return 0


def cmd_frf(args) -> int:
    from ..analyses.frf_run import frf_run
    from ..model import load
    from ..util.runs import RunFolder
    from ..model.speed import at_engine_speed

    from ..util.io import json_text

    from . import options

    variant = load_model(args)
    base = at_engine_speed(load(args.model), args.rpm) if args.overrides else variant
    if not 10 <= args.points <= 10**6:
        raise UsageError(f"--points {args.points}: choose between 10 and 1000000")
    folder = RunFolder(args.out)
    uff = options.check_uff_destination(args)
    pts = options.points_from(args, base)
    result = frf_run(base, variant if args.overrides else None, points=args.points,
                     variant_label=" ".join(override_words(args)))
    points = options.frf_points(result.models, result.contexts, pts)
    json_text(points)  # a level that is not finite is refused before anything is written
    result.save(folder)
    out = {**result.to_dict(), "run_dir": str(folder.target), **points}
    if uff is not None:
        out["uff"] = _write_uff(uff, "frf_datasets", result.models, result.systems, pts, result.frequency_hz)
    if args.json:
        print(json_text(out))
    else:
        print(result.table(args.points, str(folder.target)))
        for line in options.point_lines(out):
            print(line)
    return 0


def cmd_calibrate(args) -> int:
    from .calibrate import cmd_calibrate as run

    return run(args)


COMMANDS = {"idle": cmd_idle, "export-mjcf": cmd_export_mjcf, "modes": cmd_modes, "frf": cmd_frf,
            "calibrate": cmd_calibrate}


def cmd_ods(args) -> int:
    from ..analyses.ods import operating_deflection

    from ..util.runs import RunFolder

    model = load_model(args)
    folder = RunFolder(args.out) if args.out is not None else None  # checked and claimed before the work
    result = operating_deflection(model)
    if folder is not None:
        progress_line(f"operating deflection shape and figures: {result.save(folder)}")
    print(_json(result.to_dict()) if args.json else result.table())
    return 0


def cmd_view(args) -> int:
    from ..recording import record

    try:
        path = record.find_recording(args.recording)
    except record.RecordingError as exc:
        raise UsageError(str(exc)) from None
    from ..util.ports import free_port, port_is_free

    # A viewer already listening on the port would receive the recording and this command would exit 0
    # without showing anything: a port asked for must be free, a default one that is taken is replaced.
    extra = []
    for option, given, default, flag in (("--port", args.port, 9876, "--port"),
                                         ("--web-port", args.web_port, 9090, "--web-viewer-port")):
        if flag == "--web-viewer-port" and not args.web:
            if given is not None:
                raise UsageError("--web-port: only with --web")
            continue
        if given is not None:
            if not 1 <= given <= 65535:
                raise UsageError(f"{option} {given}: a TCP port is 1-65535")
            if not port_is_free(given):
                raise UsageError(f"{option} {given}: the port is taken (another viewer or server listens on it); "
                                 "choose another port or leave the option out")
            port = given
        else:
            port = default if port_is_free(default) else free_port()
        extra += [flag, str(port)]
    progress_line(f"opening {path} in the Rerun {'web ' if args.web else ''}viewer (port {extra[1]}) ...")
    return record.open_viewer(path, web=args.web, extra_args=tuple(extra))


COMMANDS.update({"ods": cmd_ods, "view": cmd_view})


def cmd_whatif(args) -> int:
    from .studies import cmd_whatif as run

    return run(args)


def cmd_study(args) -> int:
    from .studies import cmd_study as run

    return run(args)


COMMANDS.update({"whatif": cmd_whatif, "study": cmd_study})


def cmd_reproduce(args) -> int:
    from ..paper import report
    from ..model import DEFAULT_MODEL_PATH
    from ..util.runs import RunFolder

    if args.readme is not None and args.no_readme:
        raise UsageError("--readme and --no-readme: give one")
    if args.no_readme and not args.update:
        raise UsageError("--no-readme: only with --update (without it the README is left alone anyway)")
    other_model = args.model is not None and Path(args.model).resolve() != DEFAULT_MODEL_PATH.resolve()
    if args.update:  # the committed report is the full rendering of the shipped model, nothing else
        for flag, given in (("--set/--scale", bool(args.overrides)), ("--quick", args.quick),
                            ("--out", args.out is not None), (f"--model {args.model}", other_model)):
            if given:
                raise UsageError(f"--update and {flag}: --update rewrites reports/ and README.md with the full "
                                 f"rendering of the shipped model; drop {flag.split()[0]}, or drop --update to "
                                 "write a run folder")
    elif args.readme is not None and (args.overrides or other_model):
        raise UsageError(f"--readme {args.readme} and --set/--scale/--model: the README block shows the shipped "
                         "model; drop --readme (the report goes to a run folder)")
    from ..model import shipped

    checkout = shipped.checkout()  # --update writes the checkout's reports/ and README
    if args.update and checkout is None:
        raise UsageError("--update: reproduce --update rewrites a source checkout's reports/ and README.md, and this "
                         "is an installed package; drop --update to render the report into a run folder (--out DIR)")
    readme = args.readme
    if readme is None and args.update and not args.no_readme:
        readme = checkout / "README.md" if (checkout / "README.md").is_file() else None
    if readme is not None:  # refuse a README without the markers before anything runs
        from ..util.io import check_output_path

        check_output_path(readme, "--readme", "file", force=True, allow=(Path(readme).resolve().parent,))
        try:
            report.readme_block(readme.read_text(encoding="utf-8"), str(readme))
        except OSError as exc:
            raise UsageError(f"--readme {readme}: cannot read ({exc.__class__.__name__})") from None
        except report.ReportError as exc:
            if args.readme is not None:
                raise UsageError(str(exc)) from None
            progress_line(f"suv-mj: {exc}; README left alone")
            readme = None
    if args.update:
        out_dir, folder = checkout / "reports", None
        if out_dir.exists() and not out_dir.is_dir():
            raise UsageError(f"{out_dir}: exists and is not a folder")
    else:  # a new run folder, checked before anything runs; reports/ is written only with --update
        folder = RunFolder(args.out)
        out_dir = folder.target
    model = load_model(args)
    from ..paper.vehicle import is_paper_vehicle

    if not is_paper_vehicle(model):  # the paper's tables describe its own 13-coordinate model only
        raise UsageError(f"--model {args.model}: reproduce renders the paper's tables beside the paper's vehicle; "
                         f"{model.source} has another structure (its bodies, coordinates, joints or drive differ)")
    if model.excitation.has_orders:  # issue 34: the paper's tables are of its single drive
        raise UsageError(f"--model {args.model}: reproduce renders the paper's tables of its single 2nd-order drive; "
                         f"{model.source} declares an engine's orders (run suv-mj idle on it)")
    rep = report.build(model, quick=args.quick, progress=None if args.json else lambda m: progress_line(f"  {m}"))
    try:
        if folder is None:
            path = rep.write(out_dir)
        else:
            with folder:
                rep.write(folder.path)
            path = folder.target / report.REPORT_NAME
        changed = report.refresh_readme(readme, rep.readme_block) if readme is not None else False
        from ..paper import six_dof

        if readme is not None and six_dof.README_BEGIN in Path(readme).read_text(encoding="utf-8"):
            changed = report.refresh_readme(readme, rep.six_dof_block,
                                            markers=(six_dof.README_BEGIN, six_dof.README_END)) or changed
    except report.ReportError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"--out {out_dir}: cannot write the report ({exc.strerror or exc})") from None
    out = {**rep.headline, "report": str(path), "figures": [str(out_dir / n) for n in rep.figures],
           "quick": rep.quick, "readme": str(readme) if readme is not None else None, "readme_changed": changed}
    if args.json:
        print(_json(out))
        return 0
    print(f"seat level at {shortest(out['frequency_hz'])} Hz: {fixed(out['seat_level_db'])} dB; our optimum "
          f"{fixed(out['optimum_db'])} dB ({signed(out['optimum_delta_db'])} dB); the paper's optimum in this model "
          f"{fixed(out['paper_optimum_db'])} dB ({signed(out['paper_optimum_delta_db'])} dB)")
    print(f"  report: {path} ({len(rep.figures)} figures{', quick' if rep.quick else ''})")
    if readme is not None:
        print(f"  {readme}: reproduction block {'refreshed' if changed else 'already current'}")
    return 0


COMMANDS.update({"reproduce": cmd_reproduce})


def cmd_sweep(args) -> int:
    from .sweep import cmd_sweep as run

    return run(args)


COMMANDS.update({"sweep": cmd_sweep})


def _json(obj) -> str:
    """The one JSON writer (:func:`suv_mj.util.io.json_text`): a number that is not finite is refused (exit 2)."""
    from ..util.io import json_text

    return json_text(obj)


def _write_uff(path, datasets: str, *args) -> str:
    """Write ``--uff``: the datasets :mod:`suv_mj.lab.exports` composes (``datasets`` names the function)."""
    from ..lab import exports, uff

    return str(uff.write(path, getattr(exports, datasets)(*args)))


def main(argv: list[str] | None = None) -> int:
    """Run ``suv-mj`` with ``argv`` (default: the process arguments); returns the exit status (2: bad input)."""
    from ..util.errors import SuvMjError
    from ..util.io import printable
    from ..util.runs import claims

    import numpy as np

    try:
        args = _parser().parse_args(argv)
        vars(args).pop(OPTIONS_GIVEN, None)  # what the single-valued options were given (common._StoreOnce): checked
        for key, value in vars(args).items():  # a list default (--set, --point, --vars) is the parser's own object
            if isinstance(value, list):
                setattr(args, key, list(value))
        if getattr(args, "model", None) is not None:  # a shipped model by name (--model compact_3cyl), or a path
            from .shipped import resolve_model

            args.model = resolve_model(args.model)
        apply_design(args)  # --design NAME: the model file's named design, checked before any work
        # numpy's floating-point warnings would put more lines on stderr; a result that is not finite is refused
        # by the JSON writer and the input checks instead, in one line.
        with claims(), np.errstate(all="ignore"):  # a run folder or --uff claimed and not completed is released
            return COMMANDS[args.command](args)
    except (SuvMjError, FileExistsError) as exc:  # every error the package raises on purpose: one line, exit 2
        print(f"suv-mj: error: {printable(str(exc))}", file=sys.stderr)  # one line, whatever a name holds
        return 2
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, Terminated)
        print("suv-mj: terminated" if terminated else "suv-mj: interrupted", file=sys.stderr)
        return 143 if terminated else 130  # 128 + the signal's number, as a shell reports it
    except BrokenPipeError:  # `suv-mj modes | head`: the reader went away; say nothing more on that pipe
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, AttributeError, ValueError):  # no file descriptor behind sys.stdout
            pass
        return 141  # 128 + SIGPIPE, as a shell tool killed by it reports


class Terminated(KeyboardInterrupt):
    """A SIGTERM received by the console script: unwinds as a Ctrl-C does, so a half-made run folder is removed."""


def _on_sigterm(signum, frame) -> None:
    import signal

    # Once: a second SIGTERM (`uv run` forwards the one its process group got) must not break off the clean-up,
    # and a clean-up that hangs (a worker pool whose workers died of the same signal) ends by SIGALRM in 10 s.
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGALRM, signal.SIG_DFL)
    signal.alarm(10)
    raise Terminated


def _default_sigterm() -> None:
    """In a forked worker: SIGTERM kills at once, as the pool's terminate() expects; a Python handler would wait
    for the interpreter, which a worker blocked in a lock never reaches (the pool's join would then wait forever)."""
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def entry() -> None:
    """The ``suv-mj`` console script: :func:`main` with the process arguments, then the exit without teardown.

    Tearing down the interpreter (finalising Rerun, matplotlib, MuJoCo and their modules) takes 0.1-0.3 s and
    finalises nothing a command still needs: every file a command writes is complete and renamed into place
    before :func:`main` returns, and the package starts no thread and registers no exit hook. The exit hooks of
    the libraries run first all the same; only the module teardown is skipped. From Python, call :func:`main`.
    """
    import atexit
    import signal

    # `kill`, a batch system's time limit or a closed terminal send SIGTERM: without a handler the process dies
    # at once and leaves its staging folder (.<out>.<random>.tmp) and lock behind.
    signal.signal(signal.SIGTERM, _on_sigterm)
    os.register_at_fork(after_in_child=_default_sigterm)
    code = main()
    atexit._run_exitfuncs()  # Rerun's shutdown, matplotlib's figures: as a normal exit runs them
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed pipe: the exit status says the output did not arrive
        code = code or 120
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
