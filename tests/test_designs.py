"""Named designs (``[designs.<name>]``, ``--design NAME``): exact factors from the model's data, one command away
from the report's numbers, refused cleanly where a file declares none, and written by the optimiser's command."""

import contextlib
import io
import json
import os
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import TABLE4_KEYS, no_work, refused, shipped_search_shared
from suv_mj.cli import app as cli
from suv_mj.model import ModelError, ParamSet, dumps, load, loads
from suv_mj.model.designs import check_target, design_table, replace_design, write_design
from suv_mj.paper import report, tables as paper
from suv_mj.util.numbers import fixed

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
SHIPPED = ("suv_idle.toml", "suv_idle_modal.toml")


def _run(argv) -> dict:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main([str(a) for a in argv]) == 0
    return json.loads(buf.getvalue())


def _report_row(section: str, label: str) -> list[str]:
    """The cells of the committed report's row ``label`` in ``section``."""
    text = report.parse_sections((ROOT / "reports" / report.REPORT_NAME).read_text(encoding="utf-8"))[section]
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0] == label:
            return cells
    raise AssertionError(f"no row {label!r} in the report's {section} section")


def _number(cell: str) -> str:
    return cell.replace("−", "-")


@pytest.mark.parametrize("name", SHIPPED)
def test_paper_optimum_is_table4s_exact_ratios(name):
    """The paper's optimum in the model file is Table 4's optimised / present, bit for bit, each with its source."""
    d = load(MODELS / name).designs["paper-optimum"]
    assert dict(d.ratios) == paper.TABLE4_RATIOS  # exact: no rounding to printed digits
    for key, (present, _, _, optimised) in paper.TABLE4.items():
        assert "paper:Table 4" in d.sources[key] and f"optimised {optimised:g}" in d.sources[key], key
    assert tuple(d.ratios) == TABLE4_KEYS


@pytest.mark.parametrize("name", SHIPPED)
def test_our_optimum_is_what_the_optimiser_finds(name):
    """``[designs.our-optimum]`` is the optimiser's optimum today (stale: rerun the command its source names)."""
    from suv_mj.dynamics import linear
    from suv_mj.studies import optimize

    model = load(MODELS / name)
    d = model.designs["our-optimum"]
    assert all(s.startswith("computed: suv-mj study optimize --write-design our-optimum") for s in d.sources.values())
    with shipped_search_shared():  # the shipped model's search, run once a process (helpers)
        o = optimize.run(model, confirm=False, progress=False)
    fix = f"regenerate with `uv run suv-mj study optimize --model models/{name} --write-design our-optimum`"
    assert tuple(d.ratios) == o.keys, fix
    np.testing.assert_allclose(list(d.ratios.values()), o.optimum_ratios, rtol=1e-3, atol=1e-3, err_msg=fix)
    level = linear.seat_level(model.with_params(ParamSet.scaled(model, d.ratios)))[0]
    assert level == pytest.approx(o.optimum_db, abs=5e-3), fix


@pytest.fixture(scope="module")
def design_whatif() -> dict:
    """``whatif --design NAME --json`` of each shipped design, run once for the tests that read it."""
    return {name: _run(["whatif", "--design", name, "--json"]) for name in ("paper-optimum", "our-optimum")}


def test_idle_and_whatif_give_the_reports_levels(tmp_path, design_whatif):
    """One command each gives the report's numbers to its printed digits: ``idle --design`` its time-domain
    levels, ``whatif --design`` its frequency-domain levels and changes."""
    for name, label in (("paper-optimum", "the paper's optimum"), ("our-optimum", "our optimum")):
        run = _run(["idle", "--design", name, "--no-record", "--json", "--out", tmp_path / name])
        _, td, fd, _ = _report_row("time_domain", label)
        assert fixed(run["time_domain_db"], 3) == _number(td), name
        w = design_whatif[name]
        assert fixed(w["frequency_domain_db"], 3) == _number(fd), name
        cells = _report_row("table4", f"{label} (`--design {name}`)")
        assert fixed(w["frequency_domain_db"]) == _number(cells[1]), name
        assert fixed(w["frequency_domain_delta_db"]) == _number(cells[2]).lstrip("+"), name


