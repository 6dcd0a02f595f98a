"""Documentation standards (python-control style): every module says its job and lists its public names, every
public function and class has a docstring, and a numpydoc "Parameters" section documents every argument."""

import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

import suv_mj

MODULES = sorted(m.name for m in pkgutil.walk_packages(suv_mj.__path__, "suv_mj.") if not m.name.endswith("__main__"))


@pytest.mark.parametrize("name", MODULES)
def test_module_docstring_and_all(name):
    mod = importlib.import_module(name)
    assert (mod.__doc__ or "").strip(), f"{name} has no docstring"
    if name.split(".")[-1].startswith("_"):
        return
    assert hasattr(mod, "__all__"), f"{name} has no __all__"
    for public in mod.__all__:
        assert hasattr(mod, public) or f"{name}.{public}" in MODULES, f"{name}.__all__ names {public}, which does not exist"


def _public_callables():
    for name in MODULES:
        mod = importlib.import_module(name)
        for public in getattr(mod, "__all__", ()):
            obj = getattr(mod, public, None)  # a package's __all__ may name its submodules
            if inspect.isfunction(obj) or inspect.isclass(obj):
                yield f"{name}.{public}", obj


@pytest.mark.parametrize("qualname,obj", list(_public_callables()), ids=lambda x: x if isinstance(x, str) else "")
def test_public_callables_are_documented(qualname, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc.strip(), f"{qualname} has no docstring"
    if not inspect.isfunction(obj) or "Parameters\n----------" not in doc:
        return
    section = doc.split("Parameters\n----------", 1)[1]
    section = re.split(r"\n\n[A-Z][a-z]+\n-{3,}", section, maxsplit=1)[0]
    names = set()  # numpydoc entries: "name : type", "a, b : type" or a bare "a, b" line
    for line in re.findall(r"^(\w+(?:\s*,\s*\w+)*)\s*(?::.*)?$", section, re.M):
        names |= {p.strip() for p in line.split(",")}
    params = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls") and not p.startswith("_")]
    missing = [p for p in params if p not in names and f"**{p}" not in section and f"*{p}" not in section]
    assert not missing, f"{qualname}: parameters not documented: {missing}"


def test_readme_idle_example_matches_the_shipped_model():
    """The Quick start's sample output of `suv-mj idle` holds the shipped model's numbers (it is typed, so tested)."""
    import re

    from suv_mj.dynamics import linear
    from suv_mj.model import file as model_mod
    from suv_mj.analyses import modeid

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    m = re.search(r"seat level at ([\d.]+) Hz: ([\d.]+) dB rms re 1 um/s\^2 \(vertical, amplitude ([\d.]+) m/s\^2 peak\)\n"
                  r"  time domain ([\d.]+) dB, frequency domain ([\d.]+) dB.*\n  lowest modes: (.*)\n", readme)
    assert m, "README: the sample output of suv-mj idle is missing"
    model = model_mod.load()
    sys_ = linear.linearize(model)
    fd_db, amp = linear.seat_level(model, sys_)
    assert float(m.group(1)) == pytest.approx(model.excitation.frequency)
    assert float(m.group(2)) == pytest.approx(fd_db, abs=0.01)
    assert float(m.group(3)) == pytest.approx(abs(amp), rel=1e-3)
    assert float(m.group(4)) == pytest.approx(fd_db, abs=0.01)
    assert float(m.group(5)) == pytest.approx(fd_db, abs=0.0005)
    md = linear.modes(sys_)
    freq = dict(zip(modeid.identify(model, sys_, md), md.frequency_hz))
    for mode_id, hz in re.findall(r"([a-z_.0-9]+) ([\d.]+) Hz", m.group(6)):
        assert float(hz) == pytest.approx(freq[mode_id], abs=0.005), mode_id
    lin = re.search(r"\n  linearity: seat level at 0.5x, 1x, 2x drive ([\d.]+), ([\d.]+), ([\d.]+) dB; departure from "
                    r"linear scaling ([-+][\d.]+), ([-+][\d.]+) dB \(linear\)\n", readme)
    assert lin, "README: the sample output's linearity line is missing"
    import math

    for level, factor in zip(lin.groups()[:3], (0.5, 1.0, 2.0)):  # the linear model: the level scales exactly
        assert float(level) == pytest.approx(float(m.group(4)) + 20 * math.log10(factor), abs=0.006)
    assert [abs(float(d)) for d in lin.groups()[3:]] == [0.0, 0.0]


def test_readme_integrator_table_errors_are_current():
    """The README's integrator table (scripts/integrator_study.py --write): every error recomputed, the default's
    within a tenth of the convergence tolerance. Wall times are not checked."""
    import importlib.util
    import re

    from suv_mj.dynamics import linear
    from suv_mj.model import file as model_mod

    root = Path(__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("integrator_study", root / "scripts" / "integrator_study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    from suv_mj.paper.report import readme_block

    block = readme_block((root / "README.md").read_text(encoding="utf-8"), markers=study.MARKERS)
    rows = re.findall(r"\| \**(\w+)\** \| \**(\d+)\** \| [^|]+ \| \**([+-][\d.]+|diverged)\** \|", block)
    assert [(i, int(s)) for i, s, _ in rows] == list(study.README_ROWS)
    base = model_mod.load()
    exact, _ = linear.seat_level(base)
    for integrator, spp, err in rows:
        got, _, _ = study.level_error(base, integrator, int(spp), exact)
        assert float(err) == pytest.approx(got, abs=2e-4), (integrator, spp)
    got, _, _ = study.level_error(base, base.solver.integrator, base.solver.steps_per_period, exact)
    assert abs(got) < base.solver.tolerance_db / 10


def test_readme_module_table_names_every_module():
    """The README's "How it is built" table names every module of every folder (a new one needs its line)."""
    root = Path(__file__).resolve().parent.parent
    readme = (root / "README.md").read_text(encoding="utf-8")
    table = readme[readme.index("| module | job |"):readme.index("### Integrator and time step")]
    pkg = root / "suv_mj"
    missing = [str(p.relative_to(pkg)) for p in sorted(pkg.glob("*/*.py"))
               if p.name not in ("__init__.py", "__main__.py") and p.parent.name != "studies"
               and f"`{p.relative_to(pkg).as_posix()}`" not in table]
    missing += [f"{d.name}/" for d in sorted(pkg.iterdir()) if (d / "__init__.py").is_file() and f"{d.name}/" not in table]
    assert not missing, f"README module table lacks: {', '.join(missing)}"


def test_the_model_your_own_vehicle_walk_through_runs(tmp_path, monkeypatch, capsys):
    """README's walk-through, step by step as a user follows it: copy an example, edit a body, add a connector, run
    ``modes``, ``idle`` and a ``whatif`` of the new part; each command succeeds and sees the new part."""
    import shutil
    import textwrap

    from suv_mj.cli import app as cli
    from suv_mj.model import load

    root = Path(__file__).resolve().parent.parent
    readme = (root / "README.md").read_text(encoding="utf-8")
    text = readme[readme.index("### Model your own vehicle"):readme.index("## How it is built")]
    steps = re.split(r"\n(?=\d+\. )", text)[1:]
    blocks = [[(kind, textwrap.dedent(body)) for kind, body in re.findall(r"```(\w+)\n(.*?)```", step, re.S)]
              for step in steps]
    (copy,), (edit,), (add,), (run,) = blocks
    monkeypatch.chdir(tmp_path)
    src, dst = copy[1].split()[1:]
    shutil.copy(root / src, dst)
    table = re.search(r"`\[(\w+)\]`", steps[1]).group(1)  # the body the edit names
    model_text = Path(dst).read_text(encoding="utf-8")
    head = model_text.index(f"[{table}]\n")
    key = edit[1].split("=")[0].strip()
    line = next(m for m in re.finditer(rf"^{key} = .*$", model_text, re.M) if m.start() > head)
    model_text = model_text[:line.start()] + edit[1].strip() + model_text[line.end():]
    Path(dst).write_text(model_text + "\n" + add[1], encoding="utf-8")
    model = load(dst)
    connector = re.search(r"^\[([\w.]+)\]", add[1], re.M).group(1)
    assert model.bodies[table].mass == pytest.approx(14.0) and model.connector(connector).kind == "hose"
    commands = [c.split() for c in run[1].strip().splitlines()]
    assert [c[:3] for c in commands] == [["uv", "run", "suv-mj"]] * 3
    outputs = []
    for argv in commands:
        capsys.readouterr()
        assert cli.main(argv[3:]) == 0, capsys.readouterr().err
        outputs.append(capsys.readouterr().out)
    modes, idle, whatif = outputs
    assert "cooling_module.bounce" in modes and "seat level at 20 Hz" in idle
    assert "mode shifts:" in whatif and "cooling_module" in whatif


def _doc_rows(doc: str, heading: str) -> dict[str, str]:
    """``key → unit cell`` of the table under the ``## heading…`` section of docs/model-file.md."""
    start = doc.index(f"\n## {heading}")
    section = doc[start:doc.find("\n## ", start + 1)]
    rows = {}
    for m in re.finditer(r"^\| `(?:… \.)?([a-z_]+)` \| ([^|]+) \|", section, re.M):
        rows[m.group(1)] = m.group(2).strip()
    return rows


def test_the_model_file_reference_lists_every_key_the_loader_reads():
    """docs/model-file.md has a row for every key of every table the loader reads (the loader's own key specs),
    with a unit of the dimension the loader converts it to ("—" for a name or a dimensionless number)."""
    import pint

    from suv_mj.model import schema as file

    doc = (Path(__file__).resolve().parent.parent / "docs" / "model-file.md").read_text(encoding="utf-8")
    ureg = pint.UnitRegistry()
    tables = {"Bodies": file.BODY, "Connectors": file.CONNECTOR, "Joints": {**file.JOINT, **file.HINGE},
              "The drive": {**file.EXCITATION, "amplitude": file.AMPLITUDE["rotation"]},
              "The response point": file.SECTION_SPECS["seat"], "Time domain": file.SECTION_SPECS["solver"],
              "Mode names": dict.fromkeys(file.HINT_KEYS), "Dynamic stiffness": file.DYNAMIC_STIFFNESS,
              "Hydromount": file.HYDROMOUNT, "Force curve": file.FORCE_CURVE, "Static loads": file.STATIC,
              "Components": file.COMPONENT,
              "The engine": {**file.ENGINE, **file.BALANCE_SHAFT, **file.PRESSURE}, "The crank's speed": file.SPEED,
              "Transients": file.TRANSIENT}
    assert all(any(t is v for v in tables.values()) for t in file.CHARACTERISTICS.values())  # every characteristic
    assert file.SECTION_SPECS["excitation"] is file.EXCITATION  # every section of the loader is in ``tables``
    problems = []
    for heading, specs in tables.items():
        rows = _doc_rows(doc, heading)
        for key, spec in specs.items():
            if key not in rows:
                problems.append(f"{heading}: no row for `{key}`")
                continue
            unit = getattr(spec, "si", "")
            cell = rows[key].split(" (")[0].replace("·", "*").replace("²", "^2")
            if cell in ("—", "dB"):  # a name, a count, a ratio or a level: no SI unit
                if unit and key != "tolerance_db":
                    problems.append(f"{heading}: `{key}` is in {unit}, the reference says {rows[key]!r}")
            elif not unit or ureg(cell).dimensionality != ureg(unit).dimensionality:
                problems.append(f"{heading}: `{key}` is in {unit or 'no unit'}, the reference says {rows[key]!r}")
    for key in (*file.DECISION_KEYS, *(f"[{s}]" for s in file.SECTIONS if s != "joints")):
        if f"`{key}`" not in doc:
            problems.append(f"no mention of `{key}`")
    assert not problems, "\n".join(problems)


def test_the_documented_display_rule_and_limits_are_the_codes():
    """The README and docs/model-file.md state the drawn-motion share, the loader's measurement-point margin and the
    AutoMAC limit in words: they are the constants the code uses."""
    from suv_mj.analyses.shape_views import DISPLAY_SHARE
    from suv_mj.model import MEASUREMENT_BOX_MARGIN
    from suv_mj.paper.report_figures import AUTOMAC_LIMIT
    from suv_mj.util.numbers import shortest

    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text(encoding="utf-8")
    doc = (root / "docs" / "model-file.md").read_text(encoding="utf-8")
    share = f"{shortest(100 * DISPLAY_SHARE)} % of the vehicle's length"
    assert share in readme and share in doc
    assert f"`MEASUREMENT_BOX_MARGIN` = {shortest(MEASUREMENT_BOX_MARGIN)}" in doc
    assert f"AutoMAC above {shortest(AUTOMAC_LIMIT)}" in readme
