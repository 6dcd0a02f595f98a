"""The reproduction report (issue 7): the paper's tables and figures regenerated beside ours, in one document.

:func:`build` runs the analyses and the studies on one model and renders ``REPRODUCTION.md`` — Table 3
(paper simulation / experiment, ours in MuJoCo and in this project's re-implementation of the paper's Lagrange
formulation), Tables 4 and 5 (the paper's optimum and ours, the level change each achieves in this model), the gas torque of eq. 6, the
added-mass, parametric, ANOVA and FRF studies (Figs. 18–21 analogues), the operating deflection shape at the
idle frequency, the transfer paths, the paper's figure claims one by one (:mod:`suv_mj.paper.figure_claims`), the
model updated against the paper's own modal test (Table 3's experiment column, :mod:`suv_mj.paper.experiment`), and
every erratum, decision and assumption with its provenance.
Nothing in the report is typed here: the paper's numbers come from :mod:`suv_mj.paper.tables` and the model file,
ours from the analyses. Titles and sentences are text; every number is formatted from a computed value.

The markdown is cut into marked sections (``<!-- section:KEY -->`` … ``<!-- /section:KEY -->``). A quick
rendering (``quick=True``) leaves out only what is slow — the figures, the Sobol indices and the MuJoCo
time-domain runs — and its sections are byte for byte those of the full rendering, so a test can render it
in a few seconds and compare it with the committed report (:func:`parse_sections`). The numeric content is
deterministic (fixed seeds, no timings, no evaluation counts) and independent of machine speed.

This module sits above the analyses and the studies; nothing below imports it.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from ..model import excitation
from ..dynamics import lagrange, linear
from ..analyses import modeid
from . import six_dof, tables as paper
from . import vehicle
from ..util import blocks
from ..util.io import atomic_write_bytes, atomic_write_text
from ..model import DEFAULT_MODEL_PATH, Model, ModelError, dumps
from ..util.numbers import MINUS, fixed, shortest, signed, significant
from ..util.errors import SuvMjError

__all__ = [
    "FIGURE_DPI",
    "README_BEGIN",
    "README_END",
    "REGENERATE",
    "REPORT_NAME",
    "Report",
    "ReportError",
    "Section",
    "build",
    "parse_sections",
    "readme_block",
    "refresh_readme",
    "replace_block",
]

REPORT_NAME = "REPRODUCTION.md"  #: the report's file name inside the output folder
README_BEGIN = "<!-- reproduction:begin -->"  #: README.md markers around the generated headline block
README_END = "<!-- reproduction:end -->"
REGENERATE = "uv run suv-mj reproduce --update"  #: the command that regenerates the report and the README block
FIGURE_DPI = 100  #: keeps each PNG near 100 kB
SPREAD_SAMPLES = 40  #: alternative geometries of the calibration spread (the headline's lowest to highest)
#: The full rendering's second walk: (geometries kept, one kept every so many accepted steps); too slow for the
#: quick rendering the tests compare (about 7 s), it shows how far a longer walk goes from the default.
LONG_WALK = (80, 5)
#: The named designs of the model file that the report's numbers are one command away from.
PAPER_DESIGN, OUR_DESIGN = "paper-optimum", "our-optimum"
_REPO = DEFAULT_MODEL_PATH.resolve().parent.parent
_SECTION = re.compile(r"<!-- section:(?P<key>[\w.-]+) -->\n(?P<body>.*?)<!-- /section:(?P=key) -->", re.S)
_MD_LINK_TO_CALIBRATION = "../models/CALIBRATION.md"  # from reports/REPRODUCTION.md


class ReportError(SuvMjError, ValueError):
    """A README without the reproduction markers, or an output path that cannot be written; one line."""


@dataclass(frozen=True)
class Section:
    """One marked part of the report: ``key`` (marker name), ``markdown`` (heading included).

    ``quick`` False: only in the full rendering (figures, Sobol indices, time-domain runs).
    """

    key: str
    markdown: str
    quick: bool = True

    def render(self) -> str:
        return f"<!-- section:{self.key} -->\n{self.markdown.rstrip()}\n<!-- /section:{self.key} -->\n"


@dataclass(frozen=True, eq=False)
class Report:
    """The rendered report: markdown text, PNG figures as bytes (file name → data), the headline numbers.

    Attributes
    ----------
    markdown : str
        ``REPRODUCTION.md``.
    figures : Mapping[str, bytes]
        PNG files by name (empty for a quick rendering).
    sections : tuple of Section
        The sections the markdown is made of, in order.
    readme_block : str
        The generated block that goes between :data:`README_BEGIN` and :data:`README_END` of README.md.
    headline : dict
        JSON-ready headline numbers (seat levels in dB, Table 3 by mode id in Hz).
    quick : bool
        Whether this is the quick rendering.
    six_dof_block : str
        The README's side-by-side block of the paper's model and the six-motion powertrain
        (:mod:`suv_mj.paper.six_dof`, between its markers).
    """

    markdown: str
    figures: Mapping[str, bytes]
    sections: tuple[Section, ...]
    readme_block: str
    headline: dict
    quick: bool
    six_dof_block: str = ""
    #: ``figures.json``: the data of the pictures of the model (:mod:`suv_mj.paper.report_figures`), quick or not.
    figure_data: str = ""

    def write(self, out: str | Path) -> Path:
        """Write the figures, then ``REPRODUCTION.md``, each atomically, into the folder ``out``; return the
        markdown's path. The markdown goes last, so a reader never sees it linking a figure not yet written."""
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise ReportError(f"--out {out}: exists and is not a folder")
        for name, data in self.figures.items():
            atomic_write_bytes(out / name, data)
        if self.figure_data:
            from .report_figures import DATA_NAME

            atomic_write_text(out / DATA_NAME, self.figure_data)
        return atomic_write_text(out / REPORT_NAME, self.markdown)


# ------------------------------------------------------------------------------------------ formatting
def _num(x: float, digits: int = 2) -> str:
    """Fixed-point text of ``x`` (:func:`suv_mj.util.numbers.fixed`: a value that rounds to zero is 0)."""
    return fixed(x, digits)


def _signed(x: float, digits: int = 2) -> str:
    return signed(x, digits, MINUS)


def _pct(ours: float, ref: float | None, digits: int = 1) -> str:
    return "" if ref is None else _signed(100.0 * (ours / ref - 1.0), digits) + " %"


def _g(x: float) -> str:
    """A number in its shortest form (:func:`suv_mj.util.numbers.shortest`): counts, settings, round inputs."""
    return shortest(x)


def _p(x: float | None) -> str:
    """A value of the paper's Tables 3–5, printed as the paper prints them (one decimal); – where none."""
    return "–" if x is None else f"{fixed(x, 1)}"


def _array(a) -> str:
    """A (nested) array on one line, 4 significant digits: fits a table cell."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        return significant(float(a), 4)
    return "[" + ", ".join(_array(x) for x in a) + "]"


def _table(header: Sequence[str], rows: Iterable[Sequence[str]], align: str | None = None) -> str:
    align = align or "l" + "r" * (len(header) - 1)
    rule = ["---:" if a == "r" else "---" for a in align]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(rule) + " |"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _bound_within(x: float, steps=(0.001, 0.01, 0.1, 1.0)) -> str:
    """The smallest of ``steps`` that bounds |x|: a statement that round-off cannot change."""
    for s in steps:
        if abs(x) < s:
            return _g(s) if s >= 1e-3 else f"1e{round(math.log10(s))}"
    return _g(float(significant(abs(x), 2)))


def _display(key: str, si: float) -> tuple[float, str]:
    """A design variable in Table 4's units: kg, or N/mm for stiffnesses."""
    return (si, "kg") if key.endswith(".mass") else (si / 1e3, "N/mm")


def _model_name(model: Model) -> str:
    """The model file relative to the repository (so the report does not depend on where it is checked out)."""
    p = Path(model.source)
    try:
        return p.resolve().relative_to(_REPO).as_posix()
    except (ValueError, OSError):
        return p.name


def _spread_of(r, key: str) -> tuple[float, float] | None:
    """The lowest and highest value of the prediction ``key`` over the calibration spread's alternative geometries
    (None: not predicted)."""
    v = None if r.spread is None else r.spread.predictions.get(key)
    return None if v is None or not len(v) else _spread(v)


def _spread(v) -> tuple[float, float]:
    """The lowest and highest of the samples ``v``: a correlated walk's samples give a range, not percentiles."""
    return float(np.min(v)), float(np.max(v))


def _range(p: tuple[float, float] | None, unit: str = "dB", *, change: bool = False) -> str:
    """A range as text: "78.03–81.00 dB", or "−13.77 to −5.29 dB" for a change."""
    if p is None:
        return "–"
    if change:
        return f"{_signed(p[0])} to {_signed(p[1])} {unit}"
    return f"{_num(p[0])}–{_num(p[1])} {unit}"


def _claim_counts(found) -> str:
    """"of 18, 6 agree, …": the verdicts of the figure claims counted."""
    from .figure_claims import count_words

    return f"of {len(found)}, {count_words(found)}"


def _n_spread(r) -> int:
    """How many alternative geometries the calibration spread holds."""
    return len(r.spread) if r.spread is not None else 0


def _fitted_modes(cal, table: str) -> list[str]:
    """The modes the calibration fits in ``table`` ("table3" or "table5"): the paper's, less its exclusions."""
    if table == "table3":
        return [m for m in paper.TABLE3 if m not in cal.exclude]
    return [m for m in paper.TABLE5_OPTIMAL if m not in tuple(cal.exclude) + tuple(cal.exclude_table5)]


def _table5_errors(r) -> dict[str, float]:
    """The paper's optimum in this model against Table 5's optimal column: fractional error by mode id."""
    applied = r.optimum.modes_hz["paper"]
    return {m: applied[m] / opt - 1 for m, opt in paper.TABLE5_OPTIMAL.items()}


