"""The time-domain realisations of issue 35's characteristics, proven on small hand-built MuJoCo rigs: the fitted
network of a data-sheet table, the hydromount's own network, and the force–deflection curve as deadband tendons,
against the analytic FRF, the closed-form transfer function, scipy's solve_ivp and the curve's inverse."""

from __future__ import annotations

import bisect
import math

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mount_rig import BLOCK_AT, db, harmonic_response, rig, settle_periods
from suv_mj.dynamics.connector_mjcf import NODE_MASS, force_curve_elements, network_elements
from suv_mj.dynamics.equilibrium import static_equilibrium
from suv_mj.dynamics.network import Network
from suv_mj.dynamics.realisation import RealisationError, fit_network, hydromount_network, realise
from suv_mj.model.characteristics import ForceCurve, StiffnessTable
from suv_mj.model.hydromount import Hydromount

#: The rows of a data sheet: 0.5 Hz steps to 60 Hz, 2 Hz steps to 100 Hz (fine enough for the table's
#: interpolation to follow these mounts within 0.3 % and 0.15°: with 1 Hz rows it would be 3 % and 1.1° off them).
ROWS = np.concatenate([np.arange(2.0, 60.0, 0.5), np.arange(60.0, 101.0, 2.0)])
#: A hydraulic mount (decoupler at its stops), mechanical equivalents: loss peak 56° near 8 Hz, notch below it.
CLOSED = Hydromount(rubber_stiffness=2.0e5, rubber_damping=100.0, chamber_stiffness=3.4e5, bellows_stiffness=4.0e3,
                    fluid_mass=80.0, track_damping=4000.0)
#: One whose decoupler membrane is tuned above the track: a second dip of |K*| near 40 Hz.
TUNED = Hydromount(rubber_stiffness=2.0e5, rubber_damping=100.0, chamber_stiffness=3.4e5, bellows_stiffness=4.0e3,
                   fluid_mass=30.0, track_damping=3500.0, decoupler_mass=15.0, decoupler_damping=1200.0,
                   decoupler_stiffness=1.0e6)
HYDRO_SHEET = StiffnessTable.from_complex(ROWS, CLOSED.complex_stiffness(ROWS))


def _fractional_rubber(f):
    """A causal rubber (fractional Zener, Bagley & Torvik 1983): K* = k₀ + k₁(iωτ)^0.25."""
    return 1.0e5 + 0.3e5 * (2j * np.pi * np.asarray(f) / (2 * np.pi * 30.0)) ** 0.25


RUBBER_ROWS = np.array([1.0, 2, 5, 10, 20, 30, 50, 70, 100, 150, 200])
RUBBER_SHEET = StiffnessTable.from_complex(RUBBER_ROWS, _fractional_rubber(RUBBER_ROWS))
DT = 1.0 / (27.7 * 36)  # the shipped model's step


def _table_errors(network: Network, table: StiffnessTable, points: int = 1500):
    f = np.geomspace(*table.band, points)
    k, ref = network.complex_stiffness(f), table.complex_stiffness(f)
    return np.max(np.abs(np.abs(k) / np.abs(ref) - 1)), np.max(np.abs(np.degrees(np.angle(k / ref))))


@pytest.mark.parametrize("table", [RUBBER_SHEET, HYDRO_SHEET,
                                   StiffnessTable.from_complex(ROWS, TUNED.complex_stiffness(ROWS))],
                         ids=["rubber", "hydromount", "tuned-decoupler"])
def test_fitted_network_meets_the_table_within_2_percent_and_1_degree(table):
    r = fit_network(table, DT)
    e_mag, e_deg = _table_errors(r.network, table)  # judged again, on a grid the fit never saw
    assert e_mag <= 0.02 and e_deg <= 1.0
    assert r.magnitude_error == pytest.approx(e_mag, rel=0.05, abs=2e-4)
    assert r.loss_angle_error == pytest.approx(e_deg, rel=0.05, abs=0.01)
    # every node is integrable at the step it was made for: |λ|·dt ≤ 1 (RK4's region reaches 2.8)
    assert np.abs(r.network.node_eigenvalues()).max() * DT <= 1.0 + 1e-6
    assert 1 <= r.branches <= 14 and "internal nodes" in r.table()


