"""The ``suv-mj calibrate`` command: the fit to the paper's targets, its Pareto front over the claim's weight, the
uncertainty sampler; everything a fit could trip over is refused before it starts.

The paper's targets (:mod:`suv_mj.paper.targets`) are wired in here: the calibration engine knows none.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from ..util.io import json_text
from .common import UsageError, load_model, progress_line, refuse_installed

__all__ = ["DEFAULT_WORKERS", "PARETO_MAX_EVALS", "add_parser", "cmd_calibrate"]

#: Residual evaluations per warm-started fit of the Pareto sweep (``--max-evals`` with ``--pareto``).
PARETO_MAX_EVALS = 60
#: The most worker processes ``--workers`` takes by default (a fit's 63 finite differences gain little beyond).
DEFAULT_WORKERS = 4
#: The claim's measures a rerun must reproduce within the level tolerance (dB).
_CLAIM_LEVELS = ("seat_delta_db", "floor_delta_db", "seat_spread_db")


def add_parser(sub, common) -> None:
    """Add ``calibrate`` to the subparsers ``sub`` of the main parser (``common``: --model/--set/--scale/--json)."""
    cal = sub.add_parser("calibrate", parents=[common],
                         help="fit the paper's unpublished geometry to its Tables 3 and 5 (the calibration file's targets); "
                              "or sample what the fit leaves free")
    cal.add_argument("--calibration", type=Path, default=None, help="calibration file (default models/calibration.toml)")
    cal.add_argument("--starts", type=int, default=None, help="multi-start count (default: the file's)")
    cal.add_argument("--max-evals", type=int, default=None,
                     help="residual evaluations per start (default: the calibration file's max_evals); with --pareto "
                          f"per fit of the sweep (default {PARETO_MAX_EVALS})")
    cal.add_argument("--dry-run", action="store_true", help="report only; do not rewrite the model file")
    cal.add_argument("--no-feasibility", action="store_true", help="skip the joint fit with excluded modes put back")
    cal.add_argument("--uncertainty", type=int, default=None, metavar="N",
                     help="no fit: sample N admitted geometries around the model as it is, report the spread")
    cal.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    cal.add_argument("--resume", action="store_true",
                     help="continue the interrupted calibration (or --pareto sweep) of --out DIR from its finished fits")
    cal.add_argument("--workers", type=int, default=None, metavar="N",
                     help="processes that evaluate the fit's finite differences (default: the CPUs this process may "
                          f"use, at most {DEFAULT_WORKERS}); the result is the same with any number")
    cal.add_argument("--pareto", action="store_true",
                     help="no fit of the model: sweep the design claim's weight, write the Pareto front "
                          "(models/pareto.json, pareto.png, the section of CALIBRATION.md) unless --dry-run")


def _check_options(args) -> None:
    """Refuse the option combinations that cannot be meant, before anything is read."""
    from ..calibration.pool import available_workers

    given = {"--starts": args.starts is not None, "--max-evals": args.max_evals is not None,
             "--resume": args.resume, "--no-feasibility": args.no_feasibility, "--dry-run": args.dry_run,
             "--pareto": args.pareto, "--workers": args.workers is not None}
    if args.uncertainty is not None:
        for flag, on in given.items():
            if on:
                raise UsageError(f"--uncertainty and {flag}: --uncertainty fits nothing (it samples around the model "
                                 f"as it is, into a run folder); drop {flag}")
    if args.pareto:
        for flag in ("--starts", "--no-feasibility"):
            if given[flag]:
                raise UsageError(f"--pareto and {flag}: the sweep runs one warm-started fit per weight and branch and "
                                 f"no feasibility fit; drop {flag}")
    if args.resume and args.out is None:
        raise UsageError("--resume needs --out DIR: the run folder of the interrupted calibration")
    if args.starts is not None and not 1 <= args.starts <= 1000:
        raise UsageError(f"--starts {args.starts}: choose between 1 and 1000")
    if args.max_evals is not None and not 1 <= args.max_evals <= 100000:
        raise UsageError(f"--max-evals {args.max_evals}: choose between 1 and 100000")
    if args.uncertainty is not None and not 1 <= args.uncertainty <= 100000:
        raise UsageError(f"--uncertainty {args.uncertainty}: choose between 1 and 100000")
    cpus = available_workers()
    if args.workers is not None and not 1 <= args.workers <= cpus:
        raise UsageError(f"--workers {args.workers}: choose between 1 and {cpus} (the CPUs this process may use)")
    if args.workers is None:
        args.workers = min(cpus, DEFAULT_WORKERS)


def _calibration(args, model):
    """The calibration file, checked completely and against the model (one line naming --calibration, the file
    and the key)."""
    from ..calibration import calibrate as cal

    with _refusing_files(args):
        calib = cal.load_calibration(args.calibration)
        cal.check_against(calib, model)
    if args.uncertainty is None and not calib.fitted:
        raise UsageError(f"--calibration {calib.source}: every parameter has fit = false: nothing to calibrate")
    return calib


def cmd_calibrate(args) -> int:
    """``suv-mj calibrate``: check everything, then fit (or sweep, or sample), write, print."""
    from ..calibration import calibrate as cal
    from ..paper.targets import paper_targets
    from ..util.runs import RunFolder, RunLock

    _check_options(args)
    model = load_model(args)
    calib = _calibration(args, model)
    targets = paper_targets(calib)
    folder = RunFolder(args.out)
    rewrite = args.uncertainty is None and not args.dry_run and not args.overrides
    if rewrite:
        _check_rewrites(args, calib, model)
    if args.uncertainty is not None:
        return _uncertainty(args, model, calib, targets, folder)
    from .studies import staging_folder

    staging = staging_folder(folder.target)
    kind = "pareto" if args.pareto else "calibrate"
    if args.resume and not staging.is_dir():
        raise UsageError(f"--resume: --out {folder.target} holds no interrupted calibration (nothing to resume); "
                         "drop --resume")
    if staging.exists() and not args.resume:
        raise UsageError(f"--out {folder.target}: an interrupted calibration is kept in {staging}; add --resume")
    if args.resume:
        started = (staging / "command").read_text().strip() if (staging / "command").is_file() else kind
        if started != kind:
            raise UsageError(f"--resume: the interrupted run in --out {folder.target} is a "
                             f"`calibrate{' --pareto' if started == 'pareto' else ''}`; resume it with the same options")
    with _refusing_files(args):
        cal.check_moves(model, calib, targets=targets)  # a few residuals: a parameter that moves nothing is refused
    with RunLock(folder.target):  # a second run of the same --out (a --resume too) is refused while this one runs
        staging.mkdir(parents=True, exist_ok=True)
        (staging / "command").write_text(kind + "\n")
        say = (lambda m: None) if args.json else (lambda m: progress_line(f"  {m}"))
        say(f"each finished fit is kept: if interrupted, `calibrate{' --pareto' if args.pareto else ''} "
            f"--out {folder.target} --resume` continues")
        if args.pareto:
            code = _pareto(args, model, calib, folder, staging, say, write=rewrite)
        else:
            code = _fit(args, model, calib, targets, folder, staging, say, write=rewrite)
        shutil.rmtree(staging, ignore_errors=True)  # the run folder now holds the fits
        return code


class _refusing_files:
    """Turn a :class:`CalibrationFileError` into the command's one-line usage error naming --calibration."""

    def __init__(self, args):
        self.args = args

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        from ..calibration.spec import CalibrationFileError

        if exc_type is not None and issubclass(exc_type, CalibrationFileError):
            raise UsageError(f"--calibration {exc}" if self.args.calibration is not None else str(exc)) from None
        return False


