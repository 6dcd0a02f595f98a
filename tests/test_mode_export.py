"""`modes --out`: shapes per coordinate and measurement point against MuJoCo's kinematics, the AutoMAC, figures."""

import csv
import json

import mujoco
import numpy as np
import pytest

from helpers import PAPER_MODE_IDS, TABLE3_SIMULATION_HZ, assert_paper_modes_named_by_their_shapes
from suv_mj.cli import app as cli
from suv_mj.dynamics import linear, mjcf
from suv_mj.analyses import mode_export
from suv_mj.util.figures import pyplot

plt = pyplot()


@pytest.fixture(scope="module")
def shapes(model):
    return mode_export.mode_shapes(model)


def test_shapes_are_the_mass_normalised_modes(model, shapes):
    sys_ = linear.linearize(model)
    M, K = sys_.M, sys_.K
    phi = shapes.shapes
    assert np.allclose(phi.T @ M @ phi, np.eye(phi.shape[1]), atol=1e-9)
    w2 = (2 * np.pi * shapes.frequency_hz) ** 2
    assert np.allclose(K @ phi, M @ phi * w2, rtol=1e-6, atol=1e-6 * np.abs(K).max())
    assert sorted(shapes.ids) == sorted(PAPER_MODE_IDS) and np.all(np.diff(shapes.frequency_hz) > 0)
    assert_paper_modes_named_by_their_shapes(sys_.dof_names, M, shapes.frequency_hz, phi, shapes.ids)
    for name, hz in TABLE3_SIMULATION_HZ.items():  # the calibrated model keeps Table 3's simulation column
        assert shapes.frequency_hz[shapes.ids.index(name)] == pytest.approx(hz, rel=0.08), name


def test_point_displacements_match_mujoco_sites(model, shapes):
    """u = J φ against MuJoCo's own sites at the measurement points, moved by a small multiple of φ."""
    mjm = mjcf.compile_model(model)
    data = mujoco.MjData(mjm)
    mujoco.mj_kinematics(mjm, data)
    rest = data.site_xpos.copy()
    eps = 1e-7
    for k in range(len(shapes.ids)):
        data.qpos[:] = eps * shapes.shapes[:, k]
        mujoco.mj_kinematics(mjm, data)
        for (body, n, _, p), u in zip(shapes.points, shapes.displacements[k]):
            s = mjm.site(f"{body}.point.{n}").id
            assert np.allclose(rest[s], p, atol=1e-9)
            assert np.allclose((data.site_xpos[s] - rest[s]) / eps, u, rtol=1e-4, atol=1e-6 * np.abs(u).max())


def test_modes_out_writes_csv_mac_and_figures(model, tmp_path, capsys):
    out = tmp_path / "shapes"
    assert cli.main(["modes", "--json", "--out", str(out)]) == 0
    json.loads(capsys.readouterr().out)  # stdout stays one JSON object
    names = {p.name for p in out.iterdir()}
    assert {"shapes.csv", "points.csv", "mac.csv", "mac.txt"} <= names
    assert {f"mode_{i}.png" for i in PAPER_MODE_IDS} <= names
    with (out / "shapes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert set(rows[0]) >= set(linear.dof_names(model)) and len(rows) == len(PAPER_MODE_IDS)
    with (out / "points.csv").open() as fh:
        pts = list(csv.DictReader(fh))
    n_points = sum(len(b.measurement_points) for b in model.bodies.values())
    assert len(pts) == n_points * len(rows)
    # the AutoMAC, recomputed here from points.csv
    u = np.array([[float(p[c]) for c in ("ux", "uy", "uz")] for p in pts]).reshape(len(rows), -1)
    mac = (u @ u.T) ** 2 / np.outer(np.sum(u * u, 1), np.sum(u * u, 1))
    with (out / "mac.csv").open() as fh:
        table = np.array([[float(x) for x in r[1:]] for r in list(csv.reader(fh))[1:]])
    assert np.allclose(table, mac, atol=1e-6) and np.allclose(np.diag(table), 1)
    assert cli.main(["modes", "--out", str(out)]) == 2  # an existing folder is never written into
    assert "not empty" in capsys.readouterr().err


def test_mode_figure_labels(shapes):
    from helpers import check_figure_layout as _check_layout

    for k in range(len(shapes.ids)):  # every title and legend inside the figure, for every mode
        fig = shapes.figure(k)
        _check_layout(fig)
        assert shapes.ids[k] in fig._suptitle.get_text()
        titles = [a.get_title() for a in fig.axes]
        assert [t.split(" view")[0] for t in titles] == ["side", "top", "front", "isometric"]
        plt.close(fig)


def test_front_view_shows_roll(model, shapes):
    """The floor's roll mode moves the points' z with their y: the front view (y–z) shows it, the side view
    (x–z) cannot tell it from rest at the floor's centre line."""
    k = shapes.ids.index("floor.roll")
    fig = shapes.figure(k)
    front = [a for a in fig.axes if a.get_title().startswith("front")][0]
    dots = [ln for ln in front.get_lines() if ln.get_label() == "measurement points"][0]
    y, z = dots.get_data()
    rest = shapes.geometry.points
    dz = z - rest[:, 2]
    # left points (y > 0) and right points (y < 0) move in opposite directions: a rotation about x
    left, right = rest[:, 1] > 0.3, rest[:, 1] < -0.3
    assert np.sign(np.median(dz[left])) == -np.sign(np.median(dz[right])) != 0
    plt.close(fig)
