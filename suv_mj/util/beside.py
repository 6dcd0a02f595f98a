"""One output written beside the others: a forked child process writes it while this process writes the rest.

``suv-mj idle`` writes a Rerun recording and a matplotlib figure; each needs its library imported (half a second
each) and its own work, and neither needs the other. In a child forked from this process (which holds the results
already) one of them costs no wall time beside the other, on a machine with a second core. The child writes its
file into the same (hidden, not yet renamed) run folder; the run folder is put in place only once both are done.
Where the child cannot do it (no ``fork`` here, it died, or its work raised) the work is done again in this process,
where its error shows as it always did; an exception in this process ends the child first.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from pathlib import Path
from typing import Callable

__all__ = ["Beside"]

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _can_fork() -> bool:
    """Linux, from the main thread: elsewhere a fork of a process with libraries loaded is not safe to rely on."""
    return sys.platform.startswith("linux") and hasattr(os, "fork") and \
        threading.current_thread() is threading.main_thread()


class Beside:
    """Context manager: ``fn`` runs in a forked child from the start of the block; the block's end waits for it.

    Parameters
    ----------
    fn : callable
        The work, writing its file(s); run once in the child, or here where the child could not do it.
    scratch : Path, optional
        The folder the work writes into: a temporary file a child that died left there (``.<name>.<pid>.tmp``)
        is removed before the work is done here.
    """

    def __init__(self, fn: Callable[[], object], scratch: Path | None = None):
        self.fn = fn
        self.scratch = scratch
        self.pid: int | None = None

    def __enter__(self) -> "Beside":
        if not _can_fork():
            return self
        try:
            pid = os.fork()
        except OSError:  # no process to spare: the work is done here, at the end of the block
            return self
        if pid == 0:
            self._child()
        self.pid = pid
        return self

    def _child(self) -> None:  # pragma: no cover - runs in the forked child, which never returns
        code = 1
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it ends this child
            parent = os.getppid()
            try:
                import ctypes

                ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
            except (OSError, AttributeError):
                pass
            if os.getppid() == parent:
                self.fn()
                code = 0
        except BaseException:  # its error shows when the parent does the work again
            code = 1
        finally:
            os._exit(code)  # no exit hooks, no finalizers: they are the parent's (its run folder, its locks)

    def _end_child(self) -> None:
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        os.waitpid(self.pid, 0)

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None:
            if self.pid is not None:
                self._end_child()
            return False
        if self.pid is None:
            self.fn()
            return False
        try:
            _, status = os.waitpid(self.pid, 0)
        except BaseException:  # Ctrl-C or SIGTERM while waiting
            self._end_child()
            raise
        if os.waitstatus_to_exitcode(status) != 0:
            if self.scratch is not None:
                for left in Path(self.scratch).glob(f".*.{self.pid}.tmp"):
                    left.unlink(missing_ok=True)
            self.fn()
        return False