def test_network_closed_form_against_its_branches_by_hand():
    """The condensed K*(ω) of a fitted network equals the sum of its branches written out: k∞ + iωc∞ plus, per node,
    the link (k + iωc') in series with the node's inerter and damper (−ω²m + iωc)."""
    net = fit_network(HYDRO_SHEET, DT).network
    f = np.geomspace(1, 300, 50)
    w = 2 * np.pi * f
    end = net.links[0]
    by_hand = end.stiffness + 1j * w * end.damping
    for node, link in zip(net.nodes, net.links[1:]):
        zn, zl = -w**2 * node.inertance + 1j * w * node.damping, link.stiffness + 1j * w * link.damping
        by_hand = by_hand + zn * zl / (zn + zl)
    np.testing.assert_allclose(net.complex_stiffness(f), by_hand, rtol=1e-10)


def test_a_table_no_network_can_match_is_refused_in_one_line():
    steep = StiffnessTable([1.0, 10.0, 100.0], [1e5, 2e5, 4e5], [1.0, 1.0, 1.0])  # stiffens 2× a decade, no loss
    with pytest.raises(RealisationError) as err:
        fit_network(steep, DT)
    text = str(err.value)
    assert "\n" not in text and "within 2 % and 1° over 1–100 Hz" in text
    assert "at 10 Hz its |K*| implies about 25°, the table gives 1.0°" in text  # Bode: 90°·ln 2/ln 10 = 27°
    constant_loss = StiffnessTable([1.0, 10.0, 100.0], [1e5, 2e5, 4e5], [27.0, 27.0, 27.0])  # consistent: realised
    assert fit_network(constant_loss, DT).magnitude_error < 0.02


@pytest.mark.parametrize("mount", [CLOSED, TUNED], ids=["closed", "tuned-decoupler"])
def test_hydromount_network_is_its_transfer_function(mount):
    f = np.geomspace(0.5, 500, 200)
    net = hydromount_network(mount)
    np.testing.assert_allclose(net.complex_stiffness(f), mount.complex_stiffness(f), rtol=1e-10)
    r = realise(mount, DT, band=(1.0, 100.0))
    assert r.magnitude_error < 1e-10 and r.loss_angle_error < 1e-8 and r.branches == (2 if mount is TUNED else 1)


# ----------------------------------------------------------------------------------------- MuJoCo's steady state
def _on_network(network: Network, *, reverse: bool = False):
    """The connector between the ground (below) and the block, or the other way round (``reverse``: end a on the
    block, the line pointing down), 0.25 m under the block."""
    a, b, e = ("block", "world", [0, 0, -1.0]) if reverse else ("world", "block", [0, 0, 1.0])
    return lambda t, el, org: network_elements(t, el, org, "mount.0", a, b, BLOCK_AT - [0, 0, 0.25], e, 0.1, network)


def test_mass_on_a_tabulated_connector_in_mujoco_at_five_frequencies():
    """The block on the realised network of the data sheet, RK4 at 36 steps per period: its steady state equals the
    analytic 1/|K*(ω) − mω²| of the table within 0.2 dB (and the network's own within 0.01 dB)."""
    m, force = 28.0, 100.0
    freqs = (5.0, 10.0, 15.0, 25.0, 40.0)
    net = fit_network(HYDRO_SHEET, 1.0 / (min(freqs) * 36)).network  # the largest step: stable at the others
    mjm = rig(m, _on_network(net))
    for f in freqs:
        x = harmonic_response(mjm, force, f, settle_periods=settle_periods(net, m, f), window_periods=int(f))
        w = 2 * np.pi * f
        assert db(x) - db(force / (HYDRO_SHEET.complex_stiffness(f) - m * w**2)) == pytest.approx(0.0, abs=0.2), f
        assert db(x) - db(force / (net.complex_stiffness(f) - m * w**2)) == pytest.approx(0.0, abs=0.01), f


def test_nodes_load_neither_body_and_the_network_works_either_way_round():
    """Hung from the block instead of the ground, the nodes leave the block's mass as it is (their inertia is
    the joints' armature), and the steady state is the same."""
    net = fit_network(RUBBER_SHEET, DT).network
    m, f = 20.0, 27.7
    runs = []
    for reverse in (False, True):
        mjm = rig(m, _on_network(net, reverse=reverse))
        data = mujoco.MjData(mjm)
        mujoco.mj_forward(mjm, data)
        M = np.zeros((mjm.nv, mjm.nv))
        mujoco.mj_fullM(mjm, data, M)
        assert M[0, 0] == pytest.approx(m + (len(net.nodes) * NODE_MASS if reverse else 0.0), rel=1e-15)
        assert mjm.nv == 1 + len(net.nodes)
        runs.append(harmonic_response(mjm, 50.0, f, settle_periods=settle_periods(net, m, f), window_periods=28))
    w = 2 * np.pi * f
    assert db(runs[0]) - db(50.0 / (RUBBER_SHEET.complex_stiffness(f) - m * w**2)) == pytest.approx(0, abs=0.05)
    assert db(runs[1]) == pytest.approx(db(runs[0]), abs=1e-6)


