"""Studies past their method's size, whatif --cases at the speed of the studies, the --point objective named, the
result contract: each refusal before any work (exit 2, one line, nothing written), each batch against single runs."""

import json
import math
import re
import tracemalloc

import numpy as np
import pytest

from helpers import small_search
from suv_mj.cli import app as cli
from suv_mj.dynamics import linear
from suv_mj.dynamics.parametric import ParametricSystem
from suv_mj.model import DEFAULT_MODEL_PATH, load, parse_override
from suv_mj.studies import (StudyError, added_mass, doe, optimize, parametric, paths, robust, sensitivity, sizes,
                            whatif, whatif_batch)
from suv_mj.studies.design import DesignSpace
from suv_mj.util.results import Result

#: Table 4's eight design variables, as the shipped model file's ``[design]`` block declares them.
TABLE4 = tuple(v.key for v in load(DEFAULT_MODEL_PATH).design)
#: Model keys beyond Table 4's eight that --vars may add (masses, stiffnesses and dampings of the model).
EXTRA = ("powertrain.engine_mount.stiffness", "powertrain.roll_mount.stiffness", "powertrain.transmission_mount.stiffness",
         "suspension.front.stiffness", "suspension.rear.stiffness", "joints.c1.ry.stiffness",
         "joints.c1.rx.stiffness", "joints.c2.ry.stiffness", "joints.c2.rx.stiffness")


#: "about 40 s and 350 MB": a refusal's estimate of what the refused size would take.
ESTIMATE = re.compile(r"about \d+(\.\d)? (s|min|h) and \d+(\.\d)? (MB|GB)")


def _vars(p: int) -> list[str]:
    keys = (list(TABLE4) + list(EXTRA))[:p]
    return [a for k in keys for a in ("--vars", k)]


def _refused(tmp_path, capsys, argv, *needles):
    """``argv`` exits 2 with one line naming every needle, and nothing is written anywhere under tmp_path."""
    out = tmp_path / "run"
    assert cli.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("suv-mj: error:"), err
    for n in needles:
        assert n in err, (n, err)
    assert not list(tmp_path.iterdir()), "a refused study left files"
    return err


# ------------------------------------------------------------------------------------------ method limits
@pytest.mark.parametrize("p", [9, 12, 17])
def test_doe_with_more_vars_than_l27_takes_is_refused_up_front(tmp_path, capsys, p):
    _refused(tmp_path, capsys, ["study", "doe", *_vars(p)], f"{p} --vars", "L27", "at most 8", "study sensitivity")


@pytest.mark.parametrize("argv,needles", [
    (["study", "sensitivity", *_vars(13)], ["3^13 factorial", "1,048,576", "at most 12 --vars", "B)"]),
    (["study", "sensitivity", *_vars(16)], ["3^16 factorial (43,046,721)", "at most 12 --vars"]),
    (["study", "sensitivity", *_vars(12), "--sobol-n", "65536"], ["3^12", "--sobol-n 32768", "at most 11 --vars"]),
    (["study", "sensitivity", *_vars(17), "--sobol-n", "64"], ["3^17 factorial", "at most 12 --vars"]),
])
def test_factorials_and_sobol_samples_past_the_bound_are_refused_with_an_estimate(tmp_path, capsys, argv, needles):
    err = _refused(tmp_path, capsys, argv, *needles)
    assert ESTIMATE.search(err), err  # the time and memory it would have taken, probed on this machine


def test_the_bound_keeps_the_largest_sobol_sample_of_the_eight_variables():
    total = sizes.check_study("sensitivity", 8, sobol_n=65536)  # what --sobol-n allowed before
    assert total == 1 + 3**8 + 65536 * 10 <= sizes.MAX_DESIGNS
    assert sizes.check_study("doe", 8) == 28 + 3**8


