"""Evaluate batches of designs on the fast path in chunks, serially, on a local process pool or a Dask cluster.

A design is one row of SI values of the varied keys; its result is the complex seat acceleration amplitude
at the idle frequency (and its level in dB) from :meth:`suv_mj.dynamics.parametric.ParametricSystem.seat_amplitudes`:
one batched complex solve per chunk, never an MJCF. Designs already in the store are not evaluated again;
each finished chunk is committed to the store before the next result is taken, so nothing is lost when a
study is killed. The store is written by this (the calling) process only: workers compute, never write.

Faults are reported, not dumped: a local worker process that dies, a Dask scheduler that goes away and a
cluster whose every worker is gone each end the evaluation with one :class:`~suv_mj.studies.cluster.ClusterError`
line (the store keeps every chunk finished before). Local worker processes end with the process that started
them, even when it is killed (Linux: ``PR_SET_PDEATHSIG``; everywhere: a watch on the parent's pid).
"""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np

from ..model import Excitation, Seat
from ..dynamics import spectrum
from ..dynamics.parametric import ParametricSystem
from . import cluster, sizes
from .cluster import ClusterError
from .store import Store, design_hashes

__all__ = ["CHUNK_SIZE", "EvalStats", "Evaluator", "HEALTH_S", "Kernel", "probe_kernel",
           "progress_bar"]

