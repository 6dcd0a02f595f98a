"""What the tests share: comparing generated documents, the repository's paths, the owned-tree snapshot.

Tests import this module, never each other.
"""

from __future__ import annotations

import ast
import contextlib
import difflib
import functools
import json
import hashlib
import math
import os
import re
from decimal import Decimal
from pathlib import Path

import numpy as np

from suv_mj.analyses.plots import MAX_LEGEND_LABEL

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
#: The shipped model file's text, for tests that write a changed copy of it.
SHIPPED_TEXT = (MODELS / "suv_idle.toml").read_text(encoding="utf-8")

# A number as documents print it: optional sign (ASCII or U+2212), digits, decimals, exponent.
_NUMBER = re.compile(r"(?<![\w.])([-+\u2212]?)(\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)(?![\w])")


def _tokens(text: str) -> list[tuple[str, str]]:
    """The text as (kind, token): numbers apart from the words between them."""
    out, pos = [], 0
    for m in _NUMBER.finditer(text):
        if m.start() > pos:
            out.append(("text", text[pos:m.start()]))
        out.append(("number", m.group(0)))
        pos = m.end()
    if pos < len(text):
        out.append(("text", text[pos:]))
    return out


def _value_and_unit(token: str) -> tuple[float, float]:
    """The number a token prints and one unit of its last printed digit."""
    sign = -1.0 if token[:1] in "-\u2212" else 1.0
    body = token.lstrip("+-\u2212")
    d = Decimal(body)
    return sign * float(d), float(Decimal(1).scaleb(d.as_tuple().exponent))


def document_differences(expected: str, actual: str, limit: int = 8) -> list[str]:
    """Where ``actual`` differs from ``expected``, word for word, each number allowed one unit of its last digit.

    Two machines whose BLAS round differently print ``78.81`` and ``78.82``, or ``+0.00`` and ``-0.00``, for the
    same result; any other difference (a word, a number off by more, a number missing) is reported, with its line.
    """
    a, b = _tokens(expected), _tokens(actual)
    if [k for k, _ in a] != [k for k, _ in b] or any(x != y for (k, x), (_, y) in zip(a, b) if k == "text"):
        diff = difflib.unified_diff(expected.splitlines(), actual.splitlines(), "expected", "actual", lineterm="", n=0)
        return [line for line in diff][2:2 + limit] or ["the texts differ in their words"]
    out = []
    line = 1
    for (kind, x), (_, y) in zip(a, b):
        if kind == "number" and x != y:
            (vx, ux), (vy, uy) = _value_and_unit(x), _value_and_unit(y)
            if not math.isclose(vx, vy, rel_tol=0.0, abs_tol=max(ux, uy) * (1 + 1e-9)):
                out.append(f"line {line}: {x} != {y}")
        line += x.count("\n")
    return out[:limit]


def assert_same_document(expected: str, actual: str, what: str, fix: str = "") -> None:
    """Fail naming ``what`` (and how to regenerate it) when the documents differ beyond the last printed digit."""
    diffs = document_differences(expected, actual)
    assert not diffs, f"{what} is out of date{': ' + fix if fix else ''}\n" + "\n".join(diffs)


_DIGESTS: dict[tuple, str] = {}


