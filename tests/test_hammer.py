"""The virtual hammer test: MuJoCo time domain → H1 FRFs → LSCF modes, against the linear model."""

import contextlib
import io
import json

import numpy as np
import pytest

from suv_mj.cli import app as cli
from suv_mj.lab import hammer, labtest, uff
from suv_mj.dynamics import linear
from suv_mj.analyses import points


@pytest.fixture(scope="module", autouse=True)
def _ema():
    """The module's tests skip without sdypy-EMA or pyFRF, as an import-time skip would, but a process that collects
    the module without running it (a pytest-xdist worker) does not import them (sdypy.EMA brings matplotlib's pyplot,
    scipy.optimize and a Tk backend: about 2 s)."""
    pytest.importorskip("sdypy.EMA")
    pytest.importorskip("pyFRF")


@pytest.fixture(scope="module")
def sys_(model):
    return linear.linearize(model)


@pytest.fixture(scope="module")
def seat_test(model, sys_):
    # Records of 6 s instead of the default 8: the slowest mode (floor bounce, 1 Hz, zeta 0.18) has decayed to 0.2 %
    # of its start by then (the record's own criterion is under 1 %), and what the tests check has converged. 8 s ->
    # 6 s: FRF error against the linear model median 0.0137 -> 0.0122 dB, max 0.032 -> 0.024 dB; the same 10 modes
    # excited below 35 Hz, each identified and matched, frequency error within 0.04 % points of the 8 s value (largest:
    # floor.roll -0.20 -> -0.16 %), MAC within 0.002 (lowest: radiator.roll 0.959 -> 0.958), damping ratio within
    # 0.8 % (floor.bounce 0.1795 -> 0.1787, model 0.1792). At 4 s the floor's rigid modes leak and miss by 1-5 %.
    return hammer.hammer_test(model, points.seat_point(model), hammer.HammerSettings(hits=2, duration_s=6.0), sys=sys_)


def test_time_domain_frfs_match_the_linear_model(model, sys_, seat_test):
    """H1 from MuJoCo's time histories against the frequency-domain transfer of the linearised model."""
    r = seat_test
    nodes = {n.number: n for n in r.nodes}
    hit = nodes[r.channels[0][0]]
    band = (r.frequency_hz > 0.5) & (r.frequency_hz < 40)
    f = r.frequency_hz[band][::8]
    errors = []
    for (num, d), h in zip(r.channels, r.frf):
        model_h = labtest.transfer(model, sys_, nodes[num], d, hit, 3, f)
        ok = np.abs(model_h) > 1e-3 * np.abs(model_h).max() if np.abs(model_h).max() > 0 else np.zeros(len(f), bool)
        if ok.any():
            errors.append(np.median(np.abs(20 * np.log10(np.abs(h[band][::8][ok]) / np.abs(model_h[ok])))))
    assert len(errors) > 50 and np.median(errors) < 0.05 and max(errors) < 0.5


def test_modes_identified_from_the_seat_hit(seat_test):
    """Issue 17's acceptance: every mode below 35 Hz the hit excites, within 1 % of the linear pole, MAC ≥ 0.9."""
    by_id = {m.id: m for m in seat_test.modes}
    excited = [m for m in seat_test.modes if m.excited and m.model_pole_frequency_hz < 35.0]
    # the seat hit excites the floor's rigid and flexible modes and the parts on it, the clustered 25–31 Hz
    # modes (floor torsion and radiator roll beside the heavily damped intercooler bounce) among them
    assert len(excited) >= 10 and {"floor.roll", "floor.torsion", "radiator.roll"} <= {m.id for m in excited}
    for m in excited:
        assert m.identified and abs(m.frequency_error_percent) <= 1.0, m
        assert m.matched_id == m.id and m.mac >= 0.9, m
        assert m.meets_acceptance and m.status == "identified", m
    # the damping too, where a mode stands alone in its band
    for i in ("floor.bounce", "powertrain.bounce", "powertrain.pitch", "floor.bending"):
        assert abs(by_id[i].damping_ratio / by_id[i].model_damping_ratio - 1) < 0.05, by_id[i]
    assert all(m.status == "not excited at the hammer point" for m in seat_test.modes if not m.excited)
    out = seat_test.to_dict()
    assert {"frequency_hz", "damping_ratio", "matched_id", "model_frequency_hz", "mac"} <= set(out["modes"][0])
    assert json.loads(json.dumps(out)) == out


#: Off-centre on the powertrain itself, vertical.
POWERTRAIN_HIT = "powertrain:0.58,0.45,0.92"


