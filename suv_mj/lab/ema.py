"""Experimental modal analysis of a set of FRFs, from the data alone: stabilisation charts, stable poles, LSFD.

The analysed band is covered twice, by two grids of bands staggered by half a band (octaves by default: 0.3-0.6,
0.6-1.2, ... and 0.42-0.85, 0.85-1.7, ...), each band fitted with some margin beyond its edges. The grids are fixed;
what they hold comes from the data: which poles are stable, which band a pole is taken from (the one in which it
lies more centrally, where its edges least disturb it), and each band's model order (the order by which its stable
poles are all stable). In each band the
FRFs (as receptance) go through LSCF (the least-squares complex-frequency estimator with one common denominator,
Guillaume et al. 2003) at every model order from 1 to the band's top order, in a frequency-shifted z-domain
(z = exp(j(ω − ω_c)T), the band mapped onto the unit circle, so the polynomial basis stays well conditioned at
high order: :func:`lscf_poles`). The poles of successive orders are linked into tracks (each pole to the pole of
the order below within half its half-power bandwidth, one to one); a track through at least ``min_stable``
orders is a stable pole, estimated by its median (the stabilisation chart, :func:`stable_poles`).

A pole is kept where both grids find it (within ``agreement`` of its frequency or a quarter of its bandwidth),
from the band in which it lies more centrally: a pole that a band's edge or a band's choice of order makes or
moves is not a mode. Its modal constants come from LSFD (the pole-residue model with lower and upper residuals,
in accelerance, every kept pole in it) over ±60 % of its frequency; a second LSFD over its own half-power
neighbourhood checks them. A pole is reported as not identified, with the reason, when its constants carry under
``min_share`` of the response at its frequency (a computational pole: it leaves the set) or when the two fits give
shapes with a MAC under ``shape_agreement`` (a mode of the neighbourhood is missing from the set; the weakest such
pole, if under ``weak_share``, leaves the set and the others are fitted again).

Each kept mode's relative frequency uncertainty is the spread of its track and the two grids' difference,
combined (:attr:`EmaMode.frequency_sigma`). The per-band report (:class:`EmaBand`) says what each band held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["EmaBand", "EmaMode", "EmaResult", "EmaSettings", "identify_modes", "lscf_poles", "modal_constants",
           "stable_poles"]


@dataclass(frozen=True)
class EmaSettings:
    """How the modes are identified: ``band_ratio`` (top / bottom of a band), ``margin`` (relative extension of
    each band's fit beyond its edges), ``max_order`` (LSCF's top order per band, capped by the lines),
    ``min_stable`` (orders a stable pole's track spans), ``agreement`` (relative frequency tolerance between the
    two grids), ``min_share``, ``weak_share`` and ``shape_agreement`` (the gates above), ``max_damping`` (a track above it is not
    followed), ``min_sigma`` (the least relative frequency uncertainty a mode is given: 0.05 %, what a pole of a
    noise-free 8 s hammer record on this project's vehicles is good for)."""

    band_ratio: float = 2.0
    margin: float = 0.3
    max_order: int = 32
    min_stable: int = 5
    agreement: float = 0.0025
    min_share: float = 0.01
    weak_share: float = 0.1
    shape_agreement: float = 0.9
    max_damping: float = 0.7
    min_sigma: float = 5e-4


@dataclass(frozen=True, eq=False)
class EmaMode:
    """One identified pole: ``frequency_hz`` (|λ|/2π), ``damping_ratio`` (−Re λ/|λ|), ``pole`` (rad/s), ``shape``
    (complex modal constants at the channels), ``frequency_sigma`` (relative one-sigma uncertainty of the
    frequency), ``share`` (of the response at its frequency), ``stable_orders``, ``band`` (Hz, the band it came
    from), ``shape_consistency`` (MAC of its two LSFD fits), ``status`` (``identified`` or why not)."""

    frequency_hz: float
    damping_ratio: float
    pole: complex
    shape: np.ndarray
    frequency_sigma: float
    share: float
    stable_orders: int
    band: tuple
    shape_consistency: float
    status: str = "identified"

    @property
    def identified(self) -> bool:
        return self.status == "identified"


@dataclass(frozen=True)
class EmaBand:
    """One band of a grid: ``grid`` (1 or 2), ``low_hz``/``high_hz`` (its edges),
    ``fit_hz`` (the lines fitted), ``order`` (LSCF's top order there), ``stable`` (stable poles in the fit),
    ``kept`` (frequencies of the modes it gave, Hz), ``model_order`` (the order by which every stable pole of the
    band's own is stable: the band's model order)."""

    grid: int
    low_hz: float
    high_hz: float
    fit_hz: tuple
    order: int
    stable: int
    kept: tuple = ()
    model_order: int = 0

    def to_dict(self) -> dict:
        return {"grid": self.grid, "low_hz": self.low_hz, "high_hz": self.high_hz, "fit_hz": list(self.fit_hz),
                "order": self.order, "model_order": self.model_order, "stable_poles": self.stable,
                "modes_hz": list(self.kept)}


@dataclass(frozen=True, eq=False)
class EmaResult:
    """``modes`` (every kept pole, identified or not, ascending), ``bands`` (both grids), ``chart`` ((order, Hz)
    of the stable tracks' poles, for the stabilisation chart), ``band_hz`` (the analysed band)."""

    modes: tuple
    bands: tuple
    chart: tuple
    band_hz: tuple

    @property
    def identified(self) -> tuple:
        return tuple(m for m in self.modes if m.identified)


# ------------------------------------------------------------------------------------------ LSCF
def _principal(X: np.ndarray, r: int) -> np.ndarray:
    """The rows of ``X`` (channels × lines) reduced to their ``r`` principal combinations (the poles, common to
    every row, stay; the fit's normal equations shrink to r channels)."""
    if X.shape[0] <= r:
        return X
    _, s, vh = np.linalg.svd(X, full_matrices=False)
    return s[:r, None] * vh[:r]


def lscf_poles(f: np.ndarray, X: np.ndarray, lo: float, hi: float, max_order: int, *, max_lines: int = 800,
               margin: float = 1.1) -> list[np.ndarray]:
    """LSCF's poles (rad/s) of the FRFs ``X`` (channels × lines at ``f`` Hz) fitted over ``lo``-``hi`` Hz, for each
    model order 1 … n (n = ``max_order``, at most a third of the lines).

    The common-denominator model H_o ≈ N_o(z)/D(z) with complex coefficients in z = exp(j(ω − ω_c)T), ω_c the
    band's centre and T = π / (margin · half-width): the band covers most of the unit circle. Linearised least
    squares with the numerators eliminated (the reduced normal equations, M = Σ_o (T_o − S_oᴴ R⁻¹ S_o)),
    D's highest coefficient fixed to 1; the roots z_i give λ_i = jω_c + ln(z_i)/T.
    """
    sel = np.flatnonzero((f >= lo) & (f <= hi))
    sel = sel[:: max(1, len(sel) // max_lines)]
    n = int(min(max_order, (len(sel) - 1) // 3))
    if n < 1:
        return []
    w = 2 * np.pi * f[sel]
    Xb = _principal(X[:, sel], max(8, 2 * n))
    wc, half = 0.5 * (w[0] + w[-1]), 0.5 * (w[-1] - w[0])
    T = np.pi / (half * margin)
    Z = np.exp(1j * np.outer(w - wc, T * np.arange(-n, n + 1)))  # z_k^m, m = -n..n
    r, c, t = Z.sum(axis=0), Xb @ Z, (np.abs(Xb) ** 2).sum(axis=0) @ Z
    idx = np.arange(n + 1)
    D = idx[None, :] - idx[:, None] + n  # Toeplitz index s − r
    R, S, Tm = r[D], -c[:, D], t[D]
    out = []
    for j in range(1, n + 1):
        L_inv = np.linalg.inv(np.linalg.cholesky(R[: j + 1, : j + 1]))  # R = L Lᴴ: Σ Sᴴ R⁻¹ S = Σ (L⁻¹S)ᴴ(L⁻¹S)
        Y = L_inv @ np.moveaxis(S[:, : j + 1, : j + 1], 0, 1).reshape(j + 1, -1)
        Y = Y.reshape(j + 1, -1, j + 1).reshape(-1, j + 1)
        M = Tm[: j + 1, : j + 1] - Y.conj().T @ Y
        try:
            a = np.linalg.solve(M[:j, :j], -M[:j, j])
        except np.linalg.LinAlgError:
            out.append(np.zeros(0, complex))
            continue
        z = np.roots(np.append(a, 1.0)[::-1]).astype(complex)
        z = z[z != 0]
        out.append(1j * wc + np.log(z) / T)
    return out


# ------------------------------------------------------------------------------------------ stabilisation
def _physical(p: np.ndarray, lo: float, hi: float, max_damping: float) -> np.ndarray:
    p = p[(p.real < 0) & (p.imag > 0)]
    fr, z = np.abs(p) / (2 * math.pi), -p.real / np.abs(p)
    return p[(fr >= lo) & (fr <= hi) & (z < max_damping)]


def _tracks(orders: list, lo: float, hi: float, max_damping: float) -> list[list]:
    """Chains of (order, pole): each pole linked one to one to a pole of the order below within half its
    half-power bandwidth (|Re λ|/2; at least 0.2 % of |λ|)."""
    from ..util.assignment import linear_sum_assignment

    live: list[list] = []
    done: list[list] = []
    for k, p in enumerate(orders):
        p = _physical(p, lo, hi, max_damping)
        if not (live and len(p)):
            done += live
            live = [[(k, x)] for x in p]
            continue
        a = np.array([tr[-1][1] for tr in live])
        scale = np.maximum(np.abs(a) * 0.002, -a.real * 0.5)
        dist = np.abs(p[None, :] - a[:, None]) / scale[:, None]
        ok = dist < 1.0
        cost = np.hstack([np.where(ok, dist, 1e6), np.full((len(a), len(a)), 1e5)])
        if cost.shape[0] > cost.shape[1]:
            cost = np.hstack([cost, np.full((len(a), cost.shape[0] - cost.shape[1]), 1e5)])
        _, cols = linear_sum_assignment(cost)
        linked = {i: int(j) for i, j in enumerate(cols) if j < len(p) and ok[i, j]}
        new = []
        for i, j in linked.items():
            live[i].append((k, p[j]))
            new.append(live[i])
        done += [tr for i, tr in enumerate(live) if i not in linked]
        taken = set(linked.values())
        new += [[(k, p[j])] for j in range(len(p)) if j not in taken]
        live = new
    return done + live


def stable_poles(orders: list, lo: float, hi: float, min_stable: int, max_damping: float = 0.7) -> list[tuple]:
    """(pole, relative spread (the track's median absolute deviation of |λ|, as a standard deviation), orders spanned,
    track) of the stable tracks of ``orders`` (poles per model order)
    between ``lo`` and ``hi`` Hz, longest first, a pole within another's tolerance dropped."""
    out = []
    for tr in _tracks(orders, lo, hi, max_damping):
        if len(tr) < min_stable:
            continue
        ps = np.array([x for _, x in tr])
        est = complex(np.median(ps.real), np.median(ps.imag))
        # the median absolute deviation (as a standard deviation): the orders before the pole settles do not count
        spread = float(1.4826 * np.median(np.abs(np.abs(ps) - abs(est))) / abs(est))
        out.append((est, spread, len(tr), tr))
    out.sort(key=lambda x: -x[2])
    keep: list[tuple] = []
    for o in out:
        if all(abs(o[0] - k[0]) > max(0.002 * abs(k[0]), -0.5 * k[0].real) for k in keep):
            keep.append(o)
    return keep


# ------------------------------------------------------------------------------------------ LSFD
def _basis(w: np.ndarray, poles) -> np.ndarray:
    """Columns of the accelerance pole-residue model at ω (rad/s): per pole (jω)²(1/(jω−λ) + 1/(jω−λ*)) and
    j(jω)²(1/(jω−λ) − 1/(jω−λ*)) (the real and imaginary parts of its constant), then the lower residual (a
    constant in accelerance) and the upper one ((jω)² times a constant)."""
    jw = 1j * w
    cols = []
    for p in poles:
        a, b = jw**2 / (jw - p), jw**2 / (jw - np.conj(p))
        cols += [a + b, 1j * (a - b)]
    cols += [np.ones_like(jw), jw**2]
    return np.array(cols).T


def modal_constants(f: np.ndarray, H: np.ndarray, poles, lo: float, hi: float, *, max_lines: int = 1500):
    """LSFD: (complex modal constants (channels × poles), each pole's share of the fitted response at its own
    frequency) of the accelerances ``H`` over ``lo``-``hi`` Hz with ``poles`` (rad/s) and lower/upper residuals."""
    sel = np.flatnonzero((f >= lo) & (f <= hi))
    sel = sel[:: max(1, len(sel) // max_lines)]
    poles = np.asarray(poles, complex)
    B = _basis(2 * np.pi * f[sel], poles)
    X = H[:, sel]
    sol, *_ = np.linalg.lstsq(np.vstack([B.real, B.imag]), np.vstack([X.T.real, X.T.imag]), rcond=None)
    m = len(poles)
    A = (sol[0:2 * m:2] + 1j * sol[1:2 * m:2]).T
    share = np.zeros(m)
    for k, p in enumerate(poles):
        Bk = _basis(np.array([abs(p)]), poles)[0]
        total = Bk.real @ sol + 1j * (Bk.imag @ sol)
        own = Bk[2 * k:2 * k + 2].real @ sol[2 * k:2 * k + 2] + 1j * (Bk[2 * k:2 * k + 2].imag @ sol[2 * k:2 * k + 2])
        tot = float(np.sum(np.abs(total) ** 2))
        share[k] = float(np.sum(np.abs(own) ** 2)) / tot if tot > 0 else 0.0
    return A, share


# ------------------------------------------------------------------------------------------ the whole
def _grid(lo: float, hi: float, ratio: float, stagger: bool) -> list[float]:
    edges = [lo]
    x = lo * math.sqrt(ratio) if stagger else lo * ratio
    while x < hi * (1 - 1e-9):
        edges.append(x)
        x *= ratio
    return edges + [hi]


def _chart(f, H, R, edges, grid: int, s: EmaSettings, chart: list) -> tuple[list, list]:
    """The stable poles each band of one grid holds inside its edges, and the grid's band reports."""
    found, bands = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        flo, fhi = max(lo / (1 + s.margin), f[1]), min(hi * (1 + s.margin), f[-1])
        orders = lscf_poles(f, R, flo, fhi, s.max_order)
        st = stable_poles(orders, flo, fhi, s.min_stable, s.max_damping)
        mine, first = [], 0
        for est, spread, count, tr in st:
            fr = abs(est) / (2 * math.pi)
            if lo <= fr < hi:
                first = max(first, tr[0][0] + 1 + s.min_stable - 1)  # the order by which this pole is stable
                centre = abs(math.log(fr / math.sqrt(lo * hi)) / math.log(hi / lo))  # 0 at the centre, 0.5 at an edge
                mine.append({"pole": est, "spread": spread, "count": count, "centre": centre, "band": (lo, hi),
                             "grid": grid})
                if grid == 1:
                    chart += [(k + 1, abs(x) / (2 * math.pi)) for k, x in tr]
        found += mine
        bands.append(dict(grid=grid, low_hz=lo, high_hz=hi, fit_hz=(flo, fhi), order=len(orders), stable=len(st),
                          model_order=first))
    return found, bands


def _shares(f, H, kept: list, top: float) -> np.ndarray:
    """Each kept pole's share of the response at its frequency, from LSFD over ±60 % of it with every pole."""
    poles = np.array([k["pole"] for k in kept], complex)
    out = np.zeros(len(kept))
    for k, p in enumerate(poles):
        fr = abs(p) / (2 * math.pi)
        _, share = modal_constants(f, H, poles, max(fr / 1.6, f[1]), min(fr * 1.6, top, f[-1]))
        out[k] = share[k]
    return out


def _shape_status(agree: float) -> str:
    return (f"not identified: its shape depends on the lines fitted (MAC {agree:.2f} between a fit over ±60 % and "
            "one over its half-power band): a mode beside it is missing")


def _fit_shapes(f, H, kept: list, top: float) -> list[tuple]:
    """(modal constants, share, MAC of the two fits) of each kept pole: LSFD over ±60 % of its frequency and over
    its half-power neighbourhood (±3ζ, at least ±3 %), every kept pole in both."""
    from ..util.mac import mac

    poles = np.array([k["pole"] for k in kept], complex)
    out = []
    for k, p in enumerate(poles):
        fr, zeta = abs(p) / (2 * math.pi), -p.real / abs(p)
        A, share = modal_constants(f, H, poles, max(fr / 1.6, f[1]), min(fr * 1.6, top, f[-1]))
        half = max(3 * zeta, 0.03)
        A2, _ = modal_constants(f, H, poles, max(fr * (1 - half), f[1]), min(fr * (1 + half), f[-1]))
        out.append((A[:, k], float(share[k]), float(mac(A[:, k], A2[:, k])[0, 0])))
    return out


def identify_modes(f: np.ndarray, H: np.ndarray, band_hz: tuple, settings: EmaSettings | None = None) -> EmaResult:
    """The modes of the accelerances ``H`` (channels × lines at ``f`` Hz, from 0 Hz) in ``band_hz`` (see the
    module's docstring)."""
    s = settings or EmaSettings()
    f = np.asarray(f, float)
    H = np.asarray(H, complex)
    lo, hi = float(band_hz[0]), float(min(band_hz[1], f[-1]))
    keep = f <= hi * (1 + s.margin) ** 2  # the lines any fit reaches
    f, H = f[keep], H[:, keep]
    with np.errstate(all="ignore"):
        R = np.where(f > 0, H / np.where(f > 0, (2j * np.pi * f) ** 2, 1.0), 0.0)
    chart: list = []
    a, bands_a = _chart(f, H, R, _grid(lo, hi, s.band_ratio, False), 1, s, chart)
    b, bands_b = _chart(f, H, R, _grid(lo, hi, s.band_ratio, True), 2, s, [])
    kept, used = [], set()
    for x in sorted(a, key=lambda d: abs(d["pole"])):
        p = x["pole"]
        near = [(j, y) for j, y in enumerate(b) if j not in used
                and abs(y["pole"] - p) < max(s.agreement * abs(p), -0.25 * p.real)]
        if not near:
            continue
        j, y = min(near, key=lambda t: abs(t[1]["pole"] - p))
        used.add(j)
        best = x if x["centre"] <= y["centre"] else y
        diff = abs(abs(x["pole"]) / abs(y["pole"]) - 1.0)
        if any(abs(best["pole"] - k["pole"]) < max(0.002 * abs(k["pole"]), -0.5 * k["pole"].real) for k in kept):
            continue
        kept.append({**best, "sigma": math.hypot(best["spread"], diff / 2)})
    kept.sort(key=lambda d: abs(d["pole"]))
    modes = []
    # First the computational poles (constants that carry next to nothing of the response at their frequency)
    # leave the set, then every mode's constants come from the poles that are left.
    shares = _shares(f, H, kept, hi * (1 + s.margin))
    for d, sh in zip(kept, shares):
        if sh < s.min_share:
            p = d["pole"]
            modes.append(EmaMode(abs(p) / (2 * math.pi), -p.real / abs(p), complex(p), np.zeros(len(H), complex),
                                 max(d["sigma"], s.min_sigma), float(sh), d["count"], tuple(d["band"]), 0.0,
                                 f"not identified: its modal constants carry {100 * sh:.2g} % of the response at its "
                                 f"frequency (under {100 * s.min_share:g} %: a computational pole)"))
    kept = [d for d, sh in zip(kept, shares) if sh >= s.min_share]
    # Then, while some shapes depend on the lines fitted, the weakest of those poles, if weak (under
    # ``weak_share`` of the response), leaves the set: a spurious pole beside a mode spoils both, and once it is
    # gone the mode's two fits agree. A stronger pole whose shape depends on the lines stays in the fits of the
    # others (it is a mode, if not a clean one) and is reported as not identified.
    while True:
        fitted = _fit_shapes(f, H, kept, hi * (1 + s.margin))
        weak = [k for k, (_, sh, agree) in enumerate(fitted) if agree < s.shape_agreement and sh < s.weak_share]
        if not weak:
            break
        k = min(weak, key=lambda k: fitted[k][1])
        d, (A, sh, agree) = kept.pop(k), fitted[k]
        p = d["pole"]
        modes.append(EmaMode(abs(p) / (2 * math.pi), -p.real / abs(p), complex(p), A, max(d["sigma"], s.min_sigma), sh,
                             d["count"], tuple(d["band"]), agree, _shape_status(agree)))
    for d, (A, sh, agree) in zip(kept, fitted):
        p = d["pole"]
        modes.append(EmaMode(abs(p) / (2 * math.pi), -p.real / abs(p), complex(p), A, max(d["sigma"], s.min_sigma), sh,
                             d["count"], tuple(d["band"]), agree,
                             "identified" if agree >= s.shape_agreement else _shape_status(agree)))
    modes.sort(key=lambda m: m.frequency_hz)
    reports = []
    for d in bands_a + bands_b:
        mine = tuple(round(m.frequency_hz, 4) for m in modes if m.identified and d["low_hz"] <= m.frequency_hz
                     < d["high_hz"] and m.band == (d["low_hz"], d["high_hz"]))
        reports.append(EmaBand(d["grid"], d["low_hz"], d["high_hz"], tuple(d["fit_hz"]), d["order"], d["stable"], mine,
                               d["model_order"]))
    return EmaResult(tuple(modes), tuple(reports), tuple(chart), (lo, hi))