def _untabulated(r) -> list[str]:
    """The model's modes that no table of the paper names (no target can have used them)."""
    return [i for i in modeid.names(r.model) if i not in paper.TABLE3 and i in r.ids]


# ------------------------------------------------------------------------------------------ analyses
@dataclass(frozen=True, eq=False)
class _Results:
    """Everything the report shows, computed once (private: the report is the public result)."""

    model: Model
    calibration: object
    sys: linear.LinearSystem
    md: linear.Modes
    ids: tuple[str, ...]
    lagrange_hz: np.ndarray  # per MuJoCo mode (matched by shape)
    lagrange_mac: np.ndarray
    seat_db: float
    lagrange_seat_db: float
    ps: object
    added_mass: object
    parametric: object
    doe: object
    optimum: object
    paths: object
    ods: object
    errata_evidence: dict
    spread: object = None  # the calibration spread (UncertaintyResult over SPREAD_SAMPLES admitted geometries)
    long_spread: object = None  # the full rendering's longer, thinned walk (LONG_WALK)
    sensitivity: object = None
    idle_run: object = None
    frf_hz: np.ndarray | None = None
    frf: dict = field(default_factory=dict)


def _lagrange_by_shape(model: Model, sys: linear.LinearSystem, md: linear.Modes) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 26's roots, each given to the MuJoCo mode whose shape it has (mass-weighted MAC, optimal assignment).

    The Lagrange eigenvectors live in the paper's 19 coordinates with absolute floor angles; the 13 independent
    ones are mapped to MuJoCo's (relative floor hinges) through :func:`suv_mj.dynamics.linear.paper_coordinates`.
    Returns (frequency in Hz, MAC) per MuJoCo mode.
    """
    from scipy.optimize import linear_sum_assignment

    from ..util.mac import mac as mass_mac

    if tuple(sys.dof_names) != model.structure.coordinates:  # pragma: no cover - structural
        raise ModelError("the MJCF's joints are not in the structure's order: cannot compare mode shapes with eq. 26")
    freq, Q = lagrange.natural_modes(lagrange.assemble(model))
    columns = lagrange.coordinates(model)
    q13 = Q[[columns.index(tuple(c.rsplit(".", 1))) for c in model.structure.coordinates]]
    shapes = np.linalg.solve(linear.paper_coordinates(model), q13)
    mac = mass_mac(md.shapes, shapes, weight=sys.M)
    rows, cols = linear_sum_assignment(-mac)
    order = np.argsort(rows)
    return freq[cols[order]], mac[rows[order], cols[order]]


def _errata_evidence(model: Model, ps) -> dict:
    """Numbers that show why errata 2, 3 and 8 are decided as they are (all computed on this model)."""
    from ..studies.design import named_modes

    out = {}
    joints = [k for k in ps.present if k.startswith("joints.") and k.endswith(".stiffness")]
    # Erratum 2: the printed unit read literally (N·mm/rad) is 10⁻³ of the N·m/rad the model uses.
    literal, _ = named_modes(ps, {k: ps.present[k] * 1e-3 for k in joints})
    out["joints_literal_hz"] = {m: literal.frequency_hz[m] for m in ("floor.bending", "floor.torsion")}
    # Erratum 8: per axle means each of the two springs of an axle carries half the printed stiffness.
    springs = [f"{c.key}.stiffness" for c in model.connectors if c.kind == "suspension"]
    per_axle, _ = named_modes(ps, {k: ps.present[k] * 0.5 for k in springs})
    out["per_axle_hz"] = {m: per_axle.frequency_hz[m] for m in ("floor.bounce", "floor.pitch")}
    out["suspension_keys"] = springs
    # Erratum 3: the intercooler on its bushings and hoses, all in bounce: f = √(Σk / m) / 2π.
    ic = model.bodies["intercooler"].mass
    parts = [c for c in model.connectors if "intercooler" in (c.body_a, c.body_b)]
    k_table2 = sum(c.stiffness * c.count for c in parts)
    t4 = paper.TABLE4
    k_table4 = sum(t4[f"{c.key}.stiffness"][0] * 1e3 * c.count for c in parts if f"{c.key}.stiffness" in t4)
    out["intercooler_hz"] = {"table2": math.sqrt(k_table2 / ic) / (2 * math.pi),
                             "table4": math.sqrt(k_table4 / ic) / (2 * math.pi)}
    # Why Table 5's radiator roll is not fitted: the bushings Table 4 doubles carry most of its roll stiffness.
    key = "radiator.bushing.stiffness"
    doubled, _ = named_modes(ps, {key: ps.present[key] * paper.TABLE4_RATIOS[key]})
    out["radiator_roll_bushings_hz"] = doubled.frequency_hz["radiator.roll"]
    # What Table 4's ratios rounded to the printed three decimals give instead of the exact ones.
    rounded = {k: round(v, 3) for k, v in paper.TABLE4_RATIOS.items()}
    out["rounded_ratios_db"] = float(linear.seat_level(model, ps.system(ps.ratios_to_values(rounded)))[0])
    return out


def _compute(model: Model, *, quick: bool, calibration, say: Callable[[str], None]) -> _Results:
    from ..dynamics.parametric import ParametricSystem
    from ..studies import added_mass, doe, optimize, parametric, paths
    from ..analyses.context import AnalysisContext
    from ..analyses.ods import operating_deflection

    say("modes: MuJoCo (mjd_transitionFD) and the paper's Lagrange formulation (eq. 26)")
    ctx = AnalysisContext(model)
    sys_, md, ids = ctx.system, ctx.modes, ctx.mode_ids
    lag_hz, lag_mac = _lagrange_by_shape(model, sys_, md)
    seat_db = linear.seat_level(model, sys_)[0]
    lag_db = linear.seat_level(model, lagrange.assemble(model))[0]
    ps = ParametricSystem.build(model, sys_)
    space = vehicle.design_space(ps, study="the reproduction report")
    kw = dict(progress=False, ps=ps)
    say("studies: added mass, parametric, DOE (L27 + 3^8)")
    am = added_mass.run(model, **kw)
    par = parametric.run(model, space=space, **kw)
    d = doe.run(model, space=space, **kw)
    say("optimisation in Table 4's box" + ("" if quick else ", confirmed in MuJoCo's time domain"))
    opt = optimize.run(model, confirm=not quick, space=space, reference=vehicle.paper_optimum(model),
                       columns=vehicle.table5_columns(model), **kw)
    pth = paths.run(model, optimum=opt, **kw)
    ods = operating_deflection(model, context=ctx)
    from ..calibration.uncertainty import uncertainty
    from .targets import paper_targets

    say(f"calibration spread: {SPREAD_SAMPLES} geometries that keep every fitted mode in tolerance")
    spread = uncertainty(model, calibration, SPREAD_SAMPLES, targets=paper_targets(calibration))
    extra = {}
    if not quick:
        from ..dynamics import simulate
        from ..studies import sensitivity

        say(f"a longer calibration walk: every {LONG_WALK[1]}th of {LONG_WALK[0] * LONG_WALK[1]} steps")
        extra["long_spread"] = uncertainty(model, calibration, LONG_WALK[0], targets=paper_targets(calibration),
                                           thin=LONG_WALK[1])
        say("Sobol indices (SALib) and the idle run in MuJoCo's time domain")
        extra["sensitivity"] = sensitivity.run(model, doe_result=d, space=space, **kw)
        extra["idle_run"] = simulate.idle(model, context=ctx)
        f = np.linspace(*optimize.FRF_HZ[:2], optimize.FRF_HZ[2])
        extra["frf_hz"] = f
        extra["frf"] = {"MuJoCo (linearised MJCF)": sys_.frf(f),
                        "Lagrange (eq. 30, 19 coordinates)": lagrange.frf(lagrange.assemble(model), f)}
    return _Results(model, calibration, sys_, md, ids, lag_hz, lag_mac, float(seat_db), float(lag_db), ps, am, par,
                    d, opt, pth, ods, _errata_evidence(model, ps), spread, **extra)


# ------------------------------------------------------------------------------------------ sections
def _header(r: _Results) -> Section:
    m = r.model
    text = f"""# Reproduction report: the paper beside this model

*"Idle Vibration Reduction of a Diesel Sport Utility Vehicle"* — its 13-DOF idle model rebuilt on MuJoCo.
Generated by `{REGENERATE}` from `{_model_name(m)}` (digest `{m.digest[:16]}`); do not edit by hand. The paper's
numbers come from `suv_mj/paper/tables.py` (its Tables 3–5 and eq. 6; the errata in `docs/errata.md`) and the model file, ours
from the analyses. A test renders the report again (`--quick`) and fails when this file no longer matches the model.

