"""The studies on the shipped model, against the full path (MJCF regenerated and re-linearised, or a MuJoCo
run of a freshly compiled model) and against each other."""

import numpy as np
import pytest

from suv_mj.dynamics import linear, simulate
from suv_mj.paper import tables as paper
from suv_mj.paper.vehicle import paper_optimum
from helpers import TABLE4_KEYS as DESIGN_VARIABLES, shipped_search_shared
from suv_mj.model import ModelError, Override, parse_override
from suv_mj.dynamics.parametric import ParametricSystem
from suv_mj.studies import StudyError, added_mass, doe, optimize, parametric, paths, runner, whatif, whatif_batch
from suv_mj.studies.design import DesignSpace


@pytest.fixture(scope="module")
def ps(model):
    return ParametricSystem.build(model)


@pytest.fixture(scope="module")
def doe_result(model, ps):
    return doe.run(model, progress=False, ps=ps)


@pytest.fixture(scope="module")
def opt(model, ps):
    with shipped_search_shared():  # the shipped model's search, run once a process (helpers)
        return optimize.run(model, progress=False, ps=ps, reference=paper_optimum(model))


def _full_path_db(model, values):
    return linear.seat_level(model.with_params(values))[0]


def test_factorial_levels_equal_the_full_path(model, doe_result):
    space_keys = doe_result.keys
    assert len(doe_result.factorial_db) == 3**8 and doe_result.l27_db.shape == (27,)
    for i in (0, 3280, 6560, int(np.argmin(doe_result.factorial_db))):
        r = doe_result.ratios(doe_result.factorial_codes[i])
        values = dict(zip(space_keys, r * doe_result.present))
        assert doe_result.factorial_db[i] == pytest.approx(_full_path_db(model, values), abs=1e-3)
    # every L27 run is a factorial run, with the same level
    idx = {tuple(c): i for i, c in enumerate(doe_result.factorial_codes)}
    for c, y in zip(doe_result.l27_codes, doe_result.l27_db):
        assert y == doe_result.factorial_db[idx[tuple(c)]]
    assert (
        doe_result.factorial_anova.share_percent.sum() + doe_result.factorial_anova.residual_percent
        == pytest.approx(100)
    )


def test_evaluator_reads_back_what_it_stored(ps, tmp_path):
    space = DesignSpace.declared(ps)
    X = space.values(np.random.default_rng(0).uniform(space.lower, space.upper, (40, 8)))
    X = np.vstack([X, X[:5]])  # repeated designs are evaluated once
    with runner.Evaluator(ps, store=tmp_path / "s.sqlite", progress=False, chunk_size=16) as ev:
        y1 = ev.levels(X)
        assert ev.stats.to_dict() == {"evaluated": 40, "cached": 0}
    with runner.Evaluator(ps, store=tmp_path / "s.sqlite", progress=False) as ev:
        y2 = ev.levels(X)
        assert ev.stats.to_dict() == {"evaluated": 0, "cached": 40}
    np.testing.assert_array_equal(y1, y2)
    np.testing.assert_allclose(y1, ps.seat_levels(DESIGN_VARIABLES, X), atol=1e-12)
    with pytest.raises(StudyError, match="--workers"):
        runner.Evaluator(ps, workers=0)


def test_optimum_is_no_worse_than_any_factorial_run_and_confirmed(model, opt, doe_result):
    assert opt.optimum_db <= doe_result.factorial_db.min() + 1e-9
    assert opt.baseline_db == pytest.approx(doe_result.baseline_db, abs=1e-12)
    assert np.all(opt.optimum_ratios >= opt.lower - 1e-12) and np.all(opt.optimum_ratios <= opt.upper + 1e-12)
    assert opt.optimum_db == pytest.approx(_full_path_db(model, opt.values()), abs=1e-3)
    assert opt.confirmed and abs(opt.time_domain_db["optimum"] - opt.optimum_db) < 0.1
    np.testing.assert_allclose(opt.reference_ratios, [paper.TABLE4_RATIOS[k] for k in opt.keys])
    assert opt.reference_db == pytest.approx(_full_path_db(model, opt.values("paper")), abs=1e-3)
    d = opt.to_dict()
    assert {"baseline_db", "optimum_db", "delta_db", "variables"} <= set(d)
    assert d["delta_db"] == pytest.approx(d["optimum_db"] - d["baseline_db"])
    assert set(d["variables"]) == set(DESIGN_VARIABLES)
    assert all(set(v) == {"value", "ratio"} for v in d["variables"].values())
    assert {r["id"] for r in opt.mode_rows()} >= set(paper.TABLE5_OPTIMAL)
    assert "Table 4" in opt.table() and "Table 5" in opt.table()


@pytest.mark.parametrize("which", ["present", "paper", "optimum"])
def test_path_contributions_sum_to_the_coupled_seat_response(model, ps, opt, which):
    res = paths.run(model, optimum=opt, progress=False, ps=ps)
    d = res.design(which)
    values = d.values
    coupled = linear.seat_level(model.with_params(values))[1] if values else linear.seat_level(model)[1]
    assert abs(d.total - coupled) < 1e-6 * abs(coupled)
    assert abs(d.total - d.seat_amplitude) < 1e-9 * abs(coupled)
    kinds = {model.connector(p.connector).kind for p in d.paths}
    assert kinds == {"mount", "bushing", "suspension"} and len(d.paths) == 3 + 4 + 3 + 4  # no hose is a path
    assert sum(d.share_percent(c) for c in d.groups().values()) == pytest.approx(100.0)


