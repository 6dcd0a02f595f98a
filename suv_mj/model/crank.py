"""The slider-crank's exact kinematics and the engine's wrench on the powertrain: gas torque, inertia torque,
shaking forces and moments, against crank angle and as complex amplitudes per engine order.

One cylinder (crank radius r, rod l, λ = r/l, angle θ from its TDC): the piston stands x(θ) = r cos θ +
√(l² − r² sin² θ) from the crank axis along its bore. Its gas force −(p − p_cc)·A along the bore gives the crank the
torque T_g = −(p − p_cc)·A·dx/dθ (virtual work), and its reciprocating mass, accelerated by ẍ = x''(θ)ω² + x'(θ)α,
the inertia torque T_i = −m_rec·ẍ·dx/dθ. Eq. 5's approximation (``exact=False``) keeps the first power of λ:
x' ≈ −r(sin θ + (λ/2) sin 2θ), x'' ≈ −r(cos θ + λ cos 2θ), so that a constant P gives eq. 5's torque
P A r (sin θ + (r/2l) sin 2θ) and the textbook shaking force m r ω² (cos θ + λ cos 2θ).

The reaction on the powertrain (the block with everything on it, a rigid body in the model), at the crank axis
centre O, in the powertrain frame (global at rest):

- force: the inertia forces of the moving masses, −m_rec·ẍ·e_c,i per cylinder and m_u·r·(ω² u_i − α e_a × u_i)
  per throw (u_i the pin's direction, m_u the rotating mass the counterweights leave), less the balance shafts'
  share of their order; the gas force nets to zero on the block (head and main bearings);
- moment: the rocking couples Σ z_i e_a × F_i of those forces at their stations z_i along the crank, less the
  balancers' share, and about the crank axis −(T_g + T_i − T̄)·e_a: the crank train's torque, less the steady load
  T̄ (friction and accessories, taken as the cycle's mean gas torque, so that the idle holds its speed), acts on the
  crank and its reaction on the block. This is −J·α of the crank train, whatever its inertia J. The gas part is
  scaled by ``gas_share`` (the paper's 1 %; 1 by default).

Sign against the paper: eq. 6 applies +M_t to the powertrain pitch; the reaction on the block is −M_t about the
sense the crank turns. With the crank turning about −y (``crank_axis`` (0, −1, 0)) the two are the same drive; for
the level of a single order the sign is immaterial, for several orders and forces together it is not.

Harmonics: θ = ωt at a steady speed ω, and every quantity w is periodic over 720°:
w(θ) = w̄ + Σ_k Re(ŵ_k e^{i k θ/2}), k = 1, 2, … (engine order k/2, frequency (k/2)·ω/2π). ŵ_k is the peak
complex amplitude in the convention of :func:`suv_mj.dynamics.spectrum.harmonic`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .engine import CYCLE, EngineSpec

__all__ = ["CYCLE_SAMPLES", "EngineOrders", "EngineWrench", "Eq6Comparison", "cycle_angles", "engine_orders",
           "engine_wrench", "eq6_comparison", "gas_torque", "inline_engine", "mean_gas_torque", "piston_motion"]

#: Samples of the 720° cycle the harmonics are computed from (0.18°): the aliasing of a tabulated or Wiebe
#: pressure curve's high harmonics into the orders kept (≤ 24) stays below 1e-6 of the torque.
CYCLE_SAMPLES = 4096


def piston_motion(theta, crank_radius: float, rod_length: float, exact: bool = True):
    """(x, dx/dθ, d²x/dθ²) of the piston against its angle θ from TDC (rad): m, m/rad, m/rad².

    ``exact``: x = r cos θ + √(l² − r² sin² θ); otherwise eq. 5's first-order form in λ = r/l (module docstring).
    """
    th = np.asarray(theta, dtype=float)
    r, rod = crank_radius, rod_length
    s, c = np.sin(th), np.cos(th)
    if not exact:
        lam = r / rod
        return (rod - r * lam / 4 + r * (c + lam / 4 * np.cos(2 * th)), -r * (s + lam / 2 * np.sin(2 * th)),
                -r * (c + lam * np.cos(2 * th)))
    root = np.sqrt(rod**2 - (r * s) ** 2)
    x = r * c + root
    dx = -r * s - r**2 * s * c / root
    ddx = -r * c - r**2 * np.cos(2 * th) / root - r**4 * (s * c) ** 2 / root**3
    return x, dx, ddx


@dataclass(frozen=True, eq=False)
class EngineWrench:
    """The engine's wrench on the powertrain at each crank angle (module docstring); powertrain frame, SI.

    Attributes
    ----------
    angle : (n,) rad, the crank angle θ. centre : (3,) m, the point O the moments are taken about.
    force : (n, 3) N, the whole force on the powertrain. moment : (n, 3) N·m, the whole moment about O.
    gas_torque : (n,) N·m, Σ T_g on the crank (about e_a; the whole of it, before ``gas_share``).
    inertia_torque : (n,) N·m, Σ T_i on the crank.
    shaking_force : (n, 3) N, the masses' inertia forces before the balancers. rocking_moment : (n, 3) N·m, their
    couples about O before the balancers. load_torque : N·m, the steady T̄.
    """

    angle: np.ndarray
    centre: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    gas_torque: np.ndarray
    inertia_torque: np.ndarray
    shaking_force: np.ndarray
    rocking_moment: np.ndarray
    load_torque: float

    def moment_about(self, point) -> np.ndarray:
        """(n, 3) N·m, the moment about ``point`` (e.g. the powertrain's mass centre): M_O + (O − point) × F."""
        return self.moment + np.cross(self.centre - np.asarray(point, dtype=float), self.force)


def _masses(spec: EngineSpec, theta, omega, alpha, exact: bool):
    """The moving masses at crank angles θ (n,): (shaking force (n, 3), rocking moment (n, 3), inertia torque (n,))."""
    ea, ec, et = spec.frame
    th = np.asarray(theta, dtype=float)[:, None] - spec.firing_angles[None, :]  # each cylinder's own angle
    _, dx, ddx = piston_motion(th, spec.crank_radius, spec.rod_length, exact)
    w = np.broadcast_to(np.asarray(omega, dtype=float), th.shape[:1])[:, None]
    a = np.broadcast_to(np.asarray(alpha, dtype=float), th.shape[:1])[:, None]
    acc = ddx * w**2 + dx * a  # ẍ along each bore
    beta = np.asarray(spec.bank_angles)[None, :]
    bore = np.cos(beta)[..., None] * ec + np.sin(beta)[..., None] * et  # (1, c, 3)
    pin = th + beta
    u = np.cos(pin)[..., None] * ec + np.sin(pin)[..., None] * et  # crank pin directions (n, c, 3)
    tangent = np.cross(ea, u)
    mu = spec.unbalanced_rotating_mass * spec.crank_radius
    f = -spec.reciprocating_mass * acc[..., None] * bore + mu * (w[..., None] ** 2 * u - a[..., None] * tangent)
    z = np.asarray(spec.cylinder_positions)[None, :, None] * ea
    rocking = np.cross(z, f).sum(axis=1)
    t_inertia = (-spec.reciprocating_mass * acc * dx).sum(axis=1)
    return f.sum(axis=1), rocking, t_inertia


def gas_torque(spec: EngineSpec, pressure, theta, exact: bool = True) -> np.ndarray:
    """N·m, Σ T_g = Σ −(p_i − p_cc)·A·dx_i/dθ on the crank at crank angles ``theta`` (``pressure`` as
    :func:`engine_wrench`), with each cylinder's ``pressure_scale`` and ``phase_offset``."""
    th = np.atleast_1d(np.asarray(theta, dtype=float))[:, None] - spec.firing_angles[None, :]
    dx = piston_motion(th, spec.crank_radius, spec.rod_length, exact)[1]
    p = np.asarray(pressure(th - np.asarray(spec.phase_offset)[None, :]), dtype=float)
    gauge = np.asarray(spec.pressure_scale)[None, :] * (p - spec.crankcase_pressure)
    return (-gauge * spec.piston_area * dx).sum(axis=1)


def cycle_angles(samples: int = CYCLE_SAMPLES) -> np.ndarray:
    """(samples,) rad: one 720° cycle sampled evenly from θ = 0 (the last point one step short of 720°)."""
    return np.arange(samples) * (CYCLE / samples)


def _harmonics(values: np.ndarray, orders: np.ndarray) -> np.ndarray:
    """Complex amplitudes ŵ_k (k = 2·order) of samples over one cycle (axis 0): 2/N·Σ w e^{−ikθ/2}."""
    spectrum = np.fft.rfft(values, axis=0) * (2.0 / values.shape[0])
    return spectrum[np.rint(2 * orders).astype(int)]


def mean_gas_torque(spec: EngineSpec, pressure, exact: bool = True) -> float:
    """N·m, the cycle's mean gas torque Σ T̄_g (= the net indicated work of all cylinders / 4π): the idle's load."""
    return float(np.mean(gas_torque(spec, pressure, cycle_angles(), exact)))


def _balancer_wrench(spec: EngineSpec, theta, omega, exact: bool):
    """(force, moment about O) of the balance shafts at ``theta`` (n, 3 each): −share of their order's harmonic."""
    th = np.asarray(theta, dtype=float)
    force, moment = np.zeros((th.size, 3)), np.zeros((th.size, 3))
    if not spec.balance_shafts:
        return force, moment
    cyc = cycle_angles()
    f_unit, m_unit, _ = _masses(spec, cyc, 1.0, 0.0, exact)  # at unit speed: inertia forces scale with ω²
    w2 = np.broadcast_to(np.asarray(omega, dtype=float) ** 2, th.shape)[:, None]
    centre = np.asarray(spec.crank_centre)
    for shaft in spec.balance_shafts:
        k = np.array([shaft.order])
        phase = np.exp(1j * shaft.order * th)[:, None]  # e^{ikθ/2}, k = 2·order
        fb = -shaft.share * w2 * np.real(_harmonics(f_unit, k)[0] * phase)
        mb = -shaft.share * w2 * np.real(_harmonics(m_unit, k)[0] * phase)
        if shaft.position is not None:
            mb = mb + np.cross(np.asarray(shaft.position) - centre, fb)
        force += fb
        moment += mb
    return force, moment


def engine_wrench(spec: EngineSpec, pressure, theta, omega, alpha=0.0, *, exact: bool = True,
                  load_torque: float | None = None) -> EngineWrench:
    """The engine's wrench on the powertrain at crank angles ``theta`` (module docstring).

    Parameters
    ----------
    spec : EngineSpec
    pressure : callable
        Cylinder pressure (Pa, absolute) of the crank angle after firing TDC (a
        :class:`~suv_mj.model.combustion.PressureCurve`), the same curve for every cylinder before its
        ``pressure_scale`` and ``phase_offset``.
    theta, omega, alpha : array or float
        Crank angle (rad), speed (rad/s) and angular acceleration (rad/s²): scalars or arrays of ``theta``'s length.
        The balance shafts follow ω² and neglect α.
    exact : bool
        The exact slider-crank (default) or eq. 5's first-order approximation.
    load_torque : float, optional
        N·m, the steady load T̄; default the cycle's mean gas torque (:func:`mean_gas_torque`).
    """
    th = np.atleast_1d(np.asarray(theta, dtype=float))
    shaking, rocking, t_inertia = _masses(spec, th, omega, alpha, exact)
    t_gas = gas_torque(spec, pressure, th, exact)
    load = mean_gas_torque(spec, pressure, exact) if load_torque is None else float(load_torque)
    fb, mb = _balancer_wrench(spec, th, omega, exact)
    ea = np.asarray(spec.crank_axis)
    moment = rocking + mb - (spec.gas_share * (t_gas - load) + t_inertia)[:, None] * ea
    return EngineWrench(th, np.asarray(spec.crank_centre), shaking + fb, moment, t_gas, t_inertia, shaking, rocking,
                        load)


@dataclass(frozen=True, eq=False)
class EngineOrders:
    """The engine's wrench as complex amplitudes per engine order at a steady speed (module docstring).

    Attributes
    ----------
    order : (K,) engine orders (0.5, 1, 1.5, …). speed : rad/s, the crank speed ω. centre : (3,) m, O.
    force : (K, 3) complex N. moment : (K, 3) complex N·m about O. gas_torque, inertia_torque : (K,) complex N·m
    on the crank.
    """

    order: np.ndarray
    speed: float
    centre: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    gas_torque: np.ndarray
    inertia_torque: np.ndarray

    @property
    def frequency_hz(self) -> np.ndarray:
        """(K,) Hz: order × ω/2π."""
        return self.order * self.speed / (2 * math.pi)

    def moment_about(self, point) -> np.ndarray:
        """(K, 3) complex N·m about ``point``: M̂_O + (O − point) × F̂."""
        return self.moment + np.cross(self.centre - np.asarray(point, dtype=float), self.force)

    def at(self, order: float) -> int:
        """Index of ``order`` in :attr:`order` (KeyError if it is not there)."""
        hit = np.flatnonzero(np.isclose(self.order, order, rtol=0, atol=1e-9))
        if not hit.size:
            raise KeyError(f"order {order:g} is not among {self.order.tolist()}")
        return int(hit[0])


def engine_orders(spec: EngineSpec, pressure, speed: float, *, max_order: float = 12.0, exact: bool = True,
                  samples: int = CYCLE_SAMPLES) -> EngineOrders:
    """The wrench's complex amplitudes for the engine orders 0.5, 1, …, ``max_order`` at the steady ``speed``
    (rad/s), from ``samples`` points of one cycle (no leakage: the cycle is the wrench's period)."""
    orders = np.arange(1, int(round(2 * max_order)) + 1) / 2.0
    if 2 * orders[-1] >= samples // 2:
        raise ValueError(f"max_order: {max_order:g} needs more than {samples} samples a cycle")
    theta = cycle_angles(samples)
    w = engine_wrench(spec, pressure, theta, speed, 0.0, exact=exact)
    return EngineOrders(orders, float(speed), w.centre, _harmonics(w.force, orders), _harmonics(w.moment, orders),
                        _harmonics(w.gas_torque, orders), _harmonics(w.inertia_torque, orders))


def inline_engine(cylinders: int, firing_order, piston_area: float, crank_radius: float, rod_length: float, *,
                  pitch: float = 0.0, crank_centre=(0.0, 0.0, 0.0), crank_axis=(0.0, 1.0, 0.0),
                  cylinder_axis=(0.0, 0.0, 1.0), **kwargs) -> EngineSpec:
    """An inline engine with even firing and its cylinders ``pitch`` (m) apart, centred on the crank axis centre;
    ``kwargs`` go to :class:`~suv_mj.model.engine.EngineSpec` (masses, balance shafts, variation)."""
    positions = (np.arange(cylinders) - (cylinders - 1) / 2.0) * pitch
    return EngineSpec(cylinders, tuple(firing_order), piston_area, crank_radius, rod_length, tuple(positions),
                      crank_centre, crank_axis, cylinder_axis, **kwargs)


@dataclass(frozen=True)
class Eq6Comparison:
    """The paper's eq. 6 beside the computed second order of the four-cylinder gas torque (N·m, peak).

    ``eq6`` 2PAr²/l; ``approximate`` with eq. 5's kinematics (equal to eq. 6); ``exact`` with the exact slider-
    crank; ``difference_db`` 20·log10(exact/eq6); ``fourth_order`` the exact kinematics' 4th order, which eq. 6
    leaves out.
    """

    eq6: float
    approximate: float
    exact: float
    difference_db: float
    fourth_order: float

    def to_dict(self) -> dict:
        return {"eq6_nm": self.eq6, "approximate_nm": self.approximate, "exact_nm": self.exact,
                "difference_db": self.difference_db, "fourth_order_nm": self.fourth_order}


def eq6_comparison(pressure: float, piston_area: float, crank_radius: float, rod_length: float) -> Eq6Comparison:
    """Eq. 6 (the paper's four cylinders in two pairs 180° apart, firing 1-3-4-2, under the constant pressure
    difference ``pressure``) against the second order of the summed gas torque, approximate and exact kinematics."""
    spec = inline_engine(4, (1, 3, 4, 2), piston_area, crank_radius, rod_length, crankcase_pressure=0.0)
    curve = _constant(pressure)
    amp = {}
    for exact in (False, True):
        o = engine_orders(spec, curve, 1.0, max_order=4, exact=exact)
        amp[exact] = (abs(o.gas_torque[o.at(2)]), abs(o.gas_torque[o.at(4)]))
    eq6 = 2.0 * pressure * piston_area * crank_radius**2 / rod_length
    return Eq6Comparison(eq6, amp[False][0], amp[True][0], 20 * math.log10(amp[True][0] / eq6), amp[True][1])


def _constant(pressure: float):
    p = float(pressure)
    return lambda angle: np.full(np.shape(angle), p)
