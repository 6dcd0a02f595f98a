"""Run folders: every file is written into a hidden temporary folder that becomes the run folder by one rename,
so a failed or interrupted run leaves no half-written output, and two runs never share a folder."""

from __future__ import annotations

import datetime as _dt
import os
import shutil
import tempfile
from importlib import metadata
from pathlib import Path

__all__ = ["RunFolder", "package_versions"]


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

    ``target`` None → ``runs/<UTC timestamp>``. A target :func:`suv_mj.io.check_output_path` refuses (an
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