Seat level: vertical acceleration of the driver-seat floor at the idle frequency {_g(m.excitation.frequency)} Hz,
20·log10(a_rms / {_g(m.seat.level_reference * 1e6)} µm/s²) (ISO 1683; decision `level` below)."""
    return Section("header", text)


def _verdict(r: _Results, found=()) -> Section:
    """What reproduces, what was a target, what misses and why, what stayed blind, and how the paper's figure
    claims fare (``found``: :func:`suv_mj.paper.figure_claims.claims`): the report's first paragraph."""
    from .claim import CLAIM_DB, FLOOR_BOUND_DB

    cal, o = r.calibration, r.optimum
    freq = dict(zip(r.ids, r.md.frequency_hz))
    fit3 = _fitted_modes(cal, "table3")
    worst3 = max(abs(freq[m] / paper.TABLE3[m][0] - 1) for m in fit3)
    err5 = _table5_errors(r)
    fit5 = _fitted_modes(cal, "table5")
    missed5 = [m for m in fit5 if abs(err5[m]) > cal.table5_tolerance]
    met5 = [m for m in fit5 if m not in missed5]
    lag_hz = float(np.max(np.abs(r.lagrange_hz - r.md.frequency_hz)))
    exp_err = max(abs(freq[m] / exp - 1) for m, (_, exp) in paper.TABLE3.items())
    paper_exp_err = max(abs(sim / exp - 1) for sim, exp in paper.TABLE3.values())
    excluded3 = ", ".join(f"`{m}` ({_pct(freq[m], paper.TABLE3[m][0])})" for m in cal.exclude)
    excluded5 = ", ".join(f"`{m}` ({_signed(100 * err5[m], 1)} %)" for m in cal.exclude_table5)
    untab = _untabulated(r)
    spreads = {k: _spread(r.spread.untabulated_hz[k]) for k in untab} if r.spread is not None else {}
    modes_spread = ", ".join(f"`{k}` {_num(freq[k])} Hz ({_range(spreads[k], 'Hz')})" if k in spreads
                             else f"`{k}` {_num(freq[k])} Hz" for k in untab)
    claim_db = o.reference_db - o.baseline_db
    text = f"""## Verdict

- **Reproduces.** Table 3's simulation column: the {len(fit3)} fitted modes within {_num(100 * worst3)} % (±{_g(100 * cal.table3_tolerance)} %).
  That column is a fitted target (the unpublished geometry is calibrated to it), so this shows the paper's 13-DOF
  model can be rebuilt, not that its frequencies are predicted. MuJoCo and this project's re-implementation of the
  paper's Lagrange formulation (eqs. 26 and 30) agree within {_bound_within(lag_hz)} Hz on all {len(r.ids)} modes and
  {_bound_within(abs(r.lagrange_seat_db - r.seat_db))} dB at the seat: a cross-check of the MuJoCo model on the same
  fitted geometry, not a comparison with a published value.
- **Fitted targets.** Table 3's simulation column (±{_g(100 * cal.table3_tolerance)} %), Table 5's optimal column
  with Table 4's ratios (±{_g(100 * cal.table5_tolerance)} %) and the paper's design claim, its optimum lowering
  the seat level by {_g(-CLAIM_DB)} dB (sec. 5; claim weight {_g(cal.claim_weight)}) with the cabin floor at
  {_signed(FLOOR_BOUND_DB, 0)} dB or less (this project's bound). The default model gives {_signed(claim_db)} dB because
  it is calibrated to it; {_n_spread(r)} other geometries that fit the tables as well give
  {_range(_spread_of(r, "paper_optimum_delta_db"), change=True)} (lowest to highest; section "The design claim"). Table 5 is met in
  {len(met5)} of its {len(fit5)} fitted modes.
- **Misses, and why.** Table 5: {", ".join(f"`{m}` {_signed(100 * err5[m], 1)} %" for m in missed5) or "none"}
  (±{_g(100 * cal.table5_tolerance)} %): the claim and Table 5 pull the radiator apart — the {_g(-CLAIM_DB)} dB needs
  the optimal radiator bounce just above the idle frequency, Table 5 puts it below (section "The design claim";
  the modal-only model `models/suv_idle_modal.toml` meets Table 5 and not the claim). Not fitted: {excluded3} in
  Tables 3 and 5 (no plausible geometry meets them with the rest: `models/CALIBRATION.md`, "Feasibility"), and
  {excluded5} in Table 5 (section "Table 5"). Table 3's experiment column, which no target uses, is missed by up
  to {_num(100 * exp_err, 1)} % — the paper's own model misses it by up to {_num(100 * paper_exp_err, 1)} %.
- **Untested predictions** (blind: no target or fit used them, and no measurement exists to test them): our
  optimum (`{OUR_DESIGN}`), {_num(o.optimum_db)} dB
  ({_signed(o.delta_db)} dB; its design held fixed, {_range(_spread_of(r, "our_optimum_delta_db"), change=True)} over
  the other geometries), with its narrow band (section "The idle-speed band"); the modes no table names:
  {modes_spread}; where the default lies outside the other geometries' range, section "The design claim" says why."""
    if found:
        against = [c.figure for c in found if c.verdict == "disagrees"]
        text += (f"\n- **The paper's figure claims** (section \"The paper's claims, one by one\"; no target uses them): "
                 + _claim_counts(found) + (". It disagrees on: " + "; ".join(against) if against else "") + ".")
    return Section("verdict", text)


def _headline(r: _Results) -> Section:
    o = r.optimum
    seat = _spread_of(r, "seat_level_db")
    rows = [
        ["present design, MuJoCo (frequency domain)", _num(r.seat_db), "", _range(seat),
         "the fitted model's level (no target; it rests on the assumed 1 % torque share and the dB reference)",
         "`suv-mj frf` (`suv-mj idle`: the time domain, section \"Time domain\")"],
        ["present design, this project's re-implementation of the paper's Lagrange formulation (eq. 30)",
         _num(r.lagrange_seat_db), _signed(r.lagrange_seat_db - r.seat_db), "the same geometry",
         "cross-check on the same fitted geometry, not a published value (the paper prints no seat level)", "–"],
        ["the paper's optimum (Table 4's exact ratios, erratum 3)", _num(o.reference_db),
         _signed(o.reference_db - o.baseline_db), _range(_spread_of(r, "paper_optimum_delta_db"), change=True),
         "fitted target: the calibration fits the paper's published −9 dB (sec. 5; claim weight "
         f"{_g(r.calibration.claim_weight)})", f"`suv-mj whatif --design {PAPER_DESIGN}`"],
        ["our optimum in Table 4's box", _num(o.optimum_db), _signed(o.delta_db),
         _range(_spread_of(r, "our_optimum_delta_db"), change=True),
         f"blind prediction (`{OUR_DESIGN}`): no target or fit used it", f"`suv-mj whatif --design {OUR_DESIGN}`"],
    ]
    text = ("## Headline\n\nSeat level at the idle frequency. Other geometries: the lowest and highest over the "
            f"{_n_spread(r)} alternative geometries that fit the tables as well, a bounded random walk from the default "
            "(correlated steps, so a range, not percentiles; section \"The design claim\"; of the change, for the "
            "optima, each design held fixed).\n\n"
            + _table(["design", "seat level (dB)", "change (dB)", "other geometries that fit the tables as well",
                      "what it is", "one command"], rows, "lrrrll"))
    return Section("headline", text)


def _status(mode: str, err: float, tol: float, excluded: Sequence[str]) -> str:
    if mode in excluded:
        return "not fitted (excluded)"
    return f"ok (±{_g(100 * tol)} %)" if abs(err) <= tol else f"missed (±{_g(100 * tol)} %)"


def _table3(r: _Results) -> Section:
    cal = r.calibration
    freq = dict(zip(r.ids, r.md.frequency_hz))
    lag = dict(zip(r.ids, r.lagrange_hz))
    rows = []
    extra = [i for i in modeid.names(r.model) if i not in paper.TABLE3 and i in freq]
    for mid in list(paper.TABLE3) + extra:
        f, fl = freq[mid], lag[mid]
        sim, exp = paper.TABLE3.get(mid, (None, None))
        status = "" if sim is None else _status(mid, f / sim - 1, cal.table3_tolerance, cal.exclude)
        rows.append([f"`{mid}`", _p(sim), _p(exp), _num(f), _num(fl),
                     _pct(f, sim), _pct(f, exp), status or "not in the paper"])
    worst = float(np.max(np.abs(r.lagrange_hz - r.md.frequency_hz)))
    fitted = [m for m in paper.TABLE3 if m not in cal.exclude]
    worst_fit = max(abs(freq[m] / paper.TABLE3[m][0] - 1) for m in fitted)
    text = f"""## Table 3 — natural frequencies (Hz)

Undamped natural frequencies (eq. 26: damping neglected). *Ours, MuJoCo*: the generated MJCF linearised with
`mjd_transitionFD`, modes named by their energy (`modeid`). *Ours, Lagrange*: this project's re-implementation of the paper's formulation —
19 coordinates, 6 constraints, eq. 26 — with no MuJoCo in it (`suv_mj/dynamics/lagrange.py`), each root given to the MuJoCo mode of
the same shape (mass-weighted MAC, lowest {_num(float(np.min(r.lagrange_mac)), 4)}). The differences are ours
(MuJoCo) against the paper's simulation and experiment columns. The simulation column is a fitted target: the
calibration fits the unpublished geometry to it within ±{_g(100 * cal.table3_tolerance)} %. The experiment column
(the paper's hammer test) is no target: an independent comparison, updated against in section "The paper's modal
test". The Lagrange column is this project's cross-check on the same fitted geometry, not a published value.

{_table(["mode", "paper simulation", "paper experiment", "ours, MuJoCo", "ours, Lagrange", "vs simulation",
         "vs experiment", "calibration"], rows, "lrrrrrrl")}

MuJoCo and the Lagrange model agree within {_bound_within(worst)} Hz on all {len(r.ids)} modes. The fitted modes
meet the simulation column within {_num(100 * worst_fit)} %. The paper tabulates ten modes; the model also has
{', '.join(f'`{m}`' for m in extra)} (two floor joints give a second bending and a second torsion mode).
Their frequencies are blind predictions ({', '.join(f'`{m}`' for m in extra)}): no table names them, so no target
or fit used them."""
    return Section("table3", text)


