"""Engine speed, --rpm and the frequency-domain sweep against whatif, the order line and a closed form."""

import contextlib
import io
import json
import math

import numpy as np
import pytest

from suv_mj.cli import app as cli
from suv_mj.dynamics import linear
from suv_mj.analyses import sweep
from suv_mj.analyses.context import AnalysisContext
from suv_mj.model.excitation import gas_torque_amplitude
from suv_mj.model import ModelError, load, parse_override
from suv_mj.model.speed import at_engine_speed, order_frequency
from suv_mj.studies import whatif

# The intercooler alone on 3 bushings + 2 hoses, all vertical (paper Table 2, erratum 3): typed from the paper.
K = 3 * 55.2e3 + 10.2e3 + 13.6e3
C = 3 * 54.4 + 150.3 + 189.8
M = 5.0


def _cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(list(argv))
    return code, out.getvalue(), err.getvalue()


def test_engine_speed_gives_the_paper_idle_frequency(model):
    ex = model.excitation
    assert ex.rpm == pytest.approx(830.0)
    assert ex.order == 2
    assert ex.order_frequency == pytest.approx(2 * 830 / 60)  # 27.67 Hz
    assert ex.frequency == pytest.approx(27.7)  # the paper's rounded value is kept
    assert abs(ex.frequency / ex.order_frequency - 1) < 0.002


def test_inconsistent_frequency_is_refused(write_model):
    path = write_model('frequency = { value = "27.7 Hz"', 'frequency = { value = "31 Hz"')
    with pytest.raises(ModelError, match="excitation.frequency.*order × engine speed"):
        load(path)


def test_setting_the_engine_speed_moves_the_frequency(model):
    v = model.with_overrides([parse_override("set", "excitation.engine_speed=900 rpm")])
    assert v.excitation.frequency == pytest.approx(30.0)
    assert at_engine_speed(model, 900).excitation.frequency == pytest.approx(30.0)
    assert at_engine_speed(model, 900).excitation.rpm == pytest.approx(900.0)


@pytest.mark.parametrize("bad", ["abc", "-5", "0", "nan", "1e9", "50"])
def test_bad_rpm_exits_2_with_one_line(bad):
    code, out, err = _cli("ods", "--rpm", bad, "--json")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "--rpm" in err


def test_ods_at_rpm_excites_the_order_frequency():
    code, out, _ = _cli("ods", "--rpm", "900", "--json")
    assert code == 0
    assert json.loads(out)["frequency_hz"] == pytest.approx(2 * 900 / 60)


def test_sweep_at_27_7_hz_equals_whatif_frequency_domain(model):
    """Acceptance: the sweep at the rpm whose order frequency is 27.7 Hz equals whatif's level within 0.01 dB."""
    rpm = 60 * 27.7 / model.excitation.order
    overrides = [parse_override("scale", "radiator.bushing.stiffness=1.5")]
    w = whatif.run(model, overrides)
    s = sweep.sweep(model, [rpm], variant=model.with_overrides(overrides), modes=False)
    assert s.frequency_hz[0] == pytest.approx(27.7, abs=1e-12)
    assert abs(s.seat_level_db[0] - w.baseline_frequency_domain_db) < 0.01
    assert abs(s.variant_db[0] - w.frequency_domain_db) < 0.01


def test_sweep_through_a_single_dof_resonance_matches_the_closed_form():
    """A locked sub-model (intercooler bounce only, forced at its mass centre) swept through √(K/M)/2π = 31 Hz.

    On the modal-only model, whose lines of action are vertical, so that Table 2's k and c act in the bounce whole.
    """
    from suv_mj.model import DEFAULT_MODEL_PATH

    model = load(DEFAULT_MODEL_PATH.with_name("suv_idle_modal.toml"))
    sub = dict(free=["intercooler.z"], drive="intercooler.z", probe=("intercooler", model.bodies["intercooler"].com))
    sys_ = linear.linearize(model, submodel=sub)
    s = sweep.sweep(model, (600, 1200), 601, context=AnalysisContext(model, sys_), modes=False)
    w = 2 * math.pi * s.frequency_hz
    exact = w**2 * gas_torque_amplitude(model.excitation) / np.abs(K - M * w**2 + 1j * w * C)
    ref = 20 * np.log10(exact / math.sqrt(2) / model.seat.level_reference)
    assert np.max(np.abs(s.seat_level_db - ref)) < 0.01
    peak = s.rpm[np.argmax(s.seat_level_db)]
    # the acceleration peak of a damped oscillator lies a little above √(K/M): within the 1 rpm grid of it
    zeta = C / (2 * math.sqrt(K * M))
    f_peak = math.sqrt(K / M) / (2 * math.pi) / math.sqrt(1 - 2 * zeta**2)
    assert abs(peak - 60 * f_peak / 2) <= 1.0


def test_sweep_follows_the_order_line_and_names_crossings(model):
    s = sweep.sweep(model, (650, 1100), 451)
    np.testing.assert_allclose(s.frequency_hz, order_frequency(model, s.rpm))
    assert s.band_rpm == (780.0, 880.0)
    for c in s.crossings():
        assert c["rpm"] == pytest.approx(60 * c["frequency_hz"] / 2)
        # every crossing lies inside the swept speeds
        assert 650 <= c["rpm"] <= 1100


