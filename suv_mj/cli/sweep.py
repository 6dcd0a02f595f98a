"""The ``suv-mj sweep`` command: seat level against engine speed (frequency domain; ``--time-domain`` adds a run-up)."""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["add_parser", "cmd_sweep"]

DEFAULT_RPM = "650:1100"


def add_parser(sub, common) -> None:
    """Add ``sweep`` to the subparsers ``sub`` of the main parser (``common``: --model/--set/--scale/--json)."""
    from ..model.speed import rpm_range_type

    p = sub.add_parser("sweep", parents=[common],
                       help="seat level vs engine speed (order frequency), band marked; CSV, PNG, JSON, Campbell view")
    p.add_argument("--rpm", dest="sweep_rpm", type=rpm_range_type("--rpm"), default=None, metavar="LOW:HIGH",
                   help=f"engine speeds to sweep (default {DEFAULT_RPM})")
    p.add_argument("--points", type=int, default=451, metavar="N", help="number of speeds (default 451: 1 rpm steps)")
    p.add_argument("--rpm-band", type=rpm_range_type("--rpm-band"), default=None, metavar="LOW:HIGH",
                   help="the idle-speed band to mark and summarise (default: the model's idle speed ± 50 rpm)")
    p.add_argument("--time-domain", action="store_true",
                   help="also run the engine up through the speeds in MuJoCo and track the order")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="run-up duration, 0.5-600 s; default: the recommended sweep rate over the speed range "
                        "(the same bounds)")
    p.add_argument("--no-record", action="store_true", help="with --time-domain: skip the run-up's Rerun recording")
    p.add_argument("--point", dest="response_points", action="append", default=[], metavar="BODY:x,y,z[:DIR]",
                   help="sweep the level at this point (m, global at rest) in direction DIR (x, y, z or dx,dy,dz; "
                        "default z) instead of the seat's")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/<timestamp>)")
    from .common import add_design_option

    add_design_option(p)


def cmd_sweep(args) -> int:
    """``suv-mj sweep``: validate, sweep, write the folder, print."""
    from .common import UsageError, load_model, override_words
    from ..model import load
    from ..util.io import json_text
    from ..util.runs import RunFolder
    from ..model.speed import parse_rpm_range

    if not 2 <= args.points <= 10**6:
        raise UsageError(f"--points {args.points}: choose between 2 and 1000000")
    rpm = args.sweep_rpm or parse_rpm_range(DEFAULT_RPM)
    if args.duration is not None and not args.time_domain:
        raise UsageError("--duration: only with --time-domain")
    if args.no_record and not args.time_domain:
        raise UsageError("--no-record: only with --time-domain (the frequency-domain sweep writes no recording)")
    variant = load_model(args)
    base = load(args.model) if args.overrides else variant
    plan = None
    if args.time_domain:  # the run-up's size, given or derived from --rpm, is bounded before any work
        from ..analyses import runup

        plan = runup.plan_run_up(variant, rpm, args.duration)
    from .options import points_from

    pts = points_from(args, base)
    if len(pts) > 1:
        raise UsageError("--point: a sweep follows one response; give --point once")
    if pts and args.time_domain:
        raise UsageError("--point: the run-up (--time-domain) tracks the seat's accelerometer; sweep a point "
                         "in the frequency domain only")
    folder = RunFolder(args.out)
    from ..analyses import sweep as sw

    contexts = {}
    if pts:  # the response at the point: the linear systems' output row moved there
        from ..dynamics import linear
        from ..analyses import points
        from ..analyses.context import AnalysisContext

        contexts = {"context": AnalysisContext(base, points.retarget(base, linear.linearize(base), pts[0]))}
        if args.overrides:
            contexts["variant_context"] = AnalysisContext(
                variant, points.retarget(variant, linear.linearize(variant), pts[0]))
    label = " ".join(override_words(args))
    from dataclasses import replace

    result = sw.sweep(base, rpm, args.points, variant=variant if args.overrides else None, variant_label=label,
                      band=args.rpm_band, **contexts)
    if pts:
        result = replace(result, response=f"point {pts[0].label}")
    if plan is not None:
        if not args.json:
            print(f"suv-mj: run-up {rpm[0]:g} -> {rpm[1]:g} rpm in MuJoCo, {plan.estimate()} ...", file=sys.stderr)
        result = replace(result, runup=_run_up(variant, rpm, plan.duration, not args.json))
    json_text(result.to_dict())  # a level that is not finite is refused before anything is written
    with folder:
        result.save(folder)
        if result.runup is not None and not args.no_record:
            from ..recording.runup_record import record_run_up

            record_run_up(variant, result.runup, folder.path / "runup.rrd")
    from .common import report_mounts

    mounts = report_mounts(variant, quiet=True)  # each realisation's error and static deflection, as loaded
    out = {**result.to_dict(), **({"point": pts[0].to_dict()} if pts else {}),
           **({"mounts": mounts.to_dict()} if mounts is not None else {}), "run_dir": str(folder.target)}
    if args.json:
        print(json_text(out))
    else:
        print(result.table())
        if pts:
            print(f"  response at --point {pts[0].label} (the seat_level_db columns hold its level)")
        print(f"  run folder: {folder.target} (sweep.csv, sweep.json, sweep.png, campbell.png"
              + (", runup.csv" + ("" if args.no_record else ", runup.rrd") + ")" if result.runup is not None else ")"))
    return 0


def _run_up(model, rpm, duration: float, bar: bool):
    """The MuJoCo run-up with a progress bar on stderr (shown once it has taken a second)."""
    from tqdm import tqdm

    from ..analyses import runup

    with tqdm(total=None, desc="run-up", unit="step", unit_scale=True, file=sys.stderr, delay=1.0, leave=False,
              disable=not bar, dynamic_ncols=True) as pbar:
        def progress(done: int, total: int) -> None:
            pbar.total = total
            pbar.update(done - pbar.n)

        return runup.run_up(model, rpm, duration, progress=progress)
