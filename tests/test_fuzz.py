"""Property-based tests of the loader and the overrides (hypothesis): valid models round-trip; corrupted files
and overrides are refused with a ModelError naming the key, never another exception; a bounded fuzz run."""

import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from suv_mj.cli import app as cli
from suv_mj.model import DEFAULT_MODEL_PATH, ModelError, dumps, loads, parse_override, toml_dumps

DOC = tomllib.loads(DEFAULT_MODEL_PATH.read_text())
FAST = settings(suppress_health_check=[HealthCheck.function_scoped_fixture])  # the profile's examples (conftest.py)
#: The fuzz past the parser (each example a whole model load): twice the profile's examples.
FUZZ = settings(max_examples=2 * settings.default.max_examples)


def _leaves(node, prefix=()):
    """Paths of every numeric leaf table ({value, source}) of the model file."""
    for k, v in node.items():
        if isinstance(v, dict) and "value" in v:
            yield prefix + (k,)
        elif isinstance(v, dict):
            yield from _leaves(v, prefix + (k,))


def _get(doc, path):
    for k in path:
        doc = doc[k]
    return doc


LEAVES = sorted(_leaves({k: v for k, v in DOC.items() if k not in ("meta", "decisions")}))
SCALARS = [p for p in LEAVES if isinstance(_get(DOC, p)["value"], str)]
SI_FACTOR = {"kg": 1.0, "N/mm": 1e3, "kg/s": 1.0, "N*m/rad": 1.0, "N*m*s/rad": 1.0}  # to SI, for the units the valid variants use


def _copy(doc):
    """A deep copy of a parsed document (plain tables, lists, strings and numbers: copy.deepcopy gives what a TOML
    round trip gives, at a tenth of the cost, and the fuzz below checks that round trip itself)."""
    import copy

    return copy.deepcopy(doc)


@FAST
@given(path=st.sampled_from([p for p in SCALARS if p[-1] in ("mass", "stiffness", "damping")]),
       factor=st.floats(0.5, 2.0))
def test_valid_variants_load_and_round_trip(path, factor):
    doc = _copy(DOC)
    leaf = _get(doc, path)
    number, _, unit = leaf["value"].partition(" ")
    leaf["value"] = f"{float(number) * factor!r} {unit}"
    model = loads(toml_dumps(doc), "variant.toml")
    again = loads(dumps(model), "dumped.toml")
    assert again.digest == model.digest
    assert model.values[".".join(path)] == pytest.approx(float(number) * factor * SI_FACTOR[unit], rel=1e-12)


CORRUPTIONS = {
    "garbage": lambda leaf: {**leaf, "value": "twelve"},
    "unit_typo": lambda leaf: {**leaf, "value": leaf["value"] + "x"} if isinstance(leaf["value"], str) else {**leaf, "unit": leaf["unit"] + "x"},
    "wrong_dimension": lambda leaf: {**leaf, "value": "3 s*cd"} if isinstance(leaf["value"], str) else {**leaf, "unit": "s*cd"},
    "nan": lambda leaf: {**leaf, "value": "nan " + leaf["value"].partition(" ")[2]} if isinstance(leaf["value"], str) else {**leaf, "value": [math.nan] * len(leaf["value"]) if isinstance(leaf["value"], list) else math.nan},
    "huge": lambda leaf: {**leaf, "value": "1e300 " + leaf["value"].partition(" ")[2]} if isinstance(leaf["value"], str) else {**leaf, "value": np.full(np.shape(leaf["value"]), 1e300).tolist()},
    "no_source": lambda leaf: {k: v for k, v in leaf.items() if k != "source"},
    "extra_key": lambda leaf: {**leaf, "colour": "red"},
    "wrong_type": lambda leaf: {**leaf, "value": True},
    "bare_number": lambda leaf: 42,
    "empty_list": lambda leaf: {**leaf, "value": [], "unit": "m"} if not isinstance(leaf["value"], str) else {**leaf, "value": ""},
}


@FAST
@given(path=st.sampled_from(LEAVES), kind=st.sampled_from(sorted(CORRUPTIONS)))
def test_corrupted_leaf_is_refused_naming_the_key(path, kind):
    doc = _copy(DOC)
    parent = _get(doc, path[:-1])
    parent[path[-1]] = CORRUPTIONS[kind](parent[path[-1]])
    try:
        text = toml_dumps(doc)
    except TypeError:  # not representable in TOML: nothing to test
        return
    with pytest.raises(ModelError) as err:
        loads(text, "corrupt.toml")
    message = str(err.value)
    assert "\n" not in message and message.startswith("corrupt.toml: ")
    key = ".".join(path)
    assert key in message or (kind == "extra_key" and f"{key}" in message), message


REQUIRED = [p for p in LEAVES if p[0] not in ("design", "designs")]  # design variables, blocks, named designs: optional


