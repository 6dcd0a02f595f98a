"""One pipeline per command: each of idle, whatif, ods and study optimize compiles the MJCF once and linearises once;
the library's ``suv_mj.idle`` gives the CLI's numbers; a context's variant reuses the Jacobians exactly."""

from __future__ import annotations

import json

import numpy as np
import pytest

import suv_mj
from helpers import small_search
from suv_mj.cli import app as cli
from suv_mj.dynamics import linear, mjcf
from suv_mj.analyses.context import AnalysisContext
from suv_mj.model import Override


@pytest.fixture
def counts(monkeypatch):
    seen = {"compile": 0, "linearize": 0}
    compile_model, linearize = mjcf.compile_model, linear.linearize

    def counted_compile(*a, **k):
        seen["compile"] += 1
        return compile_model(*a, **k)

    def counted_linearize(*a, **k):
        seen["linearize"] += 1
        return linearize(*a, **k)

    monkeypatch.setattr(mjcf, "compile_model", counted_compile)
    monkeypatch.setattr(linear, "linearize", counted_linearize)
    return seen


@pytest.mark.parametrize("argv", [
    ["idle", "--out", "{tmp}/run"],
    ["whatif", "--scale", "radiator.mass=1.2"],
    ["whatif", "--set", "radiator.bushing.stiffness=60 N/mm", "--out", "{tmp}/w"],
    ["ods"],
    ["study", "optimize", "--out", "{tmp}/opt"],
], ids=["idle", "whatif", "whatif-out", "ods", "study-optimize"])
def test_each_command_compiles_and_linearises_once(argv, counts, tmp_path, capsys, monkeypatch):
    argv = [a.format(tmp=tmp_path) for a in argv]
    if argv[0] == "study":  # what is counted is the pipeline around the search, not its optimum
        small_search(monkeypatch)
    assert cli.main([*argv, "--json"]) == 0
    json.loads(capsys.readouterr().out)
    assert counts == {"compile": 1, "linearize": 1}, argv


def test_library_idle_equals_the_cli(model, tmp_path, capsys):
    assert cli.main(["idle", "--no-record", "--json", "--out", str(tmp_path / "cli")]) == 0
    out = json.loads(capsys.readouterr().out)
    result = suv_mj.idle(model)
    assert not (tmp_path / "lib").exists()
    from suv_mj.analyses.linearity import linearity  # the command's one call beside the library's idle

    check = linearity(model, context=result.context, run=result.run).to_dict()
    assert out.pop("linearity") == check
    assert {**result.summary(), "run_dir": out["run_dir"]} == out
    folder = result.save(tmp_path / "lib", record=False, extra={"linearity": check})
    assert sorted(p.name for p in folder.iterdir()) == ["model.xml", "seat.csv", "summary.json"]
    for name in ("model.xml", "seat.csv"):
        assert (folder / name).read_text() == (tmp_path / "cli" / name).read_text()
    saved, cli_saved = (json.loads((d / "summary.json").read_text()) for d in (folder, tmp_path / "cli"))
    assert saved == cli_saved == json.loads(json.dumps({**result.to_dict(), "linearity": check}))
    with pytest.raises(AttributeError):  # frozen
        result.frequency_domain_db = 0.0


def test_stiffness_variant_reuses_the_jacobians_and_matches_a_fresh_linearisation(model, counts):
    ctx = AnalysisContext(model)
    ctx.parametric, ctx.mj_model
    before = dict(counts)
    over = [Override("scale", "radiator.mass", 1.3), Override("set", "powertrain.engine_mount.stiffness", 2.1e5)]
    var = ctx.variant(over)
    var.system, var.mj_model
    assert counts == before  # neither compiled nor linearised
    fresh = linear.linearize(model.with_overrides(over))
    for k in ("M", "K", "C"):
        np.testing.assert_allclose(getattr(var.system, k), getattr(fresh, k), rtol=1e-6,
                                   atol=1e-9 * np.abs(getattr(fresh, k)).max())
    np.testing.assert_array_equal(ctx.mj_model.body_mass, mjcf.compile_model(model).body_mass)  # base untouched


def test_geometry_variant_gets_a_context_of_its_own(model, counts):
    ctx = AnalysisContext(model)
    ctx.parametric
    var = ctx.variant([Override("set", "seat.point", [-1.0, 0.38, 0.35])])
    var.system
    assert counts["linearize"] == 2 and var.model.seat.point[0] == -1.0