def test_frf_ods_modes_and_sweep_take_a_design(tmp_path, design_whatif):
    """--design on the other commands: the variant is the named design (the sweep labels it so)."""
    ods = _run(["ods", "--design", "paper-optimum", "--json"])
    base = _run(["ods", "--json"])
    assert ods != base
    frf = _run(["frf", "--design", "paper-optimum", "--points", "50", "--json", "--out", tmp_path / "frf"])
    assert fixed(frf["variant_db"]) == fixed(design_whatif["paper-optimum"]["frequency_domain_db"])
    modes = _run(["modes", "--design", "paper-optimum", "--json"])
    hz = {m["id"]: m["frequency_hz"] for m in modes["modes"]}
    assert hz["radiator.bounce"] == pytest.approx(29.47, abs=0.01)  # Table 5 beside it: the report's 29.47 Hz
    sweep = _run(["sweep", "--design", "our-optimum", "--points", "11", "--json", "--out", tmp_path / "sweep"])
    assert "--design our-optimum" in json.dumps(sweep)


@pytest.mark.parametrize("command", ["idle", "whatif", "frf", "ods", "sweep", "modes"])
def test_unknown_design_is_refused_with_the_names(capsys, monkeypatch, tmp_path, command):
    no_work(monkeypatch)
    refused(capsys, [command, "--design", "nope"], "--design nope", "paper-optimum, our-optimum", where=tmp_path)


def test_a_model_without_designs_is_refused(capsys, monkeypatch, tmp_path):
    no_work(monkeypatch)
    bare = MODELS / "examples" / "compact_3cyl.toml"
    assert not load(bare).designs
    refused(capsys, ["whatif", "--model", bare, "--design", "paper-optimum"], "--design paper-optimum",
            "no [designs.<name>] table", where=tmp_path)


def test_designs_are_validated_and_round_trip(model):
    text = (MODELS / "suv_idle.toml").read_text()
    back = loads(dumps(model))
    assert {n: dict(d.ratios) for n, d in back.designs.items()} == {n: dict(d.ratios) for n, d in model.designs.items()}
    bad_key = text + '\n[designs.odd]\n"radiator.colour" = { value = 1.1, unit = "", source = "x" }\n'
    with pytest.raises(ModelError, match="designs.odd.radiator.colour: not a mass, stiffness or damping"):
        loads(bad_key)
    for value, needle in (("-1.0", "outside"), ('"1.1 kg"', "finite number"), ("1.1, unit = \"kg\"", "unit must")):
        with pytest.raises(ModelError, match=needle):
            loads(text + f'\n[designs.odd]\n"radiator.mass" = {{ value = {value}, source = "x" }}\n')
    with pytest.raises(ModelError, match="missing 'source'"):
        loads(text + '\n[designs.odd]\n"radiator.mass" = { value = 1.1, unit = "" }\n')


def test_write_design_replaces_its_table_only(tmp_path):
    path = tmp_path / "suv_idle.toml"
    shutil.copy(MODELS / "suv_idle.toml", path)
    before = path.read_text()
    ratios = {"radiator.mass": 1.1, "intercooler.bushing.stiffness": 0.75}
    write_design(path, "our-optimum", ratios, "computed: a test")
    after = path.read_text()
    m = load(path)
    assert dict(m.designs["our-optimum"].ratios) == ratios
    assert dict(m.designs["paper-optimum"].ratios) == paper.TABLE4_RATIOS and m.digest == load(MODELS / "suv_idle.toml").digest
    head = before[:before.index("[designs.our-optimum]")]
    assert after.startswith(head)  # every line before the table, comments included, as it was
    new = write_design(path, "third", {"radiator.mass": 0.9}, "computed: a test")
    assert list(load(new).designs) == ["paper-optimum", "our-optimum", "third"]
    table = design_table("x", {"radiator.mass": 0.1 + 0.2}, "s")
    assert "0.30000000000000004" in table  # the factor exact, not rounded
    assert replace_design("a = 1\n", "x", table).endswith(table)
    assert not list(tmp_path.glob(".*check*"))


