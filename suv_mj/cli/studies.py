"""The ``suv-mj whatif`` and ``suv-mj study ...`` commands: parsers, run folders, resumable stores, printing.

Kept apart from ``app.py`` so that the main CLI stays small; ``app.py`` registers these parsers and
dispatches to :func:`cmd_whatif` and :func:`cmd_study`. A study stores each evaluated chunk in
``<parent>/.<name>.store/store.sqlite`` while it runs; ``--resume`` picks that up after an interruption, and
on success the store is copied into the run folder beside the tables and figures, and the staging removed.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from ..util.io import json_text
from ..util.numbers import fixed, signed

__all__ = ["STUDIES", "add_parsers", "cmd_study", "cmd_whatif", "staging_folder"]

#: study name → (module under suv_mj.studies, help)
STUDIES = {
    "added-mass": ("added_mass", "the model file's added-mass blocks at the idle frequency (as the paper's Fig. 18)"),
    "parametric": ("parametric", "each variable over 0.5-1.5 and over its bounds, others present (as the paper's Fig. 19)"),
    "doe": ("doe", "L27 orthogonal array and full 3^p factorial at the box's levels, ANOVA shares (as the paper's Fig. 20)"),
    "sensitivity": ("sensitivity", "ranking and shares from the factorial ANOVA, Sobol indices (SALib) beside them"),
    "optimize": ("optimize", "minimise the seat level in the design box (as the paper's Tables 4, 5 and "
                             "Fig. 21; its optimum beside, on its vehicle)"),
    "paths": ("paths", "connector forces into the floor and their contributions to the seat, present and optimum"),
}


def add_parsers(sub, common, parser_class) -> dict:
    """Add ``whatif`` and ``study`` to the subparsers ``sub`` of the main parser; returns the study subcommands'
    parsers by name (the shared options go on them: :func:`suv_mj.cli.options.add_options`)."""
    w = sub.add_parser(
        "whatif",
        parents=[common],
        help="baseline vs variant: seat level, change in dB, mode shifts; --cases FILE for a batch",
    )
    w.add_argument(
        "--cases",
        type=Path,
        default=None,
        metavar="FILE",
        help="named cases, .toml ([[case]] name/set/scale) or .csv (name, set:KEY, scale:KEY columns)",
    )
    w.add_argument("--time-domain", action="store_true",
                   help="with --cases: confirm every case in MuJoCo's time domain (default: the exact frequency "
                        "domain only; a single what-if always runs both)")
    w.add_argument("--out", type=Path, default=None, help="run folder (batch default runs/<timestamp>)")
    w.add_argument("--objective", default=None, metavar="WHAT", help=_OBJECTIVE_HELP + " (reported beside the seat level)")
    from .common import add_design_option

    add_design_option(w)
    from ..model.speed import add_rpm_option

    add_rpm_option(w, band=True)
    run_opts = parser_class(add_help=False)
    run_opts.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    run_opts.add_argument(
        "--resume", action="store_true", help="continue the interrupted study of --out DIR from its stored results"
    )
    run_opts.add_argument("--workers", type=int, default=1, metavar="N", help="local worker processes (default 1)")
    run_opts.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the chunks on an existing Dask distributed scheduler, e.g. tcp://host:8786",
    )
    s = sub.add_parser("study", help="the design studies (the paper's sec. 5) on the model's design variables")
    studies = s.add_subparsers(dest="study", required=True, parser_class=parser_class, metavar="STUDY")
    parsers = {name: studies.add_parser(name, parents=[common, run_opts], help=h) for name, (_, h) in STUDIES.items()}
    parsers["parametric"].add_argument("--points", type=int, default=41, help="values per sweep (default 41)")
    parsers["sensitivity"].add_argument(
        "--sobol-n",
        type=int,
        default=1024,
        metavar="N",
        help="Sobol base sample (power of two; N*10 evaluations; default 1024)",
    )
    for name in ("sensitivity", "optimize"):
        parsers[name].add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    for name, parser in parsers.items():
        add_rpm_option(parser, band=name == "optimize")
    parsers["optimize"].add_argument(
        "--write-design", default=None, metavar="NAME",
        help="write the optimum's factors into the model file (--model, default the shipped suv_idle) as its named "
             "design [designs.NAME], replacing that table only (then --design NAME applies it)")
    for name in ("parametric", "optimize"):
        parsers[name].add_argument("--objective", default=None, metavar="WHAT", help=_OBJECTIVE_HELP)
    parsers["parametric"].add_argument(
        "--time-domain", action="store_true",
        help="every design in MuJoCo's time domain (batched rollouts, every order of an engine model) instead of the "
             "frequency domain; at most 20000 designs")
    parsers["parametric"].add_argument("--threads", type=int, default=2, metavar="N",
                                       help="with --time-domain: rollout threads per batch (default 2)")
    parsers["optimize"].add_argument(
        "--band-objective", choices=("max", "mean"), default="max",
        help="with --rpm-band: minimise the worst case (max, default) or the mean level over the band")
    return parsers


_OBJECTIVE_HELP = ("seat (default: the main order's vertical seat level), order:K (engine order K at the seat) or "
                   "weighted-rms (the ISO 2631-1 vibration total value at the seat, three axes, as a level)")
#: The most designs a time-domain study evaluates (each a few seconds simulated).
MAX_TIME_DOMAIN_DESIGNS = 20000


# ------------------------------------------------------------------------------------------ whatif
def cmd_whatif(args) -> int:
    """``suv-mj whatif``: one variant (``--set``/``--scale``) or a ``--cases`` file against the baseline."""
    from .common import UsageError, load_model
    from ..util.io import atomic_write_json
    from ..model import load, parse_override
    from ..util.runs import RunFolder
    from ..model.speed import at_engine_speed
    from ..studies import StudyError, whatif

    if args.cases is not None and args.overrides:
        raise UsageError("whatif: give --cases FILE or --design/--set/--scale overrides, not both")
    if args.cases is not None and args.rpm_band is not None:
        raise UsageError("whatif: --rpm-band works with --set/--scale, not with --cases")
    if args.cases is not None and getattr(args, "response_points", None):
        raise UsageError("whatif: --point works with --set/--scale, not with --cases (a batch reports the seat and the "
                         "cabin floor)")
    if args.cases is None and not args.overrides:
        raise UsageError("whatif: nothing to change: give --design NAME, --set KEY=VALUE or --scale KEY=FACTOR, "
                         "or --cases FILE")
    if args.time_domain and args.cases is None:
        raise UsageError("--time-domain: only with --cases FILE (a single what-if always runs in the time domain)")
    if args.objective is not None and args.cases is not None:
        raise UsageError("whatif: --objective works with --set/--scale, not with --cases (a batch reports the seat and "
                         "the cabin floor)")
    if args.cases is None:
        from .options import point_lines, points_from, whatif_points

        overrides = [parse_override(op, text) for op, text in args.overrides]
        variant = load_model(args)  # validates every override before anything runs
        folder = RunFolder(args.out) if args.out is not None else None
        base = at_engine_speed(load(args.model), args.rpm)
        pts = points_from(args, base)
        from ..studies.objectives import objective_change, parse_objective

        quantity = parse_objective(args.objective, base)  # checked before any work
        result = whatif.run(base, overrides, name=getattr(args, "design", None) or "variant")  # --design: its name
        from ..analyses.cabin import cabin_floor_change

        out = {**result.to_dict(), **whatif_points(base, variant, pts)}
        out.update(cabin_floor_change(base, overrides))  # the RMS over the floor that carries the seat
        if quantity is not None:
            out.update(objective_change(base, variant, quantity))
        band_text = ""
        if args.rpm_band is not None:
            from ..analyses.sweep import band_summary

            band = band_summary(base, base.with_overrides(overrides), args.rpm_band)
            out.update(band.to_dict())
            band_text = band.table()
        if folder is not None:
            with folder:
                atomic_write_json(folder.path / "whatif.json", {**out, **_provenance(args, base)})
            out["run_dir"] = str(folder.target)
        if args.json:
            print(json_text(out))
        else:
            print(result.table())
            where = base.seat.body.replace("_", " ")
            if out["cabin_floor_db"] is None:
                print(f"  cabin floor (RMS over the {where}): no vertical motion at its measurement points")
            else:
                print(f"  cabin floor (RMS over the {where}): {fixed(out['cabin_floor_db'])} dB "
                      + (f"(change {signed(out['cabin_floor_delta_db'])} dB)" if out["cabin_floor_delta_db"] is not None
                         else "(the present design's has no vertical motion)"))
            if band_text:
                print(band_text)
            if quantity is not None:
                o = out["objective"]
                print(f"  {o['label']}: {fixed(o['baseline_db'])} dB -> {fixed(o['variant_db'])} dB "
                      f"(change {signed(o['delta_db'])} dB, frequency domain)")
            for line in point_lines(out):
                print(line)
            if folder is not None:
                print(f"  run folder: {folder.target}")
        return 0
    from ..studies import whatif_batch

    try:
        cases = whatif.read_cases(args.cases)
    except StudyError as exc:
        raise UsageError(str(exc)) from None
    model = at_engine_speed(load(args.model), args.rpm)
    folder = RunFolder(args.out)
    try:
        batch = whatif_batch.run(model, cases, progress=True, time_domain=args.time_domain)
    except StudyError as exc:  # too many cases: refused before any work
        raise UsageError(str(exc)) from None
    with folder:
        batch.save(folder, _provenance(args, model), progress=True)
    whatif_batch.print_batch(batch, as_json=args.json, extra={"run_dir": str(folder.target)})
    if not args.json:
        print(f"  run folder: {folder.target} (whatif.csv, whatif.json)")
    return 0


def _provenance(args, model) -> dict:
    from ..util.runs import package_versions

    return {
        "model": {"path": model.source, "digest": model.digest},
        "overrides": [f"--{op} {text}" for op, text in args.overrides],
        **({"design": args.design} if getattr(args, "design", None) else {}),
        "versions": package_versions(),
    }


# ------------------------------------------------------------------------------------------ study
#: Bounds of ``--sobol-n``: Saltelli's sampling is balanced at powers of two; below 64 base samples the
#: first-order estimates of eight inputs scatter outside [0, 1] (1.19 and 1.57 at N = 3).
SOBOL_MIN, SOBOL_MAX = 64, 2**16
#: Values per parametric sweep: 8 variables × 2 ranges × points designs, each one solve of the model.
MAX_POINTS = 10001


def staging_folder(target: Path) -> Path:
    """Where a study writing the run folder ``target`` keeps its store until it finishes (what ``--resume`` reads)."""
    return target.parent / f".{target.name}.store"


def cmd_study(args) -> int:
    """``suv-mj study NAME``: run one design study into a run folder, resumable from its store."""
    from .common import UsageError, load_model
    from ..util.runs import RunFolder, RunLock
    from ..studies import StudyError, sizes

    if args.scheduler is not None and args.workers != 1:
        raise UsageError("--workers and --scheduler: give one (the scheduler's workers do the work)")
    try:
        sizes.check_workers(args.workers)
    except StudyError as exc:
        raise UsageError(str(exc)) from None
    if args.resume and args.out is None:
        raise UsageError("--resume needs --out DIR, the run folder the interrupted study was writing")
    if getattr(args, "band_objective", "max") != "max" and getattr(args, "rpm_band", None) is None:
        raise UsageError("--band-objective: only with --rpm-band LOW:HIGH")
    if not 2 <= getattr(args, "points", 2) <= MAX_POINTS:
        raise UsageError(f"--points {args.points}: choose between 2 and {MAX_POINTS} values per sweep")
    if not 0 <= getattr(args, "seed", 0) < 2**32:
        raise UsageError(f"--seed {args.seed}: choose a seed between 0 and {2**32 - 1}")
    n = getattr(args, "sobol_n", SOBOL_MIN)
    if n < SOBOL_MIN or n & (n - 1) or n > SOBOL_MAX:
        raise UsageError(f"--sobol-n {n}: Saltelli's estimator needs a power of two from {SOBOL_MIN} to {SOBOL_MAX} "
                         f"(smaller samples give first-order indices outside [0, 1]); e.g. --sobol-n 1024")
    design_file = _check_write_design(args)
    model = load_model(args)
    if design_file is not None:  # the file it rewrites: writable, its [designs] replaceable in place
        from ..model.designs import check_target

        design_file = check_target(design_file, args.write_design)
    folder = RunFolder(args.out)  # refuses a non-empty folder before anything runs
    if args.resume and not staging_folder(folder.target).exists():
        raise UsageError(f"--resume: --out {folder.target} holds no interrupted study (no {staging_folder(folder.target).name} "
                         "beside it: nothing to resume); drop --resume")
    with RunLock(folder.target):  # a second run of the same --out (a --resume too) is refused while this one runs
        try:
            plan = _plan(args, model)  # the method's limits, every size and the scheduler: checked before any work
        except StudyError as exc:
            raise UsageError(str(exc)) from None
        return _study_locked(args, model, folder, plan, design_file)


def _check_write_design(args):
    """The model file ``--write-design NAME`` rewrites, checked before any work (None without the option)."""
    import re

    from .common import UsageError
    from ..model import DEFAULT_MODEL_PATH

    name = getattr(args, "write_design", None)
    if name is None:
        return None
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]*", name):
        raise UsageError(f"--write-design {name!r}: a design name is a letter, then letters, digits, _ and -")
    for flag, given in (("--set/--scale/--design", bool(args.overrides)), ("--rpm", args.rpm is not None),
                        ("--rpm-band", args.rpm_band is not None),
                        ("--point", bool(getattr(args, "response_points", None))), ("--vars", bool(args.vars))):
        if given:
            raise UsageError(f"--write-design and {flag}: a named design holds the seat-level optimum of the model "
                             "file as it is (at its own idle speed), over its declared design variables")
    path = args.model if args.model is not None else DEFAULT_MODEL_PATH
    from .common import refuse_installed

    refuse_installed(path, f"--write-design {name} rewrites the model file",
                     "write the design into your own copy (suv-mj init my_car.toml --from NAME, then "
                     "--model my_car.toml)")
    if not path.is_file() or path.is_symlink() or path.suffix != ".toml":
        raise UsageError(f"--write-design: {path} is not a regular model file (.toml) to write the design into")
    return path


def _write_design(args, target, result, space_label: str) -> str:
    """Write the optimum's factors into the model file as ``[designs.<name>]``; return the line that says so."""
    from ..model.designs import write_design

    path = target.path
    ratios = {k: float(r) for k, r in zip(result.keys, result.optimum_ratios)}
    source = (f"computed: suv-mj study optimize --write-design {args.write_design} (the seat level at the idle "
              f"frequency minimised in {space_label}, seed {args.seed}; ratio to the present value)")
    write_design(path, args.write_design, ratios, source,
                 f"the seat-level optimum in {space_label}, written by suv-mj study optimize", target=target)
    return f"  named design [designs.{args.write_design}] written into {path} (--design {args.write_design})"


