"""Generate the MJCF of a `Model` (lxml) from its declared structure, and compile it.

Bodies sit at their mass centres with axes parallel to the global frame. A root body (no joint above it) is a
child of the world with one joint per motion its ``dofs`` name (slides along x, y, z, hinges about x, y, z through
its mass centre); a joint's child is nested in its parent's body with one hinge per rotation the joint frees, at
the joint's point, whose stiffness and damping are the joint's (the paper's floor: the middle floor hangs from the
front floor at C1, the rear floor from the middle floor at C2, bending and torsion hinges). Joints are named
``<body>.<axis>``. Connectors (mounts, bushings, hoses, suspension springs) are spatial tendons between two sites
on their line of action, with the rest length as spring length (no preload). Gravity is off: the model is linear
about static equilibrium, as in the paper.

A connector group with a characteristic (issue 35) is written as its realisation
(:mod:`suv_mj.dynamics.connector_mjcf`): a table or a hydromount as its network, internal nodes on slides with
their inerters as armature (:func:`suv_mj.dynamics.realisation.realisations`, made at the model's step); a force
curve as deadband tendons about its operating point (:mod:`suv_mj.dynamics.operating_point`: the static loads are
carried by the preloads at the declared geometry, so gravity stays off). ``realise=False`` writes every connector
as one linear tendon instead, a curve's at its tangent stiffness there: the model the frequency domain linearises
(the tables' K*(ω) then enter exactly, :mod:`suv_mj.dynamics.frequency_dependent`). A file without
characteristics gives the same MJCF either way.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np
from lxml import etree

from ..model import GROUND, Model, ModelError

__all__ = ["SEAT_ACCEL", "SEAT_POS", "body_colours", "compile_model", "coordinate_columns", "generate", "joint_name",
           "patch_model", "write"]

SEAT_ACCEL = "seat.accel"
#: MuJoCo's integrator enum of each ``solver.integrator``.
_INTEGRATOR = {"RK4": "mjINT_RK4", "Euler": "mjINT_EULER", "implicit": "mjINT_IMPLICIT",
               "implicitfast": "mjINT_IMPLICITFAST"}
SEAT_POS = "seat.pos"

_AXES = {"x": ("slide", "1 0 0"), "y": ("slide", "0 1 0"), "z": ("slide", "0 0 1"),
         "rx": ("hinge", "1 0 0"), "ry": ("hinge", "0 1 0"), "rz": ("hinge", "0 0 1")}
#: Display colours, by order of appearance: parts that hang on connectors alone drawn solid, bodies of a joint
#: tree (a body floor in segments) translucent, so that connectors and the seat behind them stay visible.
_SOLID_COLOURS = ("0.35 0.35 0.40 0.9", "0.75 0.30 0.20 0.9", "0.20 0.45 0.75 0.9", "0.30 0.60 0.30 0.9",
                  "0.70 0.55 0.15 0.9", "0.55 0.30 0.60 0.9", "0.25 0.60 0.65 0.9", "0.65 0.40 0.35 0.9")
_TREE_COLOURS = ("0.60 0.62 0.55 0.5", "0.55 0.60 0.62 0.5", "0.62 0.58 0.55 0.5", "0.58 0.55 0.62 0.5",
                 "0.55 0.62 0.58 0.5", "0.62 0.55 0.55 0.5")
_TENDON_RGBA = {"mount": "0.9 0.6 0.1 1", "bushing": "0.1 0.7 0.3 1", "hose": "0.2 0.5 0.9 1",
                "suspension": "0.6 0.2 0.7 1"}


def joint_name(body: str, dof: str) -> str:
    """MJCF name of a coordinate, e.g. ``powertrain.ry``; a joint child's hinges are relative to its parent."""
    return f"{body}.{dof}"