def _table4(r: _Results) -> Section:
    o = r.optimum
    rows = []
    for row in o.rows():
        k = row["variable"]
        t4 = paper.TABLE4[k]
        unit = _display(k, 1.0)[1]
        present, _ = _display(k, row["present_si"])
        applied, _ = _display(k, row["paper_optimum_si"])
        ours, _ = _display(k, row["optimum_si"])
        lo, _ = _display(k, row["lower_si"])
        hi, _ = _display(k, row["upper_si"])
        j = o.keys.index(k)
        at = ("lower bound" if abs(o.optimum_ratios[j] - o.lower[j]) < 1e-3 else
              "upper bound" if abs(o.optimum_ratios[j] - o.upper[j]) < 1e-3 else "inside")
        rows.append([f"`{k}`", unit, _p(t4[0]), f"{_p(t4[1])} – {_p(t4[2])}", _p(t4[3]),
                     _num(row["paper_optimum_ratio"], 3), _num(present, 2), f"{_num(lo, 2)} – {_num(hi, 2)}",
                     _num(applied, 2), _num(ours, 2), _num(row["optimum_ratio"], 3), at])
    best_r, best_db = r.doe.best_factorial
    levels = [
        ["present (Table 2 values)", _num(o.baseline_db), ""],
        [f"the paper's optimum (`--design {PAPER_DESIGN}`)", _num(o.reference_db),
         _signed(o.reference_db - o.baseline_db)],
        [f"our optimum (`--design {OUR_DESIGN}`)", _num(o.optimum_db), _signed(o.delta_db)],
        [f"best of the {len(r.doe.factorial_db)} runs of the 3^{len(o.keys)} factorial (Table 4's three levels)",
         _num(best_db), _signed(best_db - o.baseline_db)],
    ]
    text = f"""## Table 4 — design variables: the paper's optimum and ours

Left: Table 4 as printed (`paper.TABLE4`; the radiator's present mass is missing, erratum 5). Its "present"
column disagrees with Table 2 for the hoses and the intercooler bushing (erratum 3), so the paper's optimum is
applied as its ratio (optimised / present) to the model's Table 2 values. Right: this model — present values,
Table 4's box as ratios to them (erratum 4), the paper's optimum so applied, and our optimum (the seat level
minimised in the box, `suv_mj.studies.optimize`).

{_table(["variable", "unit", "T4 present", "T4 bounds", "T4 optimised", "T4 ratio", "model present",
         "model bounds", "paper's optimum applied", "our optimum", "our ratio", "our optimum is"], rows,
        "llrrrrrrrrrl")}

The level change each achieves in this model (frequency domain, the fast linear path):

{_table(["design", "seat level (dB)", "change (dB)"], levels)}

The paper's optimum is Table 4's ratios applied to Table 2 (erratum 3); our optimum is found by differential
evolution (fixed seed) polished by L-BFGS-B. The paper's optimum's {_signed(o.reference_db - o.baseline_db)} dB is a
fitted target, not a prediction: the paper states that its optimum lowers the seat level by 9 dB (sec. 5), and the
default model is calibrated to that statement (claim weight {_g(r.calibration.claim_weight)}, `models/calibration.toml`;
section "The design claim"). Our optimum's {_signed(o.delta_db)} dB is a blind prediction (`{OUR_DESIGN}`): no target
or fit used it.

Both designs are named in the model file (`[designs.{PAPER_DESIGN}]`: Table 4's exact ratios; `[designs.{OUR_DESIGN}]`:
written by `suv-mj study optimize --write-design {OUR_DESIGN}`), so each level above is one command away:
`suv-mj whatif --design {PAPER_DESIGN}` (or `idle`, `frf`, `sweep`, `ods`, `modes` with the same option). Table 4's
ratios rounded to the three decimals printed above give {_num(r.errata_evidence["rounded_ratios_db"])} dB instead of
{_num(o.reference_db)} dB."""
    return Section("table4", text)


def _table5(r: _Results, pictures: Mapping) -> Section:
    from .report_figures import inseparable

    cal = r.calibration
    m = r.optimum.modes_hz
    rows = []
    excluded = tuple(cal.exclude) + tuple(cal.exclude_table5)
    c = pictures["mac"]
    close = inseparable(pictures)
    for mid, opt in paper.TABLE5_OPTIMAL.items():
        pres = paper.TABLE3[mid][0]
        applied = m["paper"][mid]
        namesake = (_num(c["mac"][c["rows"].index(mid)][c["columns"].index(mid)])
                    if mid in c["rows"] and mid in c["columns"] else "–")
        rows.append([f"`{mid}`", _p(pres), _p(opt), _num(m["present"][mid]), _num(applied), _pct(applied, opt),
                     _status(mid, applied / opt - 1, cal.table5_tolerance, excluded), _num(m["optimum"][mid]),
                     namesake + (" *" if mid in close else "")])
    flagged = [f"`{a}` and `{b}` (AutoMAC {_num(v)})" for a, b, v in c["inseparable"]
               if a in paper.TABLE5_OPTIMAL or b in paper.TABLE5_OPTIMAL]
    text = f"""## Table 5 — natural frequencies of the present and optimal designs (Hz)

The paper's columns (its Table 5 present column repeats Table 3's simulation column), beside this model's present
design, the paper's optimum applied to it (Table 4's ratios, erratum 3) and our optimum; modes are named against
the present design's shapes, by their energy (`modeid`). The calibration fits the paper's optimum column within
±{_g(100 * cal.table5_tolerance)} %. The last column is the MAC at the measurement points between the present mode
and the paper's optimum's mode of the same name (the MAC figure's entry).

{_table(["mode", "paper present", "paper optimal", "ours present", "ours, paper's optimum", "vs paper optimal",
         "calibration", "ours, our optimum", "MAC with its namesake at the points"], rows, "lrrrrrlrr")}

\\* The measurement points cannot separate {"; ".join(flagged) or "no two of these modes"}: their shapes at the
points have an AutoMAC above {_g(c["automac_limit"])} (the MAC figure), so the points neither confirm nor deny that
a flagged mode's namesake in the optimum is the same mode; its row compares frequencies by the energy names alone.

{_table5_words(r)}"""
    return Section("table5", text)


def _table5_words(r: _Results) -> str:
    """The misses of Table 5 in words, and why ``exclude_table5`` leaves its modes out of the fit."""
    cal, ev = r.calibration, r.errata_evidence
    err = _table5_errors(r)
    missed = [m for m in _fitted_modes(cal, "table5") if abs(err[m]) > cal.table5_tolerance]
    m, present = r.optimum.modes_hz, r.optimum.modes_hz["present"]
    parts = [c for c in r.model.connectors if "radiator" in (c.body_a, c.body_b)]
    hoses = " and ".join(f"{_g(c.stiffness / 1e3)} N/mm" for c in parts if c.kind == "hose")
    bushings = ", ".join(f"{c.count} × {_g(c.stiffness / 1e3)} N/mm" for c in parts if c.kind != "hose")
    lines = []
    if missed:
        lines.append(
            "Misses: " + ", ".join(f"`{k}` {_signed(100 * err[k], 1)} % ({_num(m['paper'][k])} Hz against "
                                   f"{_p(paper.TABLE5_OPTIMAL[k])} Hz)" for k in missed)
            + f", outside ±{_g(100 * cal.table5_tolerance)} %. They are what the design claim costs: a geometry that "
            "gives the paper's −9 dB puts the optimal radiator bounce above the idle frequency, where Table 5 puts "
            "it below (the trade-off in [models/CALIBRATION.md](../models/CALIBRATION.md)); the modal-only model "
            "meets Table 5 and not the claim (section \"The design claim\").")
    for k in cal.exclude_table5:
        t3, t5 = paper.TABLE3[k][0], paper.TABLE5_OPTIMAL[k]
        if k == "radiator.roll":
            lines += ["", f"### Why `{k}` is not fitted in Table 5", "",
                      f"Table 5 raises the radiator roll from {_p(t3)} to {_p(t5)} Hz (×{_num(t5 / t3, 3)}). Table 4 "
                      "doubles the radiator bushings, which carry most of the radiator's roll stiffness: in this "
                      f"model the bushings doubled alone raise it from {_num(present[k])} to "
                      f"{_num(ev['radiator_roll_bushings_hz'])} Hz (×{_num(ev['radiator_roll_bushings_hz'] / present[k], 3)}), "
                      f"and the paper's optimum to {_num(m['paper'][k])} Hz (×{_num(m['paper'][k] / present[k], 3)}; "
                      f"√2 = {_num(math.sqrt(2), 3)} if the bushings carried all of it). A rise of ×{_num(t5 / t3, 3)} "
                      "would need most of the roll stiffness in parts Table 4 leaves alone or halves, the hoses: "
                      f"{hoses} against the bushings' {bushings} (Table 2); so the calibration reports this mode and "
                      f"does not fit it (`exclude_table5`, {_signed(100 * err[k], 1)} % above)."]
        else:  # pragma: no cover - the shipped calibration excludes the radiator roll only
            lines += ["", f"`{k}` is reported in Table 5 and not fitted (`exclude_table5`)."]
    return "\n".join(lines)


