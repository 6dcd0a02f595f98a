"""Console tables an engineer reads: named DOE optimum, aligned path columns in the optimize order, named points."""

import numpy as np

from suv_mj.cli import app as cli
from suv_mj.analyses import ods
from suv_mj.paper.vehicle import paper_optimum
from suv_mj.studies import doe, paths


def test_doe_best_run_names_its_variables(model):
    res = doe.run(model, progress=False)
    lines = res.table().splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("best factorial run"))
    r, db = res.best_factorial
    assert f"{db:.2f} dB" in lines[i]
    rows = lines[i + 1:i + 1 + len(res.keys)]
    for key, ratio, line in zip(res.keys, r, rows):
        name, value = line.split()
        assert name == key and float(value) == ratio
    assert "baseline" not in res.table()


def test_paths_table_columns_align_in_the_optimize_order(model):
    res = paths.run(model, optimum={}, progress=False, reference=paper_optimum(model))  # "optimum" = the present design: fast, still three columns
    text = res.table()
    lines = text.splitlines()
    header = lines[1].split()
    assert header[1:] == ["present", "optimum", "paper", "optimum"]  # "paper optimum" is two words
    body = [line for line in lines[2:] if line.strip() and not line.startswith("connector force")]
    # every row, the long connector names included, has the same width: the columns line up
    assert len({len(line) for line in body}) == 1 and len(lines[1]) == len(body[0])
    assert any(line.startswith("powertrain.transmission_mount.0 ") for line in body)
    # the column under "paper optimum" holds the paper design's forces
    paper = res.design("paper")
    row = next(line for line in body if line.startswith("radiator.bushing.0 "))
    assert float(row.split()[-1]) == round(abs(paper.paths[[(p.connector, p.instance) for p in paper.paths].index(
        ("radiator.bushing", 0))].force), 3)


def test_ods_points_are_named(model, capsys):
    pts = model.bodies["powertrain"].measurement_points
    names = [ods.point_name(pts, i) for i in range(len(pts))]
    want = [("front" if p[0] > 0.3 else "rear") + " " + ("left" if p[1] > 0 else "right") for p in pts]
    assert names == want  # the four top corners share one height: no "upper"/"lower"
    assert ods.point_name(np.array([[0, 0, 0], [0, 0, 1.0]]), 1) == "upper"
    assert cli.main(["ods"]) == 0
    out = capsys.readouterr().out
    assert "at measurement point" in out and ("front" in out or "rear" in out)
