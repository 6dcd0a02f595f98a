"""Connector characteristics (issue 35, phase 1): the data-sheet table, the force–deflection curve, the parametric
hydromount against the fluid equations it stands for, and the frequency domain that uses K*(ω) exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from suv_mj.dynamics import frequency_dependent as fd
from suv_mj.model.characteristics import ForceCurve, StiffnessTable
from suv_mj.model.hydromount import Hydromount

RUBBER = StiffnessTable([1.0, 10.0, 100.0], [1.0e5, 1.3e5, 1.8e5], [4.0, 8.0, 12.0])


def test_table_interpolates_log_frequency_log_magnitude_linear_loss_angle():
    # halfway in log f between 10 and 100 Hz: the geometric mean of |K*|, the mean of δ (closed form)
    k = RUBBER.complex_stiffness(math.sqrt(1000.0))
    assert abs(k) == pytest.approx(math.sqrt(1.3e5 * 1.8e5), rel=1e-12)
    assert math.degrees(np.angle(k)) == pytest.approx(10.0, abs=1e-12)
    rows = RUBBER.complex_stiffness(RUBBER.frequency)
    np.testing.assert_allclose(np.abs(rows), RUBBER.magnitude, rtol=1e-12)
    np.testing.assert_allclose(np.degrees(np.angle(rows)), RUBBER.loss_angle, atol=1e-12)


def test_table_outside_its_band_is_refused_or_held():
    with pytest.raises(ValueError, match=r"^frequency: 200 Hz is outside the table's band 1–100 Hz"):
        RUBBER.complex_stiffness([50.0, 200.0])
    held = StiffnessTable(RUBBER.frequency, RUBBER.magnitude, RUBBER.loss_angle, outside="hold")
    assert held.complex_stiffness(0.1) == pytest.approx(held.complex_stiffness(1.0))
    assert held.complex_stiffness(500.0) == pytest.approx(held.complex_stiffness(100.0))


@pytest.mark.parametrize("columns, message", [
    (([1, 10, 5], [1, 2, 3], [1, 2, 3]), r"^frequency: not increasing at row 3 \(5 Hz after 10 Hz\)"),
    (([1, 10, 10], [1, 2, 3], [1, 2, 3]), r"^frequency: not increasing at row 3"),
    (([1, 10], [1, 2], [5, 95]), r"^loss_angle: row 2 is 95°, outside 0–90°"),
    (([1, 10], [1, 2], [-1, 5]), r"^loss_angle: row 1 is -1°, outside 0–90°"),
    (([1], [1], [1]), r"^frequency: a table needs at least 2 rows, got 1"),
    (([1, np.inf], [1, 2], [1, 2]), r"^frequency: row 2 is not a finite number"),
    (([1, 10], [1, np.nan], [1, 2]), r"^magnitude: row 2 is not a finite number"),
    (([1, 10], [1, -2], [1, 2]), r"^magnitude: row 2 is -2 N/m; \|K\*\| must be positive"),
    (([1, 10], [1, 2, 3], [1, 2]), r"^magnitude: 3 rows, but the first column has 2"),
    (([0, 10], [1, 2], [1, 2]), r"^frequency: row 1 is 0 Hz; frequencies must be positive"),
])
def test_bad_tables_name_the_field(columns, message):
    with pytest.raises(ValueError, match=message):
        StiffnessTable(*columns)
    with pytest.raises(ValueError, match=r"^outside: 'clip' is not one of refuse, hold"):
        StiffnessTable([1, 10], [1, 2], [1, 2], outside="clip")


# ------------------------------------------------------------------------------------------- force–deflection curve
#: Asymmetric: softer in tension, progressive both ways, snubbers at 8 mm (compression) and 10 mm (tension).
CURVE = ForceCurve(deflection=[-0.010, -0.004, 0.0, 0.003, 0.008], force=[-3000.0, -800.0, 0.0, 600.0, 2600.0],
                   compression_gap=0.008, compression_rate=5.0e5, tension_gap=0.010, tension_rate=4.0e5)


def _by_hand(x: float) -> float:
    """The curve's force written out: the table's segments (end segments continued) plus each snubber's rate."""
    xs, Fs = CURVE.deflection, CURVE.force
    if x < xs[0]:
        F = Fs[0] + (x - xs[0]) * (Fs[1] - Fs[0]) / (xs[1] - xs[0])
    elif x > xs[-1]:
        F = Fs[-1] + (x - xs[-1]) * (Fs[-1] - Fs[-2]) / (xs[-1] - xs[-2])
    else:
        F = float(np.interp(x, xs, Fs))
    if x < -0.008:
        F += 5.0e5 * (x + 0.008)
    if x > 0.010:
        F += 4.0e5 * (x - 0.010)
    return F


