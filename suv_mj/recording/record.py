"""Rerun recordings (.rrd) of a run: the vehicle in 3D, signals, seat spectrum, mode shapes and the ODS, with a layout.

One recording holds, on the ``sim_time`` timeline, the bodies (boxes) and connectors (lines coloured by kind)
moving with the simulated motion magnified by a stated factor, the gas torque, the seat acceleration and the
vertical force each path carries into the floor; as static data the seat spectrum with the idle frequency
marked and the mode list; looped on the same timeline (one cycle in :data:`PHASE_FRAMES` frames) every mode
shape and the operating deflection shape at the idle frequency. Bodies, joints and connectors are drawn where the
model puts them (:mod:`suv_mj.model.boxes`). A stored blueprint lays these out.
"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..dynamics import linear, spectrum
from ..analyses import ods
from ..analyses.cabin import floor_bodies
from ..analyses.plots import second_harmonic
from ..model.boxes import body_boxes, hinge_axes
from ..analyses.context import AnalysisContext, context_of
from ..analyses.shape_views import DISPLAY_SHARE, peak_point_motion, vehicle_box
from ..model import CONNECTOR_KINDS, Model
from ..dynamics.simulate import HarmonicRun
from ..util.numbers import fixed, shortest, signed, significant
from ..util.errors import SuvMjError
from .mount_record import log_mount_loops

__all__ = ["save_idle_recording", "AGGREGATION", "FORCE_PATHS", "MODE_CYCLE_S", "PHASE_FRAMES",
           "PLAYBACK_SPEED", "RECORDING_NAME", "SPECTRUM_RANGE_DB", "TIMELINE", "RecordingError", "Scene", "blueprint",
           "DRAWING", "camera", "connector_anchors", "display_magnifications", "find_recording", "floor_forces", "force_axis",
           "log_scene", "mode_groups", "rest_coordinates",
           "open_viewer", "signal_axis", "signal_ranges", "quaternions_xyzw", "record_run", "recording_file", "rigid_transforms", "scene_kinematics"]

TIMELINE = "sim_time"
#: Frames per animated cycle of a mode shape or of the ODS.
PHASE_FRAMES = 24
#: Path name of each connector kind: the forces into the floor are summed by kind (a kind with no connector into the
#: floor, the paper's hoses, has no path).
FORCE_PATHS = {"mount": "mounts", "bushing": "bushings", "hose": "hoses", "suspension": "suspension"}
#: The file name of the recording in a run folder.
RECORDING_NAME = "recording.rrd"
#: Playback speed stored in the blueprint (fraction of real time).
PLAYBACK_SPEED = 0.05
#: Seconds a viewer takes to play one cycle of a mode or of the ODS: they loop on ``sim_time`` beside the run, one
#: cycle every ``MODE_CYCLE_S × PLAYBACK_SPEED`` simulated seconds, so that every tab plays on the one timeline.
MODE_CYCLE_S = 2.0
#: How series are drawn when a pixel holds many samples: its minimum and its maximum, the true envelope (Rerun's
#: default averages the two, which draws an oscillation as a flat line near zero).
AGGREGATION = "MinMax"
#: Lowest level drawn in the spectrum plot, below its peak (dB).
SPECTRUM_RANGE_DB = 100.0
SPECTRUM_MAX_HZ = 100.0  # the band a reviewer needs: rigid modes to a few idle harmonics



def _path_label(model: Model, kind: str) -> str:
    """A force path's legend: the kind, after the bodies off the floor its connectors join to it ("powertrain
    mounts", "radiator/intercooler bushings" on the paper's vehicle; "suspension" from the ground)."""
    floor = set(floor_bodies(model))
    ends = [b for c in model.connectors if c.kind == kind for b in (c.body_a, c.body_b)
            if ({c.body_a, c.body_b} & floor) and b not in floor and b in model.bodies]
    plural = FORCE_PATHS[kind]
    return f"{'/'.join(dict.fromkeys(ends))} {plural}" if ends else plural


def _label_offsets(model: Model) -> dict[str, np.ndarray]:
    """Where each body's name is written, in half box sizes from its centre: the front end is crowded, so the labels
    go to faces the front-three-quarter camera sees apart — the first body off the floor above its box, the others
    in front of theirs (alternately high and low), the floor's bodies on their left sides (the first low)."""
    floor = floor_bodies(model)
    out, off, on = {}, 0, 0
    for name in model.bodies:
        if name in floor:
            out[name] = np.array([0.0, 1.0, -1.0 if on == 0 else 1.0])
            on += 1
        else:
            out[name] = np.array([0.0, 0.0, 1.15]) if off == 0 else np.array([1.0, 0.0, 1.2 if off % 2 else -1.4])
            off += 1
    return out


class RecordingError(SuvMjError, ValueError):
    """A path that is not a recording or a run folder holding one."""


# ------------------------------------------------------------------------------------------------ kinematics
@dataclass(frozen=True, eq=False)
class Scene:
    """Magnified 3D geometry for each row of a qpos array.

    ``poses`` ``{body: (translation (n,3) m, rotation vector (n,3) rad)}`` of each body's mass centre;
    ``connectors`` (n, m, 2, 3) end points a, b (m), on ``body_a`` and ``body_b``, of the m connector instances
    ``connector_names`` (``<connector key>.<i>``) of kinds ``connector_kinds``; ``seat`` (n, 3) position (m) of the
    seat site.
    Displacements and rotations relative to rest are multiplied by ``magnification``.
    """

    poses: dict
    connectors: np.ndarray
    connector_names: tuple[str, ...]
    connector_kinds: tuple[str, ...]
    seat: np.ndarray
    magnification: float


def connector_anchors(model: Model, *, context: AnalysisContext | None = None
                      ) -> tuple[np.ndarray, tuple[tuple[str, str], ...]]:
    """Where each connector instance is drawn at rest: the two MJCF sites of its tendon, the spring MuJoCo
    simulates.

    The model gives a connector one point on its line of action; the MJCF places site a on ``body_a`` and site b
    on ``body_b`` ``solver.connector_length`` apart along that line, centred on the point, so the line drawn has
    the tendon's true length and ends (a ground end is a site of the world). Read from the compiled model
    (``context``'s, or compiled here). Returns the end points (m, 2, 3) in metres (ends a, b) and the two body
    names of each instance.
    """
    return _sites_at_rest(model, context_of(model, context).mj_model)


