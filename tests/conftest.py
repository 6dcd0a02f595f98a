"""Shared fixtures: the shipped model (loaded once) and helpers to write corrupted copies of it.

The suite writes nothing outside temporary folders: the unit cache, matplotlib's configuration and Hypothesis's
example database go to a session folder (subprocesses inherit the environment), and the tests' helpers live in
``tests/helpers.py``.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import pytest

_SCRATCH = Path(tempfile.mkdtemp(prefix="suv-mj-tests-"))
os.environ["XDG_CACHE_HOME"] = str(_SCRATCH / "cache")  # pint's unit cache (model/file.py), never ~/.cache
os.environ["MPLCONFIGDIR"] = str(_SCRATCH / "matplotlib")
sys.path.insert(0, str(Path(__file__).resolve().parent))  # ``import helpers`` from any test module

from hypothesis import settings  # noqa: E402

# No .hypothesis/ folder in the checkout, no deadline (a shared machine). ``ci``, the default, gives each property
# 30 examples (tests that set their own count keep it); ``--hypothesis-profile thorough`` gives ten times as many.
settings.register_profile("suv-mj", database=None, deadline=None)
settings.register_profile("ci", settings.get_profile("suv-mj"), max_examples=30)
settings.register_profile("thorough", settings.get_profile("suv-mj"), max_examples=300)
settings.load_profile("ci")

from suv_mj.model import DEFAULT_MODEL_PATH, load  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def pytest_sessionfinish(session, exitstatus):
    import shutil

    shutil.rmtree(_SCRATCH, ignore_errors=True)


#: The test files that take longest, longest first: run first, so that under pytest-xdist (a file per process at a time, in
#: collection order) none of them starts last and leaves the other process idle at the end.
LONGEST_FILES = ("test_vehicles.py", "test_hostile.py", "test_studies_scale.py", "test_results.py")


def pytest_collection_modifyitems(config, items):
    first = {name: i for i, name in enumerate(LONGEST_FILES)}
    items.sort(key=lambda item: first.get(item.path.name, len(first)))  # stable: the order within a file is kept


@pytest.fixture(scope="session")
def model():
    return load()


@pytest.fixture(scope="session")
def model_text() -> str:
    return DEFAULT_MODEL_PATH.read_text()


@pytest.fixture
def write_model(tmp_path, model_text):
    """Write a variant of the shipped model file: ``write_model(old, new)`` replaces one exact snippet."""

    def _write(old: str | None = None, new: str = "", text: str | None = None) -> Path:
        body = model_text if text is None else text
        if old is not None:
            assert old in body, f"snippet not in the model file: {old!r}"
            body = body.replace(old, new, 1)
        path = tmp_path / "variant.toml"
        path.write_text(body)
        return path

    return _write


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A temporary working folder (run folders default to runs/ inside it)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path
