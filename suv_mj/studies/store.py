"""The results store: one SQLite file (WAL mode) of evaluated designs, keyed by a hash of model and design.

A study commits each chunk of designs in one transaction as it completes, so a study killed at any point
keeps every finished chunk, and a resumed study evaluates only what is missing. ``INSERT OR IGNORE`` on the
primary key makes two writers (two resumes of one study, two studies sharing a folder) safe: each design is
stored once, whoever finishes it first; WAL lets readers go on while one of them writes.

The write-ahead log is checkpointed into the database and truncated whenever it passes :data:`WAL_LIMIT`
(and when the store is closed): the designs' random hash keys make every chunk rewrite index pages all over
the file, so a log left to SQLite's automatic checkpoints grows to many times the database while a reader
keeps a snapshot open. A reader that holds a transaction open pins the log (SQLite cannot move past its
snapshot); the store then says so once on stderr and truncates the log at its first commit after the reader
lets go.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
import sys
import time
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

__all__ = ["WAL_LIMIT", "Store", "design_hashes"]

WAL_LIMIT = 8 * 2**20  #: bytes of write-ahead log past which the store checkpoints and truncates it
_CHECKPOINT_WAIT_MS = 100  # how long a checkpoint waits for a reader to let go before it tries again next commit

_SCHEMA = """
CREATE TABLE IF NOT EXISTS spaces (
    id     INTEGER PRIMARY KEY,
    model  TEXT NOT NULL,     -- Model.digest: SHA-256 of every resolved SI value
    keys   TEXT NOT NULL,     -- JSON list of the varied keys, in the order of x
    UNIQUE (model, keys)
);
CREATE TABLE IF NOT EXISTS results (
    design   BLOB PRIMARY KEY,  -- SHA-256 of the model digest, the keys and the design's exact float64 values
    space    INTEGER NOT NULL REFERENCES spaces (id),
    x        BLOB NOT NULL,     -- the SI values, little-endian float64 (numpy.frombuffer(x, '<f8'))
    level_db REAL NOT NULL,     -- seat level at the idle frequency, dB re the model's reference
    amp_re   REAL NOT NULL,     -- complex seat acceleration amplitude (peak), m/s^2
    amp_im   REAL NOT NULL,
    study    TEXT NOT NULL,
    created  REAL NOT NULL      -- Unix time
);
"""
_BATCH = 500  # designs per SELECT (well below SQLite's bound-variable limit)


def design_hashes(model: str, keys: Sequence[str], X: np.ndarray) -> list[bytes]:
    """SHA-256 per row of ``X`` (n×p, SI) over the model digest, the keys and the exact float64 bytes."""
    head = (model + json.dumps(list(keys))).encode()
    rows = np.ascontiguousarray(np.atleast_2d(np.asarray(X, dtype="<f8")))
    return [hashlib.sha256(head + r.tobytes()).digest() for r in rows]


class Store:
    """Append-only results of evaluated designs in ``path`` (created if missing).

    Use as a context manager, or call :meth:`close`. Safe to open from several processes at once.
    """

    def __init__(self, path: str | Path, *, timeout: float = 60.0):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, timeout=timeout, isolation_level=None)
        self._db.execute(f"PRAGMA busy_timeout={int(timeout * 1000)}")
        self._db.execute("PRAGMA journal_mode=WAL")
        # NORMAL keeps every committed chunk through a killed process (only an OS crash could lose the last one).
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute(f"PRAGMA journal_size_limit={WAL_LIMIT}")  # what a reset log is cut back to
        self._db.executescript(_SCHEMA)
        self._spaces: dict[tuple[str, str], int] = {}
        self._timeout_ms = int(timeout * 1000)
        self._wal = Path(f"{self.path}-wal")
        self._pinned = False

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._db is not None:
            try:
                self.checkpoint(force=True, quiet=True)
            finally:
                self._db.close()
                self._db = None

    def wal_bytes(self) -> int:
        """Size of the write-ahead log now (0 when there is none)."""
        try:
            return self._wal.stat().st_size
        except OSError:
            return 0

    def checkpoint(self, *, force: bool = False, quiet: bool = False) -> bool:
        """Copy the log into the database and truncate it, if it passed :data:`WAL_LIMIT` (or ``force``).

        Returns False if a reader's open transaction pinned the log (it is then left for the next commit); the
        first time, unless ``quiet``, one line on stderr says so.
        """
        if not force and self.wal_bytes() <= WAL_LIMIT:
            return True
        self._db.execute(f"PRAGMA busy_timeout={_CHECKPOINT_WAIT_MS}")
        try:
            busy = self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchone()[0]
        except sqlite3.OperationalError:  # locked by another writer: it checkpoints in turn
            busy = 1
        finally:
            self._db.execute(f"PRAGMA busy_timeout={self._timeout_ms}")
        if busy and not self._pinned and not quiet:
            self._pinned = True
            print(f"suv-mj: another process holds a transaction open on {self.path}; its write-ahead log "
                  f"({self.wal_bytes() / 1e6:.0f} MB) is truncated once that reader lets go", file=sys.stderr)
        elif not busy:
            self._pinned = False
        return not busy

    def get(self, hashes: Sequence[bytes]) -> dict[bytes, tuple[float, complex]]:
        """Stored ``{design hash: (level_db, amplitude)}`` for those of ``hashes`` that are stored."""
        out: dict[bytes, tuple[float, complex]] = {}
        for i in range(0, len(hashes), _BATCH):
            part = list(hashes[i : i + _BATCH])
            q = ",".join("?" * len(part))
            for h, lv, re, im in self._db.execute(
                f"SELECT design, level_db, amp_re, amp_im FROM results WHERE design IN ({q})", part
            ):
                out[h] = (lv, complex(re, im))
        return out

    def _space(self, model: str, keys: Sequence[str]) -> int:
        kj = json.dumps(list(keys))
        if (model, kj) not in self._spaces:
            self._db.execute("INSERT OR IGNORE INTO spaces (model, keys) VALUES (?, ?)", (model, kj))
            (sid,) = self._db.execute("SELECT id FROM spaces WHERE model = ? AND keys = ?", (model, kj)).fetchone()
            self._spaces[(model, kj)] = sid
        return self._spaces[(model, kj)]

    def put(
        self,
        model: str,
        study: str,
        keys: Sequence[str],
        X: np.ndarray,
        hashes: Sequence[bytes],
        levels: Iterable[float],
        amplitudes: Iterable[complex],
    ) -> None:
        """Store one chunk of designs in one transaction (designs already stored are left as they are)."""
        now = time.time()
        X = np.ascontiguousarray(np.atleast_2d(np.asarray(X, dtype="<f8")))
        # IMMEDIATE takes the write lock up front: a second writer waits (busy_timeout) instead of failing mid-way.
        self._db.execute("BEGIN IMMEDIATE")
        try:
            sid = self._space(model, keys)
            rows = [
                (h, sid, x.tobytes(), float(lv), float(a.real), float(a.imag), study, now)
                for h, x, lv, a in zip(hashes, X, levels, amplitudes)
            ]
            self._db.executemany("INSERT OR IGNORE INTO results VALUES (?, ?, ?, ?, ?, ?, ?, ?)", rows)
        except BaseException:
            self._db.execute("ROLLBACK")
            self._spaces.clear()  # a rolled-back space id may not exist
            raise
        self._db.execute("COMMIT")
        self.checkpoint()

    def backup(self, path: str | Path) -> Path:
        """A consistent copy of the whole store in ``path`` (SQLite's online backup: WAL content included)."""
        dst = sqlite3.connect(path)
        try:
            self._db.backup(dst)
        finally:
            dst.close()
        return Path(path)

    def count(self, model: str | None = None) -> int:
        """Number of stored designs (of one model digest, or all)."""
        if model is None:
            return self._db.execute("SELECT COUNT(*) FROM results").fetchone()[0]
        return self._db.execute(
            "SELECT COUNT(*) FROM results JOIN spaces ON results.space = spaces.id WHERE spaces.model = ?", (model,)
        ).fetchone()[0]