def _site_ids(model: Model, mjm) -> np.ndarray:
    """MuJoCo ids (m, 2) of every connector instance's sites a and b (the tendon's ends, as mjcf names them)."""
    names = [f"{c.key}.{i}" for c in model.connectors for i in range(c.count)]
    return np.array([[mjm.site(f"{n}.{end}").id for end in "ab"] for n in names], int).reshape(-1, 2)


def _sites_at_rest(model: Model, mjm) -> tuple[np.ndarray, tuple[tuple[str, str], ...]]:
    import mujoco

    data = mujoco.MjData(mjm)
    mujoco.mj_kinematics(mjm, data)
    owners = tuple((c.body_a, c.body_b) for c in model.connectors for _ in range(c.count))
    return data.site_xpos[_site_ids(model, mjm)].copy(), owners


def rest_coordinates(model: Model, mj_model) -> np.ndarray:
    """The rest position of ``model``'s coordinates in ``mj_model`` (its ``qpos0`` without the realisations' nodes)."""
    from ..dynamics.mjcf import coordinate_columns

    return mj_model.qpos0[coordinate_columns(mj_model, model)]


def scene_kinematics(model: Model, qpos: np.ndarray, magnification: float, *,
                     context: AnalysisContext | None = None) -> Scene:
    """Body poses, connector end points and the seat for each row of ``qpos`` (m, rad), magnified about rest.

    MuJoCo's own forward kinematics (``mj_kinematics``) places every body and site; the magnification is
    applied afterwards, so the scene is the true (µm) motion scaled up, not a linearisation of it. Each
    connector is drawn between its tendon's two sites (:func:`connector_anchors`), each carried by its own body.
    ``context`` (``model``'s analyses) supplies the compiled model, which saves a compile when several scenes are
    built.
    """
    import mujoco

    mjm = context_of(model, context).mj_model
    data = mujoco.MjData(mjm)
    names = tuple(f"{c.key}.{i}" for c in model.connectors for i in range(c.count))
    kinds = tuple(c.kind for c in model.connectors for _ in range(c.count))
    sites = _site_ids(model, mjm)
    seat_id = mjm.site("seat").id
    mujoco.mj_kinematics(mjm, data)
    rest_seat = data.site_xpos[seat_id].copy()
    anchors = data.site_xpos[sites].copy()
    ids = {b: mjm.body(b).id for b in model.bodies}
    n = len(qpos)
    from ..dynamics.mjcf import coordinate_columns  # a realised mount's nodes among the joints: the bodies' own

    cols = coordinate_columns(mjm, model) if mjm.nq > np.shape(qpos)[1] else slice(None)
    poses = {b: (np.empty((n, 3)), np.empty((n, 3))) for b in model.bodies}
    ends = np.empty((n, *anchors.shape))
    seat = np.empty((n, 3))
    rotvec = np.empty(3)
    for k, q in enumerate(qpos):
        data.qpos[cols] = q
        mujoco.mj_kinematics(mjm, data)
        for b, i in ids.items():
            com = model.bodies[b].com
            poses[b][0][k] = com + magnification * (data.xpos[i] - com)
            mujoco.mju_quat2Vel(rotvec, data.xquat[i], 1.0)
            poses[b][1][k] = magnification * rotvec
        ends[k] = data.site_xpos[sites]
        seat[k] = data.site_xpos[seat_id]
    ends = anchors + magnification * (ends - anchors)
    seat = rest_seat + magnification * (seat - rest_seat)
    return Scene(poses, ends, names, kinds, seat, magnification)


def _repeated(scene: Scene, times: int) -> Scene:
    """``scene``'s frames played ``times`` times over (a cycle looped on a timeline)."""
    return Scene({b: (np.tile(t, (times, 1)), np.tile(r, (times, 1))) for b, (t, r) in scene.poses.items()},
                 np.tile(scene.connectors, (times, 1, 1, 1)), scene.connector_names, scene.connector_kinds,
                 np.tile(scene.seat, (times, 1)), scene.magnification)


def floor_forces(model: Model, sys: linear.LinearSystem, qpos: np.ndarray, qvel: np.ndarray) -> dict[str, np.ndarray]:
    """Vertical force (N, +z up) each path carries into the floor, for each row of ``qpos``/``qvel``.

    A connector's tension is k·ΔL + c·dΔL/dt (MuJoCo's tendon force with the opposite sign), with ΔL = J q
    from the linear connector rows. It pulls its ``body_a`` end along the unit vector a→b and its ``body_b``
    end back; the floor (:func:`suv_mj.analyses.cabin.floor_bodies`) is its ``body_a`` or its ``body_b``.
    Returns {path of a kind with a connector into the floor (:data:`FORCE_PATHS`, the paper's ``mounts``,
    ``bushings``, ``suspension``)} → (n,).
    """
    floor = set(floor_bodies(model))
    into = [c for c in model.connectors if (c.body_a in floor) != (c.body_b in floor)]
    out = {FORCE_PATHS[k]: np.zeros(len(qpos)) for k in CONNECTOR_KINDS if any(c.kind == k for c in into)}
    for c in into:
        sign = 1.0 if c.body_a in floor else -1.0
        for i in range(c.count):
            row = sys.connector_rows[f"{c.key}.{i}"]
            tension = c.stiffness * (qpos @ row) + c.damping * (qvel @ row)
            out[FORCE_PATHS[c.kind]] += sign * c.directions[i][2] * tension
    return out


def quaternions_xyzw(rotvec: np.ndarray) -> np.ndarray:
    """Unit quaternions (n, 4), Rerun's x, y, z, w order, of rotation vectors (n, 3) rad."""
    angle = np.linalg.norm(rotvec, axis=1)
    axis = np.divide(rotvec, angle[:, None], out=np.zeros_like(rotvec), where=angle[:, None] > 0)
    return np.column_stack([axis * np.sin(angle / 2)[:, None], np.cos(angle / 2)])


