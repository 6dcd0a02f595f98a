"""The modes a set of FRFs holds, named by the model: the data's own modes (:mod:`suv_mj.lab.ema`) paired with
the model's by frequency and shape (:mod:`suv_mj.lab.pairing`), and checked against the pre-test analysis.

The model plans the test as a test engineer's pre-test analysis does, and never picks a pole: it gives the
analysed band (:func:`analysed_band`), which modes the reference excites (:func:`excitation_shares`), the shapes
at the channels the identified modes are paired with, and two checks of an identified mode:

- a mode at whose frequency the model modes within a factor 1.6 that were not identified give together at least
  :data:`BLEND_SHARE` (5 %) of the response is not identified either: a single reference does not separate them,
  and the pole and shape found are a blend;
- a mode the reference barely excites (under ``excitation_threshold`` of the response at its frequency) is not
  reported as identified even where a pole pairs with it: its shape is another mode's leakage as much as its own;
- with ``max_sigma`` (the hammer's acceptance on noise-free records, 0.5 %), a mode whose pole varies over its
  stable orders by more than that is not identified to that accuracy.

Every model mode not identified, and every identified mode left unpaired, says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .ema import EmaResult, EmaSettings, identify_modes
from .pairing import FREQUENCY_WINDOW, MIN_MAC, Pairing, pair_modes

__all__ = ["BLEND_SHARE", "Identification", "analysed_band", "excitation_shares", "identify"]

#: Model modes missing from the identified set that give together at least this share of the response at another
#: mode's frequency blend into that mode's pole and shape.
BLEND_SHARE = 0.05


def _round(x: float, how) -> float:
    """``x`` rounded by ``how`` (math.floor, math.ceil or round) to one significant digit: a band edge."""
    e = math.floor(math.log10(x))
    return float(how(x / 10.0**e) * 10.0**e) if e >= 0 else float(how(x * 10.0**-e) / 10.0**-e)


def analysed_band(frequency_hz, duration_s: float, top_hz: float) -> tuple[float, float]:
    """The band a test analyses, from the model's natural frequencies (Hz): from a third of the lowest (rounded
    down to one significant digit; at least two cycles per record, rounded up) to 15 % above the highest (rounded
    up; at most ``top_hz``, a quarter of the sample rate or the FRFs' last line). The paper's model: 0.3-50 Hz."""
    f = np.sort(np.asarray(frequency_hz, float))
    low = max(_round(f[0] / 3, math.floor), _round(2.0 / duration_s, math.ceil))
    return low, float(min(_round(1.15 * f[-1], math.ceil), top_hz))


def excitation_shares(sys, md, b: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per model mode: (share of the response at its own pole frequency, |λ|/2π of its pole, the damped pole's
    damping ratio), and ``cross`` (modes × modes): mode j's share of the response at mode k's frequency.

    The damped system's poles are given to the undamped mode they resemble (:meth:`LinearSystem.pole_owners
    <suv_mj.dynamics.linear.LinearSystem.pole_owners>`, as its modal contributions are); share = Σ_ch |H_j|² / Σ_ch |H|²
    at that mode's frequency, H the displacement response at the channels ``C`` to the input ``b``
    (:meth:`~suv_mj.dynamics.linear.LinearSystem.modal_terms`).
    """
    lam = sys.modal.poles
    owner = sys.pole_owners(md)
    m = len(md.frequency_hz)
    share, pole_hz, zeta, cross = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros((m, m))
    for k in range(m):
        mine = np.flatnonzero(owner == k)
        up = mine[np.argmax(lam[mine].imag)] if len(mine) else None
        pole_hz[k] = abs(lam[up]) / (2 * math.pi) if up is not None else md.frequency_hz[k]
        zeta[k] = -lam[up].real / abs(lam[up]) if up is not None else md.damping_ratio[k]
        s = 2j * math.pi * (abs(lam[up].imag) / (2 * math.pi) if up is not None else md.frequency_hz[k])
        terms = sys.modal_terms(s, outputs=C, inputs=b)[:, 0, :]  # displacement per pole at the channels
        total = float(np.sum(np.abs(terms.sum(axis=1)) ** 2))
        for j in range(m):
            part = np.abs(terms[:, owner == j].sum(axis=1)) ** 2
            cross[j, k] = float(part.sum()) / total if total > 0 else 0.0
        share[k] = cross[k, k]
    return share, pole_hz, zeta, cross


@dataclass(frozen=True, eq=False)
class Identification:
    """What the FRFs gave, per model mode ``k`` (the index into the modes ``md``).

    ``found`` {k: (Hz, damping ratio, id of the model mode of largest MAC, that MAC)} of the modes identified,
    ``shapes`` {k: complex modal constants at the channels}, ``sigma`` {k: relative frequency uncertainty};
    ``share``, ``pole_hz``, ``zeta``, ``excited`` per model mode; ``reasons`` {k: why not identified} of the
    model modes not found; ``unpaired`` ((EmaMode, why), ...) of the data's modes no model mode took; ``ema``
    the data's own identification (its bands, chart and every pole); ``band_hz`` the analysed band.
    """

    found: dict
    shapes: dict
    sigma: dict
    share: np.ndarray
    pole_hz: np.ndarray
    zeta: np.ndarray
    excited: np.ndarray
    reasons: dict
    unpaired: tuple
    ema: EmaResult
    band_hz: tuple
    pairing: Pairing = field(default=None)

    @property
    def poles(self) -> tuple:
        """(order, Hz, 0) of the stabilisation chart's stable poles."""
        return tuple((o, fr, 0.0) for o, fr in self.ema.chart)


def identify(f: np.ndarray, H: np.ndarray, sys, md, ids, b: np.ndarray, J: np.ndarray, band_hz: tuple, *,
             ema: EmaSettings | None = None, excitation_threshold: float = 0.2, window: float = FREQUENCY_WINDOW,
             min_mac: float = MIN_MAC, max_sigma: float | None = None) -> Identification:
    """The modes of the accelerances ``H`` (channels × lines at ``f`` Hz) in ``band_hz``, named by the model.

    The model (``sys``, its modes ``md`` named ``ids``, its input ``b`` at the reference and the channels' rows
    ``J``) plans and names: see the module's docstring. ``window`` and ``min_mac``: the pairing rule.
    """
    from ..util.mac import mac

    share, pole_hz, zeta, cross = excitation_shares(sys, md, b, J)
    excited = share >= excitation_threshold
    result = identify_modes(f, H, band_hz, ema)
    lo, hi = result.band_hz
    modes = result.identified
    model_cols = J @ md.damped_shapes  # the damped system's complex shapes at the channels
    macs = mac(np.array([m.shape for m in modes]).T, model_cols) if modes else np.zeros((0, len(ids)))
    pairing = pair_modes([m.frequency_hz for m in modes], pole_hz, macs, window=window, min_mac=min_mac,
                         model_names=ids)
    found, shapes, sigma, reasons = {}, {}, {}, {}
    unpaired = [(modes[i], why) for i, why in pairing.test_reasons.items()]
    paired_model = {k for _, k in pairing.pairs}
    for i, k in pairing.pairs:
        m = modes[i]
        # (a mode further than a factor 1.6 away is fitted by the residual terms of the LSFD around this one)
        blend = [j for j in range(len(ids)) if j != k and j not in paired_model and 1 / 1.6 < pole_hz[j] / pole_hz[k] < 1.6]
        if sum(cross[j, k] for j in blend) >= BLEND_SHARE:
            blend.sort(key=lambda j: -cross[j, k])
            names = ", ".join(f"{ids[j]} ({100 * abs(pole_hz[j] / pole_hz[k] - 1):.1f} % away)" for j in blend[:3])
            why = (f"modes the test did not identify ({names}) give {100 * sum(cross[j, k] for j in blend):.0f} % "
                   "of the response at its frequency: the pole and shape found are a blend")
        elif not excited[k]:
            why = (f"the reference barely excites it ({100 * share[k]:.0f} % of the response at its frequency, under "
                   f"{100 * excitation_threshold:g} %): a pole pairs with it, its shape is not trusted")
        elif max_sigma is not None and m.frequency_sigma > max_sigma:
            why = (f"its pole varies by ±{100 * m.frequency_sigma:.2g} % over its stable orders (more than "
                   f"{100 * max_sigma:g} %)")
        else:
            j = int(np.argmax(macs[i]))
            found[k] = (m.frequency_hz, m.damping_ratio, ids[j], float(macs[i, j]))
            shapes[k] = m.shape
            sigma[k] = m.frequency_sigma
            continue
        reasons[k] = why
        unpaired.append((m, f"its model mode {ids[k]}: " + why))
    for k, why in pairing.model_reasons.items():
        reasons.setdefault(k, why.replace("test mode", "identified mode"))
    return Identification(found, shapes, sigma, share, pole_hz, zeta, excited, reasons, tuple(unpaired), result,
                          (lo, hi), pairing)
