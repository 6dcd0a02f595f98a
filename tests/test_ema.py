"""The data's own modal analysis (lab/ema) and the pairing rule (lab/pairing), against closed forms.

The FRFs here are written down from chosen poles and modal constants (a sum of modes with residual terms), so the
identification's answer is known exactly; the pairing rule is checked on hand-made frequencies and MACs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from suv_mj.lab import ema
from suv_mj.lab.pairing import pair_modes


def _frfs(poles, constants, f):
    """Accelerances (channels × lines) of the modes ``poles`` (rad/s) with constants (channels × modes)."""
    jw = 2j * np.pi * f
    H = np.zeros((constants.shape[0], len(f)), complex)
    for p, a in zip(poles, constants.T):
        H += jw**2 * (a[:, None] / (jw - p) + np.conj(a)[:, None] / (jw - np.conj(p)))
    return H


def _poles(fn, zeta):
    w = 2 * np.pi * np.asarray(fn)
    z = np.asarray(zeta)
    return -z * w + 1j * w * np.sqrt(1 - z**2)


def test_identify_modes_gives_back_written_poles_and_shapes_close_modes_included():
    """Five modes, two of them 3 % apart and one with 20 % damping, on 12 channels: every pole within 0.01 % and
    every shape at MAC > 0.999, from the data alone (no guess of where the modes are)."""
    rng = np.random.default_rng(3)
    fn = np.array([2.1, 7.3, 11.0, 11.33, 24.0])
    zeta = np.array([0.2, 0.03, 0.05, 0.04, 0.06])
    poles = _poles(fn, zeta)
    A = rng.standard_normal((12, 5)) + 1j * 0.1 * rng.standard_normal((12, 5))
    f = np.arange(0, 60, 1 / 32)
    res = ema.identify_modes(f, _frfs(poles, A, f), (0.5, 40.0))
    got = res.identified
    assert len(got) == 5
    from suv_mj.util.mac import mac

    for k, m in enumerate(sorted(got, key=lambda m: m.frequency_hz)):
        assert m.frequency_hz == pytest.approx(abs(poles[k]) / (2 * math.pi), rel=1e-4)
        assert m.damping_ratio == pytest.approx(zeta[k], rel=2e-3)
        assert mac(m.shape, A[:, k])[0, 0] > 0.999
        assert m.frequency_sigma < 0.005
    assert {b.grid for b in res.bands} == {1, 2} and res.chart


def test_lscf_poles_of_a_rational_frf_are_exact():
    """LSCF in the shifted z-domain on one exactly rational FRF: the physical poles at an order that can hold them."""
    poles = _poles([10.0, 13.0], [0.02, 0.05])
    f = np.arange(0, 30, 1 / 16)
    H = _frfs(poles, np.array([[1.0, 0.5]]), f) / (2j * np.pi * np.where(f > 0, f, 1)) ** 2
    orders = ema.lscf_poles(f, H, 6.0, 20.0, 12)
    p = orders[-1]
    for q in poles:
        assert np.min(np.abs(p - q)) / abs(q) < 1e-6


def test_a_computational_pole_is_not_a_mode():
    """A pole whose constants carry nothing of the response is reported as not identified, with the reason."""
    poles = _poles([8.0], [0.03])
    f = np.arange(0, 30, 1 / 32)
    H = _frfs(poles, np.array([[1.0], [0.3]]), f)
    kept = [{"pole": poles[0]}, {"pole": _poles([15.0], [0.05])[0]}]
    shares = ema._shares(f, H, kept, 30.0)
    assert shares[0] > 0.9 and shares[1] < 1e-6


@pytest.mark.parametrize("case", ["window", "mac", "taken", "more test modes than model modes"])
def test_pairing_needs_frequency_and_shape_together(case):
    """A shape match far in frequency is no pair, nor is a near frequency with the wrong shape; every test mode
    left out says why, and more test modes than model modes is no error."""
    model_hz = np.array([2.3, 33.0, 36.0])
    if case == "window":  # the 33.8 Hz mode's shape matches the 2.3 Hz mode best: still no pair with it
        r = pair_modes([33.8], model_hz, np.array([[0.95, 0.2, 0.7]]), model_names=["a", "b", "c"])
        assert r.pairs == ((0, 2),)
    elif case == "mac":
        r = pair_modes([33.5], model_hz, np.array([[0.9, 0.3, 0.2]]), model_names=["a", "b", "c"])
        assert r.pairs == () and "MAC >= 0.5" in r.test_reasons[0] and "best: b" in r.test_reasons[0]
    elif case == "taken":
        r = pair_modes([33.0, 33.1], model_hz, np.array([[0.1, 0.9, 0.2], [0.1, 0.95, 0.2]]), model_names="abc")
        assert r.pairs == ((1, 1),) and "went to test modes that match them better" in r.test_reasons[0]
    else:
        r = pair_modes([2.3, 33.0, 36.0, 60.0, 1.0], model_hz)
        assert r.pairs == ((0, 0), (1, 1), (2, 2)) and set(r.test_reasons) == {3, 4}
        assert "no model mode within ±30 %" in r.test_reasons[3]


def test_the_shifted_lscf_finds_the_poles_sdypys_lscf_finds():
    """An independent implementation as reference: sdypy-EMA's LSCF (real coefficients, z over 0 Hz to the band's
    top) on the same exactly rational FRFs finds the same physical poles at its stable orders."""
    EMA = pytest.importorskip("sdypy.EMA")
    import contextlib
    import io
    import warnings

    poles = _poles([10.0, 13.0, 17.5], [0.02, 0.05, 0.03])
    A = np.array([[1.0, 0.5, 0.8], [0.3, -1.0, 0.6]])
    f = np.arange(0, 40, 1 / 16)
    R = _frfs(poles, A, f) / (2j * np.pi * np.where(f > 0, f, 1)) ** 2
    sel = f <= 25
    with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
        warnings.simplefilter("ignore")
        model = EMA.Model(frf=R[:, sel], freq=f[sel], lower=5.0, upper=25.0, pol_order_high=8, frf_form="receptance")
        model.get_poles(method="lscf", show_progress=False)
    theirs = np.asarray(model.all_poles[-1])
    ours = ema.lscf_poles(f, R, 5.0, 25.0, 10)[-1]
    for q in poles:
        assert np.min(np.abs(theirs - q)) / abs(q) < 1e-5 and np.min(np.abs(ours - q)) / abs(q) < 1e-5