CHUNK_SIZE = 512  #: designs per chunk: one batched solve (~15 ms) and one store commit each
HEALTH_S = 2.0  #: with no chunk back for this long (s), the cluster is asked whether it still has workers
_LOSSES = ("KilledWorker", "CancelledError", "FutureCancelledError", "CommClosedError")  # what a lost worker raises
_POLL_S = 0.02  # how often the finished chunks of a cluster are looked for
_PARENT_POLL_S = 1.0  # how often a local worker checks that the process that started it is alive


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
    """The picklable fast path shipped to workers: the parametric system, the order of the varied keys, and the
    objective when it is not the seat level (:class:`~suv_mj.studies.objectives.Objective`; the seat's three
    displacement rows for the weighted r.m.s.)."""

    ps: ParametricSystem
    keys: tuple[str, ...]
    quantity: object = None
    seat_rows: np.ndarray | None = None

    @classmethod
    def from_system(cls, ps: ParametricSystem, keys: Sequence[str], quantity=None) -> "Kernel":
        ps.check(keys)  # a key the fast path cannot vary on this model is refused here, not in a worker
        rows = None if quantity is None else ps.model.structure.point_jacobian(ps.model.seat.body, ps.model.seat.point)
        return cls(replace(ps, model=_Physics(ps.model.excitation, ps.model.seat)), tuple(keys), quantity, rows)

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(levels dB, complex amplitudes m/s²) of the designs ``X`` (n×p SI)."""
        if self.quantity is not None:
            return self.quantity.evaluate(self.ps.model, self.ps.base, self.ps.stacked_system(self.keys, X),
                                          self.seat_rows)
        a = self.ps.seat_amplitudes(self.keys, X)
        return spectrum.level_db(a, self.ps.model.seat.level_reference), a


_WORKER_KERNEL: Kernel | None = None  # per worker process, set once by the pool initializer
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _end_with_parent(parent: int, main_thread: bool) -> None:
    """Make this worker process end when ``parent`` (the process that started the pool) ends, even by SIGKILL.

    Linux delivers SIGTERM at the parent's death (``prctl(PR_SET_PDEATHSIG)``; asked only where the pool was made
    on the parent's main thread, since the signal follows the thread that started the child); everywhere a
    daemon thread checks once a second that the parent is still this process's parent.
    """
    if main_thread and sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):  # no libc to ask: the watch below still ends this process
            pass
    if os.getppid() != parent:  # the parent died before the request took hold
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="suv-mj-parent-watch", daemon=True).start()


def _init_worker(kernel: Kernel, parent: int | None = None, main_thread: bool = False) -> None:
    global _WORKER_KERNEL
    _WORKER_KERNEL = kernel
    if parent is not None:
        _end_with_parent(parent, main_thread)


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
        The varied keys, one per column of the designs (default: the model file's design variables).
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
    quantity : Objective, optional
        What each design's level is (:mod:`suv_mj.studies.objectives`); default the seat level.
    kernel : callable, optional
        Evaluates a chunk of designs instead of the fast path (a picklable
        :class:`~suv_mj.studies.time_kernel.TimeKernel`: the time domain in batched rollouts).
    """

    def __init__(
        self,
        ps: ParametricSystem,
        *,
        keys: Sequence[str] | None = None,
        store: Store | str | Path | None = None,
        workers: int = 1,
        scheduler: str | None = None,
        progress: bool = True,
        chunk_size: int = CHUNK_SIZE,
        study: str = "study",
        quantity=None,
        kernel=None,
    ):
        workers = sizes.check_workers(workers)
        self.ps = ps
        self.keys = tuple(d.key for d in ps.model.design) if keys is None else tuple(keys)
        self.kernel = Kernel.from_system(ps, self.keys, quantity) if kernel is None else kernel
        # another objective, or the time domain, is another result of the same design: keyed apart in the store
        tag = quantity if kernel is None else ("time domain", quantity)
        self.digest = ps.model.digest if tag is None else _quantity_digest(ps.model.digest, tag)
        self._own_store = isinstance(store, (str, Path))
        self.store = Store(store) if self._own_store else store
        self.workers = int(workers)
        self.scheduler = scheduler
        self.progress = progress
        self.chunk_size = int(chunk_size)
        self.study = study
        self.stats = EvalStats()
        self._pool = None
        self._client = None
        self._quiet = None
        self._kernel_future = None

    def __enter__(self) -> "Evaluator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None
        if self._client is not None or self._quiet is not None:
            cluster.close(self._client, self._quiet)
            self._client = self._quiet = None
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
            yield from self._dask_map(chunks, X)
        elif self.workers > 1:
            pool = self._local_pool()
            futures = {pool.submit(_work, X[c]): i for i, c in enumerate(chunks)}
            try:
                for fut in as_completed(futures):
                    lv, a = fut.result()
                    yield chunks[futures[fut]], lv, a
            except BrokenProcessPool:
                self._pool = None  # broken: nothing to shut down but the processes that are left
                raise ClusterError(f"--workers {self.workers}: a worker process died before its chunk was done "
                                   "(killed, or out of memory)") from None
        else:
            for c in chunks:
                lv, a = self.kernel(X[c])
                yield c, lv, a

    def _dask_map(self, chunks, X) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The chunks on the Dask cluster; a lost scheduler or the loss of every worker ends in one ClusterError."""
        client = self._dask()
        futures = {client.submit(_apply, self._kernel_future, X[c], pure=False): i for i, c in enumerate(chunks)}
        pending, idle, quiet_since = dict(futures), 0.0, time.monotonic()
        while pending:
            done = [f for f in pending if f.done()]  # the client's loop thread updates them
            if not done:
                if time.monotonic() - quiet_since >= HEALTH_S:  # nothing back for a while: is anyone working?
                    workers = self._worker_count()
                    if workers is None:
                        raise self._lost(None)
                    idle = idle + HEALTH_S if workers == 0 else 0.0
                    if idle >= cluster.WORKERS_WAIT_S:
                        raise self._lost(0)
                    quiet_since = time.monotonic()
                time.sleep(_POLL_S)
                continue
            quiet_since, idle = time.monotonic(), 0.0
            for fut in done:
                del pending[fut]
                try:  # a finished chunk's result still lives on its worker: fetching it can fail too
                    if fut.status != "finished":
                        fut.result(timeout=cluster.CONNECT_S)  # raises what ended it
                    lv, a = fut.result(timeout=cluster.CONNECT_S)
                except Exception as exc:
                    raise self._lost(self._settled_worker_count(), exc) from None
                yield chunks[futures[fut]], lv, a

    def _worker_count(self) -> int | None:
        """Workers the scheduler has now, or None if the scheduler is gone: its port refuses connections once the
        client has lost its connection, or it does not answer within a few seconds."""
        client = self._client
        if client is None or client.status not in ("running", "connecting", "newly-created"):
            return None
        if client.status != "running" and cluster.gone(self.scheduler):  # its comm closed, its port refuses:
            return None  # the scheduler process has ended (asking it would only wait out the timeout below)
        try:
            return len(client.nthreads(callback_timeout=cluster.CONNECT_S / 2))
        except Exception:  # the scheduler is gone (or hung): that is the answer
            return None

    def _settled_worker_count(self) -> int | None:
        """:meth:`_worker_count` once the scheduler has noticed a loss (it drops a killed worker within moments)."""
        workers, deadline = self._worker_count(), time.monotonic() + HEALTH_S
        while workers and time.monotonic() < deadline:
            time.sleep(0.2)
            workers = self._worker_count()
        return workers

    def _lost(self, workers: int | None, exc: BaseException | None = None) -> ClusterError:
        """The one-line report of what the cluster lost (``workers``: the scheduler's count, None if it is gone).

        ``exc``: what ended a chunk; an error raised by the evaluation itself (not a lost worker, connection or
        cancellation) is a fault of this package and is raised as it is.
        """
        where = f"--scheduler {self.scheduler}"
        if workers is None:
            return ClusterError(f"{where}: lost the scheduler mid-study")
        if workers == 0:
            return ClusterError(f"{where}: lost every worker mid-study (the scheduler has none left)")
        import asyncio

        name = type(exc).__name__ if exc is not None else "cancelled"
        if exc is None or isinstance(exc, (OSError, TimeoutError, asyncio.CancelledError)) or name in _LOSSES:
            return ClusterError(f"{where}: lost the workers running a chunk ({name}; {workers} left)")
        raise exc

    def _local_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            import multiprocessing

            # spawn, not fork: a forked child would inherit MuJoCo's and BLAS's threads mid-state.
            self._pool = ProcessPoolExecutor(
                self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(self.kernel, os.getpid(), threading.current_thread() is threading.main_thread()),
            )
        return self._pool

    def _dask(self):
        if self._client is None:
            self._client, self._quiet = cluster.connect(self.scheduler)
            try:  # the kernel goes to every worker once, not with every chunk
                self._kernel_future = self._client.scatter(self.kernel, broadcast=True, timeout=cluster.CONNECT_S)
            except Exception:
                raise self._lost(self._worker_count()) from None
        return self._client


def _quantity_digest(digest: str, quantity) -> str:
    import hashlib

    return hashlib.sha256(f"{digest}\x1f{quantity!r}".encode()).hexdigest()


def probe_kernel(ps: ParametricSystem, keys: Sequence[str]):
    """A kernel for :func:`suv_mj.studies.sizes.estimate`: designs evaluated as a study evaluates them (batched solve,
    hashes, a store in memory), nothing written anywhere."""

    def kernel(X):
        with Evaluator(ps, keys=keys, store=Store(":memory:"), progress=False) as ev:
            ev.levels(X)

    return kernel