def rigid_transforms(com: np.ndarray, translation: np.ndarray, rotvec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rerun ``Transform3D`` (translation (n,3), quaternion xyzw (n,4)) moving a box drawn at rest about ``com``.

    x' = R x + t with t = c' − R·com puts the mass centre at ``translation`` c' and turns the box about it.
    """
    rotvec = np.asarray(rotvec, float)
    com = np.asarray(com, float)
    angle = np.linalg.norm(rotvec, axis=1)[:, None]
    k = np.divide(rotvec, angle, out=np.zeros_like(rotvec), where=angle > 0)
    # Rodrigues: R c = c cos θ + (k × c) sin θ + k (k·c)(1 − cos θ), for every row at once (numpy, no scipy)
    rc = com * np.cos(angle) + np.cross(k, com) * np.sin(angle) + k * (k @ com)[:, None] * (1 - np.cos(angle))
    return translation - rc, quaternions_xyzw(rotvec)


# ------------------------------------------------------------------------------------------------ logging
#: How the 3D scenes draw the vehicle (said in each recording's notes).
DRAWING = ("Bodies: see-through boxes spanning the points the model places on each body (measurement points, "
            "joint points, the seat), grown to its declared size, so that jointed segments meet at their joints; "
            "each joint a white point with a line along each hinge axis. Connectors: the tendon MuJoCo simulates, "
            "a thick line between its two sites (`solver.connector_length` apart on its line of action), each end "
            "marked in the colour of the body it is fixed to (grey: the ground).")
_HINGE = "hinge"  # entity name of a joint under its child body
_SITES = "connector_ends"  # entity name of the connector ends fixed to a body (or, under the scene, to the ground)
_JOINT_RGB = [245, 245, 245]
_GROUND_RGB = [150, 150, 150]
_CONNECTOR_RADIUS = -3.0  # UI points: a connector is a thick line at any zoom
_END_RADIUS = -5.0  # UI points: each connector end, in the colour of the body it is fixed to


def _rgb(rgba) -> list[int]:
    return [int(round(255 * float(x))) for x in rgba]


def _strips(strips: np.ndarray):
    """Line strips (k, points, 3) as the Arrow array rerun makes of such an array, with the offsets from numpy:
    rerun counts them in a Python loop over the strips, which was most of a recording's time (a connector a frame)."""
    import pyarrow as pa
    import rerun as rr
    from rerun.encodings import Vec3DBatch

    k, p = strips.shape[:2]
    offsets = pa.array(np.arange(0, k * p + 1, p, dtype=np.int32), type=pa.int32())
    points = Vec3DBatch(np.ascontiguousarray(strips).reshape(-1)).as_arrow_array()
    return pa.ListArray.from_arrays(offsets, points, type=rr.components.LineStrip3DBatch._ARROW_DATATYPE)


def log_scene(rec, root: str, model: Model, scene: Scene, index, mjm, *, labels: bool, extra=()) -> None:
    """Log a scene under ``root``: the bodies as see-through boxes, their joints, the connectors as thick lines
    coloured by kind with each end marked in its body's colour, the seat.

    Each box (:func:`suv_mj.model.boxes.body_boxes`) is drawn at rest (static) and moved by its entity's
    Transform3D (temporal), so that on any other timeline it stays at rest instead of collapsing to the origin; a
    joint (a point and a line along each hinge axis) is a child of its child body, and each connector end's marker
    a child of the body it is fixed to, so they ride on those bodies.
    Line widths and markers are in UI points (negative radii): they stay visible at any zoom. Few entities per
    scene on purpose: every static chunk costs about 1.6 kB in the file.
    """
    import rerun as rr

    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, *extra, static=True)
    label_at = _label_offsets(model)
    boxes = body_boxes(model)
    colour = {name: _rgb(mjm.geom_rgba[mjm.geom(f"{name}.box").id]) for name in model.bodies}
    for name in model.bodies:
        box = boxes[name]
        rec.log(f"{root}/{name}", rr.Boxes3D(centers=[box.centre], half_sizes=[box.size / 2], colors=[colour[name]],
                                             fill_mode="TransparentFillMajorWireframe", radii=[-1.5]), static=True)
        if labels:  # a child entity, so the label rides on the body's transform, off the crowded box centres
            rec.log(f"{root}/{name}/label", rr.Points3D([box.centre + label_at[name] * box.size / 2], radii=[0.01],
                                                        colors=[colour[name]], labels=[name], show_labels=True),
                    static=True)
        t, q = rigid_transforms(model.bodies[name].com, *scene.poses[name])
        rec.send_columns(f"{root}/{name}", indexes=index, columns=rr.Transform3D.columns(translation=t, quaternion=q))
    axes = hinge_axes(model)
    for j in model.joints:
        if j.child in model.bodies:
            rec.log(f"{root}/{j.child}/{_HINGE}", rr.LineStrips3D(axes[j.key], colors=[_JOINT_RGB], radii=[-2.0]),
                    rr.Points3D([j.point], colors=[_JOINT_RGB], radii=[-6.0],
                                labels=[f"{j.key} ({', '.join(j.hinges)})"], show_labels=labels), static=True)
    tendons = [mjm.tendon(c).id for c in scene.connector_names]  # MuJoCo 4's views hide rgba/width: use the arrays
    rec.log(f"{root}/connectors", rr.LineStrips3D.from_fields(
        colors=[_rgb(mjm.tendon_rgba[t]) for t in tendons], radii=[_CONNECTOR_RADIUS] * len(tendons),
        labels=list(scene.connector_names), show_labels=False), static=True)
    n, m = scene.connectors.shape[:2]
    rec.send_columns(f"{root}/connectors", indexes=index,
                     columns=rr.LineStrips3D.columns(strips=_strips(scene.connectors.reshape(n * m, 2, 3)))
                     .partition([m] * n))
    # Each end's marker is static on its body (it rides on the body's transform, like the box): no data per frame.
    anchors, owners = _sites_at_rest(model, mjm)
    for body in dict.fromkeys(b for pair in owners for b in pair):
        at = [anchors[i, e] for i, pair in enumerate(owners) for e in (0, 1) if pair[e] == body]
        rec.log(f"{root}/{body}/{_SITES}" if body in model.bodies else f"{root}/{_SITES}",
                rr.Points3D(at, colors=[colour.get(body, _GROUND_RGB)], radii=[_END_RADIUS]), static=True)
    rec.log(f"{root}/seat", rr.Points3D.from_fields(colors=[[230, 20, 20]], radii=[0.03], labels=["seat"]),
            static=True)
    rec.send_columns(f"{root}/seat", indexes=index, columns=rr.Points3D.columns(positions=scene.seat))