def _eq6(r: _Results) -> Section:
    ex = r.model.excitation
    full = excitation.full_gas_torque_amplitude(ex)
    amp = excitation.gas_torque_amplitude(ex)
    two_omega = 2 * math.pi * ex.frequency  # the idle excitation is 2ω (second order)
    omega = two_omega / 2
    # Eq. 5 summed over the four cylinders, sampled over one crank revolution: its harmonics by FFT.
    n = 720
    t = np.arange(n) / n * (2 * math.pi / omega)
    spec = np.fft.rfft(excitation.engine_torque(t, omega, ex.pressure, ex.piston_area, ex.crank_radius,
                                                ex.rod_length)) * 2 / n
    p6 = paper.EQ6
    rows = [
        ["inputs (model file, `paper:eq.6`)", "", f"P = {_g(ex.pressure / 1e6)} N/mm², A = {_g(ex.piston_area * 1e6)} mm², "
         f"r = {_g(ex.crank_radius * 1e3)} mm, l = {_g(ex.rod_length * 1e3)} mm"],
        ["2PAr²/l (eq. 6)", f"{_g(p6['full_amplitude_Nmm'] / 1e6)} × 10⁶ N·mm", f"{_num(full * 1e3 / 1e6, 4)} × 10⁶ N·mm"],
        ["eq. 5 over four cylinders (FFT): 2nd order", "", f"{_num(abs(spec[2]) * 1e3 / 1e6, 4)} × 10⁶ N·mm"],
        ["eq. 5 over four cylinders (FFT): 1st order", "cancels", f"{_num(abs(spec[1]), 3)} N·m"],
        [f"exciting share ({_g(100 * ex.fraction)} %)", f"{_g(p6['amplitude_Nm'])} N·m", f"{_num(amp, 2)} N·m"],
        ["idle speed", f"{_g(p6['idle_rpm'])} rpm", f"{_num(60 * omega / (2 * math.pi), 1)} rpm (from 2ω = 2π·{_g(ex.frequency)} Hz)"],
        ["excitation frequency", f"{_g(ex.frequency)} Hz", f"{_g(ex.frequency)} Hz"],
        ["crank speed ω", "", f"{_num(omega, 2)} rad/s"],
        ["excitation 2ω (erratum 1)", f"{_g(p6['two_omega_printed_rad_s'])} rad/s",
         f"{_num(two_omega, 2)} rad/s (the printed value is 2·2π·{_g(ex.frequency)} = {_num(2 * two_omega, 2)} rad/s)"],
    ]
    text = f"""## Eq. 6 — the gas torque

Four cylinders firing in two pairs 180° apart cancel eq. 5's first order and leave M_t = (2PAr²/l) sin 2ωt; the
model drives the powertrain pitch θ_Py (erratum 7) with {_g(100 * ex.fraction)} % of it (`suv_mj.model.excitation`).

{_table(["quantity", "paper", "ours"], rows, "lrl")}"""
    return Section("eq6", text)


def _added_mass(r: _Results) -> Section:
    a = r.added_mass
    modes = ("radiator.bounce", "radiator.roll", "intercooler.bounce")
    rows = [["none (present)", "0", _num(a.baseline_db), "", *(_num(a.baseline_modes_hz[k]) for k in modes)]]
    for row in a.rows():
        rows.append([row["body"], _g(row["added_mass_kg"]), _num(row["seat_level_db"]), _signed(row["delta_db"]),
                     *(_num(row[k + "_hz"]) for k in modes)])
    text = f"""## Added-mass check (Fig. 18 analogue)

Blocks on the radiator and the intercooler (the paper's masses, `studies.added_mass`), each body's inertia grown in
proportion. The paper reports only that its measured and simulated trends agree (its figure values are not in the
text).

{_table(["block on", "added (kg)", "seat level (dB)", "change (dB)", *(f"`{k}` (Hz)" for k in modes)], rows)}"""
    return Section("added_mass", text)


def _parametric(r: _Results) -> Section:
    p = r.parametric
    rows = []
    for s in sorted(p.summary(), key=lambda s: -s["range_in_bounds_db"]):
        rows.append([f"`{s['variable']}`", _num(s["db_at_0.5"]), _num(s["db_at_1.5"]),
                     f"{_num(s['lower_bound_ratio'])} – {_num(s['upper_bound_ratio'])}", _num(s["db_at_lower_bound"]),
                     _num(s["db_at_upper_bound"]), _num(s["best_ratio_in_bounds"]), _num(s["range_in_bounds_db"])])
    r0, r1 = p.span_ratios[0], p.span_ratios[-1]
    text = f"""## One-at-a-time parametric study (Fig. 19 analogue)

Each variable swept over {_g(r0)}–{_g(r1)} of present (Fig. 19's span) and over its Table 4 bounds
({len(p.span_ratios)} values each), the others at present; baseline {_num(p.baseline_db)} dB. Ordered by the range
each spans inside its bounds.

{_table(["variable", f"dB at {_g(r0)}", f"dB at {_g(r1)}", "bounds (ratio)", "dB at lower", "dB at upper",
         "best ratio in bounds", "range in bounds (dB)"], rows)}"""
    return Section("parametric", text)


def _anova(r: _Results) -> Section:
    d = r.doe
    a, f = d.l27_anova, d.factorial_anova
    rows = []
    for rank, k in enumerate(f.ranking, 1):
        j = d.keys.index(k)
        m = f.level_means[j]
        rows.append([str(rank), f"`{k}`", _num(a.share_percent[j]), _num(f.share_percent[j]),
                     f"{_num(m[0])} / {_num(m[1])} / {_num(m[2])}"])
    rows.append(["", "interactions + error", _num(a.residual_percent), _num(f.residual_percent), ""])
    text = f"""## DOE and ANOVA (Fig. 20 analogue) — sensitivity ranking and shares

Table 4's three levels (lower / present / upper) on the standard L27 orthogonal array (the paper's "L117(3^8)" is
not a standard array, erratum 6) and on the full 3^{len(d.keys)} factorial ({len(d.factorial_db)} runs), the
reference. Share: each variable's main-effect sum of squares over the total. The ranking (most sensitive first) is
the factorial's, as `suv-mj study sensitivity` reports it. L27 runs span {_num(d.l27_db.min())} to
{_num(d.l27_db.max())} dB, the factorial {_num(d.factorial_db.min())} to {_num(d.factorial_db.max())} dB.

{_table(["rank", "variable", "L27 share (%)", "3^8 share (%)", "3^8 mean dB at lower / present / upper"], rows)}

{_aliasing_words(r)}"""
    return Section("anova", text)


def _aliases(p: int) -> dict[int, tuple[int, int]]:
    """Factor index → the two factors whose interaction its L27 column carries (column ≡ α·a + β·b mod 3 over
    GF(3), up to scaling), for the ``p`` factors on :data:`suv_mj.studies.arrays.L27_COLUMNS`."""
    from ..studies import arrays

    gens = [np.array(arrays.L27_GENERATORS[c - 1]) for c in arrays.L27_COLUMNS[:p]]
    out = {}
    for k, g in enumerate(gens):
        for i in range(p):
            for j in range(i + 1, p):
                if k in (i, j):
                    continue
                combos = ((a * gens[i] + b * gens[j]) % 3 for a in (1, 2) for b in (1, 2))
                if any(np.array_equal(c, g) or np.array_equal(c, (2 * g) % 3) for c in combos):
                    out.setdefault(k, (i, j))
    return out


def _aliasing_words(r: _Results) -> str:
    """Where the L27 ranking departs from the factorial's, and the interaction its column is aliased with."""
    d = r.doe
    a, f = d.l27_anova.share_percent, d.factorial_anova.share_percent
    j = int(np.argmax(np.abs(np.asarray(a) - np.asarray(f))))
    k = d.keys[j]
    alias = _aliases(len(d.keys)).get(j)
    why = (f"its column of the L27 array is the interaction column of `{d.keys[alias[0]]}` × `{d.keys[alias[1]]}` "
           "(over GF(3) it is a sum of their two columns), so the L27 credits that interaction to it"
           if alias is not None else "the L27's 27 runs alias main effects with interactions")
    return (f"The L27 and the factorial disagree on `{k}`: {_num(a[j])} % of the variance in the L27, "
            f"{_num(f[j])} % in the full factorial. This is the array's aliasing, not a sensitivity: {why}. The seat "
            f"level over the box is largely interactions ({_num(d.factorial_anova.residual_percent)} % of the "
            f"factorial's variance, against {_num(d.l27_anova.residual_percent)} % the L27 leaves), and 27 runs cannot "
            "tell them from main effects. Read the ranking from the factorial (or the Sobol indices below), not from "
            "the L27.")


def _sobol(r: _Results) -> Section:
    s = r.sensitivity.sobol
    rows = [[str(i + 1), f"`{k}`", _num(s.S1[s.names.index(k)], 3), _num(s.S1_conf[s.names.index(k)], 3),
             _num(s.ST[s.names.index(k)], 3), _num(s.ST_conf[s.names.index(k)], 3)] for i, k in enumerate(s.ranking)]
    text = f"""## Sobol indices (second opinion on the ranking)

First-order and total Sobol indices of the seat level over Table 4's box (each variable uniform between its bounds;
SALib's Saltelli sampling, {s.n_evaluations} evaluations, fixed seed; ± the 95 % bootstrap half-width). ST − S1 is
what a variable does through interactions, which the three-level ANOVA leaves in its residual.

{_table(["ST rank", "variable", "S1", "± S1", "ST", "± ST"], rows)}"""
    return Section("sobol", text, quick=False)


def _frf_table(r: _Results) -> Section:
    o = r.optimum
    f, idle = o.frf_hz, r.model.excitation.frequency
    designs = {"present": {}, "paper": o.values("paper"), "optimum": o.values("optimum")}
    labels = {"present": "present", "paper": "the paper's optimum", "optimum": "our optimum"}
    rows = []
    for name, values in designs.items():
        h = np.abs(o.frf[name])
        k = int(np.argmax(h))
        at_idle = abs(complex(r.ps.system(values).frf(idle)[0]))  # exactly at idle, off the plotted grid
        rows.append([labels[name], _num(at_idle * 1e3, 4), _num(f[k]), _num(h[k] * 1e3, 3)])
    text = f"""## Frequency response, present vs optimal designs (Fig. 21 analogue)

Seat vertical acceleration per unit gas torque, {_g(f[0])}–{_g(f[-1])} Hz ({len(f)} points), for the present
design, the paper's optimum and ours (`studies.optimize`).

{_table(["design", f"at {_g(idle)} Hz ((mm/s²)/(N·m))", "largest peak at (Hz)", "peak ((mm/s²)/(N·m))"], rows)}"""
    return Section("fig21_table", text)


