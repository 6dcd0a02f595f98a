"""The ``suv-mj`` command line: parse, call the library, print; bad input exits 2 with one line on stderr."""

from .app import entry, main

__all__ = ["entry", "main"]
