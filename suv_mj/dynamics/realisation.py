"""Time-domain realisations of a frequency-dependent connector: a mechanical network whose own K*(ω) matches it.

A tabulated K*(ω) (:class:`~suv_mj.model.characteristics.StiffnessTable`) is fitted by a generalized Maxwell
network (:mod:`~suv_mj.dynamics.network`): a spring k∞ and a dashpot c∞ between the ends beside branches, each a
spring k_j (and a share ρ_j of the branch's damping) from end b to an internal node that hangs from end a on an
inerter m_j and a damper. Branch j's dynamic stiffness, node mass included, is

    K_j(s) = k_j (ττ_m s² + (1 − ρ)τ s)(1 + ρτ s) / (ττ_m s² + τ s + 1),     c_j = k_j τ, m_j = k_j τ τ_m,

a Maxwell element k_j·sτ/(1 + sτ) for τ_m → 0, ρ = 0 (Prony series, e.g. Park & Schapery 1999), a resonant
branch (a fluid column) for larger τ_m. A massless node cannot be integrated by MuJoCo, so every node keeps a mass
whose fastest eigenvalue is ``node_rate``/dt (|λ|·dt = 1 by default, well inside RK4's stability region): τ_m ≥
dt/node_rate and ττ_m ≥ (dt/node_rate)². The fit includes that mass; what is fitted is what MuJoCo integrates.

The fit: nonnegative least squares (Lawson–Hanson, ``scipy.optimize.nnls``) of the relative error on log-spaced
branches (Maxwell τ, and resonances ω₀, Q) of growing density, then a bounded least-squares refinement of the
branches it keeps (``scipy.optimize.least_squares``, reweighted towards the largest error). It is accepted when
|K*| is within ``magnitude_tolerance`` and δ within ``loss_angle_tolerance`` at every point of the band; otherwise
:class:`RealisationError` says by how much and where, in one line.

The parametric hydromount needs no fit: :func:`hydromount_network` is its own network, fluid mass and all.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .network import Link, Network, Node
from ..model.hydromount import Hydromount

__all__ = ["Realisation", "RealisationError", "fit_network", "hydromount_network", "realise", "realisations",
           "timestep_of"]

#: Frequencies per decade at which a fit is made (besides the table's own rows), and at which it is judged.
POINTS_PER_DECADE = 60
CHECK_POINTS_PER_DECADE = 400
#: Branch densities tried in turn (branches per decade), and the resonance qualities of each grid.
DENSITIES = (1, 2, 3, 4, 6)
QUALITIES = (0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0, 5.6, 8.0)
#: At most this many branches are refined (and realised); a denser fit keeps its NNLS values.
MAX_REFINED = 14
#: The sharpest branch the refinement may make (a resonance's quality Q = √(τ_m/τ)): one the fitting grid resolves.
MAX_QUALITY = 10.0


class RealisationError(ValueError):
    """No network of the family matches the characteristic within the tolerance."""


@dataclass(frozen=True, eq=False)
class Realisation:
    """A network fitted to a characteristic, with the error it achieves over the band.

    Attributes
    ----------
    network : Network; band : (f_lo, f_hi) Hz; timestep : s, the step it was made for (its nodes' |λ|·dt ≤
    ``node_rate``); magnitude_error : max | |K_net|/|K| − 1 | over the band; loss_angle_error : max |δ_net − δ|, deg;
    worst_frequency : Hz, where the larger of the two (relative to its tolerance) is; seconds : the fit's wall time.
    """

    network: Network
    band: tuple[float, float]
    timestep: float
    magnitude_error: float
    loss_angle_error: float
    worst_frequency: float
    seconds: float

    @property
    def branches(self) -> int:
        """Internal nodes per connector instance."""
        return len(self.network.nodes)

    def to_dict(self) -> dict:
        """JSON-ready: the errors, the band, the step and the network."""
        return {"band_hz": list(self.band), "timestep_s": self.timestep, "branches": self.branches,
                "magnitude_error": self.magnitude_error, "loss_angle_error_deg": self.loss_angle_error,
                "worst_frequency_hz": self.worst_frequency, "seconds": self.seconds,
                "network": self.network.to_dict()}

    def table(self) -> str:
        """One line: the fit's error and size."""
        lo, hi = self.band
        return (f"{self.branches} internal nodes, {lo:.3g}–{hi:.3g} Hz: |K*| within "
                f"{100 * self.magnitude_error:.2f} %, δ within {self.loss_angle_error:.2f}° "
                f"(worst at {self.worst_frequency:.3g} Hz)")


