"""``suv-mj reproduce``: the committed report and the README's reproduction block are what the model gives today.

A quick rendering (no figures, Sobol indices or time-domain runs; a few seconds) is made in a temporary folder,
with a copy of README.md; each of its marked sections must be in the committed reports/REPRODUCTION.md word for
word (each number within one unit of its last printed digit, as on a machine that rounds otherwise), and
the refreshed README copy must be the committed one in the same sense. Its numbers are checked against independent
references where there are any (the paper's Lagrange formulation, the paper's tables).
"""

import contextlib
import io
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from helpers import assert_same_document, document_differences, shipped_search_shared
from suv_mj.cli import app as cli
from suv_mj.paper import tables as paper, report
from helpers import TABLE4_KEYS as DESIGN_VARIABLES

ROOT = Path(__file__).resolve().parent.parent
COMMITTED = ROOT / "reports" / report.REPORT_NAME
REGENERATE = f"regenerate with `{report.REGENERATE}` from the repository root and commit reports/ and README.md"


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """``suv-mj reproduce --quick --json --readme COPY`` in an empty folder and without ``--out`` (so into a new run
    folder under runs/): (JSON printed, the folder, what the user owns before and after)."""
    from helpers import owned_tree

    tmp = tmp_path_factory.mktemp("reproduce")
    shutil.copy(ROOT / "README.md", tmp / "README.md")
    owned = owned_tree()
    buf = io.StringIO()
    computed = []
    real = report._compute

    def keep(*a, **k):  # the results the report is rendered from, for the figure test below
        computed.append(real(*a, **k))
        return computed[-1]

    # the shipped model's search in Table 4's box, run once a process (helpers): the test files that search it
    with contextlib.redirect_stdout(buf), pytest.MonkeyPatch.context() as mp, shipped_search_shared():
        mp.chdir(tmp)
        mp.setattr(report, "_compute", keep)
        code = cli.main(["reproduce", "--quick", "--json", "--readme", str(tmp / "README.md")])
    assert code == 0 and len(computed) == 1
    return json.loads(buf.getvalue()), tmp, owned, owned_tree(), computed[0]


@pytest.fixture(scope="module")
def quick(quick_run):
    """(JSON printed, fresh markdown, README copy after refresh) of ``suv-mj reproduce --quick``."""
    out, tmp, *_ = quick_run
    out = {**out, "report": str(tmp / out["report"])}  # printed relative to the folder it ran in
    return out, Path(out["report"]).read_text(encoding="utf-8"), (tmp / "README.md").read_text(encoding="utf-8")


def test_reproduce_writes_a_run_folder_by_default(quick_run):
    out, tmp, owned_before, owned_after, _ = quick_run
    assert owned_after == owned_before  # reports/ and README.md untouched without --update
    runs = list((tmp / "runs").iterdir())
    assert len(runs) == 1 and out["report"] == str(runs[0].relative_to(tmp) / "REPRODUCTION.md")
    assert (runs[0] / "REPRODUCTION.md").is_file()


def test_committed_report_matches_the_model(quick):
    _, fresh, _ = quick
    assert COMMITTED.exists(), f"{COMMITTED.relative_to(ROOT)} is missing: {REGENERATE}"
    new = report.parse_sections(fresh)
    old = report.parse_sections(COMMITTED.read_text(encoding="utf-8"))
    assert {"header", "table3", "table4", "table5", "eq6", "ods", "claims", "errata", "assumptions"} <= set(new)
    stale = [k for k in new if k not in old or document_differences(old[k], new[k])]
    detail = "\n\n".join(f"[{k}]\n" + "\n".join(document_differences(old.get(k, ""), new[k])) for k in stale[:3])
    assert not stale, f"reports/REPRODUCTION.md is out of date (sections {', '.join(stale)}): {REGENERATE}\n{detail}"


def test_committed_report_has_its_figures():
    text = COMMITTED.read_text(encoding="utf-8")
    names = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert len(names) >= 5, f"the committed report is not a full rendering (no figures): {REGENERATE}"
    missing = [n for n in names if not (COMMITTED.parent / n).is_file()]
    assert not missing, f"figures missing from reports/: {missing}: {REGENERATE}"