def test_sweep_cli_writes_csv_png_json(tmp_path, model):
    out_dir = tmp_path / "sw"
    code, out, _ = _cli("sweep", "--rpm", "700:900", "--points", "21", "--scale", "radiator.mass=1.2",
                        "--out", str(out_dir), "--json")
    assert code == 0
    res = json.loads(out)
    assert {"rpm", "frequency_hz", "seat_level_db", "variant_db", "delta_db"} <= set(res)
    assert len(res["rpm"]) == 21
    np.testing.assert_allclose(np.array(res["variant_db"]) - res["seat_level_db"], res["delta_db"], atol=1e-9)
    # at 830 rpm (on the grid): the idle levels of the model and the variant idling there, each linearised anew
    i = res["rpm"].index(830)
    variant = model.with_overrides([parse_override("scale", "radiator.mass=1.2")])
    assert res["seat_level_db"][i] == pytest.approx(linear.seat_level(at_engine_speed(model, 830))[0], abs=1e-6)
    assert res["variant_db"][i] == pytest.approx(linear.seat_level(at_engine_speed(variant, 830))[0], abs=1e-6)
    np.testing.assert_allclose(res["frequency_hz"], np.array(res["rpm"]) * model.excitation.order / 60, rtol=1e-12)
    for name in ("sweep.csv", "sweep.json", "sweep.png", "campbell.png"):
        assert (out_dir / name).is_file()
    header = (out_dir / "sweep.csv").read_text().splitlines()[0]
    assert header == "rpm,frequency_hz,seat_level_db,variant_db,delta_db"


def test_whatif_band_reports_worst_case_and_mean(model):
    code, out, _ = _cli("whatif", "--scale", "radiator.mass=1.2", "--rpm-band", "780:880", "--json")
    assert code == 0
    res = json.loads(out)
    base = sweep.band_levels(model, linear.linearize(model), (780, 880))[1]
    assert res["baseline_band_max_db"] == pytest.approx(base.max(), abs=1e-9)
    assert res["baseline_band_mean_db"] == pytest.approx(base.mean(), abs=1e-9)
    assert res["band_max_db"] >= res["band_mean_db"]
    # the idle speed is in the band: the worst case is no lower than the idle level
    assert res["band_max_db"] >= res["frequency_domain_db"] - 1e-9


def test_readme_band_block_sweep_lines_are_current(model):
    from helpers import assert_lines_in_document, band_script_and_block

    mod, block = band_script_and_block()
    assert_lines_in_document(mod.sweep_lines(model), block, "README band block",
                             "uv run python scripts/band_readme.py --write")


def test_idle_at_rpm_runs_at_the_order_frequency_in_both_domains(tmp_path):
    code, out, _ = _cli("idle", "--rpm", "880", "--no-record", "--out", str(tmp_path / "idle"), "--json")
    assert code == 0
    res = json.loads(out)
    assert res["frequency_hz"] == pytest.approx(2 * 880 / 60)
    assert abs(res["time_domain_db"] - res["frequency_domain_db"]) < 0.1


def test_sweep_at_a_point(model, tmp_path):
    """--point: at the seat it is the seat sweep; elsewhere it equals the point's level computed by solving the
    steady state at each speed (points.levels), not through the sweep's eigen-decomposition."""
    from suv_mj.analyses import points

    seat = f"{model.seat.body}:" + ",".join(f"{x:.12g}" for x in model.seat.point)
    code, out, _ = _cli("sweep", "--rpm", "780:880", "--points", "11", "--point", seat, "--json",
                        "--out", str(tmp_path / "a"))
    plain = sweep.sweep(model, (780, 880), 11, modes=False)
    assert code == 0
    np.testing.assert_allclose(json.loads(out)["seat_level_db"], plain.seat_level_db, atol=1e-9)
    text = "rear_floor:-2.3,-0.5,0.4:x"
    code, out, _ = _cli("sweep", "--rpm", "780:880", "--points", "11", "--point", text, "--json",
                        "--out", str(tmp_path / "b"))
    res = json.loads(out)
    p = points.parse_point(text, model)
    ctx = AnalysisContext(model)
    ref = [points.levels(model, [p], frequency_hz=f, context=ctx)[0].level_db for f in res["frequency_hz"]]
    np.testing.assert_allclose(res["seat_level_db"], ref, atol=1e-6)
    assert res["point"]["body"] == "rear_floor"
    code, out, err = _cli("sweep", "--point", text, "--point", seat, "--out", str(tmp_path / "c"))
    assert code == 2 and "--point" in err and not (tmp_path / "c").exists()


def test_campbell_and_sweep_figures_label_every_line_and_marker(model):
    from helpers import check_figure_layout

    res = sweep.sweep(model, (650, 1100))
    fig = res.campbell()
    check_figure_layout(fig)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"order 4 (2 × 2)", "idle 830 rpm", "idle band 780-880 rpm"} <= set(labels)
    assert not any(lab.startswith(("order 1 ", "order 1.5")) for lab in labels)  # no order the engine lacks
    assert any(lab.startswith("order 2") for lab in labels) and any("crosses" in lab for lab in labels)
    ax = fig.axes[0]
    words = [t.get_text() for t in ax.texts]
    for c in res.crossings():  # every circle named by its speed, every mode by its id
        assert f"{c['rpm']:.0f}" in words
    for i, _ in res.modes:
        assert any(w.strip().startswith(i + " ") for w in words), i
    check_figure_layout(res.plot())


def test_campbell_orders_are_multiples_of_the_models_order():
    """The three-cylinder's exciting order is 1.5: its Campbell view draws orders 3 and 4.5, not 1 and 4."""
    from pathlib import Path

    from suv_mj.model import load

    compact = load(Path(__file__).resolve().parents[1] / "models" / "examples" / "compact_3cyl.toml")
    fig = sweep.sweep(compact, (600, 900)).campbell()  # order 4.5 enters the 50 Hz view below 667 rpm
    labels = {t.get_text() for t in fig.legends[0].get_texts()}
    orders = {lab.split()[1] for lab in labels if lab.startswith("order ") and lab.split()[1][0].isdigit()}
    assert orders == {"1.5", "3", "4.5"} and "order 3 (2 × 1.5)" in labels