def _plan(args, model) -> dict:
    """What the study runs on (objective, context, fast path, design space), its sizes checked against its method's
    limits, and the scheduler reached (a wrong address or one without workers is refused here)."""
    from ..analyses import points
    from ..analyses.context import AnalysisContext
    from ..dynamics.parametric import ParametricSystem
    from ..analyses.cabin import floor_bodies
    from ..paper import vehicle
    from ..studies import StudyError, cluster, robust, runner, sizes
    from ..studies._common import objective_label
    from ..studies.design import DesignSpace

    from .options import study_objective, study_space

    target = study_objective(args, model)  # --point: the objective (default the driver seat, vertical)
    from ..studies.objectives import parse_objective

    quantity = parse_objective(getattr(args, "objective", None), model)
    if quantity is not None and quantity.kind == "weighted" and target is not None:
        raise StudyError(f"--objective weighted-rms and --point {target.label}: the weighted r.m.s. is the seat's, in "
                         "three axes; drop one")
    if quantity is not None and getattr(args, "rpm_band", None) is not None:
        raise StudyError("--objective and --rpm-band: the band objective is the seat level over the band; drop one")
    if getattr(args, "time_domain", False) and target is not None:
        raise StudyError(f"--time-domain and --point {target.label}: the time domain reads the seat's accelerometer; "
                         "drop --point")
    floor = floor_bodies(model)
    if args.study == "paths" and target is not None and target.body not in floor:
        raise StudyError(f"--point {target.label}: study paths needs a point on the floor ({', '.join(floor)}): "
                         "the paths are the connector forces into the floor")
    ctx = AnalysisContext(model)  # compiled and linearised once for the whole study
    ps = ctx.parametric if target is None else ParametricSystem.build(
        model, sys=points.retarget(model, ctx.system, target))
    band = getattr(args, "rpm_band", None) if args.study == "optimize" else None
    if args.study == "added-mass":  # its blocks are the model file's; the study varies those bodies' masses
        import numpy as np

        from ..studies.added_mass import blocks

        keys = tuple(f"{b}.mass" for b in blocks(model))  # none declared: refused here, before any work
        space = DesignSpace(keys, np.array([ps.present[k] for k in keys]), np.ones(len(keys)), np.ones(len(keys)))
    else:  # --vars, or the model file's design variables (Table 4's box on the paper's vehicle)
        space = study_space(args, ps) or vehicle.design_space(ps, study=f"study {args.study}")
    if band is None:
        kernel = runner.probe_kernel(ps, space.keys)
    else:  # the band objective: every design over the band's speeds
        kernel = robust.band_kernel(ps, space.keys, band)
    sizes.check_study(args.study, len(space.keys), points=getattr(args, "points", 41),
                      sobol_n=getattr(args, "sobol_n", 1024), band=band is not None, kernel=kernel,
                      present=space.present)
    if getattr(args, "time_domain", False):
        designs = 1 + 2 * len(space.keys) * args.points
        if designs > MAX_TIME_DOMAIN_DESIGNS:
            raise StudyError(f"study parametric --time-domain: {designs:,} designs, more than the "
                             f"{MAX_TIME_DOMAIN_DESIGNS:,} a time-domain study evaluates; use fewer --points or --vars")
        if not 1 <= args.threads <= 64:
            raise StudyError(f"--threads {args.threads}: choose 1-64 rollout threads")
    if args.scheduler is not None:
        cluster.close(*cluster.connect(args.scheduler))
    return {"target": target, "objective": objective_label(target), "context": ctx, "ps": ps, "space": space,
            "quantity": quantity,
            "reference": vehicle.paper_optimum(model), "columns": vehicle.table5_columns(model)}


