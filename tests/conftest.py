"""Shared fixtures: the shipped model (loaded once) and helpers to write corrupted copies of it.

The suite writes nothing outside temporary folders: the unit cache, matplotlib's configuration and Hypothesis's
example database go to a session folder (subprocesses inherit the environment), and the tests' helpers live in
``tests/helpers.py``.
"""

from __future__ import annotations

import gc
import os
import sys
import tempfile
from pathlib import Path

import pytest

# One BLAS thread a process: pytest-xdist already runs a process per core, and each process's BLAS starting a thread
# per core as well only makes them wait for each other (set before numpy is first imported; subprocesses inherit it).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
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
from suv_mj.util import figures  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

# ---------------------------------------------------------------- figures: drawn where a test looks at them
# Drawing a PNG (matplotlib's layout and text) is a third of what the suite would spend, and most commands the tests
# run write figures that the test never looks at. So a figure is drawn for real in the tests marked ``figures`` (a
# test, or a module by ``pytestmark``), which check the figures and the result contract of every class that saves one:
# rasterised by savefig at the PNG's resolution, all but the compression of its pixels into the PNG (PIL's, a fifth of
# the time); everywhere with ``--draw-figures`` the PNGs are written in full. Elsewhere ``to_png`` closes the figure
# and returns a one-pixel PNG: the figure itself is still built in full by the code under test, only its rasterising
# is left out. Commands the tests run in a subprocess always write their PNGs in full.
_REAL_TO_PNG = figures.to_png
_ONE_PIXEL_PNG = bytes.fromhex("89504e470d0a1a0a0000000d49484452000000010000000108060000001f15c4890000000d49444154789c"
                               "63f8ffffff7f0009fb03fd2a86e38a0000000049454e44ae426082")
_DRAW = {"all": False, "depth": 0}


def _to_png(fig, dpi: int = 120, metadata: dict | None = None) -> bytes:
    """``suv_mj.util.figures.to_png`` as the suite runs it (see above)."""
    if _DRAW["all"]:
        return _REAL_TO_PNG(fig, dpi, metadata)
    try:
        if _DRAW["depth"]:  # every artist drawn into the PNG's pixels, as savefig does; only their compression is left out
            import io

            fig.savefig(io.BytesIO(), format="rgba", dpi=dpi)
    finally:
        figures.pyplot().close(fig)
    return _ONE_PIXEL_PNG


def pytest_addoption(parser):
    parser.addoption("--draw-figures", action="store_true",
                     help="draw every PNG the tests write (by default only the tests marked figures draw theirs)")


def pytest_configure(config):
    config.addinivalue_line("markers", "figures: the test (or the module) draws the PNGs it writes, for real")
    _DRAW["all"] = config.getoption("--draw-figures")
    figures.to_png = _to_png


@pytest.fixture(scope="module", autouse=True)
def _module_draws_figures(request):
    """A module marked ``figures`` draws in its module fixtures too."""
    marks = getattr(request.module, "pytestmark", [])
    marked = any(m.name == "figures" for m in (marks if isinstance(marks, list) else [marks]))
    _DRAW["depth"] += marked
    yield
    _DRAW["depth"] -= marked


@pytest.fixture(autouse=True)
def _test_draws_figures(request):
    marked = request.node.get_closest_marker("figures") is not None
    _DRAW["depth"] += marked
    yield
    _DRAW["depth"] -= marked


# ---------------------------------------------------------------- the garbage collector: long-lived objects once
# A test process holds some 400,000 objects once the suite is collected (the libraries, the test modules, their
# parametrisations), and CPython's full collections scan them all again each time the heap has grown by a quarter:
# about a tenth of a worker's time went to the collector. Frozen after collection, and again after each test file
# (its module fixtures torn down and its garbage collected first), they are never scanned again; what a test creates
# is collected as usual (reference counting, and the collector's young generations, polled ten times less often).
def _collect_and_freeze() -> None:
    gc.collect()
    gc.freeze()


def pytest_collection_finish(session):
    gc.set_threshold(7000, 10, 10)
    _collect_and_freeze()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item, nextitem):
    yield
    if nextitem is None or nextitem.path != item.path:
        _collect_and_freeze()


def pytest_sessionfinish(session, exitstatus):
    import shutil

    shutil.rmtree(_SCRATCH, ignore_errors=True)


#: The test files that take longest, longest first (as a run of the suite on the 2-core machine timed them): run
#: first, so that under pytest-xdist (a file per process at a time, in collection order: ``--no-loadscope-reorder``,
#: not by the number of tests) the short files come last and fill in, and the two processes end together (the
#: longest-processing-time-first rule). The other files follow in their own order.
LONGEST_FILES = ("test_vehicles.py", "test_studies_scale.py", "test_studies_faults.py", "test_hostile.py",
                 "test_report.py", "test_results.py", "test_fuzz.py", "test_update.py", "test_runup.py",
                 "test_mode_export.py", "test_startup.py", "test_calibration_reproducible.py", "test_studies_cli.py",
                 "test_hammer.py", "test_docs.py")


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
