"""The ``suv-mj transient NAME`` command: a start, a stop, an A/C engagement (or a transient the model file declares)
in MuJoCo, the seat in three axes, the peak and the MTVV; saved as it goes, progress on stderr."""

from __future__ import annotations

from pathlib import Path

__all__ = ["add_parser", "cmd_transient"]


def add_parser(sub, common) -> dict:
    """Add ``transient`` to the subparsers ``sub``; returns ``{"transient": cmd_transient}``."""
    p = sub.add_parser("transient", parents=[common],
                       help="an engine transient (start, stop, ac-on, or one the model declares) in MuJoCo: the seat "
                            "in three axes, peak, MTVV (ISO 2631-1), figure and recording")
    p.add_argument("name", metavar="NAME", help="start, stop, ac-on, or a [transients.<name>] of the model file")
    p.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    p.add_argument("--no-record", action="store_true", help="skip the Rerun recording and transient.png")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run of the same --out from its checkpoint")
    from .common import add_design_option

    add_design_option(p)
    return {"transient": cmd_transient}


def cmd_transient(args) -> int:
    """``suv-mj transient``: every input checked first (the model declares an engine, the name is a transient, the
    run folder can be written), then the run, chunk by chunk, its checkpoint beside the run folder."""
    import sys

    from .common import UsageError, load_model, override_words
    from ..analyses import transient as tr
    from ..util.io import json_text
    from ..util.runs import RunFolder

    model = load_model(args)
    profile = tr.transient_of(model, args.name)  # no engine, an unknown name: one line, before any work
    if args.resume and args.out is None:
        raise UsageError("--resume: give the --out of the run to resume")
    folder = RunFolder(args.out)
    ex = model.excitation
    checkpoint = tr.Checkpoint(folder.target, {"model": model.digest, "transient": args.name,
                                               "time": profile.time.tolist(), "speed": profile.speed.tolist(),
                                               "steps_per_order_period": ex.steps_per_order_period,
                                               "max_order": ex.max_order})
    if not args.resume and checkpoint.path.exists():
        raise UsageError(f"--out {args.out}: an interrupted transient is kept in {checkpoint.path}; add --resume")
    show = not args.json

    def progress(done: float, total: float) -> None:
        if show:
            print(f"\r  transient {args.name}: {done:6.2f} of {total:.2f} s simulated", end="", file=sys.stderr,
                  flush=True)

    result = tr.transient(model, args.name, overrides=override_words(args), progress=progress,
                          checkpoint=checkpoint, resume=args.resume)
    if show:
        print(file=sys.stderr)
    json_text(result.to_dict())  # a value that is not finite is refused before anything is written
    from ..recording.axes import save_transient_recording

    result.save(folder, record=not args.no_record, recorder=save_transient_recording)
    checkpoint.remove()
    out = {**result.to_dict(), "run_dir": str(folder.target)}
    if args.json:
        print(json_text(out))
        return 0
    print(result.table())
    print(f"  run folder: {folder.target}")
    return 0
