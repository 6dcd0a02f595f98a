"""The design claim (issue 12): its two measures, the two shipped calibrations, their staleness, the Pareto front."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from helpers import assert_same_document
from suv_mj.calibration import calibrate as cal
from suv_mj.paper import claim, tables as paper, tradeoff
from suv_mj.paper.targets import paper_targets
from suv_mj.cli import app as cli
from suv_mj.dynamics import linear
from suv_mj.model import load
from suv_mj.dynamics.parametric import ParametricSystem

MODELS = Path(__file__).resolve().parent.parent / "models"
SHIPPED = {"default": (MODELS / "suv_idle.toml", MODELS / "calibration.toml"),
           "modal": (MODELS / "suv_idle_modal.toml", MODELS / "calibration_modal.toml")}


@pytest.fixture(scope="module", params=sorted(SHIPPED))
def shipped(request):
    model_path, calib_path = SHIPPED[request.param]
    return request.param, model_path, load(model_path), cal.load_calibration(calib_path)


def test_seat_change_matches_the_mujoco_fast_path(model):
    """The claim's seat change (numpy assembly) against the what-if fast path built on MuJoCo's linearisation."""
    ps = ParametricSystem.build(model)
    ref = ps.seat_level(ps.ratios_to_values(paper.TABLE4_RATIOS)) - ps.seat_level()
    c = claim.claim(model)
    assert c.seat_delta_db == pytest.approx(ref, abs=1e-6)
    assert c.seat_db == pytest.approx(linear.seat_level(model)[0], abs=1e-6)


def test_cabin_floor_is_the_rms_of_mujoco_point_levels(model):
    """The floor RMS from the assembly equals the power mean of MuJoCo seat levels with the seat at each grid point."""
    pts = claim.cabin_grid(model)
    assert len(pts) == 35
    levels = [linear.seat_level(model.with_params({"seat.point": p}))[0] for p in pts]
    rms = 10 * np.log10(np.mean(10 ** (np.array(levels) / 10)))
    assert claim.cabin_floor(model).level_db == pytest.approx(rms, abs=1e-6)


def test_both_models_load_and_meet_table3(shipped):
    name, _, model, calib = shipped
    t3 = paper_targets(calib).tables[0].fitted
    present = cal.frequencies(model, mujoco=True)
    for (k, (sim, _)), fitted in zip(paper.TABLE3.items(), t3):
        if fitted:
            assert abs(present[k] / sim - 1) <= 0.02, f"{name}: {k} {present[k]:.2f} Hz vs {sim} Hz"


def test_default_model_reproduces_the_design_claim():
    """Acceptance: the paper's optimum through `whatif --json` gives -9 ± 2 dB at the seat, <= -7 dB on the floor."""
    argv = ["whatif", "--json"] + [a for k, r in paper.TABLE4_RATIOS.items() for a in ("--scale", f"{k}={r}")]
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(argv) == 0
    out = json.loads(buf.getvalue())
    assert -11.0 <= out["delta_db"] <= -7.0
    assert out["cabin_floor_delta_db"] <= -7.0
    assert np.isfinite(out["cabin_floor_db"])


def test_calibrated_lines_are_what_the_calibration_writes(shipped):
    """Staleness: the model file is exactly what `write_calibrated` makes of its own calibrated values, and
    its calibration report (CALIBRATION*.md) gives those values and the cost the calibration's settings give."""
    name, model_path, model, calib = shipped
    x = np.array([cal.current(model, p) for p in calib.fitted])
    targets = paper_targets(calib)
    res = cal.assess(model, calib, x, targets=targets, identifiability=False)
    assert cal.write_calibrated(model_path, model, res) == model_path.read_text()
    notes = tradeoff.calibration_notes(calib.source).read_text().split("\n## ")[0]  # the fit, not its appendices
    table = dict(re.findall(r"^\| ([\w.]+) \| [-\d.e]+ \| ([-\d.e]+)(?: \(on a bound\))? \| \[", notes, re.M))
    for p, v in zip(calib.fitted, x):
        assert float(table[p.name]) == pytest.approx(v, rel=1e-3, abs=1e-6), p.name
    cost = float(re.search(r"best cost ([-\d.e+]+)", notes).group(1))
    assert res.cost == pytest.approx(cost, rel=2e-3)


def test_pareto_table_is_generated():
    """CALIBRATION.md's Pareto section is what `tradeoff.section` writes from models/pareto.json, and the
    stored points are what their geometries give."""
    front = tradeoff.ParetoFront.load(MODELS / "pareto.json")
    notes = (MODELS / "CALIBRATION.md").read_text()
    model, calib = load(MODELS / "suv_idle.toml"), cal.load_calibration(MODELS / "calibration.toml")
    generated = tradeoff.section(front, default=model, modal=load(MODELS / "suv_idle_modal.toml"))
    assert_same_document(generated, notes[notes.index(tradeoff.SECTION):], "models/CALIBRATION.md's Pareto section",
                         "uv run suv-mj calibrate --pareto")
    for p in (front.points[0], front.points[-1]):
        again = tradeoff.point(model, calib, p.x, p.weight)
        for k in ("table3_max", "table5_max", "seat_delta_db", "floor_delta_db", "radiator_bounce_opt_hz"):
            assert getattr(again, k) == pytest.approx(getattr(p, k), rel=1e-9, abs=1e-9), k
    assert (MODELS / "pareto.png").exists()


def test_deciding_measurement_matches_mujoco(model):
    """The engine-mount active-side level (numpy) equals MuJoCo's with the accelerometer moved there."""
    from suv_mj.paper import discriminate

    p = model.connector("powertrain.engine_mount").points[0]
    k = "engine-mount active side (powertrain) minus seat, vertical acceleration at idle"
    ours = discriminate.predictions(model).values[k][0]
    probe = model.with_params({"seat.body": "powertrain", "seat.point": p})
    assert ours == pytest.approx(linear.seat_level(probe)[0] - linear.seat_level(model)[0], abs=1e-6)


def test_pareto_figure_names_every_point_and_tolerance():
    from helpers import check_figure_layout
    from suv_mj.calibration.spec import load_calibration

    front = tradeoff.ParetoFront.load(MODELS / "pareto.json")
    fig = front.plot()
    check_figure_layout(fig)
    named = " ".join(t.get_text() for t in fig.axes[0].texts)
    for p in front.points:  # every claim weight appears in a point's name
        assert re.search(rf"(weight |, ){re.escape(f'{p.weight:g}')}\b", named), p.weight
    c = load_calibration()
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert f"Table 3 tolerance ({100 * c.table3_tolerance:.0f} %)" in labels
    assert f"Table 5 tolerance ({100 * c.table5_tolerance:.0f} %)" in labels