def test_force_curve_tangent_inverse_and_travel():
    xs = np.linspace(-0.02, 0.02, 81)
    np.testing.assert_allclose(CURVE.force_at(xs), [_by_hand(x) for x in xs], rtol=1e-12, atol=1e-9)
    # tangent stiffness: the slope of the written-out curve, by central differences away from the kinks
    for x in (-0.015, -0.009, -0.006, -0.002, 0.001, 0.005, 0.009, 0.015):
        h = 1e-7
        assert CURVE.tangent_stiffness(x) == pytest.approx((_by_hand(x + h) - _by_hand(x - h)) / (2 * h), rel=1e-6)
    assert CURVE.tangent_stiffness(0.003) == pytest.approx(0.5 * (2.0e5 + 4.0e5))  # a kink: the mean of both sides
    np.testing.assert_allclose(CURVE.deflection_at(CURVE.force_at(xs)), xs, atol=1e-15)
    assert CURVE.travel == (-0.008, 0.010)
    assert ForceCurve([-0.01, 0.0, 0.02], [-1e3, 0.0, 3e3]).travel == (-0.01, 0.02)


@pytest.mark.parametrize("kwargs, message", [
    (dict(deflection=[-0.01, 0.01], force=[-1.0, 1.0]), r"^deflection: the curve must pass through zero"),
    (dict(deflection=[-0.01, 0.0, 0.01], force=[-1.0, 0.5, 1.0]), r"^force: the curve must pass through zero"),
    (dict(deflection=[-0.01, 0.0, 0.01], force=[-1.0, 0.0, -0.5]), r"^force: not increasing at row 3"),
    (dict(deflection=[-0.01, 0.0, 0.01], force=[-1.0, 0.0, 0.0]), r"^force: not increasing at row 3"),
    (dict(deflection=[0.0, -0.01, 0.01], force=[0.0, -1.0, 1.0]), r"^deflection: not increasing at row 2"),
    (dict(deflection=[-0.01, 0.0], force=[-1.0, 0.0], tension_gap=0.01), r"^tension_rate: a snubber needs both"),
    (dict(deflection=[-0.01, 0.0], force=[-1.0, 0.0], compression_gap=-0.01, compression_rate=1e5),
     r"^compression_gap: -0.01 must be a positive"),
])
def test_bad_curves_name_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ForceCurve(**kwargs)


# ------------------------------------------------------------------------------------------------------ hydromount
#: Physical inputs of the order of Singh, Kim & Ravindra (1992) and Flower (1985), SI; the track's resistance is
#: given (identified values exceed laminar theory), the decoupler a membrane (inertance, resistance, compliance).
FLUID = dict(rubber_stiffness=2.0e5, rubber_damping=100.0, piston_area=4.5e-3, upper_compliance=6.0e-11,
             lower_compliance=5.0e-9, track_length=0.18, track_area=5.0e-5, fluid_density=1100.0,
             track_resistance=1.2e8)


def _fluid_reference(frequency: float, p: dict) -> complex:
    """K* = F/X solved from the fluid equations themselves (no mechanical equivalent): upper-chamber continuity
    C₁ṗ₁ = A_p ẋ − q_t − q_d, lower C₂ṗ₂ = q_t + q_d, track I_t q̇_t + R_t q_t = p₁ − p₂, decoupler
    I_d q̇_d + R_d q_d + ∫q_d/C_d = p₁ − p₂; F = k_r x + c_r ẋ + A_p p₁ (X = 1)."""
    s = 2j * np.pi * frequency
    it = p["fluid_density"] * p["track_length"] / p["track_area"]
    C1, C2, Ap = p["upper_compliance"], p["lower_compliance"], p["piston_area"]
    A = np.zeros((4, 4), complex)  # unknowns p1, p2, q_t, q_d
    b = np.zeros(4, complex)
    A[0] = [C1 * s, 0, 1, 1]
    b[0] = Ap * s
    A[1] = [0, C2 * s, -1, -1]
    A[2] = [-1, 1, it * s + p["track_resistance"], 0]
    if "decoupler_inertance" in p:
        A[3] = [-1, 1, 0, p["decoupler_inertance"] * s + p["decoupler_resistance"] + 1 / (p["decoupler_compliance"] * s)]
    else:
        A[3] = [0, 0, 0, 1]  # closed: no flow
    p1 = np.linalg.solve(A, b)[0]
    return p["rubber_stiffness"] + p["rubber_damping"] * s + Ap * p1


