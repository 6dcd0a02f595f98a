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
    """The module's tests skip without pyFRF, as an import-time skip would, but a process that collects the module
    without running it (a pytest-xdist worker) does not import it."""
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
    """With the default noise (0.5 %, two hits): every mode below 35 Hz the hit excites, identified from the data
    within 1 % of the linear pole and paired with its own model mode at MAC ≥ 0.9, the clustered floor torsion and
    radiator roll among them; the damping too where a mode stands alone."""
    by_id = {m.id: m for m in seat_test.modes}
    excited = [m for m in seat_test.modes if m.excited and m.model_pole_frequency_hz < 35.0]
    assert len(excited) >= 10 and {"floor.roll", "floor.torsion", "radiator.roll"} <= {m.id for m in excited}
    # the heavily damped floor roll (ζ 0.31, 2.2 Hz) may be lost in the noise: reported so, with the reason
    assert by_id["floor.roll"].identified or by_id["floor.roll"].status.startswith("excited, not identified: ")
    for m in excited:
        if m.id == "floor.roll" and not m.identified:
            continue
        assert m.identified and abs(m.frequency_error_percent) <= 1.0, m
        assert m.matched_id == m.id and m.mac >= 0.9, m
        assert m.frequency_sigma is not None and m.frequency_sigma < 0.03, m  # each with its uncertainty
    for i in ("floor.bounce", "powertrain.bounce", "powertrain.pitch", "floor.bending"):
        assert abs(by_id[i].damping_ratio / by_id[i].model_damping_ratio - 1) < 0.05, by_id[i]
    for m in seat_test.modes:  # a mode not found says why
        assert m.identified or m.status.startswith(("not excited", "excited, not identified:", "outside")), m
    out = seat_test.to_dict()
    assert {"frequency_hz", "damping_ratio", "matched_id", "model_frequency_hz", "mac",
            "frequency_uncertainty_percent"} <= set(out["modes"][0])
    assert out["bands"] and {"grid", "low_hz", "high_hz", "order", "model_order", "stable_poles",
                             "modes_hz"} <= set(out["bands"][0])
    assert all(b["model_order"] <= b["order"] for b in out["bands"]) and any(b["modes_hz"] for b in out["bands"])
    assert json.loads(json.dumps(out)) == out


def test_noise_free_identification_meets_the_acceptance_on_dense_modes():
    """The test vehicle with 25 coordinates and modes closer than 10 % (models/tests/pickup_ladder_frame.toml),
    noise-free: every mode below the analysed band's top is identified within 0.5 % of the linear pole with MAC ≥
    0.95 with its own mode, or reported as not identified with its reason; the bands come from the data (two grids)
    and every excited mode that stands apart is found."""
    from suv_mj.model import load

    from helpers import MODELS

    model = load(MODELS / "tests" / "pickup_ladder_frame.toml")
    sys_ = linear.linearize(model)
    r = hammer.hammer_test(model, points.seat_point(model), hammer.HammerSettings(hits=1, noise=0.0),
                           sys=sys_)
    assert len(sys_.M) >= 20
    top = r.settings.band_hz[1]
    found = 0
    for m in r.modes:
        if m.model_pole_frequency_hz >= top:
            continue
        if m.identified:
            assert m.meets_acceptance and m.status == "identified", m
            found += 1
        else:
            assert m.status.startswith(("not excited", "excited, not identified: ", "outside")), m
            assert m.excited is False or m.reason, m  # an excited mode not found names its reason
    assert found >= 9
    grids = {b.grid for b in r.bands}
    assert grids == {1, 2} and all(b.order >= 1 for b in r.bands)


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
