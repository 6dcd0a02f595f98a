"""Issue 13: no command overwrites what the user owns; every bad input exits 2 with one line naming the key.

Each test runs the command line in-process and checks the exit status, the single stderr line and the key,
option or file it names, that no traceback is printed, and that nothing was left behind: the working folder
(a temporary one; run folders default to ``runs/`` below it), ``models/``, ``reports/`` and README.md are
byte-for-byte what they were.
"""

from __future__ import annotations

import math
import os
import socket
from pathlib import Path

import numpy as np
import pytest

from helpers import held_elsewhere, no_work, owned_tree, refused, tree_digest, variant
from suv_mj.cli import app as cli
from suv_mj.util import io
from suv_mj.dynamics import linear, simulate
from suv_mj.model import DEFAULT_MODEL_PATH, ModelError, Override, load, loads, parse_override

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = DEFAULT_MODEL_PATH.read_text()


_tree, _owned = tree_digest, owned_tree


# ------------------------------------------------------------------------- 1. export-mjcf never clobbers
def test_1_export_mjcf_refuses_an_existing_file(work, capsys):
    f = work / "mine.xml"
    f.write_text("<mine/>")
    refused(capsys, ["export-mjcf", "--out", f], "--out", "exists", "--force")
    assert cli.main(["export-mjcf", "--out", str(work / "new.xml")]) == 0
    assert cli.main(["export-mjcf", "--out", str(f), "--force"]) == 0  # asked for: a regular file is replaced
    from suv_mj.dynamics import mjcf
    from suv_mj.model import load

    assert f.read_text() == mjcf.generate(load())  # the generated MJCF, written whole


@pytest.mark.parametrize("target", ["models/suv_idle.toml", "README.md"])
def test_1_export_mjcf_refuses_the_model_source_and_the_readme(work, capsys, target):
    path = ROOT / target
    refused(capsys, ["export-mjcf", "--out", path], "--out")
    refused(capsys, ["export-mjcf", "--out", path, "--force"], "--out")


def test_1_export_mjcf_never_replaces_a_symlink_or_a_special_file(work, capsys):
    target = work / "target.xml"
    target.write_text("<kept/>")
    link = work / "link.xml"
    link.symlink_to(target)
    refused(capsys, ["export-mjcf", "--out", link, "--force"], "--out", "symbolic link")
    fifo = work / "pipe.xml"
    os.mkfifo(fifo)
    refused(capsys, ["export-mjcf", "--out", fifo, "--force"], "--out", "not a regular file")
    refused(capsys, ["export-mjcf", "--out", "/dev/null", "--force"], "--out", "/dev")
    refused(capsys, ["export-mjcf", "--out", work / "new.toml"], "--out", ".toml")


# ------------------------------------------------------------------------- 2. reproduce and reports/
@pytest.mark.parametrize("extra,needle", [
    (["--set", "radiator.mass=12 kg"], "--set"),
    (["--scale", "radiator.mass=1.1"], "--set/--scale"),
    (["--quick"], "--quick"),
    (["--out", "elsewhere"], "--out"),
    (["--model", "other.toml"], "--model"),
])
def test_2_update_is_refused_with_anything_but_the_full_shipped_rendering(work, capsys, extra, needle):
    if "other.toml" in extra:
        (work / "other.toml").write_text(SHIPPED)
    refused(capsys, ["reproduce", "--update", *extra], "--update", needle)


# reproduce's default run folder: tests/test_report.py::test_reproduce_writes_a_run_folder_by_default (it shares
# the report that file renders once)


def test_2_reproduce_out_into_reports_is_refused(work, capsys):
    refused(capsys, ["reproduce", "--quick", "--out", ROOT / "reports" / "quick"], "--out", "reports/")
    refused(capsys, ["reproduce", "--quick", "--readme", ROOT / "README.md", "--set", "radiator.mass=12 kg"],
            "--readme")