def _paths(r: _Results) -> Section:
    p = r.paths
    names = {"present": "present", "paper": "paper's optimum", "optimum": "our optimum"}
    groups = list(p.designs[0].groups())
    rows = []
    for g in groups:
        cells = []
        for d in p.designs:
            c = d.groups()[g]
            cells.append(f"{_num(abs(c) * 1e3, 3)} ({_signed(d.share_percent(c), 1)} %)")
        rows.append([g, *cells])
    rows.append(["seat (sum of paths)", *(f"{_num(abs(d.total) * 1e3, 3)} ({_num(d.level_db)} dB)" for d in p.designs)])
    text = f"""## Transfer paths at {_g(p.frequency_hz)} Hz

What each path delivers into the free floor, as its contribution to the seat's vertical acceleration
(`studies.paths`): |contribution| in mm/s², and in brackets its projection on the total in % (the shares sum to
100; negative: it cancels part of the others). Hoses join the powertrain to the radiator and intercooler and feed
their bushings; they are no path of their own.

{_table(["path", *(names.get(d.name, d.name) for d in p.designs)], rows)}"""
    return Section("paths", text)


def _guide(r: _Results) -> Section:
    from ..studies.guide import design_guide

    text = design_guide(anova=r.doe.factorial_anova, optimum=r.optimum, paths=r.paths)
    intro = ("Derived from the results above (`studies.guide`). Its change for the paper's optimum is the fitted "
             "target of the Table 4 section; the change for our optimum is a blind prediction (`" + OUR_DESIGN + "`).")
    return Section("guide", "## Design guide\n\n" + intro + "\n\n```\n" + text + "\n```")


def _long_walk(r: _Results) -> Section:
    """The longer, thinned walk beside the report's: where the default lies when the walk goes farther."""
    long, short = r.long_spread, {row["key"]: row for row in r.spread.rows()}
    rows = []
    for row in long.rows():
        if row["model"] is None:
            continue
        s = short[row["key"]]
        rows.append([row["label"], _num(row["model"], 3), f"{_num(s['lowest'], 3)} to {_num(s['highest'], 3)}",
                     f"{s['below']} of {s['samples']}", f"{_num(row['lowest'], 3)} to {_num(row['highest'], 3)}",
                     f"{row['below']} of {row['samples']}", row["unit"]])
    def name(row):
        return row["label"].removesuffix(" (not in the tables)")

    moved = [name(row) for row in long.rows() if row["model"] is not None and row["inside"]
             and not short[row["key"]]["inside"]]
    left = [name(row) for row in long.rows() if row["model"] is not None and not row["inside"]]
    text = (f"### A longer walk (full rendering only)\n\nThe same walk kept every {LONG_WALK[1]}th of "
            f"{LONG_WALK[0] * LONG_WALK[1]} accepted steps ({len(long)} geometries, seed as above), so that it goes "
            f"farther from the default. Beside the {len(r.spread)} of the section above:\n\n"
            + _table(["prediction", "the default", f"{len(r.spread)} steps: range", "below the default",
                      f"every {LONG_WALK[1]}th of {LONG_WALK[0] * LONG_WALK[1]}: range", "below the default", "unit"],
                     rows, "lrrrrrl")
            + "\n\n" + (f"Farther out the range takes in the default for {', '.join(moved)}: the short walk had not "
                         "gone far enough. " if moved else "")
            + (f"It leaves the default outside for {', '.join(left)}: there the default sits in the corner the design "
               "claim holds it in." if left else "The default lies inside every range of the longer walk."))
    return Section("long_walk", text, quick=False)


def _design_claim(r: _Results) -> Section:
    from .tradeoff import report_section

    return Section("design_claim", report_section(samples=SPREAD_SAMPLES, spread=r.spread))


def _paper_test(r: _Results) -> Section:
    from .experiment import report_section

    return Section("paper_test", report_section(r.model))


def _band(r: _Results) -> Section:
    from ..studies.robust import band_markdown

    text = ("## The idle-speed band\n\nThe paper evaluates every design at 27.7 Hz only; idle speed wanders by "
            "±50–100 rpm with load. Present design, our optimum and the paper's optimum over the band "
            "(`suv-mj sweep`, `suv-mj whatif --rpm-band`, `suv-mj study optimize --rpm-band`):\n\n"
            + band_markdown(r.model, r.optimum, _BAND, ps=r.ps).rstrip() + "\n\n" + _band_words(r) + "\n")
    return Section("band", text)


_BAND = (780.0, 880.0)  #: the idle-speed band of the report (rpm): idle ± 50 rpm, as `suv-mj sweep` marks it


def _band_words(r: _Results) -> str:
    """Both optima as notches: the speed above idle where each gets worse than the present design."""
    from ..studies.design import DesignSpace
    from ..studies.robust import SWEEP_RPM

    o, idle = r.optimum, r.model.excitation.rpm
    space = DesignSpace(o.keys, o.present, o.lower, o.upper)
    designs = {"our optimum": np.asarray(o.optimum_ratios), "the paper's optimum": np.asarray(o.reference_ratios)}
    rpm = np.arange(idle, SWEEP_RPM[1] + 1e-9, 0.1)
    y = linear.seat_level(r.ps.model, r.ps.stacked_system(
        space.keys, space.values(np.vstack([np.ones(len(o.keys)), *designs.values()]))), rpm=rpm)[0]
    parts = []
    for k, name in enumerate(designs, 1):
        diff = y[k] - y[0]
        above = np.nonzero(diff >= 0.0)[0]
        if not len(above) or above[0] == 0:
            parts.append(f"{name} stays better than the present design from idle up to {_g(rpm[-1])} rpm")
            continue
        i = int(above[0])
        x = rpm[i - 1] + (rpm[i] - rpm[i - 1]) * (-diff[i - 1]) / (diff[i] - diff[i - 1])
        inside = " (inside the band)" if _BAND[0] <= x <= _BAND[1] else ""
        parts.append(f"{name} is worse than the present design above {_num(x, 0)} rpm{inside}")
    return ("Both optima are narrow notches tuned to the idle frequency: each beats the present design by 3 dB or "
            "more over about 100 rpm around idle only (the last column), and the level rises steeply on either side "
            "of the notch. Above idle, " + "; ".join(parts) + f" (idle {_num(idle, 0)} rpm; frequency domain, "
            "0.1 rpm steps). A design study for a real idle, whose speed wanders with load, should minimise over the "
            "band (`suv-mj study optimize --rpm-band`).")


def _ods(r: _Results) -> Section:
    o = r.ods
    w2 = (2 * math.pi * o.frequency_hz) ** 2
    rows = []
    for name, b in o.bodies.items():
        label = f"floor (largest segment: {b.segment})" if name == "floor" else name
        rows.append([label, _num(b.peak_amplitude_m * 1e6, 3), _num(b.peak_amplitude_m * w2 * 1e3, 2), str(b.point),
                     b.dominant_motion])
    text = f"""## Operating deflection shape at {_g(o.frequency_hz)} Hz

The steady response to the gas torque ({_num(o.torque_amplitude, 2)} N·m peak) on the linear path (`suv_mj.analyses.ods`):
each body's largest peak displacement over its measurement points (the corners where the paper's ODS test put
accelerometers; positions assumed, see below), the acceleration it means, and the rigid-body motion that moves
those points most.

{_table(["body", "peak displacement (µm)", "peak acceleration (mm/s²)", "at point (index)", "dominant motion"], rows, "lrrrl")}"""
    return Section("ods", text)


def _time_domain(r: _Results) -> Section:
    run, o = r.idle_run, r.optimum
    rows = [
        ["present", _num(run.level_db, 3), _num(r.seat_db, 3), _signed(run.level_db - r.seat_db, 3)],
        ["the paper's optimum", _num(o.time_domain_db["paper"], 3), _num(o.reference_db, 3),
         _signed(o.time_domain_db["paper"] - o.reference_db, 3)],
        ["our optimum", _num(o.time_domain_db["optimum"], 3), _num(o.optimum_db, 3),
         _signed(o.time_domain_db["optimum"] - o.optimum_db, 3)],
    ]
    h = list(r.frf.values())
    rel = float(np.max(np.abs(h[0] - h[1]) / np.abs(h[1])))
    text = f"""## Time domain and eq. 30 cross-checks

MuJoCo's time-domain runs (`{r.model.solver.integrator}`, {r.model.solver.steps_per_period} steps per excitation period, FFT
windows of whole periods until two agree within {_g(r.model.solver.tolerance_db)} dB) against the frequency-domain
levels; the present run {run.message}.

{_table(["design", "time domain (dB)", "frequency domain (dB)", "difference (dB)"], rows)}

{_rounding_words(run.level_db, r.seat_db, r.model.solver.tolerance_db)}

The seat FRF of the linearised MJCF and this project's re-implementation of the paper's constrained FRF (eq. 30)
agree within {_bound_within(rel, (1e-6, 1e-4, 1e-2, 1.0))} (relative) over {_g(r.frf_hz[0])}–{_g(r.frf_hz[-1])} Hz
(figure below): a cross-check on the same fitted geometry."""
    return Section("time_domain", text, quick=False)


def _rounding_words(td: float, fd: float, tolerance: float) -> str:
    """Why the same present design prints as two levels: ``suv-mj idle`` (time domain) and the frequency domain."""
    a, b = _num(td), _num(fd)
    where = (f"; printed with two decimals the two fall on either side of {_num((float(a) + float(b)) / 2, 3)} dB"
             if a != b else "")
    return (f"The present design is {_num(td, 3)} dB in the time domain, what `suv-mj idle` prints ({a} dB), and "
            f"{_num(fd, 3)} dB in the frequency domain, what `whatif`, `frf`, the tables and the README print ({b} dB). "
            f"They differ by {_signed(td - fd, 3)} dB: the FFT of a finite MuJoCo run against the exact steady state, "
            f"within the solver's {_g(tolerance)} dB convergence tolerance{where}.")


# Short names of the paper's errata (docs/errata.md); each decision below is generated.
_ERRATA = {
    1: "angular frequency of the excitation",
    2: "floor-joint stiffness units",
    3: "Table 2 vs Table 4 present values",
    4: "bounds of Table 4",
    5: "radiator mass missing from Table 4",
    6: '"L117(3^8)" is not a standard array',
    7: "axis of the gas torque",
    8: "suspension stiffness per wheel or per axle",
}