@pytest.mark.parametrize("decoupler", [None, dict(decoupler_inertance=7.4e5, decoupler_resistance=3.0e7,
                                                  decoupler_compliance=2.0e-11)])
def test_hydromount_transfer_function_against_the_fluid_equations(decoupler):
    p = dict(FLUID, **(decoupler or {}))
    mount = Hydromount.from_fluid(**p)
    f = np.geomspace(0.5, 300, 60)
    ref = np.array([_fluid_reference(x, p) for x in f])
    got = mount.complex_stiffness(f)
    np.testing.assert_allclose(np.abs(got), np.abs(ref), rtol=1e-9)
    np.testing.assert_allclose(np.degrees(np.angle(got)), np.degrees(np.angle(ref)), atol=1e-7)
    # the limits of the closed form: static k_r + k₁k₂/(k₁ + k₂); the fluid mass as inertance ρL/A·A_p²
    assert mount.complex_stiffness(1e-6).real == pytest.approx(mount.static_stiffness, rel=1e-9)
    assert mount.fluid_mass == pytest.approx(1100 * 0.18 / 5.0e-5 * 4.5e-3**2)
    assert mount.static_stiffness == pytest.approx(2.0e5 + 4.5e-3**2 / (6.0e-11 + 5.0e-9))


def test_hydromount_laminar_track_resistance():
    p = dict(FLUID)
    del p["track_resistance"]
    mount = Hydromount.from_fluid(**p, fluid_viscosity=0.01)  # Hagen–Poiseuille: R = 128 μL/(πD⁴) = 8πμL/A²
    d = math.sqrt(4 * 5.0e-5 / math.pi)
    assert mount.track_damping == pytest.approx(128 * 0.01 * 0.18 / (math.pi * d**4) * 4.5e-3**2, rel=1e-12)
    with pytest.raises(ValueError, match=r"^fluid_viscosity: None must be"):
        Hydromount.from_fluid(**p)


def _local_minima(a: np.ndarray) -> np.ndarray:
    return np.flatnonzero((a[1:-1] < a[:-2]) & (a[1:-1] < a[2:])) + 1


#: A mount whose decoupler membrane is tuned above the track: the loss peak at the powertrain's bounce (≈ 10 Hz)
#: and a dip of |K*| above it (the remedy for idle shake), mechanical equivalents (kg, N/m, N·s/m).
TUNED = Hydromount(rubber_stiffness=2.0e5, rubber_damping=100.0, chamber_stiffness=3.4e5, bellows_stiffness=4.0e3,
                   fluid_mass=30.0, track_damping=2500.0, decoupler_mass=15.0, decoupler_damping=600.0,
                   decoupler_stiffness=1.0e6)


def test_hydromount_loss_peak_at_its_notch_and_dip_above():
    f = np.geomspace(1, 200, 2000)
    for damping in (1.0, 0.03):  # the track's resistance as given, and a thirtieth of it
        closed = Hydromount.from_fluid(**dict(FLUID, track_resistance=damping * FLUID["track_resistance"]))
        k = closed.complex_stiffness(f)
        delta, mag = np.degrees(np.angle(k)), np.abs(k)
        peak, notch = f[np.argmax(delta)], f[np.argmin(mag)]
        # the fluid column: the loss angle peaks between the notch (the zero of K*) and the track's resonance (its
        # pole), |K*| dips at the notch (below it with damping) and ends stiffer than it starts (k_r + k₁)
        assert closed.notch_frequency < peak < closed.track_frequency
        assert notch <= closed.notch_frequency * 1.001 and mag[-1] > mag[0] and delta.max() > 30.0
    assert notch == pytest.approx(closed.notch_frequency, rel=0.01)  # lightly damped: the dip is at the notch
    k = TUNED.complex_stiffness(f)
    delta, mag = np.degrees(np.angle(k)), np.abs(k)
    peak = int(np.argmax(np.where(f < 20, delta, 0)))
    dips = [i for i in _local_minima(mag) if i > peak]
    assert 8 < f[peak] < 13 and delta[peak] > 40
    assert dips and 25 < f[dips[0]] < 50 and mag[dips[0]] < 0.6 * mag[peak:dips[0]].max()


@pytest.mark.parametrize("field, value, message", [
    ("fluid_mass", 0.0, r"^fluid_mass: 0.0 kg must be positive"),
    ("chamber_stiffness", -1.0, r"^chamber_stiffness: -1.0 N/m must be positive"),
    ("track_damping", float("nan"), r"^track_damping: nan is not a finite number"),
    ("decoupler_mass", 0.0, r"^decoupler_mass: 0.0 kg must be positive"),
])
def test_bad_hydromounts_name_the_field(field, value, message):
    params = dict(TUNED.__dict__, **{field: value})
    with pytest.raises(ValueError, match=message):
        Hydromount(**params)


