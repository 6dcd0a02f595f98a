"""The NVH lab's commands: ``hammer``, ``compare-test`` and ``compare`` (parse, call the lab, print, save).

``app.py`` registers them with one call (:func:`add_parsers`). The options they share with other commands
(``--uff``, ``--seed``) live in :mod:`suv_mj.cli.options`. Nothing heavy is imported at module level.
"""

from __future__ import annotations

from pathlib import Path

from .common import progress_line

__all__ = ["COMMANDS", "add_parsers", "cmd_compare", "cmd_compare_test", "cmd_hammer"]


def add_parsers(sub, common, parser_class) -> None:
    """Add ``compare-test``, ``hammer`` and ``compare`` to the subparsers ``sub``."""
    from .options import uff_option

    ct = sub.add_parser("compare-test", parents=[common],
                        help="a measured UFF file (FRFs 58 or modes 55) against the model: overlay, MAC, table")
    ct.add_argument("uff_file", type=Path, metavar="PATH.uff", help="the test's universal file")
    ct.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    _pairing_options(ct)
    hm = sub.add_parser("hammer", parents=[common],
                        help="virtual modal test: force pulses in MuJoCo, H1 FRFs (pyFRF), the modes they hold "
                             "(LSCF stabilisation charts, LSFD), paired with the model's")
    hm.add_argument("--at", default=None, metavar="BODY:x,y,z[:DIR]",
                    help="hammer point and direction (default: the driver seat, vertical)")
    hm.add_argument("--contact", type=float, default=3.0, metavar="MS",
                    help="half-sine contact time, 0.5-50 ms (default 3)")
    hm.add_argument("--hits", type=int, default=4, help="hits averaged (default 4)")
    hm.add_argument("--noise", type=float, default=0.005, help="measurement noise, relative RMS (default 0.005)")
    hm.add_argument("--seed", type=int, default=0, help="random seed of force levels and noise (default 0)")
    hm.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    uff_option(hm, "the measurement points (15) and the H1 FRFs (58)")
    _pairing_options(hm)
    cmp_ = sub.add_parser("compare", help="differences between two run folders: levels, modes by id, FRF, model keys")
    cmp_.add_argument("run_a", type=Path, metavar="RUN_A", help="the first run folder (the reference)")
    cmp_.add_argument("run_b", type=Path, metavar="RUN_B", help="the second run folder")
    cmp_.add_argument("--out", type=Path, default=None, help="folder for compare.json/.png/.txt (default runs/<timestamp>)")
    cmp_.add_argument("--json", action="store_true", help="print one JSON object on stdout, nothing else")


def _pairing_options(p) -> None:
    """``--frequency-window PCT`` and ``--min-mac X``: the pairing rule of test and model modes (lab.pairing)."""
    p.add_argument("--frequency-window", type=float, default=30.0, metavar="PCT",
                   help="a test mode and a model mode pair only within this frequency window (per cent, default 30)")
    p.add_argument("--min-mac", type=float, default=0.5,
                   help="a test mode with a shape pairs only with a model mode of at least this MAC (default 0.5)")


def _check_pairing(args) -> tuple[float, float]:
    import math

    from .common import UsageError

    if not (math.isfinite(args.frequency_window) and 1 <= args.frequency_window <= 100):
        raise UsageError(f"--frequency-window {args.frequency_window:g}: choose 1-100 (per cent)")
    if not (math.isfinite(args.min_mac) and 0 < args.min_mac <= 1):
        raise UsageError(f"--min-mac {args.min_mac:g}: choose 0 < MAC <= 1")
    return args.frequency_window / 100, args.min_mac


def cmd_compare_test(args) -> int:
    """``suv-mj compare-test PATH.uff``: measured FRFs or modes against the model at the matching points."""
    from ..lab import labtest, uff
    from .common import load_model
    from ..util.runs import RunFolder

    window, min_mac = _check_pairing(args)
    model = load_model(args)
    folder = RunFolder(args.out)  # the output is checked (and claimed) before the file is read and compared
    content = uff.read(args.uff_file)
    return _save_and_print(args, folder, labtest.compare(model, content, source=str(args.uff_file), window=window,
                                                         min_mac=min_mac))


def cmd_hammer(args) -> int:
    """``suv-mj hammer``: the virtual hammer test, its mode table (beside Table 3 on the paper's vehicle), PNG, JSON,
    CSV and ``--uff``."""
    from ..lab import hammer, uff
    from ..dynamics import linear
    from .common import load_model
    from .options import check_uff_destination
    from ..analyses.points import parse_point, seat_point
    from ..util.runs import RunFolder

    window, min_mac = _check_pairing(args)
    model = load_model(args)
    point = parse_point(args.at, model, option="--at") if args.at else seat_point(model)
    settings = hammer.HammerSettings(contact_s=args.contact * 1e-3, hits=args.hits, noise=args.noise, seed=args.seed,
                                     window=window, min_mac=min_mac)
    settings.check()  # --contact, --seed (the bounds of study --seed), --hits, --noise: before any work
    folder = RunFolder(args.out)
    dest = check_uff_destination(args)
    if not args.json:
        progress_line(f"hammer at {point.label}: {settings.hits} hits of {args.contact:g} ms, simulating and identifying ...")
    from ..paper.vehicle import test_reference  # Table 3's experiment column, on the paper's vehicle only

    result = hammer.hammer_test(model, point, settings, sys=linear.linearize(model), reference=test_reference(model))
    extra = {}
    with folder:  # the UFF file is written inside: an interruption leaves neither it nor the folder
        result.save(folder)
        if dest is not None:
            extra["uff"] = str(uff.write(dest, result.uff_sets()))
    return _print(args, folder, result, extra)


def cmd_compare(args) -> int:
    """``suv-mj compare RUN_A RUN_B``: print, plot and save the differences between two run folders."""
    from ..lab.compare import compare
    from ..util.runs import RunFolder

    folder = RunFolder(args.out)
    return _save_and_print(args, folder, compare(args.run_a, args.run_b))


def _save_and_print(args, folder, result) -> int:
    """``result.save`` into the run ``folder``, then print its JSON or its table."""
    from ..util.io import json_text

    json_text(result.to_dict())  # a number that is not finite is refused before anything is written
    result.save(folder)
    return _print(args, folder, result)


def _print(args, folder, result, extra: dict | None = None) -> int:
    from ..util.io import json_text

    extra = extra or {}
    if args.json:
        print(json_text({**result.to_dict(), **extra, "run_dir": str(folder.target)}))
    else:
        print(result.table())
        print(f"  run folder: {folder.target}" + (f"; UFF {extra['uff']}" if "uff" in extra else ""))
    return 0


COMMANDS: dict = {"compare-test": cmd_compare_test, "hammer": cmd_hammer, "compare": cmd_compare}
