"""Run folders: every file is written into a hidden temporary folder that becomes the run folder by one rename,
so a failed or interrupted run leaves no half-written output, and two runs never share a folder.

Every run folder is claimed before the work starts: :class:`RunFolder` checks its target
(:func:`suv_mj.util.io.check_output_path`) and takes its :class:`RunLock`, so a second run with the same ``--out``
is refused at once (exit 2) instead of failing at the rename after its work. A claim that a command gives up
(bad input found after the claim, an exception, Ctrl-C) is released by :func:`claims`, which the command line
wraps around every command: the lock file and any parent folder the claim made are removed again.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import os
import shutil
import tempfile
import weakref
from importlib import metadata
from pathlib import Path
from .errors import SuvMjError

__all__ = ["BusyError", "RunFolder", "RunLock", "claim", "claims", "package_versions"]


def package_versions() -> dict[str, str]:
    """Installed versions of this package and of what its numbers depend on (for summary.json)."""
    return dict(_installed_versions())


@functools.cache
def _installed_versions() -> tuple[tuple[str, str], ...]:
    """:func:`package_versions`, read once per process: each read parses seven packages' metadata (about 50 ms),
    and the modules a process has imported are the ones it runs, whatever is installed later."""
    out = []
    for name in ("suv-mj", "mujoco", "numpy", "scipy", "lxml", "rerun-sdk", "pint"):
        try:
            out.append((name, metadata.version(name)))
        except metadata.PackageNotFoundError:  # pragma: no cover - broken install
            out.append((name, "not installed"))
    return tuple(out)


class BusyError(SuvMjError, RuntimeError):
    """Another process is writing the same run folder (its lock is held); one line naming ``--out``."""


#: Locks this process holds: lock file → [file descriptor, how many holders in this process, folders made].
_HELD: dict[Path, list] = {}
#: Claims (:func:`claim`) made inside the innermost :func:`claims` block, released when it ends.
_OPEN: list[list] = []


def _made_parents(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; return those it created, deepest first."""
    made = []
    p = folder
    while not p.exists():
        made.append(p)
        p = p.parent
    folder.mkdir(parents=True, exist_ok=True)
    return made


class RunLock:
    """Context manager: an exclusive lock on ``<parent>/.<name>.lock`` for the run folder (or file) ``target``.

    Two runs of the same ``--out`` (a study and its ``--resume``, two ``idle --out X``) would share one staging
    folder or race at the final rename; the second is refused with :class:`BusyError` ("is running") instead. The
    kernel drops the lock when its process dies, so a killed run never leaves the folder locked; the file is
    removed on a clean exit. Within one process the lock is re-entrant: a command that claimed its run folder
    (:class:`RunFolder`) may take the same lock again around its work.
    """

    def __init__(self, target: str | Path, option: str = "--out"):
        self.target = Path(target)
        self.path = Path(os.path.abspath(self.target.parent / f".{self.target.name}.lock"))
        self.option = option
        self._held = False

    def __enter__(self) -> "RunLock":
        import fcntl

        from .io import printable

        held = _HELD.get(self.path)
        if held is not None:
            held[1] += 1
            self._held = True
            return self
        made = _made_parents(self.path.parent)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            try:
                pid = self.path.read_text().strip() or "?"
            except OSError:
                pid = "?"
            _remove_folders(made)
            raise BusyError(f"{self.option} {printable(str(self.target))}: is running in another process (pid {pid}); "
                            f"wait for it to finish, or choose another {self.option}") from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        _HELD[self.path] = [fd, 1, made]
        self._held = True
        return self

    def __exit__(self, exc_type=None, exc=None, tb=None) -> None:
        self.release()

    def release(self, keep_folders: bool = True) -> None:
        """Give the lock up (once); the last holder in this process removes the lock file and, with
        ``keep_folders`` False, the parent folders the lock made (if they are empty)."""
        if not self._held:
            return
        self._held = False
        held = _HELD.get(self.path)
        if held is None:  # pragma: no cover - released elsewhere
            return
        held[1] -= 1
        if held[1] > 0:
            return
        del _HELD[self.path]
        try:
            self.path.unlink(missing_ok=True)  # while still holding it: a waiting run finds no stale file
        finally:
            os.close(held[0])
        if not keep_folders:
            _remove_folders(held[2])


def _remove_folders(made: list[Path]) -> None:
    for p in made:  # deepest first; a folder another run has filled meanwhile stays
        try:
            p.rmdir()
        except OSError:
            break


def claim(target: str | Path, option: str = "--out") -> RunLock:
    """Take ``target``'s :class:`RunLock` for the rest of the command: released by :func:`claims` (or when the
    claim is released or collected), with the parent folders it made unless the run completed."""
    lock = RunLock(target, option).__enter__()
    if _OPEN:
        _OPEN[-1].append([lock, False])  # [lock, completed]
    return lock


def _release_entry(entry: list) -> None:
    entry[0].release(keep_folders=entry[1])


def _completed(lock: RunLock) -> None:
    for block in _OPEN:
        for entry in block:
            if entry[0] is lock:
                entry[1] = True


@contextlib.contextmanager
def claims():
    """Release, when the block ends however it ends, every :func:`claim` made inside it that is still held."""
    _OPEN.append([])
    try:
        yield
    finally:
        for entry in reversed(_OPEN.pop()):
            _release_entry(entry)


class RunFolder:
    """Context manager: files go to ``.path`` (temporary); on success the folder is renamed to ``target``.

    ``target`` None → ``runs/<UTC timestamp>-<pid>``. A target :func:`suv_mj.util.io.check_output_path` refuses
    (an existing file or non-empty folder, a symlink, the package source, ``.git``, ``models/``, ``reports/``, an
    unwritable parent) raises its ``OutputPathError`` naming ``option``; a target another process is writing
    raises :class:`BusyError`. Both happen here, before the command does any work: the folder is claimed
    (:func:`claim`) until the block ends. On an exception the temporary folder is removed and the target is
    untouched.
    """

    def __init__(self, target: str | Path | None = None, root: str | Path = "runs", option: str = "--out"):
        if target is None:
            stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%d-%H%M%S-%f")
            target = Path(root) / f"{stamp}-{os.getpid()}"
        from .io import check_output_path

        self.option = option
        self.target = check_output_path(target, option)  # refused here, before the command does any work
        self.lock = claim(self.target, option)
        # Released when this object goes (a library caller that never enters it), at the latest at exit.
        weakref.finalize(self, self.lock.release, False)
        try:  # checked again under the lock: a run that finished meanwhile has filled the folder
            check_output_path(target, option)
        except BaseException:
            self.lock.release(keep_folders=False)
            raise
        self.path: Path | None = None

    def __enter__(self) -> "RunFolder":
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", suffix=".tmp", dir=self.target.parent))
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        assert self.path is not None
        if exc_type is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            self.lock.release(keep_folders=False)
            return
        try:
            if self.target.exists():  # an empty folder made by the user: replace it
                self.target.rmdir()
            os.rename(self.path, self.target)
        except BaseException as error:
            shutil.rmtree(self.path, ignore_errors=True)
            self.lock.release(keep_folders=False)
            if isinstance(error, OSError):
                from .io import OutputPathError, printable

                raise OutputPathError(f"{self.option} {printable(str(self.target))}: cannot be put in place "
                                      f"({error.strerror or error.__class__.__name__}); another program wrote "
                                      "into it meanwhile; nothing of this run was kept") from None
            raise
        self.path = self.target
        _completed(self.lock)
        self.lock.release()