def _mode_table(model: Model, sys: linear.LinearSystem, md: linear.Modes, ids, reference=None) -> str:
    """The mode table as monospaced text: it fits a small view, where markdown headings and tables do not.
    ``reference``: a :class:`~suv_mj.analyses.reference.ReferenceColumn` beside the frequencies (the paper's Table 3,
    simulated, on its vehicle)."""
    f = model.excitation.frequency
    contrib = sys.modal_contributions(md, f)
    total = abs(contrib.sum())  # as energy.py: |mode's term| / |seat response|
    width = max([18, *(len(i) for i in ids)])
    title = reference.title.split()[0] if reference is not None else None
    lines = [f"{'mode':{width}s} {'Hz':>6s} {'zeta':>6s} " + (f"{title:>6s} " if title else "")
             + f"{'|share|':>7s} {'phase':>6s}"]
    for k in np.argsort(md.frequency_hz):
        ref = reference.get(ids[k]) if reference is not None else None
        lines.append(f"{ids[k]:{width}s} {fixed(md.frequency_hz[k]):>6s} {fixed(md.damping_ratio[k], 3):>6s} "
                     + (f"{'' if ref is None else f'{fixed(ref, 1)}':>6s} " if title else "")
                     + f"{fixed(100 * abs(contrib[k]) / total, 1):>6s}% "
                     f"{signed(np.degrees(np.angle(contrib[k] / contrib.sum())), 0):>5s}°")
    lines += ["", "share: complex contribution to the seat response at",
              f"{shortest(f)} Hz, relative to the total; the terms partly cancel,",
              "so the |share| column adds up to more than 100 %.",
              "Hz: undamped (eq. 26)" + (f"; {title}: {reference.source}." if title else ".")]
    return "\n".join(lines)


def _mode_rows_json(model: Model, sys: linear.LinearSystem, md: linear.Modes, ids, reference=None) -> list[dict]:
    """The mode table's rows as values (stored beside the text, so that a reader need not parse it)."""
    contrib = sys.modal_contributions(md, model.excitation.frequency)
    rel = contrib / contrib.sum()
    return [{"id": ids[k], "frequency_hz": float(md.frequency_hz[k]), "damping_ratio": float(md.damping_ratio[k]),
             **({f"{reference.title.split()[0]}_hz": reference.get(ids[k])} if reference is not None else {}),
             "share_percent": float(100 * abs(rel[k])), "share_phase_deg": float(np.degrees(np.angle(rel[k])))}
            for k in np.argsort(md.frequency_hz)]


#: The 3D eye's distance from the vehicle's centre, in vehicle lengths: the whole vehicle in view, front to rear.
CAMERA_DISTANCE = 0.95


def camera(model: Model, distance: float = CAMERA_DISTANCE):
    """A front-three-quarter eye (front left, above) aimed at the centre of the vehicle (:func:`vehicle_box`),
    ``distance`` vehicle lengths away (:data:`CAMERA_DISTANCE` fits the idle layout's wide view; a narrower view
    needs more), so that every body shows on any vehicle."""
    import rerun.blueprint as rrb

    box = vehicle_box(model)
    target = box.centre
    # +x is forward and +y left: stand ahead of the vehicle and to its left, about 30° above it.
    direction = np.array([np.cos(np.radians(55)), np.sin(np.radians(55)), 0.6])
    eye = target + distance * float(np.max(box.size)) * direction / np.linalg.norm(direction)
    return rrb.EyeControls3D(position=eye.tolist(), look_target=target.tolist(), eye_up=[0.0, 0.0, 1.0])


def signal_ranges(run: HarmonicRun) -> dict[str, tuple[float, float]]:
    """The y ranges of an idle recording's signal plots (:func:`signal_axis`), by entity under ``/signals``."""
    return {"seat_accel_z": signal_axis(run.seat_accel[:, 2]), "gas_torque": signal_axis(run.drive)}


def signal_axis(values: np.ndarray) -> tuple[float, float]:
    """A signal plot's y range, symmetric about zero, chosen so that the viewer labels gridlines on either side of it.

    The viewer spaces its gridlines in powers of ten and labels a step only where about eight of them fit the plot:
    a peak up to about three steps of its own power of ten gets ±1.3 times the peak (the steps labelled); a larger
    one, which would show its zero line alone (±45 N·m did), gets ±1.1 times the next power of ten, labelled there.
    """
    peak = float(np.max(np.abs(values), initial=0.0)) or 1.0
    step = 10.0 ** np.floor(np.log10(peak))
    half = 1.3 * peak if 2.6 * peak / step <= 8.5 else 1.1 * 10 * step
    return (-half, half)


def force_axis(forces: dict[str, np.ndarray]) -> tuple[float, float]:
    """The force plot's y range (N): the paths' largest |force| below, twice it above (room for the legend)."""
    peak = float(max((np.max(np.abs(v)) for v in forces.values()), default=0.0)) or 1.0
    return (-1.1 * peak, 2.0 * peak)


