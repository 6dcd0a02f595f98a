"""Evaluate batches of designs on the fast path in chunks, serially, on a local process pool or a Dask cluster.

A design is one row of SI values of the varied keys; its result is the complex seat acceleration amplitude
at the idle frequency (and its level in dB) from :meth:`suv_mj.dynamics.parametric.ParametricSystem.seat_amplitudes`:
one batched complex solve per chunk, never an MJCF. Designs already in the store are not evaluated again;
each finished chunk is committed to the store before the next result is taken, so nothing is lost when a
study is killed. The store is written by this (the calling) process only: workers compute, never write.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from ..model import DESIGN_VARIABLES, Excitation, Seat
from ..dynamics.parametric import ParametricSystem
from . import StudyError
from .store import Store, design_hashes

__all__ = ["CHUNK_DELAY_ENV", "CHUNK_SIZE", "EvalStats", "Evaluator", "Kernel", "progress_bar"]

CHUNK_SIZE = 512  #: designs per chunk: one batched solve (~15 ms) and one store commit each
#: Test-only slowdown hook: seconds to sleep after each committed chunk, so that a kill lands mid-study.
CHUNK_DELAY_ENV = "SUV_MJ_STUDY_CHUNK_DELAY"


def progress_bar(total: int | None, desc: str, enabled: bool, **kw):
    """A tqdm bar on stderr that shows itself only once the work has taken more than a second."""
    from tqdm import tqdm

    kw.setdefault("unit", "design")
    return tqdm(
        total=total, desc=desc, file=sys.stderr, delay=1.0, disable=not enabled, leave=False, dynamic_ncols=True, **kw
    )


@dataclass(frozen=True)
class _Physics:
    """The parts of a Model that the fast path reads besides its matrices (a Model itself does not pickle)."""

    excitation: Excitation
    seat: Seat


@dataclass(frozen=True, eq=False)
class Kernel:
    """The picklable fast path shipped to workers: the parametric system and the order of the varied keys."""

    ps: ParametricSystem
    keys: tuple[str, ...]

    @classmethod
    def from_system(cls, ps: ParametricSystem, keys: Sequence[str]) -> "Kernel":
        return cls(replace(ps, model=_Physics(ps.model.excitation, ps.model.seat)), tuple(keys))

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(levels dB, complex amplitudes m/s²) of the designs ``X`` (n×p SI)."""
        a = self.ps.seat_amplitudes(self.keys, X)
        # as spectrum.level_db, vectorised: rms of the peak amplitude against the reference
        return 20.0 * np.log10(np.abs(a) / math.sqrt(2.0) / self.ps.model.seat.level_reference), a


_WORKER_KERNEL: Kernel | None = None  # per worker process, set once by the pool initializer


def _init_worker(kernel: Kernel) -> None:
    global _WORKER_KERNEL
    _WORKER_KERNEL = kernel


def _work(X: np.ndarray):
    return _WORKER_KERNEL(X)


def _apply(kernel: Kernel, X: np.ndarray):
    return kernel(X)


@dataclass
class EvalStats:
    """How many designs a study evaluated and how many it found in the store."""

    evaluated: int = 0
    cached: int = 0

    def to_dict(self) -> dict[str, int]:
        return {"evaluated": self.evaluated, "cached": self.cached}


