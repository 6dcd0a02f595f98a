"""An installed tool: the wheel carries the shipped models, the package finds them outside the checkout, `--model NAME`,
`suv-mj models`, `suv-mj init` and `--version`; the help describes the tool, not one car.

The wheel is built as a user builds it (``uv build``) and unpacked into a folder put first on ``sys.path`` of a fresh
interpreter started in an empty folder: the installed layout, without installing the dependencies again
(``.ci/run`` does that, into a fresh environment).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest

from helpers import refused
from suv_mj.cli import app as cli
from suv_mj.model import DEFAULT_MODEL_PATH, load, shipped
from suv_mj.model.template import mark

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
SHIPPED = sorted(p.relative_to(MODELS).as_posix() for p in MODELS.rglob("*") if p.is_file())


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    """The sdist and the wheel, as ``uv build`` makes them (the wheel from the sdist)."""
    uv = shutil.which("uv")
    if uv is None:
        pytest.skip("uv is not on PATH")
    out = tmp_path_factory.mktemp("dist")
    env = {k: v for k, v in os.environ.items() if k != "XDG_CACHE_HOME"}  # uv's own cache, not the suite's scratch
    subprocess.run([uv, "build", "--quiet", "--out-dir", str(out)], cwd=ROOT, check=True, capture_output=True, env=env)
    return out


@pytest.fixture(scope="module")
def installed(dist, tmp_path_factory) -> Path:
    """The wheel unpacked: ``site`` as site-packages would hold it."""
    site = tmp_path_factory.mktemp("site")
    with zipfile.ZipFile(next(dist.glob("*.whl"))) as whl:
        whl.extractall(site)
    return site


def test_the_wheel_and_the_sdist_carry_every_shipped_file(dist):
    with zipfile.ZipFile(next(dist.glob("*.whl"))) as whl:
        names = set(whl.namelist())
    assert {f"suv_mj/models/{p}" for p in SHIPPED} <= names
    assert not any(n.startswith(("models/", "tests/", "scripts/", "reports/")) for n in names)  # nothing at the top
    with tarfile.open(next(dist.glob("*.tar.gz"))) as sdist:
        top = {n.split("/", 1)[1] for n in sdist.getnames() if "/" in n}
    assert {f"models/{p}" for p in SHIPPED} <= top  # the sdist keeps models/ at its top, as the checkout


#: Run in the installed layout from an empty folder: each command's exit status, stdout and stderr.
_RUN = """
import contextlib, io, json, sys
from suv_mj.cli import main
out = []
for argv in json.loads(sys.argv[1]):
    o, e = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        rc = main(argv)
    out.append({"rc": rc, "out": o.getvalue(), "err": e.getvalue()})
import suv_mj
print(json.dumps({"runs": out, "source": suv_mj.load().source, "package": suv_mj.__file__}))
"""


@pytest.fixture(scope="module")
def outside(installed, tmp_path_factory) -> dict:
    """The installed package run in an empty folder: ``modes --model compact_3cyl``, ``models``, ``init``, and
    the commands whose job is to rewrite the checkout's own files."""
    empty = tmp_path_factory.mktemp("empty")
    argv = [["modes", "--model", "compact_3cyl", "--json"], ["models", "--json"],
            ["init", "my_car.toml", "--from", "compact_3cyl", "--json"],
            ["modes", "--model", "my_car.toml", "--json"], ["reproduce", "--update"], ["calibrate", "--max-evals", "1"],
            ["study", "optimize", "--write-design", "mine"]]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run = subprocess.run([sys.executable, "-c", _RUN, json.dumps(argv)], cwd=empty, capture_output=True, text=True,
                         env={**env, "PYTHONPATH": str(installed)}, check=True)
    result = json.loads(run.stdout.strip().splitlines()[-1])
    return {**result, "empty": empty, "site": installed}


