"""ISO 2631-1 evaluation against the standard's own tables and closed forms: the weightings Wk and Wd at every
one-third-octave band from 0.5 to 80 Hz, the weighted r.m.s. of a tone, the vibration total value, the MTVV."""

import math

import numpy as np
import pytest
from scipy.signal import sosfreqz

from suv_mj.analyses.iso2631 import (
    FACTORS, WEIGHTINGS, mtvv, running_rms, seat_vibration, third_octave_centres, vibration_total_value, weight,
    weighted_rms,
)

# ISO 2631-1:1997, Table 3 "Principal frequency weightings in one-third octaves", the factor × 1000 from 0.5 to 80 Hz
# (typed from the standard's table; the same values are in ISO 8041:2005).
TABLE3_WK = [418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314,
             246, 186, 132]
TABLE3_WD = [853, 944, 992, 1011, 1008, 968, 890, 776, 642, 512, 409, 323, 253, 212, 161, 125, 100, 80.0, 63.2, 49.4,
             38.8, 29.5, 21.1]
#: Wd at 10 Hz is printed 212 where the standard's own filter gives 202: a known misprint of Table 3 (4.9 % low,
#: −0.43 dB: still inside ±1 dB); Table 3's neighbours 253 and 161 and the filter agree.
MISPRINT = ("Wd", 10.0, 202.0)


def _last_figure(value: float) -> float:
    """One unit of the table's last printed figure (three significant figures: 1 for 418, 0.1 for 63.2); the table
    and the filter's parameters are both given to three figures. Far inside the ±1 dB (+12 %/−11 %) ISO 8041
    allows an instrument's weighting in this range."""
    return 10.0 ** (math.floor(math.log10(value)) - 2)
DB_1 = 20 * math.log10(1.12)  # +12 %: the ±1 dB band of an instrument's weighting (ISO 8041)
DT = 1 / (27.7 * 36)  # the shipped model's time step


@pytest.mark.parametrize("name, table", [("Wk", TABLE3_WK), ("Wd", TABLE3_WD)])
def test_weightings_match_table3_at_every_third_octave_from_half_to_80_hz(name, table):
    nominal, exact = third_octave_centres(0.5, 80.0)
    assert nominal.tolist()[:3] == [0.5, 0.63, 0.8] and nominal[-1] == 80.0 and len(table) == len(nominal)
    w = WEIGHTINGS[name]
    got = np.abs(w.response(nominal)) * 1000
    for f, ours, ref in zip(nominal, got, table):
        if (name, f) == MISPRINT[:2]:
            assert ours == pytest.approx(MISPRINT[2], abs=_last_figure(MISPRINT[2]))
            assert abs(20 * math.log10(ours / ref)) < DB_1
        else:
            assert ours == pytest.approx(ref, abs=_last_figure(ref)), f"{name} at {f} Hz"
    # the causal (IIR, pre-warped bilinear) realisation at the model's step: within 0.15 dB of the analogue one up
    # to 80 Hz (its warping grows towards Nyquist, 499 Hz here), within ±1 dB of the table everywhere
    _, h = sosfreqz(w.sos(DT), worN=nominal, fs=1 / DT)
    err = 20 * np.log10(np.abs(h) / np.abs(w.response(nominal)))
    assert np.max(np.abs(err)) < 0.15 and np.max(np.abs(err[nominal <= 31.5])) < 0.025
    assert np.max(np.abs(20 * np.log10(np.abs(h) * 1000 / np.asarray(table)))) < DB_1