def test_hydromount_network_in_mujoco_against_its_transfer_function():
    """The tuned mount's own network (track and decoupler nodes in a chain, the bellows a fixed tendon across
    both): MuJoCo's steady state equals the closed form's FRF within 0.2 dB (0.02 dB in fact)."""
    m, force = 30.0, 100.0
    net = hydromount_network(TUNED)
    mjm = rig(m, _on_network(net))
    assert mjm.ntendon == 3 and int(np.sum(mjm.tendon_type == mujoco.mjtTendon.mjTENDON_FIXED)) == 1
    for f in (8.0, 20.0, 40.0):
        x = harmonic_response(mjm, force, f, settle_periods=settle_periods(net, m, f), window_periods=int(f))
        w = 2 * np.pi * f
        assert db(x) - db(force / (TUNED.complex_stiffness(f) - m * w**2)) == pytest.approx(0.0, abs=0.02), f


# ------------------------------------------------------------------------------------------- progressive springs
#: Linear to ±2 mm (200 kN/m), progressive beyond, asymmetric, snubbers at 6 mm (compression) and 7 mm (tension).
PROGRESSIVE = ForceCurve(deflection=[-0.008, -0.004, -0.002, 0.0, 0.002, 0.005, 0.009],
                         force=[-3400.0, -1200.0, -400.0, 0.0, 400.0, 1300.0, 3300.0],
                         compression_gap=0.006, compression_rate=6.0e5, tension_gap=0.007, tension_rate=3.0e5)


def _on_curve(curve: ForceCurve, damping: float, *, offsets=((0.0, 0.0),)):
    def build(t, el, org):
        for i, (x, y) in enumerate(offsets):  # each mount's sites at the block's height, under x, y
            point = BLOCK_AT + [x, y, -0.05]
            force_curve_elements(t, el, org, f"mount.{i}", "world", "block", point, [0, 0, 1.0], 0.1, curve, damping)
    return build


_XS, _FS = PROGRESSIVE.deflection.tolist(), PROGRESSIVE.force.tolist()


def _curve_by_table(x: float) -> float:
    """The curve's force from its table and snubbers directly (the segment holding x, end segments continued)."""
    i = min(max(bisect.bisect_right(_XS, x) - 1, 0), len(_XS) - 2)
    F = _FS[i] + (x - _XS[i]) * (_FS[i + 1] - _FS[i]) / (_XS[i + 1] - _XS[i])
    return F + 6.0e5 * min(0.0, x + 0.006) + 3.0e5 * max(0.0, x - 0.007)


def test_mass_on_a_progressive_spring_against_solve_ivp_and_its_small_amplitude_limit():
    m, c, f = 15.0, 120.0, 12.0  # linear resonance 18.4 Hz, 7 % damping; driven below it (no jump)
    mjm = rig(m, _on_curve(PROGRESSIVE, c))
    assert mjm.ntendon == 1 + 6  # the linear tendon, 4 table kinks and 2 snubbers
    w = 2 * np.pi * f
    force = 2600.0  # into both snubbers
    x_mj = harmonic_response(mjm, force, f, settle_periods=24, window_periods=12)

    def rhs(t, y):
        return [y[1], (force * math.sin(w * t) - _curve_by_table(y[0]) - c * y[1]) / m]

    periods, n = 36, 36
    t = np.arange(periods * n) / (f * n)
    sol = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0], t_eval=t, method="LSODA", rtol=1e-8, atol=1e-11)
    x_ivp = 2 * np.fft.rfft(sol.y[0][-12 * n:])[12] / (12 * n)
    assert np.max(sol.y[0]) > 0.007 and np.min(sol.y[0]) < -0.006  # it reached both snubbers
    assert db(x_mj) - db(x_ivp) == pytest.approx(0.0, abs=0.1)
    linear = 1.0 / abs(2.0e5 - m * w**2 + 1j * w * c)
    assert db(x_mj) - db(force * linear) < -0.5  # the progressive curve is not its linear rate at this amplitude
    small = 20.0  # ±0.45 mm: the linear part of the curve
    x_small = harmonic_response(mjm, small, f, settle_periods=24, window_periods=12)
    assert db(x_small) - db(small * linear) == pytest.approx(0.0, abs=0.01)


