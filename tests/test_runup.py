"""The MuJoCo run-up against the frequency-domain sweep: the tracker at a steady speed, the slow and the fast sweep."""

import contextlib
import io
import json
import math

import numpy as np
import pytest

from suv_mj.cli import app as cli
from suv_mj.analyses import runup
from suv_mj.dynamics import linear


def test_chirp_phase_is_the_integral_of_the_order_frequency():
    t = np.linspace(0.0, 10.0, 20001)
    phi = runup.chirp_phase(t, (650, 1100), 10.0, 2)
    f = np.gradient(phi, t) / (2 * math.pi)
    np.testing.assert_allclose(f[1:-1], 2 * (650 + 45 * t[1:-1]) / 60, rtol=1e-6)


def test_tracker_recovers_a_known_chirp_amplitude_and_rejects_a_neighbour():
    t = np.arange(0, 20.0, 1e-3)
    phi = runup.chirp_phase(t, (650, 1100), 20.0, 2)
    a = (1 + 0.5 * t / 20) * np.sin(phi + 0.3) + 0.7 * np.sin(2 * math.pi * 25.0 * t)  # plus a free vibration
    idx, amp = runup.track_order(a, phi, 16)
    # beyond the Hann main lobe (2 f / cycles ≈ 3 Hz) around the 25 Hz crossing
    far = np.abs(2 * (650 + 22.5 * t[idx]) / 60 - 25.0) > 4.0
    np.testing.assert_allclose(np.abs(amp[far]), 1 + 0.5 * t[idx][far] / 20, rtol=0.02)


def test_steady_speed_run_equals_the_frequency_domain_level(model):
    """No sweep (830 -> 830 rpm): what the tracker reports is the steady-state level, exactly."""
    r = runup.run_up(model, (830, 830.0001), 3.0)
    assert r.max_error_db < 0.02


def test_slow_run_up_agrees_with_the_sweep_over_the_band(model):
    """Acceptance: at the recommended rate the run-up agrees with the frequency-domain sweep within 0.5 dB."""
    rate = runup.RECOMMENDED_RATE_RPM_S
    r = runup.run_up(model, (760, 900), 140 / rate, band=(780, 880))
    inside = (r.rpm >= 780) & (r.rpm <= 880)
    assert inside.sum() > 100
    ref = linear.seat_level(model, linear.linearize(model), rpm=r.rpm)[0]  # independent of the run's own reference
    assert np.max(np.abs(r.seat_level_db - ref)[inside]) < 0.5
    assert r.band_error_db < 0.5


def test_fast_run_up_lags_the_resonance(model):
    """The sweep-rate effect is real: 40 x the recommended rate misses the curve by more than 1 dB."""
    r = runup.run_up(model, (650, 1100), 450 / (40 * runup.RECOMMENDED_RATE_RPM_S))
    assert r.max_error_db > 1.0


@pytest.fixture(scope="module")
def sweep_cli(tmp_path_factory):
    """``sweep --time-domain`` run once: its exit status, JSON, run folder, and the run-up it computed (which the
    recording test checks the command's ``runup.rrd`` against, instead of running and recording it again)."""
    folder = tmp_path_factory.mktemp("sweep") / "s"
    runs, real = [], runup.run_up
    out, err = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        mp.setattr(runup, "run_up", lambda *a, **k: runs.append(real(*a, **k)) or runs[-1])
        code = cli.main(["sweep", "--rpm", "800:860", "--points", "61", "--time-domain", "--duration", "6",
                         "--out", str(folder), "--json"])
    return code, out.getvalue(), folder, runs


def test_sweep_time_domain_cli(sweep_cli):
    code, out, folder, _ = sweep_cli
    assert code == 0
    res = json.loads(out)
    td = res["time_domain"]
    assert td["rate_rpm_s"] == pytest.approx(10.0)
    assert td["max_error_db"] < 0.5
    assert (folder / "runup.csv").is_file()


def test_readme_rate_table_rows(model):
    """The README's sweep-rate rows at the recommended rate and at twice it, recomputed."""
    from helpers import band_script_and_block

    _, block = band_script_and_block()
    rows = {float(r.split("|")[1]): (float(r.split("|")[2]), float(r.split("|")[3]))
            for r in block.splitlines() if r.startswith("| ") and r.split("|")[1].strip().replace(".", "").isdigit()}
    for rate in (runup.RECOMMENDED_RATE_RPM_S, 2 * runup.RECOMMENDED_RATE_RPM_S):
        r = runup.run_up(model, (650, 1100), 450 / rate)
        assert rows[rate][0] == pytest.approx(r.max_error_db, abs=0.006)
        assert rows[rate][1] == pytest.approx(r.band_error_db, abs=0.006)
    assert rows[runup.RECOMMENDED_RATE_RPM_S][0] < 0.5 < rows[2 * runup.RECOMMENDED_RATE_RPM_S][0]


def test_run_up_recording_has_the_rpm_timeline_and_the_tracked_level(sweep_cli):
    import pyarrow as pa
    from rerun.chunk import RrdReader

    from suv_mj.recording import runup_record

    # The recording ``sweep --time-domain`` wrote of its run-up (800 -> 860 rpm in 6 s of the shipped model,
    # recorded by record_run_up at its 24 frames per cycle), against that run-up itself
    code, _, folder, runs = sweep_cli
    assert code == 0 and len(runs) == 1 and runup_record.STROBE_FRAMES == 24
    r, path = runs[0], folder / "runup.rrd"
    assert r.rpm_range == (800, 860) and r.duration == 6.0
    batches = [ch.to_record_batch() for ch in RrdReader(path).store().stream().to_chunks()
               if ch.entity_path == "/levels/tracked" and not ch.is_static]
    rpm = np.concatenate([b.column(runup_record.RPM_TIMELINE).cast(pa.int64()).to_numpy() for b in batches])
    name = next(n for n in batches[0].schema.names if n.endswith("scalars"))
    values = np.array([v[0] for b in batches for v in b.column(name).to_pylist()])
    order = np.argsort(rpm, kind="stable")
    np.testing.assert_array_equal(rpm[order], np.round(r.rpm).astype(int))
    np.testing.assert_allclose(values[order], r.seat_level_db)
    entities = {ch.entity_path for ch in RrdReader(path).store().stream().to_chunks()}
    assert {"/vehicle/powertrain", "/vehicle/seat", "/levels/frequency_domain", "/signals/seat_accel_z"} <= entities