def mode_groups(modes: list[tuple[str, str]]) -> dict[str, list[tuple[str, str]]]:
    """The mode views grouped by the part of the mode id before its first dot (``floor``, ``powertrain``, ...),
    in first-appearance order; each view named by the rest of its name (``bending 25.28 Hz``)."""
    groups: dict[str, list[tuple[str, str]]] = {}
    for path, name in modes:
        mode_id = path.rsplit("/", 1)[-1]
        group, _, _ = mode_id.partition(".")
        groups.setdefault(group, []).append((path, name))
    return {g: [(p, n[len(g) + 1:] if n.startswith(g + ".") else n) for p, n in views] for g, views in groups.items()}


def blueprint(modes: list[tuple[str, str]], magnification: float, ods_magnification: float, frequency_hz: float,
              model: Model | None = None, force_range: tuple[float, float] | None = None, active: str | None = None,
              signal_ranges: dict[str, tuple[float, float]] | None = None):
    """The stored layout: 3D tabs (run, ODS, the modes by group) over the mode table and notes; signals and
    spectrum right.

    ``modes``: (entity path, view name) per mode, in the order the tabs should appear; one tab "Modes" holds a
    tab per group (:func:`mode_groups`), each a tab strip of its modes, so that no strip is longer than a view.
    ``model`` places the 3D camera (front three-quarter view of the front end); ``force_range`` (N) the force plot's y axis, with room above the
    data for its legend. The side panels start collapsed; ``sim_time`` plays, looped, at :data:`PLAYBACK_SPEED`
    from the start: every scene (the run, the ODS, the modes) is on it, so the tab a user picks animates and the
    plots keep their data. ``active`` (``"/ods"`` or a mode's path) opens that tab instead of the idle run (for
    screenshots); ``signal_ranges`` the y ranges of the signal plots by entity under ``/signals`` (:func:`signal_axis`).
    """
    import rerun.blueprint as rrb

    eye = {"eye_controls": camera(model)} if model is not None else {}
    top = ["/vehicle", "/ods"]
    from ..analyses.shape_views import magnification_text

    tabs = [rrb.Spatial3DView(origin="/vehicle", name=f"Idle run (motion {magnification_text(magnification)})", **eye),
            rrb.Spatial3DView(origin="/ods", name=f"ODS {shortest(frequency_hz)} Hz "
                                                  f"({magnification_text(ods_magnification)})", **eye)]
    groups, active_group = [], 0
    for i, (group, views) in enumerate(mode_groups(modes).items()):
        paths = [p for p, _ in views]
        if active in paths:
            active_group = i
        groups.append(rrb.Tabs(*[rrb.Spatial3DView(origin=p, name=n, **eye) for p, n in views],
                               active_tab=paths.index(active) if active in paths else 0,
                               name=f"{group} ({len(views)})"))
    if groups:
        tabs.append(rrb.Tabs(*groups, active_tab=active_group, name=f"Modes ({len(modes)})"))
    active_top = top.index(active) if active in top else 2 if active is not None else 0
    scenes = rrb.Tabs(*tabs, active_tab=active_top, name="3D")
    notes = rrb.Horizontal(
        rrb.TextDocumentView(origin="/modes", contents="$origin", name="Mode table",
                             format_options=rrb.archetypes.TextDocumentFormat(monospace=True, word_wrap=False)),
        rrb.TextDocumentView(origin="/info", name="About this recording"), column_shares=[3, 2])
    left = rrb.Vertical(scenes, notes, row_shares=[3, 2])
    hidden = rrb.PlotLegend(visible=False)  # one series each: the title names it
    ranges = signal_ranges or {}

    def axis(name):
        return {"axis_y": rrb.ScalarAxis(range=ranges[name])} if name in ranges else {}

    right = rrb.Vertical(
        rrb.TimeSeriesView(origin="/signals/seat_accel_z", name="Seat vertical acceleration (m/s²)",
                           plot_legend=hidden, **axis("seat_accel_z")),
        rrb.TimeSeriesView(origin="/signals/gas_torque", name="Gas torque (N·m)", plot_legend=hidden,
                           **axis("gas_torque")),
        rrb.TimeSeriesView(origin="/forces", name="Vertical force into the floor by path (N)",
                           plot_legend=rrb.PlotLegend("RightTop"),
                           **({"axis_y": rrb.ScalarAxis(range=force_range)} if force_range else {})),
        rrb.Spatial2DView(origin="/spectrum", name=f"Seat spectrum, last window (dB re 1 µm/s² rms, Hz); idle "
                                                   f"{shortest(frequency_hz)} Hz in red",
                          visual_bounds=rrb.VisualBounds2D(x_range=[-_SPECTRUM_LABEL_COLUMN - 3, SPECTRUM_MAX_HZ + 6],
                                                           y_range=[-_SPECTRUM_SCALE * SPECTRUM_RANGE_DB - 9, 7.0])),
    )
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 2]),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(state="collapsed", timeline=TIMELINE, playback_speed=PLAYBACK_SPEED,
                                       loop_mode="all", play_state="playing"))


_SPECTRUM_SCALE = 0.32  # plot units per dB: 100 Hz wide, 32 units high for 100 dB


