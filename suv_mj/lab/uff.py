"""Universal File Format (UFF) exchange with a test lab through ``pyuff``: geometry (15), modes (55), functions (58).

Node numbers, for any number of bodies: the bodies in file order have blocks of 100 numbers, 100, 200, …, 800,
then 1000, 1100, … (the 900 block is the response points'): body ``b``'s mass centre is its block's first node
``100·b`` and its measurement points ``100·b + 1, 2, …`` (at most 99 a body); the driver seat is node 900,
``--point`` responses 901, 902, … and the hammer's point 999. A body keeps its number when bodies are added after
it. Directions follow UFF: 1, 2, 3 = +X, +Y, +Z, 4, 5, 6 = rotations about them, negative for the opposite sense;
a point measured along a vector that is no axis is written with direction 0 and the vector in its ID line 4.
Everything is SI: m, m/s², N, N·m, Hz, s. The drive is the reference of the model's FRFs (:func:`drive_reference`):
the mass-centre node of the body it acts on, the direction of its coordinate (the paper's gas torque: node 100,
the powertrain's mass centre, direction 5, about +Y).
A file is written whole to a temporary name beside ``path`` and then linked to ``path``, which fails if
``path`` exists: a user's file is never overwritten, and no half-written file is left under ``path``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import Model, ModelError

__all__ = ["HAMMER_NODE", "MAX_POINTS_PER_BODY", "MAX_FREQUENCY_HZ", "MAX_FRF_MAGNITUDE", "SEAT_NODE", "UNDAMPED_MARK",
           "FunctionRecord", "ModeRecord", "Node", "UffContent", "UffError",
           "body_node", "direction_code", "direction_vector", "drive_reference", "frf_set", "geometry_set", "mode_sets", "nodes", "read",
           "time_set", "write"]

SEAT_NODE = 900  #: the driver seat; the ``--point`` responses follow it (901, 902, …)
HAMMER_NODE = 999  #: the hammer's point of impact
MAX_POINTS_PER_BODY = 99  #: measurement points a body's block of 100 node numbers holds
_AXIS_CODES = {"x": 1, "y": 2, "z": 3, "rx": 4, "ry": 5, "rz": 6}


class UffError(ModelError):
    """A UFF file that cannot be written or read as asked (one line, exit 2 at the CLI)."""


@dataclass(frozen=True, eq=False)
class Node:
    """A numbered point: ``number``, ``body`` it is fixed to, ``position`` (3,) m global at rest, ``label``."""

    number: int
    body: str
    position: np.ndarray
    label: str


def body_node(model: Model, body: str) -> int:
    """The node of ``body``'s mass centre: 100 × its block (1-8 for the first eight bodies in file order, then 10,
    11, …: the 900 block holds the seat, the ``--point`` responses and the hammer's point)."""
    i = list(model.bodies).index(body) + 1
    return 100 * (i if i < SEAT_NODE // 100 else i + 1)


def drive_reference(model: Model) -> tuple[int, int]:
    """(node, direction) of the drive, the reference of the model's FRFs: the mass-centre node of the body it acts
    on and its coordinate's axis (1-3 translations, 4-6 rotations; the paper's gas torque: (100, 5))."""
    body, _, axis = model.excitation.drive.rpartition(".")
    return body_node(model, body), _AXIS_CODES[axis]


def nodes(model: Model, extra=()) -> list[Node]:
    """The model's nodes: every body's mass centre and measurement points, the seat, then the ``extra`` points.

    Raises
    ------
    UffError
        A body with more measurement points than its block of node numbers holds (:data:`MAX_POINTS_PER_BODY`).
    """
    out = []
    for name, b in model.bodies.items():
        base = body_node(model, name)
        if len(b.measurement_points) > MAX_POINTS_PER_BODY:
            raise UffError(f"{name}.measurement_points: {len(b.measurement_points)} points; UFF numbering gives a "
                           f"body {MAX_POINTS_PER_BODY} (nodes {base + 1}-{base + MAX_POINTS_PER_BODY})")
        out.append(Node(base, name, np.asarray(b.com, float), f"{name} mass centre"))
        for k, p in enumerate(b.measurement_points, start=1):
            out.append(Node(base + k, name, np.asarray(p, float), f"{name} point {k}"))
    out.append(Node(SEAT_NODE, model.seat.body, np.asarray(model.seat.point, float), "driver seat"))
    for k, p in enumerate(extra, start=1):
        out.append(Node(SEAT_NODE + k, p.body, np.asarray(p.position, float), p.label))
    return out


def direction_code(direction) -> int:
    """UFF direction of a unit vector: ±1, ±2, ±3 along an axis, 0 for any other vector."""
    d = np.asarray(direction, float)
    k = int(np.argmax(np.abs(d)))
    if np.isclose(abs(d[k]), 1.0) and np.allclose(np.delete(d, k), 0.0):
        return int(np.sign(d[k]) * (k + 1))
    return 0


def direction_vector(code: int) -> np.ndarray:
    """Unit vector of a translational UFF direction code (±1, ±2, ±3)."""
    if abs(code) not in (1, 2, 3):
        raise UffError(f"direction {code}: only translations (±1, ±2, ±3) can be compared")
    v = np.zeros(3)
    v[abs(code) - 1] = np.sign(code)
    return v


def geometry_set(node_list) -> dict:
    """Dataset 15 (nodes) of ``node_list``."""
    import pyuff

    n = len(node_list)
    pos = np.array([nd.position for nd in node_list], float)
    return pyuff.prepare_15(node_nums=np.array([nd.number for nd in node_list]), def_cs=np.zeros(n, int),
                            disp_cs=np.zeros(n, int), color=np.ones(n, int), x=pos[:, 0], y=pos[:, 1], z=pos[:, 2])


#: The words in an ID line of a normal-mode dataset 55 that say its frequencies are the undamped natural ones
#: (an FE solver's eigenvalues, eq. 26; what ``modes --uff`` writes). Without them a normal mode's frequency is
#: taken as a test gives it: the damped system's pole |λ|/2π.
UNDAMPED_MARK = "undamped natural frequency"


def mode_sets(node_list, shapes: np.ndarray, frequency_hz, damping_ratio, ids, *, title: str = "suv-mj") -> list[dict]:
    """Dataset 55 (normal modes) per mode: translations (m per unit modal coordinate) at each node.

    ``shapes`` (n_modes, n_nodes, 3), real; modal mass 1 (mass-normalised shapes). The frequencies are the undamped
    natural frequencies (eq. 26), and ID line 4 says so (:data:`UNDAMPED_MARK`).
    """
    import pyuff

    nums = np.array([nd.number for nd in node_list])
    out = []
    for k, (f, z, name) in enumerate(zip(frequency_hz, damping_ratio, ids)):
        s = np.asarray(shapes[k], float)
        out.append(pyuff.prepare_55(model_type=1, id1=str(name), id2=title, id3="normal mode, mass-normalised",
                                    id4=f"translations m; {UNDAMPED_MARK}", id5="NONE", analysis_type=2, data_ch=2, spec_data_type=8,
                                    data_type=2, n_data_per_node=3, r1=s[:, 0], r2=s[:, 1], r3=s[:, 2],
                                    node_nums=nums, load_case=1, mode_n=k + 1, modal_m=1.0, freq=float(f),
                                    modal_damp_vis=float(z), modal_damp_his=0.0))
    return out


def frf_set(name: str, frequency_hz, H, rsp: tuple[int, int], ref: tuple[int, int], *, ref_unit: str = "N*m",
            note: str = "NONE") -> dict:
    """Dataset 58, function type 4 (FRF): acceleration (m/s²) per reference unit (N·m or N), complex, double."""
    import pyuff

    return pyuff.prepare_58(binary=1, id1=name, id2="suv-mj", id3="accelerance", id4=note, id5="NONE", func_type=4,
                            rsp_ent_name=name[:10], rsp_node=int(rsp[0]), rsp_dir=int(rsp[1]), ref_ent_name="ref",
                            ref_node=int(ref[0]), ref_dir=int(ref[1]), abscissa_spacing=1,
                            abscissa_spec_data_type=18, abscissa_axis_units_lab="Hz", ordinate_spec_data_type=12,
                            ordinate_axis_units_lab="m/s^2", orddenom_spec_data_type=13,
                            orddenom_axis_units_lab=ref_unit, x=np.asarray(frequency_hz, float),
                            data=np.asarray(H, complex))


def time_set(name: str, time_s, values, rsp: tuple[int, int], *, spec: int = 12, unit: str = "m/s^2",
             note: str = "NONE") -> dict:
    """Dataset 58, function type 1 (time response), real, double; ``spec`` 12 acceleration, 13 force."""
    import pyuff

    t = np.asarray(time_s, float)
    return pyuff.prepare_58(binary=1, id1=name, id2="suv-mj", id3="time response", id4=note, id5="NONE", func_type=1,
                            rsp_ent_name=name[:10], rsp_node=int(rsp[0]), rsp_dir=int(rsp[1]), ref_ent_name="NONE",
                            ref_node=0, ref_dir=0, abscissa_spacing=1, abscissa_spec_data_type=17,
                            abscissa_axis_units_lab="s", ordinate_spec_data_type=spec, ordinate_axis_units_lab=unit,
                            orddenom_spec_data_type=0, x=t, data=np.asarray(values, float))


def write(path, datasets) -> Path:
    """Write ``datasets`` (pyuff dicts) to the new file ``path``; refuse (UffError) if it exists.

    The file is written whole to a hidden temporary name beside ``path`` and then linked to ``path``; a failure or
    a Ctrl-C on the way (a :class:`KeyboardInterrupt`, whatever pyuff makes of it) leaves no file behind.
    """
    import pyuff

    from ..util.io import keep_interrupts, printable

    path = Path(path)
    shown = printable(str(path))
    if path.exists() or path.is_symlink():
        raise UffError(f"--uff {shown}: exists; choose a new file (an existing file is never overwritten)")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with keep_interrupts():
            writer = pyuff.UFF(str(tmp))
            # pyuff re-reads the whole file (its index of sets) after every set it writes, which makes a file of n
            # sets cost n² reads; the writer is never read from, so the index is not kept: the bytes are the same.
            writer.refresh = lambda: False
            writer.write_sets(list(datasets), mode="overwrite")
            os.link(tmp, path)  # fails if path appeared meanwhile: never replaces it
    except FileExistsError:
        raise UffError(f"--uff {shown}: exists; choose a new file (an existing file is never overwritten)") from None
    except OSError as exc:
        raise UffError(f"--uff {shown}: cannot be written ({exc.strerror or exc.__class__.__name__})") from None
    finally:
        tmp.unlink(missing_ok=True)
    return path


@dataclass(frozen=True, eq=False)
class FunctionRecord:
    """One dataset 58: ``name``, ``func_type`` (1 time, 4 FRF), response and reference (node, direction), ``x``, ``data``."""

    name: str
    func_type: int
    rsp: tuple[int, int]
    ref: tuple[int, int]
    x: np.ndarray
    data: np.ndarray
    note: str = ""


@dataclass(frozen=True, eq=False)
class ModeRecord:
    """One dataset 55: ``name``, ``frequency_hz``, ``damping_ratio``, ``node_nums`` (n,), ``shape`` (n, 3; complex
    for a complex mode), ``frequency`` (``"damped"``: the damped system's pole |λ|/2π, what a test identifies and
    a complex eigenvalue gives; ``"undamped"``: the undamped natural frequency, marked so in an ID line of a
    normal mode, :data:`UNDAMPED_MARK`)."""

    name: str
    frequency_hz: float
    damping_ratio: float
    node_nums: np.ndarray
    shape: np.ndarray
    frequency: str = "damped"


@dataclass(frozen=True, eq=False)
class UffContent:
    """What :func:`read` found: ``geometry`` {node: position (3,) m}, ``functions`` (58), ``modes`` (55);
    ``skipped`` the types of the datasets not read, ``dropped`` the FRFs left out because they are zero at every
    frequency (a dead channel, or a direction the structure does not move in), each described."""

    geometry: dict = field(default_factory=dict)
    functions: tuple = ()
    modes: tuple = ()
    skipped: tuple = ()
    dropped: tuple = ()


#: Frequencies a UFF file may give (Hz): a lumped vehicle model answers below a few hundred Hz, a lab measures to kHz.
MAX_FREQUENCY_HZ = 1e6
#: The largest FRF magnitude a file may give (m/s² per N or N·m): pyuff writes an infinity as 1.8e308.
MAX_FRF_MAGNITUDE = 1e20


def read(path) -> UffContent:
    """Read datasets 15/2411 (geometry), 55 (modes) and 58 (functions) of a UFF file; others are listed as skipped.

    Every dataset is validated as the model file is, before anything is compared: a missing field, an array of
    the wrong length, a number that is not finite, a frequency at or below 0 Hz (a mode) or below 0 Hz (a
    function), beyond :data:`MAX_FREQUENCY_HZ`, and a mode shape that is zero at every node are refused. An FRF
    that is zero at every frequency is left out and listed in ``dropped`` (a file with nothing else to compare is
    refused by :func:`suv_mj.lab.labtest.compare`).

    Raises
    ------
    UffError
        One line naming the file, the dataset (its position, type and name) and the field.
    """
    import pyuff

    from ..util.io import MAX_RUN_FILE_BYTES, check_input_file, keep_interrupts, printable

    path = Path(path)
    shown = printable(str(path))
    check_input_file(path, str(path), UffError, MAX_RUN_FILE_BYTES)
    try:
        with keep_interrupts():
            sets = pyuff.UFF(str(path)).read_sets()
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # pyuff raises bare Exceptions for malformed files
        raise UffError(f"{shown}: not a readable UFF file ({exc.__class__.__name__}: "
                       f"{printable(str(exc))[:80]})") from None
    if isinstance(sets, dict):
        sets = [sets]
    if not sets:
        raise UffError(f"{shown}: not a universal file: pyuff finds no dataset in it; a test file has geometry "
                       "(15) and FRFs (58) or modes (55)")
    geom, funcs, modes, skipped, dropped = {}, [], [], [], []
    for i, s in enumerate(sets, start=1):
        t = s.get("type") if isinstance(s, dict) else None
        name = printable(str(s.get("id1", "")).strip())[:40] if isinstance(s, dict) else ""
        where = f"{shown}: dataset {i} (type {t}{', ' + repr(name) if name else ''})"
        if t in (15, 2411):
            nums = _ints(s, "node_nums", where)
            xyz = [_reals(s, k, where, len(nums)) for k in ("x", "y", "z")]
            for n, x, y, z in zip(nums, *xyz):
                geom[int(n)] = np.array([x, y, z], float)
        elif t == 58:
            func_type = int(_ints(s, "func_type", where, 1)[0])
            label = "x (frequency, Hz)" if func_type == 4 else "x (abscissa)"
            x = _reals(s, "x", where, shown=label)
            data = _numbers(s, "data", where, len(x))
            if func_type == 4:
                _frequencies(x, f"{where}: {label}", zero_allowed=True)
                if np.any(np.abs(data) > MAX_FRF_MAGNITUDE):
                    raise UffError(f"{where}: data: {np.abs(data).max():.3g} is beyond the plausible range "
                                   f"(|FRF| <= {MAX_FRF_MAGNITUDE:g}; an infinity written as a number?)")
                if not np.any(data != 0):  # a dead channel (or one the model cannot move): nothing to compare
                    dropped.append(f"dataset {i}{' (' + repr(name) + ')' if name else ''}: zero at every frequency")
                    continue
            rsp = tuple(int(_ints(s, k, where, 1)[0]) for k in ("rsp_node", "rsp_dir"))
            ref = tuple(int(_ints(s, k, where, 1)[0]) for k in ("ref_node", "ref_dir"))
            funcs.append(FunctionRecord(str(s.get("id1", "")).strip(), func_type, rsp, ref, x, data,
                                        str(s.get("id4", "")).strip()))
        elif t == 55:
            modes.append(_mode_record(s, where))
        else:
            skipped.append(t)
    return UffContent(geom, tuple(funcs), tuple(modes), tuple(skipped), tuple(dropped))


def _mode_record(s: dict, where: str) -> ModeRecord:
    """Dataset 55 as a mode: a normal mode (analysis type 2: ``freq`` in Hz, viscous damping ratio) or a complex
    mode (3 or 7: the eigenvalue λ in rad/s gives |λ|/2π and −Re λ/|λ|; its shape stays complex)."""
    nums = _ints(s, "node_nums", where)
    kind = int(_ints(s, "analysis_type", where, 1)[0]) if "analysis_type" in s else 2
    if kind in (3, 7):
        eig = complex(_numbers(s, "eig", where, 1, shown="eig (eigenvalue, rad/s)")[0])
        if not (eig.real <= 0 and eig.imag != 0):
            raise UffError(f"{where}: eig (eigenvalue, rad/s): {eig:.4g} is not the pole of a vibration (its real "
                           "part must be 0 or below, its imaginary part not 0)")
        freq = np.array([abs(eig) / (2 * np.pi)])
        _frequencies(freq, f"{where}: eig (eigenvalue, rad/s)", zero_allowed=False)
        damp = float(-eig.real / abs(eig))
        shape = np.column_stack([_numbers(s, f"r{k}", where, len(nums)).astype(complex) for k in (1, 2, 3)])
        frequency = "damped"
    elif kind == 2:
        freq = _reals(s, "freq", where, 1, shown="freq (Hz)")
        _frequencies(freq, f"{where}: freq (Hz)", zero_allowed=False)
        damp = float(_reals(s, "modal_damp_vis", where, 1)[0]) if "modal_damp_vis" in s else 0.0
        shape = np.column_stack([np.real(_numbers(s, f"r{k}", where, len(nums))) for k in (1, 2, 3)])
        marks = " ".join(str(s.get(f"id{k}", "")) for k in range(1, 6)).lower()
        frequency = "undamped" if UNDAMPED_MARK in marks else "damped"
    else:
        raise UffError(f"{where}: analysis_type: {kind}; a mode shape is a normal mode (2) or a complex mode (3, 7)")
    if not np.any(shape != 0):
        raise UffError(f"{where}: r1, r2, r3: the mode shape is zero at every node")
    return ModeRecord(str(s.get("id1", "")).strip(), float(freq[0]), damp, np.asarray(nums, int), shape, frequency)


def _numbers(s: dict, key: str, where: str, length: int | None = None, *, shown: str | None = None) -> np.ndarray:
    """Field ``key`` of dataset ``s`` as a finite numeric array (of ``length`` values if given); the messages name
    it ``shown`` (default ``key``)."""
    where = f"{where}: {shown or key}"
    if key not in s:
        raise UffError(f"{where}: missing")
    try:
        a = np.atleast_1d(np.asarray(s[key]))
        if a.dtype.kind not in "biufc":
            a = a.astype(float)
    except (TypeError, ValueError):
        raise UffError(f"{where}: not numbers") from None
    if a.ndim != 1 or (length is not None and len(a) != length):
        raise UffError(f"{where}: {a.size} values, expected {length if length is not None else 'a list'}")
    if not a.size:
        raise UffError(f"{where}: empty")
    bad = ~np.isfinite(a)
    if bad.any():
        raise UffError(f"{where}: value {int(np.argmax(bad)) + 1} is {a[bad][0]} (not a finite number)")
    return a


def _reals(s: dict, key: str, where: str, length: int | None = None, *, shown: str | None = None) -> np.ndarray:
    a = _numbers(s, key, where, length, shown=shown)
    if a.dtype.kind == "c":
        if np.any(a.imag != 0):
            raise UffError(f"{where}: {shown or key}: complex values, expected real numbers")
        a = a.real
    return a.astype(float)


def _ints(s: dict, key: str, where: str, length: int | None = None) -> np.ndarray:
    a = _reals(s, key, where, length)
    if np.any(a != np.round(a)) or np.any(np.abs(a) > 2**31):
        raise UffError(f"{where}: {key}: expected whole numbers")
    return a.astype(np.int64)


def _frequencies(f: np.ndarray, where: str, *, zero_allowed: bool) -> None:
    low = f < 0 if zero_allowed else f <= 0
    if low.any():
        raise UffError(f"{where}: {f[low][0]:g} Hz; a frequency must be {'0 or above' if zero_allowed else 'above 0'}")
    if np.any(f > MAX_FREQUENCY_HZ):
        raise UffError(f"{where}: {f.max():g} Hz is beyond the plausible range (<= {MAX_FREQUENCY_HZ:g} Hz)")
