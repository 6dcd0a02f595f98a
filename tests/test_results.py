"""The package's face: every result class of the public analyses keeps the one contract (``to_dict``, ``table``,
``plot(ax=None)``, ``save(folder)``, frozen), ``import suv_mj`` exports the API and stays light, state computed
earlier is passed one way (``context=``), and each formula of the house has one definition."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import suv_mj
from helpers import source_nodes
from suv_mj.analyses.context import AnalysisContext
from suv_mj.util.results import Output, Result

PACKAGE = Path(suv_mj.__file__).resolve().parent
#: A printed minus zero ("-0", "-0.00", "+-0.0"), never written (util/numbers.py).
NEGATIVE_ZERO = re.compile(r"(?<![\w.])[-\u2212]0(?:\.0*)?(?![\w.])")


@pytest.fixture(scope="module")
def ctx(model):
    return AnalysisContext(model)


@pytest.fixture(scope="module")
def results(model, ctx):
    """One real result of each class, from the shipped model, built through the public API where it has a name."""
    from suv_mj.analyses import mode_export, points, runup
    from suv_mj.analyses.sweep import band_summary
    from suv_mj.model import Override

    table = suv_mj.modes(model, energy=True, context=ctx)
    variant = model.with_overrides([Override("scale", "radiator.mass", 1.2)])
    run_up = runup.run_up(model, (820.0, 840.0), 2.0, context=ctx)
    return {
        "IdleResult": suv_mj.idle(model, context=ctx),
        "ModeTable": table,
        "ModalEnergy": table.energy,
        "ModeShapes": mode_export.mode_shapes(model, context=ctx),
        "FrfResult": suv_mj.frf(model, variant, points=200, variant_label="--scale radiator.mass=1.2", context=ctx),
        "OperatingDeflection": suv_mj.ods(model, context=ctx),
        "SweepResult": suv_mj.sweep(model, (700.0, 900.0), 41, variant=variant, context=ctx),
        "BandSummary": band_summary(model, variant, (780.0, 880.0), points=11),
        "RunUp": run_up,
        "RateStudy": runup.rate_study(model, (20.0, 30.0), rpm=(800.0, 860.0)),
        "PointLevels": points.levels(model, [points.seat_point(model), points.parse_point("rear_floor:-2.3,-0.5,0.4:x",
                                                                                          model)], context=ctx),
        **_engine_results(),
    }


def _engine_results() -> dict:
    """The three-axis idle and a transient of the compact car's engine (issue 34), short runs."""
    from pathlib import Path

    from suv_mj.analyses.idle_axes import idle_axes
    from suv_mj.analyses.transient import transient
    from suv_mj.model import load, parse_override

    path = Path(__file__).resolve().parent.parent / "models" / "examples" / "compact_3cyl_engine.toml"
    engine = load(path, [parse_override("set", "solver.window_periods=3"),
                         parse_override("set", "transients.stop.time=[0, 0.05, 0.1, 0.15, 0.2, 0.25] s")])
    return {"AxesIdleResult": idle_axes(engine), "TransientResult": transient(engine, "stop")}


CLASSES = ("IdleResult", "ModeTable", "ModalEnergy", "ModeShapes", "FrfResult", "OperatingDeflection", "SweepResult",
           "BandSummary", "RunUp", "RateStudy", "PointLevels", "AxesIdleResult", "TransientResult")


def test_every_result_class_of_the_analyses_is_checked():
    """A class of ``suv_mj.analyses`` that looks like a result (it has ``to_dict`` or ``table``) is in CLASSES."""
    import importlib

    import suv_mj.analyses as analyses

    found = set()
    for name in analyses.__all__:
        module = importlib.import_module(f"suv_mj.analyses.{name}")
        for cls_name, cls in vars(module).items():
            if inspect.isclass(cls) and cls.__module__ == module.__name__ and \
                    (hasattr(cls, "to_dict") or hasattr(cls, "table")) and cls_name not in ("Point", "PointLevel", "PointAxes"):
                found.add(cls_name)
    assert found == set(CLASSES)