def test_the_installed_package_finds_its_models_outside_the_checkout(outside):
    site = outside["site"]
    assert Path(outside["package"]).parent == site / "suv_mj"
    assert Path(outside["source"]) == site / "suv_mj" / "models" / "suv_idle.toml"
    modes, listing = outside["runs"][0], outside["runs"][1]
    assert modes["rc"] == 0, modes["err"]
    here = json.loads(subprocess.run([sys.executable, "-m", "suv_mj.cli", "modes", "--model",
                                      str(MODELS / "examples" / "compact_3cyl.toml"), "--json"],
                                     capture_output=True, text=True, check=True).stdout)
    assert json.loads(modes["out"])["modes"] == here["modes"]  # the same model as the checkout's file
    shown = json.loads(listing["out"])
    assert Path(shown["models_dir"]) == site / "suv_mj" / "models"
    assert [m["name"] for m in shown["models"]] == list(shipped.names())
    assert sorted(Path(p).relative_to(site) for p in shown["test_tables"].values()) == [
        Path("suv_mj/models/tests/paper_table3_experiment.toml")]


def test_init_and_a_file_of_ones_own_work_outside_the_checkout(outside):
    init, modes = outside["runs"][2], outside["runs"][3]
    assert init["rc"] == 0 and modes["rc"] == 0, (init["err"], modes["err"])
    written = outside["empty"] / "my_car.toml"
    assert json.loads(init["out"])["path"] == "my_car.toml" and written.is_file()
    assert load(written).digest == load(MODELS / "examples" / "compact_3cyl.toml").digest


@pytest.mark.parametrize("index,line", [
    (4, "suv-mj: error: --update: reproduce --update rewrites a source checkout's reports/ and README.md, and this "
        "is an installed package; drop --update to render the report into a run folder (--out DIR)\n"),
    (5, "suv-mj: error: calibrate rewrites the model file, its MJCF and the calibration's report in place: "
        "{site}/suv_mj/models/suv_idle.toml is a file of the installed package, not of a source checkout; add "
        "--dry-run (the fit and its report go to the run folder), or calibrate your own files (suv-mj init "
        "my_car.toml, then --model my_car.toml and a copy of the calibration file)\n"),
    (6, "suv-mj: error: --write-design mine rewrites the model file in place: {site}/suv_mj/models/suv_idle.toml is "
        "a file of the installed package, not of a source checkout; write the design into your own copy (suv-mj "
        "init my_car.toml --from NAME, then --model my_car.toml)\n"),
], ids=["reproduce-update", "calibrate", "write-design"])
def test_rewriting_the_checkouts_files_is_refused_without_a_checkout(outside, index, line):
    run = outside["runs"][index]
    assert (run["rc"], run["out"], run["err"]) == (2, "", line.format(site=outside["site"]))
    assert sorted(p.name for p in outside["empty"].iterdir()) == ["my_car.toml"]  # nothing else was written


def test_the_package_finds_the_checkouts_models_in_a_checkout():
    assert shipped.models_dir() == MODELS and DEFAULT_MODEL_PATH == MODELS / "suv_idle.toml"
    assert shipped.checkout() == ROOT
    assert shipped.names() == {"suv_idle": MODELS / "suv_idle.toml",
                               "suv_idle_modal": MODELS / "suv_idle_modal.toml",
                               **{name: MODELS / "examples" / f"{name}.toml" for name in (
                                   "compact_3cyl", "compact_3cyl_engine", "compact_hydromount", "suv_6dof_powertrain",
                                   "suv_full_idle", "suv_progressive_mounts")}}
    assert shipped.path_of("calibration") is None and shipped.path_of("../models/suv_idle") is None


def test_model_by_name_is_the_shipped_file(work, capsys):
    assert cli.main(["modes", "--model", "compact_3cyl", "--json"]) == 0
    by_name = json.loads(capsys.readouterr().out)
    assert cli.main(["modes", "--model", str(MODELS / "examples" / "compact_3cyl.toml"), "--json"]) == 0
    assert by_name == json.loads(capsys.readouterr().out)
    err = refused(capsys, ["idle", "--model", "compact"])
    assert err == ("suv-mj: error: --model compact: no such file, and no shipped model has that name (shipped: "
                   f"{', '.join(shipped.names())}; suv-mj models lists them)\n")