def _study_locked(args, model, folder, plan, design_file=None) -> int:
    """The body of :func:`cmd_study`, run while the run folder's lock is held."""
    import importlib

    from .common import UsageError
    from ..studies import StudyError
    from ..studies.cluster import ClusterError
    from ..studies.store import Store

    staging = staging_folder(folder.target)
    if staging.exists() and not args.resume:
        raise UsageError(
            f"--out {folder.target}: an interrupted study left its results in {staging}; "
            "add --resume to continue it, or remove that folder"
        )
    resumed = staging.exists()
    staging.mkdir(parents=True, exist_ok=True)
    store_path = staging / "store.sqlite"
    module = importlib.import_module(f"suv_mj.studies.{STUDIES[args.study][0]}")
    store = Store(store_path)
    try:
        if resumed:
            print(f"suv-mj: resuming from {store.count(model.digest)} stored designs in {store_path}", file=sys.stderr)
        result, extra = _run_study(args, module, model, store, plan)
    except BaseException as exc:
        kept = store.count()
        store.close()
        if not kept:
            shutil.rmtree(staging, ignore_errors=True)  # nothing to resume: leave nothing behind
        if isinstance(exc, ClusterError):
            resume = f"suv-mj study {args.study} --out {folder.target} --resume"
            raise UsageError(
                f"{exc}; the store is intact ({kept} evaluated designs in {store_path}): rerun the same command with "
                f"--resume (`{resume}` and the same options) to continue" if kept else
                f"{exc}; nothing had been stored yet: rerun the same command once the cluster is back"
            ) from None
        if isinstance(exc, StudyError):
            raise UsageError(str(exc)) from None
        if isinstance(exc, KeyboardInterrupt) and kept:
            print(f"suv-mj: {kept} evaluated designs kept in {store_path}; add --resume to continue", file=sys.stderr)
        raise
    extra = {"objective": extra["objective"]} if extra.get("objective") else {}
    try:
        with folder:
            result.save(folder, {**extra, **_provenance(args, model)})
            store.backup(folder.path / "store.sqlite")
    except OSError as exc:
        raise UsageError(
            f"--out {folder.target}: cannot finish the run folder ({exc.strerror or exc}); "
            "was the study finished by another run?"
        ) from None
    finally:
        store.close()
    shutil.rmtree(staging, ignore_errors=True)
    written = _write_design(args, design_file, result, plan["space"].label) if design_file is not None else None
    out = {**result.to_dict(), **extra, "run_dir": str(folder.target)}
    if written is not None:
        out["design_written"] = {"name": args.write_design, "model": str(design_file.path)}
    if args.json:
        print(json_text(out))
    else:
        print(result.table())
        if getattr(result, "guide", ""):
            print()
            print(result.guide)
        print(f"\n  run folder: {folder.target}")
        if written is not None:
            print(written)
    return 0