# ------------------------------------------------------------------------- 3. source, .git, models/
@pytest.mark.parametrize("argv", [
    ["idle", "--no-record"], ["frf"], ["whatif", "--set", "radiator.mass=12 kg"], ["study", "added-mass"],
    ["calibrate", "--dry-run"], ["reproduce", "--quick"],
])
@pytest.mark.parametrize("place,needle", [
    ("suv_mj/newrun", "package source"), (".git/newrun", ".git"), ("models/newrun", "models/"),
    ("reports/newrun", "reports/"),
])
def test_3_no_command_writes_into_the_source_git_or_models(work, capsys, monkeypatch, argv, place, needle):
    no_work(monkeypatch)
    refused(capsys, [*argv, "--out", ROOT / place], "--out", needle)
    refused(capsys, [*argv, "--out", work / ".git" / "x"], "--out", ".git")


# ------------------------------------------------------------------------- every command, an existing file
EVERY_OUT_COMMAND = [
    ["idle", "--no-record"], ["frf"], ["calibrate", "--dry-run"], ["reproduce", "--quick"],
    ["whatif", "--set", "radiator.mass=12 kg"], ["whatif", "--cases", "CASES"], ["export-mjcf"],
    *[["study", s] for s in ("added-mass", "parametric", "doe", "sensitivity", "optimize", "paths")],
]


@pytest.mark.parametrize("argv", EVERY_OUT_COMMAND, ids=lambda a: " ".join(a[:2]))
def test_every_command_refuses_an_existing_file_as_out(work, capsys, monkeypatch, argv):
    cases = work / "cases.toml"
    cases.write_text('[[case]]\nname = "heavy"\nset = { "radiator.mass" = "12 kg" }\n')
    mine = work / "mine.dat"
    mine.write_bytes(b"precious\x00data")
    no_work(monkeypatch)
    refused(capsys, [str(cases) if a == "CASES" else a for a in argv] + ["--out", mine], "--out", str(mine))
    assert mine.read_bytes() == b"precious\x00data"


# ------------------------------------------------------------------------- 4. angular frequencies
def test_4_rad_per_s_is_converted_as_cycles(model):
    m = model.with_overrides([parse_override("set", "excitation.frequency=174 rad/s")])
    assert m.excitation.frequency == pytest.approx(174.0 / (2 * math.pi), rel=1e-12)  # 27.69 Hz, not 174
    m = model.with_overrides([parse_override("set", "excitation.frequency=30 cycle/s")])
    assert m.excitation.frequency == pytest.approx(30.0, rel=1e-12)
    m = model.with_overrides([parse_override("set", "excitation.frequency=0.0277 kHz")])
    assert m.excitation.frequency == pytest.approx(27.7, rel=1e-12)


@pytest.mark.parametrize("text", ["850 rpm", "830 revolutions_per_minute"])
def test_4_rpm_is_refused_as_an_engine_speed(work, capsys, text):
    err = refused(capsys, ["modes", "--set", f"excitation.frequency={text}"], "excitation.frequency", "engine speed",
                  "--rpm")
    assert "excitation.engine_speed" in err
    p = variant(work, 'frequency = { value = "27.7 Hz"', f'frequency = {{ value = "{text}"')
    refused(capsys, ["modes", "--model", p], "excitation.frequency", "engine speed")