def test_block_on_progressive_mounts_under_gravity():
    """Static deflection is the curve's inverse at the weight per mount (and with a mean force on top); the
    linearised frequencies about it come from the tangent stiffness there (bounce and pitch, mounts at x = ±0.3 m)."""
    m, iy, d, g = 120.0, 4.0, 0.3, 9.81
    mjm = rig(m, _on_curve(PROGRESSIVE, 50.0, offsets=((-d, 0.0), (d, 0.0))), pitch_inertia=iy, gravity=g)
    for mean_force in (0.0, -900.0):  # the block pressed down further by a mean drive force
        eq = static_equilibrium(mjm, ctrl=np.array([mean_force]))
        per_mount = (-m * g + mean_force) / 2
        x = PROGRESSIVE.deflection_at(per_mount)
        assert eq.qpos[0] == pytest.approx(x, abs=1e-9) and abs(eq.qpos[1]) < 1e-9
        assert PROGRESSIVE.force_at(x) == pytest.approx(per_mount, rel=1e-12)
        kt = PROGRESSIVE.tangent_stiffness(x)
        expected = sorted([math.sqrt(2 * kt / m), math.sqrt(2 * kt * d**2 / iy)])
        np.testing.assert_allclose(eq.frequencies(), np.array(expected) / (2 * math.pi), rtol=1e-6)
    assert kt > 2.0e5  # preloaded into the progressive range: stiffer than at rest


def test_a_hydromount_too_fast_for_the_step_is_refused_with_the_step_it_needs():
    quick = Hydromount(**dict(TUNED.__dict__, decoupler_mass=0.05))  # a light plate: |λ| = 2.3e4 rad/s
    with pytest.raises(RealisationError, match=r"^timestep: the hydromount's fluid nodes have \|λ\| = 2.282e\+04 "
                                               r"rad/s, \|λ\|·dt = 22.9 > 2.24; they need dt ≤ 0.0982 ms$"):
        realise(quick, DT)
    fastest = np.abs(hydromount_network(quick).node_eigenvalues()).max()
    assert realise(quick, 2.0 / fastest).branches == 2


def test_small_displacement_preload_against_mujocos_equilibrium():
    """The numpy preload solve (declared geometry's Jacobians, no MuJoCo) gives the equilibrium MuJoCo's Newton finds
    on the rig: a block on two different curves and a linear hinge spring, under gravity and a mean force."""
    from suv_mj.dynamics.equilibrium import preload

    soft = ForceCurve([-0.01, 0.0, 0.01], [-1500.0, 0.0, 1500.0], compression_gap=0.004, compression_rate=8.0e5,
                      tension_gap=0.004, tension_rate=8.0e5)
    m, iy, g, mean = 200.0, 4.0, 9.81, -300.0
    build_a = _on_curve(PROGRESSIVE, 0.0, offsets=((-0.3, 0.0),))

    def build(t, el, org):
        build_a(t, el, org)
        force_curve_elements(t, el, org, "mount.1", "world", "block", BLOCK_AT + [0.4, 0.0, -0.05], [0, 0, 1.0], 0.1,
                             soft)

    mjm = rig(m, build, pitch_inertia=iy, gravity=g)
    eq = static_equilibrium(mjm, ctrl=np.array([mean]))
    rows = np.array([[1.0, 0.3], [1.0, -0.4]])  # extension per (z, θ) of the mounts at x = −0.3, +0.4 m
    state = preload(np.zeros((2, 2)), rows, [PROGRESSIVE, soft], np.array([-m * g + mean, 0.0]))
    np.testing.assert_allclose(state.q, eq.qpos, rtol=2e-3, atol=1e-7)  # small rotations: geometry to second order
    np.testing.assert_allclose(rows.T @ state.force, [-m * g + mean, 0.0], atol=1e-6)
    assert state.deflection[0] < -0.004 and state.deflection[1] < -0.004  # both on their progressive parts