@pytest.mark.parametrize("study,p,kw,needle", [
    ("parametric", 60, {"points": 10001}, "at most --points 8738"),
    ("parametric", 600000, {"points": 2}, "at most 262143 --vars"),
    ("optimize", 200, {}, "at most"),
    ("sensitivity", 14, {"sobol_n": 64}, "at most 12 --vars"),
])
def test_every_derived_size_is_bounded_with_what_would_fit(study, p, kw, needle):
    with pytest.raises(StudyError, match="more than the 1,048,576") as e:
        sizes.check_study(study, p, **kw)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_search_sizes_grow_with_the_variables():
    assert sizes.search_designs(8) == 15 * 8 * 401 + 17 * 200
    assert sizes.study_parts("paths", 8)[-1] == ("the guide's 3^8 factorial", 3**8 + 28)
    assert not any("guide" in w for w, _ in sizes.study_parts("optimize", 11))  # 3^11 > the guide's factorial


def test_estimate_follows_the_designs_and_the_probe(model):
    ps = ParametricSystem.build(model)
    calls = []
    est = sizes.estimate(10_000, 8, lambda X: calls.append(len(X)), present=[ps.present[k] for k in TABLE4])
    assert calls == [8, 1024, 1024] and est.seconds is not None and est.seconds >= 0
    small, large = sizes.estimate(1000, 8), sizes.estimate(101_000, 8)
    assert large.bytes - small.bytes == pytest.approx(100_000 * sizes.design_bytes(8), rel=0.05)
    assert sizes.estimate(10, 8).seconds is None and "MB" in sizes.estimate(10, 8).text()


def test_memory_estimate_holds_against_a_measured_study(model):
    """The estimate's growth from a 3^7 to a 3^8 factorial (stored, as a study runs) against tracemalloc's peaks."""
    from suv_mj.studies.store import Store

    ps = ParametricSystem.build(model)
    peaks = {}
    for p in (7, 8):
        space = DesignSpace.from_specs(ps, list(TABLE4[:p]))
        with doe.evaluator(model, store=Store(":memory:"), workers=1, scheduler=None, progress=False, study="t",
                           ps=ps, keys=space.keys) as ev:
            tracemalloc.start()
            try:
                doe.factorial_levels(ev, space, l27=False)
                peaks[p] = tracemalloc.get_traced_memory()[1]
            finally:
                tracemalloc.stop()
    estimated = 3**8 * sizes.design_bytes(8) - 3**7 * sizes.design_bytes(7)
    assert 1 / 3 < (peaks[8] - peaks[7]) / estimated < 3


def test_optimize_past_l27_runs_and_its_guide_says_why_it_has_no_anova(tmp_path, capsys, monkeypatch):
    """9 and 11 --vars: the search runs (its guide's 3^9 factorial too); at 11 the guide's factorial is left out."""
    small_search(monkeypatch)  # the test checks that the search runs past L27, not its optimum
    for p, needle in ((9, "of the 3^9 factorial"), (11, "not computed beside the search")):
        out = tmp_path / f"o{p}"
        assert cli.main(["study", "optimize", "--json", *_vars(p), "--out", str(out)]) == 0
        o = json.loads(capsys.readouterr().out)
        assert len(o["variables"]) == p and needle in o["guide"]


# ------------------------------------------------------------------------------------------ workers
@pytest.mark.parametrize("cpus,workers", [(1, 2), (2, 3), (4, 200)])
def test_workers_are_bounded_by_the_machine(tmp_path, capsys, monkeypatch, cpus, workers):
    monkeypatch.setattr(sizes, "available_cpus", lambda: cpus)
    _refused(tmp_path, capsys, ["study", "doe", "--workers", str(workers)], f"--workers {workers}",
             f"at most --workers {cpus}")
    with pytest.raises(StudyError, match="at most --workers"):
        sizes.check_workers(workers)
    assert sizes.check_workers(cpus) == cpus


def test_available_cpus_is_this_process_affinity():
    import os

    n = sizes.available_cpus()
    assert 1 <= n <= (os.cpu_count() or 1)
    if hasattr(os, "sched_getaffinity"):
        assert n == len(os.sched_getaffinity(0))


