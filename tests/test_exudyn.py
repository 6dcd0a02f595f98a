"""A multibody code no one here wrote: the shipped vehicles rebuilt in Exudyn give the same natural frequencies.

Each body is an Exudyn rigid body (six coordinates, mass and inertia tensor at its mass centre); a root body's
locked motions are a generic joint to the ground at its mass centre, a joint child hangs from its parent by a
generic joint at the joint's point that locks the translations and the rotations the joint does not free, each
freed rotation with a torsional spring; each connector instance is an Exudyn spring-damper between the same two
points as MuJoCo's tendon. Exudyn's undamped eigenvalues of the constrained system (``ComputeODE2Eigenvalues``,
null-space projection of the constraints) are compared with MuJoCo's linearisation.

Exudyn is a test-only dependency (the ``dev`` group, which ``uv run pytest`` installs): the comparison always runs.
"""

from __future__ import annotations


import numpy as np
import pytest

from suv_mj.dynamics import assembly, linear
from suv_mj.model import GROUND, load, loads
from helpers import MODELS, random_vehicle

SHIPPED = ["suv_idle.toml", "suv_idle_modal.toml", "examples/suv_6dof_powertrain.toml", "examples/compact_3cyl.toml"]

import exudyn as exu

_LOCK = {"x": 0, "y": 1, "z": 2, "rx": 3, "ry": 4, "rz": 5}


def exudyn_frequencies(model) -> np.ndarray:
    """Undamped natural frequencies (Hz, ascending) of ``model`` built in Exudyn from its structure."""
    from exudyn.utilities import ObjectJointGeneric, MarkerBodyRigid, RigidBodyInertia  # noqa: F401

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.CreateGround(referencePosition=[0.0, 0.0, 0.0])
    bodies = {GROUND: ground}
    for name, b in model.bodies.items():
        bodies[name] = mbs.CreateRigidBody(
            inertia=RigidBodyInertia(mass=b.mass, inertiaTensor=np.asarray(b.inertia)),
            referencePosition=list(b.com), gravity=[0.0, 0.0, 0.0],
            nodeType=exu.NodeType.RotationRotationVector)
    st = model.structure

    def marker(body: str, point) -> int:
        origin = np.zeros(3) if body == GROUND else model.bodies[body].com
        return mbs.AddMarker(MarkerBodyRigid(bodyNumber=bodies[body], localPosition=list(np.asarray(point) - origin)))

    joints = {j.child: j for j in model.joints}
    for name, b in model.bodies.items():
        if name in joints:  # hangs from its parent: translations and the rotations it does not free are locked
            j = joints[name]
            locked = [1, 1, 1] + [0 if a in j.hinges else 1 for a in ("rx", "ry", "rz")]
            pair = [marker(j.parent, j.point), marker(name, j.point)]
            mbs.AddObject(ObjectJointGeneric(markerNumbers=pair, constrainedAxes=locked))
            for axis, h in j.hinges.items():
                e = np.zeros(3)
                e[_LOCK[axis] - 3] = 1.0
                mbs.CreateTorsionalSpringDamper(itemNumbers=[bodies[j.parent], bodies[name]], position=list(j.point),
                                                axis=list(e), stiffness=h.stiffness, damping=h.damping)
        else:  # a root body: the motions it does not have are locked at its mass centre
            locked = [0 if a in st.dofs[name] else 1 for a in _LOCK]
            if any(locked):
                mbs.AddObject(ObjectJointGeneric(markerNumbers=[marker(GROUND, b.com), marker(name, b.com)],
                                                 constrainedAxes=locked))
    half = model.solver.connector_length / 2
    for c in model.connectors:
        for p, e in zip(c.points, c.directions):
            a, bb = p - half * e, p + half * e  # MuJoCo's tendon sites
            local = [a - (np.zeros(3) if c.body_a == GROUND else model.bodies[c.body_a].com),
                     bb - model.bodies[c.body_b].com]
            mbs.CreateSpringDamper(itemNumbers=[bodies[c.body_a], bodies[c.body_b]],
                                   localPosition0=list(local[0]), localPosition1=list(local[1]),
                                   referenceLength=model.solver.connector_length,
                                   stiffness=c.stiffness, damping=c.damping)
    mbs.Assemble()
    settings = exu.SimulationSettings()
    w2, _ = mbs.ComputeODE2Eigenvalues(simulationSettings=settings, useAbsoluteValues=True)
    f = np.sqrt(np.sort(np.abs(np.asarray(w2, float)))) / (2 * np.pi)
    return f[-st.size:]  # the locked directions come back as (numerically) zero roots, if any


@pytest.mark.parametrize("name", SHIPPED)
def test_exudyn_eigenvalues_match_ours(name):
    """Exudyn's ω² within 1e-6 of the numpy assembly's and of MuJoCo's (whose finite-difference floor, 1e-10 of
    the largest ω², matters only for the 6-DOF example's 0.14 Hz mode: tests/test_structure.py)."""
    model = load(MODELS / name)
    mujoco = linear.modes(linear.linearize(model)).frequency_hz
    numpy_ = linear.modes(assembly.assemble(model)).frequency_hz
    theirs = exudyn_frequencies(model)
    assert len(theirs) == len(mujoco) == model.structure.size
    np.testing.assert_allclose(theirs ** 2, numpy_ ** 2, rtol=1e-6)
    np.testing.assert_allclose(theirs ** 2, mujoco ** 2, rtol=1e-6, atol=1e-10 * mujoco[-1] ** 2)


@pytest.mark.parametrize("seed", range(6))
def test_exudyn_eigenvalues_of_random_structures(seed):
    """Random trees of bodies, joints (to the ground too) and mounts, as tests/test_structure.py builds them."""
    model = loads(random_vehicle(seed), f"random{seed}.toml")
    numpy_ = linear.modes(assembly.assemble(model)).frequency_hz
    theirs = exudyn_frequencies(model)
    assert len(theirs) == model.structure.size
    np.testing.assert_allclose(theirs ** 2, numpy_ ** 2, rtol=1e-6)