# ------------------------------------------------------------------------- 5. the dB reference printed
def test_5_level_printed_with_the_reference_in_use(work, capsys):
    assert cli.main(["idle", "--no-record", "--set", "seat.level_reference=1 m/s^2"]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert "dB rms re 1 m/s^2" in line and "m/s^2 peak" in line and "um/s^2" not in line
    level = float(line.split(":")[1].split("dB")[0])
    # The same acceleration re 1 µm/s² is 120 dB higher: 20·log10(1 / 1e-6).
    assert level + 120.0 == pytest.approx(linear.seat_level(load())[0], abs=0.05)


# ------------------------------------------------------------------------- 6. Sobol sample size
@pytest.mark.parametrize("n", [3, 32, 100])
def test_6_sobol_sample_too_small_or_not_a_power_of_two(work, capsys, monkeypatch, n):
    no_work(monkeypatch)
    refused(capsys, ["study", "sensitivity", "--sobol-n", n], "--sobol-n", "power of two", "64")


# ------------------------------------------------------------------------- 7. an empty calibration
def test_7_calibration_file_without_parameters(work, capsys, monkeypatch):
    no_work(monkeypatch)
    refused(capsys, ["calibrate", "--calibration", DEFAULT_MODEL_PATH, "--dry-run"], "--calibration", "nothing to calibrate")


# ------------------------------------------------------------------------- 8. seat on ground / far from its body
def test_8_seat_on_ground_and_seat_far_from_its_body(work, capsys):
    refused(capsys, ["idle", "--no-record", "--set", "seat.body=ground"], "seat.body", "'ground'")
    refused(capsys, ["idle", "--no-record", "--set", "seat.body=rear_floor"], "seat.point", "rear_floor")
    assert not (work / "runs").exists()


# ------------------------------------------------------------------------- 9. unknown names
@pytest.mark.parametrize("key,value", [
    ("seat.body", "cabin"), ("radiator.bushing.body_a", "frontfloor"), ("radiator.bushing.kind", "spring"),
    ("solver.integrator", "rk4"), ("solver.integrator", "RK4 "),
])
def test_9_unknown_names_in_set_model_file_and_cases(work, capsys, key, value):
    if value.strip() == value:  # --set strips its value, as it does for every key: "RK4 " is RK4 there
        refused(capsys, ["modes", "--set", f"{key}={value}"], key, repr(value))
    bushing = 'kind = "bushing"\nbody_a = "front_floor"\nbody_b = "radiator"'
    snippet, shipped = {"seat.body": ('body = "middle_floor"', "middle_floor"),
                        "radiator.bushing.body_a": (bushing, "front_floor"),
                        "radiator.bushing.kind": (bushing, "bushing"),
                        "solver.integrator": ('integrator = "RK4"', "RK4")}[key]
    leaf = key.rsplit(".", 1)[1]
    new = snippet.replace(f'{leaf} = "{shipped}"', f'{leaf} = "{value}"')
    assert new != snippet
    refused(capsys, ["modes", "--model", variant(work, snippet, new)], key)
    if value.strip() == value:  # a cases file's values are --set values
        cases = work / "cases.toml"
        cases.write_text(f'[[case]]\nname = "typo"\nset = {{ "{key}" = "{value}" }}\n')
        refused(capsys, ["whatif", "--cases", cases], "typo", key)


# ------------------------------------------------------------------------- 10. an --out that cannot be written
def test_10_unwritable_out_is_refused_before_any_work(work, capsys, monkeypatch):
    no_work(monkeypatch)
    f = work / "FILE"
    f.write_text("x")
    cases = work / "cases.toml"
    cases.write_text('[[case]]\nname = "heavy"\nset = { "radiator.mass" = "12 kg" }\n')
    for argv in (["idle", "--no-record"], ["frf"], ["whatif", "--cases", cases]):
        refused(capsys, [*argv, "--out", f / "sub"], "--out", "is a file, not a folder")
        refused(capsys, [*argv, "--out", "/proc/self/newrun"], "--out", "/proc")
        refused(capsys, [*argv, "--out", work / ("n" * 300)], "--out", "longer than")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_10_read_only_parent(work, capsys, monkeypatch):
    ro = work / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        no_work(monkeypatch)
        refused(capsys, ["idle", "--no-record", "--out", ro / "run"], "--out", "cannot write")
    finally:
        ro.chmod(0o755)


def test_10_read_only_parent_as_seen_by_the_probe(work, capsys, monkeypatch):
    """As root no folder is read-only; the write probe is what decides, so make it fail."""
    import tempfile

    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")

    no_work(monkeypatch)
    monkeypatch.setattr(tempfile, "mkdtemp", denied)
    refused(capsys, ["idle", "--no-record", "--out", work / "run"], "--out", "cannot write", "Permission denied")


# ------------------------------------------------------------------------- 11. cases that change the drive
def test_11_cases_file_may_change_the_excitation_frequency(work, capsys, model):
    cases = work / "cases.toml"
    cases.write_text('[[case]]\nname = "f28"\nset = { "excitation.frequency" = "28 Hz" }\n'
                     '[[case]]\nname = "heavy"\nset = { "radiator.mass" = "12 kg" }\n')
    assert cli.main(["whatif", "--cases", str(cases), "--time-domain", "--json", "--out", str(work / "batch")]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    by = {c["name"]: c for c in out["cases"]}
    for name, o in (("f28", "excitation.frequency=28 Hz"), ("heavy", "radiator.mass=12 kg")):
        fd = linear.seat_level(model.with_overrides([parse_override("set", o)]))[0]
        assert by[name]["frequency_domain_db"] == pytest.approx(fd, abs=1e-6)
        assert by[name]["time_domain_db"] == pytest.approx(fd, abs=0.1)  # each case at its own frequency
    assert by["f28"]["frequency_hz"] == pytest.approx(28.0)


def test_11_run_time_failure_names_the_case_and_row(work, capsys):
    cases = work / "cases.toml"
    cases.write_text('[[case]]\nname = "ok"\nscale = { "radiator.mass" = 1.1 }\n'
                     '[[case]]\nname = "coarse"\nset = { "solver.integrator" = "Euler", "solver.steps_per_period" = "8" }\n'
                     'scale = { "powertrain.roll_mount.stiffness" = 60.0 }\n')
    refused(capsys, ["whatif", "--cases", cases, "--out", work / "b"], "case 'coarse' (row 2)", "steps_per_period")


# ------------------------------------------------------------------------- 12. non-UTF-8 file names
def test_12_file_name_with_a_non_utf8_byte(work, capsys):
    name = os.fsdecode(b"model-\xff.toml")
    (work / name).write_text(SHIPPED)
    out = work / "run"
    assert cli.main(["idle", "--no-record", "--model", str(work / name), "--out", str(out)]) == 0
    assert "model-\\xff.toml" in (out / "model.xml").read_text()
    capsys.readouterr()
    refused(capsys, ["idle", "--no-record", "--out", work / os.fsdecode(b"run-\xfe")], "--out", "UTF-8")


# ------------------------------------------------------------------------- 13. unit slips named by their key
@pytest.mark.parametrize("old,new,key", [
    ('mass = { value = "11.5 kg"', 'mass = { value = "11.5 g"', "radiator.mass"),
    ('inertia = { value = [0.57, 0.33, 0.52, 0.0, 0.0, 0.0], unit = "kg*m^2"',
     'inertia = { value = [0.57, 0.33, 0.52, 0.0, 0.0, 0.0], unit = "g*mm^2"', "radiator.inertia"),
    ('stiffness = { value = "53.3 N/mm"', 'stiffness = { value = "53.3 kN/mm"', "radiator.bushing.stiffness"),
])
def test_13_unit_slip_names_the_part_not_the_time_step(work, capsys, old, new, key):
    err = refused(capsys, ["idle", "--no-record", "--model", variant(work, old, new)], key, "Hz")
    assert "steps_per_period" not in err


def test_13_part_frequencies_of_the_shipped_model_are_plausible(model):
    from suv_mj.model import PART_FREQUENCY_BAND, part_frequencies

    freqs = part_frequencies(model.bodies, model.connectors, model.joints)
    # Independent closed form for one part: the intercooler in bounce, √(Σk/m)/2π over its vertical springs.
    ic = model.bodies["intercooler"]
    k = sum(c.stiffness * float(np.sum(c.directions[:, 2] ** 2)) for c in model.connectors
            if "intercooler" in (c.body_a, c.body_b))
    assert freqs["intercooler"]["z"] == pytest.approx(math.sqrt(k / ic.mass) / (2 * math.pi))
    assert all(PART_FREQUENCY_BAND[0] <= f <= PART_FREQUENCY_BAND[1] for v in freqs.values() for f in v.values())


# ------------------------------------------------------------------------- 14. divergence advice
def test_14_divergence_advice_does_not_offer_the_integrator_in_use(model):
    from suv_mj.dynamics import mjcf

    for integrator in ("RK4", "Euler"):
        m = model.with_overrides([Override("set", "solver.integrator", integrator),
                                  Override("set", "solver.steps_per_period", 8),
                                  Override("scale", "powertrain.roll_mount.stiffness", 60.0)])
        with pytest.raises(simulate.DivergedError) as err:
            simulate.harmonic_run(m, mjcf.compile_model(m), 17.2)
        assert ("use RK4" in str(err.value)) == (integrator != "RK4"), str(err.value)


# ------------------------------------------------------------------------- 15. [decisions]
def test_15_unknown_decision_is_refused(work, capsys):
    p = variant(work, "[decisions]\n", '[decisions]\nseat_colour = "red"\n')
    refused(capsys, ["modes", "--model", p], "decisions.seat_colour", "unknown key")


# ------------------------------------------------------------------------- 16. a study that is running
def test_16_second_run_of_a_running_study_is_refused(work, capsys, monkeypatch):
    target = work / "study"
    no_work(monkeypatch)
    with held_elsewhere(target) as pid:
        refused(capsys, ["study", "added-mass", "--out", target], "--out", "is running", str(pid))
        refused(capsys, ["study", "added-mass", "--out", target, "--resume"], "is running")
    assert not (work / ".study.lock").exists() and not (work / ".study.store").exists()


# ------------------------------------------------------------------------- 17. endless or huge model files
def test_17_device_fifo_and_huge_model_files(work, capsys):
    refused(capsys, ["modes", "--model", "/dev/zero"], "/dev/zero", "regular file")
    fifo = work / "fifo.toml"
    os.mkfifo(fifo)
    refused(capsys, ["modes", "--model", fifo], "fifo.toml", "FIFO")  # returns at once: never opened
    big = work / "big.toml"
    big.write_text(SHIPPED + "#" * (io.MAX_INPUT_BYTES + 1))
    refused(capsys, ["modes", "--model", big], "big.toml", str(io.MAX_INPUT_BYTES))
    refused(capsys, ["calibrate", "--calibration", fifo, "--dry-run"], "fifo.toml")
    refused(capsys, ["whatif", "--cases", "/dev/zero"], "/dev/zero")


# ------------------------------------------------------------------------- 18. cost of a run
def test_18_too_many_steps_per_period_is_refused_with_the_limit(work, capsys):
    from suv_mj.model import MAX_TIME_STEPS

    err = refused(capsys, ["idle", "--no-record", "--set", "solver.steps_per_period=100000"],
                  "solver.steps_per_period", f"{MAX_TIME_STEPS:.0e}", f"{3 * 28 * 100000:.3g}")  # 3 windows of 28 periods
    assert "at least" in err


# ------------------------------------------------------------------------- 19. viewer port
def test_19_view_refuses_a_taken_port_and_replaces_a_taken_default(work, capsys, monkeypatch):
    from suv_mj.recording import record

    rrd = work / "recording.rrd"
    rrd.write_bytes(b"RRF2" + b"\0" * 64)
    monkeypatch.setattr(record, "find_recording", lambda p: rrd)
    calls = []
    monkeypatch.setattr(record, "open_viewer", lambda p, web=False, extra_args=(): calls.append(extra_args) or 0)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        refused(capsys, ["view", rrd, "--port", port], "--port", str(port), "taken")
        refused(capsys, ["view", rrd, "--web", "--web-port", port], "--web-port", "taken")
        assert calls == []
        from suv_mj.util import ports

        monkeypatch.setattr(ports, "port_is_free", lambda p, host="127.0.0.1": p != 9876 and p != port)
        assert cli.main(["view", str(rrd)]) == 0
    chosen = int(calls[0][1])
    assert calls[0][0] == "--port" and chosen not in (9876, port)


# ------------------------------------------------------------------------- 20. self-contained errata
def test_20_errata_are_documented_in_the_repository():
    doc = (ROOT / "docs" / "errata.md").read_text(encoding="utf-8")
    for n in range(1, 9):
        assert f"### Erratum {n} " in doc, n
    cited = {int(x) for x in __import__("re").findall(r"erratum[: ](\d)", SHIPPED)}
    assert cited and cited <= set(range(1, 9))
    for key in load().decisions:
        assert f"`{key}`" in doc, key
    for path in [ROOT / "README.md", DEFAULT_MODEL_PATH, ROOT / "reports" / "REPRODUCTION.md",
                 ROOT / "docs" / "errata.md", *sorted((ROOT / "suv_mj").rglob("*.py"))]:
        text = path.read_text(encoding="utf-8")
        for bad in ("shared/", "PAPER.md", "DESIGN.md"):
            assert bad not in text, (path, bad)


# ------------------------------------------------------------------------- output-path unit checks
def test_check_output_path_accepts_new_and_empty_folders(tmp_path):
    assert io.check_output_path(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    (tmp_path / "empty").mkdir()
    assert io.check_output_path(tmp_path / "empty") == tmp_path / "empty"
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(io.OutputPathError, match="--out .*not empty"):
        io.check_output_path(tmp_path / "full")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "full"]  # the probe left nothing


def test_model_error_for_a_bad_name_is_one_line():
    with pytest.raises(ModelError, match="seat.body: 'cabin' is not one of"):
        loads(SHIPPED.replace('body = "middle_floor"', 'body = "cabin"', 1), "m.toml")


def test_1_calibrate_never_replaces_a_symlinked_model_file(work, capsys, monkeypatch):
    """The sibling of item 1: calibrate rewrites its model file (its job), but never through a symlink."""
    real = work / "real.toml"
    real.write_text(SHIPPED)
    link = work / "link.toml"
    link.symlink_to(real)
    no_work(monkeypatch)
    from suv_mj.calibration import calibrate

    monkeypatch.setattr(calibrate, "calibrate", lambda *a, **k: (_ for _ in ()).throw(AssertionError("fitted")))
    refused(capsys, ["calibrate", "--model", link, "--out", work / "cal"], "--model", "symbolic link")
    assert link.is_symlink() and real.read_text() == SHIPPED


def test_2_readme_through_a_symlink_is_refused(work, capsys):
    real = work / "README.md"
    real.write_text((ROOT / "README.md").read_text(encoding="utf-8"), encoding="utf-8")
    link = work / "LINK.md"
    link.symlink_to(real)
    refused(capsys, ["reproduce", "--quick", "--readme", link, "--out", work / "rep"], "--readme", "symbolic link")


@pytest.mark.parametrize("argv,needle", [
    (["calibrate", "--dry-run", "--starts", "0"], "--starts"),
    (["calibrate", "--dry-run", "--max-evals", "0"], "--max-evals"),
    (["study", "sensitivity", "--seed", "-1"], "--seed"),
    (["study", "optimize", "--seed", str(2**32)], "--seed"),
    (["study", "parametric", "--points", "100000000"], "--points"),
])
def test_siblings_numeric_options_are_refused_before_any_work(work, capsys, monkeypatch, argv, needle):
    no_work(monkeypatch)
    refused(capsys, [*argv, "--out", work / "run"], needle)


def test_11_a_case_with_an_unstable_time_step_is_refused_before_the_baseline_runs(work, capsys, monkeypatch):
    cases = work / "cases.toml"
    cases.write_text('[[case]]\nname = "coarse"\nset = { "solver.integrator" = "Euler", "solver.steps_per_period" = "8" }\n'
                     'scale = { "powertrain.roll_mount.stiffness" = 60.0 }\n')
    monkeypatch.setattr(simulate, "idle", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    refused(capsys, ["whatif", "--cases", cases, "--out", work / "b"], "case 'coarse' (row 1)", "use at least")


def test_the_tree_digest_sees_every_change_but_bytecode(tmp_path):
    """What every refusal here is checked with: a rewrite of the same size and mtime, a new, removed or retargeted
    link, a FIFO are each a change; bytecode caches (written by imports) are not; a linked folder is not entered."""
    (tmp_path / "pkg" / "__pycache__").mkdir(parents=True)
    (tmp_path / "pkg" / "mod.py").write_text("a = 1\n")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "f.txt").write_text("x")
    (tmp_path / "link").symlink_to(tmp_path / "out")
    before = _tree(tmp_path)
    assert before[str(tmp_path / "link")] == f"-> {tmp_path / 'out'}" and str(tmp_path / "link" / "f.txt") not in before
    (tmp_path / "pkg" / "__pycache__" / "mod.cpython-311.pyc").write_bytes(b"\x00")
    (tmp_path / "pkg" / "stale.pyc").write_bytes(b"\x00")
    assert _tree(tmp_path) == before
    st = (tmp_path / "pkg" / "mod.py").stat()
    (tmp_path / "pkg" / "mod.py").write_text("a = 2\n")
    os.utime(tmp_path / "pkg" / "mod.py", ns=(st.st_atime_ns, st.st_mtime_ns))  # same size, same mtime
    assert _tree(tmp_path) != before
    before = _tree(tmp_path)
    (tmp_path / "link").unlink()
    (tmp_path / "link").symlink_to(tmp_path / "pkg")
    assert _tree(tmp_path) != before
    before = _tree(tmp_path)
    os.mkfifo(tmp_path / "out" / "pipe")
    after = _tree(tmp_path)
    assert after != before and after[str(tmp_path / "out" / "pipe")] == "special"
    f = str(tmp_path / "out" / "f.txt")
    assert _tree(tmp_path / "missing") == {} and _tree(Path(f)) == {f: before[f]}