# ------------------------------------------------------------------------------------------ --point labels
REAR = "rear_floor:-2.3,-0.5,0.4"


def test_optimize_at_a_point_names_the_point_and_reports_the_seat(tmp_path, capsys, model, monkeypatch):
    argv = ["study", "optimize", "--point", REAR, "--vars", "powertrain.engine_mount.stiffness:0.5:2"]
    real, computed = optimize.run, []

    def once(*a, **k):  # the text run prints the optimum the --json run computed (the same argv, a fixed seed)
        if not computed:
            computed.append(real(*a, **k))
        return computed[0]

    monkeypatch.setattr(optimize, "run", once)
    assert cli.main([*argv, "--json", "--out", str(tmp_path / "j")]) == 0
    o = json.loads(capsys.readouterr().out)
    values = {k: v["value"] for k, v in o["variables"].items()}
    seat_opt = linear.seat_level(model.with_params(values))[0]  # the full path, independent of the study
    seat_base = linear.seat_level(model)[0]
    assert o["seat"]["optimum_db"] == pytest.approx(seat_opt, abs=1e-3)
    assert o["seat"]["baseline_db"] == pytest.approx(seat_base, abs=1e-3)
    assert o["seat"]["delta_db"] == pytest.approx(seat_opt - seat_base, abs=1e-3) and o["seat"]["delta_db"] > 1.0
    assert o["delta_db"] < -5 and "point_level_db" in o["paper_optimum"] and "seat_level_db" not in o["paper_optimum"]
    assert cli.main([*argv, "--out", str(tmp_path / "t")]) == 0
    text = capsys.readouterr().out
    head = text.splitlines()[0]
    assert head.startswith(f"Optimum of the level at point {REAR}") and "seat" not in head
    assert "the driver seat (not the objective)" in text and "the seat gets louder" in text
    assert f"The optimum lowers the level at point {REAR} by" in text
    assert "The optimum lowers the seat level" not in text


@pytest.mark.parametrize("study,extra", [("parametric", ["--points", "3"]), ("doe", []), ("added-mass", []),
                                         ("sensitivity", ["--sobol-n", "64"])])
def test_every_study_at_a_point_labels_the_point(tmp_path, capsys, study, extra):
    argv = ["study", study, "--point", REAR, *extra, "--vars", "radiator.mass", "--vars", "radiator.bushing.stiffness"]
    if study == "added-mass":
        argv = argv[:-4]
    assert cli.main([*argv, "--out", str(tmp_path / "p")]) == 0
    text = capsys.readouterr().out
    assert f"level at point {REAR}" in text.splitlines()[0] or f"level at point {REAR}" in text.splitlines()[1]
    stem = study.replace("-", "_")
    rows = (tmp_path / "p" / f"{stem}.csv").read_text().splitlines()[0]
    assert "seat_level_db" not in rows and ("point_level_db" in rows or study == "sensitivity")
    assert "seat level" not in text.replace("not the objective", "")


def test_paths_needs_a_point_on_the_floor(tmp_path, capsys, model):
    for body in ("powertrain", "radiator"):
        at = ",".join(f"{x:g}" for x in model.bodies[body].com)
        _refused(tmp_path, capsys, ["study", "paths", "--point", f"{body}:{at}"], "on the floor", f"--point {body}:")