def _branches(s: np.ndarray, tau, tm, rho) -> np.ndarray:
    """K_j(s)/k_j of the module docstring: one column per branch."""
    s = s[:, None]
    return (tau * tm * s * s + (1 - rho) * tau * s) * (1 + rho * tau * s) / (tau * tm * s * s + tau * s + 1)


def _branch_derivatives(s: np.ndarray, tau, tm, rho):
    s = s[:, None]
    n1, n2, d = tau * tm * s * s + (1 - rho) * tau * s, 1 + rho * tau * s, tau * tm * s * s + tau * s + 1
    phi = n1 * n2 / d
    out = []
    for dn1, dn2, dd in ((tm * s * s + (1 - rho) * s, rho * s, tm * s * s + s), (tau * s * s, 0.0, tau * s * s),
                         (-tau * s, tau * s, 0.0)):
        out.append((dn1 * n2 + n1 * dn2) / d - phi * dd / d)
    return phi, out


def _errors(k_fit: np.ndarray, k_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.abs(np.abs(k_fit) / np.abs(k_ref) - 1.0), np.abs(np.degrees(np.angle(k_fit / k_ref)))


def _grid(w_lo: float, w_hi: float, density: int, tmin: float):
    """(τ, τ_m) of the branches of one density: Maxwell branches from a decade below the band to a decade above
    (capped by the node rate), resonances from an octave below to an octave above."""
    top = min(10 * w_hi, 1 / tmin)
    n = max(2, int(round(density * math.log10(top / (w_lo / 10)))) + 1)
    tau = 1 / np.geomspace(w_lo / 10, top, n)
    tau, tm = list(tau[tau >= tmin]), [tmin] * int(np.sum(tau >= tmin))
    top = min(2 * w_hi, 1 / tmin)
    n = max(2, int(round(density * math.log10(top / (w_lo / 2)))) + 1)
    for w0 in np.geomspace(w_lo / 2, top, n):
        for q in QUALITIES:
            if q / w0 >= tmin and 1 / (q * w0) * q / w0 >= tmin**2:
                tau.append(1 / (q * w0))
                tm.append(q / w0)
    return np.array(tau), np.array(tm)


def _nnls(s, k_ref, tau, tm):
    from scipy.optimize import nnls

    B = np.hstack([np.ones((len(s), 1)), s[:, None], _branches(s, tau, tm, 0.0)])
    B = B / np.abs(k_ref)[:, None]
    A = np.vstack([B.real, B.imag])
    scale = np.linalg.norm(A, axis=0)
    target = k_ref / np.abs(k_ref)
    x, _ = nnls(A / scale, np.concatenate([target.real, target.imag]), maxiter=20 * A.shape[1])
    return x / scale


class _Family:
    """The fitted family's parameters as one bounded vector (k's scaled, time constants as logs above the node
    limits), its K*(s) and its Jacobian."""

    def __init__(self, s, tmin, kscale):
        self.s, self.tmin, self.kscale = s, tmin, kscale

    def unpack(self, p, n):
        k = p[2:2 + n] * self.kscale
        tm = self.tmin * np.exp(p[2 + n:2 + 2 * n])
        tau = self.tmin**2 * np.exp(p[2 + 2 * n:2 + 3 * n]) / tm
        rho = p[2 + 3 * n:]
        w_hi = abs(self.s[-1])
        return p[0] * self.kscale, p[1] * self.kscale / w_hi, k, tau, tm, rho

    def pack(self, k_inf, c_inf, k, tau, tm, rho):
        w_hi = abs(self.s[-1])
        u = np.maximum(np.log(tm / self.tmin), 0.0)
        v = np.maximum(np.log(tau * tm / self.tmin**2), 0.0)
        return np.concatenate([[k_inf / self.kscale, c_inf * w_hi / self.kscale], k / self.kscale, u, v, rho])

    def value(self, p, n):
        k_inf, c_inf, k, tau, tm, rho = self.unpack(p, n)
        return k_inf + c_inf * self.s + _branches(self.s, tau, tm, rho) @ k

    def sharpness(self, p, n):
        """A penalty per branch on ln Q beyond ln :data:`MAX_QUALITY` (ln Q = u − v/2)."""
        return np.maximum(0.0, p[2 + n:2 + 2 * n] - 0.5 * p[2 + 2 * n:2 + 3 * n] - math.log(MAX_QUALITY))

    def sharpness_jacobian(self, p, n):
        active = (self.sharpness(p, n) > 0).astype(float)
        J = np.zeros((n, len(p)))
        J[np.arange(n), 2 + n + np.arange(n)] = active
        J[np.arange(n), 2 + 2 * n + np.arange(n)] = -0.5 * active
        return J

    def jacobian(self, p, n):
        k_inf, c_inf, k, tau, tm, rho = self.unpack(p, n)
        phi, (d_tau, d_tm, d_rho) = _branch_derivatives(self.s, tau, tm, rho)
        w_hi = abs(self.s[-1])
        # τ_m = tmin·e^u, τ = tmin²·e^v/τ_m: ∂τ/∂u = −τ, ∂τ/∂v = τ, ∂τ_m/∂u = τ_m
        return np.hstack([np.full((len(self.s), 1), self.kscale + 0j), self.s[:, None] * self.kscale / w_hi,
                          phi * self.kscale, (d_tm * tm - d_tau * tau) * k, d_tau * tau * k, d_rho * k])


def _refine(family: _Family, k_ref, p, n, rounds: int = 3):
    from scipy.optimize import least_squares

    lb = np.zeros(len(p))
    ub = np.concatenate([np.full(2 + 3 * n, np.inf), np.ones(n)])
    weights = np.ones(len(k_ref))
    mag = np.abs(k_ref)
    for _ in range(rounds):
        w = weights / mag

        def residual(q):
            e = (family.value(q, n) - k_ref) * w
            return np.concatenate([e.real, e.imag, family.sharpness(q, n)])

        def jac(q):
            J = family.jacobian(q, n) * w[:, None]
            return np.vstack([J.real, J.imag, family.sharpness_jacobian(q, n)])

        p = least_squares(residual, np.clip(p, lb, ub), jac=jac, bounds=(lb, ub), method="trf", max_nfev=60).x
        e = np.abs(family.value(p, n) - k_ref) / mag
        weights = weights * np.sqrt(e / e.mean())  # Lawson's reweighting: towards the smallest largest error
        weights /= weights.mean()
    return p


def _network(k_inf, c_inf, k, tau, tm, rho) -> Network:
    nodes, links = [], [Link(0, 1, float(k_inf), float(c_inf))]
    for j, (kj, tj, mj, rj) in enumerate(zip(k, tau, tm, rho)):
        nodes.append(Node(parent=0, inertance=float(kj * tj * mj), damping=float((1 - rj) * kj * tj)))
        links.append(Link(2 + j, 1, float(kj), float(rj * kj * tj)))
    return Network(tuple(nodes), tuple(links))


def fit_network(characteristic, timestep: float, *, band: tuple[float, float] | None = None,
                magnitude_tolerance: float = 0.02, loss_angle_tolerance: float = 1.0,
                node_rate: float = 1.0) -> Realisation:
    """Fit a network (module docstring) to ``characteristic`` over ``band``.

    Parameters
    ----------
    characteristic : StiffnessTable or any object with ``complex_stiffness(frequency_hz)`` (N/m)
        The dynamic stiffness to realise.
    timestep : float
        The MuJoCo step (s) the network will be integrated with: it sets the node masses.
    band : (f_lo, f_hi), optional
        Hz; default the table's band (required for a characteristic without one).
    magnitude_tolerance, loss_angle_tolerance : float
        Accepted error: relative in |K*| (0.02 = 2 %) and in degrees of loss angle.
    node_rate : float
        Each node's fastest |λ|·dt (1: RK4 integrates it accurately; RK4 is stable to 2.8).

    Raises
    ------
    RealisationError
        When no fit is within the tolerance, with the best error and where it is.
    """
    started = time.perf_counter()
    if band is None:
        if not hasattr(characteristic, "band"):
            raise ValueError("band: required for a characteristic without a band of its own")
        band = characteristic.band
    lo, hi = float(band[0]), float(band[1])
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"band: {band} must be two increasing positive frequencies (Hz)")
    if not (timestep > 0 and math.isfinite(timestep)):
        raise ValueError(f"timestep: {timestep} s must be positive")
    f = np.geomspace(lo, hi, max(20, int(POINTS_PER_DECADE * math.log10(hi / lo)) + 1))
    rows = getattr(characteristic, "frequency", None)
    if rows is not None:
        f = np.union1d(f, rows[(rows >= lo) & (rows <= hi)])
    k_ref = np.asarray(characteristic.complex_stiffness(f), dtype=complex)
    if np.any(k_ref.imag < -1e-12 * np.abs(k_ref)):
        i = int(np.argmax(k_ref.imag < 0))
        raise RealisationError(f"loss_angle: negative at {f[i]:.4g} Hz (a passive mount dissipates: 0–180°)")
    s = 2j * np.pi * f
    f_check = np.union1d(np.geomspace(lo, hi, int(CHECK_POINTS_PER_DECADE * math.log10(hi / lo)) + 2), f)
    s_check, k_check = 2j * np.pi * f_check, np.asarray(characteristic.complex_stiffness(f_check), dtype=complex)
    tmin = timestep / node_rate
    if tmin * 2 * np.pi * lo > 1.0:
        raise RealisationError(f"timestep: {timestep:.4g} s is too coarse for the band from {lo:.4g} Hz: a node "
                               f"integrable at that step is slower than the band (dt ≤ "
                               f"{node_rate / (2 * np.pi * lo):.3g} s needed)")
    best, stalled = None, 0
    for density in DENSITIES:
        tau, tm = _grid(2 * np.pi * lo, 2 * np.pi * hi, density, tmin)
        x = _nnls(s, k_ref, tau, tm)
        keep = np.flatnonzero(x[2:] > 1e-9 * max(x[2:].max(initial=0.0), x[0]))
        params = (x[0], x[1], x[2:][keep], tau[keep], tm[keep], np.zeros(len(keep)))
        if len(keep) <= MAX_REFINED:
            family = _Family(s, tmin, max(x[0], x[2:].max(initial=0.0), 1e-30))
            p = _refine(family, k_ref, family.pack(*params), len(keep))
            params = family.unpack(p, len(keep))
        k_fit = params[0] + params[1] * s_check + _branches(s_check, *params[3:]) @ params[2]
        e_mag, e_deg = _errors(k_fit, k_check)
        score = max(e_mag.max() / magnitude_tolerance, e_deg.max() / loss_angle_tolerance)
        stalled = stalled + 1 if best is not None and score > 0.9 * best[0] else 0
        if best is None or score < best[0]:
            best = (score, params, e_mag, e_deg)
        if score <= 0.5 or (stalled == 2 and best[0] > 1.0):  # within half the tolerance: a denser grid would
            break  # only add nodes; or two denser grids that gained nothing: a third will not either
    score, params, e_mag, e_deg = best
    worst = f_check[int(np.argmax(np.maximum(e_mag / magnitude_tolerance, e_deg / loss_angle_tolerance)))]
    if score > 1.0:
        raise RealisationError(
            f"no spring–damper–inerter network matches it within {100 * magnitude_tolerance:g} % and "
            f"{loss_angle_tolerance:g}° over {lo:.4g}–{hi:.4g} Hz (best: {100 * e_mag.max():.2f} % in |K*|, "
            f"{e_deg.max():.2f}° in δ, worst at {worst:.4g} Hz): {_diagnosis(f_check, k_check, worst)}")
    network = _network(*params)
    return Realisation(network, (lo, hi), float(timestep), float(e_mag.max()), float(e_deg.max()), float(worst),
                       time.perf_counter() - started)


