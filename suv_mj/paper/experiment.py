"""The paper's own modal test (Table 3's experiment column) as a test to update against: the variables chosen
physically, the update run, and its section of the reproduction report.

The measured frequencies ship as ``models/tests/paper_table3_experiment.toml``; :data:`SETUP` and
:data:`VARIABLES` are the choice of what may move and within which bounds, each with its reason; :func:`run`
is ``suv-mj update`` with them (:func:`command` prints that command line), with Table 4's ratios as the paper's
optimum to re-predict; :func:`report_section` renders the result for ``reports/REPRODUCTION.md``.
"""

from __future__ import annotations


from ..model import DEFAULT_MODEL_PATH, Model
from ..util.numbers import MINUS, fixed, signed

__all__ = ["SETUP", "TEST_FILE", "VARIABLES", "command", "report_section", "run"]

#: The test file, relative to the repository.
TEST_FILE = "models/tests/paper_table3_experiment.toml"

_TYRES = ("Table 3's floor bounce and pitch lie {bounce} and {pitch} times above the model's on its suspension; "
          "only a support several times stiffer puts them there. A vehicle tested with its suspension blocked "
          "stands on its tyres alone, and a tyre's vertical rate (assumed 150-350 N/mm for an SUV tyre) is up to "
          "12 times Table 2's suspension and tyre in series (28.9/31.6 N/mm). Fitted as the test's set-up, then "
          "put back: in service the car stands on its suspension.")
_MOUNTS = ("Table 2 measured the mounts at 27.7 Hz; the powertrain modes lie at 5-20 Hz, where an elastomer mount "
           "is softer (its stiffness rises with frequency, a hydraulic mount's by a factor of 2 or more over this "
           "range): LO 0.4. HI 1.2: the stiffening of rubber at a hammer's small amplitude.")
_BUSHINGS = ("Measured at 27.7 Hz, their modes at 20-30 Hz: Table 4's box for a stiffness (0.5-2).")
_JOINTS = ("Table 2's joint stiffnesses come from an FE model loaded at two points (eq. 4): a ±30 % band for that "
           "idealisation. The test has one bending and one torsion mode, so one joint each: C1's bending and C2's "
           "torsion, the joints that carry most of each mode's strain energy.")

#: (key, LO, HI, reason): the variables of the test's set-up (fitted, then put back to the prior).
SETUP = (("suspension.front.stiffness", 1.0, 12.0, _TYRES), ("suspension.rear.stiffness", 1.0, 12.0, _TYRES))
#: (key, LO, HI, reason): the vehicle's variables.
VARIABLES = (
    ("powertrain.engine_mount.stiffness", 0.4, 1.2, _MOUNTS),
    ("powertrain.transmission_mount.stiffness", 0.4, 1.2, _MOUNTS),
    ("powertrain.roll_mount.stiffness", 0.4, 1.2, _MOUNTS),
    ("radiator.bushing.stiffness", 0.5, 2.0, _BUSHINGS),
    ("intercooler.bushing.stiffness", 0.5, 2.0, _BUSHINGS),
    ("joints.c1.ry.stiffness", 0.7, 1.3, _JOINTS),
    ("joints.c2.rx.stiffness", 0.7, 1.3, _JOINTS),
)
_LEFT_ALONE = ("Not varied: the masses (powertrain, radiator and intercooler weighed, the floor from CAD: Table 1), "
               "the geometry (calibrated to Table 3's simulation column) and the dampings (the frequencies hardly "
               "depend on them).")


def _spec(key: str, lo: float, hi: float) -> str:
    return f"{key}:{lo:g}:{hi:g}"


def command() -> str:
    """The ``suv-mj update`` command line that :func:`run` is."""
    parts = [f"uv run suv-mj update {TEST_FILE}"]
    parts += [f"--setup {_spec(k, lo, hi)}" for k, lo, hi, _ in SETUP]
    parts += [f"--vars {_spec(k, lo, hi)}" for k, lo, hi, _ in VARIABLES]
    return " ".join(parts)