def body_colours(model: Model) -> dict[str, str]:
    """The display colour (MJCF rgba) of each body: solid for parts on connectors, translucent in a joint tree."""
    st = model.structure
    in_tree = {b for b in st.bodies if b in st.joint_of or b in st.parent.values()}
    out, solid, tree = {}, 0, 0
    for b in st.bodies:
        if b in in_tree:
            out[b], tree = _TREE_COLOURS[tree % len(_TREE_COLOURS)], tree + 1
        else:
            out[b], solid = _SOLID_COLOURS[solid % len(_SOLID_COLOURS)], solid + 1
    return out


def _extent(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """The corners (m, global) of the box that holds every body's box (mass centre ± size/2) and every point the
    model places: the view, the camera's distance and the ground are sized from the vehicle, not one car."""
    pts = [p for b in model.bodies.values() for p in (b.com - b.size / 2, b.com + b.size / 2, *b.measurement_points)]
    pts += [p for c in model.connectors for p in c.points] + [j.point for j in model.joints] + [model.seat.point]
    pts = np.array(pts, float)
    return pts.min(axis=0), pts.max(axis=0)


def _f(x: float) -> str:
    return format(float(x), ".15g")


def _v(a: Iterable[float]) -> str:
    return " ".join(_f(x) for x in a)


def generate(model: Model, *, free: Iterable[str] | None = None, drive: str | None = None,
             probe: tuple[str, Iterable[float]] | None = None, realise: bool = True) -> str:
    """The MJCF document for ``model`` as a string.

    Parameters
    ----------
    model : Model
        The validated model.
    free : iterable of str, optional
        Joint names to keep (default: all of ``model.structure.coordinates``). Left-out coordinates are locked
        (their joint is omitted), for sub-models with closed-form answers.
    drive : str, optional
        The joint the ``gas_torque`` motor acts on; default the model's drive (``excitation.drive``).
    probe : (body, point), optional
        Put the accelerometer site at this global point on this body instead of the driver seat.
    realise : bool
        Write each characteristic as its time-domain realisation (default); False: every connector as one linear
        tendon (module docstring).
    """
    st = model.structure
    drive = st.drive if drive is None else drive
    free_set = set(st.coordinates) if free is None else set(free)
    unknown = free_set - set(st.coordinates)
    if unknown:
        raise ValueError(f"unknown joints: {sorted(unknown)}")
    if drive not in free_set:
        raise ValueError(f"the driven joint {drive} is locked")
    s = model.solver
    root = etree.Element("mujoco", model=model.name or "model")
    root.append(etree.Comment(f" generated by suv_mj.dynamics.mjcf from {Path(model.source).name} "
                              f"(model digest {model.digest[:16]}); edit the TOML, not this file "))
    etree.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
    opt = etree.SubElement(root, "option", timestep=_f(1.0 / (model.excitation.frequency * s.steps_per_period)),
                           integrator=s.integrator, gravity="0 0 0")
    # No contacts or constraints exist in this model; with auto-reset off an unstable step gives NaN, which the
    # simulation reports, instead of a silent reset to rest.
    etree.SubElement(opt, "flag", contact="disable", constraint="disable", autoreset="disable")
    visual = etree.SubElement(root, "visual")
    etree.SubElement(visual, "global", offwidth="1280", offheight="720")
    lo, hi = _extent(model)
    centre = (lo + hi) / 2
    etree.SubElement(root, "statistic", center=_v(np.round(centre, 3)), extent=_f(round(float(np.max(hi - lo)), 3)))
    default = etree.SubElement(root, "default")
    etree.SubElement(default, "geom", contype="0", conaffinity="0", group="1")
    etree.SubElement(default, "site", size="0.012", group="3")
    etree.SubElement(default, "joint", limited="false", armature="0")

    world = etree.SubElement(root, "worldbody")
    etree.SubElement(world, "light", pos="0 0 6", dir="0 0 -1", directional="true")
    half = np.round((hi[:2] - lo[:2]) / 2 + 0.5, 3)  # the vehicle's footprint and half a metre around it
    etree.SubElement(world, "geom", name="ground", type="plane", size=_v([*half, 0.05]),
                     pos=_v([*np.round(centre[:2], 3), 0.0]), rgba="0.85 0.85 0.85 1", group="0")
    elements = {GROUND: world}
    origin = {GROUND: np.zeros(3)}
    joints = {j.child: j for j in model.joints}
    colours = body_colours(model)
    for name in st.bodies:  # depth first: a parent is written before the bodies that hang from it
        body = model.bodies[name]
        parent = st.parent.get(name, GROUND)
        el = etree.SubElement(elements[parent], "body", name=name, pos=_v(body.com - origin[parent]))
        elements[name], origin[name] = el, body.com
        # Joints before inertial and geoms keeps the file in MuJoCo's canonical order.
        for dof in st.dofs[name]:
            jname = joint_name(name, dof)
            if jname not in free_set:
                continue
            jtype, axis = _AXES[dof]
            attrs = {"name": jname, "type": jtype, "axis": axis}
            if name in joints:  # a joint's hinge, at the joint's point, with the joint's stiffness and damping
                j = joints[name]
                h = j.hinges[dof]
                attrs.update(pos=_v(j.point - body.com), stiffness=_f(h.stiffness), damping=_f(h.damping))
            etree.SubElement(el, "joint", **attrs)
        I = body.inertia
        etree.SubElement(el, "inertial", pos="0 0 0", mass=_f(body.mass),
                         fullinertia=_v([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
        etree.SubElement(el, "geom", name=f"{name}.box", type="box", size=_v(body.size / 2), rgba=colours[name])
        for i, p in enumerate(body.measurement_points):
            etree.SubElement(el, "site", name=f"{name}.point.{i}", pos=_v(p - body.com))

    half = s.connector_length / 2
    tendon = etree.SubElement(root, "tendon")
    characteristics = _Characteristics(model) if model.characterised else None
    for c in model.connectors:
        if c.characteristic is not None and realise:
            characteristics.write(c, tendon, elements, origin, _TENDON_RGBA[c.kind])
            continue
        rates = characteristics.linear_rates(c) if c.characteristic is not None else [c.stiffness] * c.count
        for i, (p, e) in enumerate(zip(c.points, c.directions)):
            name = f"{c.key}.{i}"
            for end, body, sign in (("a", c.body_a, -1.0), ("b", c.body_b, 1.0)):
                etree.SubElement(elements[body], "site", name=f"{name}.{end}", pos=_v(p + sign * half * e - origin[body]))
            t = etree.SubElement(tendon, "spatial", name=name, stiffness=_f(rates[i]), damping=_f(c.damping),
                                 springlength=_f(s.connector_length), width="0.006", rgba=_TENDON_RGBA[c.kind])
            etree.SubElement(t, "site", site=f"{name}.a")
            etree.SubElement(t, "site", site=f"{name}.b")

    pbody, ppoint = probe if probe is not None else (model.seat.body, model.seat.point)
    etree.SubElement(elements[pbody], "site", name="seat", pos=_v(np.asarray(ppoint, float) - origin[pbody]),
                     size="0.03", rgba="1 0 0 1", group="2")
    act = etree.SubElement(root, "actuator")
    etree.SubElement(act, "motor", name="gas_torque", joint=drive, gear="1")
    sensor = etree.SubElement(root, "sensor")
    etree.SubElement(sensor, "accelerometer", name=SEAT_ACCEL, site="seat")
    etree.SubElement(sensor, "framepos", name=SEAT_POS, objtype="site", objname="seat")
    return etree.tostring(root, pretty_print=True, xml_declaration=False, encoding="unicode")


class _Characteristics:
    """The realisations of one model's characterised connector groups, made once per generated document."""

    def __init__(self, model: Model):
        from .operating_point import operating_point

        self.model = model
        self.point = operating_point(model)
        self._networks = None

    @property
    def networks(self):
        if self._networks is None:
            from .realisation import realisations

            self._networks = {k: r.network for k, r in realisations(self.model).items()}
        return self._networks

    def linear_rates(self, c) -> list[float]:
        """Each instance's rate in the linear model: a curve's tangent at its operating point, else the group's
        constant (reference) stiffness."""
        if c.characteristic.frequency_dependent:
            return [c.stiffness] * c.count
        return [float(k) for k in self.point.tangent(c.key)]

    def write(self, c, tendon, elements, origin, rgba: str) -> None:
        """Each instance of group ``c`` as its realisation (:mod:`~suv_mj.dynamics.connector_mjcf`)."""
        from .connector_mjcf import force_curve_elements, network_elements

        length = self.model.solver.connector_length
        law = c.characteristic.law
        x0 = self.point.connectors[c.key].deflection
        for i, (p, e) in enumerate(zip(c.points, c.directions)):
            args = (tendon, elements, origin, f"{c.key}.{i}", c.body_a, c.body_b, p, e, length)
            if c.characteristic.frequency_dependent:
                network_elements(*args, self.networks[c.key], rgba=rgba)
                continue
            try:
                force_curve_elements(*args, law.about(float(x0[i])), c.damping, rgba=rgba)
            except ValueError as exc:
                raise ModelError(f"{self.model.source}: solver.connector_length: {length:g} m is too short for "
                                 f"{c.key}.force_curve about its operating point ({exc})") from None


def coordinate_columns(mj_model, model: Model) -> np.ndarray:
    """The qpos (= qvel) index of each of ``model``'s coordinates in ``mj_model`` (``model.structure.coordinates``
    order): the realisations' node joints sit among them, in MuJoCo's depth-first body order."""
    return np.array([mj_model.joint(name).qposadr[0] for name in model.structure.coordinates], dtype=int)


def compile_model(model: Model, **kwargs):
    """Generate and compile: a ``mujoco.MjModel`` (kwargs as :func:`generate`)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(generate(model, **kwargs))


def patch_model(mj_model, model: Model) -> None:
    """Copy ``model``'s masses, inertias, stiffnesses, dampings, time step and integrator into a compiled
    ``mj_model`` in place.

    The what-if path for the time domain: no MJCF is regenerated or recompiled. ``mj_model`` must have
    been compiled from a model with the same geometry and structure (all its joints). A connector group with a
    characteristic keeps its compiled realisation (network nodes, deadband tendons): a variant that changes it, or
    the time step its network was made for, is compiled anew (:meth:`suv_mj.dynamics.context.ModelContext.plan`).
    """
    import mujoco

    for name, body in model.bodies.items():
        b = mj_model.body(name)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, b.iquat)
        R = R.reshape(3, 3)
        D = R.T @ body.inertia @ R  # in the compiled principal frame
        if np.max(np.abs(D - np.diag(np.diag(D)))) > 1e-9 * np.max(np.abs(D)):
            raise ValueError(f"{name}.inertia: its principal axes changed; regenerate the MJCF instead of patching")
        b.mass[0] = body.mass
        b.inertia[:] = np.diag(D)
    for c in model.connectors:
        if c.characteristic is not None:  # its realisation stays as compiled: a variant of it is compiled anew
            continue
        for i in range(c.count):
            t = mj_model.tendon(f"{c.key}.{i}").id
            mj_model.tendon_stiffness[t] = c.stiffness
            mj_model.tendon_damping[t] = c.damping
    for j in model.joints:
        for axis, h in j.hinges.items():
            jnt = mj_model.joint(joint_name(j.child, axis))
            jnt.stiffness[0] = h.stiffness
            mj_model.dof_damping[jnt.dofadr[0]] = h.damping
    mj_model.opt.timestep = 1.0 / (model.excitation.frequency * model.solver.steps_per_period)
    mj_model.opt.integrator = getattr(mujoco.mjtIntegrator, _INTEGRATOR[model.solver.integrator])
    data = mujoco.MjData(mj_model)
    mujoco.mj_setConst(mj_model, data)  # derived constants (e.g. body_invweight) follow the new inertias


def write(model: Model, path: str | Path) -> Path:
    """Write the MJCF atomically (temporary file, then rename)."""
    from ..util.io import atomic_write_text

    return atomic_write_text(Path(path), generate(model))
