"""The update's checkpoint: a JSON-lines file, one record per finished stage, each keyed by what it depends on."""

from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["append_record", "read_records"]


def read_records(path) -> dict:
    """``{key: record}`` of the file's records (none if it does not exist); a line cut short is skipped."""
    done = {}
    if path is not None and Path(path).exists():
        for line in Path(path).read_text(encoding="utf-8").splitlines():
            try:
                rec = json.loads(line)
                done[rec["key"]] = rec
            except (ValueError, KeyError, TypeError):  # a line cut short by the crash: that stage runs again
                continue
    return done


def append_record(path, record: dict) -> None:
    """Append one record and put it on disk before the next stage starts."""
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(record) + "\n")
        fh.flush()
        os.fsync(fh.fileno())
