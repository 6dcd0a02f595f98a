"""Resumable work: one JSON line per finished stage, keyed by what its result depends on — a calibration's start,
a Pareto weight, an update's round of the fit or its re-prediction of the design quantities.

A line is appended and flushed to disk as soon as its stage ends; a rerun finds the lines whose key matches and
does not run them again, so an interrupted calibration or update resumes where it stopped. A line cut short by a
crash is skipped (that stage runs again); a line of another model, other settings or another start is never used.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

__all__ = ["Checkpoint", "key"]


def key(*parts) -> str:
    """SHA-256 of the JSON of ``parts``: everything a stage's result depends on."""
    return hashlib.sha256(json.dumps(list(parts)).encode()).hexdigest()


class Checkpoint:
    """The finished stages in a JSON-lines file (``path`` None: nothing is kept; every stage runs)."""

    def __init__(self, path: str | Path | None):
        self.path = None if path is None else Path(path)
        self.done: dict[str, dict] = {}
        if self.path is not None and self.path.exists():
            for line in self.path.read_text(encoding="utf-8").splitlines():
                try:
                    rec = json.loads(line)
                    self.done[rec["key"]] = rec
                except (ValueError, KeyError, TypeError):  # a line cut short by the crash: run that fit again
                    continue

    def get(self, k: str) -> dict | None:
        """The record of the fit keyed ``k``, if it finished before."""
        return self.done.get(k)

    def add(self, k: str, record: dict) -> None:
        """Keep ``record`` under ``k``: one line, flushed and synced at once."""
        rec = {"key": k, **record}
        self.done[k] = rec
        if self.path is None:
            return
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
