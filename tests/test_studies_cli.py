"""``suv-mj whatif`` and ``suv-mj study``: JSON keys, run folders, bad input, kill and resume, workers, Dask."""

import json
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from suv_mj.cli import app as cli
from helpers import TABLE4_KEYS as DESIGN_VARIABLES
from helpers import slow_env
from suv_mj.dynamics.parametric import ParametricSystem
from suv_mj.studies import doe, parametric

WHATIF_KEYS = {
    "seat_level_db",
    "seat_accel_amplitude",
    "frequency_hz",
    "time_domain_db",
    "frequency_domain_db",
    "baseline_db",
    "delta_db",
}


@pytest.fixture(scope="module")
def stiff_whatif() -> dict:
    """``whatif --set radiator.bushing.stiffness=106.6 N/mm --json``, run once for the tests that read it."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["whatif", "--set", "radiator.bushing.stiffness=106.6 N/mm", "--json"]) == 0
    return json.loads(buf.getvalue())


def test_whatif_json(stiff_whatif, model):
    from suv_mj.dynamics import linear
    from suv_mj.model import Override

    out = stiff_whatif
    assert WHATIF_KEYS <= set(out)
    assert out["delta_db"] == pytest.approx(out["seat_level_db"] - out["baseline_db"])
    # the frequency-domain levels against the full MJCF -> linearisation path, the stiffness given here in SI
    variant = model.with_overrides([Override("set", "radiator.bushing.stiffness", 106.6e3)])
    assert out["baseline_frequency_domain_db"] == pytest.approx(linear.seat_level(model)[0], abs=1e-6)
    assert out["frequency_domain_db"] == pytest.approx(linear.seat_level(variant)[0], abs=1e-6)
    assert abs(out["baseline_db"] - out["baseline_frequency_domain_db"]) < 0.05  # the baseline's own time domain
    assert abs(out["time_domain_db"] - out["frequency_domain_db"]) < 0.05


def test_whatif_batch_writes_one_table(tmp_path, capsys, stiff_whatif):
    cases = tmp_path / "cases.csv"
    cases.write_text("name,set:radiator.bushing.stiffness,scale:intercooler.mass\nstiff,106.6 N/mm,\nheavy,,1.2\n")
    out = tmp_path / "run"
    assert cli.main(["whatif", "--cases", str(cases), "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in res["cases"]] == ["stiff", "heavy"]
    assert sorted(p.name for p in out.iterdir()) == ["whatif.csv", "whatif.json"]
    lines = (out / "whatif.csv").read_text().splitlines()
    assert lines[0].startswith("name,overrides,seat_level_db,delta_db") and len(lines) == 3
    # the cabin floor per case, as a single whatif gives it
    single = stiff_whatif
    for k in ("cabin_floor_db", "cabin_floor_delta_db"):
        assert res["cases"][0][k] == pytest.approx(single[k], abs=1e-9)
    assert "cabin_floor_delta_db" in lines[0]


def test_study_optimize_and_sensitivity_json(tmp_path, capsys):
    from helpers import shipped_search_shared

    with shipped_search_shared():  # the shipped model's search, run once a process (helpers)
        assert cli.main(["study", "optimize", "--json", "--out", str(tmp_path / "opt")]) == 0
    o = json.loads(capsys.readouterr().out)
    assert {"baseline_db", "optimum_db", "delta_db", "variables"} <= set(o)
    assert set(o["variables"]) == set(DESIGN_VARIABLES) and o["confirmed_in_time_domain"]
    from suv_mj.paper import claim
    from suv_mj.model import load

    # Issue 12: the optimiser reaches at least the paper's optimum (Table 4's ratios, the claim's -9 dB).
    assert o["delta_db"] <= claim.claim(load()).seat_delta_db + 1e-6
    assert {
        "optimize.csv",
        "optimize.json",
        "optimize.png",
        "optimize_modes.csv",
        "optimize_frf.csv",
        "store.sqlite",
        "optimize.txt",
    } == {p.name for p in (tmp_path / "opt").iterdir()}
    assert "Design guide" in (tmp_path / "opt" / "optimize.txt").read_text()
    assert cli.main(["study", "sensitivity", "--json", "--sobol-n", "128", "--out", str(tmp_path / "sens")]) == 0
    s = json.loads(capsys.readouterr().out)
    assert sorted(s["ranking"]) == sorted(DESIGN_VARIABLES) and set(s["shares"]) == set(DESIGN_VARIABLES)
    assert [s["shares"][k] for k in s["ranking"]] == sorted(s["shares"].values(), reverse=True)
    assert sum(s["shares"].values()) + s["residual_percent"] == pytest.approx(100)
    assert not list(tmp_path.glob(".*"))  # staging stores removed once the run folders are complete


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["whatif"], "nothing to change"),
        (["whatif", "--set", "radiator.nothing=1 kg"], "radiator.nothing"),
        (["whatif", "--cases", "missing.toml"], "no such file"),
        (["study", "doe", "--resume"], "--resume needs --out"),
        (["study", "doe", "--workers", "0", "--out", "X"], "--workers 0"),
        (["study", "doe", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1", "--out", "X"], "give one"),
        (["study", "parametric", "--scale", "radiator.mass=-1", "--out", "X"], "radiator.mass"),
        (["study", "nosuch"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("suv-mj: error:") and needle in err
    assert not list(tmp_path.iterdir())  # no partial output, no staging store


def _count(path) -> int:
    """Rows in a store that another process may be writing (0 while it does not exist yet)."""
    if not path.exists():
        return 0
    db = sqlite3.connect(path, timeout=5)
    try:
        return db.execute("SELECT COUNT(*) FROM results").fetchone()[0]
    except sqlite3.OperationalError:  # the table is not created yet
        return 0
    finally:
        db.close()


def test_kill_mid_study_then_resume_loses_and_repeats_nothing(tmp_path, model):
    out = tmp_path / "doe"
    store = tmp_path / ".doe.store" / "store.sqlite"
    env = slow_env(0.2)  # 11 chunks (over 2 s) still to go at the kill
    proc = subprocess.Popen(
        [sys.executable, "-m", "suv_mj.cli", "study", "doe", "--out", str(out)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    stored = 0
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and stored < 1024:  # two chunks committed, eleven to go
        time.sleep(0.1)
        if store.exists():
            stored = _count(store)
        assert proc.poll() is None, "the study ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists()
    kept = _count(store)
    assert 1024 <= kept < 3**8
    assert cli.main(["study", "doe", "--out", str(out)]) == 2  # an interrupted study is not silently restarted
    assert cli.main(["study", "doe", "--out", str(out), "--resume"]) == 0
    resumed = json.loads((out / "doe.json").read_text())
    assert resumed["evaluations"] == {"evaluated": 3**8 - kept, "cached": kept}
    db = sqlite3.connect(out / "store.sqlite")
    assert db.execute("SELECT COUNT(*), COUNT(DISTINCT design) FROM results").fetchone() == (3**8, 3**8)
    db.close()
    ref = doe.run(model, progress=False)  # uninterrupted, no store
    y = np.loadtxt(out / "doe_factorial.csv", delimiter=",", skiprows=1, usecols=-1)
    np.testing.assert_allclose(y, ref.factorial_db, rtol=0, atol=1e-6)
    assert resumed["shares_full_factorial"] == pytest.approx(ref.factorial_anova.shares, abs=1e-6)
    assert not store.parent.exists()


def test_process_pool_and_dask_cluster_give_the_serial_result(model, tmp_path, monkeypatch):
    from distributed import LocalCluster

    from suv_mj.studies import sizes

    monkeypatch.setattr(sizes, "available_cpus", lambda: 2)  # two workers on any machine, even one of one CPU

    ps = ParametricSystem.build(model)
    ref = parametric.run(model, points=5, progress=False, ps=ps)
    pool = parametric.run(model, points=5, progress=False, ps=ps, workers=2)
    np.testing.assert_array_equal(pool.span_db, ref.span_db)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        dask = parametric.run(model, points=5, progress=False, ps=ps, scheduler=cluster.scheduler_address)
        out = tmp_path / "am"
        assert cli.main(["study", "added-mass", "--scheduler", cluster.scheduler_address, "--out", str(out)]) == 0
        assert (out / "added_mass.png").stat().st_size > 0 and (out / "added_mass.csv").read_text().count("\n") == 9
    np.testing.assert_array_equal(dask.bound_db, ref.bound_db)
    assert dask.evaluations == pool.evaluations == ref.evaluations
