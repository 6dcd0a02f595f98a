"""Issue 20: calibration files are validated completely before the fit; options that cannot go together are refused.

Every bad file or option combination exits 2 with one stderr line naming the option or file and the key, before
the fit starts (the fit is made to fail loudly), with nothing written anywhere.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import refused
from suv_mj.calibration import fit
from suv_mj.model import DEFAULT_MODEL_PATH

FULL = DEFAULT_MODEL_PATH.with_name("calibration.toml").read_text()
HEAD, _PARAMS = FULL.split("\n[[parameter]]", 1)
#: Two fitted parameters of the shipped file: a small calibration to spoil one key at a time.
TWO = "".join("\n[[parameter]]" + p for p in ("\n" + _PARAMS).split("\n[[parameter]]")
              if 'name = "roll_mount.z"' in p or 'name = "c2.x"' in p)
GOOD = HEAD.replace("starts = 4", "starts = 1") + TWO


@pytest.fixture
def work(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)

    def boom(*a, **k):
        raise AssertionError("the fit started before the input was refused")

    monkeypatch.setattr(fit, "least_squares_fit", boom)
    return tmp_path


def _file(work, text: str) -> Path:
    p = work / "c.toml"
    p.write_text(text)
    return p


def _swap(old: str, new: str, text: str = GOOD) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


BAD_FILES = {
    "unknown table": (GOOD + "\n[extra]\nx = 1\n", "extra: unknown table"),
    "key not in the model": (_swap('key = "powertrain.roll_mount.points"', 'key = "powertrain.roll_mount.pointz"'),
                             "parameter[0] (roll_mount.z).key", "not a key of the model"),
    "parameter given twice": (GOOD + "\n[[parameter]]" + TWO.split("\n[[parameter]]")[1],
                              "parameter[2] (roll_mount.z).name: given twice"),
    "same element under another name": (GOOD + "\n[[parameter]]" + TWO.split("\n[[parameter]]")[1].replace(
        'name = "roll_mount.z"', 'name = "rod.height"'), "(rod.height).targets", "set by parameter 'roll_mount.z' too"),
    "same element in schema 1's spelling": (GOOD + "\n[[parameter]]" + TWO.split("\n[[parameter]]")[2].replace(
        'name = "c2.x"', 'name = "c2.length"').replace('"joints.c2.point"', '"floor_joints.c2.point"'),
        "(c2.length).targets", "joints.c2.point[0] is set by parameter 'c2.x' too"),
    "starts = 0": (_swap("starts = 1", "starts = 0"), "settings.starts", "between 1 and 1000"),
    "negative tolerance": (_swap("table3_tolerance = 0.02", "table3_tolerance = -0.02"), "settings.table3_tolerance",
                           "above 0"),
    "a tolerance in per cent": (_swap("table5_tolerance = 0.03", "table5_tolerance = 3"), "settings.table5_tolerance",
                                "a fraction"),
    "claim_weight = nan": (_swap("claim_weight = 3.0", "claim_weight = nan"), "settings.claim_weight", "not finite"),
    "claim_weight = inf": (_swap("claim_weight = 3.0", "claim_weight = inf"), "settings.claim_weight", "not finite"),
    "missing [settings]": (TWO, "[settings]: missing"),
    "settings not a table": ("settings = 3\n" + TWO, "settings: must be a table"),
    "missing setting": (_swap("seed = 1\n", ""), "settings.seed: missing"),
    "unknown setting": (_swap("seed = 1\n", "seed = 1\nsedd = 2\n"), "settings.sedd: unknown key"),
    "target index out of range": (_swap("targets = [[0, 2]]", "targets = [[0, 7]]"),
                                  "(roll_mount.z).targets", "does not pick one number"),
    "target too shallow": (_swap("targets = [[0, 2]]", "targets = [[0]]"), "(roll_mount.z).targets"),
    "target not a list of lists": (_swap("targets = [[0, 2]]", "targets = [0, 2]"), "(roll_mount.z).targets"),
    "negative index": (_swap("targets = [[0, 2]]", "targets = [[0, -1]]"), "(roll_mount.z).targets"),
    "bounds exclude the prior": (_swap("prior = 0.30\nbounds = [0.20, 0.50]", "prior = 0.60\nbounds = [0.20, 0.50]"),
                                 "(roll_mount.z).prior", "not inside the bounds"),
    "bounds reversed": (_swap("bounds = [0.20, 0.50]", "bounds = [0.50, 0.20]"), "(roll_mount.z).bounds"),
    "prior a string": (_swap("prior = 0.30", 'prior = "0.30"'), "(roll_mount.z).prior", "not a string"),
    "starts a float": (_swap("starts = 1", "starts = 1.5"), "settings.starts", "an integer"),
    "starts a boolean": (_swap("starts = 1", "starts = true"), "settings.starts", "a boolean"),
    "seed negative": (_swap("seed = 1", "seed = -1"), "settings.seed"),
    "max_evals huge": (_swap("max_evals = 80", "max_evals = 1000000000"), "settings.max_evals"),
    "fit a string": (_swap('unit = "m"\nreason = "cross member height', 'unit = "m"\nfit = "yes"\nreason = "cross member height'),
                     "(roll_mount.z).fit"),
    "unknown parameter key": (_swap("prior = 0.30", "prior = 0.30\nprio = 0.3"), "(roll_mount.z).prio: unknown key"),
    "missing parameter key": (_swap('reason = "cross member height, below the crank centre"\n', ""),
                              "(roll_mount.z).reason: missing"),
    "unknown kind": (_swap('kind = "component"', 'kind = "spring"'), "(roll_mount.z).kind", "unknown kind"),
    "a tilt in metres": (_swap('kind = "component"\ntargets = [[0, 2]]', 'kind = "tilt_xz"\ntargets = [[0]]'),
                         "(roll_mount.z).unit", "'deg'"),
    "sign 2": (_swap("prior = 0.30", "sign = 2.0\nprior = 0.30"), "(roll_mount.z).sign"),
    "unknown mode excluded": (_swap('exclude = ["floor.bounce", "floor.pitch"]', 'exclude = ["floor.bouncy"]'),
                              "settings.exclude", "not a mode id"),
    "parameter not a table": ("parameter = 3\n" + HEAD, "parameter: must be"),
    "empty file": ("", "no [[parameter]] tables"),
    "malformed TOML": (GOOD + "\n[[parameter\n", "malformed TOML"),
    "a model file": (DEFAULT_MODEL_PATH.read_text(), "no [[parameter]] tables", "nothing to calibrate"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_a_bad_calibration_file_is_refused_before_the_fit(work, capsys, case):
    text, *needles = BAD_FILES[case]
    path = _file(work, text)
    refused(capsys, ["calibrate", "--calibration", path, "--dry-run", "--out", work / "run"], "--calibration",
            "c.toml", *needles)


def test_an_exclusion_needs_its_reason(work, capsys):
    text = "\n".join(line for line in GOOD.splitlines() if not line.startswith("exclude_reason")) + "\n"
    refused(capsys, ["calibrate", "--calibration", _file(work, text), "--dry-run"], "settings.exclude_reason: missing")


def test_a_parameter_that_moves_nothing_is_refused(work, capsys):
    """The seat point moves no natural frequency; without the claim's weight it moves no target at all."""
    seat = '''
[[parameter]]
name = "seat.x"
key = "seat.point"
kind = "component"
targets = [[0]]
prior = -0.75
bounds = [-1.05, -0.50]
unit = "m"
reason = "driver-seat floor point"
'''
    text = _swap("claim_weight = 3.0", "claim_weight = 0.0") + seat
    refused(capsys, ["calibrate", "--calibration", _file(work, text), "--dry-run"], "(seat.x)", "changes no target")


