"""``suv-mj update TEST``: the model updated against a modal test, into a run folder (README: Updating against a test).

Parses, checks every input before the work starts (the variables, the output folder, the test file, that the
test pairs with the model), runs :func:`suv_mj.calibration.update.update` with a checkpoint kept beside the run
folder until it is complete, saves the result and prints its table or its headline JSON. The paper's optimum
(Table 4's ratios) is the paper's data: it is taken from :mod:`suv_mj.paper.tables` here and handed down.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["COMMANDS", "add_parser", "cmd_update"]

_CHECKPOINT = "update_checkpoint.jsonl"


def add_parser(sub, common) -> dict:
    """Add ``update`` to the subcommands ``sub`` (``common``: the shared --model/--set/--scale/--json parent);
    returns :data:`COMMANDS` for the caller to register."""
    p = sub.add_parser("update", parents=[common],
                       help="update the model against a modal test (UFF modes 55, UFF FRFs 58, or a TOML table of "
                            "frequencies by mode id): correlation before/after, updated model file, re-predictions")
    p.add_argument("test", type=Path, metavar="TEST",
                   help="the test: a .uff/.unv file with mode shapes (55) and nodes (15) or FRFs (58), or a .toml table "
                        "of measured frequencies by mode id")
    p.add_argument("--vars", dest="vars", action="append", default=[], metavar="KEY[:LO:HI]",
                   help="a variable to update (any mass, stiffness or damping; bounds as ratios to the model file's "
                        "value, default masses 0.8:1.2, others 0.5:2; they must contain 1); repeatable; default: "
                        "the model's design variables")
    p.add_argument("--setup", dest="setup", action="append", default=[], metavar="KEY[:LO:HI]",
                   help="a variable of the test's set-up rather than the vehicle (e.g. the support it stood on): "
                        "fitted like --vars, then left at its prior in the updated model and its re-predictions")
    p.add_argument("--max-evals", type=int, default=400,
                   help="residual evaluations of the fit in all (default 400)")
    p.add_argument("--frequency-window", type=float, default=30.0, metavar="PCT",
                   help="a test mode and a model mode pair only within this frequency window (per cent, default 30)")
    p.add_argument("--min-mac", type=float, default=0.5,
                   help="a test mode with a shape pairs only with a model mode of at least this MAC (default 0.5)")
    p.add_argument("--no-repredict", action="store_true",
                   help="leave out the design quantities re-predicted before and after (two study optimize runs)")
    p.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    p.add_argument("--resume", action="store_true",
                   help="continue the interrupted update of --out DIR from its checkpoint")
    return COMMANDS


def cmd_update(args) -> int:
    """Run ``suv-mj update`` (see the module's docstring)."""
    from ..analyses import modeid
    from ..calibration import update as up
    from ..calibration.correlate import no_pairs
    from ..calibration.update_fit import FitSettings
    from ..calibration.measured_modes import UpdateError
    from ..calibration.read import read_test
    from ..dynamics import linear
    from ..dynamics.assembly import assemble
    from ..dynamics.parametric import ParametricSystem
    from ..model import DEFAULT_MODEL_PATH, load
    from ..util.io import atomic_write_bytes, read_text
    from ..util.runs import RunFolder
    from .common import UsageError, load_model

    import math

    if not 1 <= args.max_evals <= 100000:
        raise UsageError(f"--max-evals {args.max_evals}: choose between 1 and 100000")
    if not (math.isfinite(args.frequency_window) and 1 <= args.frequency_window <= 100):
        raise UsageError(f"--frequency-window {args.frequency_window:g}: choose 1-100 (per cent)")
    if not (math.isfinite(args.min_mac) and 0 < args.min_mac <= 1):
        raise UsageError(f"--min-mac {args.min_mac:g}: choose 0 < MAC <= 1")
    if args.resume and args.out is None:
        raise UsageError("--resume needs --out DIR: the run folder of the interrupted update")
    model = load_model(args)
    model_path = Path(args.model) if args.model is not None else DEFAULT_MODEL_PATH
    file_model = load(model_path) if args.overrides else model
    text = read_text(model_path, str(model_path), UpdateError)
    sys_ = assemble(model)
    ps = ParametricSystem.build(model, sys_, keys=())  # the keys and present values: what the options are checked by
    space = up.variables(ps, args.vars, args.setup)
    folder = RunFolder(args.out)  # refuses an existing, non-empty folder or a protected place before any work
    from .studies import staging_folder

    staging = staging_folder(folder.target)
    if staging.exists() and not args.resume:
        raise UsageError(f"--out {folder.target}: an interrupted update is kept in {staging}; add --resume")
    md = linear.modes(sys_)
    ids = modeid.identify(model, sys_, md)
    say = (lambda m: None) if args.json else _say
    test = read_test(args.test, model, sys_, md, ids)  # an EMA identification of FRFs takes a few seconds
    settings = FitSettings(max_evals=args.max_evals, window=args.frequency_window / 100, min_mac=args.min_mac)
    if not up.correlation_of(model, test, min_mac=settings.min_mac, window=settings.window).pairs:
        raise no_pairs(test.source, settings.min_mac, settings.window)
    say(f"test {test.source}: {len(test.modes)} modes ({test.kind})")
    if not args.no_repredict:  # say beforehand what the re-predictions will take where it is long
        from ..calibration.predictions import estimate_seconds

        seconds = estimate_seconds(model)
        if seconds is not None and seconds > 20:
            from ..studies.sizes import Estimate

            _say(f"re-predictions (two study optimize searches of the design box): at most "
                 f"{Estimate(0, seconds, 0).text().split(' and ')[0]} on this machine; --no-repredict leaves them out")
    from ..paper.vehicle import paper_optimum

    reference = paper_optimum(model)  # the paper's optimum, re-predicted on the paper's vehicle only
    ratios = dict(reference.ratios) if reference is not None else None
    from ..util.runs import RunLock

    with RunLock(folder.target):  # a second run of the same --out (a --resume too) is refused while this one runs
        staging.mkdir(parents=True, exist_ok=True)
        checkpoint = staging / _CHECKPOINT
        result = up.update(model, test, space, settings=settings, paper_ratios=ratios, model_text=text,
                           file_model=file_model, checkpoint=checkpoint, progress=say,
                           predict=not args.no_repredict, progress_bars=not args.json)
        with folder:
            result.save(folder.path)
            atomic_write_bytes(folder.path / _CHECKPOINT, checkpoint.read_bytes())
        import shutil

        shutil.rmtree(staging, ignore_errors=True)  # the run folder now holds the checkpoint
    out = {**result.headline(), "model_file": str(folder.target / result.model_file_name),
           "run_dir": str(folder.target)}
    if args.json:
        from ..util.io import json_text

        print(json_text(out))
        return 0
    print(result.table())
    print(f"  updated model file: {out['model_file']}; run folder: {folder.target}")
    return 0


def _say(msg: str) -> None:
    from .common import progress_line

    progress_line(f"  {msg}")


COMMANDS = {"update": cmd_update}
