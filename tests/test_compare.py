"""``suv-mj compare RUN_A RUN_B``: levels, modes by id, FRFs and model keys, against independent computations."""

import json

import numpy as np
import pytest

from suv_mj.cli import app as cli
from suv_mj.dynamics import linear
from suv_mj.analyses import modeid
from suv_mj.model import Override


@pytest.fixture(scope="module")
def idle_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    assert cli.main(["idle", "--no-record", "--out", str(root / "a")]) == 0
    assert cli.main(["idle", "--no-record", "--scale", "radiator.mass=1.2", "--out", str(root / "b")]) == 0
    return root


def test_compare_idle_runs(idle_runs, model, capsys):
    capsys.readouterr()
    assert cli.main(["compare", str(idle_runs / "a"), str(idle_runs / "b"), "--json",
                     "--out", str(idle_runs / "cmp")]) == 0
    out = json.loads(capsys.readouterr().out)
    variant = model.with_overrides([Override("scale", "radiator.mass", 1.2)])
    expected = linear.seat_level(variant)[0] - linear.seat_level(model)[0]
    assert out["levels"]["frequency_domain_db"]["delta_db"] == pytest.approx(expected, abs=1e-6)
    sv = linear.linearize(variant)
    mv = linear.modes(sv)
    ids = modeid.identify(variant, sv, mv)
    f_variant = dict(zip(ids, mv.frequency_hz))
    for i, row in out["modes"].items():
        assert row["b_hz"] == pytest.approx(f_variant[i], rel=1e-9)
    assert out["modes"]["radiator.bounce"]["delta_percent"] < -5  # the heavier radiator: lower bounce
    assert set(out["model"]["differs"]) == {"radiator.mass", "radiator.inertia"}
    assert sorted(p.name for p in (idle_runs / "cmp").iterdir()) == ["compare.json", "compare.png", "compare.txt"]


def test_compare_frf_runs(tmp_path, model, capsys):
    for name, extra in (("a", []), ("b", ["--scale", "radiator.mass=1.2"])):
        assert cli.main(["frf", "--json", "--points", "300", "--out", str(tmp_path / name), *extra]) == 0
    capsys.readouterr()
    assert cli.main(["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--json", "--out", str(tmp_path / "c")]) == 0
    out = json.loads(capsys.readouterr().out)
    f = np.linspace(0.5, 50.0, 300)
    variant = model.with_overrides([Override("scale", "radiator.mass", 1.2)])
    d = np.abs(20 * np.log10(np.abs(linear.linearize(variant).frf(f)) / np.abs(linear.linearize(model).frf(f))))
    assert out["frf"]["max_db"] == pytest.approx(d.max(), abs=1e-4)
    assert out["frf"]["median_db"] == pytest.approx(np.median(d), abs=1e-4)


def test_compare_refuses_what_is_not_a_run(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert cli.main(["compare", str(tmp_path / "nope"), str(tmp_path / "empty")]) == 2
    assert cli.main(["compare", str(tmp_path / "empty"), str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert "no such run folder" in err[0] and "no run results" in err[1]