def run(model: Model, *, progress=None):
    """``suv-mj update`` of ``model`` against the paper's test with :data:`SETUP` and :data:`VARIABLES`."""
    from ..analyses import modeid
    from ..calibration import update as up
    from ..calibration.read import read_test
    from ..dynamics import linear
    from ..dynamics.assembly import assemble
    from ..dynamics.parametric import ParametricSystem
    from .tables import TABLE4_RATIOS

    path = DEFAULT_MODEL_PATH.resolve().parent.parent / TEST_FILE
    sys_ = assemble(model)
    md = linear.modes(sys_)
    test = read_test(path, model, sys_, md, modeid.identify(model, sys_, md), label=TEST_FILE)
    space = up.variables(ParametricSystem.build(model, sys_), [_spec(k, lo, hi) for k, lo, hi, _ in VARIABLES],
                         [_spec(k, lo, hi) for k, lo, hi, _ in SETUP])
    return up.update(model, test, space, paper_ratios=TABLE4_RATIOS, progress=progress)


def _db(x: float) -> str:
    return signed(x, 2, MINUS)


def _suspects(suspects, minus: str) -> str:
    return "; ".join(f"`{x.key}` ×{fixed(x.ratio, 2)} ({fixed(100 * x.share, 0)} % of the misfit)" for x in suspects)


def _support_sentence(suspects, ratio) -> str:
    """What the ranking says of the test vehicle's support: computed from it, said only where it holds."""
    if not suspects:
        return ""
    top = suspects[0]
    if top.key.startswith("suspension.") and top.key.endswith(".stiffness") and top.ratio > 2:
        return (f" A suspension stiffness leads, at ×{fixed(top.ratio, 1)}, a factor no suspension has: the floor's "
                f"rigid modes lie {ratio['floor.bounce']} and {ratio['floor.pitch']} times above the model's, and "
                "only a support several times stiffer than the car's suspension puts them there. The prime suspect "
                "is the test vehicle's support (the suspension blocked, the car on its tyres), which the paper does "
                "not describe.")
    return f" `{top.key}` leads."