@pytest.mark.parametrize("method, tol", [("fft", 1e-6), ("iir", 2e-2), ("periodic", 1e-9)])
def test_weighting_a_tone_gives_the_analogue_filters_steady_state(method, tol):
    # x = A sin ωt → A·|W| sin(ωt + arg W) once the filter has settled (the zero-padded and causal realisations
    # after 10 s; the periodic one at once, on a record of whole periods). The causal filter's bilinear warping
    # shifts its phase by up to 0.02 rad at 27.7 Hz (its magnitude: test above).
    for name, f in (("Wk", 27.7), ("Wd", 6.9), ("Wk", 4.0)):
        n = int(round(40 * f)) * int(round(1 / (f * DT)))  # 40 s of whole periods, a whole number of samples each
        dt = 40.0 / n * round(40 * f) / (40 * f)
        t = np.arange(n) * dt
        h = WEIGHTINGS[name].response(f)
        y = weight(0.2 * np.sin(2 * math.pi * f * t), dt, name, method)
        keep = (t > 10) & (t < 30)
        np.testing.assert_allclose(y[keep], 0.2 * abs(h) * np.sin(2 * math.pi * f * t[keep] + np.angle(h)),
                                   atol=tol * 0.2 * abs(h), err_msg=f"{name} {f} Hz")
        if method == "periodic":
            assert weighted_rms(0.2 * np.sin(2 * math.pi * f * t), dt, name, method) == pytest.approx(
                0.2 * abs(h) / math.sqrt(2), rel=1e-9)


def test_vibration_total_value_and_its_factors():
    assert vibration_total_value([0.03, 0.04, 0.12]) == pytest.approx(0.13)
    assert vibration_total_value([0.03, 0.04, 0.12], "health") == pytest.approx(math.sqrt(1.96 * 0.0025 + 0.0144))
    assert FACTORS["comfort"] == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="^factors: "):
        vibration_total_value([0.1, 0.2, 0.3], (1, 2))


def test_mtvv_of_sine_bursts_against_their_closed_forms():
    dt, f, amp, tau = 1e-4, 10.0, 0.5, 1.0
    w = 2 * math.pi * f
    t = np.arange(int(6 / dt)) * dt
    # a burst longer than τ: the running mean of A² sin² over τ peaks at A²/2·(1 + |sin ωτ|/(ωτ)); τ = 1.03 s puts
    # a part-cycle in the window
    long = np.where((t >= 1) & (t < 4), amp * np.sin(w * t), 0.0)
    for tau_ in (tau, 1.03):
        ref = amp * math.sqrt(0.5 * (1 + abs(math.sin(w * tau_)) / (w * tau_)))
        assert mtvv(long, dt, tau_) == pytest.approx(ref, rel=2e-4)
    # a burst of whole cycles shorter than τ: all its energy inside one window, A·√(D/2τ)
    short = np.where((t >= 1) & (t < 1.3), amp * np.sin(w * t), 0.0)
    assert mtvv(short, dt, tau) == pytest.approx(amp * math.sqrt(0.3 / (2 * tau)), rel=2e-4)
    assert running_rms(short, dt, tau)[int(0.9 / dt)] == 0.0
    with pytest.raises(ValueError, match="^tau: "):
        running_rms(short, dt, 0.0)


def test_seat_vibration_of_three_axes():
    t = np.arange(332 * 36) * DT  # 12 s: whole periods of every tone below
    a = np.column_stack([0.01 * np.sin(2 * math.pi * 13.85 * t), 0.02 * np.sin(2 * math.pi * 6.925 * t),
                         0.1 * np.sin(2 * math.pi * 27.7 * t)])
    sv = seat_vibration(a, DT, method="periodic")
    tones = ((0.01, 13.85, "Wd"), (0.02, 6.925, "Wd"), (0.1, 27.7, "Wk"))
    ref = [amp / math.sqrt(2) * abs(WEIGHTINGS[n].response(f)) for amp, f, n in tones]
    np.testing.assert_allclose(sv.weighted_rms, ref, rtol=1e-9)
    assert sv.total == pytest.approx(math.sqrt(sum(r**2 for r in ref)), rel=1e-9)
    assert sv.factors == "comfort" and np.all(sv.mtvv_ratio < 1.5) and np.all(sv.mtvv_ratio > 0.99)
    assert sv.to_dict()["weightings"] == {"x": "Wd", "y": "Wd", "z": "Wk"}
    with pytest.raises(ValueError, match="^accel: "):
        seat_vibration(a[:, :2], DT)
    with pytest.raises(ValueError, match="^weighting: "):
        weight(a, DT, "Wz")
