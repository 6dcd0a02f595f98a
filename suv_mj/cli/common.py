"""What the command modules share: the usage error, the one-line parser, model loading, progress lines.

``app.py`` and ``studies.py`` import this module; it imports neither, so the commands have no import cycle.
"""

from __future__ import annotations

import argparse
import sys

from ..util.errors import SuvMjError

__all__ = ["UsageError", "add_design_option", "apply_design", "override_words", "refuse_installed"]


class UsageError(SuvMjError):
    """Bad command-line input (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not usage + message
        raise UsageError(message)


def add_design_option(parser) -> None:
    """``--design NAME``: a named design of the model file (``[designs.<name>]``) applied before ``--set``/``--scale``."""
    parser.add_argument("--design", default=None, metavar="NAME",
                        help="apply the model file's named design [designs.NAME] (its factors as --scale, before "
                             "any --set/--scale), e.g. --design paper-optimum")


def apply_design(args) -> None:
    """Put the factors of ``--design NAME`` in front of ``args.overrides`` as ``--scale`` overrides, exact as the
    model file holds them, and keep what the user typed for labels (:func:`override_words`).

    A model without ``[designs]`` or a name it does not declare is refused (:class:`UsageError`, one line naming the
    designs the file has), before any work.
    """
    from ..model import DEFAULT_MODEL_PATH, load

    name = getattr(args, "design", None)
    args.typed_overrides = list(getattr(args, "overrides", []) or [])
    if name is None:
        return
    model = load(args.model)
    designs = model.designs
    where = args.model if args.model is not None else DEFAULT_MODEL_PATH.name
    if name not in designs:
        known = ", ".join(designs) if designs else "none: it has no [designs.<name>] table"
        raise UsageError(f"--design {name}: not a design of {where} (designs: {known})")
    args.overrides = [("scale", f"{k}={r!r}") for k, r in designs[name].ratios.items()] + args.typed_overrides


def override_words(args) -> list[str]:
    """What the user typed to make the variant: ``--design NAME`` and each ``--set``/``--scale``, in order."""
    words = [f"--design {args.design}"] if getattr(args, "design", None) else []
    typed = getattr(args, "typed_overrides", getattr(args, "overrides", []))
    return words + [f"--{op} {text}" for op, text in typed]


def refuse_installed(path, job: str, instead: str) -> None:
    """Refuse (:class:`UsageError`, one line) a rewrite of ``path`` when it is a file of the installed package: a
    command whose documented job is to rewrite the checkout's own files (``job``: "calibrate rewrites ...") does so
    only in a source checkout; ``instead`` says what to do (``--dry-run``, a copy from ``suv-mj init``)."""
    from pathlib import Path

    from ..model import shipped
    from ..util.io import printable, protected_roots

    package = protected_roots()["the package source"]
    target = Path(path).resolve()
    if shipped.checkout() is None and (target == package or package in target.parents):
        raise UsageError(f"{job} in place: {printable(str(path))} is a file of the installed package, not of a "
                         f"source checkout; {instead}")


def _load(args):
    """The model of ``--model`` with the ``--set``/``--scale`` overrides of ``args`` applied, validated, at ``--rpm``."""
    from ..model import load, parse_override
    from ..model.speed import at_engine_speed

    overrides = [parse_override(op, text) for op, text in args.overrides]
    return at_engine_speed(load(args.model, overrides), getattr(args, "rpm", None))


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