@FAST
@given(path=st.sampled_from(REQUIRED))
def test_missing_key_is_named(path):
    doc = _copy(DOC)
    del _get(doc, path[:-1])[path[-1]]
    with pytest.raises(ModelError, match=r"missing|unknown|directions|points") as err:
        loads(toml_dumps(doc), "m.toml")
    assert ".".join(path[:-1]) in str(err.value) or path[-1] in str(err.value)


@FAST
@given(key=st.sampled_from([".".join(p) for p in SCALARS]),
       text=st.one_of(st.text(max_size=12), st.sampled_from(["1e400 kg", "-0 N", "inf N/mm", "[1,2] m", "3 furlong"])))
def test_overrides_never_raise_anything_but_model_error(model, key, text):
    try:
        model.with_overrides([parse_override("set", f"{key}={text}")])
    except ModelError as exc:
        assert "\n" not in str(exc)


@settings(max_examples=200, deadline=None)
@given(blob=st.text(max_size=400))
def test_fuzz_arbitrary_text(blob):
    """Bounded fuzz: any text is either a model or a ModelError, never a crash."""
    try:
        loads(blob, "fuzz.toml")
    except ModelError:
        pass


# toml_dumps writes a key as JSON does (a character past U+FFFF as a surrogate pair) and DEL unescaped, neither of
# which TOML allows; the model file's keys and names are ASCII, so the fuzz keeps to the rest of the BMP.
_CHARS = st.characters(max_codepoint=0xFFFF, blacklist_categories=("Cs",), blacklist_characters="\x7f")
_KEY = st.one_of(st.sampled_from(sorted({k for p in LEAVES for k in p} | {"value", "unit", "source", "kind"})),
                 st.text(_CHARS, min_size=1, max_size=8))
_SCALAR = st.one_of(st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                    st.text(_CHARS, max_size=12),
                    st.sampled_from(["1 kg", "3 N/mm", "-2 m", "0.5", "[1, 2] m", "nan kg", "1e300 N*m/rad"]))
_VALUE = st.recursive(_SCALAR, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                       st.dictionaries(_KEY, inner, max_size=3)), max_leaves=6)


def _mutated(draw_edits):
    """The shipped document with a few edits: a leaf (or a whole table) replaced by a random TOML value, removed,
    or an unknown key added; returns (document, the dotted paths edited)."""
    doc, edited = _copy(DOC), []
    for path, action, value in draw_edits:
        parent = doc
        for key in path[:-1]:  # an earlier edit may have removed or replaced a table on the way
            parent = parent.get(key) if isinstance(parent, dict) else None
        if not isinstance(parent, dict) or path[-1] not in parent:
            continue
        if action == "remove":
            del parent[path[-1]]
        elif action == "add":
            parent[path[-1] + "_extra"] = value
        else:
            parent[path[-1]] = value
        edited.append(".".join(path))
    return doc, edited


_TABLE_PATHS = sorted({p[:i] for p in LEAVES for i in range(1, len(p) + 1)})
_EDITS = st.lists(st.tuples(st.sampled_from(_TABLE_PATHS), st.sampled_from(["replace", "remove", "add"]), _VALUE),
                  min_size=1, max_size=3)