class Evaluator:
    """Chunked, stored, optionally parallel evaluation of designs of ``ps``.

    Parameters
    ----------
    ps : ParametricSystem
        The fast path of the model (its digest keys the store).
    keys : sequence of str
        The varied keys, one per column of the designs (default: Table 4's eight).
    store : Store, str, Path or None
        Where results are kept as they complete (None: nowhere).
    workers : int
        Local processes (1: in this process).
    scheduler : str, optional
        Address of an existing Dask distributed scheduler (``tcp://host:8786``); replaces ``workers``.
    progress : bool
        A progress bar on stderr for evaluations that take more than a second.
    study : str
        Label stored with each result.
    """

    def __init__(
        self,
        ps: ParametricSystem,
        *,
        keys: Sequence[str] = DESIGN_VARIABLES,
        store: Store | str | Path | None = None,
        workers: int = 1,
        scheduler: str | None = None,
        progress: bool = True,
        chunk_size: int = CHUNK_SIZE,
        study: str = "study",
    ):
        if int(workers) != workers or workers < 1:
            raise StudyError(f"--workers {workers}: must be a whole number of at least 1")
        self.ps = ps
        self.keys = tuple(keys)
        self.kernel = Kernel.from_system(ps, self.keys)
        self.digest = ps.model.digest
        self._own_store = isinstance(store, (str, Path))
        self.store = Store(store) if self._own_store else store
        self.workers = int(workers)
        self.scheduler = scheduler
        self.progress = progress
        self.chunk_size = int(chunk_size)
        self.study = study
        self.stats = EvalStats()
        self.delay = float(os.environ.get(CHUNK_DELAY_ENV) or 0.0)
        self._pool = None
        self._client = None
        self._kernel_future = None

    def __enter__(self) -> "Evaluator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._own_store and self.store is not None:
            self.store.close()
            self.store = None

    # ------------------------------------------------------------------ evaluation
    def levels(self, X, desc: str | None = None) -> np.ndarray:
        """Seat levels (dB) of the designs ``X`` (n×p SI values in ``keys`` order)."""
        return self.evaluate(X, desc)[0]

    def evaluate(self, X, desc: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(levels dB, complex amplitudes m/s²) of the designs ``X``; stored ones are read, not evaluated."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != len(self.keys):
            raise ValueError(f"designs have {X.shape[1]} columns for {len(self.keys)} keys")
        n = len(X)
        levels, amps = np.empty(n), np.empty(n, dtype=complex)
        if self.store is not None:
            hashes = design_hashes(self.digest, self.keys, X)
            first: dict[bytes, int] = {}
            for i, h in enumerate(hashes):
                first.setdefault(h, i)
            done = self.store.get(list(first))
            for h, (lv, a) in done.items():
                levels[first[h]], amps[first[h]] = lv, a
            todo = np.array([i for h, i in first.items() if h not in done], dtype=int)
            owner = np.array([first[h] for h in hashes], dtype=int)
        else:  # no store, no hashes (they cost more than the solves): repeated rows found by their exact bytes
            rows = np.ascontiguousarray(X, dtype="<f8").view(f"V{8 * X.shape[1]}").ravel()
            _, index, inverse = np.unique(rows, return_index=True, return_inverse=True)
            done, todo, owner = {}, np.sort(index), index[inverse.ravel()]
            first = todo
        size = self.chunk_size
        if self._parallel and len(todo):  # give every worker something to do
            size = max(1, min(size, math.ceil(len(todo) / (2 * self._width))))
        chunks = [todo[i : i + size] for i in range(0, len(todo), size)]
        with progress_bar(len(first), desc or self.study, self.progress, initial=len(done)) as bar:
            for idx, lv, a in self._map(chunks, X):
                if self.store is not None:
                    self.store.put(self.digest, self.study, self.keys, X[idx], [hashes[i] for i in idx], lv, a)
                levels[idx], amps[idx] = lv, a
                bar.update(len(idx))
                if self.delay:
                    time.sleep(self.delay)
        levels, amps = levels[owner], amps[owner]  # repeated designs within X take their first copy's result
        self.stats.evaluated += len(todo)
        self.stats.cached += len(done)
        return levels, amps

    @property
    def _parallel(self) -> bool:
        return self.scheduler is not None or self.workers > 1

    @property
    def _width(self) -> int:
        if self.scheduler is not None:
            return max(1, sum(self._dask().nthreads().values()))
        return self.workers

    def _map(self, chunks, X) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        if not chunks:
            return
        if self.scheduler is not None:
            from distributed import as_completed as dask_completed

            client = self._dask()
            futures = {client.submit(_apply, self._kernel_future, X[c], pure=False): i for i, c in enumerate(chunks)}
            for fut, (lv, a) in dask_completed(futures, loop=client.loop, with_results=True):
                yield chunks[futures[fut]], lv, a
        elif self.workers > 1:
            pool = self._local_pool()
            futures = {pool.submit(_work, X[c]): i for i, c in enumerate(chunks)}
            for fut in as_completed(futures):
                lv, a = fut.result()
                yield chunks[futures[fut]], lv, a
        else:
            for c in chunks:
                lv, a = self.kernel(X[c])
                yield c, lv, a

    def _local_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            import multiprocessing

            # spawn, not fork: a forked child would inherit MuJoCo's and BLAS's threads mid-state.
            self._pool = ProcessPoolExecutor(
                self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(self.kernel,),
            )
        return self._pool

    def _dask(self):
        if self._client is None:
            try:
                from distributed import Client

                self._client = Client(self.scheduler, timeout="10s", set_as_default=False)
            except (OSError, TimeoutError, ValueError) as exc:
                raise StudyError(
                    f"--scheduler {self.scheduler}: cannot connect ({exc.__class__.__name__}: "
                    f"{str(exc).splitlines()[0] if str(exc) else 'no answer'})"
                ) from None
            # The kernel goes to every worker once, not with every chunk.
            self._kernel_future = self._client.scatter(self.kernel, broadcast=True)
        return self._client
