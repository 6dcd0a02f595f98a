"""Hand-built MuJoCo rigs for the connector characteristics' tests: a block on a vertical slide (and optionally a
pitch hinge) hung on connectors to the ground, driven by a force, with MuJoCo's steady-state harmonic."""

from __future__ import annotations

import math

import mujoco
import numpy as np
from lxml import etree

from suv_mj.dynamics import simulate, spectrum

BLOCK_AT = np.array([0.0, 0.0, 0.5])


def rig(mass: float, build, *, pitch_inertia: float | None = None, timestep: float = 1e-3, integrator: str = "RK4",
        gravity: float = 0.0) -> mujoco.MjModel:
    """A block of ``mass`` (kg) at BLOCK_AT on a z slide (and a y hinge when ``pitch_inertia`` is given), with a
    force motor on the slide; ``build(tendon, elements, origins)`` writes its connectors (body names "world",
    "block")."""
    root = etree.Element("mujoco", model="rig")
    etree.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
    opt = etree.SubElement(root, "option", timestep=repr(timestep), integrator=integrator,
                           gravity=f"0 0 {-gravity!r}")
    etree.SubElement(opt, "flag", contact="disable", constraint="disable", autoreset="disable")
    world = etree.SubElement(root, "worldbody")
    block = etree.SubElement(world, "body", name="block", pos=" ".join(format(float(x), ".15g") for x in BLOCK_AT))
    etree.SubElement(block, "joint", name="z", type="slide", axis="0 0 1")
    if pitch_inertia is not None:
        etree.SubElement(block, "joint", name="ry", type="hinge", axis="0 1 0")
    iy = pitch_inertia or 1.0
    etree.SubElement(block, "inertial", pos="0 0 0", mass=repr(mass), diaginertia=f"{iy!r} {iy!r} {iy!r}")
    tendon = etree.SubElement(root, "tendon")
    build(tendon, {"world": world, "block": block}, {"world": np.zeros(3), "block": BLOCK_AT})
    act = etree.SubElement(root, "actuator")
    etree.SubElement(act, "motor", name="drive", joint="z", gear="1")
    return mujoco.MjModel.from_xml_string(etree.tostring(root, encoding="unicode"))


def harmonic_response(mjm: mujoco.MjModel, force: float, frequency: float, *, steps_per_period: int = 36,
                      settle_periods: int, window_periods: int) -> complex:
    """Peak complex amplitude of the block's z (m) at ``frequency`` under force·sin(2πft) (N), from rest, over the
    last ``window_periods`` after ``settle_periods`` (time step 1/(f·steps_per_period), MuJoCo's rollout)."""
    from mujoco import rollout

    dt = 1.0 / (frequency * steps_per_period)
    mjm.opt.timestep = dt
    n = (settle_periods + window_periods) * steps_per_period
    data = mujoco.MjData(mjm)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(mjm, spec))
    mujoco.mj_getState(mjm, data, state, spec)
    ctrl = simulate.zoh_samples(force, frequency, dt, 0, n)
    states, _ = rollout.rollout(mjm, data, state[None], ctrl[None, :, None])
    z = np.concatenate([[state[1]], states[0, :-1, 1]])  # qpos[0] at the start of each step
    assert np.all(np.isfinite(z)), "the rig diverged"
    return spectrum.harmonic(z[-window_periods * steps_per_period:], window_periods)


def db(x) -> float:
    return 20.0 * math.log10(abs(x))


def slowest_decay(network, mass: float) -> float:
    """min |Re λ| (1/s) of the block (mass on end b, end a held) on ``network``: how long a run from rest must
    settle before its steady state is read."""
    M, C, K = (A[1:, 1:].copy() for A in network.matrices())
    M[0, 0] += mass
    n = len(M)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    return float(np.min(np.abs(np.linalg.eigvals(A).real)))


def settle_periods(network, mass: float, frequency: float, decades: float = 6.0) -> int:
    """Periods at ``frequency`` for the slowest transient to fall by ``decades`` decades."""
    return int(math.ceil(decades * math.log(10) / slowest_decay(network, mass) * frequency))