#: Each class's save draws its PNGs for real, except the mode figures: ``ModeTable.save`` is ``ModeShapes.save``, and
#: every mode figure of this model is drawn and laid out in ``test_mode_export.py::test_mode_figure_labels``.
DRAWN = [name if name in ("ModeTable", "ModeShapes") else pytest.param(name, marks=pytest.mark.figures)
         for name in CLASSES]


@pytest.fixture(scope="module")
def small_modes():
    """The two mode classes of a two-body vehicle with three modes, for the contract: what it checks is the class's
    (frozen, JSON-ready, a table, a plot into the axes given, a save into a folder and into a run folder), which a
    vehicle of three modes exercises as one of thirteen does, while each save builds a shape figure per mode (four
    saves of the shipped model's thirteen were a third of this file's time). The shipped model's mode table is
    checked for a printed minus zero in ``test_the_shipped_mode_table_prints_no_minus_zero``."""
    from helpers import body_table, springs_table, vehicle_text
    from suv_mj.analyses import mode_export
    from suv_mj.model import loads

    bodies = (body_table("block", 200, [20, 30, 40, 0, 0, 0], [0, 0, 0.5], ["z", "ry"])
              + body_table("part", 20, [1, 1, 1, 0, 0, 0], [0.6, 0, 0.9], ["z"]))
    connectors = (springs_table("block.mount", "ground", "block", 2e5, [[0.5, 0, 0.3], [-0.5, 0, 0.3]],
                                [[0, 0, 1], [0, 0, 1]])
                  + springs_table("part.bushing", "block", "part", 4e4, [[0.6, 0, 0.8]], [[0, 0, 1]]))
    model = loads(vehicle_text(bodies, connectors, point=(0.1, 0.1, 0.7)), "small.toml")
    return {"ModeTable": suv_mj.modes(model, energy=True), "ModeShapes": mode_export.mode_shapes(model)}


def test_the_shipped_mode_table_prints_no_minus_zero(results):
    """The shipped model's mode table, with the paper's columns beside it (the contract's runs on a small vehicle)."""
    r = results["ModeTable"]
    assert not NEGATIVE_ZERO.search(r.table()) and len(r.to_dict()["modes"]) == 13
    json.dumps(r.to_dict(), allow_nan=False)


@pytest.mark.parametrize("name", DRAWN)
def test_result_keeps_the_contract(results, small_modes, name, tmp_path, monkeypatch):
    import matplotlib

    from suv_mj.util.figures import pyplot
    from suv_mj.util.runs import RunFolder

    r = small_modes[name] if name in small_modes else results[name]
    assert type(r).__name__ == name and isinstance(r, Result)
    assert dataclasses.is_dataclass(r) and type(r).__dataclass_params__.frozen
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(r, dataclasses.fields(r)[0].name, None)
    d = r.to_dict()
    assert isinstance(d, dict) and d
    json.dumps(d, allow_nan=False)  # JSON-ready: plain types, no NaN or infinity
    text = r.table()
    assert isinstance(text, str) and text.strip() and not NEGATIVE_ZERO.search(text)
    backend = matplotlib.get_backend()
    plt = pyplot()
    fig, ax = plt.subplots()
    assert r.plot(ax=ax) is fig and ax.has_data()  # drawn into the axes it was given
    assert len(fig.axes) <= 2  # that axes (a colour bar at most beside it), no new panels
    plt.close(fig)
    own = r.plot()
    assert own.axes and any(a.has_data() for a in own.axes)
    plt.close(own)
    assert matplotlib.get_backend() == backend  # the user's backend is never switched
    folder = r.save(tmp_path / "a")
    assert folder == tmp_path / "a" and any(folder.iterdir())
    names = sorted(p.name for p in folder.iterdir())
    assert not [n for n in names if n.startswith(".")]  # no temporary file left
    assert all(p.stat().st_size > 0 for p in folder.iterdir())
    from suv_mj.util import figures

    def drawn_elsewhere(fig, dpi=120, metadata=None):  # the PNGs were rendered and checked by the save above
        figures.pyplot().close(fig)
        return b"PNG"

    monkeypatch.setattr(figures, "to_png", drawn_elsewhere)
    assert r.save(RunFolder(tmp_path / "b")) == tmp_path / "b"  # a run folder not yet open is opened and closed
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == names