def test_readme_block_matches_the_model(quick):
    out, _, refreshed = quick
    committed = report.readme_block((ROOT / "README.md").read_text(encoding="utf-8"))
    fresh = report.readme_block(refreshed)
    assert_same_document(committed, fresh, "README.md's reproduction block", REGENERATE)


def test_quick_json_and_numbers_against_references(quick):
    out, fresh, _ = quick
    assert out["quick"] is True and out["figures"] == []
    for key in ("seat_level_db", "optimum_db", "optimum_delta_db", "paper_optimum_db", "paper_optimum_delta_db",
                "report", "model_digest"):
        assert key in out
    assert out["optimum_delta_db"] < 0  # an optimum in a box that contains the present design cannot be worse
    assert out["optimum_delta_db"] == pytest.approx(out["optimum_db"] - out["seat_level_db"], abs=1e-6)
    # Independent references: the paper's own constrained formulation (eq. 26, eq. 30) and its Table 3.
    assert out["lagrange_seat_level_db"] == pytest.approx(out["seat_level_db"], abs=1e-3)
    assert set(out["table3"]) == set(paper.TABLE3)
    for mid, row in out["table3"].items():
        assert row["lagrange_frequency_hz"] == pytest.approx(row["frequency_hz"], rel=1e-5), mid
        assert (row["paper_simulation_hz"], row["paper_experiment_hz"]) == paper.TABLE3[mid]
    assert "Quick rendering" in fresh and "![" not in fresh


def test_paper_table4_as_printed_gives_the_ratios_the_studies_use(model):
    assert set(paper.TABLE4) == set(paper.TABLE4_RATIOS) == set(DESIGN_VARIABLES)
    for key, (present, lo, hi, optimised) in paper.TABLE4.items():
        if present is None:  # erratum 5: the radiator's present mass is Table 1's
            present = model.bodies["radiator"].mass
        assert paper.TABLE4_RATIOS[key] == pytest.approx(optimised / present, rel=1e-12), key
        assert lo <= optimised <= hi, key


def test_readme_block_replacement_leaves_the_rest_alone():
    text = f"intro\n{report.README_BEGIN}\nold\n{report.README_END}\nrest\n"
    new = report.replace_block(text, "fresh table")
    assert new == f"intro\n{report.README_BEGIN}\nfresh table\n{report.README_END}\nrest\n"
    assert report.readme_block(new) == "fresh table"
    with pytest.raises(report.ReportError, match="no '<!-- reproduction:begin -->'"):
        report.replace_block("no markers here", "x")