@FUZZ
@given(doc=st.one_of(st.dictionaries(_KEY, _VALUE, min_size=1, max_size=4).map(lambda d: (d, None)), _EDITS.map(_mutated)))
def test_fuzz_toml_documents_reach_the_schema(doc):
    """Bounded fuzz past the TOML parser: random TOML documents and the shipped file with random edits are each
    valid TOML, so every one is judged by the schema: one ModelError line that is not the parser's, or a model
    (only an edit the schema allows, e.g. a design variable left out) that round-trips."""
    doc, edited = doc
    text = toml_dumps(doc)
    assert toml_dumps(tomllib.loads(text)) == text  # the parser takes it as written: the schema is what is tested
    try:
        model = loads(text, "fuzz.toml")
    except ModelError as exc:
        message = str(exc)
        assert message.startswith("fuzz.toml: ") and "\n" not in message, message
        assert "malformed TOML" not in message and "the file is empty" not in message, message
    else:
        assert edited is not None, "a random document is not a model"
        assert loads(dumps(model), "again.toml").digest == model.digest


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.sampled_from(LEAVES), kind=st.sampled_from(["garbage", "nan", "huge", "unit_typo"]))
def test_cli_exit_status_two_and_one_line(tmp_path_factory, capsys, path, kind):
    doc = _copy(DOC)
    parent = _get(doc, path[:-1])
    parent[path[-1]] = CORRUPTIONS[kind](parent[path[-1]])
    d = tmp_path_factory.mktemp("cli")
    f = d / "bad.toml"
    f.write_text(toml_dumps(doc))
    assert cli.main(["modes", "--model", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and ".".join(path) in err


def test_model_file_is_data_not_code(tmp_path):
    """Nothing in the file is evaluated: an expression that would leave a file behind is only a bad unit."""
    marker = tmp_path / "pwned"
    evil = DEFAULT_MODEL_PATH.read_text().replace(
        '"301.4 kg"', f'"301.4 __import__(\'os\').system(\'touch {marker}\')"', 1)
    with pytest.raises(ModelError, match="powertrain.mass"):
        loads(evil, "evil.toml")
    assert not marker.exists()


def test_no_key_can_name_a_file(tmp_path):
    """The model file has no file paths at all: an attempt to add one is an unknown key."""
    text = DEFAULT_MODEL_PATH.read_text().replace("[meta]\n", '[meta]\ninclude = "../../etc/passwd"\n', 1)
    with pytest.raises(ModelError, match="meta.include: unknown key"):
        loads(text, "m.toml")
    text = DEFAULT_MODEL_PATH.read_text().replace("[seat]\n", '[seat]\nfile = "../../etc/passwd"\n', 1)
    with pytest.raises(ModelError, match="seat.file: unknown key"):
        loads(text, "m.toml")


# ------------------------------------------------------------------------- names and output paths (issue 13)
def _name_keys():
    """Every string leaf of the model file that names something, with the names it may take."""
    from suv_mj.model import CONNECTOR_KINDS, INTEGRATORS, load

    BODY_NAMES = tuple(load().bodies)

    keys = {"seat.body": BODY_NAMES, "solver.integrator": INTEGRATORS}
    for key, v in loads(DEFAULT_MODEL_PATH.read_text(), "m.toml").values.items():
        if key.endswith(".kind"):
            keys[key] = CONNECTOR_KINDS
        elif key.endswith(".body_a"):
            keys[key] = ("ground",) + BODY_NAMES
        elif key.endswith(".body_b"):
            keys[key] = BODY_NAMES
    return keys


NAME_KEYS = _name_keys()
NAMES = st.one_of(st.text(max_size=16), st.sampled_from(
    ["cabin", "frontfloor", "spring", "rk4", "RK4 ", " RK4", "Rk4", "ground", "Ground", "middle_floor\x00", "é"]),
    st.sampled_from(sorted({n for v in NAME_KEYS.values() for n in v})))


@FAST
@given(key=st.sampled_from(sorted(NAME_KEYS)), name=NAMES)
def test_names_are_one_of_their_choices_or_refused_naming_the_key(model, key, name):
    """A name is accepted only if it is one of the key's choices (after --set's stripping), else one line naming the key."""
    try:
        m = model.with_overrides([parse_override("set", f"{key}={name}")])
    except ModelError as exc:
        assert "\n" not in str(exc)
        if name.strip() not in NAME_KEYS[key]:
            assert key in str(exc)  # a valid name may still be refused for what it does (e.g. seat.point, body_a == body_b)
        return
    assert m.values[key] in NAME_KEYS[key]


@FAST
@given(key=st.sampled_from(sorted(NAME_KEYS)), name=NAMES)
def test_names_in_the_model_file_are_exact(key, name):
    *path, leaf = key.split(".")
    doc = _copy(DOC)
    _get(doc, path)[leaf] = name
    try:
        m = loads(toml_dumps(doc), "m.toml")
    except ModelError as exc:
        assert "\n" not in str(exc)
        return
    assert name in NAME_KEYS[key] and m.values[key] == name


_SEGMENT = st.one_of(st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="/\x00"),
                             min_size=1, max_size=12),
                     st.sampled_from(["..", ".", ".git", "n" * 260, "FILE", "LINK", "FIFO", "models"]))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(parts=st.lists(_SEGMENT, min_size=1, max_size=4), kind=st.sampled_from(["dir", "file"]),
       force=st.booleans())
def test_output_path_check_refuses_or_accepts_and_never_writes(tmp_path_factory, parts, kind, force):
    """Any output path is either accepted (and then creatable) or refused with one OutputPathError line naming
    --out; the check itself creates, changes and removes nothing; a symlink, a FIFO or an existing file (without
    --force) is never accepted."""
    import os

    from suv_mj.util import io

    d = tmp_path_factory.mktemp("out")
    (d / "FILE").write_text("mine")
    (d / "LINK").symlink_to(d / "FILE")
    os.mkfifo(d / "FIFO")
    before = sorted((p.name, p.is_symlink()) for p in d.iterdir())
    path = d.joinpath(*parts)
    try:
        got = io.check_output_path(path, "--out", kind, force=force)
    except io.OutputPathError as exc:
        assert str(exc).startswith("--out") and "\n" not in str(exc)
    else:
        assert got == path
        assert not os.path.islink(path)
        if os.path.lexists(path):
            assert (kind == "dir" and path.is_dir() and not any(path.iterdir())) or (
                kind == "file" and force and path.is_file())
    assert sorted((p.name, p.is_symlink()) for p in d.iterdir()) == before
    assert (d / "FILE").read_text() == "mine"
