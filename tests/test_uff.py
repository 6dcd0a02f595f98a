"""UFF exchange: what the project writes reads back with pyuff to the same numbers; compare-test on own and noisy files."""

import json

import numpy as np
import pytest

from suv_mj.cli import app as cli
from suv_mj.lab import labtest, uff
from suv_mj.dynamics import linear
from suv_mj.analyses import modeid

pyuff = pytest.importorskip("pyuff")


@pytest.fixture(scope="module")
def linearised(model):
    sys_ = linear.linearize(model)
    md = linear.modes(sys_)
    return sys_, md, modeid.identify(model, sys_, md)


def _sets(path, kind):
    return [s for s in pyuff.UFF(str(path)).read_sets() if s["type"] == kind]


@pytest.fixture(scope="module")
def modes_uff(tmp_path_factory):
    """``modes --json --uff`` run once: its exit status, JSON and file (read back here, compared in compare-test)."""
    import contextlib
    import io

    path, out = tmp_path_factory.mktemp("modes") / "modes.uff", io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(["modes", "--json", "--uff", str(path)])
    return code, out.getvalue(), path


def test_modes_round_trip(model, linearised, modes_uff):
    sys_, md, ids = linearised
    code, out, path = modes_uff
    assert code == 0 and json.loads(out)["uff"] == str(path)
    (geom,) = _sets(path, 15)
    nodes = uff.nodes(model)
    assert list(geom["node_nums"]) == [n.number for n in nodes]
    assert np.allclose(np.column_stack([geom["x"], geom["y"], geom["z"]]), [n.position for n in nodes], atol=1e-6)
    modes = _sets(path, 55)
    order = np.argsort(md.frequency_hz)
    assert [m["id1"].strip() for m in modes] == [ids[k] for k in order]
    assert np.allclose([m["freq"] for m in modes], md.frequency_hz[order], rtol=1e-5)
    assert np.allclose([m["modal_damp_vis"] for m in modes], md.damping_ratio[order], rtol=1e-4)
    # Shapes at the nodes: the point Jacobian applied to the mass-normalised shapes (ASCII: 6 significant digits).
    seat = [n.number for n in nodes].index(uff.SEAT_NODE)
    for m, k in zip(modes, order):
        assert m["r3"][seat] == pytest.approx(sys_.Jz_seat @ md.shapes[:, k], rel=1e-4, abs=1e-6)


def test_frf_and_idle_round_trip(tmp_path, model, linearised, capsys):
    sys_, _, _ = linearised
    path = tmp_path / "frf.uff"
    assert cli.main(["frf", "--json", "--points", "200", "--out", str(tmp_path / "f"), "--uff", str(path),
                     "--point", "rear_floor:-2.3,-0.5,0.4:x", "--point", "rear_floor:-2.3,-0.5,0.4:1,1,0"]) == 0
    assert json.loads(capsys.readouterr().out)["uff"] == str(path)
    seat, rear = _sets(path, 58)  # the vector direction has no UFF code and is not written
    assert (seat["rsp_node"], seat["rsp_dir"], seat["ref_node"], seat["ref_dir"]) == (900, 3, 100, 5)
    f = np.linspace(0.5, 50.0, 200)
    assert np.allclose(seat["x"], f)
    h = sys_.frf(f)  # the seat FRF of the system's default output
    assert np.max(np.abs(seat["data"] - h) / np.abs(h)) < 1e-7
    assert rear["rsp_dir"] == 1
    path = tmp_path / "idle.uff"
    assert cli.main(["idle", "--json", "--no-record", "--out", str(tmp_path / "i"), "--uff", str(path)]) == 0
    capsys.readouterr()
    accel, torque = _sets(path, 58)
    csv = np.loadtxt(tmp_path / "i" / "seat.csv", delimiter=",", skiprows=1)
    assert np.allclose(accel["x"], csv[:, 0], atol=1e-9) and np.allclose(accel["data"], csv[:, 4], rtol=1e-7, atol=1e-12)
    assert np.allclose(torque["data"], csv[:, 1], rtol=1e-7)


