"""Rerun recordings (.rrd) of a run: the vehicle in 3D, signals, seat spectrum, mode shapes and the ODS, with a layout.

One recording holds, on the ``sim_time`` timeline, the bodies (boxes) and connectors (lines coloured by kind)
moving with the simulated motion magnified by a stated factor, the gas torque, the seat acceleration and the
vertical force each path carries into the floor; as static data the seat spectrum with the idle frequency
marked and the mode list; on the ``mode_phase`` timeline (one cycle in :data:`PHASE_FRAMES` frames) every mode
shape and the operating deflection shape at the idle frequency. A stored blueprint lays these out.
"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import linear, mjcf, modeid, ods, spectrum
from .model import BODY_NAMES, Model
from .simulate import HarmonicRun

__all__ = ["DISPLAY_AMPLITUDE", "FORCE_PATHS", "MODE_TIMELINE", "PHASE_FRAMES", "PLAYBACK_SPEED", "RECORDING_NAME",
           "TIMELINE", "RecordingError", "Scene", "blueprint", "body_poses", "find_recording", "floor_forces",
           "open_viewer", "quaternions_xyzw", "record_run", "rigid_transforms", "scene_kinematics"]

TIMELINE = "sim_time"
MODE_TIMELINE = "mode_phase"
#: Frames per animated cycle of a mode shape or of the ODS.
PHASE_FRAMES = 24
#: Peak displacement (m) of the most-moving measurement point in the mode-shape and ODS animations.
DISPLAY_AMPLITUDE = 0.15
#: Path name of each connector kind that ends on the floor (hoses join powertrain to radiator/intercooler).
FORCE_PATHS = {"mount": "mounts", "bushing": "bushings", "suspension": "suspension"}
#: The file name of the recording in a run folder.
RECORDING_NAME = "recording.rrd"
#: Playback speed stored in the blueprint (fraction of real time).
PLAYBACK_SPEED = 0.05
SPECTRUM_MAX_HZ = 100.0  # the band a reviewer needs: rigid modes to a few idle harmonics

_KIND_LABEL = {"mount": "powertrain mounts", "bushing": "radiator/intercooler bushings", "hose": "hoses",
               "suspension": "suspension"}
_SOLID = {"powertrain", "radiator", "intercooler"}  # floors drawn see-through so connectors and seat stay visible


class RecordingError(ValueError):
    """A path that is not a recording or a run folder holding one."""


# ------------------------------------------------------------------------------------------------ kinematics
@dataclass(frozen=True, eq=False)
class Scene:
    """Magnified 3D geometry for each row of a qpos array.

    ``poses`` ``{body: (translation (n,3) m, rotation vector (n,3) rad)}`` of each body's mass centre;
    ``connectors`` (n, m, 2, 3) end points a, b (m) of the m connector instances ``connector_names``
    (``<connector key>.<i>``) of kinds ``connector_kinds``; ``seat`` (n, 3) position (m) of the seat site.
    Displacements and rotations relative to rest are multiplied by ``magnification``.
    """

    poses: dict
    connectors: np.ndarray
    connector_names: tuple[str, ...]
    connector_kinds: tuple[str, ...]
    seat: np.ndarray
    magnification: float


def scene_kinematics(model: Model, qpos: np.ndarray, magnification: float, mj_model=None) -> Scene:
    """Body poses, connector end points and the seat for each row of ``qpos`` (m, rad), magnified about rest.

    MuJoCo's own forward kinematics (``mj_kinematics``) places every body and site; the magnification is
    applied afterwards, so the scene is the true (µm) motion scaled up, not a linearisation of it.
    ``mj_model`` (compiled from ``model``) saves a compile when several scenes are built.
    """
    import mujoco

    mjm = mjcf.compile_model(model) if mj_model is None else mj_model
    data = mujoco.MjData(mjm)
    names = tuple(f"{c.key}.{i}" for c in model.connectors for i in range(c.count))
    kinds = tuple(c.kind for c in model.connectors for _ in range(c.count))
    ends = np.array([[mjm.site(f"{n}.{e}").id for e in "ab"] for n in names])
    seat_id = mjm.site("seat").id
    mujoco.mj_kinematics(mjm, data)
    rest_sites = data.site_xpos.copy()
    ids = {b: mjm.body(b).id for b in BODY_NAMES}
    n = len(qpos)
    poses = {b: (np.empty((n, 3)), np.empty((n, 3))) for b in BODY_NAMES}
    sites = np.empty((n, mjm.nsite, 3))
    rotvec = np.empty(3)
    for k, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(mjm, data)
        for b, i in ids.items():
            com = model.bodies[b].com
            poses[b][0][k] = com + magnification * (data.xpos[i] - com)
            mujoco.mju_quat2Vel(rotvec, data.xquat[i], 1.0)
            poses[b][1][k] = magnification * rotvec
        sites[k] = data.site_xpos
    sites = rest_sites + magnification * (sites - rest_sites)
    return Scene(poses, sites[:, ends], names, kinds, sites[:, seat_id], magnification)


def body_poses(model: Model, qpos: np.ndarray, magnification: float):
    """Magnified global poses of the six bodies for each row of ``qpos``.

    Returns ``{body: (translation (n,3) m, rotation-vector (n,3) rad)}``: displacement and rotation
    relative to rest multiplied by ``magnification``, so that µm motions are visible.
    """
    return scene_kinematics(model, qpos, magnification).poses


def floor_forces(model: Model, sys: linear.LinearSystem, qpos: np.ndarray, qvel: np.ndarray) -> dict[str, np.ndarray]:
    """Vertical force (N, +z up) each path carries into the floor, for each row of ``qpos``/``qvel``.

    A connector's tension is k·ΔL + c·dΔL/dt (MuJoCo's tendon force with the opposite sign), with ΔL = J q
    from the linear connector rows. It pulls its ``body_a`` end along the unit vector a→b and its ``body_b``
    end back; the floor is ``body_a`` of mounts and bushings and ``body_b`` of the suspension springs.
    Returns ``{"mounts", "bushings", "suspension"}`` → (n,).
    """
    out = {p: np.zeros(len(qpos)) for p in FORCE_PATHS.values()}
    for c in model.connectors:
        if c.kind not in FORCE_PATHS:
            continue
        sign = 1.0 if c.body_a in ods.FLOOR_SEGMENTS else -1.0 if c.body_b in ods.FLOOR_SEGMENTS else 0.0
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
def _rgb(rgba) -> list[int]:
    return [int(round(255 * float(x))) for x in rgba]


def _log_scene(rec, root: str, model: Model, scene: Scene, index, mjm, *, labels: bool, extra=()) -> None:
    """Log a scene under ``root``: the bodies as boxes, the connectors as lines coloured by kind, the seat.

    Each box is drawn at rest (static) and moved by its entity's Transform3D (temporal), so that on any other
    timeline it stays at rest instead of collapsing to the origin. Few entities per scene on purpose: every
    static chunk costs about 1.6 kB in the file.
    """
    import rerun as rr

    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, *extra, static=True)
    for name in BODY_NAMES:
        body = model.bodies[name]
        fill = "Solid" if name in _SOLID else "TransparentFillMajorWireframe"
        rec.log(f"{root}/{name}", rr.Boxes3D(
            centers=[body.com], half_sizes=[body.size / 2], colors=[_rgb(mjm.geom_rgba[mjm.geom(f"{name}.box").id])],
            fill_mode=fill, labels=[name] if labels else None), static=True)
        t, q = rigid_transforms(body.com, *scene.poses[name])
        rec.send_columns(f"{root}/{name}", indexes=index, columns=rr.Transform3D.columns(translation=t, quaternion=q))
    tendons = [mjm.tendon(c).id for c in scene.connector_names]  # MuJoCo 4's views hide rgba/width: use the arrays
    rec.log(f"{root}/connectors", rr.LineStrips3D.from_fields(
        colors=[_rgb(mjm.tendon_rgba[t]) for t in tendons], radii=[float(mjm.tendon_width[t]) for t in tendons],
        labels=list(scene.connector_names), show_labels=False), static=True)
    n, m = scene.connectors.shape[:2]
    rec.send_columns(f"{root}/connectors", indexes=index,
                     columns=rr.LineStrips3D.columns(strips=scene.connectors.reshape(n * m, 2, 3)).partition([m] * n))
    rec.log(f"{root}/seat", rr.Points3D.from_fields(colors=[[230, 20, 20]], radii=[0.03], labels=["seat"]),
            static=True)
    rec.send_columns(f"{root}/seat", indexes=index, columns=rr.Points3D.columns(positions=scene.seat))


def _mode_table(model: Model, sys: linear.LinearSystem, md: linear.Modes, ids) -> str:
    from .paper import TABLE3

    f = model.excitation.frequency
    contrib = linear.modal_contributions(sys, md, f)
    total = abs(contrib.sum())  # as energy.py: |mode's term| / |seat response|; terms may cancel, shares exceed 100 %
    lines = ["# Modes (undamped natural frequencies, as the paper's eq. 26)", "",
             f"Animated on the `{MODE_TIMELINE}` timeline: one cycle in {PHASE_FRAMES} frames, each shape scaled "
             f"so its most-moving measurement point moves {DISPLAY_AMPLITUDE * 1e3:g} mm.", "",
             f"| mode | Hz | damping ratio | paper sim. Hz | contribution to the seat response at {f:g} Hz |",
             "|---|---|---|---|---|"]
    for k in np.argsort(md.frequency_hz):
        paper = TABLE3.get(ids[k], (None, None))[0]
        lines.append(f"| `modes/{ids[k]}` | {md.frequency_hz[k]:.2f} | {md.damping_ratio[k]:.3f} | "
                     f"{'' if paper is None else f'{paper:.1f}'} | {100 * abs(contrib[k]) / total:.1f} % |")
    return "\n".join(lines)


def blueprint(modes: list[tuple[str, str]], magnification: float, ods_magnification: float, frequency_hz: float):
    """The stored layout: 3D tabs (run, ODS, each mode) and the mode list left; signals and spectrum right.

    ``modes``: (entity path, view name) per mode, in the order the tabs should appear.
    """
    import rerun.blueprint as rrb

    scenes = rrb.Tabs(
        rrb.Spatial3DView(origin="/vehicle", name=f"Idle run (motion x{magnification:g})"),
        rrb.Spatial3DView(origin="/ods", name=f"ODS {frequency_hz:g} Hz (x{ods_magnification:.0f}, {MODE_TIMELINE})"),
        *[rrb.Spatial3DView(origin=path, name=name) for path, name in modes],
        active_tab=0, name="3D")
    notes = rrb.Horizontal(rrb.TextDocumentView(origin="/modes", contents="$origin", name="Mode list"),
                           rrb.TextDocumentView(origin="/info", name="About this recording"), column_shares=[3, 2])
    left = rrb.Vertical(scenes, notes, row_shares=[3, 1])
    right = rrb.Vertical(
        rrb.TimeSeriesView(origin="/signals/seat_accel_z", name="Seat vertical acceleration (m/s²)"),
        rrb.TimeSeriesView(origin="/signals/gas_torque", name="Gas torque (N·m)"),
        rrb.TimeSeriesView(origin="/forces", name="Vertical force into the floor by path (N)"),
        rrb.BarChartView(origin="/spectrum",
                         name=f"Seat spectrum, last window (m/s² peak); idle {frequency_hz:g} Hz in red"),
    )
    # 27.7 Hz is a blur at real time: play at 1/20 (1.4 cycles/s), and a mode cycle in 2 s.
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 2]),
                         rrb.TimePanel(timeline=TIMELINE, playback_speed=PLAYBACK_SPEED, fps=PHASE_FRAMES / 2,
                                       loop_mode="all"),
                         collapse_panels=False)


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
def record_run(model: Model, run: HarmonicRun, path: str | Path, *, magnification: float = 2000.0,
               frame_stride: int = 4, system: linear.LinearSystem | None = None, context=None) -> Path:
    """Write ``run`` as a Rerun recording at ``path`` (atomically), with its blueprint.

    Parameters
    ----------
    model : Model
        The model that ran (bodies, connectors, seat, the dB reference).
    run : HarmonicRun
        The time-domain run to record.
    path : str or Path
        The ``.rrd`` file to write.
    magnification : float
        Factor applied to displacements and rotations in the 3D scene of the run (stated in the recording).
    frame_stride : int
        Log every n-th step in the 3D scene (the signals are logged at every step).
    system : LinearSystem, optional
        :func:`suv_mj.linear.linearize` of ``model``, for the path forces, modes and ODS (computed if not given).
    context : AnalysisContext, optional
        :class:`suv_mj.context.AnalysisContext` of ``model``: its compiled model, linear system, modes and ids
        are used instead of building them here.
    """
    import rerun as rr

    if system is None:
        system = context.system if context is not None else linear.linearize(model)
    sys_ = system
    mjm = context.mj_model if context is not None else mjcf.compile_model(model)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    f = run.frequency_hz
    window = model.solver.window_periods * model.solver.steps_per_period

    # Modes and ODS first: their names and scale factors go into the blueprint and the info text.
    same = context is not None and context.system is sys_  # the context's modes belong to this system
    md = context.modes if same else linear.modes(sys_)
    ids = context.mode_ids if same else modeid.identify(model, sys_, md)
    jac = np.stack([ods.point_jacobian(model, sys_, b, p) for b in BODY_NAMES
                    for p in model.bodies[b].measurement_points])  # (points, 3, 13)
    theta = 2 * np.pi * np.arange(PHASE_FRAMES) / PHASE_FRAMES
    deflection = ods.operating_deflection(model, sys_, frequency_hz=f)
    peak_ods = max(b.peak_amplitude_m for b in deflection.bodies.values())
    ods_mag = DISPLAY_AMPLITUDE / peak_ods
    order = np.argsort(md.frequency_hz)
    mode_views = [(f"/modes/{ids[k]}", f"{ids[k]} {md.frequency_hz[k]:.2f} Hz") for k in order]

    # A fresh id per recording: two runs of the same model opened together must not merge in the viewer.
    rec = rr.RecordingStream("suv_mj", recording_id=str(uuid.uuid4()))
    try:
        rec.save(tmp, default_blueprint=blueprint(mode_views, magnification, ods_mag, f))
        rec.send_property("suv_mj", rr.AnyValues(magnification=magnification, ods_magnification=ods_mag,
                                                 mode_display_amplitude_m=DISPLAY_AMPLITUDE, frequency_hz=f,
                                                 seat_level_db=run.level_db, model_digest=model.digest))
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("info", rr.TextDocument(
            f"# suv-mj idle run at {f:g} Hz\n\n"
            f"- **3D motion magnified x{magnification:g}** (`vehicle`, timeline `{TIMELINE}`: one frame every "
            f"{frame_stride} of the {len(run.time)} steps of {run.dt * 1e3:.3g} ms; signals at every step).\n"
            f"- Seat level {run.level_db:.2f} dB re {model.seat.level_reference:g} m/s² ({run.message}).\n"
            f"- ODS at {f:g} Hz (`ods`): linear steady state under the same gas torque, magnified "
            f"x{ods_mag:.4g} (largest point {peak_ods * 1e6:.3g} µm → {DISPLAY_AMPLITUDE * 1e3:g} mm); "
            f"modes (`modes/<id>`) scaled to {DISPLAY_AMPLITUDE * 1e3:g} mm. Both animate one cycle on the "
            f"`{MODE_TIMELINE}` timeline: select it in the time panel.\n"
            f"- Connectors: orange mounts, green bushings, blue hoses, purple suspension.\n"
            f"- Forces: vertical force (N, +up) each path carries into the floor.\n"
            f"- Model digest {model.digest[:16]} ({Path(model.source).name}).", media_type="text/markdown"),
            static=True)

        t = run.time
        times = [rr.TimeColumn(TIMELINE, duration=t)]
        for entity, values, name, colour in (("signals/gas_torque", run.drive, "gas torque (N·m)", [90, 90, 90]),
                                             ("signals/seat_accel_z", run.seat_accel[:, 2], "seat z (m/s²)",
                                              [220, 40, 40])):
            rec.log(entity, rr.SeriesLines(names=[name], colors=[colour]), static=True)
            rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=values))
        qvel = run.qvel if run.qvel is not None else np.gradient(run.qpos, run.dt, axis=0)
        # One entity, one series per path: a row of three scalars costs less than three rows (about 30 B each).
        forces = floor_forces(model, sys_, run.qpos, qvel)
        kinds = {v: k for k, v in FORCE_PATHS.items()}
        first = {p: next(f"{c.key}.0" for c in model.connectors if c.kind == kinds[p]) for p in forces}
        colours = [_rgb(mjm.tendon_rgba[mjm.tendon(first[p]).id]) for p in forces]
        rec.log("forces", rr.SeriesLines(names=[_KIND_LABEL[kinds[p]] for p in forces], colors=colours), static=True)
        rec.send_columns("forces", indexes=times, columns=rr.Scalars.columns(
            scalars=np.column_stack(list(forces.values())).ravel()).partition([len(forces)] * len(t)))

        last = run.seat_accel[-window:, 2] if len(t) >= window else run.seat_accel[:, 2]
        spec = spectrum.amplitude_spectrum(last, run.dt)
        band = spec.frequency_hz <= SPECTRUM_MAX_HZ
        df = float(spec.frequency_hz[1])
        idle = int(np.argmin(np.abs(spec.frequency_hz - f)))
        rec.log("spectrum/seat_accel_z", rr.BarChart(spec.amplitude[band], abscissa=spec.frequency_hz[band],
                                                     widths=np.full(int(band.sum()), df), color=[70, 110, 200]),
                static=True)
        rec.log("spectrum/idle_frequency", rr.BarChart([spec.amplitude[idle]], abscissa=[spec.frequency_hz[idle]],
                                                       widths=[df], color=[230, 20, 20]), static=True)

        frames = slice(None, None, frame_stride)
        _log_scene(rec, "vehicle", model, scene_kinematics(model, run.qpos[frames], magnification, mjm),
                   [rr.TimeColumn(TIMELINE, duration=t[frames])], mjm, labels=True,
                   extra=[rr.AnyValues(magnification=magnification, frame_stride=frame_stride)])

        phase = [rr.TimeColumn(MODE_TIMELINE, sequence=np.arange(PHASE_FRAMES))]
        rec.log("modes", rr.TextDocument(_mode_table(model, sys_, md, ids), media_type="text/markdown"), static=True)
        tiny = 1e-6  # m: shapes are posed at µm scale (linear regime) and magnified to the display amplitude
        for k in order:
            phi = md.shapes[:, k]
            peak = float(np.max(np.linalg.norm(jac @ phi, axis=1)))
            q = np.outer(np.sin(theta), phi * tiny / peak)
            values = rr.AnyValues(mode_id=ids[k], frequency_hz=float(md.frequency_hz[k]),
                                  damping_ratio=float(md.damping_ratio[k]),
                                  name=f"{ids[k]} {md.frequency_hz[k]:.2f} Hz", display_amplitude_m=DISPLAY_AMPLITUDE)
            _log_scene(rec, f"modes/{ids[k]}", model, scene_kinematics(model, q, DISPLAY_AMPLITUDE / tiny, mjm), phase,
                       mjm, labels=False, extra=[values])
        q = np.real(np.outer(np.exp(1j * theta), deflection.response))
        _log_scene(rec, "ods", model, scene_kinematics(model, q, ods_mag, mjm), phase, mjm, labels=False,
                   extra=[rr.AnyValues(frequency_hz=f, magnification=ods_mag, peak_amplitude_m=peak_ods)])
        rec.flush()
        rec.disconnect()
        tmp.replace(path)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise
    return path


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