def _file_digest(p: str, st: os.stat_result) -> str:
    """The file's SHA-256, read again only when its inode, size, mtime or ctime changed: every write changes the
    ctime, which no program can set back, so a file whose stat is the same still holds the bytes hashed before (the
    safety tests digest the checkout's source, models/ and reports/ around hundreds of commands)."""
    key = (p, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    if key not in _DIGESTS:
        _DIGESTS[key] = hashlib.sha256(Path(p).read_bytes()).hexdigest()
    return _DIGESTS[key]


def _entry_digest(p: str, st: os.stat_result) -> str:
    """What :func:`tree_digest` records of one path, from its lstat."""
    import stat

    if stat.S_ISLNK(st.st_mode):
        return "-> " + os.readlink(p)
    if stat.S_ISREG(st.st_mode):
        return _file_digest(p, st)
    return "dir" if stat.S_ISDIR(st.st_mode) else "special"


def tree_digest(*roots: Path) -> dict[str, str]:
    """Every file and link under ``roots``: path → content digest (or link target / kind); Python's bytecode
    caches (``__pycache__``, ``*.pyc``), which the interpreter writes as it imports, are left out. Links to folders
    are recorded, not followed. One ``scandir`` pass and one ``lstat`` per entry (the safety tests digest what the
    user owns around hundreds of refusals)."""
    out = {}
    for root in map(Path, roots):
        if "__pycache__" in root.parts or root.suffix == ".pyc":
            continue
        try:
            out[str(root)] = _entry_digest(str(root), os.lstat(root))
        except FileNotFoundError:
            continue
        folders = [str(root)] if out[str(root)] == "dir" else []
        while folders:
            with os.scandir(folders.pop()) as entries:
                for e in entries:
                    if e.name == "__pycache__" or os.path.splitext(e.name)[1] == ".pyc":
                        continue
                    try:
                        out[e.path] = _entry_digest(e.path, e.stat(follow_symlinks=False))
                    except FileNotFoundError:  # removed meanwhile
                        continue
                    if out[e.path] == "dir":
                        folders.append(e.path)
    return out


@functools.lru_cache(maxsize=None)
def _parsed(path: str, mtime_ns: int) -> tuple[ast.Module, tuple[ast.AST, ...]]:
    import gc

    # tens of thousands of new nodes would set off the collector's full passes over a test process's large heap
    enabled = gc.isenabled()
    gc.disable()
    try:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"), path)
        return tree, tuple(ast.walk(tree))
    finally:
        if enabled:
            gc.enable()


def source_nodes(path: Path) -> tuple[ast.AST, ...]:
    """Every node of a Python file's syntax tree (``ast.walk`` order), parsed once a process while the file is
    unchanged: the import-layer, one-definition and vehicle-agnostic tests all read the whole package. Do not
    modify the nodes."""
    return _parsed(str(path), Path(path).stat().st_mtime_ns)[1]


def owned_tree() -> dict[str, str]:
    """What the user owns in a checkout: models/, reports/, README.md and the package source."""
    return tree_digest(MODELS, ROOT / "reports", ROOT / "README.md", ROOT / "suv_mj")


def readme_between(begin: str, end: str) -> str:
    """The README's text between two markers."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return text.split(begin, 1)[1].split(end, 1)[0]


def figure_texts(fig):
    """(artist, its axes or None) for every visible text the figure draws: titles (the figure's too), labels,
    notes, legends (the figure's too)."""
    out = [(t, None) for t in fig.texts]
    if fig._suptitle is not None and fig._suptitle.get_text():
        out.append((fig._suptitle, None))
    out += [(legend, None) for legend in fig.legends]
    for ax in fig.axes:
        out += [(t, ax) for t in ax.texts]
        out += [(t, None) for t in (ax.title, ax.xaxis.label, ax.yaxis.label) if t.get_text()]
        if ax.get_legend() is not None:
            out.append((ax.get_legend(), ax))
    return [(t, ax) for t, ax in out if t.get_visible()]


def _overlap(a, b, pad=0.5) -> bool:
    return a.x0 + pad < b.x1 and b.x0 + pad < a.x1 and a.y0 + pad < b.y1 and b.y0 + pad < a.y1


def check_figure_layout(fig, cover_check=True):
    """Nothing drawn outside its axes or the figure, legends short and over no curve, no figure says "baseline";
    no two texts inside one axes (annotations, direct labels, its legend) overlap."""
    # the layout and every text's extent without rasterising (the same extents as a full draw, at half the cost)
    fig.draw_without_rendering()
    r = fig.canvas.get_renderer()
    box = fig.bbox
    for ax in fig.axes:
        inside = [t for t in ax.texts if t.get_visible() and t.get_text().strip()]
        if ax.get_legend() is not None:
            inside.append(ax.get_legend())
        from matplotlib.text import Text

        # an annotation's own extent includes its arrow; the words are what must not touch
        extents = [Text.get_window_extent(t, r) if isinstance(t, Text) else t.get_window_extent(r) for t in inside]
        for i in range(len(inside)):
            for j in range(i):
                assert not _overlap(extents[i], extents[j]), (inside[i], inside[j])
    for t, ax in figure_texts(fig):
        e = t.get_window_extent(r)
        assert box.x0 - 1 <= e.x0 and e.x1 <= box.x1 + 1 and box.y0 - 1 <= e.y0 and e.y1 <= box.y1 + 1, t
        if ax is not None:  # annotations and legends sit inside their axes
            a = ax.get_window_extent(r)
            assert a.x0 - 1 <= e.x0 and e.x1 <= a.x1 + 1 and a.y0 - 1 <= e.y0 and e.y1 <= a.y1 + 1, t
    for ax in fig.axes:
        if ax.get_legend() is not None:
            for t in ax.get_legend().get_texts():
                assert len(t.get_text()) <= MAX_LEGEND_LABEL
            if cover_check:  # no curve point under the legend
                legend = ax.get_legend().get_window_extent(r)
                for line in ax.get_lines():
                    xy = line.get_transform().transform(np.column_stack(line.get_data()))
                    inside = ((xy[:, 0] > legend.x0) & (xy[:, 0] < legend.x1)
                              & (xy[:, 1] > legend.y0) & (xy[:, 1] < legend.y1))
                    assert not np.any(inside), line.get_label()
    words = " ".join(t.get_text() for t, _ in figure_texts(fig) if hasattr(t, "get_text"))
    words += " ".join(x.get_text() for ax in fig.axes if ax.get_legend() for x in ax.get_legend().get_texts())
    assert "baseline" not in words
    return words


#: The optimiser budget of a test that checks a search's plumbing (it runs, its result is reported and saved, the
#: pipeline around it), not its optimum: three generations of four members per variable, no L-BFGS-B polish.
SMALL_SEARCH = {"maxiter": 3, "popsize": 4, "polish": False}


def small_search(monkeypatch, **budget) -> None:
    """Every search of the test (``suv_mj.studies.optimize.minimize_box``, whoever calls it) on ``budget``
    (default :data:`SMALL_SEARCH`), whatever budget its caller asks for."""
    from suv_mj.studies import optimize

    real, budget = optimize.minimize_box, budget or SMALL_SEARCH
    monkeypatch.setattr(optimize, "minimize_box", lambda *a, **k: real(*a, **{**k, **budget}))


def short_hammer_records(monkeypatch, duration_s: float = 4.0) -> None:
    """Every virtual hammer test of the test (``suv_mj.lab.hammer.hammer_test``, whoever calls it) on records of
    ``duration_s`` seconds a hit instead of its settings' own, for tests of a command's flow rather than of the
    identification's accuracy."""
    import dataclasses

    from suv_mj.lab import hammer

    real = hammer.hammer_test
    monkeypatch.setattr(hammer, "hammer_test", lambda model, point, settings=None, **kw: real(
        model, point, dataclasses.replace(settings or hammer.HammerSettings(), duration_s=duration_s), **kw))


class FigureReplay:
    """Each figure of a result rasterised once for real, and its PNG given again to the result's later saves.

    A test that saves one result several times (into a folder, a run folder, a new folder) checks each save's files;
    rasterising the same figure of the same data again is the same code path, so only the first save draws:
    ``with replay.drawing(key): r.save(a)`` keeps its PNGs, ``with replay.again(key): r.save(b)`` gives them back in
    order (the figure itself is still built by the code under test, then closed), and refuses a save that writes
    more or fewer figures than the first.
    """

    def __init__(self):
        self.drawn: dict = {}

    @contextlib.contextmanager
    def drawing(self, key):
        import pytest
        from suv_mj.util import figures

        draw, pngs = figures.to_png, self.drawn.setdefault(key, [])

        def keep(fig, *args, **kwargs):
            pngs.append(draw(fig, *args, **kwargs))
            return pngs[-1]

        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(figures, "to_png", keep)
            yield

    @contextlib.contextmanager
    def again(self, key):
        import pytest
        from suv_mj.util import figures

        pngs, given = self.drawn[key], []

        def replay(fig, *args, **kwargs):
            figures.pyplot().close(fig)
            assert len(given) < len(pngs), f"{key}: a later save writes more figures than the first"
            given.append(pngs[len(given)])
            return given[-1]

        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(figures, "to_png", replay)
            yield
        assert len(given) == len(pngs), f"{key}: a later save writes fewer figures than the first"


def blueprint_columns(path) -> dict:
    """(entity path, component column) → every value the recording at ``path`` gives it in its blueprint."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    out = {}
    for ch in reader.store(store=reader.blueprints()[0]).stream().to_chunks():
        b = ch.to_record_batch()
        for n in b.schema.names:
            if ":" in n:  # components only: the time columns need pandas to become datetimes
                out.setdefault((ch.entity_path, n), []).extend(b.column(n).to_pylist())
    return out


def band_script_and_block():
    """``scripts/band_readme.py`` as a module, and the README's band block it writes."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("band_readme", ROOT / "scripts" / "band_readme.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod, readme_between(mod.BEGIN, mod.END)


def assert_lines_in_document(lines, document: str, what: str, fix: str = "") -> None:
    """Each of ``lines`` is a line of ``document``, word for word, numbers within one unit of their last digit."""
    have = document.splitlines()
    missing = [line for line in lines if not any(not document_differences(line, h) for h in have)]
    assert not missing, f"{what} is out of date{': ' + fix if fix else ''}\nmissing: " + "\n".join(missing)


# ------------------------------------------------------------------------- the paper's vehicle
#: The paper's 13 mode names, as its model files' ``[mode_names]`` give them: Table 3's ten and the three it does not
#: tabulate (typed from the paper, not read from the package).
PAPER_MODE_IDS = ("powertrain.bounce", "powertrain.pitch", "powertrain.roll", "radiator.bounce", "radiator.roll",
                  "intercooler.bounce", "floor.bounce", "floor.pitch", "floor.roll", "floor.bending", "floor.torsion",
                  "floor.bending_2", "floor.torsion_2")
#: Table 3's simulation column (Hz), typed from the paper: the shipped model is calibrated to it.
TABLE3_SIMULATION_HZ = {"powertrain.bounce": 6.7, "powertrain.pitch": 15.3, "powertrain.roll": 21.1,
                        "radiator.bounce": 19.4, "radiator.roll": 30.3, "intercooler.bounce": 31.0,
                        "floor.bounce": 1.2, "floor.pitch": 1.7, "floor.bending": 25.2, "floor.torsion": 28.0}
#: The coordinate axis each of the paper's motion words stands for.
_PAPER_MOTION_AXIS = {"bounce": "z", "pitch": "ry", "roll": "rx", "bending": "ry", "torsion": "rx"}


def assert_paper_modes_named_by_their_shapes(coordinates, M, frequency_hz, shapes, ids, apart: float = 0.0) -> None:
    """Each of the paper's mode names stands on its own shape, judged here from the mass-weighted shares
    φᵢ(Mφ)ᵢ of the coordinates (not the package's energy naming): ``<part>.bounce|pitch|roll`` has its largest share
    in ``<part>.z|ry|rx`` (the floor's rigid modes in the front floor's), ``floor.bending*`` / ``floor.torsion*`` in
    a hinged segment's ``ry`` / ``rx``, and the second of each floor pair lies above the first. Two swapped names
    fail here. ``apart``: check only the modes at least that relative distance in frequency from every other (two
    veering modes share their shapes)."""
    coordinates = list(coordinates)
    shapes = np.asarray(shapes)
    f = np.asarray(frequency_hz, dtype=float)
    assert sorted(ids) == sorted(PAPER_MODE_IDS)
    for k, name in enumerate(ids):
        if np.any((np.abs(f - f[k]) < apart * f[k]) & (np.arange(len(f)) != k)):
            continue
        phi = shapes[:, k].real
        share = phi * (np.asarray(M) @ phi)
        top = coordinates[int(np.argmax(share))]
        part, motion = name.split(".")
        motion = motion.partition("_")[0]  # floor.bending_2 is a bending
        axis = _PAPER_MOTION_AXIS[motion]
        if part != "floor":
            assert top == f"{part}.{axis}", (name, top)
        elif motion in ("bounce", "pitch", "roll"):
            assert top == f"front_floor.{axis}", (name, top)
        else:
            assert top in (f"middle_floor.{axis}", f"rear_floor.{axis}"), (name, top)
    hz = dict(zip(ids, frequency_hz))
    for pair in ("floor.bending", "floor.torsion"):
        assert hz[pair] < hz[pair + "_2"], pair


#: The paper's six bodies and its floor segments (sec. 3).
PAPER_BODIES = ("powertrain", "radiator", "intercooler", "front_floor", "middle_floor", "rear_floor")
PAPER_FLOOR = ("front_floor", "middle_floor", "rear_floor")
#: Table 4's eight design variables, in the paper's order.
TABLE4_KEYS = ("radiator.mass", "radiator.bushing.stiffness", "radiator.hose_upper.stiffness",
               "radiator.hose_lower.stiffness", "intercooler.mass", "intercooler.bushing.stiffness",
               "intercooler.hose_upper.stiffness", "intercooler.hose_lower.stiffness")


# ------------------------------------------------------------------------- small model files for the tests
def toml_list(x) -> str:
    """A number list as TOML (and JSON) writes it."""
    return json.dumps(np.asarray(x, dtype=float).tolist())


def vehicle_text(bodies: str, connectors: str, joints: str = "", drive: str = "block.ry", seat: str = "block",
                 point=(0.1, 0.1, 0.1)) -> str:
    """A small model file around ``bodies``, ``connectors`` and ``joints`` (TOML text), driven by a torque."""
    src = 'source = "test"'
    return f"""[meta]
name = "test"
schema = 2
[excitation]
drive = "{drive}"
frequency = {{ value = "20 Hz", {src} }}
engine_speed = {{ value = "600 rpm", {src} }}
order = {{ value = "2", {src} }}
amplitude = {{ value = "10 N*m", {src} }}
[seat]
body = "{seat}"
point = {{ value = {toml_list(point)}, unit = "m", {src} }}
level_reference = {{ value = "1 um/s^2", {src} }}
[solver]
integrator = "RK4"
steps_per_period = {{ value = "40", {src} }}
window_periods = {{ value = "20", {src} }}
tolerance_db = {{ value = "0.05", {src} }}
max_duration = {{ value = "30 s", {src} }}
connector_length = {{ value = "100 mm", {src} }}
{bodies}
{connectors}
{joints}
"""


def body_table(name, mass, inertia, com, dofs):
    """A body table of a small test vehicle (a 0.4 m display box, its mass centre as measurement point)."""
    src = 'source = "test"'
    return f"""[{name}]
dofs = {json.dumps(list(dofs))}
mass = {{ value = "{mass} kg", {src} }}
inertia = {{ value = {toml_list(inertia)}, unit = "kg*m^2", {src} }}
com = {{ value = {toml_list(com)}, unit = "m", {src} }}
size = {{ value = [0.4, 0.4, 0.4], unit = "m", {src} }}
measurement_points = {{ value = [{toml_list(com)}], unit = "m", {src} }}
"""


def springs_table(key, a, b, k, points, directions, kind="mount", damping=1.0):
    """A connector group of a small test vehicle (stiffness N/m, damping kg/s per instance, default 1 kg/s)."""
    src = 'source = "test"'
    return f"""[{key}]
kind = "{kind}"
body_a = "{a}"
body_b = "{b}"
stiffness = {{ value = "{k} N/m", {src} }}
damping = {{ value = "{damping:.6g} kg/s", {src} }}
points = {{ value = {toml_list(points)}, unit = "m", {src} }}
directions = {{ value = {toml_list(directions)}, unit = "", {src} }}
"""


def hinge_table(name, parent, child, point, axis, k):
    """A joint with one hinge (stiffness N·m/rad) of a small test vehicle."""
    return f"""[joints.{name}]
parent = "{parent}"
child = "{child}"
point = {{ value = {toml_list(point)}, unit = "m", source = "test" }}
[joints.{name}.{axis}]
stiffness = {{ value = "{k} N*m/rad", source = "test" }}
damping = {{ value = "2 N*m*s/rad", source = "test" }}
"""


def random_vehicle(seed: int) -> str:
    """A model file of a random structure the schema allows: 2–5 bodies, each a root with a random set of motions
    or a joint's child (of the ground or of an earlier body) with a random set of hinges, held by isotropic mounts
    (three springs at a point) to the ground or to another body at random points, the drive on a random coordinate.
    The bodies are written in a random order (a child may come before its parent)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 6))
    names = [f"part{i}" for i in range(n)]
    parts, joints, mounts, coords = [], [], [], []
    for i, name in enumerate(names):
        mass = float(rng.uniform(5, 50))
        box = rng.uniform(0.2, 0.8, 3)
        inertia = mass * (box[[1, 0, 0]] ** 2 + box[[2, 2, 1]] ** 2) / 12
        com = rng.uniform(-1, 1, 3) + [0, 0, 1.5]
        hang = i > 0 and rng.random() < 0.5
        if hang:
            parent = names[int(rng.integers(0, i))] if rng.random() < 0.8 else "ground"
            axes = [a for a in ("rx", "ry", "rz") if rng.random() < 0.6] or ["ry"]
            point = com + rng.uniform(-0.4, 0.4, 3)
            table = f"""[joints.j{i}]
parent = "{parent}"
child = "{name}"
point = {{ value = {toml_list(point)}, unit = "m", source = "test" }}
"""
            for a in axes:
                table += f"""[joints.j{i}.{a}]
stiffness = {{ value = "{rng.uniform(1e3, 1e4):.6g} N*m/rad", source = "test" }}
damping = {{ value = "{10 * rng.uniform(1, 20):.6g} N*m*s/rad", source = "test" }}
"""
            joints.append(table)
            dofs = axes
        else:
            dofs = [a for a in ("x", "y", "z", "rx", "ry", "rz") if rng.random() < 0.6] or ["z"]
        coords += [f"{name}.{a}" for a in dofs]
        parts.append(body_table(name, round(mass, 3), [*np.round(inertia, 4), 0, 0, 0], np.round(com, 3), dofs)
                     .replace("[0.4, 0.4, 0.4]", toml_list(np.round(box, 3))))
        for m in range(3):  # three isotropic mounts, each at its own point
            other = "ground" if (i == 0 or rng.random() < 0.5) else names[int(rng.integers(0, i))]
            point = np.round(com + rng.uniform(-0.3, 0.3, 3), 3)
            k = mass * (2 * math.pi * rng.uniform(4, 15)) ** 2 / 9
            c = 2 * 0.05 * math.sqrt(k * mass / 9)  # about 5 % of critical on its own: rubber, and a time domain
            # whose start-up transient dies within a few windows (at 1 kg/s it beat for minutes)
            mounts.append(springs_table(f"{name}.mount{m}", other, name, round(k, 1), [point] * 3, np.eye(3),
                                        damping=c))
    order = rng.permutation(n)
    body_text = "".join(parts[j] for j in order)
    drive = coords[int(rng.integers(0, len(coords)))]
    seat = names[int(rng.integers(0, n))]
    com = next(line for line in parts[names.index(seat)].splitlines() if line.startswith("com"))
    point = np.array(json.loads(com.split("value = ", 1)[1].split(", unit")[0])) + [0.05, 0.05, 0.0]  # off-centre
    text = vehicle_text(body_text, "".join(mounts), "".join(joints), drive=drive, seat=seat, point=tuple(point))
    if drive.rpartition(".")[2] in ("x", "y", "z"):
        text = text.replace('"10 N*m"', '"10 N"')
    return text


def refused(capsys, argv, *needles, where: Path | None = None) -> str:
    """Run ``suv-mj argv`` in-process: exit 2, one stderr line naming every needle, no traceback, and nothing
    created, changed or removed in ``where`` (default the working folder) or in what the user owns."""
    from suv_mj.cli import app as cli

    where = Path.cwd() if where is None else where
    before, owned = tree_digest(where), owned_tree()
    code = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("suv-mj: error:") and len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, (n, err)
    assert tree_digest(where) == before, "a file was created, changed or removed"
    assert owned_tree() == owned, "models/, reports/, README.md or the package source changed"
    return err


def no_work(monkeypatch):
    """Make any computation fail loudly: a refusal must come before the work starts."""
    from suv_mj.dynamics import linear, simulate

    def boom(*a, **k):
        raise AssertionError("the command computed before refusing its output")

    monkeypatch.setattr(linear, "linearize", boom)
    monkeypatch.setattr(simulate, "idle", boom)


class held_elsewhere:
    """Context manager: another process holds the run lock of ``target`` (:class:`suv_mj.util.runs.RunLock`)
    until the block ends; ``as`` gives its pid. The other process releases the lock cleanly (no lock file left)."""

    _CODE = ("import sys\nfrom suv_mj.util.runs import RunLock\n"
             "with RunLock(sys.argv[1], sys.argv[2]):\n    print('held', flush=True)\n    sys.stdin.read()\n")

    def __init__(self, target: Path, option: str = "--out"):
        self.args = (str(target), option)

    def __enter__(self) -> int:
        import subprocess
        import sys

        self.proc = subprocess.Popen([sys.executable, "-c", self._CODE, *self.args], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout.readline().strip() == "held"
        return self.proc.pid

    def __exit__(self, *exc) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=60)
        self.proc.stdout.close()


def variant(tmp: Path, old: str, new: str, name: str = "variant.toml") -> Path:
    """A copy of the shipped model file in ``tmp`` with the first ``old`` replaced by ``new``."""
    assert old in SHIPPED_TEXT, old
    p = tmp / name
    p.write_text(SHIPPED_TEXT.replace(old, new, 1))
    return p


_SEARCHES: dict = {}  # the searches shipped_search_shared() keeps for the whole test process


def shipped_search_shared():
    """``suv_mj.studies.optimize.shared_searches`` over one dict for the whole test process: the fixtures and tests
    that search the shipped model's design box on the default budget (test_designs, test_robust,
    test_studies_model, test_report's quick rendering) run that search once a process, whichever comes first. The
    search is deterministic, so each gets the optimum its own search finds: the key holds the parametric system's
    bytes, the box, the budget and the search function (a test's smaller budget is another key)."""
    from suv_mj.studies import optimize

    return optimize.shared_searches(_SEARCHES)


def slow_env(delay: float = 0.0, *, save_delay: float = 0.0) -> dict:
    """The environment of a process whose study chunks each sleep ``delay`` seconds and whose figures each take
    ``save_delay`` seconds longer to write (``tests/slowdown``'s sitecustomize, on ``PYTHONPATH``), so that a kill
    lands mid-study or mid-save; the product has no such hook."""
    path = os.pathsep.join(p for p in (str(Path(__file__).parent / "slowdown"), os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path, "SUV_MJ_TEST_CHUNK_DELAY": str(delay),
            "SUV_MJ_TEST_SAVE_DELAY": str(save_delay)}
