"""The README's performance block: generated from ``reports/bench.json``, and its accuracy claims hold.

Timings are never asserted (they belong to the machine); what the block claims about accuracy is recomputed here:
the coarsest steps per period within 0.1 dB, and each fast path's agreement with its reference.
"""

from __future__ import annotations

import re

import pytest

from suv_mj.paper import bench_report
from conftest import ROOT


@pytest.fixture(scope="module")
def bench():
    return bench_report.load(ROOT / bench_report.BENCH_PATH)


def test_readme_block_is_what_bench_json_renders(bench):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert bench_report.readme_block(text) == bench_report.render(bench).strip(), (
        "the README's performance block is stale: run `uv run python scripts/bench.py --render`")


def test_every_ratio_names_its_baseline_and_the_baseline_exists(bench):
    for name, b in bench["benches"].items():
        names = {r["name"] for r in b["rows"]}
        for r in b["rows"]:
            if r["baseline"] is not None:
                assert r["baseline"] in names, (name, r["name"])
                assert r["ratio_to_baseline"] == pytest.approx(
                    r["median_s"] / next(x["median_s"] for x in b["rows"] if x["name"] == r["baseline"]))


def _claimed_steps_per_period(bench) -> int:
    claim = next(c for c in bench["benches"]["time_domain"]["claims"] if c.startswith("Steps per period"))
    return int(re.match(r"Steps per period: (\d+) is the coarsest", claim).group(1))


def test_claimed_steps_per_period_is_the_coarsest_within_tolerance(bench, model):
    spp = _claimed_steps_per_period(bench)
    candidates = bench_report.STEPS_PER_PERIOD_CANDIDATES
    tol = bench_report.STEPS_PER_PERIOD_TOLERANCE_DB
    assert abs(bench_report.steps_per_period_error(model, spp)) < tol
    coarser = [c for c in candidates if c < spp]
    if coarser:
        assert abs(bench_report.steps_per_period_error(model, coarser[-1])) >= tol


def test_the_exact_discretisation_is_timed_at_mujocos_step(bench):
    spp = _claimed_steps_per_period(bench)
    rows = bench["benches"]["time_domain"]["rows"]
    exact = next(r for r in rows if "exact discretisation" in r["name"])
    assert f"({spp} steps/period)" in exact["name"] and f"({spp} steps/period)" in exact["baseline"]


def test_fast_paths_agree_with_their_references_as_claimed(bench, model):
    claim = next(c for c in bench["benches"]["time_domain"]["claims"] if c.startswith("Fast paths"))
    agreement = bench_report.fast_path_agreement(model)
    for key, tol in bench_report.FAST_PATH_TOLERANCE_DB.items():
        assert f"{key}: largest" in claim and f"(tolerance {tol:g} dB)" in claim
        assert agreement[key] <= tol, key


def test_startup_rows_state_both_commands(bench):
    rows = bench["benches"]["startup"]["rows"]
    ref = rows[0]
    assert "import mujoco, numpy" in ref["name"] and ref["baseline"] is None
    targets = {r["name"]: r["target_ratio"] for r in rows if "target_ratio" in r}
    assert len(targets) == 3 and all(r["baseline"] == ref["name"] for r in rows if "target_ratio" in r)
    assert any("idle" in n for n in targets) and any("whatif" in n for n in targets) and any("modes" in n for n in targets)