@pytest.fixture(scope="module")
def powertrain_cli(tmp_path_factory):
    """``hammer --at POWERTRAIN_HIT --hits 1 --json --out --uff`` run once, on records of 4 s: its exit status, JSON,
    folders, and the (point, settings, result) of the one hammer test it ran, which the powertrain test checks
    (the command's run of that hit, not a second run of it)."""
    from helpers import short_hammer_records

    tmp = tmp_path_factory.mktemp("hammer")
    out, dest, runs, stdout = tmp / "h", tmp / "h.uff", [], io.StringIO()
    real = hammer.hammer_test

    def keep(model, point, settings=None, **kw):
        runs.append((point, settings, real(model, point, settings, **kw)))
        return runs[-1][2]

    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(stdout):
        mp.setattr(hammer, "hammer_test", keep)
        # the command's files and the UFF's channels, not the identification's accuracy (the tests above): records of
        # 4 s instead of 8 (the channels, the dropped directions and the files do not depend on the record's length)
        short_hammer_records(mp)
        code = cli.main(["hammer", "--json", "--at", POWERTRAIN_HIT, "--hits", "1", "--out", str(out),
                         "--uff", str(dest)])
    return code, stdout.getvalue(), tmp, out, dest, runs


def test_a_powertrain_hit_excites_what_the_seat_does_not(model, powertrain_cli):
    """Hit off-centre on the powertrain itself: its roll is excited and identified (1 hit, 4 s records: the run
    ``hammer --at`` made in the command's fixture, checked to be that hit with those settings)."""
    *_, runs = powertrain_cli
    ((point, settings, r),) = runs
    p = points.parse_point(POWERTRAIN_HIT, model)
    assert (point.body, point.label) == (p.body, p.label)
    assert np.array_equal(point.position, p.position) and np.array_equal(point.direction, p.direction)
    assert settings == hammer.HammerSettings(hits=1, duration_s=4.0)
    roll = {m.id: m for m in r.modes}["powertrain.roll"]
    assert roll.excited and roll.identified and abs(roll.frequency_error_percent) < 1.0


def test_each_guess_gets_its_own_pole():
    """Two close guesses do not both take the nearer pole: the one-to-one pairing leaves none out of LSFD."""
    import math
    import types

    w = 2 * math.pi
    poles = np.array([(-0.08 + 1j) * 30.24 * w, (-0.23 + 1j) * 30.89 * w, (-0.05 + 1j) * 27.8 * w,
                      (-0.1 - 1j) * 30.5 * w, (0.01 + 1j) * 30.5 * w])  # a conjugate and a growing pole: not physical
    ema = types.SimpleNamespace(all_poles=[poles[:2], poles])
    picks = hammer._nearest_pole(ema, [30.28, 30.52, 27.88, 40.0])
    # from the highest order; 30.28 Hz takes the pole nearest to both, 30.52 Hz the next; 40 Hz: none within 10 %
    assert [p[0] for p in picks[:3]] == [(1, 0), (1, 1), (1, 2)] and picks[3] is None
    assert picks[1][1] == pytest.approx(abs(poles[1]) / w) and picks[1][2] == pytest.approx(0.23 / math.hypot(0.23, 1))


def test_hammer_cli(capsys, model, powertrain_cli):
    code, stdout, tmp_path, out, dest, _ = powertrain_cli
    assert code == 0
    res = json.loads(stdout)
    assert res["uff"] == str(dest) and res["settings"]["contact_s"] == pytest.approx(3e-3)
    assert sorted(p.name for p in out.iterdir()) == ["hammer.json", "hammer.png", "hammer.txt", "hammer_frf.csv"]
    content = uff.read(dest)
    frfs = content.functions  # the channels the structure cannot move (x on the radiator) are zero: left out
    assert len(frfs) + len(content.dropped) == res["channels"] and frfs[0].ref == frfs[0].rsp  # driving point first
    assert 0 < len(content.dropped) < len(frfs)
    # exactly the directions in which a measurement point cannot move: the zero rows of its point Jacobian
    from suv_mj.dynamics.kinematics import point_jacobian

    still = sum(int(np.sum(np.all(point_jacobian(model, name, p) == 0, axis=1)))
                for name, body in model.bodies.items() for p in body.measurement_points)
    assert len(content.dropped) == still
    assert cli.main(["hammer", "--hits", "1", "--out", str(tmp_path / "again"), "--uff", str(dest)]) == 2
    assert cli.main(["hammer", "--contact", "0.1", "--out", str(tmp_path / "x")]) == 2
    assert cli.main(["hammer", "--at", "radiator:9,9,9", "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 3 and "--uff" in err[0] and "--contact" in err[1] and "--at" in err[2]
    assert not (tmp_path / "again").exists() and not (tmp_path / "x").exists()


def test_hammer_figure_names_the_identified_modes(seat_test):
    from helpers import check_figure_layout

    fig = seat_test.plot()
    check_figure_layout(fig)
    strip = [a for a in fig.axes if a.get_ylabel().startswith("modes")][0]
    assert {t.get_text() for t in strip.texts} == {m.id for m in seat_test.modes if m.frequency_hz is not None}
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["other channels", "driving point", "stable poles", "identified modes"]
