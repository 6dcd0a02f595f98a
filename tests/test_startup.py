"""Fast start: the numpy replacements on the idle path agree with scipy, and light commands import no heavy library."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

from suv_mj.dynamics import lagrange
from suv_mj.util.assignment import linear_sum_assignment


def _brute_force(C):
    """The cheapest assignment by trying every one (the costs of all of them summed at once, in itertools' order)."""
    perms = np.array(list(itertools.permutations(range(C.shape[1]), C.shape[0])))
    return perms[np.argmin(C[np.arange(C.shape[0]), perms].sum(axis=1))]


def test_assignment_is_optimal_against_brute_force():
    rng = np.random.default_rng(3)
    for n in range(1, 7):
        for _ in range(20):
            C = rng.normal(size=(n, n + rng.integers(0, 2)))
            rows, cols = linear_sum_assignment(C)
            assert list(rows) == list(range(n)) and len(set(cols)) == n
            assert C[rows, cols].sum() == pytest.approx(C[range(n), _brute_force(C)].sum(), abs=1e-12)


def test_assignment_matches_scipy_on_13x13():
    from scipy.optimize import linear_sum_assignment as scipy_lsa

    rng = np.random.default_rng(4)
    for _ in range(200):
        C = rng.uniform(size=(13, 13))
        assert list(linear_sum_assignment(C)[1]) == list(scipy_lsa(C)[1])


def test_assignment_refuses_bad_input():
    with pytest.raises(ValueError, match="rows"):
        linear_sum_assignment(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="non-finite"):
        linear_sum_assignment(np.array([[np.nan]]))


def test_eq26_frequencies_by_null_space_equal_the_augmented_eigenproblem(model):
    lag = lagrange.assemble(model)
    reduced = lagrange.natural_frequencies(lag)
    augmented = lagrange.natural_modes(lag)[0]  # scipy's generalised eigensolver on eq. 26 as written
    np.testing.assert_allclose(reduced, augmented, rtol=1e-9)


def test_eq26_frequencies_refuse_singular_constraints(model):
    from dataclasses import replace

    from suv_mj.model import ModelError

    sys_ = lagrange.assemble(model)
    singular = replace(sys_, A_L=np.vstack([sys_.A_L[:5], sys_.A_L[4:5]]))
    with pytest.raises(ModelError, match="singular"):
        lagrange.natural_frequencies(singular)


def test_rigid_transforms_match_scipy_rotation():
    from scipy.spatial.transform import Rotation

    from suv_mj.recording.record import rigid_transforms

    rng = np.random.default_rng(5)
    rotvec = np.vstack([rng.normal(size=(50, 3)), np.zeros((1, 3))])
    com, c_new = np.array([0.3, -1.2, 0.5]), rng.normal(size=(51, 3))
    t, q = rigid_transforms(com, c_new, rotvec)
    rot = Rotation.from_rotvec(rotvec)
    np.testing.assert_allclose(t, c_new - rot.apply(com), atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(q * rot.as_quat(), axis=1)), 1.0, atol=1e-12)  # same rotation


HEAVY = ("scipy", "rerun", "pandas", "matplotlib")


LIGHT_COMMANDS = [["modes"], ["ods"], ["whatif", "--scale", "radiator.mass=1.2"],
                  ["idle", "--no-record", "--out", "{tmp}/run"]]


@pytest.fixture(scope="module")
def light_imports(tmp_path_factory) -> list[dict]:
    """Each light command's exit status and the heavy libraries imported once it has run, all of them run in turn
    in one fresh interpreter (one start-up instead of four). Imports only accumulate, and whatever an earlier
    command left cached was computed, and its libraries imported, while that command ran: a heavy import by any
    command shows in its own entry (and in the later ones)."""
    tmp = tmp_path_factory.mktemp("light")
    commands = [[a.format(tmp=tmp) for a in argv] + ["--json"] for argv in LIGHT_COMMANDS]
    code = ("import contextlib, io, json, sys\nfrom suv_mj.cli import main\n"
            f"for argv in {commands!r}:\n"
            "    try:\n        with contextlib.redirect_stdout(io.StringIO()):\n            rc = main(argv)\n"
            "    except BaseException as exc:\n        rc = repr(exc)\n"
            "    print(json.dumps({'rc': rc, 'heavy': sorted({m.split('.')[0] for m in sys.modules} & set(%r))}))\n"
            % (HEAVY,))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return [json.loads(line) for line in out.strip().splitlines()[-len(commands):]]


@pytest.mark.parametrize("index", range(len(LIGHT_COMMANDS)), ids=[a[0] for a in LIGHT_COMMANDS])
def test_light_commands_import_no_heavy_library(light_imports, index):
    assert light_imports[index] == {"rc": 0, "heavy": []}, LIGHT_COMMANDS[index]