def _bode_loss_angle(f: np.ndarray, k: np.ndarray) -> np.ndarray:
    """The loss angle (deg) that |K*| implies for a causal, minimum-phase stiffness, by Bode's gain–phase integral
    δ(u₀) = (1/π) ∫ (d ln|K*|/du) ln coth(|u − u₀|/2) du, u = ln f, over the band only (midpoint rule)."""
    u, a = np.log(f), np.log(np.abs(k))
    mid, du = 0.5 * (u[1:] + u[:-1]), np.diff(u)
    slope = np.diff(a) / du
    weight = np.log(1.0 / np.tanh(np.abs(mid[None, :] - u[:, None]) / 2))
    return np.degrees(weight @ (slope * du) / np.pi)


def _diagnosis(f: np.ndarray, k_ref: np.ndarray, worst: float) -> str:
    """Why a characteristic may not be realisable, in words: its loss angle against the one its |K*| implies
    (away from the band's ends, where the truncated integral is biased), or rows too coarse near the worst point."""
    implied, delta = _bode_loss_angle(f, k_ref), np.degrees(np.angle(k_ref))
    u = np.log(f)
    inner = (u > u[0] + 0.15 * (u[-1] - u[0])) & (u < u[-1] - 0.15 * (u[-1] - u[0]))
    gap = np.where(inner, np.abs(implied - delta), 0.0)
    i = int(np.argmax(gap))
    if gap[i] > 5.0:
        return (f"a causal mount's loss angle follows its |K*| (Bode's gain–phase relation): at {f[i]:.4g} Hz its "
                f"|K*| implies about {implied[i]:.0f}°, the table gives {delta[i]:.1f}°; check the table")
    return (f"near {worst:.4g} Hz the rows may be too coarse for the table's interpolation to follow a sharp "
            "feature; give more rows there, or narrow the band")


