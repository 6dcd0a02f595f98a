"""Run folders: every file is written into a hidden temporary folder that becomes the run folder by one rename,
so a failed or interrupted run leaves no half-written output, and two runs never share a folder."""

from __future__ import annotations

import datetime as _dt
import os
import shutil
import tempfile
from importlib import metadata
from pathlib import Path
from .errors import SuvMjError

__all__ = ["BusyError", "RunFolder", "RunLock", "package_versions"]


def package_versions() -> dict[str, str]:
    """Installed versions of this package and of what its numbers depend on (for summary.json)."""
    out = {}
    for name in ("suv-mj", "mujoco", "numpy", "scipy", "lxml", "rerun-sdk", "pint"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:  # pragma: no cover - broken install
            out[name] = "not installed"
    return out


class RunFolder:
    """Context manager: files go to ``.path`` (temporary); on success the folder is renamed to ``target``.

    ``target`` None → ``runs/<UTC timestamp>``. A target :func:`suv_mj.util.io.check_output_path` refuses (an
    existing file or non-empty folder, a symlink, the package source, ``.git``, ``models/``, ``reports/``, an
    unwritable parent) raises its ``OutputPathError`` naming ``option``. On an exception the temporary folder is removed and the target is untouched.
    """

    def __init__(self, target: str | Path | None = None, root: str | Path = "runs", option: str = "--out"):
        if target is None:
            stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%d-%H%M%S-%f")
            target = Path(root) / f"{stamp}-{os.getpid()}"
        from .io import check_output_path

        self.target = check_output_path(target, option)  # refused here, before the command does any work
        self.path: Path | None = None

    def __enter__(self) -> "RunFolder":
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", suffix=".tmp", dir=self.target.parent))
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        assert self.path is not None
        if exc_type is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            return
        if self.target.exists():  # an empty folder made by the user: replace it
            self.target.rmdir()
        os.rename(self.path, self.target)
        self.path = self.target


class BusyError(SuvMjError, RuntimeError):
    """Another process is writing the same run folder (its lock is held); one line naming ``--out``."""


class RunLock:
    """Context manager: an exclusive lock on ``<parent>/.<name>.lock`` for the run folder ``target``.

    A study or calibration and its ``--resume`` started at the same time would share one staging store; the
    second is refused with :class:`BusyError` ("is running") instead. The kernel drops the lock when its
    process dies, so a killed run never leaves the folder locked; the file is removed on a clean exit.
    """

    def __init__(self, target: str | Path, option: str = "--out"):
        self.target = Path(target)
        self.path = self.target.parent / f".{self.target.name}.lock"
        self.option = option
        self._fd: int | None = None

    def __enter__(self) -> "RunLock":
        import fcntl

        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            try:
                pid = self.path.read_text().strip() or "?"
            except OSError:
                pid = "?"
            raise BusyError(f"{self.option} {self.target}: is running in another process (pid {pid}); "
                            "wait for it to finish, then --resume if it was interrupted") from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        self._fd = fd
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)  # while still holding it: a waiting run finds no stale file
        finally:
            os.close(self._fd)
            self._fd = None
