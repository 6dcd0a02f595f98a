"""The compiled MjModel carries Table 1 and Table 2 exactly; the committed MJCF is what the generator writes."""

import mujoco
import numpy as np
import pytest

from suv_mj.dynamics import mjcf
from suv_mj.model import DEFAULT_MODEL_PATH

from conftest import ROOT

# Paper Table 1 (kg; kg m^2: Ix, Iy, Iz, Ixy, Iyz, Izx), typed from the paper, not from the model file.
TABLE1 = {
    "powertrain": (301.4, 11.55, 24.01, 23.14, 1.49, 0.04, -4.45),
    "radiator": (11.5, 0.57, 0.33, 0.52, 0, 0, 0),
    "intercooler": (5.0, 0.13, 0.12, 0.02, 0, 0, 0),
    "front_floor": (523.5, 119.45, 113.37, 171.94, -0.59, 1.21, -9.43),
    "middle_floor": (426.1, 148.26, 81.02, 131.76, -0.39, 0.10, -0.96),
    "rear_floor": (474.3, 115.50, 120.27, 134.17, 0.58, -0.45, -1.50),
}
# Paper Table 2: (tendon prefix, count, k N/mm, c kg/s)
TABLE2 = [
    ("radiator.bushing", 4, 53.3, 57.5), ("radiator.hose_upper", 1, 5.0, 157.7), ("radiator.hose_lower", 1, 12.8, 88.9),
    ("intercooler.bushing", 3, 55.2, 54.4), ("intercooler.hose_upper", 1, 10.2, 150.3),
    ("intercooler.hose_lower", 1, 13.6, 189.8), ("powertrain.engine_mount", 1, 500.2, 1223.8),
    ("powertrain.transmission_mount", 1, 497.5, 375.1), ("powertrain.roll_mount", 1, 2911.6, 2553.4),
]


@pytest.fixture(scope="module")
def mjm(model):
    return mjcf.compile_model(model)


def test_thirteen_dofs(mjm, model):
    """The paper's 13 independent coordinates (sec. 3, schema 1's structure) are MuJoCo's, one joint each."""
    from suv_mj.model.schema1 import PAPER_DOFS

    paper = tuple(f"{b}.{a}" for b in PAPER_DOFS for a in PAPER_DOFS[b])
    assert len(paper) == 13 and set(model.structure.coordinates) == set(paper)
    assert mjm.nv == mjm.nq == mjm.njnt == len(paper) and mjm.nu == 1
    assert {mjm.joint(j).name for j in range(mjm.njnt)} == set(paper)


@pytest.mark.parametrize("body", TABLE1)
def test_mass_and_full_inertia(mjm, body):
    m, ix, iy, iz, ixy, iyz, izx = TABLE1[body]
    b = mjm.body(body)
    assert b.mass[0] == pytest.approx(m, rel=1e-12)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, b.iquat)
    R = R.reshape(3, 3)
    tensor = R @ np.diag(b.inertia) @ R.T
    np.testing.assert_allclose(tensor, [[ix, ixy, izx], [ixy, iy, iyz], [izx, iyz, iz]], atol=1e-9)


@pytest.mark.parametrize("prefix,count,k,c", TABLE2)
def test_connector_stiffness_and_damping(mjm, prefix, count, k, c):
    names = [mjm.tendon(i).name for i in range(mjm.ntendon) if mjm.tendon(i).name.startswith(prefix + ".")]
    assert len(names) == count
    for n in names:
        assert mjm.tendon_stiffness[mjm.tendon(n).id] == pytest.approx(k * 1e3, rel=1e-12)
        assert mjm.tendon_damping[mjm.tendon(n).id] == pytest.approx(c, rel=1e-12)


def test_suspension_per_wheel(mjm):
    for prefix, k in (("suspension.front", 28.9e3), ("suspension.rear", 31.6e3)):
        names = [mjm.tendon(i).name for i in range(mjm.ntendon) if mjm.tendon(i).name.startswith(prefix)]
        assert len(names) == 2  # erratum 8: one spring per wheel
        assert all(mjm.tendon_stiffness[mjm.tendon(n).id] == pytest.approx(k) for n in names)


def test_floor_joint_stiffness_in_n_m_per_rad(mjm):
    # Table 2 floor joints read as N m/rad (erratum 2): bending about y, torsion about x
    expect = {"middle_floor.ry": 2.886e6, "middle_floor.rx": 4.320e6, "rear_floor.ry": 3.584e6, "rear_floor.rx": 2.917e6}
    for joint, k in expect.items():
        assert mjm.joint(joint).stiffness[0] == pytest.approx(k, rel=1e-12)


def test_tendons_rest_at_spring_length(model, mjm):
    d = mujoco.MjData(mjm)
    mujoco.mj_forward(mjm, d)
    np.testing.assert_allclose(d.ten_length, model.solver.connector_length, rtol=1e-13)
    np.testing.assert_allclose(d.qfrc_passive, 0.0, atol=1e-6)  # no preload


def test_gas_torque_motor_on_powertrain_pitch(mjm):
    assert mjm.joint(mjm.actuator("gas_torque").trnid[0]).name == "powertrain.ry"
    assert mjm.opt.gravity.tolist() == [0, 0, 0]


def test_committed_mjcf_matches_generator(model):
    committed = (ROOT / "models" / "suv_idle.xml").read_text()
    assert committed == mjcf.generate(model), "models/suv_idle.xml is stale: run `uv run suv-mj export-mjcf --out models/suv_idle.xml --force`"


def test_committed_mjcf_compiles(model):
    assert mujoco.MjModel.from_xml_path(str(DEFAULT_MODEL_PATH.with_suffix(".xml"))).nv == model.structure.size


def test_locked_submodel_keeps_only_free_joints(model):
    sub = mjcf.compile_model(model, free=["intercooler.z"], drive="intercooler.z")
    assert sub.nv == 1 and sub.joint(0).name == "intercooler.z"