def _uncertainty(args, model, calib, targets, folder) -> int:
    from ..calibration import calibrate as cal

    res = cal.uncertainty(model, calib, args.uncertainty, targets=targets,
                          progress=None if args.json else lambda i, n: progress_line(f"  sample {i}/{n}"))
    summary = {**res.to_dict(), "run_dir": str(folder.target)}
    json_text(summary)  # a spread that is not finite is refused before anything is written
    res.save(folder)
    print(json_text(summary) if args.json else res.table() + f"\nrun folder: {folder.target}")
    return 0


def _pareto(args, model, calib, folder, staging, say, *, write: bool) -> int:
    """The trade-off between the modal tables and the design claim (models/CALIBRATION.md), resumable."""
    from ..model import DEFAULT_MODEL_PATH, load
    from ..paper.tradeoff import WEIGHTS, pareto, write_front

    from ..calibration import calibrate as cal

    second = (Path(args.model) if args.model else DEFAULT_MODEL_PATH).with_name("suv_idle_modal.toml")
    modal = load(second) if second.exists() else None
    try:
        if modal is not None:
            cal.check_against(calib, modal)  # its geometry starts the modal branch
    except cal.CalibrationFileError:
        say(f"{second} does not hold the calibration's keys: the modal branch starts from the prior")
        modal = None
    say(f"Pareto front: at most {2 * len(WEIGHTS)} warm-started fits ...")
    front = pareto(model, calib, modal=modal, max_nfev=args.max_evals or PARETO_MAX_EVALS, progress=say,
                   checkpoint=staging / "pareto_fits.jsonl", bar=not args.json, workers=args.workers)
    out = write_front(model, calib, folder, write_models=write, modal=modal, front=front)
    if args.json:
        print(json_text(out))
        return 0
    print(out["table"])
    if out["agrees_with_shipped"]:
        print("the sweep agrees with the shipped models/pareto.json within the reproduction tolerances: the files "
              "are left as they are")
    print(f"{'written: ' + ', '.join(out['written']) if out['written'] else 'models/ unchanged'}; "
          f"run folder: {folder.target}")
    return 0


