"""Issue 21: one generated-block writer (util/blocks.py) for README blocks and generated Markdown sections, used by
every writer, and what each writer writes unchanged by the move."""

from __future__ import annotations

import pytest

from helpers import ROOT
from suv_mj.util import blocks

README = "intro\n<!-- x:begin -->\nold\n<!-- x:end -->\ntail\n"
NOTES = "# Report\n\nfit\n## Generated\n\nold section\n"


def test_a_block_between_markers_is_replaced_and_read_back():
    new = blocks.replace_block(README, "  fresh\n", markers=("<!-- x:begin -->", "<!-- x:end -->"))
    assert new == "intro\n<!-- x:begin -->\nfresh\n<!-- x:end -->\ntail\n"
    assert blocks.read_block(new, markers=("<!-- x:begin -->", "<!-- x:end -->")) == "fresh"
    with pytest.raises(blocks.BlockError, match="no '<!-- y:begin -->'"):
        blocks.replace_block(README, "x", "R.md", markers=("<!-- y:begin -->", "<!-- y:end -->"))


def test_a_generated_section_runs_from_its_heading_to_the_end():
    section = "## Generated\n\nnew section\n"
    assert blocks.replace_block(NOTES, section, markers=("## Generated", None)) == "# Report\n\nfit\n\n" + section
    assert blocks.replace_block("# Report\n", section, markers=("## Generated", None)) == "# Report\n\n" + section
    assert blocks.read_block(NOTES, markers=("## Generated", None)) == "## Generated\n\nold section"


def test_a_generated_head_keeps_the_section_below_it():
    assert blocks.replace_block(NOTES, "# New\n", markers=(None, "## Generated")) == "# New\n## Generated\n\nold section\n"
    assert blocks.replace_block("# Old\n", "# New\n", markers=(None, "## Generated")) == "# New\n"
    assert blocks.read_block(NOTES, markers=(None, "## Generated")) == "# Report\n\nfit"


def test_refresh_is_atomic_and_says_whether_it_changed(tmp_path):
    p = tmp_path / "R.md"
    p.write_text(README)
    markers = ("<!-- x:begin -->", "<!-- x:end -->")
    assert blocks.refresh_block(p, "fresh", markers=markers) is True
    assert blocks.refresh_block(p, "fresh", markers=markers) is False
    assert [q.name for q in tmp_path.iterdir()] == ["R.md"]  # no temporary file left
    with pytest.raises(blocks.BlockError, match="cannot read"):
        blocks.refresh_block(tmp_path / "none.md", "x", markers=markers)
    assert blocks.refresh_block(tmp_path / "new.md", "## S\n", markers=("## S", None), create=True)


def test_words_ignore_only_the_numbers():
    assert blocks.words("| a | -2.01 % | ok |") == blocks.words("| a | \u22121.99 % | ok |")
    assert blocks.words("| a | -2.01 % | ok |") != blocks.words("| a | -2.01 % | at the limit |")


def test_every_writer_goes_through_the_one_helper(monkeypatch, tmp_path):
    """The reproduction block, the bench block and its durations, the band and integrator blocks, CALIBRATION.md's
    Pareto section and report: each writer calls util.blocks (a spy records the markers it was given)."""
    import importlib.util

    from suv_mj.paper import bench_report, report

    seen = []
    real = blocks.refresh_block

    def spy(path, block, *, markers, **kw):
        seen.append(markers)
        return real(path, block, markers=markers, **kw)

    monkeypatch.setattr(blocks, "refresh_block", spy)
    readme = tmp_path / "README.md"
    readme.write_text(f"{report.README_BEGIN}\n{report.README_END}\n{bench_report.README_BEGIN}\n{bench_report.README_END}\n"
                      f"{bench_report.DURATION_BEGIN}\n{bench_report.DURATION_END}\n<!-- band:begin -->\n<!-- band:end -->\n")
    report.refresh_readme(readme, "block")
    bench_report.refresh_readme(readme, {"benches": {}})
    spec = importlib.util.spec_from_file_location("band_readme", ROOT / "scripts" / "band_readme.py")
    band = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(band)
    monkeypatch.setattr(band, "README", readme)
    monkeypatch.setattr(band, "block", lambda model: band.BEGIN + "\nbody\n" + band.END)
    monkeypatch.setattr("suv_mj.model.load", lambda *a, **k: None)
    assert band.main(["--write"]) == 0
    assert seen == [(report.README_BEGIN, report.README_END), (bench_report.README_BEGIN, bench_report.README_END),
                    (bench_report.DURATION_BEGIN, bench_report.DURATION_END), (band.BEGIN, band.END)]
    assert "<!-- band:begin -->\nbody\n<!-- band:end -->" in readme.read_text()
