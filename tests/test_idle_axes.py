"""``suv-mj idle`` on an engine model (issue 34): the seat in three axes, each order's level in both domains, the
overall r.m.s., ISO 2631-1's weighted r.m.s. and vibration total value, ``--point`` in three axes, the run folder with
its Fig. 4 style figure and the three-axis recording; ``suv-mj transient`` with its MTVV, saved as it goes."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from suv_mj.analyses import iso2631
from suv_mj.analyses.transient import Checkpoint, transient
from suv_mj.cli import app as cli
from suv_mj.model import loads

ROOT = Path(__file__).resolve().parent.parent
COMPACT = ROOT / "models" / "examples" / "compact_3cyl_engine.toml"
STEADY_WINDOW = ["--set", "solver.window_periods=6"]  # two 720° cycles a window at order 1.5: a short run


def _steady_text() -> str:
    text = COMPACT.read_text()
    start = text.index("[excitation.speed]")
    return text[:start] + text[text.index("\n[", start + 1) + 1:]


def test_idle_of_an_engine_model_reports_the_seat_in_three_axes(work, capsys):
    path = work / "steady.toml"
    path.write_text(_steady_text())
    out = work / "run"
    assert cli.main(["idle", "--model", str(path), "--out", str(out), "--json", "--no-record",
                     "--point", "rear_floor:-2.0,0.3,0.4", *STEADY_WINDOW]) == 0
    s = json.loads(capsys.readouterr().out)
    ax = s["axes"]
    main = [o for o in ax["z"]["orders"] if o["order"] == s["main_order"]][0]
    assert s["main_order"] == 1.5 and s["seat_level_db"] == main["level_db"] == s["time_domain_db"]
    assert s["frequency_domain_db"] == main["frequency_domain_db"]
    assert [o["order"] for o in ax["x"]["orders"]] == list(np.arange(1, 13) / 2)
    # the inline three's first-order rocking couple: order 1 is within 10 dB of the main order at the seat
    first = [o for o in ax["y"]["orders"] if o["order"] == 1.0][0]
    assert first["level_db"] > max(o["level_db"] for o in ax["y"]["orders"]) - 10
    aw = np.array([ax[a]["weighted_rms_m_s2"] for a in "xyz"])
    assert [ax[a]["weighting"] for a in "xyz"] == ["Wd", "Wd", "Wk"]
    assert s["vibration_total_value_m_s2"] == pytest.approx(math.sqrt(np.sum(aw ** 2)), rel=1e-12)  # comfort 1, 1, 1
    # the time domain's weighted r.m.s. (the record weighted in time) and the frequency domain's Σ|W·â|²/2
    fd = np.array([ax[a]["frequency_domain_weighted_rms_m_s2"] for a in "xyz"])
    np.testing.assert_allclose(aw, fd, rtol=0.01)
    assert s["spectrum"]["window"] == "hann" and s["spectrum"]["averages"] >= 1
    point = s["points"][0]
    assert set(point["axes"]) == {"x", "y", "z"} and len(point["axes"]["z"]["level_db"]) == 12
    assert point["time_domain_db"] == pytest.approx(point["level_db"], abs=0.05)
    files = {p.name for p in out.iterdir()}
    assert files == {"model.xml", "seat.csv", "summary.json"}
    assert (out / "seat.csv").read_text().splitlines()[0] == (
        "time_s,drive_Nm,seat_accel_x_m_s2,seat_accel_y_m_s2,seat_accel_z_m_s2,crank_speed_rpm")


@pytest.mark.figures
def test_the_run_folder_holds_the_three_axis_figure_and_recording(work, capsys):
    path = work / "steady.toml"
    path.write_text(_steady_text())
    out = work / "run"
    assert cli.main(["idle", "--model", str(path), "--out", str(out), *STEADY_WINDOW]) == 0
    text = capsys.readouterr().out
    assert "seat in three axes" in text and "vibration total value a_v" in text and "ISO 2631-1" in text
    assert (out / "seat_spectra.png").is_file()  # drawn in full (the figures mark): its layout ran
    assert (out / "recording.rrd").read_bytes()[:3] == b"RRF"


def test_a_transient_saves_as_it_goes_and_resumes_where_it_stopped(tmp_path):
    text = COMPACT.read_text() + ('\n[transients.quick]\ntime = { value = [0, 0.2, 0.6], unit = "s", source = "t" }\n'
                                  'speed = { value = [800, 800, 650], unit = "rpm", source = "t" }\n'
                                  'torque = { value = [12.8, 0, 0], unit = "N*m", source = "t" }\n')
    m = loads(text, "quick", folder=COMPACT.parent)
    whole = transient(m, "quick")
    cp = Checkpoint(tmp_path / "run", {"t": 1})
    calls = []

    def stop_after_one(done, total):
        calls.append(done)
        raise KeyboardInterrupt

    from suv_mj.dynamics import order_run

    with pytest.raises(KeyboardInterrupt):
        order_run.transient_run(m, whole.transient, chunk_steps=256, checkpoint=cp.save, progress=stop_after_one)
    saved = cp.load()
    assert saved is not None and int(saved["steps"]) == 256
    resumed = transient(m, "quick", checkpoint=cp, resume=True)
    np.testing.assert_array_equal(resumed.run.seat_accel, whole.run.seat_accel)
    d = whole.to_dict()
    k = int(np.argmax(whole.running_rms[:, 2]))
    # MTVV: the largest running r.m.s. (τ = 1 s) of the Wk-weighted vertical history (ISO 2631-1 eqs. 2 and 3)
    w = iso2631.weight(whole.run.seat_accel[:, 2], whole.run.dt, "Wk")
    assert d["axes"]["z"]["mtvv_m_s2"] == pytest.approx(iso2631.mtvv(w, whole.run.dt), rel=1e-12)
    assert d["axes"]["z"]["mtvv_time_s"] == pytest.approx(whole.run.time[k])
    assert d["axes"]["z"]["peak_m_s2"] == pytest.approx(np.max(np.abs(whole.run.seat_accel[:, 2])))
    assert d["start"].startswith("steady idle at 800 rpm")


def test_transient_command_writes_its_run_folder(work, capsys):
    text = COMPACT.read_text().replace('time = { value = [0, 0.5, 0.6, 0.9, 1.6, 3.0], unit = "s"',
                                       'time = { value = [0, 0.1, 0.15, 0.25, 0.35, 0.4], unit = "s"')
    path = work / "short.toml"
    path.write_text(text)
    out = work / "tr"
    assert cli.main(["transient", "ac-on", "--model", str(path), "--out", str(out), "--no-record", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["transient"] == "ac-on" and s["declared"] and set(s["axes"]) == {"x", "y", "z"}
    assert {p.name for p in out.iterdir()} == {"model.xml", "transient.csv", "transient.json", "transient.txt"}
    assert not any(p.name.endswith(".transient.npz") for p in work.iterdir())  # the checkpoint goes once saved


def test_the_readme_engine_block_and_its_prose_hold_the_models_numbers():
    """The generated block's frequency-domain numbers (scripts/engine_readme.py) and the figures the section's
    prose quotes, recomputed (the frequency domain only: the time-domain lines are the script's run)."""
    from helpers import readme_between

    from suv_mj.analyses.idle_axes import weighted_rms_estimate
    from suv_mj.dynamics import linear, order_run, orders
    from suv_mj.model import load
    from suv_mj.model.crank_speed import cyclic_speed
    from suv_mj.util.numbers import fixed, significant

    full = load(ROOT / "models" / "examples" / "suv_full_idle.toml")
    block = readme_between("<!-- engine:begin -->", "<!-- engine:end -->")
    sys_ = linear.linearize(full)
    assert f"frequency domain {fixed(linear.seat_level(full, sys_)[0], 3)} dB" in block
    d = orders.order_drive(full, sys_)
    aw = weighted_rms_estimate(d.frequency_hz, d.response(sys_, outputs=full.structure.point_jacobian(
        full.seat.body, full.seat.point)))
    assert "frequency domain " + "/".join(significant(x, 3) for x in aw) in block
    readme = (ROOT / "README.md").read_text()
    dt, per_cycle = order_run.order_timestep(full)
    assert f"{per_cycle} steps a cycle, {fixed(dt * 1e3)} ms at 830 rpm" in readme
    e = full.excitation.engine
    delta = cyclic_speed(e.spec, e.pressure, 2 * math.pi * full.excitation.frequency / 2, inertia=0.25).irregularity
    assert f"swing ({round(100 * delta)} % at idle for the SUV's diesel)" in readme