# ------------------------------------------------------------------------------------------ the result contract
@pytest.mark.figures
def test_every_study_result_keeps_the_result_contract(model, tmp_path):
    ps = ParametricSystem.build(model)
    space = DesignSpace.from_specs(ps, ["radiator.mass", "radiator.bushing.stiffness"])
    kw = dict(progress=False, ps=ps)
    o = optimize.run(model, confirm=False, space=space, maxiter=5, **kw)
    results = {
        "added_mass": added_mass.run(model, **kw),
        "parametric": parametric.run(model, points=3, space=space, **kw),
        "doe": doe.run(model, space=space, **kw),
        "sensitivity": sensitivity.run(model, sobol_n=64, space=space, **kw),
        "optimize": o,
        "paths": paths.run(model, optimum=o, **kw),
        "whatif": whatif.run(model, [parse_override("scale", "radiator.mass=1.1")]),
        "robust": robust.run(model, confirm=False, space=space, maxiter=3, popsize=4, nominal=o, **kw),
        "whatif_batch": whatif_batch.run(model, [whatif.Case("a", (parse_override("scale", "radiator.mass=1.1"),))],
                                         progress=False),
    }
    from helpers import FigureReplay
    from suv_mj.util.figures import pyplot, subplots
    from suv_mj.util.io import OutputPathError
    from suv_mj.util.runs import RunFolder

    replay = FigureReplay()  # each figure rasterised for real by its result's first save
    for name, r in results.items():
        assert isinstance(r, Result), name
        json.dumps(r.to_dict(), allow_nan=False)  # no NaN or infinity (optimize without its confirmation too)
        assert r.table().strip()
        fig, ax = subplots(None)
        assert r.plot(ax=ax) is fig, name  # drawn into the axes given
        pyplot().close(fig)
        folder = tmp_path / name
        folder.mkdir()
        real_plot, alone = type(r).plot, []

        def plot_alone(self, ax=None):  # the save's own plot() on a new figure: the one the PNG is drawn from
            alone.append(ax is None)
            return real_plot(self, ax) if ax is not None else real_plot(self)

        with replay.drawing(name), pytest.MonkeyPatch.context() as mp:
            mp.setattr(type(r), "plot", plot_alone)
            assert r.save(folder) == folder and any(folder.iterdir())
        if not any(alone):  # a save that draws no figure (whatif's, the batch's): plot() on a new figure, on its own
            pyplot().close(r.plot())
        files = {p.name for p in folder.iterdir()}
        run = tmp_path / f"{name}_run"  # core's one save: a run folder not yet open, opened and closed
        with replay.again(name):
            assert r.save(RunFolder(run)) == run and {p.name for p in run.iterdir()} == files, name
    with pytest.raises(OutputPathError, match="not empty"):  # a folder with files in it is never written into
        results["whatif"].save(tmp_path / "doe")
    assert {"optimize.csv", "optimize.json", "optimize.png", "optimize_modes.csv", "optimize_frf.csv",
            "optimize.txt"} == {p.name for p in (tmp_path / "optimize").iterdir()}


def test_study_figures_do_not_switch_the_backend():
    import inspect

    from suv_mj.studies import figures, robust

    for mod in (figures, robust):
        assert "matplotlib.use" not in inspect.getsource(mod)


# ------------------------------------------------------------------------------------------ whatif --cases
MIXED = """name,set:radiator.bushing.stiffness,scale:intercooler.mass,set:radiator.inertia,set:seat.point,set:excitation.frequency
stiff,106.6 N/mm,,,,
heavy,,1.2,,,
inertia,,,"[0.8, 0.33, 0.52, 0, 0, 0] kg*m^2",,
moved,,,,"[-0.8, 0.38, 0.35] m",
f28,,1.1,,,28 Hz
"""


@pytest.fixture(scope="module")
def mixed(model, tmp_path_factory):
    path = tmp_path_factory.mktemp("cases") / "mixed.csv"
    path.write_text(MIXED)
    cases = whatif.read_cases(path)
    return cases, whatif_batch.run(model, cases, progress=False)