def test_a_file_in_the_working_folder_comes_before_a_shipped_name(work, capsys):
    (work / "compact_3cyl").write_text(DEFAULT_MODEL_PATH.read_text())  # a file named like a shipped model
    assert cli.main(["modes", "--model", "compact_3cyl", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["modes"]) == 13  # the paper's 13 modes, not the compact car's


def test_models_lists_each_shipped_model_with_what_the_loader_builds(capsys):
    assert cli.main(["models"]) == 0
    out = capsys.readouterr().out
    for name, path in shipped.names().items():
        m = load(path)
        assert f"  {name} " in out and m.study.description in out
        assert f"{m.structure.size} coordinates" in out and f"drive {m.excitation.drive}" in out


@pytest.mark.parametrize("template", list(shipped.names()))
def test_init_marks_every_number_as_the_templates(work, capsys, template):
    assert cli.main(["init", "my_car.toml", "--from", template]) == 0
    out = capsys.readouterr().out
    text = (work / "my_car.toml").read_text()
    copy, original = load(work / "my_car.toml"), load(shipped.path_of(template))
    assert copy.digest == original.digest  # the same values: only the provenance changed
    marked = mark(template)
    provenances = [p for p in copy.provenance.values() if p != "file"] + [d.source for d in copy.design] + [
        s for d in copy.designs.values() for s in d.sources.values()] + list(copy.study.added_mass_source.values())
    assert set(provenances) == {marked} and marked == f"template: {template} — replace with your vehicle's value"
    assert out.startswith(f"wrote my_car.toml from {template}: {len(provenances)} numbers marked '{marked}'\n")
    doc, before = tomllib.loads(text), tomllib.loads(shipped.path_of(template).read_text())
    assert doc["meta"]["name"] == "my_car" and set(doc) == set(before)
    # everything but the provenance, meta's name and description is the template's, comments included
    kept = [line for line in shipped.path_of(template).read_text().splitlines()
            if "source =" not in line or line.lstrip().startswith("#")]
    assert all(line in text.splitlines() for line in kept if not line.startswith(("name =", "description =")))


def test_init_never_replaces_a_file(work, capsys):
    (work / "mine.toml").write_text("precious")
    err = refused(capsys, ["init", "mine.toml"])
    assert err == ("suv-mj: error: init mine.toml: exists; choose a new name (an existing file is never "
                   "overwritten)\n")
    assert (work / "mine.toml").read_text() == "precious"
    assert refused(capsys, ["init", "mine.txt"]) == "suv-mj: error: init mine.txt: a model file name ends in .toml\n"
    assert refused(capsys, ["init", "nowhere/mine.toml"]) == (
        "suv-mj: error: init nowhere/mine.toml: folder nowhere does not exist\n")
    assert refused(capsys, ["init", "new.toml", "--from", "nosuch"]) == (
        "suv-mj: error: --from nosuch: no such file, and no shipped model has that name (shipped: "
        f"{', '.join(shipped.names())}; suv-mj models lists them)\n")


def test_version_is_the_installed_distributions(capsys):
    from importlib import metadata

    with pytest.raises(SystemExit) as exit_:
        cli.main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out == f"suv-mj {metadata.version('suv-mj')}\n"


def _help_texts(parser, out):
    out.append(parser.description or "")
    for action in parser._actions:
        out.append(action.help or "")
        if isinstance(action, argparse._SubParsersAction):
            out += [a.help or "" for a in action._choices_actions]
            for sub in action.choices.values():
                _help_texts(sub, out)
    return out


def test_help_and_the_package_description_describe_the_tool_not_one_car():
    """No number of the shipped vehicle (its 13 coordinates, 27.7 Hz, 830 rpm, the 780-880 rpm band) in any help
    text: those are the model file's, and the help does not know which model runs."""
    texts = _help_texts(cli._parser(), []) + [tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
                                              ["description"]]
    for text in texts:
        for number in ("13-DOF", "13 DOF", "27.7", "27.67", "830", "780", "880"):
            assert number not in text, (number, text)


def test_the_readmes_install_commands_run_from_an_empty_folder(work, capsys):
    """Each ``suv-mj`` line of the README's Install block, in order, in an empty folder (the package from here)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Install\n"):readme.index("## From Python\n")]
    block = section[section.index("```\n") + 4:section.index("\n```", section.index("```\n") + 4)]
    commands = [line.split("#")[0].split() for line in block.splitlines() if line.startswith("suv-mj ")]
    assert [c[1] for c in commands] == ["--version", "models", "modes", "init", "modes"]
    for argv in commands:
        try:
            code = cli.main(argv[1:])
        except SystemExit as exit_:  # --version
            code = exit_.code
        assert code == 0, (argv, capsys.readouterr().err)
    assert load(work / "my_car.toml").digest == load(shipped.path_of("compact_3cyl")).digest