#: The heading of the report's feasibility appendix.
FEASIBILITY = "\n## Feasibility of the excluded modes\n"


def _from_fit_line(report: str) -> str:
    """A calibration report from its line on the fit on (without its heading and what-it-is paragraph)."""
    from ..calibration.report import FIT_LINE

    return report[report.index(FIT_LINE):]


def _feasibility(calib, joint) -> str:
    """The report's appendix: the same fit with the excluded modes put back (the evidence behind the exclusion)."""
    return (FEASIBILITY + f"\nExcluded: {', '.join(calib.exclude)} — "
            f"{calib.exclude_reason}. The same fit with them put back:\n\n" + _from_fit_line(joint.report())
            + "\nParameters on a bound in that fit: " + f"{', '.join(joint.on_bound) or 'none'}.\n")


def _fit(args, model, calib, targets, folder, staging, say, *, write: bool) -> int:
    """The fit, its feasibility appendix, the comparison with the geometry the model file holds, and the rewrite.

    A rerun that agrees with that geometry within the reproduction tolerances leaves the model file and its MJCF as
    they are; CALIBRATION.md's report is then rewritten only if its words changed (a new verdict, a new line), from
    the model file's own geometry, so its numbers stay those of the shipped model. Its feasibility appendix is kept:
    a single start of a badly conditioned joint fit, evidence that is not reproduced to the tolerances."""
    from ..calibration import calibrate as cal
    from ..calibration.reproducibility import calibration_differences
    from ..dynamics import mjcf
    from ..model import DEFAULT_MODEL_PATH, load
    from ..paper.tradeoff import SECTION, calibration_notes
    from ..util.blocks import read_block, refresh_block, words
    from ..util.io import atomic_write_text

    max_evals = calib.max_evals if args.max_evals is None else args.max_evals  # the file says what fitted its model
    checkpoint = staging / "calibration_starts.jsonl"
    say(f"calibrating {len(calib.fitted)} parameters against Tables 3 and 5 ...")
    res = cal.calibrate(model, calib, targets=targets, starts=args.starts, max_nfev=max_evals, progress=say,
                        checkpoint=checkpoint, bar=not args.json, workers=args.workers)
    appendix = ""
    if calib.exclude and not args.no_feasibility:
        say(f"feasibility: the joint fit with {', '.join(calib.exclude)} put back ...")
        appendix = _feasibility(calib, cal.feasibility(model, calib, targets=targets, starts=1, max_nfev=max_evals,
                                                       workers=args.workers))
    report = res.report() + appendix
    differences, x_now = None, None
    if not args.overrides:  # the rerun against the geometry the model file holds now
        lo, hi = calib.bounds()
        x_now = np.array([cal.current(model, p) for p in calib.fitted])
        inside = bool(np.all((x_now >= lo - 1e-9 * (hi - lo)) & (x_now <= hi + 1e-9 * (hi - lo))))
        x_now = np.clip(x_now, lo, hi)
        differences = (calibration_differences(cal.assess(model, calib, x_now, targets=targets, identifiability=False),
                                               res, levels=_CLAIM_LEVELS)
                       if inside else ["the model's geometry lies outside the calibration's bounds"])
    agrees = differences == [] if differences is not None else None
    model_path = Path(args.model) if args.model else DEFAULT_MODEL_PATH
    notes = calibration_notes(Path(calib.source))
    written, refreshed = None, False
    with folder:
        res.save(folder)
        atomic_write_text(folder.path / "calibration_report.md", report)
        if checkpoint.exists():
            atomic_write_text(folder.path / "calibration_starts.jsonl", checkpoint.read_text())
        if write and not agrees:
            text = cal.write_calibrated(model_path, model, res)
            check = folder.path / "calibrated.toml"
            atomic_write_text(check, text)
            load(check)  # the rewritten file must load before it replaces the model file
            atomic_write_text(model_path, text)
            calibrated = load(model_path)  # the MJCF names the model file it came from
            if model_path.with_suffix(".xml").exists():
                mjcf.write(calibrated, model_path.with_suffix(".xml"))
            refresh_block(notes, report, markers=(None, SECTION), create=True)
            written = str(model_path)
        elif write:
            shipped = cal.assess(model, calib, x_now, targets=targets, starts=res.starts, workers=args.workers).report()
            now = read_block(notes.read_text(encoding="utf-8"), markers=(None, SECTION)) if notes.exists() else ""
            main, kept = (now + "\n").split(FEASIBILITY, 1) if FEASIBILITY in now else (now, None)
            if words(main.strip()) != words(shipped.strip()) and (kept is not None or appendix or not calib.exclude):
                tail = FEASIBILITY + kept.rstrip("\n") + "\n" if kept is not None else appendix
                refreshed = refresh_block(notes, shipped + tail, markers=(None, SECTION), create=True)
    out = {**res.to_dict(), "written": written, "notes_refreshed": str(notes) if refreshed else None,
           "agrees_with_shipped": agrees, "differences": differences or [], "run_dir": str(folder.target)}
    out["excluded"] = list(calib.exclude)
    if args.json:
        print(json_text(out))
        return 0
    print(report)
    if agrees:
        print(f"the rerun agrees with {model_path} within the reproduction tolerances: the files are left as they are"
              + (f" ({notes.name}'s report refreshed: its words had changed)" if refreshed else ""))
    elif differences:
        print(f"the rerun differs from {model_path}: " + "; ".join(differences[:3])
              + (f"; {len(differences) - 3} more" if len(differences) > 3 else ""))
    print(f"model file {'rewritten: ' + written if written else 'unchanged'}"
          f"{' (--dry-run or overrides given)' if not write else ''}; run folder: {folder.target}")
    return 0


