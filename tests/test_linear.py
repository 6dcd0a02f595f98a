"""MuJoCo's linearisation against the paper's constrained Lagrange formulation, closed forms and erratum 2."""

import numpy as np
import pytest

from helpers import PAPER_MODE_IDS, assert_paper_modes_named_by_their_shapes
from suv_mj.analyses import energy, modeid
from suv_mj.dynamics import lagrange, linear
from suv_mj.model import Override


@pytest.fixture(scope="module")
def lin(model):
    sys = linear.linearize(model)
    return sys, linear.modes(sys)


@pytest.fixture(scope="module")
def lag(model):
    return lagrange.assemble(model)


def test_thirteen_frequencies_agree_with_lagrange(lin, lag):
    _, md = lin
    ref = lagrange.natural_frequencies(lag)
    assert len(ref) == 13
    np.testing.assert_allclose(md.frequency_hz, ref, rtol=1e-3)


def test_frf_agrees_with_lagrange(model, lin, lag):
    sys, _ = lin
    f = np.linspace(1, 50, 200)
    a, b = sys.frf(f), lagrange.frf(lag, f)
    assert np.max(np.abs(20 * np.log10(np.abs(a) / np.abs(b)))) < 0.2
    idle = model.excitation.frequency
    assert abs(linear.seat_level(model, sys)[0] - linear.seat_level(model, lag)[0]) < 0.05
    assert abs(20 * np.log10(abs(sys.frf(idle)[0] / lagrange.frf(lag, idle)[0]))) < 0.05


def test_mode_shapes_in_paper_coordinates_match_lagrange(model, lin, lag):
    """T·φ (MuJoCo, relative hinges → absolute angles) spans the same shape as eq. 26's eigenvector."""
    sys, md = lin
    _, Q = lagrange.natural_modes(lag)
    idx = [lagrange.coordinates(model).index((b, c)) for b, c in
           [tuple(n.split(".")) for n in linear.dof_names(model)]]
    ours = linear.paper_coordinates(model) @ md.shapes
    theirs = Q[idx]
    for k in range(13):
        cos = abs(ours[:, k] @ theirs[:, k]) / (np.linalg.norm(ours[:, k]) * np.linalg.norm(theirs[:, k]))
        assert cos > 1 - 1e-6, f"mode {k}"


def test_frequencies_do_not_depend_on_the_linearisation_step(model):
    ref = linear.modes(linear.linearize(model, timestep=1e-5)).frequency_hz
    for h in (1e-4, 1e-3, 3e-3):
        np.testing.assert_allclose(linear.modes(linear.linearize(model, timestep=h)).frequency_hz, ref, rtol=1e-6)


def test_closed_form_single_dof(model):
    """Lock everything but the intercooler bounce: ω² = Σ k e_z² / m over its springs (Table 2; with vertical
    lines of action, as in the modal-only model, erratum 3's 31.0 Hz)."""
    from suv_mj.model import DEFAULT_MODEL_PATH, load

    modal = load(DEFAULT_MODEL_PATH.with_name("suv_idle_modal.toml"))
    for m_, k in ((modal, 3 * 55.2e3 + 10.2e3 + 13.6e3),
                  (model, sum(c.stiffness * float(np.sum(np.asarray(c.directions)[:, 2] ** 2))
                              for c in model.connectors if "intercooler" in (c.body_a, c.body_b)))):
        sys = linear.linearize(m_)
        i = sys.dof_names.index("intercooler.z")
        assert sys.K[i, i] / sys.M[i, i] == pytest.approx(k / 5.0, rel=1e-6)


def test_erratum_2_floor_joint_units(model):
    keys = [f"floor_joints.{j}.{kind}_stiffness" for j in ("c1", "c2") for kind in ("bending", "torsion")]
    flexible = ("floor.bending", "floor.torsion")

    def floor_modes(m):
        sys = linear.linearize(m)
        md = linear.modes(sys)
        ids = modeid.identify(m, sys, md)
        return {i: f for i, f in zip(ids, md.frequency_hz) if i in flexible}

    as_n_m = floor_modes(model)  # the erratum's reading: N·m/rad
    assert all(20 < f < 35 for f in as_n_m.values()), as_n_m
    as_n_mm = floor_modes(model.with_overrides([Override("scale", k, 1e-3) for k in keys]))  # printed N·mm/rad
    assert all(f < 5 for f in as_n_mm.values()), as_n_mm


def test_mode_ids_follow_shapes_through_a_bushing_sweep(model):
    """Radiator bushing 0.5×…2×: radiator bounce sweeps through the powertrain and floor modes; the ids stay."""
    factors = np.geomspace(0.5, 2.0, 25)
    prev = None
    radiator_f = []
    for s in factors:
        m = model.with_overrides([Override("scale", "radiator.bushing.stiffness", s)])
        sys = linear.linearize(m)
        md = linear.modes(sys)
        ids = modeid.identify(m, sys, md) if prev is None else modeid.track(m, sys, prev[0], prev[1], md)
        assert sorted(ids) == sorted(PAPER_MODE_IDS)
        # away from a veering (where two modes share their shapes) each name stands on its own shape
        assert_paper_modes_named_by_their_shapes(sys.dof_names, sys.M, md.frequency_hz, md.shapes, ids, apart=0.15)
        e = energy.modal_energy(m, sys, md, ids)
        r = ids.index("radiator.bounce")
        # Where the radiator bounce veers past the powertrain roll or the intercooler bounce (which the claim
        # calibration puts near the idle frequency) the two modes share their energy nearly equally.
        assert e.kinetic[r, e.bodies.index("radiator")] > 0.35
        radiator_f.append(md.frequency_hz[r])
        for mid in ("powertrain.pitch", "powertrain.roll"):
            assert e.kinetic[ids.index(mid), 0] > 0.35  # still a powertrain mode (half of a veering pair at worst)
        prev = (md.shapes, ids)
    assert np.all(np.diff(radiator_f) > 0) and radiator_f[-1] / radiator_f[0] > 1.6