def test_write_design_is_refused_with_overrides(capsys, monkeypatch, tmp_path):
    no_work(monkeypatch)
    refused(capsys, ["study", "optimize", "--write-design", "mine", "--scale", "radiator.mass=1.1", "--out",
                     tmp_path / "o"], "--write-design and --set/--scale/--design", where=tmp_path)
    refused(capsys, ["study", "optimize", "--write-design", "a b", "--out", tmp_path / "o"], "--write-design",
            where=tmp_path)


# ------------------------------------------------------------------ --write-design keeps the user's file
def _outside_table(data: bytes, name: str) -> bytes:
    """The file's bytes without its ``[designs.<name>]`` table (header to the next table or the end)."""
    lines = data.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if line.rstrip(b"\r\n") == f"[designs.{name}]".encode()), None)
    if start is None:
        return data
    end = next((i for i in range(start + 1, len(lines)) if lines[i].lstrip().startswith(b"[")), len(lines))
    return b"".join(lines[:start] + lines[end:])


@pytest.mark.parametrize("name", ["our-optimum", "new-one"])  # a table replaced, a table appended
@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(crlf=st.booleans(), bom=st.booleans(), final_newline=st.booleans(), mode=st.sampled_from([0o600, 0o640, 0o664,
                                                                                                  0o755]),
       links=st.integers(1, 3))
def test_write_design_changes_nothing_but_its_table(tmp_path_factory, name, crlf, bom, final_newline, mode, links):
    """Whatever the file's line endings (CRLF stays CRLF), byte-order mark, final newline, permission bits and hard
    links: after the write, every byte outside the table is the file's own, the table has the file's line ending,
    the mode and the inode are kept and every link reads the new text."""
    folder = tmp_path_factory.mktemp("design")
    text = (MODELS / "suv_idle.toml").read_text()
    text = text if final_newline else text.rstrip("\n")
    data = (b"\xef\xbb\xbf" if bom else b"") + text.replace("\n", "\r\n" if crlf else "\n").encode()
    path = folder / "mine.toml"
    path.write_bytes(data)
    path.chmod(mode)
    others = [folder / f"link{i}.toml" for i in range(1, links)]
    for other in others:
        os.link(path, other)
    inode = path.stat().st_ino
    ratios = {"radiator.mass": 0.9, "intercooler.bushing.stiffness": 1.5}
    write_design(path, name, ratios, "computed: a test", target=check_target(path, name))
    after = path.read_bytes()
    assert _outside_table(after, name).rstrip(b"\r\n") == _outside_table(data, name).rstrip(b"\r\n")
    assert after.startswith(b"\xef\xbb\xbf") == bom
    assert (after.count(b"\r\n") == after.count(b"\n")) if crlf else b"\r" not in after
    st_ = path.stat()
    assert stat.S_IMODE(st_.st_mode) == mode and st_.st_nlink == links
    assert links == 1 or st_.st_ino == inode  # hard-linked: rewritten in place, every link sees it
    assert all(o.read_bytes() == after for o in others)
    assert dict(load(path).designs[name].ratios) == ratios


def test_write_design_refuses_a_read_only_file_before_the_work(capsys, monkeypatch, tmp_path):
    path = tmp_path / "mine.toml"
    shutil.copy(MODELS / "suv_idle.toml", path)
    path.chmod(0o444)
    no_work(monkeypatch)
    err = refused(capsys, ["study", "optimize", "--model", path, "--write-design", "ours", "--out", tmp_path / "o"],
                  where=tmp_path)
    assert err == (f"suv-mj: error: {path}: is read-only (mode -r--r--r--); --write-design does not make it writable: "
                   "make it writable yourself, or write into a copy\n")
    assert stat.S_IMODE(path.stat().st_mode) == 0o444