# ------------------------------------------------------------------------------------ the frequency domain, exactly
def test_frf_of_a_mass_on_a_tabulated_connector_is_the_analytic_one():
    """One mass on one tabulated connector whose linear system holds the table's rate at 27.7 Hz: the FRF through
    the group's correction equals 1/|K*(ω) − mω²| (0.01 dB), and differs from the constant rate's FRF."""
    m = 25.0
    k_eq = RUBBER.complex_stiffness(27.7)
    k, c = k_eq.real, k_eq.imag / (2 * np.pi * 27.7)
    group = fd.ConnectorGroup(fd.unit_matrix([[1.0]]), k, c, RUBBER)
    f = np.geomspace(1, 100, 200)
    Z = fd.frequency_dependent_stiffness(np.array([[m]]), np.array([[k]]), np.array([[c]]), f, (group,))
    frf_db = 20 * np.log10(np.abs(1 / Z[:, 0, 0]))
    w = 2 * np.pi * f
    analytic_db = 20 * np.log10(1 / np.abs(RUBBER.complex_stiffness(f) - m * w**2))
    assert np.max(np.abs(frf_db - analytic_db)) < 0.01
    constant_db = 20 * np.log10(1 / np.abs(k + 1j * w * c - m * w**2))
    assert np.max(np.abs(constant_db - analytic_db)) > 0.5  # the table is not its 27.7 Hz rate


def test_frf_of_a_block_on_two_groups_against_its_hand_assembly():
    """z and pitch of a block on a tabulated mount at x = −0.3 m and a constant one at +0.5 m."""
    m, iy, k2, c2 = 40.0, 3.0, 1.5e5, 60.0
    J1, J2 = np.array([[1.0, 0.3]]), np.array([[1.0, -0.5]])  # ∂(extension)/∂(z, θ): z − xθ at x = −0.3, +0.5
    k1 = 1.2e5
    M = np.diag([m, iy])
    K = k1 * J1.T @ J1 + k2 * J2.T @ J2
    C = c2 * J2.T @ J2
    group = fd.ConnectorGroup(fd.unit_matrix(J1), k1, 0.0, RUBBER)
    for f in (3.0, 17.0, 64.0):
        w = 2 * np.pi * f
        ks, kc = RUBBER.complex_stiffness(f), k2 + 1j * w * c2
        by_hand = np.array([[ks + kc - m * w**2, 0.3 * ks - 0.5 * kc],
                            [0.3 * ks - 0.5 * kc, 0.09 * ks + 0.25 * kc - iy * w**2]])
        np.testing.assert_allclose(fd.frequency_dependent_stiffness(M, K, C, f, (group,)), by_hand, rtol=1e-12)


def test_modes_at_their_own_frequency():
    m = 25.0
    group = fd.ConnectorGroup(np.array([[1.0]]), 1.2e5, 0.0, RUBBER)
    modes = fd.modes_at_own_frequency(np.array([[m]]), np.array([[1.2e5]]), (group,))
    own = brentq(lambda f: (2 * np.pi * f) ** 2 * m - RUBBER.complex_stiffness(f).real, 1.0, 100.0, xtol=1e-12)
    assert modes.frequency_hz[0] == pytest.approx(own, rel=1e-8)
    assert modes.constant_hz[0] == pytest.approx(math.sqrt(1.2e5 / m) / (2 * math.pi))
    # two modes: each is an eigenvalue of the stiffness at its own frequency (the fixed point)
    J1, J2 = np.array([[1.0, 0.3]]), np.array([[1.0, -0.5]])
    M, K = np.diag([40.0, 3.0]), 1.2e5 * J1.T @ J1 + 1.5e5 * J2.T @ J2
    group = fd.ConnectorGroup(fd.unit_matrix(J1), 1.2e5, 0.0, RUBBER)
    modes = fd.modes_at_own_frequency(M, K, (group,))
    for j, f in enumerate(modes.frequency_hz):
        Kf = K + (RUBBER.complex_stiffness(f).real - 1.2e5) * group.unit
        lam = np.linalg.eigvals(np.linalg.solve(M, Kf)).real
        assert np.min(np.abs(np.sqrt(lam) / (2 * np.pi) - f)) < 1e-7 * f
    assert np.all(modes.frequency_hz > modes.constant_hz)  # the rubber stiffens above the 1.2e5 N/m it had