def _run_study(args, module, model, store, plan):
    """Run the study (its design guide comes with its result), all through the same store."""
    from ..studies import optimize

    target, objective, ctx, ps, space = (plan[k] for k in ("target", "objective", "context", "ps", "space"))
    paper = dict(reference=plan["reference"], columns=plan["columns"])  # the paper's optimum and Table 5, on its vehicle
    kw = dict(store=store, workers=args.workers, scheduler=args.scheduler, progress=True, ps=ps)
    extra = {} if target is None else {"objective": target.to_dict()}
    name = args.study
    if name == "added-mass":
        return module.run(model, objective=objective, **kw), extra
    if name == "parametric":
        return module.run(model, points=args.points, space=space, objective=objective, quantity=plan["quantity"],
                          time_domain=args.time_domain, threads=args.threads, **kw), extra
    if name == "sensitivity":
        return module.run(model, sobol_n=args.sobol_n, seed=args.seed, space=space, objective=objective, **kw), extra
    if name == "doe":
        return module.run(model, space=space, objective=objective, **kw), extra
    if name == "optimize" and args.rpm_band is not None:
        from ..studies import robust

        return robust.run(model, band=args.rpm_band, objective=args.band_objective, seed=args.seed, probe=target,
                          space=space, **paper, **kw), extra
    if name == "optimize":
        return module.run(model, seed=args.seed, probe=target, context=ctx, space=space, quantity=plan["quantity"],
                          **paper, **kw), extra
    # paths: the optimum of the --vars box, then the forces into the floor of the three designs
    o = optimize.run(model, confirm=False, space=space, probe=target, context=ctx, **paper, **kw)
    return module.run(model, optimum=o, objective=objective, **kw), extra
