"""The shipped models: where they are (package data, or the checkout's ``models/``), their names, what each is.

An installed wheel carries ``models/`` as the package data ``suv_mj/models/`` (``pyproject.toml``), found through
:mod:`importlib.resources`; a source checkout (and its editable install) keeps them at the top of the checkout, beside
the package. ``--model NAME`` takes a shipped model by name: the stem of a model file in that folder or in its
``examples/``. Nothing here reads a model beyond its ``[meta]`` table.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

__all__ = ["DEFAULT_NAME", "TEST_FOLDER", "checkout", "models_dir", "names", "path_of", "test_tables"]

#: The model every command runs without ``--model``.
DEFAULT_NAME = "suv_idle"
#: Where the shipped modal-test tables are, inside the models folder (``suv-mj update TEST``).
TEST_FOLDER = "tests"
_PACKAGE = Path(__file__).resolve().parents[1]
_FOLDERS = ("", "examples")  # a model's name is its stem in one of these folders of the models folder


def models_dir() -> Path:
    """The folder of the shipped models: the package data ``suv_mj/models`` of an installed wheel, else the
    checkout's ``models/`` beside the package."""
    data = resources.files("suv_mj") / "models"
    if data.is_dir():
        return Path(str(data))
    return _PACKAGE.parent / "models"


def checkout() -> Path | None:
    """The source checkout the package runs from (the folder with ``pyproject.toml`` and ``models/`` beside the
    package), or None for an installed package: the files a checkout's commands rewrite (``reproduce --update``,
    ``calibrate``) exist only there."""
    root = _PACKAGE.parent
    if (root / "pyproject.toml").is_file() and (root / "models").is_dir() and models_dir() == root / "models":
        return root
    return None


def _is_model(path: Path) -> bool:
    """A model file (a ``[meta]`` table with a ``schema``), not a calibration or a test table."""
    try:
        meta = tomllib.loads(path.read_text(encoding="utf-8")).get("meta")
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    return isinstance(meta, dict) and "schema" in meta


def names() -> dict[str, Path]:
    """Shipped model name → file, the default's folder first, then ``examples/``, each in name order."""
    root, out = models_dir(), {}
    for folder in _FOLDERS:
        for path in sorted((root / folder).glob("*.toml")):
            if path.stem not in out and _is_model(path):
                out[path.stem] = path
    return out


def path_of(name: str) -> Path | None:
    """The file of the shipped model ``name`` (``compact_3cyl``), or None when no shipped model has that name."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        return None
    root = models_dir()
    for folder in _FOLDERS:
        path = root / folder / f"{name}.toml"
        if path.is_file() and _is_model(path):
            return path
    return None


def test_tables() -> dict[str, Path]:
    """The shipped modal-test tables (``models/tests/``, not its test vehicles' model files): name → file."""
    return {p.stem: p for p in sorted((models_dir() / TEST_FOLDER).glob("*.toml")) if not _is_model(p)}
