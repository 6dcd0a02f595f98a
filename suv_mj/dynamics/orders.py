"""The drive at an order: a model's excitation as complex generalised forces per engine order at an engine speed,
the one function every seat level, steady state and study reads (:func:`order_drive`, :func:`main_force`).

Q = G·c: for a file with the paper's single drive, G is the linear system's drive column B (the motor) and c its
amplitude at ``excitation.order`` (the phase reference is the drive itself, so that every number stays what it
was); with components or an engine (issue 34) G holds the engine body's mass-centre Jacobians [J_pᵀ J_rᵀ] (as
MuJoCo maps ``xfrc_applied``) and a unit column per component's coordinate, and c each order's wrench (force,
moment about the mass centre; :meth:`suv_mj.model.drive_parts.EngineDrive.orders`) and components. The response of
any outputs is then H(f_k)·G·c_k by superposition (:meth:`OrderDrive.response`). Complex amplitudes follow
w(t) = Re(ŵ e^{iωt}).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["OrderDrive", "drive_amplitude", "main_force", "order_drive"]


@dataclass(frozen=True, eq=False)
class OrderDrive:
    """A model's excitation as generalised forces Q = G·c per engine order (module docstring).

    Attributes
    ----------
    orders : (K,) engine orders. frequency_hz : (…, K) Hz, order × ω/2π at each engine speed (… the speeds).
    basis : (n, m) generalised force per unit of each input (N·m or N per coordinate), or None: the system's own
        drive column B (the paper's single drive, m = 1).
    coefficients : (…, K, m) complex, each input's amplitude per order and speed.
    body : the body the engine's wrench acts on ("" without an engine); columns 0–5 of ``basis`` are then its
        force (x, y, z) and moment (x, y, z) inputs, the components' columns follow.
    """

    orders: np.ndarray
    frequency_hz: np.ndarray
    basis: np.ndarray | None
    coefficients: np.ndarray
    body: str = ""

    def forces(self, system) -> np.ndarray:
        """(…, K, n) complex Q of each order and speed."""
        g = system.B[:, None] if self.basis is None else self.basis
        return self.coefficients @ g.T

    def at(self, order: float) -> int:
        """Index of ``order`` in :attr:`orders` (KeyError if it is not driven)."""
        hit = np.flatnonzero(np.isclose(self.orders, order, rtol=0, atol=1e-9))
        if not hit.size:
            raise KeyError(f"order {order:g} is not among {self.orders.tolist()}")
        return int(hit[0])

    def response(self, system, outputs=None, *, quantity: str = "acceleration") -> np.ndarray:
        """Steady complex response (…designs, …speeds, K, o) of ``outputs`` (displacement rows (o, n); default the
        seat's vertical, o = 1) to every order, by superposition: H(f_k)·G·c_k through :meth:`LinearSystem.frf
        <suv_mj.dynamics.linear.LinearSystem.frf>` (a stacked system gives a leading design axis)."""
        f = np.asarray(self.frequency_hz, dtype=float)
        lead = f.shape
        flat = f.reshape(-1)
        c = self.coefficients.reshape(len(flat), -1)
        if self.basis is None and outputs is None:  # the paper's drive: H·amplitude, as the seat level always was
            h = system.frf(flat, quantity=quantity) if quantity != "acceleration" else system.frf(flat)
            out = (h * c[:, 0])[..., None]
        else:
            h = system.frf(flat, outputs=outputs, inputs=system.B if self.basis is None else self.basis,
                           quantity=quantity)
            out = np.einsum("...fom,fm->...fo", h, c)
        return out.reshape(*out.shape[:-2], *lead, out.shape[-1])


def order_drive(model, system, *, rpm=None, orders=None, max_order: float | None = None) -> OrderDrive:
    """The excitation of ``model`` (anything with ``excitation``) as generalised forces per order (module
    docstring): the one drive function of the package.

    Parameters
    ----------
    model : Model
        Its ``excitation``: the paper's single drive (``B`` × amplitude at ``excitation.order``), or components and
        an engine (issue 34).
    system : LinearSystem
        Supplies B, the body Jacobians and the coordinates' names (a stacked system's are its base's).
    rpm : float or array, optional
        Engine speeds (rpm); default the speed whose main order is ``excitation.frequency`` (the paper's 27.7 Hz:
        831 rpm, within 1 % of ``excitation.engine_speed``). An array gives a leading speed axis.
    orders : sequence of float, optional
        The orders wanted (default every order the excitation drives up to ``max_order``); an order not driven has
        zero force.
    max_order : float, optional
        Default ``excitation.max_order``.
    """
    ex = model.excitation
    # Without rpm the crank turns at the file's excitation frequency over the order (the paper's 27.7 Hz, 831 rpm):
    # every order is then a multiple of the frequency the seat level has always been computed at.
    speed = 2 * math.pi * ex.frequency / ex.order if rpm is None else 2 * math.pi * np.asarray(rpm, dtype=float) / 60
    if not ex.has_orders:
        from ..model.excitation import gas_torque_amplitude

        k = np.array([float(ex.order)]) if orders is None else np.asarray(orders, dtype=float)
        amp = np.where(np.isclose(k, ex.order, rtol=0, atol=1e-9), gas_torque_amplitude(ex), 0.0)
        f = ex.frequency * k / ex.order if rpm is None else k * np.asarray(rpm, dtype=float)[..., None] / 60.0
        c = np.broadcast_to(amp.astype(complex)[:, None], (*np.shape(f), 1))
        return OrderDrive(k, np.asarray(f, dtype=float), None, np.array(c))
    top = ex.max_order if max_order is None else float(max_order)
    driven = sorted({c.order for c in ex.components} | (set(np.arange(1, int(round(2 * top)) + 1) / 2.0)
                                                         if ex.engine is not None else set()))
    k = np.array([o for o in driven if o <= top + 1e-9]) if orders is None else np.asarray(orders, dtype=float)
    names = system.dof_names
    n, nc = len(system.M[-1]) if np.ndim(system.M) > 2 else len(system.M), len(ex.components)
    engine = ex.engine
    basis = np.zeros((n, (6 if engine is not None else 0) + nc))
    if engine is not None:
        jp, jr = system.body_jacobians[engine.body]
        basis[:, :3], basis[:, 3:6] = jp.T, jr.T
    for j, comp in enumerate(ex.components):
        basis[names.index(comp.coordinate), basis.shape[1] - nc + j] = 1.0
    shape = np.shape(speed)
    coeff = np.zeros((*shape, len(k), basis.shape[1]), dtype=complex)
    if engine is not None:
        eo, force, moment = engine.orders(speed, max(float(np.max(k)), 0.5))
        for i, o in enumerate(k):
            hit = np.flatnonzero(np.isclose(eo, o, rtol=0, atol=1e-9))
            if hit.size:
                coeff[..., i, :3], coeff[..., i, 3:6] = force[..., hit[0], :], moment[..., hit[0], :]
    for j, comp in enumerate(ex.components):
        for i, o in enumerate(k):
            if abs(o - comp.order) < 1e-9:
                coeff[..., i, basis.shape[1] - nc + j] += comp.complex_amplitude
    if rpm is None:
        f = ex.frequency * k / ex.order  # the file's frequency for the main order (the paper's 27.7 Hz)
    else:
        f = k * np.asarray(rpm, dtype=float)[..., None] / 60.0
    return OrderDrive(k, np.asarray(f, dtype=float), basis, coeff, engine.body if engine is not None else "")


def main_force(model, system, *, rpm=None) -> np.ndarray:
    """(n,) (or (R, n) for an array of ``rpm``) the generalised force of the main order ``excitation.order``:
    ``system.B`` × the drive's amplitude for the paper's single drive (the same numbers as ever), the engine's and
    the components' Q at that order otherwise (complex)."""
    ex = model.excitation
    if not ex.has_orders:
        from ..model.excitation import gas_torque_amplitude

        amp = gas_torque_amplitude(ex)
        return system.B * amp if np.ndim(rpm) == 0 else np.outer(np.ones(np.size(rpm)), system.B * amp)
    d = order_drive(model, system, rpm=rpm, orders=[ex.order])
    return d.forces(system)[..., 0, :]


def drive_amplitude(model, system) -> float:
    """|Q·e_drive| of the main order: the drive's amplitude on its own coordinate (N·m or N), for labels; the
    paper's amplitude for the single drive."""
    ex = model.excitation
    if not ex.has_orders:
        from ..model.excitation import gas_torque_amplitude

        return float(gas_torque_amplitude(ex))
    return float(abs(main_force(model, system)[system.dof_names.index(ex.drive)]))