def _log_spectrum(rec, frequency_hz: np.ndarray, amplitude: np.ndarray, reference: float, idle_hz: float) -> None:
    """The seat spectrum in dB as a 2D plot (BarChartView has no log axis, axis titles or series names).

    Plot coordinates: x in Hz, y = −(level − floor)·scale (2D views point y down); line widths in UI points
    (negative radii), so that they do not grow when the view is maximised. The levels themselves are
    stored as values beside the drawing (``frequency_hz``, ``level_db``, ``unit``).
    """
    import rerun as rr

    level = spectrum.level_db(np.maximum(amplitude, 1e-300), reference)  # rms, as the seat level
    top = 10 * np.ceil(level.max() / 10)
    floor = top - SPECTRUM_RANGE_DB
    y = -_SPECTRUM_SCALE * (np.clip(level, floor, None) - floor)
    unit = f"dB re {shortest(reference * 1e6)} µm/s² (rms)"
    grey, h = [150, 150, 150], _SPECTRUM_SCALE * SPECTRUM_RANGE_DB
    rec.log("spectrum/seat_accel_z", rr.LineStrips2D([np.column_stack([frequency_hz, y])], colors=[[90, 140, 230]],
                                                     radii=[-1.5]),  # the view's title names it: no label on it
            rr.AnyValues(frequency_hz=frequency_hz, level_db=level, unit=unit), static=True)
    idle = int(np.argmin(np.abs(frequency_hz - idle_hz)))
    rec.log("spectrum/idle_frequency", rr.LineStrips2D([[[idle_hz, 0.0], [idle_hz, -h]]], colors=[[230, 20, 20]],
                                                       radii=[-1.5]),
            rr.Points2D([[idle_hz, y[idle]]], colors=[[230, 20, 20]], radii=[-4.0],
                        labels=[f"idle {shortest(idle_hz)} Hz: {fixed(level[idle], 1)} dB"], show_labels=True),
            rr.AnyValues(frequency_hz=[float(frequency_hz[idle])], level_db=[float(level[idle])], unit=unit),
            static=True)
    harmonic = second_harmonic(frequency_hz, level, idle_hz)
    if harmonic is not None:  # the time domain's own line at 2 × idle, named so that it is not taken for a mode
        k, below = harmonic
        rec.log("spectrum/second_harmonic", rr.Points2D(
            [[frequency_hz[k], y[k]]], colors=[[230, 150, 40]], radii=[-3.0],
            labels=[f"2 × idle: {fixed(level[k], 1)} dB (see About)"],
            show_labels=True), rr.AnyValues(frequency_hz=[float(frequency_hz[k])], level_db=[float(level[k])],
                                            below_idle_db=[below]),
            static=True)
    xt = np.arange(0, SPECTRUM_MAX_HZ + 1, 20)
    yt = np.arange(floor, top + 1, 20)
    # Rerun writes a label under its anchor: each level's gridline runs out left to the label column, so that every
    # label hangs under its own line (centred on it, a label would need a shift that depends on the zoom).
    left = -_SPECTRUM_LABEL_COLUMN
    frame = [[[0, -h], [0, 0], [SPECTRUM_MAX_HZ, 0]], [[left, 0], [0, 0]]]  # axes (y = 0 is the floor level)
    ticks = [[[x, 0], [x, -h]] for x in xt[1:]] + [[[left, -_SPECTRUM_SCALE * (v - floor)],
                                                    [SPECTRUM_MAX_HZ, -_SPECTRUM_SCALE * (v - floor)]] for v in yt[1:]]
    rec.log("spectrum/axes", rr.LineStrips2D(frame + ticks, colors=[grey, grey] + [[70, 70, 70]] * len(ticks),
                                             radii=[-1.0, -1.0] + [-0.5] * len(ticks)), static=True)
    rec.log("spectrum/axes/labels", rr.Points2D(
        [[x, 3.0] for x in xt] + [[left / 2, -_SPECTRUM_SCALE * (v - floor)] for v in yt],
        radii=[0.01], colors=[grey],
        labels=[shortest(x) for x in xt[:-1]] + [f"{shortest(xt[-1])} Hz"] + [shortest(v) for v in yt],
        show_labels=True),
        static=True)
    rec.log("spectrum/axes/unit", rr.Points2D([[left / 2, -h - 4.0]], radii=[0.01], colors=[grey], labels=["dB"],
                                              show_labels=True), static=True)


_SPECTRUM_LABEL_COLUMN = 12.0  # plot units left of the frequency axis's 0 where the level labels hang


def _without_pandas(fn):
    """Run ``fn`` with pandas hidden from pyarrow unless it is loaded already.

    pyarrow imports pandas (about 0.3 s, more than the rest of the recording) the first time Rerun converts a
    Python list, only to ask whether it is a DataFrame; nothing logged here is. pyarrow then remembers "no
    pandas" for implicit checks only: an explicit pandas conversion later retries the import and succeeds.
    """
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if "pandas" in sys.modules:
            return fn(*args, **kwargs)
        sys.meta_path.insert(0, _NoPandas)
        try:
            return fn(*args, **kwargs)
        finally:
            sys.meta_path.remove(_NoPandas)

    return wrapper


class _NoPandas:
    """An import finder under which ``import pandas`` raises ImportError (Cython's import reads a ``None`` in
    ``sys.modules`` as the module itself, so a finder is the way to say "not installed")."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden while recording)", name=name)
        return None


@_without_pandas
def save_idle_recording(result, folder: str | Path) -> Path:
    """``recording.rrd`` of an idle result (:class:`~suv_mj.analyses.idle_run.IdleResult`) in ``folder``: the
    recorder ``IdleResult.save`` takes, so that ``suv-mj idle``'s run folder holds the recording."""
    refs = getattr(result, "references", ())
    return record_run(result.model, result.run, Path(folder) / RECORDING_NAME, context=result.context,
                      reference=refs[0] if refs else None)


def display_magnifications(model: Model, run: HarmonicRun, *, frame_stride: int = 4,
                           context: AnalysisContext | None = None) -> tuple[float, float]:
    """The magnifications of an idle recording's run and of its ODS, by the one rule of the drawn motions
    (:mod:`suv_mj.analyses.shape_views`): each draws its largest measurement-point motion the vehicle's display
    amplitude, the run over the frames it shows (its start-up transient included), the ODS over its cycle (the
    magnification its shape figure prints)."""
    from ..analyses.shape_views import display_scale

    ctx = context_of(model, context)
    deflection = ods.operating_deflection(model, frequency_hz=run.frequency_hz, context=ctx)
    frames = run.qpos[::frame_stride] - rest_coordinates(model, ctx.mj_model)
    return display_scale(deflection.geometry, frames), deflection.magnification()