def test_save_refuses_a_folder_with_files_and_writes_into_an_open_run_folder(results, tmp_path):
    from suv_mj.util.io import OutputPathError
    from suv_mj.util.runs import RunFolder

    r = results["OperatingDeflection"]
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "mine.txt").write_text("precious")
    with pytest.raises(OutputPathError, match="not empty"):
        r.save(tmp_path / "full")
    assert sorted(p.name for p in (tmp_path / "full").iterdir()) == ["mine.txt"]
    with RunFolder(tmp_path / "run") as folder:  # beside the caller's own files, renamed when the block ends
        (folder.path / "extra.txt").write_text("x")
        assert r.save(folder) == tmp_path / "run"
        assert not (tmp_path / "run").exists()
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["extra.txt", "ods.json", "ods.png", "ods.txt",
                                                                   "ods_shape.png"]
    with pytest.raises(RuntimeError):  # a failure inside the block leaves nothing behind
        with Output(tmp_path / "failed") as path:
            (path / "half.txt").write_text("x")
            raise RuntimeError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full", "run"]


def test_results_carry_the_commands_numbers(results, ctx):
    """The dicts are the documented JSON keys, computed by the analyses (not restated here)."""
    from suv_mj.dynamics import linear

    idle = results["IdleResult"]
    assert {"seat_level_db", "seat_accel_amplitude", "frequency_hz", "time_domain_db", "frequency_domain_db"} <= set(
        idle.to_dict())
    assert idle.frequency_domain_db == pytest.approx(linear.seat_level(ctx.model, ctx.system)[0], abs=1e-9)
    assert abs(idle.run.level_db - idle.frequency_domain_db) < 0.05  # time domain against frequency domain
    assert set(results["OperatingDeflection"].to_dict()["bodies"]) >= {"powertrain", "floor"}
    assert results["ModeTable"].to_dict()["energy"] == results["ModalEnergy"].to_dict()
    seat = results["PointLevels"][0]
    assert seat.level_db == pytest.approx(idle.frequency_domain_db, abs=1e-9)
    assert len(results["PointLevels"]) == 2 and [p.point.label for p in results["PointLevels"]][0] == "seat"
    frf = results["FrfResult"].to_dict()
    assert frf["delta_db"] == pytest.approx(frf["variant_db"] - frf["baseline_db"])
    # at the idle frequency, times the paper's 17.2 N·m: the idle level, and the variant's own linearisation
    from suv_mj.model import Override

    variant = ctx.model.with_overrides([Override("scale", "radiator.mass", 1.2)])
    assert frf["gas_torque_amplitude_Nm"] == pytest.approx(17.2, rel=5e-3)
    assert frf["baseline_db"] == pytest.approx(idle.frequency_domain_db, abs=1e-9)
    assert frf["variant_db"] == pytest.approx(linear.seat_level(variant)[0], abs=1e-6)