def hydromount_network(mount: Hydromount) -> Network:
    """The hydromount's own network (:mod:`~suv_mj.model.hydromount`): rubber k_r, c_r between the ends; the track
    node (fluid mass m_t as inerter, c_t) on end a; the decoupler node (m_d, c_d, k_d) on the track node when open;
    the chamber spring k₁ from the fluid node to end b and the bellows k₂ from it to end a."""
    nodes = [Node(parent=0, inertance=mount.fluid_mass, damping=mount.track_damping)]
    if mount.decoupler_open:
        nodes.append(Node(parent=2, inertance=mount.decoupler_mass, damping=mount.decoupler_damping,
                          stiffness=mount.decoupler_stiffness))
    fluid = 1 + len(nodes)
    links = [Link(0, 1, mount.rubber_stiffness, mount.rubber_damping), Link(fluid, 1, mount.chamber_stiffness)]
    if mount.bellows_stiffness > 0:
        links.append(Link(0, fluid, mount.bellows_stiffness))
    return Network(tuple(nodes), tuple(links))


def realise(characteristic, timestep: float, *, stability_limit: float = 0.8 * 2.8, **kwargs) -> Realisation:
    """The realisation MuJoCo integrates: a hydromount's own network (its error against its transfer function
    measured the same way, 0 to rounding), anything else fitted by :func:`fit_network`.

    Parameters
    ----------
    characteristic : Hydromount, StiffnessTable or any object with ``complex_stiffness``
        The connector's dynamic stiffness.
    timestep : float
        The MuJoCo step (s).
    stability_limit : float
        The largest |λ|·dt a hydromount's own nodes may have (default RK4's 2.8 with the 20 % margin of
        :data:`suv_mj.dynamics.simulate.STABLE_STEP`): a faster decoupler is refused with the step it needs.
    **kwargs
        For :func:`fit_network` (``band``, the tolerances, ``node_rate``); ``band`` for a hydromount's report
        (default 1–200 Hz).

    Raises
    ------
    RealisationError
        A table no network matches, or a hydromount whose nodes are too fast for ``timestep``.
    """
    if not isinstance(characteristic, Hydromount):
        return fit_network(characteristic, timestep, **kwargs)
    started = time.perf_counter()
    net = hydromount_network(characteristic)
    fastest = float(np.abs(net.node_eigenvalues()).max())
    if fastest * timestep > stability_limit:
        raise RealisationError(f"timestep: the hydromount's fluid nodes have |λ| = {fastest:.4g} rad/s, |λ|·dt = "
                               f"{fastest * timestep:.3g} > {stability_limit:.3g}; they need dt ≤ "
                               f"{1e3 * stability_limit / fastest:.3g} ms")
    lo, hi = kwargs.get("band", (1.0, 200.0))
    f = np.geomspace(lo, hi, max(20, int(CHECK_POINTS_PER_DECADE * math.log10(hi / lo)) + 1))
    e_mag, e_deg = _errors(net.complex_stiffness(f), characteristic.complex_stiffness(f))
    i = int(np.argmax(np.maximum(e_mag, e_deg)))
    return Realisation(net, (lo, hi), float(timestep), float(e_mag.max()), float(e_deg.max()), float(f[i]),
                       time.perf_counter() - started)