def test_evaluator_without_store_equals_the_stored_path_with_repeated_designs(model, tmp_path):
    from suv_mj.dynamics.parametric import ParametricSystem
    from suv_mj.studies.design import DesignSpace
    from suv_mj.studies.runner import Evaluator

    ps = ParametricSystem.build(model)
    space = DesignSpace.declared(ps)
    rng = np.random.default_rng(7)
    X = space.values(rng.uniform(space.lower, space.upper, (40, len(space.keys))))
    X = np.vstack([X, X[[3, 0, 3]], -0.0 * X[:1] + X[:1]])  # repeats, in and out of order
    plain = Evaluator(ps, progress=False)
    lv, amp = plain.evaluate(X)
    with Evaluator(ps, store=tmp_path / "s.sqlite", progress=False) as stored:
        lv_s, amp_s = stored.evaluate(X)
    np.testing.assert_array_equal(lv, lv_s)
    np.testing.assert_array_equal(amp, amp_s)
    np.testing.assert_allclose(lv, ps.seat_levels(space.keys, X), atol=1e-9)  # the plain batch of the same designs
    assert plain.stats.to_dict() == stored.stats.to_dict() == {"evaluated": 40, "cached": 0}


def test_console_entry_keeps_every_output_and_the_exit_status(tmp_path):
    """``entry`` skips the interpreter's teardown: the run folder, stdout and the status must all still arrive."""
    code = "from suv_mj.cli import entry; entry()"
    run = subprocess.run([sys.executable, "-c", code, "idle", "--json", "--out", str(tmp_path / "run")],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert on_disk["seat_level_db"] == summary["seat_level_db"]
    from suv_mj.recording import record

    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["idle.png", "model.xml", record.RECORDING_NAME,
                                                                   "seat.csv", "summary.json"]
    assert (tmp_path / "run" / "idle.png").read_bytes()[:4] == b"\x89PNG"
    from rerun.chunk import RrdReader

    from suv_mj.dynamics import simulate
    from suv_mj.model import load

    def rows(path):  # rows per entity: a recording cut short by the exit would miss some
        out = {}
        for ch in RrdReader(path).store().stream().to_chunks():
            out[ch.entity_path] = out.get(ch.entity_path, 0) + ch.to_record_batch().num_rows
        return out

    model = load()
    here = record.record_run(model, simulate.idle(model), tmp_path / "here.rrd")
    assert rows(tmp_path / "run" / record.RECORDING_NAME) == rows(here)
    bad = subprocess.run([sys.executable, "-c", code, "whatif", "--scale", "nosuch.key=2"], capture_output=True,
                         text=True)
    assert bad.returncode == 2 and bad.stdout == "" and bad.stderr.count("\n") == 1


# ------------------------------------------------------------------ util.beside: one output written by a child
def test_beside_runs_the_work_in_a_child_while_the_block_runs(tmp_path):
    import os

    from suv_mj.util.beside import Beside

    out = tmp_path / "out.txt"
    with Beside(lambda: out.write_text(str(os.getpid())), scratch=tmp_path) as b:
        parent = os.getpid()
    assert b.pid is not None and int(out.read_text()) == b.pid != parent  # written by the child


def test_beside_does_the_work_here_where_the_child_could_not(tmp_path):
    """A child whose work raised (or that died): the work is done again in this process, where its error shows, and
    the child's temporary file is gone."""
    import os

    from suv_mj.util.beside import Beside

    parent = os.getpid()
    out = tmp_path / "out.txt"

    def work():
        if os.getpid() != parent:
            (tmp_path / f".out.txt.{os.getpid()}.tmp").write_text("half")
            os._exit(3)  # died midway, its temporary left behind
        out.write_text("here")

    with Beside(work, scratch=tmp_path):
        pass
    assert out.read_text() == "here" and sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]

    def fails():
        raise ValueError("the work's own error")

    with pytest.raises(ValueError, match="the work's own error"):
        with Beside(fails):
            pass


def test_beside_ends_the_child_when_the_block_raises(tmp_path):
    import os
    import time

    from suv_mj.util.beside import Beside

    started = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        with Beside(lambda: time.sleep(60)) as b:
            raise KeyboardInterrupt
    assert time.perf_counter() - started < 30  # not the child's 60 s
    with pytest.raises(ChildProcessError):
        os.waitpid(b.pid, os.WNOHANG)  # reaped: no zombie left


def test_beside_without_fork_does_the_work_at_the_end_of_the_block(tmp_path, monkeypatch):
    from suv_mj.util import beside

    monkeypatch.setattr(beside, "_can_fork", lambda: False)
    order = []
    with beside.Beside(lambda: order.append("work")):
        order.append("block")
    assert order == ["block", "work"]
