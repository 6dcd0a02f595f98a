"""``python -m suv_mj.cli.app``: the ``suv-mj`` command, as the console script runs it."""

from .app import entry

entry()
