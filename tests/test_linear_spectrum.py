"""The averaged Hann linear spectrum against pure tones: amplitude and order level recovered to 0.01 dB on a bin
and between bins, the averages and overlap counted, the overall r.m.s."""

import math

import numpy as np
import pytest

from suv_mj.dynamics.spectrum import level_db, linear_spectrum, order_levels, rms

DT = 1 / (27.7 * 36)


@pytest.mark.parametrize("f", [27.7, 27.25, 6.925, 83.1, 41.3])
def test_a_tones_amplitude_and_level_are_recovered_to_a_hundredth_of_a_db(f):
    t = np.arange(int(10 / DT)) * DT
    amp = 0.37
    x = amp * np.sin(2 * math.pi * f * t + 0.4) + 0.02 * np.sin(2 * math.pi * 2.1 * f * t)  # and a second tone
    s = linear_spectrum(x, DT, segment=997, overlap=0.5)
    assert s.window == "hann" and s.enbw_bins == pytest.approx(1.5) and s.overlap == 0.5
    assert s.averages == (len(t) - 997) // round(997 * 0.5) + 1
    assert abs(20 * math.log10(s.tone_amplitude(f) / amp)) < 0.01
    ref = 1e-6
    assert order_levels(s, [f], ref)[0] == pytest.approx(level_db(amp, ref), abs=0.01)
    # on a bin the coherent gain reads the amplitude directly; between bins Hann's scalloping reads up to 1.4 dB low
    peak = s.amplitude[np.argmin(np.abs(s.frequency_hz - f))]
    assert 20 * math.log10(peak / amp) > -1.43


def test_columns_are_axes_and_a_bin_centred_tone_reads_exactly():
    n = 1000
    t = np.arange(8 * n) * 1e-3
    x = np.column_stack([1.0 * np.sin(2 * math.pi * 10 * t), 2.0 * np.cos(2 * math.pi * 10 * t),
                         0.5 * np.sin(2 * math.pi * 20 * t)])
    s = linear_spectrum(x, 1e-3, segment=n)
    np.testing.assert_allclose(s.amplitude[10], [1.0, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(s.amplitude[20], [0.0, 0.0, 0.5], atol=1e-12)
    assert s.resolution_hz == pytest.approx(1.0)
    np.testing.assert_allclose(s.tone_amplitude(20.0), [0.0, 0.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(rms(x), [1 / math.sqrt(2), 2 / math.sqrt(2), 0.5 / math.sqrt(2)], rtol=1e-12)
    assert order_levels(s, [10.0, 30.0], 1.0).shape == (2, 3)


def test_bad_segments_are_refused():
    with pytest.raises(ValueError, match="^segment: "):
        linear_spectrum(np.zeros(100), 1e-3, segment=200)
    with pytest.raises(ValueError, match="^overlap: "):
        linear_spectrum(np.zeros(100), 1e-3, segment=50, overlap=1.0)