def test_uff_never_overwrites(tmp_path, capsys):
    path = tmp_path / "mine.uff"
    path.write_text("precious")
    for argv in (["modes"], ["frf", "--out", str(tmp_path / "f")], ["idle", "--no-record", "--out", str(tmp_path / "i")]):
        assert cli.main([*argv, "--uff", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--uff" in err and "exists" in err
    assert path.read_text() == "precious" and not (tmp_path / "f").exists() and not (tmp_path / "i").exists()
    assert cli.main(["modes", "--uff", str(tmp_path / "no" / "x.uff")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_compare_test_on_own_file(tmp_path, capsys, modes_uff):
    code, _, path = modes_uff  # the file ``modes --uff`` wrote
    assert code == 0
    assert cli.main(["compare-test", str(path), "--json", "--out", str(tmp_path / "c")]) == 0
    out = json.loads(capsys.readouterr().out)
    mac = np.array(out["mac"]["matrix"])
    assert np.all(np.diag(mac) > 0.9995)  # 1.000 to the three digits printed
    assert all(m["test_name"] == m["matched_id"] and abs(m["frequency_error_percent"]) < 1e-3 for m in out["modes"])
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["compare_test.json", "compare_test.png",
                                                                   "compare_test.txt"]


def test_compare_test_on_a_hand_made_noisy_file(tmp_path, model, linearised, capsys):
    """Written with pyuff directly, foreign node numbers: shapes with 5 % noise, frequencies +1 %, a noisy FRF."""
    sys_, md, ids = linearised
    rng = np.random.default_rng(3)
    pts = np.vstack([b.measurement_points for b in model.bodies.values()])
    nums = np.arange(1, len(pts) + 1)
    own = {tuple(np.round(n.position, 6)): n for n in uff.nodes(model)}
    nodes = [own[tuple(np.round(p, 6))] for p in pts]
    shapes = labtest.model_shapes(model, sys_, md.shapes, nodes)  # (13, n, 3)
    sets = [pyuff.prepare_15(node_nums=nums, def_cs=np.zeros(len(nums), int), disp_cs=np.zeros(len(nums), int),
                             color=np.ones(len(nums), int), x=pts[:, 0] + 1e-2, y=pts[:, 1], z=pts[:, 2])]
    picked = [k for k in np.argsort(md.frequency_hz) if md.frequency_hz[k] < 35]
    for i, k in enumerate(picked):
        s = shapes[k] + 0.05 * np.abs(shapes[k]).max() * rng.standard_normal(shapes[k].shape)
        # the undamped natural frequencies, and the ID line says so (uff.UNDAMPED_MARK): compared like with like
        sets.append(pyuff.prepare_55(model_type=1, id1=f"test mode {i + 1}", id2="lab", id3="NONE", id4=uff.UNDAMPED_MARK,
                                     id5="NONE", analysis_type=2, data_ch=2, spec_data_type=8, data_type=2,
                                     n_data_per_node=3, r1=s[:, 0], r2=s[:, 1], r3=s[:, 2], node_nums=nums,
                                     load_case=1, mode_n=i + 1, modal_m=1.0, freq=float(md.frequency_hz[k] * 1.01),
                                     modal_damp_vis=0.05, modal_damp_his=0.0))
    f = np.linspace(2, 45, 300)
    h = sys_.frf(f) * (1 + 0.05 * rng.standard_normal(len(f)))
    seat_num = len(nums) + 1
    sets[0] = pyuff.prepare_15(node_nums=np.append(nums, seat_num), def_cs=np.zeros(len(nums) + 1, int),
                               disp_cs=np.zeros(len(nums) + 1, int), color=np.ones(len(nums) + 1, int),
                               x=np.append(pts[:, 0], model.seat.point[0]), y=np.append(pts[:, 1], model.seat.point[1]),
                               z=np.append(pts[:, 2], model.seat.point[2]))
    sets.append(pyuff.prepare_58(binary=0, func_type=4, rsp_node=seat_num, rsp_dir=3, ref_node=100, ref_dir=5, data=h,
                                 x=f, id1="seat", rsp_ent_name="seat", ref_ent_name="torque", abscissa_spacing=1,
                                 abscissa_spec_data_type=18, ordinate_spec_data_type=12, orddenom_spec_data_type=13))
    path = tmp_path / "lab.uff"
    pyuff.UFF(str(path)).write_sets(sets, mode="add")
    assert cli.main(["compare-test", str(path), "--json", "--out", str(tmp_path / "c")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert not out["unmatched_nodes"]
    assert [m["matched_id"] for m in out["modes"]] == [ids[k] for k in picked]
    assert all(0.9 < m["mac"] < 1.0 for m in out["modes"])
    assert all(m["frequency_error_percent"] == pytest.approx(1.0, abs=1e-3) for m in out["modes"])
    (frf,) = out["frfs"]
    assert 0.1 < frf["median_abs_error_db"] < 0.5  # 5 % noise: about 0.3 dB


def test_compare_test_bad_files(tmp_path, capsys):
    assert cli.main(["compare-test", str(tmp_path / "none.uff")]) == 2
    bad = tmp_path / "bad.uff"
    bad.write_text("not a universal file\n")
    assert cli.main(["compare-test", str(bad)]) == 2
    assert capsys.readouterr().err.count("\n") == 2


def test_compare_test_pairs_by_frequency_and_shape_and_says_why_not(tmp_path, model, capsys):
    """compare-test pairs by the rule of hammer and update: a mode whose shape is the model's but whose frequency
    lies three times away is no pair, and says why."""
    from suv_mj.lab import exports

    sys_ = linear.linearize(model)
    md = linear.modes(sys_)
    ids = modeid.identify(model, sys_, md)
    sets = exports.modes_datasets(model, sys_, md, ids)[:4]  # geometry and the three lowest modes (undamped, marked)
    sets[3] = {**sets[3], "freq": 3.0 * sets[3]["freq"]}
    path = uff.write(tmp_path / "far.uff", sets)
    assert cli.main(["compare-test", str(path), "--json", "--out", str(tmp_path / "c")]) == 0
    out = json.loads(capsys.readouterr().out)
    order = np.argsort(md.frequency_hz)
    assert [m["matched_id"] for m in out["modes"]] == [ids[k] for k in order[:2]]
    assert all(m["frequency_error_percent"] == pytest.approx(0.0, abs=1e-3) for m in out["modes"])  # 6 digits in UFF
    (far,) = out["unpaired_modes"]
    assert far["test_name"] == ids[order[2]] and far["reason"].startswith("no model mode within ±30 % has MAC")