def test_readme_without_markers_is_refused_before_anything_runs(tmp_path, capsys):
    readme = tmp_path / "README.md"
    readme.write_text("# a README without the markers\n")
    out = tmp_path / "never"
    assert cli.main(["reproduce", "--quick", "--out", str(out), "--readme", str(readme)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("suv-mj: error:") and len(err.strip().splitlines()) == 1 and "reproduction:begin" in err
    assert not out.exists()


def test_readme_six_dof_block_matches_the_models(quick):
    """The README's side-by-side of the paper's model and the six-motion powertrain is what the models give."""
    from suv_mj.paper import six_dof

    _, fresh, refreshed = quick
    markers = (six_dof.README_BEGIN, six_dof.README_END)
    committed = report.readme_block((ROOT / "README.md").read_text(encoding="utf-8"), markers=markers)
    assert_same_document(committed, report.readme_block(refreshed, markers=markers), "README.md's six-dof block",
                         REGENERATE)
    assert "six_dof" in report.parse_sections(fresh)


def test_six_dof_side_by_side_against_independent_references(model):
    """The six-motion column against the numpy assembly and the paper's claim (no MuJoCo), and its pairs."""
    from suv_mj.dynamics import assembly, linear
    from suv_mj.model import load
    from suv_mj.paper import claim, six_dof

    s = six_dof.side_by_side(model)
    free = load(six_dof.EXAMPLE_PATH)
    for m, col in ((model, s.paper), (free, s.free)):
        hz = np.sort(linear.modes(assembly.assemble(m)).frequency_hz)
        # rtol 1e-6: the 0.14 Hz lateral powertrain mode's tiny stiffness is MuJoCo's finite differences' hardest
        np.testing.assert_allclose(sorted(col.modes_hz.values()), hz, rtol=1e-6)
        assert col.paper_optimum_delta_db == pytest.approx(claim.claim(m).seat_delta_db, abs=1e-6)
        assert col.seat_db == pytest.approx(linear.seat_level(m, assembly.assemble(m))[0], abs=1e-6)
    assert s.paper.paper_optimum_delta_db == pytest.approx(-9.0, abs=0.01)  # the claim the shipped model is fitted to
    assert set(s.pairs) == set(s.paper.modes_hz) and len({f for f, _ in s.pairs.values()}) == len(s.pairs)
    assert len(s.free.modes_hz) - len(s.pairs) == 3  # the three motions the paper locks, one mode each
    assert min(mac for _, mac in s.pairs.values()) > 0.5


def test_committed_figure_data_matches_the_model(quick):
    """The pictures of the model (band, modes, ODS, MAC, calibration spread) are checked by their data, not their
    bytes: reports/figures.json against what the quick rendering computes today."""
    from suv_mj.paper import report_figures

    out, _, _ = quick
    fresh = (Path(out["report"]).parent / report_figures.DATA_NAME).read_text(encoding="utf-8")
    committed = COMMITTED.parent / report_figures.DATA_NAME
    assert committed.exists(), f"reports/{report_figures.DATA_NAME} is missing: {REGENERATE}"
    assert_same_document(committed.read_text(encoding="utf-8"), fresh, f"reports/{report_figures.DATA_NAME}",
                         REGENERATE)
    data = json.loads(fresh)
    assert set(data) == {"band", "modes", "ods", "mac", "spread"}
    text = COMMITTED.read_text(encoding="utf-8")
    for name in ("band.png", "mode_shapes.png", "ods_shape.png", "mac.png", "calibration_spread.png"):
        assert f"]({name})" in text and (COMMITTED.parent / name).is_file(), name
    # the band figure's present curve at 830 rpm (27.67 Hz) is the seat level a single run at that speed gives
    from suv_mj.dynamics import linear
    from suv_mj.model import load
    from suv_mj.model.speed import at_engine_speed

    b = data["band"]
    k = b["rpm"].index(b["idle_rpm"])
    m830 = at_engine_speed(load(), b["idle_rpm"])
    assert b["levels_db"]["present"][k] == pytest.approx(linear.seat_level(m830, linear.linearize(m830))[0], abs=0.006)


def test_report_figures_layout(quick_run):
    from helpers import check_figure_layout
    from suv_mj.paper import report_figures
    from suv_mj.util.figures import pyplot

    r = quick_run[-1]  # what the quick report was rendered from
    data = report_figures.figure_data(r)
    for name, fig in report_figures.figures(data).items():
        check_figure_layout(fig)
        pyplot().close(fig)
    fig = r.optimum.plot()  # Fig. 21: every design's modes marked, the present's named
    check_figure_layout(fig)
    strip = [a for a in fig.axes if a.get_ylabel().startswith("modes")][0]
    assert {t.get_text() for t in strip.texts} == set(r.optimum.modes_hz["present"])
    pyplot().close(fig)
    # the MAC's diagonal-like entries: a design against itself would give 1; here the paper's optimum keeps the
    # powertrain's bounce (its mounts are not design variables)
    m = data["mac"]
    i = m["rows"].index("powertrain.bounce")
    assert max(m["mac"][i]) > 0.95


def _blocks(text: str) -> list[str]:
    """Paragraphs, list items and table rows of a Markdown text."""
    return [b for b in re.split(r"\n\s*\n|\n(?=\s*- )|\n(?=\|)", text) if b.strip()]


def test_blind_names_only_results_that_no_target_used():
    """Every "blind" in the generated documents names at least one result, and none that a calibration target uses.

    The targets come from the calibration's own definitions (`paper_targets` of `models/calibration.toml`): the
    modes each table fits, and the named designs a table's ratios make (Table 5's, the paper's optimum).
    """
    from suv_mj.analyses import modeid
    from suv_mj.calibration.spec import load_calibration
    from suv_mj.model import load
    from suv_mj.paper.targets import paper_targets

    model, targets = load(), paper_targets(load_calibration())
    used = {m for t in targets.tables for m, fitted in zip(t.hz, t.fitted) if fitted}
    used |= {n for n, d in model.designs.items()
             if any(t.ratios and dict(d.ratios) == dict(t.ratios) for t in targets.tables)}
    assert {"radiator.bounce", "paper-optimum"} <= used  # the definitions are read, not typed here
    known = set(modeid.names(model)) | set(model.designs)
    documents = {"reports/REPRODUCTION.md": COMMITTED.read_text(encoding="utf-8"),
                 "README.md's reproduction block": report.readme_block((ROOT / "README.md").read_text(encoding="utf-8"))}
    for path in [*(ROOT / "docs").glob("*.md"), *(ROOT / "models").glob("CALIBRATION*.md")]:
        documents[str(path.relative_to(ROOT))] = path.read_text(encoding="utf-8")
    seen = 0
    for where, text in documents.items():
        for block in _blocks(text):
            if not re.search(r"\bblind\b", block, re.I):
                continue
            seen += 1
            words = {w for span in re.findall(r"`([^`]+)`", block) for w in re.split(r"[\s=,()\[\]]+", span)}
            named = words & known
            assert named - used, f"{where}: 'blind' names no result: {block[:200]!r}"
            assert not named & used, f"{where}: 'blind' beside a target ({sorted(named & used)}): {block[:200]!r}"
    assert seen >= 3  # the verdict, the headline and the README block at least


def test_the_figure_claims_are_no_targets():
    """Issue 33: the paper's figure claims are reported beside the model, never fitted. Nothing a calibration runs
    imports the claims module; the targets are Table 3's simulation column, Table 5's optimal column and the −9 dB
    design claim, exactly; and no setting or parameter of the calibration files names a figure claim."""
    import ast
    import tomllib

    from suv_mj.calibration.spec import load_calibration
    from suv_mj.paper.targets import paper_targets

    fitting = [*(ROOT / "suv_mj" / "calibration").glob("*.py"), ROOT / "suv_mj" / "paper" / "targets.py",
               ROOT / "suv_mj" / "paper" / "claim.py", ROOT / "suv_mj" / "paper" / "tradeoff.py",
               ROOT / "suv_mj" / "cli" / "calibrate.py", ROOT / "suv_mj" / "cli" / "update.py"]
    for path in fitting:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        imported = {a.name for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom)) for a in n.names}
        imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert not any("figure_claims" in name for name in imported), path.name
    for name in ("calibration.toml", "calibration_modal.toml"):
        cal = load_calibration(ROOT / "models" / name)
        targets = paper_targets(cal)
        assert [t.name for t in targets.tables] == ["table3", "table5"]
        assert dict(targets.tables[0].hz) == {k: sim for k, (sim, _) in paper.TABLE3.items()}
        assert dict(targets.tables[1].hz) == paper.TABLE5_OPTIMAL
        assert dict(targets.tables[1].ratios) == paper.TABLE4_RATIOS and targets.extra.name == "claim"
        text = (ROOT / "models" / name).read_text(encoding="utf-8")
        words = {str(k).lower() for k in tomllib.loads(text).get("settings", {})}
        assert not any(w in " ".join(words) for w in ("fig", "ods", "anova", "guide", "anti"))