def test_energy_shares_and_contributions(model, lin):
    sys, md = lin
    ids = modeid.identify(model, sys, md)
    e = energy.modal_energy(model, sys, md, ids)
    for table in (e.kinetic, e.strain, e.dissipation):
        np.testing.assert_allclose(table.sum(axis=1), 1.0, rtol=1e-12)
        assert table.min() > -1e-12
    # shares reconstruct the whole: Σ strain elements = φᵀKφ exactly, so the floor hinges carry the bending mode
    b = ids.index("floor.bending")
    assert e.strain[b, e.elements.index("joints.c1.ry")] + e.strain[b, e.elements.index("joints.c2.ry")] > 0.5
    total = sys.frf(model.excitation.frequency)[0]
    assert abs(e.contribution.sum() - total) < 1e-9 * abs(total)


def _rigid_vehicle_modes(model):
    """The vehicle locked into one rigid body (every body's mass and inertia about the joint mass centre) on its
    suspension springs, in bounce, roll and pitch about that centre: (frequencies Hz, shapes as columns of z, rx·L,
    ry·L with L the wheelbase's half), ascending. An independent model of the floor's rigid modes."""
    mass = sum(b.mass for b in model.bodies.values())
    c = sum(b.mass * b.com for b in model.bodies.values()) / mass
    inertia = sum(b.inertia + b.mass * ((b.com - c) @ (b.com - c) * np.eye(3) - np.outer(b.com - c, b.com - c))
                  for b in model.bodies.values())
    M = np.diag([mass, 0, 0])
    M[1:, 1:] = inertia[:2, :2]
    K = np.zeros((3, 3))
    points = []
    for con in model.connectors:
        if con.kind == "suspension":
            for p, d in zip(con.points, con.directions):
                r = p - c
                row = np.array([d[2], d[2] * r[1] - d[1] * r[2], d[0] * r[2] - d[2] * r[0]])  # d·(t + θ × r)
                K += con.stiffness * np.outer(row, row)
                points.append(p)
    w2, v = np.linalg.eig(np.linalg.solve(M, K))
    order = np.argsort(w2.real)
    half = np.ptp(np.array(points)[:, 0]) / 2
    return np.sqrt(w2.real[order]) / (2 * np.pi), v[:, order] * np.array([1.0, half, half])[:, None]


def test_identify_names_the_modes_as_independent_models_of_them_do(model, lin):
    """The floor's rigid modes against a rigid vehicle on its springs, motion by motion (a swap of two names fails:
    each name must sit on the mode whose frequency and dominant motion the rigid model gives); the intercooler's
    bounce against its own closed form on its springs."""
    from suv_mj.model import part_frequencies

    sys, md = lin
    ids = dict(zip(modeid.identify(model, sys, md), md.frequency_hz))
    hz, shapes = _rigid_vehicle_modes(model)
    motion = {0: "bounce", 1: "roll", 2: "pitch"}  # z, rx, ry: the largest component names the rigid mode
    for f, shape in zip(hz, shapes.T):
        name = f"floor.{motion[int(np.argmax(np.abs(shape)))]}"
        assert ids[name] == pytest.approx(f, rel=0.05), name
    assert sorted(f"floor.{motion[int(np.argmax(np.abs(s)))]}" for s in shapes.T) == ["floor.bounce", "floor.pitch",
                                                                                      "floor.roll"]
    own = part_frequencies(model.bodies, model.connectors, model.joints)["intercooler"]["z"]
    assert ids["intercooler.bounce"] == pytest.approx(own, rel=0.1)
    # radiator.roll lies within 1 % of it: the shape tells them apart, the mode that moves the intercooler most
    names = modeid.identify(model, sys, md)
    z = sys.dof_names.index("intercooler.z")
    assert names[int(np.argmax(np.abs(md.shapes[z])))] == "intercooler.bounce"


def test_singular_constraints_are_refused(model):
    from dataclasses import replace

    from suv_mj.model import ModelError

    sys = lagrange.assemble(model)
    singular = replace(sys, A_L=np.vstack([sys.A_L[:5], sys.A_L[4:5]]))
    with pytest.raises(ModelError, match="singular"):
        lagrange.natural_modes(singular)


def test_rigid_body_mode_is_refused(model):
    """A system with nothing holding a coordinate has a rigid-body mode, named by the coordinate. (A model file whose
    zero stiffnesses free it is refused on load already, naming the keys: test_structure.)"""
    from suv_mj.dynamics.linear import DegenerateModelError

    sys_ = linear.linearize(model)
    i = sys_.dof_names.index("intercooler.z")
    K = sys_.K.copy()
    K[i, :] = K[:, i] = 0.0  # the intercooler's bushings and hoses without stiffness
    with pytest.raises(DegenerateModelError, match="intercooler.z"):
        linear.modes(sys_.with_matrices(sys_.M, K, sys_.C))