def test_batch_levels_modes_and_cabin_floor_equal_single_whatifs(model, mixed):
    from suv_mj.paper.claim import cabin_floor_change

    cases, batch = mixed
    assert list(batch.fast) == [True, True, True, False, False] and not batch.time_domain
    for i, c in enumerate(cases):
        variant = model.with_overrides(c.overrides)
        fd = linear.seat_level(variant)[0]  # the full path: linearised anew
        d = batch.case_dict(i)
        assert d["frequency_domain_db"] == pytest.approx(fd, abs=1e-3), c.name
        assert d["seat_level_db"] == d["frequency_domain_db"] and d["time_domain_db"] is None
        assert d["delta_db"] == pytest.approx(fd - linear.seat_level(model)[0], abs=1e-3)
        floor = cabin_floor_change(model, c.overrides)
        assert d["cabin_floor_db"] == pytest.approx(floor["cabin_floor_db"], abs=1e-6)
        assert d["cabin_floor_delta_db"] == pytest.approx(floor["cabin_floor_delta_db"], abs=1e-6)
        single = whatif.run(model, c.overrides, name=c.name)
        assert [m["id"] for m in d["modes"]] == [i_ for i_, _, _ in single.modes]
        assert [m["variant_hz"] for m in d["modes"]] == pytest.approx([b for _, _, b in single.modes], rel=1e-9)
        assert d["frequency_hz"] == pytest.approx(single.frequency_hz)


def test_batch_in_the_time_domain_confirms_each_case(model, mixed, tmp_path):
    cases, fd = mixed
    batch = whatif_batch.run(model, cases[:3], progress=False, time_domain=True)
    tol = model.solver.tolerance_db
    for i, c in enumerate(cases[:3]):
        single = whatif.run(model, c.overrides)
        d = batch.case_dict(i)
        assert d["time_domain_db"] == pytest.approx(single.time_domain_db, abs=tol) and d["converged"]
        assert d["time_domain_db"] == pytest.approx(d["frequency_domain_db"], abs=0.05)
        assert d["seat_level_db"] == d["time_domain_db"] and d["frequency_domain_db"] == fd.case_dict(i)["frequency_domain_db"]
    assert batch.baseline_db == pytest.approx(whatif.run(model, cases[0].overrides, from_rest=True).baseline_db, abs=1e-9)


def test_batch_streams_the_same_json_and_csv(mixed, tmp_path):
    _, batch = mixed
    streamed = json.loads("".join(batch.json_chunks({"run_dir": "x"})))
    assert streamed == {**json.loads(json.dumps(batch.to_dict())), "run_dir": "x"}
    batch.save(tmp_path, {"extra": 1})
    saved = json.loads((tmp_path / "whatif.json").read_text())
    assert saved["cases"] == streamed["cases"] and saved["extra"] == 1
    lines = (tmp_path / "whatif.csv").read_text().splitlines()
    assert len(lines) == 1 + len(batch) and lines[0].startswith("name,overrides,seat_level_db,delta_db")
    json.dumps(streamed, allow_nan=False)


def test_batch_json_refuses_a_number_that_is_not_finite(mixed, monkeypatch, tmp_path):
    """The stream goes through the one strict JSON writer (json_text): a NaN is named with its case, never written."""
    from suv_mj.util.io import NonFiniteError

    _, batch = mixed
    real = whatif_batch.WhatIfBatch.case_dict
    monkeypatch.setattr(whatif_batch.WhatIfBatch, "case_dict",
                        lambda self, i: {**real(self, i), "cabin_floor_db": math.nan} if i == 1 else real(self, i))
    with pytest.raises(NonFiniteError, match=r"^cases\[1\] \(heavy\): cabin_floor_db: the result is nan"):
        "".join(batch.json_chunks())
    with pytest.raises(NonFiniteError):
        batch.save(tmp_path / "run")
    assert not list(tmp_path.iterdir())  # written whole or not at all: not even whatif.csv, no temporary file