def _check_rewrites(args, calib, model) -> None:
    """Before the fit: the files a calibration rewrites (its documented job) must be regular files, never a
    symlink (its target would be replaced by a plain file) or a device; and every fitted key must have a line
    the rewrite can write back."""
    from ..calibration import calibrate as cal
    from ..model import DEFAULT_MODEL_PATH
    from ..paper.tradeoff import calibration_notes
    from ..util.io import check_output_path

    model_path = Path(args.model) if args.model else DEFAULT_MODEL_PATH
    targets = [("--model", model_path), ("--model", model_path.with_suffix(".xml")),
               ("--calibration", calibration_notes(Path(calib.source)))]
    if args.pareto:
        here = Path(calib.source).parent
        targets += [("--calibration", here / "pareto.json"), ("--calibration", here / "pareto.png")]
    for _, path in targets:  # the shipped files of an installed package are never rewritten
        refuse_installed(path, "calibrate rewrites the model file, its MJCF and the calibration's report",
                         "add --dry-run (the fit and its report go to the run folder), or calibrate your own files "
                         "(suv-mj init my_car.toml, then --model my_car.toml and a copy of the calibration file)")
    for option, path in targets:
        if path == model_path or os.path.lexists(path):
            check_output_path(path, option, "file", force=True, allow=(path.parent,))
    if not args.pareto:
        with _refusing_files(args):
            cal.check_rewritable(model_path, model, calib)