def record_run(model: Model, run: HarmonicRun, path: str | Path, *, magnification: float | None = None,
               frame_stride: int = 4, context: AnalysisContext | None = None, reference=None) -> Path:
    """Write ``run`` as a Rerun recording at ``path`` (atomically), with its blueprint.

    Parameters
    ----------
    model : Model
        The model that ran (bodies, connectors, seat, the dB reference).
    run : HarmonicRun
        The time-domain run to record.
    path : str or Path
        The ``.rrd`` file to write.
    magnification : float, optional
        Factor applied to displacements and rotations in the 3D scene of the run (stated in the recording); default
        the one rule's (:func:`display_magnifications`: the run's largest point motion drawn the vehicle's display
        amplitude).
    frame_stride : int
        Log every n-th step in the 3D scene (the signals are logged at every step).
    context : AnalysisContext, optional
        :class:`suv_mj.analyses.context.AnalysisContext` of ``model``: its compiled model, linear system (the path
        forces, modes and ODS), modes and ids; built here when not given.
    reference : ReferenceColumn, optional
        Frequencies by mode id beside the mode table (the idle result's first reference: on the paper's vehicle,
        Table 3's simulation column).
    """
    import rerun as rr

    from ..analyses.shape_views import magnification_text

    ctx = context_of(model, context)
    sys_, mjm = ctx.system, ctx.mj_model
    path = Path(path)
    f = run.frequency_hz
    window = model.solver.window_periods * model.solver.steps_per_period

    # Modes and ODS first: their names and scale factors go into the blueprint and the info text.
    md, ids = ctx.modes, ctx.mode_ids
    deflection = ods.operating_deflection(model, frequency_hz=f, context=ctx)
    geometry = deflection.geometry
    amplitude = geometry.amplitude
    frames = slice(None, None, frame_stride)
    run_peak = float(np.max(np.linalg.norm(geometry.displacements(run.qpos[frames] - rest_coordinates(model, mjm)), axis=-1)))
    run_mag, ods_mag = display_magnifications(model, run, frame_stride=frame_stride, context=ctx)
    magnification = run_mag if magnification is None else float(magnification)
    theta = 2 * np.pi * np.arange(PHASE_FRAMES) / PHASE_FRAMES
    order = np.argsort(md.frequency_hz)
    mode_views = [(f"/modes/{ids[k]}", f"{ids[k]} {fixed(md.frequency_hz[k])} Hz") for k in order]
    length = float(np.max(vehicle_box(model).size))

    last = run.seat_accel[-window:, 2] if len(run.time) >= window else run.seat_accel[:, 2]
    spec = spectrum.amplitude_spectrum(last, run.dt)
    band = spec.frequency_hz <= SPECTRUM_MAX_HZ
    spec_hz, spec_amplitude = spec.frequency_hz[band], spec.amplitude[band]
    harmonic = second_harmonic(spec_hz, spectrum.level_db(np.maximum(spec_amplitude, 1e-300),
                                                          model.seat.level_reference), f)
    harmonic_words = ("" if harmonic is None else
                      f"; the line at 2 × idle ({shortest(2 * f)} Hz, in orange, {fixed(harmonic[1], 0)} dB below the "
                      "idle line) is no mode: MuJoCo's exact kinematics (finite rotations and tendon lengths) make the "
                      "time-domain response slightly nonlinear, and its second harmonic grows as the square of the "
                      "motion; the linear model (ODS, whatif, frf) has none")
    with recording_file(path, "suv_mj") as (rec, tmp):
        qvel = run.qvel if run.qvel is not None else np.gradient(run.qpos, run.dt, axis=0)
        forces = floor_forces(model, sys_, run.qpos, qvel)
        rec.save(tmp, default_blueprint=blueprint(mode_views, magnification, ods_mag, f, model=model,
                                                  force_range=force_axis(forces), signal_ranges=signal_ranges(run)))
        rec.send_property("suv_mj", rr.AnyValues(magnification=magnification, ods_magnification=ods_mag,
                                                 display_amplitude_m=amplitude, frequency_hz=f,
                                                 seat_level_db=run.level_db, model_digest=model.digest))
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("info", rr.TextDocument(
            f"# suv-mj idle run at {shortest(f)} Hz\n\n"
            f"- **3D motion magnified {magnification_text(magnification)}** (`vehicle`, timeline `{TIMELINE}`: one "
            f"frame every {frame_stride} of the {len(run.time)} steps of {significant(run.dt * 1e3, 3)} ms; signals "
            f"at every step): the run's largest point motion, {significant(run_peak * 1e6, 3)} µm (the start-up "
            f"transient included), drawn {fixed(run_peak * magnification * 1e3, 0)} mm. Every drawn motion follows one "
            f"rule: its largest measurement-point motion is drawn {fixed(amplitude * 1e3, 0)} mm, "
            f"{shortest(100 * DISPLAY_SHARE)} % of the vehicle's {fixed(length, 2)} m length.\n"
            f"- Seat level {fixed(run.level_db)} dB re {shortest(model.seat.level_reference)} m/s² ({run.message}).\n"
            f"- ODS at {shortest(f)} Hz (`ods`): linear steady state under the same gas torque, "
            f"{deflection.display_note()}; modes (`modes/<id>`): largest point motion drawn "
            f"{fixed(amplitude * 1e3, 0)} mm. Every scene plays on the one timeline `{TIMELINE}`, looped from the "
            f"start: pick a tab and it moves (the ODS and each mode loop one cycle in {PHASE_FRAMES} frames every "
            f"{shortest(MODE_CYCLE_S * PLAYBACK_SPEED)} s simulated, {shortest(MODE_CYCLE_S)} s on screen at "
            f"{shortest(PLAYBACK_SPEED)}x), and the plots keep their data.\n"
            f"- {DRAWING}\n"
            f"- Connectors: orange mounts, green bushings, blue hoses, purple suspension.\n"
            f"- Plots: each pixel shows the minimum and the maximum of its samples ({AGGREGATION}), so an "
            f"oscillation keeps its envelope at any zoom.\n"
            f"- Forces: vertical force (N, +up) each path carries into the floor.\n"
            f"- Seat spectrum: the last FFT window in dB, the idle line in red{harmonic_words}.\n"
            f"- Model digest {model.digest[:16]} ({Path(model.source).name}).", media_type="text/markdown"),
            static=True)

        t = run.time
        times = [rr.TimeColumn(TIMELINE, duration=t)]
        for entity, values, name, colour in (("signals/gas_torque", run.drive, "gas torque (N·m)", [90, 90, 90]),
                                             ("signals/seat_accel_z", run.seat_accel[:, 2], "seat z (m/s²)",
                                              [220, 40, 40])):
            rec.log(entity, rr.SeriesLines(names=[name], colors=[colour], aggregation_policy=AGGREGATION), static=True)
            rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=values))
        # One entity, one series per path: a row of three scalars costs less than three rows (about 30 B each).
        kinds = {v: k for k, v in FORCE_PATHS.items()}
        first = {p: next(f"{c.key}.0" for c in model.connectors if c.kind == kinds[p]) for p in forces}
        colours = [_rgb(mjm.tendon_rgba[mjm.tendon(first[p]).id]) for p in forces]
        if forces:  # a floor that no connector reaches (hung from the ground by a joint alone) has no path
            rec.log("forces", rr.SeriesLines(names=[_path_label(model, kinds[p]) for p in forces], colors=colours,
                                             aggregation_policy=[AGGREGATION] * len(forces)), static=True)
            rec.send_columns("forces", indexes=times, columns=rr.Scalars.columns(
                scalars=np.column_stack(list(forces.values())).ravel()).partition([len(forces)] * len(t)))

        log_mount_loops(rec, model, run, mjm, TIMELINE)  # each mount's force-deflection loop (characteristics)
        _log_spectrum(rec, spec_hz, spec_amplitude, model.seat.level_reference, f)

        log_scene(rec, "vehicle", model, scene_kinematics(model, run.qpos[frames], magnification, context=ctx),
                   [rr.TimeColumn(TIMELINE, duration=t[frames])], mjm, labels=True,
                   extra=[rr.AnyValues(magnification=magnification, frame_stride=frame_stride)])

        # The modes and the ODS loop on sim_time over the whole run: a cycle of PHASE_FRAMES frames repeated.
        cycle = MODE_CYCLE_S * PLAYBACK_SPEED
        repeats = max(1, int(np.ceil(t[-1] / cycle)))
        phase = [rr.TimeColumn(TIMELINE, duration=np.arange(repeats * PHASE_FRAMES) * cycle / PHASE_FRAMES)]
        rows = _mode_rows_json(model, sys_, md, ids, reference)
        rec.log("modes", rr.TextDocument(_mode_table(model, sys_, md, ids, reference), media_type="text/plain"),
                rr.AnyValues(**{k: [r[k] if r[k] is not None else float("nan") for r in rows] for k in rows[0]}),
                static=True)
        tiny = 1e-6  # m: shapes are posed at µm scale (linear regime) and magnified to the display amplitude
        for k in order:
            phi = md.shapes[:, k]
            peak = peak_point_motion(geometry, phi)
            q = np.outer(np.sin(theta), phi * tiny / peak)
            values = rr.AnyValues(mode_id=ids[k], frequency_hz=float(md.frequency_hz[k]),
                                  damping_ratio=float(md.damping_ratio[k]),
                                  name=f"{ids[k]} {fixed(md.frequency_hz[k])} Hz", display_amplitude_m=amplitude)
            log_scene(rec, f"modes/{ids[k]}", model,
                       _repeated(scene_kinematics(model, q, amplitude / tiny, context=ctx), repeats),
                       phase, mjm, labels=False, extra=[values])
        q = np.real(np.outer(np.exp(1j * theta), deflection.response))
        log_scene(rec, "ods", model, _repeated(scene_kinematics(model, q, ods_mag, context=ctx), repeats), phase, mjm,
                   labels=False,
                   extra=[rr.AnyValues(frequency_hz=f, magnification=ods_mag,
                                       peak_amplitude_m=deflection.peak_motion_m())])
    return path