def test_figure_claims_against_independent_references(quick_run):
    """The claims' numbers checked where there is another way to them: the seat point's z level is the seat level
    (eq. 30's path, linear.seat_level); the modal terms add up to the ODS (q̂ = Φ η); the verdicts are counted."""
    from suv_mj.paper import figure_claims

    r = quick_run[-1]
    x, y, z = figure_claims._seat_axes_db(r)
    assert z == pytest.approx(r.seat_db, abs=1e-9)
    eta = np.linalg.solve(r.md.shapes, r.ods.response)
    np.testing.assert_allclose(r.md.shapes @ eta, r.ods.response, rtol=1e-10, atol=1e-18)
    terms = figure_claims._mode_terms(r.model, r.md, r.ods.response, "intercooler")
    assert max(terms) >= r.ods.bodies["intercooler"].peak_amplitude_m / len(terms)  # some term carries it
    rows = figure_claims.claims(r)
    assert {c.verdict for c in rows} <= set(figure_claims.VERDICTS)
    n = figure_claims.counts(rows)
    assert sum(n.values()) == len(rows) >= 15
    section = report.parse_sections(COMMITTED.read_text(encoding="utf-8")).get("claims", "")
    assert f"{len(rows)} claims:" in section, f"the committed report has no claims section: {REGENERATE}"
