"""The run-up's recording (`runup.rrd` of `suv-mj sweep --time-domain`) read back with Rerun's own reader."""

import math

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from helpers import blueprint_columns

from suv_mj.analyses import runup
from suv_mj.cli import app as cli
from suv_mj.model.speed import default_band
from suv_mj.recording import runup_record

RPM = (800, 860)
DURATION = 6.0


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("runup") / "sweep"
    assert cli.main(["sweep", "--time-domain", "--rpm", f"{RPM[0]}:{RPM[1]}", "--duration", str(DURATION),
                     "--points", "20", "--out", str(out)]) == 0
    return out / "runup.rrd"


@pytest.fixture(scope="module")
def chunks(recorded):
    out = {}
    for ch in RrdReader(recorded).store().stream().to_chunks():
        out.setdefault(ch.entity_path, {"static": [], "temporal": []})["static" if ch.is_static else "temporal"].append(
            ch.to_record_batch())
    return out


def _static(chunks, entity, name):
    return next(b.column(name).to_pylist()[-1] for b in chunks[entity]["static"] if name in b.schema.names)


def _column(chunks, entity, name, timeline):
    batches = [b for b in chunks[entity]["temporal"] if name in b.schema.names]
    times = np.concatenate([b.column(timeline).cast(pa.int64()).to_numpy() for b in batches])
    values = [v for b in batches for v in b.column(name).to_pylist()]
    order = np.argsort(times, kind="stable")
    return times[order], [values[i] for i in order]


def test_runup_series_keep_their_envelope(chunks):
    """Every series of runup.rrd is drawn with MinMax aggregation (enum 5): the seat acceleration, ±0.07 m/s²,
    read ±0.0001 m/s² under the default, which averages each pixel's minimum and maximum."""
    series = {e for e, c in chunks.items() for b in c["static"] if "SeriesLines:names" in b.schema.names}
    assert {"/signals/seat_accel_z", "/levels/tracked", "/levels/frequency_domain", "/levels/idle",
            "/levels/idle_band"} <= series
    for e in series:
        assert set(_static(chunks, e, "SeriesLines:aggregation_policy")) == {5}, e


def test_idle_speed_and_band_are_marked_on_the_rpm_axis(model, chunks):
    band = default_band(model)
    rpm, values = _column(chunks, "/levels/idle", "Scalars:scalars", runup_record.RPM_TIMELINE)
    assert set(rpm) == {round(model.excitation.rpm)} and len(values) == 2 and values[0] != values[1]
    assert _static(chunks, "/levels/idle", "SeriesLines:names") == [f"idle {round(model.excitation.rpm)} rpm"]
    rpm, values = _column(chunks, "/levels/idle_band", "Scalars:scalars", runup_record.RPM_TIMELINE)
    assert rpm[0] == band[0] and rpm[-1] == band[1]
    top = max(v[0] for v in values)
    assert all(v[0] == top for r, v in zip(rpm, values) if band[0] < r < band[1])  # joined along the top
    assert sum(1 for r in rpm if r == band[0]) == 2 and sum(1 for r in rpm if r == band[1]) == 2  # two edges


def test_3d_motion_is_a_stroboscope(model, chunks):
    """One frame per whole rpm; between frames the order's phase advances 1/24 cycle (modulo whole cycles), so the
    motion shows 24 frames per apparent cycle instead of 2-4 frames per true cycle; the notes say so."""
    rpm, _ = _column(chunks, "/vehicle/powertrain", "Transform3D:translation", runup_record.RPM_TIMELINE)
    t, _ = _column(chunks, "/vehicle/powertrain", "Transform3D:translation", "sim_time")
    assert np.all(np.diff(rpm) == 1) and RPM[0] <= rpm[0] <= RPM[0] + 1 and RPM[1] - 1 <= rpm[-1] <= RPM[1]
    phase = runup.chirp_phase(t * 1e-9, RPM, DURATION, model.excitation.order)
    step = np.mod(np.diff(phase) / (2 * math.pi), 1.0)
    dt = 1 / (model.excitation.order * RPM[1] / 60 * model.solver.steps_per_period)
    frequency = model.excitation.order * RPM[1] / 60
    assert np.allclose(step, 1 / runup_record.STROBE_FRAMES, atol=dt * frequency + 1e-9)  # within a time step
    text = _static(chunks, "/info", "TextDocument:text")[0]
    assert "stroboscopic" in text and f"1/{runup_record.STROBE_FRAMES} cycle" in text


def test_runup_layout_plays_rpm_with_units(recorded):
    cols = blueprint_columns(recorded)
    assert cols[("/time_panel", "TimePanelBlueprint:timeline")][0][0] == runup_record.RPM_TIMELINE
    names = [v[0][0] for (e, n), v in cols.items() if n == "ViewBlueprint:display_name"]
    plots = [n for n in names if "against engine speed" in n]
    assert len(plots) == 2 and all("rpm" in n for n in plots)
    assert any("stroboscopic" in n for n in names)