@contextmanager
def recording_file(path: Path, application: str):
    """A Rerun recording stream saved to a hidden temporary beside ``path``, renamed to ``path`` when the block
    ends normally and removed when it raises: a recording appears whole or not at all.

    Yields ``(stream, temporary path)``; the block calls ``stream.save(temporary, default_blueprint=...)``.
    A fresh recording id each time: two runs of the same model opened together must not merge in the viewer.
    """
    import rerun as rr

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    rec = rr.RecordingStream(application, recording_id=str(uuid.uuid4()))
    try:
        yield rec, tmp
        rec.flush()
        rec.disconnect()
        tmp.replace(path)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise


# ------------------------------------------------------------------------------------------------ viewing
def find_recording(path: str | Path) -> Path:
    """The .rrd to open for ``path``: the file itself, or a run folder's ``recording.rrd``.

    Raises
    ------
    RecordingError
        When ``path`` does not exist, is a folder without a recording, or is not a Rerun file.
    """
    p = Path(path)
    if p.is_dir():
        if not (p / RECORDING_NAME).is_file():
            raise RecordingError(f"{path}: run folder has no {RECORDING_NAME} (was it run with --no-record?)")
        p = p / RECORDING_NAME
    elif not p.exists():
        raise RecordingError(f"{path}: no such recording or run folder")
    try:
        with p.open("rb") as fh:
            magic = fh.read(4)
    except OSError as exc:
        raise RecordingError(f"{p}: cannot read: {exc.__class__.__name__}") from None
    if not magic.startswith(b"RRF"):  # every .rrd starts with Rerun's file magic
        raise RecordingError(f"{p}: not a Rerun recording (.rrd)")
    return p


def open_viewer(path: str | Path, *, web: bool = False, extra_args: tuple[str, ...] = ()) -> int:
    """Open ``path`` (an .rrd) in the Rerun viewer bundled with rerun-sdk and wait for it; its exit status.

    ``web`` serves the web viewer instead and opens it in the browser; ``extra_args`` go to the Rerun CLI
    (the ports ``suv-mj view`` chose).
    """
    cmd = [sys.executable, "-m", "rerun_cli", str(path)] + (["--web-viewer"] if web else []) + list(extra_args)
    return subprocess.call(cmd)