#: Where the code (not the model file) carries an erratum's decision.
_ERRATA_CODE = {
    3: ("`suv_mj/studies/design.py` (ratios)",),
    4: ("`suv_mj/studies/design.py`",),
    5: ("`radiator.mass` (Table 1)",),
    6: ("`suv_mj/studies/arrays.py`",),
    7: ("`suv_mj/dynamics/mjcf.py` (motor on the powertrain's y hinge)",),
}


def _cites(text: str, n: int) -> bool:
    return re.search(rf"erratum[: ]?{n}\b", text, re.I) is not None


def _errata(r: _Results) -> Section:
    from ..studies import arrays
    from ..studies.design import PARAMETRIC_RANGE

    m, ev = r.model, r.errata_evidence
    declared = {d.key: (d.lower, d.upper) for d in m.design}  # Table 4's bounds, as the model file declares them
    mass_bounds, stiffness_bounds = declared["radiator.mass"], declared["radiator.bushing.stiffness"]
    freq = dict(zip(r.ids, r.md.frequency_hz))
    ex = m.excitation
    rad = m.bodies["radiator"].mass
    t4 = paper.TABLE4["radiator.mass"]
    p = len(r.doe.keys)
    evidence = {
        1: f"the excitation is 2ω = 2π·{_g(ex.frequency)} Hz = {_num(2 * math.pi * ex.frequency, 2)} rad/s "
           f"(the printed {_g(paper.EQ6['two_omega_printed_rad_s'])} rad/s is 2·2π·{_g(ex.frequency)})",
        2: f"N·m/rad: floor bending / torsion at {_num(freq['floor.bending'])} / {_num(freq['floor.torsion'])} Hz "
           f"(Table 3: {_p(paper.TABLE3['floor.bending'][0])} / {_p(paper.TABLE3['floor.torsion'][0])}); read as "
           f"N·mm/rad they fall to {_num(ev['joints_literal_hz']['floor.bending'])} / "
           f"{_num(ev['joints_literal_hz']['floor.torsion'])} Hz",
        3: f"Table 2 is the present design, Table 4 applies as ratios: the intercooler on Table 2's bushings and hoses "
           f"bounces at √(Σk/m)/2π = {_num(ev['intercooler_hz']['table2'])} Hz (Table 3: "
           f"{_p(paper.TABLE3['intercooler.bounce'][0])}), on Table 4's present values at "
           f"{_num(ev['intercooler_hz']['table4'])} Hz",
        4: f"masses {_g(100 * mass_bounds[0])}–{_g(100 * mass_bounds[1])} %, stiffnesses "
           f"{_g(100 * stiffness_bounds[0])}–{_g(100 * stiffness_bounds[1])} % of present (`studies.design`); the "
           f"one-at-a-time sweep spans {_g(PARAMETRIC_RANGE[0])}–{_g(PARAMETRIC_RANGE[1])} (Fig. 19)",
        5: f"present radiator mass {_g(rad)} kg from the model file (`{m.provenance['radiator.mass']}`); Table 4's "
           f"bounds {_g(t4[1])}–{_g(t4[2])} kg are {_num(100 * t4[1] / rad, 0)}–{_num(100 * t4[2] / rad, 0)} % of it",
        6: f"the standard L27 array ({len(r.doe.l27_db)} runs; columns {', '.join(map(str, arrays.L27_COLUMNS[:p]))} "
           f"of L27(3^13)) and the full 3^{p} = {len(r.doe.factorial_db)}-run factorial as the reference",
        7: "the gas torque drives the powertrain's y hinge (pitch θ_Py), MJCF motor actuator",
        8: f"per wheel: floor bounce / pitch at {_num(freq['floor.bounce'])} / {_num(freq['floor.pitch'])} Hz; per "
           f"axle they would be {_num(ev['per_axle_hz']['floor.bounce'])} / {_num(ev['per_axle_hz']['floor.pitch'])} "
           f"Hz (Table 3: {_p(paper.TABLE3['floor.bounce'][0])} / {_p(paper.TABLE3['floor.pitch'][0])})",
    }
    rows = []
    for n, title in _ERRATA.items():
        cited = [f"decision `{k}`" for k, v in m.decisions.items() if _cites(v, n)]
        cited += [f"`{k}`" for k, v in m.provenance.items() if _cites(v, n)]
        rows.append([str(n), title, evidence[n], ", ".join(cited + list(_ERRATA_CODE.get(n, ())))])
    text = f"""## Errata and decisions

### Errata of the paper (see `docs/errata.md`)

Each decision with the evidence for it (computed on this model) and where the model file cites it.

{_table(["#", "erratum", "decision and evidence", "cited by"], rows, "rlll")}

### Decisions (`[decisions]` of the model file)

{_table(["decision", "as written in the model file"], ([f"`{k}`", v] for k, v in m.decisions.items()), "ll")}"""
    return Section("errata", text)


def _leaf_values(model: Model) -> dict[str, str]:
    """Every numeric leaf as text in SI with its unit, through the model's own round-trip writer."""
    doc = tomllib.loads(dumps(model))
    out = {}
    for key in model.values:
        node = doc
        for part in key.split("."):
            node = node[part]
        if not isinstance(node, dict):
            continue
        v = node["value"]
        if isinstance(v, str):
            num, _, unit = v.partition(" ")
            out[key] = f"{significant(float(num), 6)} {unit}".strip()
        else:
            out[key] = f"{_array(v)} {node.get('unit', '')}".strip()
    return out


def _assumptions(r: _Results) -> Section:
    m, cal = r.model, r.calibration
    values = _leaf_values(m)

    def rows(pred):
        return [[f"`{k}`", values[k].replace("|", "\\|"), src] for k, src in m.provenance.items()
                if k in values and pred(src)]

    calibrated = rows(lambda s: s.startswith("calibrated"))
    assumed = rows(lambda s: re.search(r"\bassumed\b", s) is not None)
    errata = rows(lambda s: re.search(r"\berratum\b", s, re.I) is not None)
    excluded = ", ".join(f"`{k}`" for k in cal.exclude) or "none"
    excluded5 = ", ".join(f"`{k}`" for k in cal.exclude_table5) or "none"
    text = f"""## Assumptions, calibration and provenance (from the model file)

Every value of the model file whose provenance is an erratum, a calibration or an assumption, in SI units as the
model holds it, with its provenance as written.

### Calibration

The unpublished geometry is fitted to Table 3's simulation column (±{_g(100 * cal.table3_tolerance)} %) and, with
Table 4's ratios applied, to Table 5's optimal column (±{_g(100 * cal.table5_tolerance)} %) and to the paper's
design claim (claim weight {_g(cal.claim_weight)}), from the priors and bounds of `models/calibration.toml` (seed
{cal.seed}); the fit, its identifiability and the feasibility of the excluded modes are in
[models/CALIBRATION.md]({_MD_LINK_TO_CALIBRATION}).

- Excluded from Tables 3 and 5: {excluded} — {cal.exclude_reason}: the feasibility section of
  [models/CALIBRATION.md]({_MD_LINK_TO_CALIBRATION}) refits with them put back.
- Excluded from Table 5 only: {excluded5} — see "Why {excluded5} is not fitted in Table 5" in the Table 5 section
  above.

{_table(["key", "value (SI)", "provenance"], calibrated, "lll")}

### Values that follow an erratum

{_table(["key", "value (SI)", "provenance"], errata, "lll")}

### Assumptions (not published)

{_table(["key", "value (SI)", "provenance"], assumed, "lll")}"""
    return Section("assumptions", text)


def _figure(key: str, title: str, name: str, caption: str) -> Section:
    return Section(key, f"![{title}]({name})\n\n*{caption}*", quick=False)


# ------------------------------------------------------------------------------------------ figures
def _png(fig) -> bytes:
    from ..util.figures import to_png

    # No software/date metadata: the same numbers give the same bytes, so git sees no change.
    return to_png(fig, FIGURE_DPI, metadata={"Software": None})


def _figures(r: _Results) -> dict[str, bytes]:
    from ..analyses.plots import frf_figure

    figs = {
        "fig18_added_mass.png": r.added_mass.plot(),
        "fig19_parametric.png": r.parametric.plot(),
        "fig20_anova.png": r.doe.plot(),
        "fig21_frf.png": r.optimum.plot(),
        "sensitivity.png": r.sensitivity.plot(),
        "paths.png": r.paths.plot(),
    }
    fig = frf_figure(r.frf_hz, r.frf, r.model.excitation.frequency)
    ax = fig.axes[0]
    ax.set_title("Seat FRF: MuJoCo vs the paper's constrained Lagrange model (eq. 30)")
    ax.get_lines()[1].set_linestyle("--")  # the curves coincide: dashes let the one beneath show
    ax.legend()
    figs["frf_mujoco_lagrange.png"] = fig
    return {name: _png(f) for name, f in figs.items()}


