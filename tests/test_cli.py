"""The command line: the idle job end to end, its JSON keys, its run folder, and bad input (exit 2, one line)."""

import json
import subprocess
import sys

import pytest

from helpers import TABLE3_SIMULATION_HZ
from suv_mj.cli import app as cli
from suv_mj.model import DEFAULT_MODEL_PATH

IDLE_KEYS = {"seat_level_db", "seat_accel_amplitude", "frequency_hz", "time_domain_db", "frequency_domain_db"}


def test_idle_json_and_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["idle", "--json", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert IDLE_KEYS <= set(result)
    assert result["frequency_hz"] == pytest.approx(27.7)
    assert abs(result["time_domain_db"] - result["frequency_domain_db"]) < 0.1
    assert sorted(p.name for p in out.iterdir()) == ["idle.png", "model.xml", "recording.rrd", "seat.csv",
                                                     "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["model"]["digest"] and summary["versions"]["mujoco"]
    assert summary["seat_level_db"] == result["seat_level_db"]


def test_idle_refuses_to_clobber(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    assert cli.main(["idle", "--no-record", "--out", str(out)]) == 2
    assert (out / "keep.txt").read_text() == "precious"
    assert "not empty" in capsys.readouterr().err


def _bad(tmp_path, capsys, argv):
    out = tmp_path / "never"
    code = cli.main([*argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("suv-mj: error:")
    assert "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob(".never*"))  # no partial output
    return err


@pytest.mark.parametrize("old,new,needle", [
    ('mass = { value = "301.4 kg"', 'mass = { value = "-301.4 kg"', "powertrain.mass"),
    ('mass = { value = "301.4 kg"', 'mass = { value = "0 kg"', "powertrain.mass"),
    ('mass = { value = "301.4 kg"', 'mass = { value = "NaN kg"', "powertrain.mass"),
    ('stiffness = { value = "500.2 N/mm"', 'stiffness = { value = "-500.2 N/mm"', "engine_mount.stiffness"),
    ('stiffness = { value = "500.2 N/mm"', 'stiffness = { value = "500.2 N/mmx"', "unknown unit"),
    ('stiffness = { value = "500.2 N/mm"', 'stiffness = { value = "500.2 N*s/mm"', "wrong dimension"),
    ('[powertrain]\n', '[powertrain]\nweight = { value = "3 kg", source = "x" }\n', "powertrain.weight: unknown key"),
    ('[meta]', '[meta', "malformed TOML"),
])
def test_bad_model_file(tmp_path, capsys, write_model, old, new, needle):
    assert needle in _bad(tmp_path, capsys, ["idle", "--model", str(write_model(old, new))])


def test_empty_and_missing_file(tmp_path, capsys, write_model):
    assert "empty" in _bad(tmp_path, capsys, ["idle", "--model", str(write_model(text=""))])
    assert "no such file" in _bad(tmp_path, capsys, ["idle", "--model", str(tmp_path / "nope.toml")])


def test_bad_overrides(tmp_path, capsys):
    assert "unknown key" in _bad(tmp_path, capsys, ["idle", "--set", "radiator.weight=3 kg"])
    assert "factor" in _bad(tmp_path, capsys, ["idle", "--scale", "radiator.mass=big"])
    assert "must be positive" in _bad(tmp_path, capsys, ["idle", "--scale", "radiator.mass=-1"])


def test_unknown_command_and_option(capsys):
    assert cli.main(["fly"]) == 2
    assert cli.main(["idle", "--bogus"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 2


def test_console_script_exit_status(tmp_path):
    """The installed entry point itself: real process, real exit status, nothing on stdout."""
    bad = tmp_path / "bad.toml"
    bad.write_text(DEFAULT_MODEL_PATH.read_text().replace('"301.4 kg"', '"-1 kg"', 1))
    proc = subprocess.run([sys.executable, "-m", "suv_mj.cli", "idle", "--model", str(bad)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.strip().count("\n") == 0 and "powertrain.mass" in proc.stderr


def test_modes_json(capsys):
    assert cli.main(["modes", "--json"]) == 0
    modes = json.loads(capsys.readouterr().out)["modes"]
    ids = {m["id"] for m in modes}
    assert len(modes) == 13 and {"powertrain.bounce", "floor.bending", "floor.torsion", "intercooler.bounce"} <= ids
    # the names against Table 3's simulation column, to which the model is calibrated: each within 8 %, and every
    # two tabulated modes in the paper's order (so no two names are swapped, not even 30.3 and 31.0 Hz)
    hz = {m["id"]: m["frequency_hz"] for m in modes}
    for name, paper in TABLE3_SIMULATION_HZ.items():
        assert hz[name] == pytest.approx(paper, rel=0.08), name
    assert sorted(TABLE3_SIMULATION_HZ, key=hz.get) == sorted(TABLE3_SIMULATION_HZ, key=TABLE3_SIMULATION_HZ.get)
    assert all(m["frequency_hz"] > 0 and 0 < m["damping_ratio"] < 1 for m in modes)
    # the damping ratios are those of the poles of the state matrix, -Re(s)/|s|, computed here with numpy
    import numpy as np

    from suv_mj.dynamics import linear
    from suv_mj.model import load

    poles = np.linalg.eigvals(linear.linearize(load()).state_matrix)
    poles = poles[poles.imag > 0]
    np.testing.assert_allclose(sorted(m["damping_ratio"] for m in modes), sorted(-poles.real / abs(poles)), atol=1e-9)


def test_export_mjcf(tmp_path, capsys):
    out = tmp_path / "m.xml"
    assert cli.main(["export-mjcf", "--out", str(out)]) == 0
    from suv_mj.dynamics import mjcf
    from suv_mj.model import load

    assert out.read_text() == mjcf.generate(load())


def test_two_runs_at_once_get_separate_folders(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-m", "suv_mj.cli", "idle", "--no-record", "--json"], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [json.loads(p.communicate(timeout=120)[0]) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    folders = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert len(folders) == 2 and outs[0]["run_dir"] != outs[1]["run_dir"]
    assert all((tmp_path / "runs" / f / "summary.json").exists() for f in folders)
    assert not [f for f in folders if f.startswith(".")]  # no temporary folder left behind


def test_degenerate_model_is_refused(tmp_path, capsys):
    """Zero suspension stiffness frees the body's bounce: refused with a message, not a number."""
    code = cli.main(["idle", "--no-record", "--out", str(tmp_path / "r"),
                     "--set", "suspension.front.stiffness=0 N/mm", "--set", "suspension.rear.stiffness=0 N/mm"])
    err = capsys.readouterr().err
    assert code == 2 and "rigid-body mode" in err and err.count("\n") == 1
    assert not (tmp_path / "r").exists()


def test_a_closed_pipe_ends_quietly(monkeypatch, capsys):
    """`suv-mj modes | head -1`: the reader goes away; no traceback, the SIGPIPE status."""
    from suv_mj.cli import app as cli_mod

    class Closed:
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            pass

    monkeypatch.setattr("sys.stdout", Closed())
    assert cli_mod.main(["modes"]) == 141
    assert "Traceback" not in capsys.readouterr().err
