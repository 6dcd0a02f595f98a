"""Issue 20: the classes of bad input a hostile trial found in the CLI and the lab, each with several cases.

Every refusal goes through :func:`helpers.refused`: exit 2, one stderr line naming the option, key or file, no
traceback, nothing created, changed or removed in the working folder or in what the user owns. Where the brief
says "before any work", the computations are made to fail (:func:`helpers.no_work`).
"""

from __future__ import annotations

import json
import math
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from helpers import SHIPPED_TEXT, held_elsewhere, no_work, refused, short_hammer_records, tree_digest, variant
from suv_mj.analyses import runup
from suv_mj.analyses.context import AnalysisContext
from suv_mj.cli import app as cli
from suv_mj.dynamics import linear
from suv_mj.lab import hammer, uff
from suv_mj.model import ModelError, loads, parse_override
from suv_mj.util import io, runs

ROOT = Path(__file__).resolve().parent.parent


# ------------------------------------------------------------------ 1. --uff goes through the --out check
@pytest.mark.parametrize("place,needle", [
    (ROOT / "models" / "new.uff", "models/"),
    (ROOT / "suv_mj" / "new.uff", "package source"),
    (ROOT / "tests" / "new.uff", "tests/"),
    ("/proc/self/new.uff", "/proc"),
    ("/sys/new.uff", "/sys"),
    ("x" * 300 + ".uff", "longer than"),
])
@pytest.mark.parametrize("command", [["modes"], ["idle", "--no-record"], ["frf"], ["hammer", "--hits", "1"]])
def test_1_uff_into_protected_or_impossible_places_is_refused_before_any_work(work, capsys, monkeypatch, command,
                                                                             place, needle):
    no_work(monkeypatch)
    monkeypatch.setattr(hammer, "hammer_test", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    refused(capsys, [*command, "--out", work / "run", "--uff", place], "--uff", needle)


def test_1_uff_inside_git_an_existing_file_a_folder_a_missing_folder(work, capsys, monkeypatch):
    no_work(monkeypatch)
    (work / ".git").mkdir()
    mine = work / "mine.uff"
    mine.write_text("precious")
    (work / "folder.uff").mkdir()
    for place, needle in ((work / ".git" / "x.uff", ".git"), (mine, "exists"), (work / "folder.uff", "is a folder"),
                          (work / "no" / "x.uff", "does not exist"), (work / "run" / "x.uff", "--out"),
                          (work / "run", "--out")):
        for command in (["modes"], ["idle", "--no-record"], ["hammer"]):
            err = refused(capsys, [*command, "--out", work / "run", "--uff", place], "--uff", needle)
            assert "--force" not in err  # --uff has none: never offered
    assert mine.read_text() == "precious"


def test_1_uff_in_a_read_only_folder_is_refused_before_idle_or_hammer_run(work, capsys, monkeypatch):
    no_work(monkeypatch)
    monkeypatch.setattr(hammer, "hammer_test", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    ro = work / "ro"
    ro.mkdir()
    real = io.tempfile.mkdtemp

    def denied(*a, dir=None, **k):  # what a read-only folder answers, as root sees it on a read-only mount too
        if dir is not None and Path(dir) == ro:
            raise PermissionError(13, "Permission denied")
        return real(*a, dir=dir, **k)

    monkeypatch.setattr(io.tempfile, "mkdtemp", denied)
    for command in (["idle", "--no-record"], ["hammer"], ["modes"], ["frf"]):
        refused(capsys, [*command, "--out", work / "run", "--uff", ro / "x.uff"], "--uff", "cannot write")


def test_1_uff_being_written_by_another_run_is_refused(work, capsys, monkeypatch):
    no_work(monkeypatch)
    dest = work / "shared.uff"
    with held_elsewhere(dest, "--uff") as pid:
        refused(capsys, ["modes", "--uff", dest], "--uff", "is running", str(pid))
        refused(capsys, ["idle", "--no-record", "--out", work / "r", "--uff", dest], "--uff", "is running")


# ------------------------------------------------------------------ 2. compare / compare-test validate their inputs
def _run(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(text)
    return folder


GOOD = json.dumps({"seat_level_db": 78.8, "modes": [{"id": "floor.bounce", "frequency_hz": 1.11}]})


@pytest.mark.parametrize("text,needle", [
    ("[1, 2, 3]", "expected a JSON object"),
    ("null", "got null"),
    ('"text"', "got str"),
    ("{not json", "not readable as JSON"),
    ('{"seat_level_db": true}', "seat_level_db: expected a level"),
    ('{"seat_level_db": "78.8"}', "seat_level_db: expected a level"),
    ('{"seat_level_db": NaN}', "NaN"),
    ('{"time_domain_db": -Infinity}', "Infinity"),
    ('{"seat_level_db": 1e999}', "not a finite number"),
    ('{"delta_db": 1e308}', "plausible range"),
    ('{"modes": [{"id": "floor.bounce", "frequency_hz": 0}]}', "above 0 Hz"),
    ('{"modes": [{"id": "floor.bounce", "frequency_hz": -3.2}]}', "above 0 Hz"),
    ('{"modes": [{"id": "floor.bounce", "frequency_hz": "1.1"}]}', "modes[0]: frequency_hz"),
    ('{"modes": [{"id": 7, "frequency_hz": 1.1}]}', "modes[0]: id"),
    ('{"modes": [3]}', "modes[0]: expected an object"),
    ('{"modes": {"floor.bounce": 1.1}}', "modes: expected a list"),
    ('{"model": [1]}', "model: expected an object"),
])
def test_2_compare_refuses_a_json_that_is_not_what_suv_mj_writes(work, capsys, text, needle):
    a = _run(work / "a", "summary.json", GOOD)
    b = _run(work / "b", "summary.json", text)
    err = refused(capsys, ["compare", a, b, "--out", work / "cmp"], "summary.json", needle)
    assert str(b) in err


@pytest.mark.parametrize("text,needle", [
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n", "only a header"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n1,0.1\n", "one frequency"),
    ("frequency_hz\n1\n2\n", "one column"),
    ("", "empty"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n1,0.1\n2,abc\n", "'abc' is not a number"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n1,0.1\n2,nan\n", "not a finite number"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n1,0.1\ninf,0.2\n", "not a finite number"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n1,0.1\n2,0.2,7\n", "3 cells for 2 columns"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n1,0.1\n1,0.2\n", "appears twice"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n1,0.1\n2,0\n", "above 0"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n-1,0.1\n2,0.2\n", "outside"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n1,1e-300\n2,0.2\n", "plausible range"),
    ("frequency_hz,baseline_abs_m_s2_per_Nm\n1,1e300\n2,0.2\n", "plausible range"),
])
def test_2_compare_refuses_an_frf_table_it_cannot_compare(work, capsys, text, needle):
    a = _run(work / "a", "frf.csv", "frequency_hz,baseline_abs_m_s2_per_Nm\n1,0.1\n2,0.2\n")
    b = _run(work / "b", "frf.csv", text)
    refused(capsys, ["compare", a, b, "--out", work / "cmp"], "frf.csv", needle)


def test_2_compare_refuses_a_fifo_or_a_folder_as_a_run_file(work, capsys):
    a = _run(work / "a", "summary.json", GOOD)
    (work / "b").mkdir()
    os.mkfifo(work / "b" / "summary.json")
    refused(capsys, ["compare", a, work / "b", "--out", work / "cmp"], "summary.json", "FIFO")
    (work / "c" / "frf.csv").mkdir(parents=True)
    refused(capsys, ["compare", a, work / "c", "--out", work / "cmp"], "frf.csv", "folder")


def _frf_table(path: Path, f, h) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    rows = "\n".join(f"{x:.9g},{abs(y):.9g},{math.degrees(np.angle(y)):.9g}" for x, y in zip(f, h))
    (path / "frf.csv").write_text("frequency_hz,baseline_abs_m_s2_per_Nm,baseline_phase_deg\n" + rows + "\n")
    return path


def test_2_compare_aligns_frfs_by_frequency(work, capsys, model):
    """A descending or differently sampled frf.csv of the same model gives the answer of the ascending one."""
    sys_ = linear.linearize(model)
    f = np.linspace(0.5, 50.0, 400)
    h = sys_.frf(f)
    a = _frf_table(work / "a", f, h)
    same_desc = _frf_table(work / "desc", f[::-1], h[::-1])
    shuffled = np.random.default_rng(1).permutation(len(f))
    same_shuffled = _frf_table(work / "shuffled", f[shuffled], h[shuffled])
    g = np.linspace(0.3, 60.0, 1500)  # finer, wider, sampled elsewhere
    finer = _frf_table(work / "finer", g, sys_.frf(g))
    for other, limit in ((same_desc, 1e-9), (same_shuffled, 1e-9), (finer, 0.05)):
        assert cli.main(["compare", str(a), str(other), "--json", "--out", str(work / f"c-{other.name}")]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["frf"]["max_db"] <= limit, (other.name, out["frf"])  # 54 dB before, for identical data
    # the band in common only: B covers 20-30 Hz, so the lines of A there are compared
    part = _frf_table(work / "part", f[(f >= 20) & (f <= 30)], h[(f >= 20) & (f <= 30)])
    assert cli.main(["compare", str(a), str(part), "--out", str(work / "c-part")]) == 0
    assert "over 20" in capsys.readouterr().out
    # none in common: said, in the table and the JSON
    high = _frf_table(work / "high", np.linspace(60, 90, 50), sys_.frf(np.linspace(60, 90, 50)))
    assert cli.main(["compare", str(a), str(high), "--json", "--out", str(work / "c-none")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frf"] is None and "no common frequency band" in out["frf_note"]
    assert "no common frequency band" in (work / "c-none" / "compare.txt").read_text()


def _uff_file(path: Path, sets) -> Path:
    import pyuff

    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    return path


def _frf_set(x, data, node=900, direction=3):
    import pyuff

    return pyuff.prepare_58(binary=0, func_type=4, rsp_node=node, rsp_dir=direction, ref_node=100, ref_dir=5,
                            data=np.asarray(data, complex), x=np.asarray(x, float), id1="test frf", rsp_ent_name="x",
                            ref_ent_name="ref", abscissa_spacing=0, abscissa_spec_data_type=18,
                            ordinate_spec_data_type=12, orddenom_spec_data_type=13)


def _mode_set(freq, shape, nums):
    import pyuff

    s = np.asarray(shape, float)
    return pyuff.prepare_55(model_type=1, id1="test mode", id2="lab", id3="NONE", id4="NONE", id5="NONE",
                            analysis_type=2, data_ch=2, spec_data_type=8, data_type=2, n_data_per_node=3,
                            r1=s[:, 0], r2=s[:, 1], r3=s[:, 2], node_nums=np.asarray(nums), load_case=1, mode_n=1,
                            modal_m=1.0, freq=float(freq), modal_damp_vis=0.05, modal_damp_his=0.0)


def test_2_compare_test_refuses_a_uff_file_with_numbers_it_cannot_compare(work, capsys, monkeypatch):
    import pyuff

    f = np.linspace(2, 40, 50)
    h = np.full(len(f), 1e-3 + 0j)
    cases = []
    bad_x = f.copy()
    bad_x[3] = np.nan
    cases.append(([_frf_set(bad_x, h)], "x (frequency, Hz)"))
    bad_x = f.copy()
    bad_x[-1] = np.inf
    cases.append(([_frf_set(bad_x, h)], "x (frequency, Hz)"))
    bad_h = h.copy()
    bad_h[7] = np.inf  # pyuff writes it as 1.8e308
    cases.append(([_frf_set(f, bad_h)], "beyond the plausible range"))
    cases.append(([_frf_set(f, np.zeros(len(f)))], "zero at every frequency"))
    cases.append(([_frf_set(np.linspace(-5, 5, 50), h)], "0 or above"))
    nums = [901, 902]
    cases.append(([_mode_set(0.0, np.ones((2, 3)), nums)], "freq (Hz)"))
    cases.append(([_mode_set(-2.0, np.ones((2, 3)), nums)], "above 0"))
    cases.append(([_mode_set(np.nan, np.ones((2, 3)), nums)], "freq"))
    cases.append(([_mode_set(np.inf, np.ones((2, 3)), nums)], "freq"))
    cases.append(([_mode_set(5.0, np.zeros((2, 3)), nums)], "zero at every node"))
    bad_shape = np.ones((2, 3))
    bad_shape[1, 2] = np.nan
    cases.append(([_mode_set(5.0, bad_shape, nums)], "r3"))
    for k, (sets, needle) in enumerate(cases):
        path = _uff_file(work / f"bad{k}.uff", sets)
        refused(capsys, ["compare-test", path, "--out", work / "ct"], f"bad{k}.uff", needle)
    for token in ("nan", "inf", "-inf"):  # in the file's text (pyuff itself writes NaN data as 0)
        marked = h.copy()
        marked[5] = 7e-3
        path = _uff_file(work / f"text-{token}.uff", [_frf_set(f, marked)])
        path.write_text(path.read_text().replace("7.00000000000e-03", f"{token:>17s}", 1))
        refused(capsys, ["compare-test", path, "--out", work / "ct"], f"text-{token}.uff", "data: value 6 is")
    (work / "empty.uff").write_text("")
    refused(capsys, ["compare-test", work / "empty.uff", "--out", work / "ct"], "empty.uff", "no dataset")
    # datasets with a field missing or of the wrong length (as a file another tool wrote could give them)
    for k, (patch, needle) in enumerate(((lambda s: s.pop("x"), "x (frequency, Hz): missing"),
                                         (lambda s: s.update(data=s["data"][:-1]), "data: 49 values"),
                                         (lambda s: s.pop("rsp_node"), "rsp_node: missing"))):
        s = _frf_set(f, h)
        s["type"] = 58
        patch(s)
        monkeypatch.setattr(pyuff.UFF, "read_sets", lambda self, s=s: [s])
        path = work / f"fields{k}.uff"
        path.write_text("anything\n")
        refused(capsys, ["compare-test", path, "--out", work / "ct"], f"fields{k}.uff", needle)


# ------------------------------------------------------------------ 3. no wrong number
@pytest.mark.parametrize("point,needle", [
    ("rear_floor:-2.3,-0.5,0.4:1e308,1e308,0", "length must lie between"),
    ("rear_floor:-2.3,-0.5,0.4:1e200,1e200,1e200", "length must lie between"),
    ("rear_floor:-2.3,-0.5,0.4:1e-300,0,0", "non-zero vector"),
    ("rear_floor:-2.3,-0.5,0.4:1e-9,0,0", "length must lie between"),
    ("rear_floor:1e308,1e308,0", "m, far outside"),
    ("rear_floor:-2.3,-0.5,1e300:z", "outside the rear_floor box"),
    ("rear_floor:nan,0,0", "finite"),
])
@pytest.mark.parametrize("command", [["idle", "--no-record"], ["frf"], ["sweep"], ["study", "optimize"]])
def test_3_point_that_gives_no_finite_level_is_refused_before_the_work(work, capsys, monkeypatch, command, point,
                                                                       needle):
    no_work(monkeypatch)
    refused(capsys, [*command, "--point", point, "--out", work / "run"], "--point", needle)


@pytest.mark.parametrize("point", ["intercooler:0.86,0,0.45:x", "intercooler:0.86,0,0.45:y",
                                   "radiator:0.78,0,0.64:x"])
@pytest.mark.parametrize("command", [["idle", "--no-record"], ["frf"], ["whatif", "--scale", "radiator.mass=1.1"]])
def test_3_point_along_a_direction_nothing_moves_is_refused(work, capsys, command, point):
    """The intercooler only bounces and the radiator bounces and rolls: their x (and y) response is exactly
    zero, whose level would be -inf dB; refused before the idle run."""
    refused(capsys, [*command, "--point", point, "--out", work / "run"], "--point", "no coordinate", "-inf")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan"), [1.0, math.inf]])
def test_3_the_one_json_writer_refuses_a_number_that_is_not_finite(tmp_path, value):
    doc = {"points": [{"label": "p", "level_db": value}]}
    with pytest.raises(io.NonFiniteError, match=r"points\[0\]\.level_db"):
        io.json_text(doc)
    with pytest.raises(io.NonFiniteError):
        io.atomic_write_json(tmp_path / "x.json", doc)
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a temporary file
    assert json.loads(io.json_text({"a": np.float32(1.5), "b": [np.int64(2)], "c": None})) == \
        {"a": 1.5, "b": [2], "c": None}


def test_3_a_non_finite_result_is_refused_with_exit_2_and_nothing_saved(work, capsys, monkeypatch):
    from suv_mj.lab import compare as cmp

    a = _run(work / "a", "summary.json", GOOD)
    b = _run(work / "b", "summary.json", GOOD)
    real = cmp.RunComparison.to_dict
    monkeypatch.setattr(cmp.RunComparison, "to_dict", lambda self: {**real(self), "broken": math.inf})
    refused(capsys, ["compare", a, b, "--out", work / "cmp"], "broken", "not a finite number")


def test_3_a_swept_point_is_named_in_the_table_never_the_seat(work, capsys):
    assert cli.main(["sweep", "--points", "20", "--point", "rear_floor:-2.3,-0.5,0.4", "--out", str(work / "s")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("point rear_floor:-2.3,-0.5,0.4 level vs engine speed") and "seat level" not in out
    assert cli.main(["sweep", "--points", "20", "--out", str(work / "t")]) == 0
    assert capsys.readouterr().out.startswith("seat level vs engine speed")


# ------------------------------------------------------------------ 4. one lock for every run folder
@pytest.mark.parametrize("argv", [
    ["idle", "--no-record"], ["frf"], ["sweep"], ["sweep", "--time-domain"], ["modes"], ["hammer"], ["compare", "A", "B"], ["compare-test", "x.uff"], ["reproduce", "--quick"],
    ["whatif", "--scale", "radiator.mass=1.1"], ["study", "doe"], ["study", "optimize"],
])
def test_4_a_second_run_with_the_same_out_is_refused_at_once(work, capsys, monkeypatch, held_out, argv):
    no_work(monkeypatch)
    monkeypatch.setattr(hammer, "hammer_test", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    target, pid, held = held_out
    refused(capsys, [*argv, "--out", target], "--out", "is running in another process", f"pid {pid}",
            where=target.parent)  # the holder's lock file untouched, nothing beside it
    assert sorted(p.name for p in target.parent.iterdir()) == held  # no lock file of its own, no .out.<random>.tmp
    assert sorted(p.name for p in work.iterdir()) == []  # and nothing in the working folder


@pytest.fixture(scope="module")
def held_out(tmp_path_factory):
    """(run folder, pid, what its parent holds): a run folder that one other process holds for every command of
    test 4 (a holder started per command cost a Python start-up each; the lock it holds is the same)."""
    target = tmp_path_factory.mktemp("held") / "out"
    with held_elsewhere(target) as pid:
        yield target, pid, sorted(p.name for p in target.parent.iterdir())


def test_4_the_run_lock_is_released_however_a_command_ends(work, capsys, monkeypatch):
    from suv_mj.analyses import frf_run

    before = tree_digest(work)
    for exc, code in ((KeyboardInterrupt(), 130), (RuntimeError("boom"), None), (ModelError("bad"), 2)):
        def plot(self, exc=exc):
            raise exc

        monkeypatch.setattr(frf_run.FrfResult, "plot", plot)  # frf.csv is already in the staging folder then
        if code is None:
            with pytest.raises(RuntimeError):
                cli.main(["frf", "--points", "50", "--out", str(work / "run")])
        else:
            assert cli.main(["frf", "--points", "50", "--out", str(work / "run")]) == code
        capsys.readouterr()
        assert tree_digest(work) == before, exc  # no run folder, no staging copy, no lock file, no runs/
        assert not runs._HELD
    monkeypatch.undo()
    assert cli.main(["frf", "--points", "50", "--out", str(work / "run")]) == 0  # and the folder is free again


def test_4_a_folder_filled_by_another_program_meanwhile_is_not_overwritten(work, capsys, monkeypatch):
    from suv_mj.analyses import frf_run

    real = frf_run.FrfResult.save

    def save(self, folder):
        (work / "run").mkdir()
        (work / "run" / "theirs.txt").write_text("theirs")  # written while this run was working
        return real(self, folder)

    monkeypatch.setattr(frf_run.FrfResult, "save", save)
    assert cli.main(["frf", "--points", "50", "--out", str(work / "run")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "cannot be put in place" in err and err.count("\n") == 1
    assert sorted(p.name for p in work.iterdir()) == ["run"] and os.listdir(work / "run") == ["theirs.txt"]


def test_4_claims_within_one_process_are_reentrant_and_counted(tmp_path):
    target = tmp_path / "deep" / "out"
    with runs.claims():
        lock = runs.claim(target)
        with runs.RunLock(target):  # a study takes its lock again around its work
            assert (tmp_path / "deep" / ".out.lock").exists()
        assert (tmp_path / "deep" / ".out.lock").exists()  # still claimed
        assert lock._held
    assert not (tmp_path / "deep").exists()  # the parent the claim made goes with it
    with held_elsewhere(target) as pid, pytest.raises(runs.BusyError, match=f"pid {pid}"):
        runs.RunFolder(target)


# ------------------------------------------------------------------ 5. numbers
@pytest.mark.parametrize("seed", ["-1", str(2**64), str(2**32), "-4294967296"])
def test_5_hammer_seed_has_the_bounds_of_study_seed(work, capsys, monkeypatch, seed):
    no_work(monkeypatch)
    refused(capsys, ["hammer", "--seed", seed, "--out", work / "h"], "--seed", "between 0 and 4294967295")
    refused(capsys, ["study", "optimize", "--seed", seed, "--out", work / "h"], "--seed", "between 0 and 4294967295")


def test_5_hammer_seed_at_its_bounds_is_accepted():
    for seed in (0, 2**32 - 1):
        hammer.HammerSettings(seed=seed).check()
    for seed in (-1, 2**32, 2**64, 1.5, True):
        with pytest.raises(ModelError, match="--seed"):
            hammer.HammerSettings(seed=seed).check()


def test_5_excitation_frequency_one_rule_for_the_file_set_and_cases(work, capsys, model):
    """The frequency is the engine order's, order × speed / 60, within 1 %: given alone (--set, a case) it moves
    the engine speed with it; given with the engine speed (a file gives both) the two must agree."""
    m = model.with_overrides([parse_override("set", "excitation.frequency=30 Hz")])
    assert m.excitation.frequency == pytest.approx(30.0) and m.excitation.rpm == pytest.approx(900.0)
    m = model.with_overrides([parse_override("set", "excitation.engine_speed=900 rpm")])
    assert m.excitation.frequency == pytest.approx(30.0)
    both = [parse_override("set", "excitation.frequency=30 Hz"), parse_override("set", "excitation.engine_speed=900 rpm")]
    assert model.with_overrides(both).excitation.frequency == pytest.approx(30.0)  # they agree
    for pair in (("excitation.frequency=30 Hz", "excitation.engine_speed=830 rpm"),
                 ("excitation.engine_speed=830 rpm", "excitation.frequency=30 Hz"),
                 ("excitation.frequency=30 Hz", "excitation.order=4")):
        with pytest.raises(ModelError, match="not both"):
            model.with_overrides([parse_override("set", t) for t in pair])
    # the file: both lines must agree; the message names the engine speed that frequency asks for
    p = variant(work, 'frequency = { value = "27.7 Hz"', 'frequency = { value = "30 Hz"')
    refused(capsys, ["modes", "--model", p], "excitation.frequency", "900 rpm")
    # the command line and a cases file follow the same rule
    assert cli.main(["whatif", "--set", "excitation.frequency=30 Hz", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frequency_hz"] == pytest.approx(30.0)
    refused(capsys, ["whatif", "--set", "excitation.frequency=30 Hz", "--set", "excitation.engine_speed=830 rpm",
                     "--out", work / "w"], "excitation.frequency", "not both")
    cases = work / "cases.toml"
    cases.write_text('[[case]]\nname = "clash"\nset = { "excitation.frequency" = "30 Hz", '
                     '"excitation.engine_speed" = "830 rpm" }\n')
    refused(capsys, ["whatif", "--cases", cases, "--out", work / "b"], "case 'clash' (row 1)", "not both")


def _bushing_block() -> str:
    i = SHIPPED_TEXT.index("[radiator.bushing]\n")
    return SHIPPED_TEXT[i:SHIPPED_TEXT.index("[radiator.hose_upper]")]


@pytest.mark.parametrize("change", ["copy", "reordered", "flipped", "swapped", "restiffened"])
def test_5_a_connector_group_that_duplicates_another_is_refused(work, capsys, change):
    block = _bushing_block().replace("[radiator.bushing]", "[radiator.bushing_copy]")
    doc = loads(SHIPPED_TEXT)
    c = next(c for c in doc.connectors if c.key == "radiator.bushing")
    pts, dirs = c.points.tolist(), c.directions.tolist()
    if change == "reordered":
        pts, dirs = pts[::-1], dirs[::-1]
    if change == "flipped":
        dirs = [[-x for x in d] for d in dirs]
    lines = block.splitlines()
    lines = [f"points = {{ value = {pts}, unit = \"m\", source = \"copy\" }}" if l.startswith("points") else
             f"directions = {{ value = {dirs}, unit = \"\", source = \"copy\" }}" if l.startswith("directions") else l
             for l in lines]
    if change == "swapped":
        lines = [l.replace('"front_floor"', '"X"').replace('"radiator"', '"front_floor"').replace('"X"', '"radiator"')
                 if l.startswith("body_") else l for l in lines]
    if change == "restiffened":
        lines = [l.replace("53.3 N/mm", "20 N/mm") for l in lines]
    at = SHIPPED_TEXT.index("[radiator.hose_upper]")
    p = work / "dup.toml"
    p.write_text(SHIPPED_TEXT[:at] + "\n".join(lines) + "\n\n" + SHIPPED_TEXT[at:])
    refused(capsys, ["modes", "--model", p], "radiator.bushing_copy: duplicates radiator.bushing")


def test_5_a_connector_group_at_other_points_is_not_a_duplicate(model):
    block = _bushing_block().replace("[radiator.bushing]", "[radiator.bushing_extra]").replace("0.78, ", "0.70, ")
    at = SHIPPED_TEXT.index("[radiator.hose_upper]")
    m = loads(SHIPPED_TEXT[:at] + block + SHIPPED_TEXT[at:])
    assert len(m.connectors) == len(model.connectors) + 1


@pytest.mark.parametrize("argv,needle", [
    (["--set", "radiator.bushing.stiffness=1e-30 N/mm"], "--set radiator.bushing.stiffness"),
    (["--set", "powertrain.roll_mount.stiffness=1e-7 N/m"], "--set powertrain.roll_mount.stiffness"),
    (["--scale", "intercooler.hose_upper.stiffness=1e-33"], "--scale intercooler.hose_upper.stiffness"),
    (["--set", "joints.c1.rx.stiffness=1e-30 N*m/rad"], "joints.c1.rx.stiffness"),
    (["--set", "floor_joints.c1.torsion_stiffness=1e-30 N*m/rad"], "floor_joints.c1.torsion_stiffness"),  # schema 1
])
def test_5_a_positive_but_negligible_stiffness_is_refused_as_implausible(work, capsys, monkeypatch, argv, needle):
    no_work(monkeypatch)
    refused(capsys, ["modes", *argv], needle, "below the plausible range")


def test_5_a_negligible_stiffness_in_a_file_or_a_case_too_and_zero_keeps_its_message(work, capsys):
    p = variant(work, 'stiffness = { value = "53.3 N/mm"', 'stiffness = { value = "1e-30 N/mm"')
    refused(capsys, ["modes", "--model", p], "radiator.bushing.stiffness", "below the plausible range")
    cases = work / "cases.toml"
    cases.write_text('[[case]]\nname = "tiny"\nset = { "radiator.bushing.stiffness" = "1e-30 N/mm" }\n')
    refused(capsys, ["whatif", "--cases", cases, "--out", work / "b"], "case 'tiny'", "below the plausible range")
    # an exact zero frees a rigid-body mode, and says so
    p = variant(work, 'stiffness = { value = "28.9 N/mm"', 'stiffness = { value = "0 N/mm"', "zero.toml")
    p = variant(work, 'stiffness = { value = "28.9 N/mm"', 'stiffness = { value = "0 N/mm"', "zero.toml")
    text = p.read_text().replace('stiffness = { value = "31.6 N/mm"', 'stiffness = { value = "0 N/mm"', 1)
    p.write_text(text)
    refused(capsys, ["modes", "--model", p], "rigid-body mode")


# ------------------------------------------------------------------ 6. run-up and hammer
def test_6_sweep_time_domain_at_the_documented_minimum_duration(work, capsys):
    assert cli.main(["sweep", "--time-domain", "--duration", "0.5", "--no-record", "--json", "--points", "50",
                     "--out", str(work / "s")]) == 0
    td = json.loads(capsys.readouterr().out)["time_domain"]
    assert td["duration_s"] == 0.5 and len(td["rpm"]) >= 2
    assert "Hann window of 7 order cycles" in td["tracking"]  # 14.6 cycles in 0.5 s: two windows of 7
    assert all(math.isfinite(x) for x in td["seat_level_db"])


@pytest.mark.parametrize("argv,needles", [
    (["--rpm", "100:10000"], ["--rpm 100:10000", "990 s", "1.19e+07 steps", "min", "GB", "600 s"]),
    (["--rpm", "650:7000"], ["--rpm 650:7000", "635 s", "600 s"]),
    (["--rpm", "100:10000", "--duration", "600"], ["--duration 600", "7.2e+06 steps", "2e+06"]),
    (["--duration", "601"], ["--duration 601", "600 s"]),
    (["--duration", "0.49"], ["--duration 0.49", "0.5-600 s"]),
    (["--duration", "nan"], ["--duration nan"]),
    (["--duration", "inf"], ["--duration inf"]),
    (["--rpm", "100:110", "--duration", "0.5"], ["--duration 0.5", "1.75 order cycles", "--duration 2.29 s"]),
])
def test_6_every_run_up_size_is_bounded_before_the_work_with_its_estimate(work, capsys, monkeypatch, argv, needles):
    no_work(monkeypatch)
    monkeypatch.setattr(runup, "run_up", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    refused(capsys, ["sweep", "--time-domain", *argv, "--out", work / "s"], *needles)


def test_6_the_run_up_runs_in_chunks_with_progress_and_the_same_answer(model, monkeypatch):
    """Chunked (bounded memory) or in one rollout, the run-up is the same; progress reaches every step."""
    import tracemalloc

    ctx = AnalysisContext(model)
    seen = []
    monkeypatch.setattr(runup, "CHUNK_STEPS", 1000)
    tracemalloc.start()
    chunked = runup.run_up(model, (650, 750), 4.0, context=ctx, progress=lambda d, n: seen.append((d, n)))
    peak_chunked = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    monkeypatch.setattr(runup, "CHUNK_STEPS", 10**9)
    tracemalloc.start()
    whole = runup.run_up(model, (650, 750), 4.0, context=ctx)
    peak_whole = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    n = len(whole.trace_time)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen) and seen[-1] == (n, n) and len(seen) == -(-n // 1000)
    assert np.array_equal(chunked.trace_qpos, whole.trace_qpos)
    assert np.array_equal(chunked.trace_seat_accel, whole.trace_seat_accel)
    assert np.array_equal(chunked.seat_level_db, whole.seat_level_db)
    assert peak_chunked < peak_whole  # the rollout's full states never exist for the whole run
    plan = runup.plan_run_up(model, (650, 750), 4.0)
    assert plan.steps == n and plan.bytes == n * 8 * (2 + 3 + model.structure.size + 4)


@pytest.mark.parametrize("ms", [0.5, 0.5000000001, 3.0, 50.0])
def test_6_hammer_contact_range_includes_both_ends(ms):
    s = hammer.HammerSettings(contact_s=ms * 1e-3)
    s.check()
    f = hammer.pulse(s)
    # every step delivers the pulse's impulse over it: in all, 2 F T / pi, however short the contact
    assert f.sum() / s.sample_rate == pytest.approx(2 * s.peak_force_n * s.contact_s / math.pi, rel=1e-9)
    assert np.count_nonzero(f) == math.ceil(s.contact_s * s.sample_rate - 1e-9)


@pytest.mark.parametrize("ms", [0.4999, 50.001, 0.0, -3.0, math.nan, math.inf])
def test_6_hammer_contact_outside_its_range_is_refused(work, capsys, monkeypatch, ms):
    no_work(monkeypatch)
    refused(capsys, ["hammer", "--contact", str(ms), "--out", work / "h"], "--contact", "choose 0.5-50 ms")


def test_6_hammer_with_a_half_millisecond_contact_runs(work, capsys, monkeypatch):
    # records of 2 s instead of 8: the one-step pulse of 0.5 ms is the point, and the two modes checked below meet
    # the acceptance at 2 s as at 4 s and 8 s (the same five modes at 2 s and 4 s; at 8 s floor.bounce and
    # floor.roll meet it too)
    short_hammer_records(monkeypatch, duration_s=2.0)
    assert cli.main(["hammer", "--contact", "0.5", "--hits", "1", "--json", "--out", str(work / "h")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["settings"]["contact_s"] == pytest.approx(5e-4)
    # (the acceptance is 0.5 % and MAC 0.95 since the identification from the data: powertrain.bounce misses it
    # on one noisy 2 s record, powertrain.pitch meets it)
    assert "floor.bending" in out["meeting_acceptance"] and "powertrain.pitch" in out["meeting_acceptance"]


@pytest.fixture(scope="module")
def small_hammer(model):
    from suv_mj.analyses.points import seat_point

    # one hit of 2 s (the default record is 8 s): the Ctrl-C tests only write its UFF sets and the contract test
    # checks its methods and files, none of which depends on the record's length
    return hammer.hammer_test(model, seat_point(model), hammer.HammerSettings(hits=1, duration_s=2.0))


@pytest.mark.parametrize("command", [["hammer"], ["modes"], ["frf", "--points", "50"]])
def test_6_ctrl_c_while_the_uff_is_written_exits_130_and_leaves_nothing(work, capsys, monkeypatch, small_hammer,
                                                                       command):
    import pyuff

    monkeypatch.setattr(hammer, "hammer_test", lambda *a, **k: small_hammer)
    real = pyuff.UFF.write_sets

    def interrupted(self, sets, mode="add"):
        real(self, sets[:2], mode=mode)  # half the file is there when the signal comes
        try:
            os.kill(os.getpid(), signal.SIGINT)
        except BaseException as exc:  # as pyuff does: every exception becomes a plain Exception
            raise Exception("Cannot access the file") from exc

    monkeypatch.setattr(pyuff.UFF, "write_sets", interrupted)
    before, handler = tree_digest(work), signal.getsignal(signal.SIGINT)  # SIG_IGN in a job started with `&`
    code = cli.main([*command, "--out", str(work / "run"), "--uff", str(work / "x.uff")])
    err = capsys.readouterr().err
    assert code == 130 and err.strip().splitlines()[-1] == "suv-mj: interrupted" and "Traceback" not in err
    assert not (work / "x.uff").exists() and not list(work.glob(".x.uff*"))  # no partial file, no temporary
    if command == ["hammer"]:
        assert tree_digest(work) == before  # the UFF file is part of the run: no run folder either
    assert signal.getsignal(signal.SIGINT) is handler  # the caller's handler given back


def test_6_a_uff_write_that_fails_is_one_line(work, capsys, monkeypatch):
    monkeypatch.setattr(os, "link", lambda *a: (_ for _ in ()).throw(OSError(1, "Operation not permitted")))
    refused(capsys, ["modes", "--uff", work / "x.uff"], "--uff", "cannot be written", "Operation not permitted")


# ------------------------------------------------------------------ the lab's results keep the contract
@pytest.mark.figures
def test_lab_results_keep_the_result_contract(work, small_hammer, model):
    from suv_mj.lab import compare as cmp
    from suv_mj.lab import exports, labtest
    from suv_mj.util.figures import pyplot
    from suv_mj.util.results import Result

    sys_ = linear.linearize(model)
    md = linear.modes(sys_)
    from suv_mj.analyses import modeid

    path = uff.write(work / "m.uff", exports.modes_datasets(model, sys_, md, modeid.identify(model, sys_, md)))
    test = labtest.compare(model, uff.read(path), source=str(path), sys=sys_)
    a = _run(work / "a", "summary.json", GOOD)
    comparison = cmp.compare(a, a)
    from helpers import FigureReplay

    replay = FigureReplay()  # each figure rasterised for real by its result's first save, given again to the second
    for result, files in ((small_hammer, {"hammer.json", "hammer.txt", "hammer.png", "hammer_frf.csv"}),
                          (test, {"compare_test.json", "compare_test.txt", "compare_test.png"}),
                          (comparison, {"compare.json", "compare.txt", "compare.png"})):
        assert isinstance(result, Result)
        json.loads(io.json_text(result.to_dict()))
        assert result.table()
        fig, ax = pyplot().subplots()
        assert result.plot(ax=ax) is fig  # into the caller's axes
        pyplot().close(fig)
        folder = work / type(result).__name__
        folder.mkdir()
        with replay.drawing(folder.name):
            assert Path(result.save(folder)) == folder and {p.name for p in folder.iterdir()} == files
        run = work / f"{type(result).__name__}_run"  # core's one save: a run folder not yet open, opened and closed
        with replay.again(folder.name):
            assert result.save(runs.RunFolder(run)) == run and {p.name for p in run.iterdir()} == files
    assert json.loads((work / "TestComparison" / "compare_test.json").read_text()) == test.to_dict()


def test_a_sigterm_ends_the_command_as_a_ctrl_c_does_leaving_no_staging_folder_or_lock(tmp_path):
    """`kill`, a batch system's time limit or a closed terminal send SIGTERM: the console script unwinds, removes
    its half-made run folder and its lock, says so in one line and exits 143 (128 + 15), as a shell reports it."""
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    code = "import sys; from suv_mj.cli.app import entry; sys.argv[0] = 'suv-mj'; entry()"
    # the signal comes while the staging folder is being written: its figure takes 3 s longer to write (helpers'
    # slow_env), so that a loaded machine cannot finish the run between the folder's appearing and the signal
    from helpers import slow_env

    proc = subprocess.Popen([sys.executable, "-c", code, "idle", "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=slow_env(save_delay=3.0))
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".run.*.tmp")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert list(tmp_path.glob(".run.*.tmp")), "the run never started its staging folder"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 143
    assert err.strip().splitlines()[-1].endswith("suv-mj: terminated") and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no staging folder, no lock, no half-written run