def report_section(model: Model) -> str:
    """Markdown for the reproduction report: the update of ``model`` against Table 3's experiment column, and the
    honest verdict on it (what the model would need, what an update within physical bounds reaches, what that does
    to the design claim)."""
    from ..calibration.predictions import NULL_DB
    from ..calibration.update_verdict import EXPLAINED_SIGMA, explaining_parameters
    from ..dynamics.assembly import assemble
    from ..dynamics.parametric import ParametricSystem
    from .claim import CLAIM_DB, claim

    res = run(model)
    v = res.verdict
    b = {p.test_name: p for p in res.before.pairs}
    ratio = {k: fixed(b[k].test_frequency_hz / b[k].model_frequency_hz, 1) for k in ("floor.bounce", "floor.pitch")}
    rows = []
    for key, lo, hi, why in SETUP + VARIABLES:
        text = why.format(bounce=ratio["floor.bounce"], pitch=ratio["floor.pitch"])
        seen = any(r[2] == text for r in rows)  # a reason shared by several variables is written once
        rows.append((f"`{key}`" + (" (test set-up)" if key in dict((s[0], s) for s in SETUP) else ""),
                     f"{lo:g}-{hi:g}", text if not seen else "as above"))
    sb = res.before.summary()
    before_suspects = explaining_parameters(ParametricSystem.build(model, assemble(model)), res.test, res.before)
    pb, pa = res.prediction_before, res.prediction_after
    c0, c1 = claim(model), claim(res.model)
    labels = res.variables()
    held = [k for k, x in labels.items() if x["identifiability"] == "not identified"]
    weak = [k for k, x in labels.items() if x["identifiability"] == "weakly identified"]
    bound = [k for k, x in labels.items() if x["identifiability"].startswith("driven")]

    def optimum(p) -> str:
        if p.optimum_is_null:
            return (f"a null of the seat response (its level below {NULL_DB:g} dB: the seat point on a node at "
                    "exactly the idle frequency, which no real seat and engine speed hold)")
        return f"{_db(p.optimum_delta_db)} dB"

    lines = [
        "## The paper's modal test: the model updated against Table 3's experiment column", "",
        "The paper's model misses its own impact-hammer test (Table 3, experiment column) by up to "
        f"{fixed(sb['frequency_error_max_percent'], 0)} %, and so does ours (frequencies below are |λ|/2π of the "
        "damped poles, what a test identifies: the table's `frequency = \"damped\"`, its default).", "",
        "### Which variables the model would need", "",
        "Ranked over every mass and stiffness of the model (not only those an engineer would choose), the share of "
        "the misfit before any update that changing each parameter alone would remove, with the factor it would "
        f"take: {_suspects(before_suspects, MINUS)}." + _support_sentence(before_suspects, ratio), "",
        "### What an update within physical bounds reaches", "",
        f"`suv-mj update` moves chosen stiffnesses within physical bounds (`{TEST_FILE}`, tolerance "
        f"{fixed(100 * res.test.frequency_tolerance, 1)} %, regularised toward the model file's values), the "
        "support as the test's set-up:", "",
        "```", command(), "```", "",
        "| variable | bounds (ratio) | why |", "|---|---|---|",
        *[f"| {a} | {lo_hi} | {why} |" for a, lo_hi, why in rows], "", _LEFT_ALONE, "",
        f"**Verdict: {v.headline().replace('-', MINUS)}.** Before the update the frequency error is rms "
        f"{fixed(sb['frequency_error_rms_percent'], 1)} %, largest {fixed(sb['frequency_error_max_percent'], 1)} %; "
        f"after it rms {fixed(v.rms_percent, 1)} %, largest {fixed(v.max_percent, 1)} % (the model as tested, on "
        f"its fitted support), against a test tolerance of {fixed(100 * res.test.frequency_tolerance, 1)} %: "
        f"the test is explained only where every mode lies within {EXPLAINED_SIGMA:g} sigma. The largest residuals "
        "left: " + ", ".join(f"`{n}` {signed(e, 1, MINUS)} % ({fixed(x, 1)} sigma)" for n, e, x in v.worst) + "."
        + (f" Driven to a bound: {', '.join(f'`{k}`' for k in bound)}." if bound else "")
        + (f" The parameters that could explain the rest, each alone: {_suspects(v.suspects, MINUS)}."
           if v.suspects else ""), "",
        res.correlation_table(MINUS), "", res.variables_table(), "",
        f"Not identified, held at the prior and written unchanged: {', '.join(f'`{k}`' for k in held) or 'none'} "
        "(the test cannot tell them from the variables they move with). Weakly identified: "
        f"{', '.join(f'`{k}`' for k in weak) or 'none'}"
        + (f": the misfit the variables cannot remove (s = {fixed(res.fit.residual_scale, 1)} times the tolerance) "
           "widens their intervals" if res.fit.residual_scale > 1 and weak else "")
        + (f". Identified: {', '.join(f'`{k}`' for k in res.fit.pinned)}." if res.fit.pinned
           else ". No variable is identified by this test."), "",
        res.identifiability_text(MINUS), "",
        "### What that does to the design claim", "",
        "Re-predicted on the updated model in service (the fitted mounts, bushings and joints; the suspension put "
        "back):", "", res.predictions_table(MINUS), "",
    ]
    if v.warnings:
        lines += ["The update's own warnings, which it prints first:", ""]
        lines += [f"- {w.replace('-', MINUS) if False else w}" for w in v.warnings]
        lines += [""]
    lines += [
        f"The paper's optimum (Table 4's ratios) changes the seat level by {_db(pb.paper_optimum_delta_db)} dB in "
        f"the model before the update and by {_db(pa.paper_optimum_delta_db)} dB after it (the paper claims "
        f"{_db(CLAIM_DB)} dB); the cabin-floor RMS by {_db(c0.floor_delta_db)} dB before and "
        f"{_db(c1.floor_delta_db)} dB after, and 5 cm seat moves shift the seat change by up to "
        f"{fixed(c0.seat_spread_db)} dB before and {fixed(c1.seat_spread_db)} dB after. Our optimum in Table 4's box: "
        f"{optimum(pb)} before, {optimum(pa)} after.",
    ]
    moved = pa.paper_optimum_delta_db - pb.paper_optimum_delta_db
    pinned = len(res.fit.pinned)
    lines += ["", f"So the consequence is this: the update {'explains' if v.explained else 'does not explain'} the "
              f"test ({pinned} of {len(res.fit.keys)} variables identified, the misfit {fixed(v.rms_percent, 1)} % "
              f"rms), and it moves the paper's optimum's effect by {_db(moved)} dB and the present seat level by "
              f"{_db(pa.seat_level_db - pb.seat_level_db)} dB."]
    if not v.explained and abs(moved) > 1.0:
        lines[-1] += (f" The paper's design claim ({_db(CLAIM_DB)} dB) rests on the model before the update, and "
                      "Table 3's experiment column can neither confirm nor refute it: a measurement of the seat level "
                      "with the paper's optimum fitted would decide it, and a modal test with mode shapes and its "
                      "support described would tell the variables apart.")
    return "\n".join(lines)