def test_import_suv_mj_is_light_and_exports_the_api():
    code = ("import sys, suv_mj\nheavy = sorted({m.split('.')[0] for m in sys.modules} & "
            "{'numpy', 'mujoco', 'scipy', 'matplotlib', 'pint', 'rerun'})\n"
            "print(heavy, sorted(m for m in sys.modules if m.startswith('suv_mj')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[] ['suv_mj', 'suv_mj.util', 'suv_mj.util.errors']"
    from suv_mj import analyses, model, studies

    assert set(suv_mj.__all__) == {"load", "Model", "SuvMjError", "ModelError", "idle", "modes", "frf", "ods",
                                   "sweep", "whatif", "studies", "hammer"}
    assert suv_mj.studies is studies and suv_mj.load is model.load and suv_mj.Model is model.Model
    assert issubclass(suv_mj.ModelError, suv_mj.SuvMjError)
    with pytest.raises(AttributeError):
        suv_mj.no_such_name  # noqa: B018
    for name in ("idle", "modes", "frf", "ods", "sweep", "whatif", "hammer"):
        assert getattr(suv_mj, name).__doc__, name
    assert analyses.__all__  # the layers stay importable by name


def test_whatif_from_the_command_line_form(model):
    w = suv_mj.whatif(model, [("scale", "radiator.mass=1.2")])
    from suv_mj.model import Override
    from suv_mj.studies import whatif

    ref = whatif.run(model, [Override("scale", "radiator.mass", 1.2)])
    assert w.to_dict() == ref.to_dict() and w.delta_db != 0


def test_one_keyword_passes_state_computed_earlier():
    """No analysis, time-domain run or recording takes ``sys=``, ``system=`` or ``mj_model=``: ``context=``."""
    import importlib

    import suv_mj.analyses as analyses

    modules = [importlib.import_module(f"suv_mj.analyses.{n}") for n in analyses.__all__ if n != "context"]
    modules += [importlib.import_module(m) for m in ("suv_mj.dynamics.simulate", "suv_mj.recording.record",
                                                     "suv_mj.recording.runup_record")]
    seen = []
    for module in modules:
        for name, fn in vars(module).items():
            if inspect.isfunction(fn) and fn.__module__ == module.__name__ and not name.startswith("_"):
                params = inspect.signature(fn).parameters
                assert not {"sys", "system", "mj_model", "variant_sys"} & {
                    p for p, v in params.items() if v.default is not inspect.Parameter.empty}, f"{module.__name__}.{name}"
                if "context" in params:
                    assert params["context"].kind is inspect.Parameter.KEYWORD_ONLY, f"{module.__name__}.{name}"
                    seen.append(name)
    assert {"idle", "mode_table", "frf_run", "operating_deflection", "levels", "time_domain_level", "mode_shapes",
            "sweep", "run_up", "check_time_step", "steady_state", "record_run", "scene_kinematics"} <= set(seen)


def _definitions(name: str) -> list[str]:
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in source_nodes(path):
            if isinstance(node, ast.FunctionDef) and node.name == name:
                out.append(str(path.relative_to(PACKAGE)))
    return out


@pytest.mark.parametrize("name, home", [("mac", "util/mac.py"), ("level_db", "dynamics/spectrum.py"),
                                        ("db_ratio", "dynamics/spectrum.py"),
                                        ("dynamic_stiffness", "dynamics/linear.py")])
def test_each_formula_has_one_definition(name, home):
    assert _definitions(name) == [home]


def test_the_analyses_use_the_one_definitions():
    from suv_mj.analyses import mode_export, modeid, sweep
    from suv_mj.dynamics import lagrange, linear, spectrum
    from suv_mj.util import mac

    assert modeid.mac is mac.mac and mode_export.mac is mac.mac and linear.mass_mac is mac.mac
    assert lagrange.dynamic_stiffness is linear.dynamic_stiffness
    assert sweep.level_db is spectrum.level_db


def test_every_harmonic_solve_goes_through_dynamic_stiffness(model, ctx, monkeypatch):
    """The steady state of the time-domain start, the ODS, the points and the design claim all call it."""
    from suv_mj.analyses import ods, points
    from suv_mj.dynamics import linear, simulate
    from suv_mj.paper import claim

    calls = []
    real = linear.dynamic_stiffness

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(linear, "dynamic_stiffness", counted)
    for run in (lambda: simulate.steady_state(model, 1.0, context=ctx),
                lambda: ods.operating_deflection(model, context=ctx),
                lambda: points.levels(model, [points.seat_point(model)], context=ctx),
                lambda: claim.cabin_floor(model)):
        before = len(calls)
        run()
        assert len(calls) > before
    # and the steady state it gives is the harmonic solution: Z(ω) q̂ = B·amplitude
    q0, v0 = simulate.steady_state(model, 2.0, context=ctx)
    w = 2 * np.pi * model.excitation.frequency
    q_hat = v0 / w + 1j * q0
    Z = ctx.system.K - w**2 * ctx.system.M + 1j * w * ctx.system.C
    np.testing.assert_allclose(Z @ q_hat, 2.0 * ctx.system.B, atol=1e-9 * np.abs(ctx.system.B).max())


def test_dB_helpers_against_closed_forms():
    from suv_mj.dynamics.spectrum import db_ratio, level_db

    assert level_db(np.sqrt(2.0) * 1e-6, 1e-6) == pytest.approx(0.0, abs=1e-12)  # 1 µm/s² rms
    assert level_db(3j * np.sqrt(2.0), 1.0) == pytest.approx(20 * np.log10(3.0))
    np.testing.assert_allclose(level_db(np.array([1.0, 10.0]) * np.sqrt(2.0), 1.0), [0.0, 20.0], atol=1e-12)
    assert isinstance(level_db(1.0, 1.0), float) and isinstance(db_ratio(2.0, 1.0), float)
    assert db_ratio(-10.0, 1.0) == pytest.approx(20.0) and db_ratio(1.0, 10.0) == pytest.approx(-20.0)


def test_no_matplotlib_use_in_these_layers():
    """Figures never switch a user's backend (util/figures.py): no ``matplotlib.use`` in the analyses, the
    dynamics, the recordings, the report or the claim."""
    paths = [p for folder in ("util", "dynamics", "analyses", "recording") for p in (PACKAGE / folder).rglob("*.py")]
    paths += [PACKAGE / "paper" / "report.py", PACKAGE / "paper" / "claim.py", PACKAGE / "__init__.py"]
    for path in paths:
        for node in source_nodes(path):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "use":
                assert getattr(node.func.value, "id", "") != "matplotlib", path


def test_readme_python_section_uses_the_public_api():
    """Every ``suv_mj.<name>`` the README's Python section calls exists, and each top-level one is in ``__all__``."""
    import importlib

    readme = (PACKAGE.parent / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## From Python"):readme.index("## Reproduction")]
    code = section[section.index("```python"):section.index("```", section.index("```python") + 3)]
    ast.parse(code.removeprefix("```python"))  # the block is Python
    used = set(re.findall(r"\bsuv_mj\.(\w+)", code))
    assert used and used <= set(suv_mj.__all__), used - set(suv_mj.__all__)
    for dotted in set(re.findall(r"\bsuv_mj((?:\.\w+)+)", section)):
        parts = dotted.strip(".").split(".")
        obj = suv_mj
        for i, part in enumerate(parts):
            if not hasattr(obj, part):
                obj = importlib.import_module("suv_mj." + ".".join(parts[:i + 1]))
            else:
                obj = getattr(obj, part)


def test_a_dynamics_context_gains_the_mode_names_and_variants_keep_their_class(model, ctx):
    from suv_mj.analyses.context import context_of
    from suv_mj.dynamics.context import ModelContext
    from suv_mj.model import Override

    assert context_of(model, ctx) is ctx
    named = context_of(model, ModelContext(model, ctx.system, ctx.mj_model))
    assert type(named) is AnalysisContext and named.system is ctx.system and named.mj_model is ctx.mj_model
    assert named.mode_ids == ctx.mode_ids
    lazy = context_of(model, ModelContext(model))
    assert "system" not in vars(lazy) and "mj_model" not in vars(lazy)  # nothing built on the way
    var = ctx.variant([Override("scale", "radiator.mass", 1.1)])
    assert type(var) is AnalysisContext and sorted(var.mode_ids) == sorted(ctx.mode_ids)
    assert type(ModelContext(model, ctx.system, ctx.mj_model).variant([Override("scale", "radiator.mass", 1.1)])) \
        is ModelContext
