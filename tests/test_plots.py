"""Figures: labels, short legends, nothing drawn outside its axes or the figure; the idle figure's numbers."""

import math

import numpy as np
import pytest

from suv_mj.dynamics import linear, simulate
from suv_mj.analyses import plots

from helpers import check_figure_layout as _check_layout

pytestmark = pytest.mark.figures  # the figures are what these tests check: drawn for real


def test_frf_figure_db_phase_zoom_and_a_short_variant_label(model):
    f = np.linspace(0.5, 50, 400)
    sys_ = linear.linearize(model)
    h = sys_.frf(f)
    overrides = "--scale radiator.bushing.stiffness=0.7 --set powertrain.engine_mount.stiffness='300 N/mm'"
    fig = plots.frf_figure(f, {"baseline": h, "variant": 1.1 * h}, 27.7, variant_label=overrides)
    words = _check_layout(fig)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["present", "radiator.bushing.stiffness ×0.7; powert…"]
    assert overrides in " ".join(t.get_text() for t in fig.texts).replace("\n", " ")
    assert "dB" in ax.get_ylabel() and "idle 27.7 Hz" in words
    # magnitudes in dB re 1 µm/s² per N·m, written out here; the variant sits 20 log10(1.1) dB above
    y0, y1 = (line.get_ydata() for line in ax.get_lines()[:2])
    assert np.allclose(y0, 20 * np.log10(np.abs(h) / 1e-6)) and np.allclose(y1 - y0, 20 * math.log10(1.1))
    assert len(fig.axes) == 4
    phase = [a for a in fig.axes if "phase" in a.get_ylabel()][0]
    assert np.allclose(phase.get_lines()[0].get_ydata(), np.degrees(np.angle(h)))
    zoom = [a for a in fig.axes if "±" in a.get_title()][0]
    lo, hi = zoom.get_xlim()
    assert lo == pytest.approx(22.7) and hi == pytest.approx(32.7)
    assert np.all(np.abs(zoom.get_lines()[0].get_xdata() - 27.7) <= 5)


def test_frf_figure_without_db_or_panels_and_long_names(model):
    f = np.linspace(0.5, 50, 100)
    h = linear.linearize(model).frf(f)
    fig = plots.frf_figure(f, {"present": h, "x" * 80: h}, 27.7, db=False, phase=False, zoom_hz=None)
    _check_layout(fig)
    assert len(fig.axes) == 1 and fig.axes[0].get_yscale() == "log"


def test_idle_figure(model):
    run = simulate.idle(model)
    fig = plots.idle_figure(run, model.seat.level_reference, model.solver.tolerance_db)
    words = _check_layout(fig)
    a1, a2, a3 = fig.axes
    assert "m/s²" in a1.get_ylabel() and "N·m" in a2.get_ylabel() and "dB" in a3.get_ylabel()
    assert a3.get_xlabel() == "frequency (Hz)" and a3.get_xlim()[1] == 100
    assert "idle 27.7 Hz" in words and "converged" in a1.get_title()
    assert len(a1.patches) == len(run.window_db)  # one shaded span per FFT window
    for level in run.window_db:
        assert f"{level:.2f} dB" in words
    # the spectrum's peak is the converged harmonic, as a level: 20 log10(|A| / √2 / 1 µm/s²)
    fx, fy = a3.get_lines()[0].get_data()
    k = np.argmax(fy)
    assert fx[k] == pytest.approx(27.7, abs=1e-6)
    assert fy[k] == pytest.approx(20 * math.log10(abs(run.amplitude) / math.sqrt(2) / 1e-6), abs=1e-6)
    assert np.array_equal(a1.get_lines()[0].get_ydata(), run.seat_accel[:, 2])


def test_save_figure_is_atomic(tmp_path):
    plt = plots._pyplot()
    fig, _ = plt.subplots()
    path = plots.save_figure(fig, tmp_path / "x.png")
    assert path.read_bytes()[:4] == b"\x89PNG" and sorted(p.name for p in tmp_path.iterdir()) == ["x.png"]


def test_frf_figure_names_the_modes_and_labels_the_variant_by_what_changed(model):
    from suv_mj.analyses.context import AnalysisContext

    f = np.linspace(0.5, 50, 400)
    ctx = AnalysisContext(model)
    h = ctx.system.frf(f)
    modes = list(zip(ctx.mode_ids, ctx.modes.frequency_hz))
    fig = plots.frf_figure(f, {"baseline": h, "variant": 1.1 * h}, 27.7, variant_label="--scale radiator.mass=1.2",
                           modes={"baseline": modes, "variant": [(n, 1.05 * x) for n, x in modes]})
    _check_layout(fig)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["present", "radiator.mass ×1.2"]
    strip = [a for a in fig.axes if a.get_ylabel().startswith("modes")][0]
    named = {t.get_text(): t.xy[0] for t in strip.texts}
    assert set(named) == set(ctx.mode_ids)  # every mode named, its leader line ending at its frequency
    lo, hi = ax.get_xlim()
    for name, x in zip(ctx.mode_ids, ctx.modes.frequency_hz):
        assert named[name] == pytest.approx((x - lo) / (hi - lo))
    assert "variant" in strip.get_ylabel()


def test_spread_labels_keeps_the_gap_and_moves_little():
    x = np.array([0.5, 0.1, 0.11, 0.12, 0.99])
    y = plots.spread_labels(x, 0.05, 0.0, 1.0)
    s = np.sort(y)
    assert np.all(np.diff(s) >= 0.05 - 1e-12) and s[0] >= 0 and s[-1] <= 1
    assert y[0] == 0.5 and y[1] == pytest.approx(0.1)
    assert plots.variant_legend("--set a.b='3 N/mm' --scale c=2") == "a.b = 3 N/mm; c ×2"