# ------------------------------------------------------------------------------------------ README
def _readme(r: _Results, found=()) -> str:
    freq = dict(zip(r.ids, r.md.frequency_hz))
    o, cal = r.optimum, r.calibration
    rows = [[f"`{mid}`", _p(sim), _p(exp), _num(freq[mid]), _pct(freq[mid], sim),
             "not fitted (excluded)" if mid in cal.exclude else "fitted target"]
            for mid, (sim, exp) in paper.TABLE3.items()]
    err5 = _table5_errors(r)
    excluded5 = tuple(cal.exclude) + tuple(cal.exclude_table5)
    rows5 = [[f"`{mid}`", _p(opt), _num(o.modes_hz["paper"][mid]), _pct(o.modes_hz["paper"][mid], opt),
              _status(mid, err5[mid], cal.table5_tolerance, excluded5)] for mid, opt in paper.TABLE5_OPTIMAL.items()]
    missed = [m for m in _fitted_modes(cal, "table5") if abs(err5[m]) > cal.table5_tolerance]
    ref = _g(r.model.seat.level_reference * 1e6)
    roll_words = "; ".join(
        f"Table 4's ratios raise it ×{_num(o.modes_hz['paper'][k] / o.modes_hz['present'][k], 3)} in this model, Table 5 "
        f"asks ×{_num(paper.TABLE5_OPTIMAL[k] / paper.TABLE3[k][0], 3)}" for k in cal.exclude_table5)
    return f"""{_table(["mode (Table 3)", "paper simulation (Hz)", "paper experiment (Hz)", "ours, MuJoCo (Hz)",
                        "ours vs simulation", "in the calibration"], rows, "lrrrrl")}

{_table(["mode (Table 5)", "paper, optimal design (Hz)", "ours, the paper's optimum (Hz)", "ours vs paper",
         f"calibration (±{_g(100 * cal.table5_tolerance)} %)"], rows5, "lrrrl")}

Table 5's misses: {", ".join(f"`{m}` {_signed(100 * err5[m], 1)} %" for m in missed) or "none"}, the price of the
design claim (the report's Table 5 section and `models/CALIBRATION.md`). Spreads: the lowest and highest over the
{_n_spread(r)} alternative geometries that fit the tables as well (the report's headline).

- Seat level at {_g(r.model.excitation.frequency)} Hz, present design: **{_num(r.seat_db)} dB** re {ref} µm/s² (frequency
  domain; other geometries {_range(_spread_of(r, "seat_level_db"))}). `suv-mj idle` prints the time-domain level, a few
  thousandths of a dB apart (the report's time-domain section). This project's re-implementation of the paper's
  Lagrange formulation (eq. 30) gives {_num(r.lagrange_seat_db)} dB on the same fitted geometry: a cross-check, not a
  published value.
- The paper's optimum (`--design {PAPER_DESIGN}`, Table 4's exact ratios applied to Table 2, erratum 3):
  {_num(o.reference_db)} dB ({_signed(o.reference_db - o.baseline_db)} dB), a fitted target: the default model is
  calibrated to the paper's −9 dB (claim weight {_g(cal.claim_weight)}); other geometries
  {_range(_spread_of(r, "paper_optimum_delta_db"), change=True)}.
- Our optimum in Table 4's box (`--design {OUR_DESIGN}`): {_num(o.optimum_db)} dB ({_signed(o.delta_db)} dB), a
  blind prediction that nothing measured can test (`{OUR_DESIGN}`; its design held fixed, other geometries
  {_range(_spread_of(r, "our_optimum_delta_db"), change=True)}).
- Not fitted by the calibration: {", ".join(f"`{k}`" for k in cal.exclude)} (Tables 3 and 5: out of reach with
  plausible geometry), {", ".join(f"`{k}`" for k in cal.exclude_table5)} (Table 5: {roll_words}; the report's Table 5 section).""" + (
        "" if not found else "\n- The paper's figure claims, beside this model (the report's section \"The paper's claims, one by "
        "one\"; no target uses them): " + _claim_counts(found) + "; it disagrees on "
        + ("; ".join(c.figure for c in found if c.verdict == "disagrees") or "none") + ".")


def replace_block(text: str, block: str, where: str = "README.md", *,
                  markers: tuple[str, str] = (README_BEGIN, README_END)) -> str:
    """:func:`suv_mj.util.blocks.replace_block` with the reproduction block's markers and :class:`ReportError`."""
    return blocks.replace_block(text, block, where, markers=markers, error=ReportError)


def readme_block(text: str, where: str = "README.md", *,
                 markers: tuple[str, str] = (README_BEGIN, README_END)) -> str:
    """:func:`suv_mj.util.blocks.read_block` with the reproduction block's markers and :class:`ReportError`."""
    return blocks.read_block(text, where, markers=markers, error=ReportError)


def refresh_readme(path: str | Path, block: str, *, markers: tuple[str, str] = (README_BEGIN, README_END)) -> bool:
    """:func:`suv_mj.util.blocks.refresh_block` with the reproduction block's markers and :class:`ReportError`."""
    return blocks.refresh_block(path, block, markers=markers, error=ReportError)


def parse_sections(markdown: str) -> dict[str, str]:
    """The marked sections of a rendered report, key → text (what the staleness test compares).

    Parameters
    ----------
    markdown : str
        A rendered ``REPRODUCTION.md`` (:attr:`Report.markdown` or the committed file).
    """
    return {m["key"]: m["body"] for m in _SECTION.finditer(markdown)}


# ------------------------------------------------------------------------------------------ build
def build(model: Model, *, quick: bool = False, calibration=None,
          progress: Callable[[str], None] | None = None) -> Report:
    """Run the analyses and studies on ``model`` and render the reproduction report.

    Parameters
    ----------
    model : Model
        The model (normally the shipped ``models/suv_idle.toml``).
    quick : bool
        Leave out what is slow — the figures, the Sobol indices (SALib), the MuJoCo time-domain runs. Every
        section a quick rendering has is identical to the full rendering's (same seeds, same code path).
    calibration : suv_mj.calibration.spec.Calibration, optional
        Where the targets, tolerances and exclusions come from; default ``models/calibration.toml``.
    progress : callable, optional
        Called with one line per stage (the CLI prints them on stderr).

    Returns
    -------
    Report
        Markdown, figures as PNG bytes, the README block and the headline numbers; :meth:`Report.write` saves it.
    """
    from ..calibration.spec import load_calibration
    from ..studies.optimize import shared_searches

    say = progress or (lambda msg: None)
    cal = load_calibration() if calibration is None else calibration
    with shared_searches():  # the design claim's summary searches the shipped model's box again: once is enough
        r = _compute(model, quick=quick, calibration=cal, say=say)
    from . import report_figures  # the pictures of the model: their own module

    pictures = report_figures.figure_data(r)
    from . import figure_claims

    found = figure_claims.claims(r)  # the paper's figure claims beside ours: never targets
    sections = [_header(r), _verdict(r, found), _headline(r), _table3(r), _table4(r), _table5(r, pictures), _eq6(r),
                _added_mass(r)]
    if not quick:
        sections.append(_figure("fig18", "Fig. 18 analogue", "fig18_added_mass.png",
                                "Seat level against the added block mass (Fig. 18 analogue)."))
    sections.append(_parametric(r))
    if not quick:
        sections.append(_figure("fig19", "Fig. 19 analogue", "fig19_parametric.png",
                                "Seat level along each one-at-a-time sweep (Fig. 19 analogue)."))
    sections.append(_anova(r))
    if not quick:
        sections += [_figure("fig20", "Fig. 20 analogue", "fig20_anova.png",
                             "ANOVA shares, L27 beside the full factorial (Fig. 20 analogue)."),
                     _sobol(r),
                     _figure("sensitivity_fig", "Sensitivity", "sensitivity.png",
                             "ANOVA shares beside Sobol' first-order and total indices.")]
    sections.append(_frf_table(r))
    if not quick:
        sections.append(_figure("fig21", "Fig. 21 analogue", "fig21_frf.png",
                                "Seat FRF of the present design, our optimum and the paper's optimum (Fig. 21 analogue)."))
    sections += [_paths(r)]
    if not quick:
        sections.append(_figure("paths_fig", "Transfer paths", "paths.png",
                                "Path contributions along the seat response, and the forces into the floor."))
    sections += [_guide(r), _ods(r), Section("claims", figure_claims.markdown(found)), _band(r), _design_claim(r)]
    if not quick:
        sections.append(_long_walk(r))
    sections.append(_paper_test(r))
    if not quick:
        sections += [_time_domain(r),
                     _figure("frf_check", "FRF cross-check", "frf_mujoco_lagrange.png",
                             "Seat FRF: the linearised MJCF against this project's re-implementation of the paper's constrained FRF (eq. 30), a cross-check.")]
    if not quick:
        sections += report_figures.sections(Section, _figure)
    side = six_dof.side_by_side(model)  # what the paper's 3-DOF powertrain hides
    sections += [Section("six_dof", six_dof.markdown(side)), _errata(r), _assumptions(r)]
    rendering = ("*Quick rendering (`--quick`): the figures, the Sobol indices and the time-domain runs are left "
                 f"out; `{REGENERATE}` writes them all.*\n" if quick else
                 "*Full rendering: all sections and figures.*\n")
    parts = [sections[0].render(), rendering] + [s.render() for s in sections[1:]]
    markdown = "\n".join(parts)
    figures = {} if quick else {**_figures(r), **{k: _png(f) for k, f in report_figures.figures(pictures).items()}}
    return Report(markdown, MappingProxyType(figures), tuple(sections), _readme(r, found), _headline_json(r), quick,
                  six_dof.readme_block(side), report_figures.data_text(pictures))


def _headline_json(r: _Results) -> dict:
    o = r.optimum
    freq = dict(zip(r.ids, r.md.frequency_hz))
    lag = dict(zip(r.ids, r.lagrange_hz))
    return {
        "model_digest": r.model.digest,
        "frequency_hz": r.model.excitation.frequency,
        "seat_level_db": r.seat_db,
        "lagrange_seat_level_db": r.lagrange_seat_db,
        "optimum_db": o.optimum_db,
        "optimum_delta_db": o.delta_db,
        "paper_optimum_db": o.reference_db,
        "paper_optimum_delta_db": o.reference_db - o.baseline_db,
        "spread_range": {k: list(p) for k in ("seat_level_db", "paper_optimum_delta_db", "our_optimum_delta_db")
                         if (p := _spread_of(r, k)) is not None},
        "table3": {mid: {"paper_simulation_hz": sim, "paper_experiment_hz": exp, "frequency_hz": float(freq[mid]),
                         "lagrange_frequency_hz": float(lag[mid])} for mid, (sim, exp) in paper.TABLE3.items()},
    }
