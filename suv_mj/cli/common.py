"""What the command modules share: the usage error, the one-line parser, model loading, progress lines.

``app.py`` and ``studies.py`` import this module; it imports neither, so the commands have no import cycle.
"""

from __future__ import annotations

import argparse
import sys

from ..util.errors import SuvMjError

__all__ = ["OPTIONS_GIVEN", "Parser", "UsageError", "add_design_option", "apply_design", "check_overrides", "load_model",
           "override_words", "progress_line", "refuse_installed",
           "report_mounts"]


class UsageError(SuvMjError):
    """Bad command-line input (exit status 2)."""


class _StoreOnce(argparse._StoreAction):
    """An option that takes one value: given twice with two values, it is refused (argparse would keep the last in
    silence: ``--design a --design b``, ``--rpm 800 --rpm 900``, ``--out a --out b``); twice with the same value
    is the same request."""

    def __call__(self, parser, namespace, values, option_string=None):
        seen = namespace.__dict__.setdefault(OPTIONS_GIVEN, {})
        if self.dest in seen and seen[self.dest][1] != values:
            first, _ = seen[self.dest]
            raise argparse.ArgumentError(self, f"given twice ({first} {_shown(seen[self.dest][1])}, then "
                                               f"{option_string} {_shown(values)}); give it once")
        seen[self.dest] = (option_string, values)
        setattr(namespace, self.dest, values)


#: Where :class:`_StoreOnce` notes what each option was given while one command line is parsed (removed after).
OPTIONS_GIVEN = "_options_given"


def _shown(value) -> str:
    from ..util.io import printable

    return printable(str(value))


class Parser(argparse.ArgumentParser):
    """The command line's parser: a usage error exits 2 in one line (module docstring), as every refusal does."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.register("action", None, _StoreOnce)  # every single-valued option of every command
        self.register("action", "store", _StoreOnce)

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
        check_overrides(args)
        return
    model = load(args.model)
    designs = model.designs
    where = args.model if args.model is not None else DEFAULT_MODEL_PATH.name
    if name not in designs:
        known = ", ".join(designs) if designs else "none: it has no [designs.<name>] table"
        raise UsageError(f"--design {name}: not a design of {where} (designs: {known})")
    check_overrides(args, designs[name].ratios)
    args.overrides = [("scale", f"{k}={r!r}") for k, r in designs[name].ratios.items()] + args.typed_overrides


#: The keys of the drive's speed: ``--rpm`` gives both (the engine speed, and the frequency from it).
_SPEED_KEYS = ("excitation.engine_speed", "excitation.frequency")


def check_overrides(args, design=()) -> None:
    """Refuse a model key given twice (:class:`UsageError`): by ``--design NAME`` (its keys, ``design``) and a
    ``--set``/``--scale``, or by two of those (two ``--scale`` would compound, a ``--set`` after another would
    replace it, without a word); a schema-1 alias is the same key as its schema-2 spelling. And ``--rpm`` beside a
    ``--set``/``--scale`` of the engine speed or the excitation frequency, which it would override in silence."""
    from ..model.schema1 import canonical_key

    seen = {canonical_key(k): f"--design {args.design}" for k in design}
    for op, text in args.typed_overrides:
        key = text.partition("=")[0].strip()
        canon = canonical_key(key)
        if canon in seen:
            raise UsageError(f"--{op} {_shown(key)}: given twice ({_shown(seen[canon])}, then --{op} {_shown(text)}); "
                             "give each key once")
        seen[canon] = f"--{op} {text}"
        if canon in _SPEED_KEYS and getattr(args, "rpm", None) is not None:
            raise UsageError(f"--rpm and --{op} {_shown(key)}: both set the engine's speed (--rpm N sets "
                             f"excitation.engine_speed and excitation.frequency); give one")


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


def load_model(args):
    """The model of ``--model`` with the ``--set``/``--scale`` overrides of ``args`` applied, validated, at ``--rpm``.

    A model the overrides make implausible (a part's frequency, a point, a zero stiffness) is refused naming them,
    not the file alone: ``suv_idle.toml with --scale suspension.front.stiffness=0.001: …``.
    """
    from ..model import ModelError, load, parse_override
    from ..model.speed import at_engine_speed
    from ..util.io import printable

    overrides = [parse_override(op, text) for op, text in args.overrides]
    try:
        model = load(args.model, overrides)
    except ModelError as exc:
        base = load(args.model)  # the file's own error, if it has one, as it is
        head = f"{base.source}: "
        if not overrides or not str(exc).startswith(head):
            raise
        raise ModelError(f"{base.source} with {printable(' '.join(override_words(args)))}: "
                         f"{str(exc)[len(head):]}") from None
    model = at_engine_speed(model, getattr(args, "rpm", None))
    report_mounts(model, quiet=getattr(args, "json", False))
    return model


_REPORTED: set[str] = set()


def report_mounts(model, *, quiet: bool = False):
    """The model's connector characteristics as they load (:func:`suv_mj.analyses.mount_report.mount_report`: each
    realisation's error, each static deflection; refused in one line where they cannot be met), printed on stderr
    once per model unless ``quiet``; returns the report (None for a model without characteristics or ``[static]``)."""
    from ..analyses.mount_report import mount_report

    report = mount_report(model)
    if report is not None and not quiet and model.digest not in _REPORTED:
        _REPORTED.add(model.digest)
        for line in report.table().splitlines():
            progress_line(f"suv-mj: {line}")
    return report


def progress_line(msg: str) -> None:
    """One line of progress on stderr (stdout stays the command's answer: ``--json`` prints nothing else there)."""
    print(msg, file=sys.stderr, flush=True)