def _cases_file(tmp_path, n: int):
    rng = np.random.default_rng(1)
    path = tmp_path / f"c{n}.csv"
    rows = [f"c{i},{a:.4f},{b:.4f}" for i, (a, b) in enumerate(rng.uniform(0.8, 1.2, (n, 2)))]
    path.write_text("name,scale:radiator.mass,scale:intercooler.bushing.stiffness\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("bound,extra,argv_extra,needle", [
    ("MAX_CASES", "", [], "7 cases, more than the 6"),
    ("MAX_TIME_DOMAIN_CASES", "", ["--time-domain"], "cases in the time domain, more than the 6"),
    ("MAX_REBUILT_CASES", "set:seat.point", [], "each linearised anew"),
])
def test_batches_past_their_bounds_are_refused_with_an_estimate(tmp_path, capsys, monkeypatch, bound, extra,
                                                                 argv_extra, needle):
    monkeypatch.setattr(whatif_batch, bound, 6)
    work = tmp_path / "w"
    work.mkdir()
    path = _cases_file(work, 7)
    if extra:  # every case moves the seat: rebuilt one by one
        text = path.read_text().splitlines()
        path.write_text("\n".join([text[0] + "," + extra] + [t + ',"[-0.8, 0.38, 0.35] m"' for t in text[1:]]) + "\n")
    out = tmp_path / "out"
    assert cli.main(["whatif", "--cases", str(path), *argv_extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and ESTIMATE.search(err) and len(err.strip().splitlines()) == 1
    assert not out.exists() and sorted(p.name for p in work.iterdir()) == [path.name]


def test_batch_memory_grows_by_kilobytes_per_case(model, tmp_path):
    """What a case keeps is bounded: tracemalloc's peak of 80 cases against 20 (the old path held 0.3 MB each)."""
    from suv_mj.analyses.context import AnalysisContext

    ctx = AnalysisContext(model)
    peaks = {}
    for n in (20, 80):
        cases = whatif.read_cases(_cases_file(tmp_path, n))
        whatif_batch.run(model, cases[:2], progress=False, context=ctx)  # caches filled outside the measure
        tracemalloc.start()
        try:
            whatif_batch.run(model, cases, progress=False, context=ctx)
            peaks[n] = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
    assert (peaks[80] - peaks[20]) / 60 < 20_000


def test_progress_runs_through_every_phase(model, mixed, monkeypatch):
    from contextlib import contextmanager

    seen = []

    @contextmanager
    def bar(total, desc, enabled, **kw):
        class B:
            def update(self, n=1):
                seen.append((desc, n))

        yield B()

    monkeypatch.setattr(whatif_batch, "progress_bar", bar)
    cases, _ = mixed
    whatif_batch.run(model, cases, progress=True, time_domain=True)
    done = {}
    for desc, n in seen:
        done[desc] = done.get(desc, 0) + n
    assert done == {"whatif: checking cases": 5, "whatif: frequency domain": 3, "whatif: time domain": 3,
                    "whatif: rebuilt cases": 2}


def test_a_bad_case_is_refused_before_any_level_with_its_row(tmp_path, capsys, model):
    path = _cases_file(tmp_path, 30)
    text = path.read_text().splitlines()
    text[20] = "bad,-1,1"
    path.write_text("\n".join(text) + "\n")
    out = tmp_path / "o"
    assert cli.main(["whatif", "--cases", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "case 'bad' (row 20)" in err and "radiator.mass" in err and not out.exists()
    with pytest.raises(Exception, match="row 20"):
        whatif_batch.run(model, whatif.read_cases(path), progress=False)


def test_time_domain_only_with_cases(capsys):
    assert cli.main(["whatif", "--scale", "radiator.mass=1.1", "--time-domain"]) == 2
    assert "--time-domain: only with --cases" in capsys.readouterr().err


def test_whatif_batch_cli_prints_json_with_null_time_domain(tmp_path, capsys):
    path = _cases_file(tmp_path, 3)
    assert cli.main(["whatif", "--cases", str(path), "--json", "--out", str(tmp_path / "o")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["time_domain"] is False and all(c["time_domain_db"] is None for c in out["cases"])
    assert all(math.isfinite(c["seat_level_db"]) for c in out["cases"]) and out["run_dir"].endswith("o")