def test_a_fitted_key_the_rewrite_cannot_write_back_is_refused(work, capsys, tmp_path):
    """A fitted damping (a value with its unit in kg/s) could not be written back into the model file: refused
    before the fit, not after it."""
    model = tmp_path / "m.toml"
    model.write_text(DEFAULT_MODEL_PATH.read_text())
    damping = '''
[[parameter]]
name = "front.damping"
key = "suspension.front.damping"
kind = "component"
targets = [[]]
prior = 1500.0
bounds = [800.0, 3000.0]
unit = "kg/s"
reason = "shock absorber"
'''
    refused(capsys, ["calibrate", "--model", model, "--calibration", _file(work, GOOD + damping), "--out", work / "run"],
            "(front.damping).key", "to rewrite")


@pytest.mark.parametrize("argv,needles", [
    (["--pareto", "--uncertainty", "5"], ("--uncertainty and --pareto",)),
    (["--uncertainty", "5", "--starts", "2"], ("--uncertainty and --starts",)),
    (["--uncertainty", "5", "--dry-run"], ("--uncertainty and --dry-run",)),
    (["--uncertainty", "5", "--max-evals", "3"], ("--uncertainty and --max-evals",)),
    (["--uncertainty", "5", "--no-feasibility"], ("--uncertainty and --no-feasibility",)),
    (["--pareto", "--starts", "2"], ("--pareto and --starts",)),
    (["--pareto", "--no-feasibility"], ("--pareto and --no-feasibility",)),
    (["--resume"], ("--resume needs --out",)),
    (["--uncertainty", "0"], ("--uncertainty 0",)),
    (["--uncertainty", "5", "--workers", "2"], ("--uncertainty and --workers",)),
    (["--workers", "0"], ("--workers 0",)),
    (["--workers", "100000"], ("--workers 100000", "the CPUs this process may use")),
])
def test_options_that_cannot_go_together_are_refused(work, capsys, argv, needles):
    refused(capsys, ["calibrate", *argv], *needles)


@pytest.mark.parametrize("pareto", [False, True])
def test_resume_of_a_folder_never_started_is_refused(work, capsys, pareto):
    extra = ["--pareto"] if pareto else []
    refused(capsys, ["calibrate", "--dry-run", "--resume", "--out", work / "never", *extra], "--resume",
            "nothing to resume")


def test_resume_with_other_options_than_the_interrupted_run_is_refused(work, capsys):
    staging = work / ".run.store"
    staging.mkdir()
    (staging / "command").write_text("calibrate\n")
    refused(capsys, ["calibrate", "--dry-run", "--resume", "--pareto", "--out", work / "run"], "--resume",
            "the interrupted run", "`calibrate`")