def test_receiver_is_the_free_floor(ps):
    R, ZR = paths.receiver(ps, 2 * np.pi * 27.7)
    assert [ps.base.dof_names[i].split(".")[0] for i in R] == ["front_floor"] * 3 + ["middle_floor"] * 2 + [
        "rear_floor"
    ] * 2
    # no connector in it: at zero frequency only the floor joints resist, so the rigid motions are free
    _, Z0 = paths.receiver(ps, 0.0)
    assert np.linalg.matrix_rank(Z0.real, tol=1e-6 * np.abs(Z0).max()) == 4


def test_whatif_delta_equals_two_full_path_runs(model):
    ovs = [
        parse_override("set", "radiator.bushing.stiffness=106.6 N/mm"),
        parse_override("scale", "intercooler.mass=1.2"),
    ]
    w = whatif.run(model, ovs, from_rest=True)  # the patched compiled model runs as a fresh compile does
    variant = model.with_overrides(ovs)
    td_base = simulate.idle(model).level_db
    td_var = simulate.idle(variant).level_db
    assert w.fast and w.delta_db == pytest.approx(td_var - td_base, abs=1e-9)
    # the default starts both runs at their linear steady states: MuJoCo settles there within the tolerance
    steady = whatif.run(model, ovs)
    tol = model.solver.tolerance_db
    assert steady.converged and steady.baseline_db == pytest.approx(td_base, abs=tol)
    assert steady.seat_level_db == pytest.approx(td_var, abs=tol)
    fd = linear.seat_level(variant)[0] - linear.seat_level(model)[0]
    assert w.frequency_domain_delta_db == pytest.approx(fd, abs=1e-3)
    d = w.to_dict()
    assert {
        "seat_level_db",
        "seat_accel_amplitude",
        "frequency_hz",
        "time_domain_db",
        "frequency_domain_db",
        "baseline_db",
        "delta_db",
    } <= set(d)
    shift = {m["id"]: m["shift_hz"] for m in d["modes"]}
    ref = linear.modes(linear.linearize(variant)).frequency_hz
    assert sorted(m["variant_hz"] for m in d["modes"]) == pytest.approx(sorted(ref), rel=1e-6)
    assert shift["radiator.bounce"] > 1.0  # a stiffer radiator mounting raises its bounce mode


def test_whatif_inertia_alone_needs_no_mjcf_and_geometry_rebuilds(model):
    ovs = [parse_override("set", "radiator.inertia=[0.8, 0.33, 0.52, 0, 0, 0] kg*m^2")]
    w = whatif.run(model, ovs)
    assert w.fast and w.frequency_domain_db == pytest.approx(linear.seat_level(model.with_overrides(ovs))[0], abs=1e-3)
    g = whatif.run(model, [Override("set", "seat.point", [-0.8, 0.38, 0.35])])
    assert not g.fast
    assert g.frequency_domain_db == pytest.approx(
        linear.seat_level(model.with_overrides([Override("set", "seat.point", [-0.8, 0.38, 0.35])]))[0], abs=1e-9
    )


def test_added_mass_and_parametric_match_the_full_path(model, ps):
    am = added_mass.run(model, progress=False, ps=ps)
    m0 = model.bodies["radiator"].mass
    assert am.levels_db["radiator"][1] == pytest.approx(_full_path_db(model, {"radiator.mass": m0 + 2.0}), abs=1e-3)
    assert list(am.added_kg["intercooler"]) == [0.5, 1.0, 1.5, 2.0]
    par = parametric.run(model, progress=False, points=5, ps=ps)
    assert par.span_db.shape == (8, 5) and par.bound_ratios[0, 0] == 0.8 and par.bound_ratios[1, -1] == 2.0
    j = DESIGN_VARIABLES.index("intercooler.bushing.stiffness")
    k = ps.present["intercooler.bushing.stiffness"] * 1.5
    assert par.span_db[j, -1] == pytest.approx(_full_path_db(model, {"intercooler.bushing.stiffness": k}), abs=1e-3)
    assert par.span_db[j, 2] == pytest.approx(par.baseline_db, abs=1e-12)  # the middle of 0.5..1.5 is present


def test_cases_files(tmp_path, model):
    toml = tmp_path / "cases.toml"
    toml.write_text(
        '[[case]]\nname = "stiff"\nset = { "radiator.bushing.stiffness" = "106.6 N/mm" }\n'
        '[[case]]\nname = "heavy"\nscale = { "intercooler.mass" = 1.2, "radiator.mass" = 0.9 }\n'
    )
    cases = whatif.read_cases(toml)
    assert [c.name for c in cases] == ["stiff", "heavy"] and len(cases[1].overrides) == 2
    csv = tmp_path / "cases.csv"
    csv.write_text("name,set:radiator.bushing.stiffness,scale:intercooler.mass\nstiff,106.6 N/mm,\nheavy,,1.2\n")
    assert [(c.name, [(o.op, o.key) for o in c.overrides]) for c in whatif.read_cases(csv)] == [
        ("stiff", [("set", "radiator.bushing.stiffness")]),
        ("heavy", [("scale", "intercooler.mass")]),
    ]
    for text, needle in (
        ("name,weight\nx,1\n", "set:KEY"),
        ("name,scale:radiator.mass\nx,abc\n", "not a number"),
        ("name,scale:radiator.mass\n,1\n", "needs a name"),
    ):
        csv.write_text(text)
        with pytest.raises(StudyError, match=needle):
            whatif.read_cases(csv)
    bad = tmp_path / "bad.csv"
    bad.write_text("name,set:radiator.nothing\nx,1 kg\n")
    with pytest.raises(ModelError, match="case 'x'.*radiator.nothing"):
        whatif_batch.run(model, whatif.read_cases(bad), progress=False)
