"""What the command modules share: the usage error, the one-line parser, model loading, progress lines.

``app.py`` and ``studies.py`` import this module; it imports neither, so the commands have no import cycle.
"""

from __future__ import annotations

import argparse
import sys

from ..util.errors import SuvMjError

__all__ = ["UsageError"]


class UsageError(SuvMjError):
    """Bad command-line input (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not usage + message
        raise UsageError(message)


def _load(args):
    """The model of ``--model`` with the ``--set``/``--scale`` overrides of ``args`` applied, validated, at ``--rpm``."""
    from ..model import load, parse_override
    from ..model.speed import at_engine_speed

    overrides = [parse_override(op, text) for op, text in args.overrides]
    return at_engine_speed(load(args.model, overrides), getattr(args, "rpm", None))


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
