"""``--vars``: any mass, stiffness or damping as a design variable of the studies."""

import json

import numpy as np
import pytest

from suv_mj.cli import app as cli
from suv_mj.dynamics import linear
from helpers import TABLE4_KEYS as DESIGN_VARIABLES
from suv_mj.model import ModelError
from suv_mj.dynamics.parametric import ParametricSystem
from suv_mj.studies.design import DesignSpace

MOUNT = "powertrain.engine_mount.stiffness"


@pytest.fixture(scope="module")
def ps(model):
    return ParametricSystem.build(model)


def test_specs_default_bounds_follow_the_declared_ones_then_table4s(ps):
    """A declared variable keeps the model file's bounds (Table 4's, typed here from the paper: 80-120 % for a mass,
    50-200 % for a stiffness); an undeclared one gets the same defaults."""
    s = DesignSpace.from_specs(ps, list(DESIGN_VARIABLES))
    t = DesignSpace.declared(ps)
    assert s.keys == t.keys == DESIGN_VARIABLES and np.array_equal(s.lower, t.lower) and np.array_equal(s.upper, t.upper)
    assert list(t.lower) == [0.8, 0.5, 0.5, 0.5, 0.8, 0.5, 0.5, 0.5] and list(t.upper) == [1.2, 2, 2, 2, 1.2, 2, 2, 2]
    m = DesignSpace.from_specs(ps, [f"{MOUNT}:0.7:1.4", "radiator.bushing.damping"])
    assert m.keys == (MOUNT, "radiator.bushing.damping")
    assert list(m.lower) == [0.7, 0.5] and list(m.upper) == [1.4, 2.0]


@pytest.mark.parametrize("spec, words", [("powertrain.engine_mount.stifness", "not a mass"),
                                         (f"{MOUNT}:2:1", "0 < LO < HI"), (f"{MOUNT}:a:2", "numbers"),
                                         (f"{MOUNT}:1", "KEY:LO:HI")])
def test_bad_vars_are_refused(ps, spec, words):
    with pytest.raises(ModelError, match=words):
        DesignSpace.from_specs(ps, [spec])
    with pytest.raises(ModelError, match="twice"):
        DesignSpace.from_specs(ps, [MOUNT, MOUNT])


def test_optimize_engine_mount_confirmed(tmp_path, capsys, model):
    """The acceptance run: its optimum is confirmed in MuJoCo's time domain and by a fresh linearisation."""
    assert cli.main(["study", "optimize", "--json", "--vars", f"{MOUNT}:0.5:2", "--out", str(tmp_path / "o")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out["variables"]) == [MOUNT]
    assert out["confirmed_in_time_domain"]
    assert abs(out["time_domain_db"]["optimum"] - out["optimum_db"]) < 0.1
    r = out["variables"][MOUNT]["ratio"]
    assert 0.5 - 1e-9 <= r <= 2 + 1e-9
    # Independent of the fast path: the full MJCF → linearisation of the model with the mount scaled.
    lv = lambda ratio: linear.seat_level(model.with_overrides([cli_override(ratio)]))[0]  # noqa: E731
    assert lv(r) == pytest.approx(out["optimum_db"], abs=1e-6)
    assert all(lv(x) >= out["optimum_db"] - 1e-6 for x in np.linspace(0.5, 2.0, 7))
    table = (tmp_path / "o" / "optimize.csv").read_text().splitlines()
    assert len(table) == 2 and table[1].startswith(MOUNT)


def cli_override(ratio):
    from suv_mj.model import Override

    return Override("scale", MOUNT, ratio)


def test_parametric_doe_sensitivity_follow_vars(tmp_path, capsys, model):
    vars_ = ["--vars", f"{MOUNT}:0.5:2", "--vars", "radiator.mass"]
    assert cli.main(["study", "parametric", "--json", "--points", "5", *vars_, "--out", str(tmp_path / "p")]) == 0
    p = json.loads(capsys.readouterr().out)
    assert cli.main(["study", "doe", "--json", *vars_, "--out", str(tmp_path / "d")]) == 0
    d = json.loads(capsys.readouterr().out)
    assert cli.main(["study", "sensitivity", "--json", "--sobol-n", "64", *vars_, "--out", str(tmp_path / "s")]) == 0
    s = json.loads(capsys.readouterr().out)
    text = json.dumps([p, d, s])
    assert MOUNT in text and "radiator.bushing.stiffness" not in text
    # the levels against the full MJCF -> linearisation path of the model with the variables scaled
    from suv_mj.model import Override

    def full(ratios):
        return linear.seat_level(model.with_overrides([Override("scale", k, r) for k, r in ratios.items()]))[0]

    rows = [r for r in p["sweeps"] if r["variable"] == MOUNT]
    assert rows and all(r["seat_level_db"] == pytest.approx(full({MOUNT: r["ratio"]}), abs=1e-6) for r in rows)
    grid = {(a, b): full({MOUNT: a, "radiator.mass": b}) for a in (0.5, 1.0, 2.0) for b in (0.8, 1.0, 1.2)}
    best = d["best_factorial"]
    assert best["seat_level_db"] == pytest.approx(min(grid.values()), abs=1e-6)
    assert (best["ratios"][MOUNT], best["ratios"]["radiator.mass"]) == pytest.approx(min(grid, key=grid.get))
    assert d["evaluations"]["evaluated"] + d["evaluations"]["cached"] == len(grid)  # the 3^2 factorial, no more
    assert cli.main(["study", "doe", *vars_[:2], "--vars", "nothing.mass", "--out", str(tmp_path / "x")]) == 2
    assert "--vars nothing.mass" in capsys.readouterr().err and not (tmp_path / "x").exists()