#: Realisations already made, by what they realise (law, band, step): a command asks for its model's several times.
_MADE: dict[tuple, Realisation] = {}


def timestep_of(model) -> float:
    """The model's time step (s), 1/(excitation frequency × steps per period): what its realisations are made for."""
    return 1.0 / (model.excitation.frequency * model.solver.steps_per_period)


def _law_key(characteristic) -> tuple:
    law = characteristic.law
    if isinstance(law, Hydromount):
        return ("hydromount", *(getattr(law, f) for f in law.__dataclass_fields__))
    return ("table", law.frequency.tobytes(), law.magnitude.tobytes(), law.loss_angle.tobytes(), law.outside)


def realisations(model) -> dict[str, Realisation]:
    """The realisation of each frequency-dependent connector group of ``model`` (a table's fitted network, a
    hydromount's own), made at the model's time step (:func:`timestep_of`) over the group's declared band, each
    made once per law, band and step.

    Raises
    ------
    suv_mj.model.ModelError
        One line naming the group's key when no network meets 2 % in |K*| and 1° in δ over the band, or when a
        hydromount's nodes are too fast for the step.
    """
    from ..model import ModelError

    dt = timestep_of(model)
    out = {}
    for c in model.characterised:
        ch = c.characteristic
        if not ch.frequency_dependent:
            continue
        key = (_law_key(ch), ch.band, dt)
        if key not in _MADE:
            import scipy.optimize  # noqa: F401  (loaded first: the limit below applies to loaded libraries only)
            from threadpoolctl import threadpool_limits

            try:
                # the fit's matrices are small: BLAS threads on a busy machine only wait for each other (10× slower)
                with threadpool_limits(1, user_api="blas"):
                    _MADE[key] = realise(ch.law, dt, band=ch.band)
            except RealisationError as exc:
                raise ModelError(f"{model.source}: {c.key}.{ch.table}: {exc}") from None
            if len(_MADE) > 256:
                _MADE.pop(next(iter(_MADE)))
        out[c.key] = _MADE[key]
    return out