@pytest.mark.parametrize("designs,what", [
    ('designs = { ours = { "radiator.mass" = { value = 1.1, unit = "", source = "x" } } }\n',
     "its designs are an inline table (designs = { ... })"),
    ('[designs]\nours = { "radiator.mass" = { value = 1.1, unit = "", source = "x" } }\n',
     "its [designs] table holds its designs inline or as dotted keys"),
    ('[designs]\nours."radiator.mass" = { value = 1.1, unit = "", source = "x" }\n',
     "its [designs] table holds its designs inline or as dotted keys"),
])
def test_write_design_refuses_inline_designs_naming_the_users_file(capsys, monkeypatch, tmp_path, designs, what):
    text = (MODELS / "suv_idle.toml").read_text()
    text = text[:text.index("[designs.paper-optimum]")]
    path = tmp_path / "inline.toml"
    path.write_text(designs + text if designs.startswith("designs =") else text + designs)  # a top-level key first
    load(path)  # a valid model file: only its form is one the command cannot rewrite in place
    no_work(monkeypatch)
    err = refused(capsys, ["study", "optimize", "--model", path, "--write-design", "ours", "--out", tmp_path / "o"],
                  where=tmp_path)
    assert err == (f"suv-mj: error: {path}: {what}; --write-design ours replaces a table [designs.ours] of its own: "
                   "write each design as a [designs.<name>] table\n")


def test_write_design_refuses_a_file_changed_while_the_study_ran(tmp_path):
    path = tmp_path / "mine.toml"
    shutil.copy(MODELS / "suv_idle.toml", path)
    target = check_target(path, "ours")
    path.write_text(path.read_text().replace('"11.5 kg"', '"11.6 kg"'))  # the user's edit meanwhile
    edited = path.read_bytes()
    with pytest.raises(ModelError) as err:
        write_design(path, "ours", {"radiator.mass": 0.9}, "computed: a test", target=target)
    assert str(err.value) == (f"{path}: changed while the study ran; [designs.ours] is not written (the optimum is in "
                              "the run folder)")
    assert path.read_bytes() == edited


def test_write_design_on_the_command_line_keeps_a_crlf_hard_linked_file(tmp_path, monkeypatch, capsys):
    """The command end to end (a small search): CRLF, mode 0640 and a second link kept; the rest byte for byte."""
    from helpers import small_search

    small_search(monkeypatch)
    path, link = tmp_path / "crlf.toml", tmp_path / "link.toml"
    data = (MODELS / "suv_idle.toml").read_text().replace("\n", "\r\n").encode()
    path.write_bytes(data)
    path.chmod(0o640)
    os.link(path, link)
    out = _run(["study", "optimize", "--model", path, "--write-design", "ours", "--json", "--out", tmp_path / "o"])
    assert out["design_written"] == {"name": "ours", "model": str(path)}
    after = path.read_bytes()
    assert after.startswith(data.rstrip(b"\r\n")) and after.count(b"\r\n") == after.count(b"\n")
    assert link.read_bytes() == after and stat.S_IMODE(path.stat().st_mode) == 0o640
    assert list(load(path).designs["ours"].ratios) == list(TABLE4_KEYS)
    capsys.readouterr()


def test_write_design_is_refused_at_another_idle_speed(capsys, monkeypatch, tmp_path):
    no_work(monkeypatch)
    err = refused(capsys, ["study", "optimize", "--write-design", "mine", "--rpm", "900", "--out", tmp_path / "o"],
                  where=tmp_path)
    assert err == ("suv-mj: error: --write-design and --rpm: a named design holds the seat-level optimum of the model "
                   "file as it is (at its own idle speed), over its declared design variables\n")
