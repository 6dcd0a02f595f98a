"""The trade-off between the modal tables and the paper's design claim: a Pareto front over the claim's weight.

Each point of the front is the calibration refitted with the claim (−9 dB at the seat for Table 4's
optimum, cabin floor ≤ −7 dB) at one weight. The front is traced by continuation from the two shipped
calibrations: one branch starts from the modal-only model's geometry (the prior without one) at weight 0 and
walks up, the other from the model's own geometry (fitted with the claim) at the largest weight and walks down
until the first branch fits better, each fit warm-started from the branch's previous weight; at each weight the
better of the two is kept. Each
fit is kept as it completes (a checkpoint per weight and branch), so an interrupted sweep resumes. Each point
records the worst Table 3 / Table 5 error, the claim's measures and the optimal design's radiator and
intercooler bounce frequencies, which carry the conflict.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..calibration.fit import least_squares_fit, residuals, start_key
from ..calibration.geometry import apply, current
from ..calibration.spec import Calibration
from ..calibration.targets import frequencies
from ..model import Model, ParamSet
from ..util.numbers import fixed, signed
from .targets import optimal_design, paper_targets

__all__ = ["SECTION", "WEIGHTS", "ParetoFront", "ParetoPoint", "bushing_sweep", "calibration_notes",
           "admitted_spread", "front_differences", "implied_hose_share", "mechanism", "pareto", "point", "report_section", "section",
           "write_front"]

#: The claim weights swept by default: 0 is the modal-only calibration.
WEIGHTS = (0.0, 0.1, 0.3, 0.5, 0.7, 1.0, 3.0, 10.0)
#: The two continuations of the sweep, in the order they run: from the modal-only geometry up, from the claim down.
BRANCHES = ("modal", "claim")


@dataclass(frozen=True)
class ParetoPoint:
    """One calibration of the sweep: errors (fractions), claim measures (dB), optimum frequencies (Hz), the fit's
    cost and the branch (``modal`` or ``claim``) whose fit it is."""

    weight: float
    table3_max: float
    table5_max: float
    table5_radiator_bounce: float
    table5_intercooler_bounce: float
    seat_delta_db: float
    floor_delta_db: float
    seat_spread_db: float
    radiator_bounce_opt_hz: float
    intercooler_bounce_opt_hz: float
    x: tuple[float, ...]
    cost: float = 0.0
    branch: str = ""

    @property
    def claim_distance_db(self) -> float:
        """How far the point is from the claim: max(|seat change + 9 dB|, cabin-floor change above −7 dB)."""
        return max(abs(self.seat_delta_db + 9.0), self.floor_delta_db + 7.0)


def point(model: Model, calib: Calibration, x: Sequence[float], weight: float, *, cost: float = 0.0,
          branch: str = "") -> ParetoPoint:
    """Evaluate the geometry ``x`` (``calib.fitted`` order): the row of the front it gives."""
    from .claim import claim

    m = apply(model, calib.fitted, x)
    targets = paper_targets(calib)
    ev = targets.evaluate(m, extra=False)
    (t3, t5), (r3, r5) = (t.fitted for t in targets.tables), ev.errors()
    opt = frequencies(optimal_design(m))
    c = claim(m, ev.system)
    k5 = list(targets.tables[1].hz)
    return ParetoPoint(float(weight), float(np.max(np.abs(r3[t3]))), float(np.max(np.abs(r5[t5]))),
                       float(r5[k5.index("radiator.bounce")]), float(r5[k5.index("intercooler.bounce")]),
                       c.seat_delta_db, c.floor_delta_db, c.seat_spread_db, opt["radiator.bounce"],
                       opt["intercooler.bounce"], tuple(float(v) for v in x), float(cost), branch)


@dataclass(frozen=True)
class ParetoFront:
    """The sweep's points, weight ascending. Follows the result contract (``util/results.py``)."""

    points: tuple[ParetoPoint, ...]

    def to_dict(self) -> dict:
        return {"points": [{**p.__dict__, "x": list(p.x)} for p in self.points]}

    def save(self, folder: str | Path) -> Path:
        """Write ``pareto.json`` and ``pareto.png`` into ``folder``; returns ``folder``."""
        from ..util.figures import save_figure
        from ..util.io import atomic_write_text

        folder = Path(folder)
        atomic_write_text(folder / "pareto.json", json.dumps(self.to_dict(), indent=1) + "\n")
        save_figure(self.plot(), folder / "pareto.png", dpi=110)
        return folder

    @classmethod
    def load(cls, path: str | Path) -> "ParetoFront":
        doc = json.loads(Path(path).read_text())
        return cls(tuple(ParetoPoint(**{**p, "x": tuple(p["x"])}) for p in doc["points"]))

    def table(self) -> str:
        """Markdown table of the front (generated; CALIBRATION.md and the report embed it)."""
        lines = ["| claim weight | worst Table 3 error | worst Table 5 error | Table 5 radiator bounce "
                 "| Table 5 intercooler bounce | seat Δ (dB) | cabin floor Δ (dB) | seat Δ spread, 5 cm (dB) "
                 "| optimum radiator / intercooler bounce (Hz) |", "|---|---|---|---|---|---|---|---|---|"]
        for p in self.points:
            lines.append(f"| {p.weight:g} | {fixed(100 * p.table3_max)} % | {fixed(100 * p.table5_max)} % "
                         f"| {signed(100 * p.table5_radiator_bounce, 1)} % | {signed(100 * p.table5_intercooler_bounce, 1)} % "
                         f"| {signed(p.seat_delta_db)} | {signed(p.floor_delta_db)} | {fixed(p.seat_spread_db)} "
                         f"| {fixed(p.radiator_bounce_opt_hz, 1)} / {fixed(p.intercooler_bounce_opt_hz, 1)} |")
        return "\n".join(lines) + "\n"

    def plot(self, ax=None, tolerances: tuple[float, float] | None = None):
        """Figure: modal evidence (worst Table 3 / Table 5 errors) against the distance from the claim, each point
        named by its claim weight, the tables' tolerances (``tolerances``, fractions; default the shipped
        calibration's) drawn and named."""
        from ..util.figures import subplots

        if tolerances is None:
            from ..calibration.spec import load_calibration

            c = load_calibration()
            tolerances = (c.table3_tolerance, c.table5_tolerance)
        own = ax is None
        fig, ax = subplots(ax, figsize=(7.2, 4.8), constrained_layout=True)
        d = [p.claim_distance_db for p in self.points]
        ax.plot(d, [100 * p.table5_max for p in self.points], "o-", color="C0", label="worst Table 5 error")
        ax.plot(d, [100 * p.table3_max for p in self.points], "s--", color="C1", label="worst Table 3 error")
        ax.axhline(100 * tolerances[1], color="C0", lw=0.7, ls=":", label=f"Table 5 tolerance ({fixed(100 * tolerances[1], 0)} %)")
        ax.axhline(100 * tolerances[0], color="C1", lw=0.7, ls=":", label=f"Table 3 tolerance ({fixed(100 * tolerances[0], 0)} %)")
        span_x = max(d) - min(d) or 1.0
        span_y = max(100 * p.table5_max for p in self.points) or 1.0
        labels: list[tuple[float, float, list[str]]] = []  # weights whose points nearly coincide share one label
        for p, x in zip(self.points, d):
            y = 100 * p.table5_max
            near = [lab for lab in labels if abs(lab[0] - x) < 0.06 * span_x and abs(lab[1] - y) < 0.08 * span_y]
            if near:
                near[0][2].append(f"{p.weight:g}")
            else:
                labels.append((x, y, [f"{p.weight:g}"]))
        for x, y, ws in labels:
            ax.annotate("claim weight " + ", ".join(ws), (x, y), textcoords="offset points", xytext=(6, 2),
                        fontsize=7, va="bottom")
        ax.set_xlim(min(d) - 0.04 * span_x, max(d) + 0.3 * span_x)  # room for the names at the right
        ax.set_ylim(0, 1.12 * span_y)
        ax.set_xlabel("distance from the claim: max(|seat change + 9|, cabin-floor change + 7) (dB)", fontsize=9)
        ax.set_ylabel("frequency error (%)")
        ax.set_title("Modal tables vs the design claim (fitted modes)")
        if own:
            fig.legend(loc="outside lower center", ncols=2, fontsize=8)
        else:
            ax.legend(fontsize=8)
        return fig


def front_differences(shipped: ParetoFront, rerun: ParetoFront) -> list[str]:
    """Where ``rerun`` differs from ``shipped`` beyond the sweep's reproduction tolerances, point by point: the
    errors, the claim's measures (dB; the seat's change and spread near a nodal line to 1.5 times that spread) and the
    optimum's bounce frequencies (Hz), :mod:`suv_mj.calibration.reproducibility`; empty when the fronts agree."""
    from ..calibration import reproducibility as tol

    a = {p.weight: p for p in shipped.points}
    b = {p.weight: p for p in rerun.points}
    if sorted(a) != sorted(b):
        return [f"weights: {sorted(a)} shipped, {sorted(b)} rerun"]
    out = []
    for w in sorted(a):
        seat = tol.seat_tolerance_db(max(a[w].seat_spread_db, b[w].seat_spread_db))
        groups = ((("table3_max", "table5_max", "table5_radiator_bounce", "table5_intercooler_bounce"),
                   tol.SWEEP_ERROR_TOLERANCE), (("floor_delta_db",), tol.SWEEP_LEVEL_TOLERANCE_DB),
                  (("seat_delta_db", "seat_spread_db"), seat),
                  (("radiator_bounce_opt_hz", "intercooler_bounce_opt_hz"), tol.SWEEP_FREQUENCY_TOLERANCE_HZ))
        for keys, t in groups:
            out += tol.differences({k: getattr(a[w], k) for k in keys}, {k: getattr(b[w], k) for k in keys}, t,
                                   f"weight {w:g}: ")
    return out


def pareto(model: Model, calib: Calibration, weights: Sequence[float] = WEIGHTS, *, modal: Model | None = None,
           max_nfev: int = 60, progress: Callable[[str], None] | None = None, checkpoint: str | Path | None = None,
           bar: bool = False, workers: int = 1) -> ParetoFront:
    """Trace the front by continuation from two geometries (module docstring); the better fit per weight is kept.

    The modal branch walks up through every weight; the claim branch walks down and stops at the first weight
    where the modal branch's fit is the better one (below it the claim's basin only loses more: its advantage is
    the claim, whose weight falls).

    Parameters
    ----------
    model : Model
        The model whose unpublished quantities are fitted; its own geometry starts the ``claim`` branch.
    calib : Calibration
        The calibration; its ``claim_weight`` is replaced by each weight in turn.
    weights : sequence of float
        Claim weights (0: Tables 3 and 5 only).
    modal : Model, optional
        The modal-only calibration, whose geometry starts the ``modal`` branch (default: the prior).
    max_nfev : int
        Residual evaluations per fit.
    progress : callable, optional
        Called with one line per finished fit, with the time left estimated from the fits so far.
    checkpoint : path, optional
        A JSON-lines file that gets each fit as it completes; fits already in it (same model, settings, weight
        and start) are not run again, so an interrupted sweep resumes.
    bar : bool
        Show a tqdm progress bar on stderr (fits done, time left).
    workers : int
        Processes for each fit's finite differences (:class:`~suv_mj.calibration.pool.ResidualPool`).
    """
    from ..calibration.checkpoint import Checkpoint
    from ..calibration.pool import ResidualPool

    ws = sorted({float(w) for w in weights})
    lo, hi = calib.bounds()
    anchors = {"claim": np.clip([current(model, p) for p in calib.fitted], lo, hi),
               "modal": np.clip([current(modal, p) for p in calib.fitted], lo, hi) if modal is not None
               else calib.prior()}
    order = {"modal": ws, "claim": ws[::-1]}
    base = paper_targets(calib)
    done = Checkpoint(checkpoint)
    total, finished, spent, fitted = 2 * len(ws), 0, 0.0, 0
    pbar = None
    if bar:
        from tqdm import tqdm

        pbar = tqdm(total=total, unit="fit", desc="pareto", leave=False, dynamic_ncols=True)
    fits: dict[tuple[str, float], tuple[np.ndarray, float]] = {}
    for branch in BRANCHES:
        x = anchors[branch]
        for w in order[branch]:
            c, targets = replace(calib, claim_weight=w), base.with_weight(w)
            k = start_key(model, c, targets, x, max_nfev)
            rec = done.get(k)
            t0 = time.perf_counter()
            if rec is not None:
                x, cost, note = np.array(rec["x"], dtype=float), float(rec["cost"]), " (from the checkpoint)"
            else:
                fun = lambda y, c=c, targets=targets: residuals(model, c, y, targets=targets)  # noqa: E731
                with ResidualPool(fun, workers) as pool:
                    sol = least_squares_fit(fun, x, lo, hi, max_nfev, pool)
                x, cost, note = sol.x, float(sol.cost), ""
                done.add(k, {"branch": branch, "weight": w, "x": x.tolist(), "cost": cost, "evaluations": int(sol.nfev),
                             "status": int(sol.status), "seconds": round(time.perf_counter() - t0, 1)})
                spent += time.perf_counter() - t0
                fitted += 1
            fits[(branch, w)] = (x, cost)
            finished += 1
            stop = branch == "claim" and fits[("modal", w)][1] < cost and w != ws[0]
            if stop:  # the modal branch fits the lower weights better: the claim branch ends here
                total = finished
            if pbar is not None:
                pbar.total = total
                pbar.update(1)
            if progress:
                left = (total - finished) * spent / fitted if fitted else 0.0
                if pbar is not None:  # the line above the bar, not through it
                    pbar.clear()
                progress(f"{branch} branch, weight {w:g}: cost {cost:.4g}{note}; {finished}/{total} fits, "
                         f"about {fixed(left / 60, 0)} min left" + ("; the modal branch is better from here down"
                                                                     if stop else ""))
                if pbar is not None:
                    pbar.refresh()
            if stop:
                break
    if pbar is not None:
        pbar.close()
    pts = []
    for w in ws:
        branch = min((b for b in BRANCHES if (b, w) in fits), key=lambda b: fits[(b, w)][1])  # a tie: modal
        x, cost = fits[(branch, w)]
        pts.append(point(model, calib, x, w, cost=cost, branch=branch))
    if not all(math.isfinite(p.seat_delta_db) for p in pts):  # pragma: no cover - a degenerate geometry
        raise ValueError("a point of the front is not finite")
    return ParetoFront(tuple(pts))


#: The heading that starts the generated Pareto section of CALIBRATION.md (everything after it is generated).
SECTION = "## Trade-off: the modal tables against the design claim (generated)"


def calibration_notes(calibration_path: str | Path) -> Path:
    """Where the calibration report of ``calibration_path`` goes: CALIBRATION.md, or CALIBRATION_<name>.md."""
    p = Path(calibration_path)
    return p.with_name(f"CALIBRATION_{p.stem[12:]}.md" if p.stem.startswith("calibration_") else "CALIBRATION.md")


def implied_hose_share() -> float:
    """Share of the radiator's present bounce stiffness in its hoses that Table 5's 19.4 → 26.7 Hz implies.

    One degree of freedom: f² ∝ (k_b + k_h)/m; Table 4 doubles k_b, scales the hoses by their stiffness-
    weighted ratio ρ and the mass by μ, so (26.7/19.4)² μ = (2 k_b + ρ k_h)/(k_b + k_h), solved for
    k_h/(k_b + k_h) with Table 2's hose stiffnesses weighting ρ.
    """
    from . import tables as paper

    r2 = (paper.TABLE5_OPTIMAL["radiator.bounce"] / paper.TABLE3["radiator.bounce"][0]) ** 2
    mu = paper.TABLE4_RATIOS["radiator.mass"]
    ku, kl = 5.0, 12.8  # Table 2 (N/mm): upper and lower radiator hoses
    rho = (ku * paper.TABLE4_RATIOS["radiator.hose_upper.stiffness"]
           + kl * paper.TABLE4_RATIOS["radiator.hose_lower.stiffness"]) / (ku + kl)
    h_over_b = (2 - r2 * mu) / (r2 * mu - rho)
    return h_over_b / (1 + h_over_b)


def mechanism(model: Model) -> dict[str, tuple[float, float]]:
    """Seat and cabin-floor change (dB) of each Table 4 ratio alone, and of the radiator's and intercooler's sets."""
    from . import tables as paper
    from .claim import claim

    out = {k: claim(model, ratios={k: r}) for k, r in paper.TABLE4_RATIOS.items()}
    for part in ("radiator", "intercooler"):
        out[f"{part} (all its ratios)"] = claim(model, ratios={k: r for k, r in paper.TABLE4_RATIOS.items()
                                                               if k.startswith(part + ".")})
    out["all (the paper's optimum)"] = claim(model)
    return {k: (c.seat_delta_db, c.floor_delta_db) for k, c in out.items()}


def bushing_sweep(model: Model, factors: Sequence[float] = (1.0, 1.4, 1.6, 1.8, 1.9, 2.0, 2.1, 2.2, 2.4, 2.8)
                  ) -> list[tuple[float, float, float, float]]:
    """(ratio, seat change dB, cabin-floor change dB, radiator bounce Hz) for the radiator bushings scaled alone."""
    from .claim import claim

    rows = []
    for f in factors:
        c = claim(model, ratios={"radiator.bushing.stiffness": f})
        hz = frequencies(model.with_params(ParamSet.scaled(model, {"radiator.bushing.stiffness": f})))["radiator.bounce"]
        rows.append((float(f), c.seat_delta_db, c.floor_delta_db, hz))
    return rows


def section(front: ParetoFront, figure: str = "pareto.png", default: Model | None = None,
            modal: Model | None = None) -> str:
    """The generated Markdown section: the table, the figure, the conflicts the front shows and, given both
    shipped models, the mechanism and the measurement that decides between them."""
    from .claim import CLAIM_DB, FLOOR_BOUND_DB, FLOOR_ORIGIN, SEAT_SLACK_DB

    seat_ok = [p for p in front.points if abs(p.seat_delta_db - CLAIM_DB) <= SEAT_SLACK_DB]
    meets = [p for p in seat_ok if p.floor_delta_db <= FLOOR_BOUND_DB]
    seat_only = [p for p in seat_ok if p.floor_delta_db > FLOOR_BOUND_DB]
    lines = [SECTION, "", "Each row refits the calibration with the claim's residuals weighted as shown; weight 0 fits "
             "Tables 3 and 5 only. The front is traced by continuation from the two shipped calibrations (the "
             "modal-only model's geometry walking up from 0, the default's walking down from the largest weight "
             "until the first fits better, each fit started from its branch's previous row), and each row is the "
             "better fit. "
             "Errors are over the fitted modes; the figure's distance from the claim is max(|seat change + 9 dB|, "
             "cabin-floor change + 7 dB). The cabin-floor target, <= -7 dB, is " + FLOOR_ORIGIN + "; the fit aims at "
             "`floor_claim_db` of the calibration file, a little below it, because its one-sided penalty stops "
             "short of its aim. Regenerate with `suv-mj calibrate --pareto`.", "", front.table(),
             f"![Pareto front]({figure})", ""]
    rng = lambda v: f"{fixed(min(v), 1)}" if f"{fixed(min(v), 1)}" == f"{fixed(max(v), 1)}" else f"{fixed(min(v), 1)}-{fixed(max(v), 1)}"  # noqa: E731
    if meets:
        rad = [p.radiator_bounce_opt_hz for p in meets]
        ic = [p.intercooler_bounce_opt_hz for p in meets]
        lines.append(f"Every model of the front that meets the claim both ways (seat within 1 dB of -9 dB, cabin "
                     f"floor <= -7 dB; {len(meets)} of {len(front.points)}) puts the optimal design's radiator "
                     f"bounce at {rng(rad)} Hz, where Table 5 says 26.7 Hz, and its intercooler bounce at "
                     f"{rng(ic)} Hz, where Table 5 says 28.9 Hz: its worst Table 5 error is "
                     f"{fixed(100 * min(p.table5_max for p in meets), 1)} % or more, while Table 3 stays within "
                     f"{fixed(100 * max(p.table3_max for p in meets))} %.")
    else:
        lines.append("No model of the front meets the claim both ways (seat within 1 dB of -9 dB and cabin "
                     "floor <= -7 dB).")
    if seat_only:
        lines += ["", "Models that reach the seat-point claim but not the cabin floor: " + "; ".join(
            f"weight {p.weight:g}: floor {signed(p.floor_delta_db, 1)} dB, seat change moving by {fixed(p.seat_spread_db)} dB "
            f"under 5 cm seat moves, Table 5 worst {fixed(100 * p.table5_max, 1)} %" for p in seat_only) + "."]
        modal_ok = [p for p in seat_only if p.table5_max <= 0.03]
        if modal_ok and all(p.seat_spread_db > 1.0 for p in modal_ok):
            lines.append("Those that keep Table 5 within 3 % do it with the seat near a nodal line of the floor's "
                         "27.7 Hz shape (the seat change moves by more than 1 dB within 5 cm): the seat point "
                         "alone fakes the claim, which is why it is measured over the cabin floor as well.")
    share = implied_hose_share()
    lines += ["", "Why they conflict. Above its bounce frequency the radiator moves in antiphase with the front "
              "end it sits on, and the force of its bushings works against the engine's force through the mounts; "
              "below it, in phase, the two add up. The paper's optimum lowers the seat level only if it puts the "
              "radiator bounce a little above the idle frequency (27.7 Hz), and with the engine not driving the "
              "radiator vertically (hoses with a fore-aft line of action). Table 5 puts it at 26.7 Hz, just below "
              f"idle, and its small rise (26.7/19.4 = {fixed(26.7 / 19.4, 3)} for doubled bushings) says, with one "
              f"degree of freedom, that the hoses carry {fixed(100 * share, 0)} % of the radiator's bounce stiffness, "
              "i.e. hoses with a vertical line of action, which drive the radiator from the engine. Either of "
              "these makes doubling the bushings raise the seat level instead."]
    if default is not None:
        lines += ["", "### The radiator bushings alone (default model)", "",
                  "| bushing stiffness ratio | seat change (dB) | cabin-floor change (dB) | radiator bounce (Hz) |",
                  "|---|---|---|---|"]
        for f, seat, floor, hz in bushing_sweep(default):
            lines.append(f"| {fixed(f, 1)} | {signed(seat)} | {signed(floor)} | {fixed(hz)} |")
        lines += ["", "The level falls steeply where the radiator bounce passes 1-2 Hz above the idle frequency: "
                  "the paper's optimum sits on the flank of that notch, so the 9 dB hangs on the bushing "
                  "stiffness to within a few per cent."]
    if default is not None and modal is not None:
        from .discriminate import decisive, table

        md, mm = mechanism(default), mechanism(modal)
        lines += ["", "### Mechanism: each of Table 4's ratios alone (seat / cabin-floor change, dB)", "",
                  "| change | default (claim) | modal |", "|---|---|---|"]
        for k in md:
            lines.append(f"| {k} | {signed(md[k][0])} / {signed(md[k][1])} | {signed(mm[k][0])} / {signed(mm[k][1])} |")
        single = [k for k in md if "(" not in k]
        matter = [k for k in single if abs(md[k][0]) >= 1.0]
        small = [k for k in single if abs(md[k][0]) < 1.0]
        lines += ["", "Design guide (default model): what matters is "
                  + (", ".join(f"{k} ({signed(md[k][0], 1)} dB alone)" for k in matter) or "no single change")
                  + "; each of the others moves the seat level by less than 1 dB alone ("
                  + ", ".join(small) + "). The mechanism is the radiator as a vibration absorber on the front "
                  "end: its bushings set its bounce frequency relative to the idle frequency, its hoses (fore-aft "
                  "in this geometry) no longer feed engine motion into it, and the intercooler, already near the "
                  "idle frequency, adds little."]
        lines += ["", "### The measurement that decides between the two models", "",
                  "Predictions of the default (`models/suv_idle.toml`) and the modal-only model "
                  "(`models/suv_idle_modal.toml`), present design at idle unless stated:", "",
                  table(default, modal)]
        k, va, vb = decisive(default, modal)
        lines += [f"The decisive one: the {k} — {fixed(va, 1)} dB in the default, {fixed(vb, 1)} dB in the modal model, "
                  f"{fixed(abs(va - vb), 1)} dB apart. Two accelerometers at idle measure it (a level difference, so "
                  "neither the unpublished share of the gas torque nor the dB reference enters). A static "
                  "stiffness test of a radiator hose along x and along z tells the same story: the default "
                  "puts nearly all of its stiffness along x, the modal model all along z."]
    return "\n".join(lines) + "\n"


def write_front(model: Model, calib: Calibration, folder, *, write_models: bool = True, modal: Model | None = None,
                progress: Callable[[str], None] | None = None, front: ParetoFront | None = None,
                checkpoint: str | Path | None = None, bar: bool = False) -> dict:
    """Sweep (``pareto``), save it in the run ``folder``; with ``write_models`` also next to the calibration file
    (``pareto.json``, ``pareto.png``) and as the generated section of its CALIBRATION notes — unless the sweep
    agrees with the shipped ``pareto.json`` within the reproduction tolerances (:func:`front_differences`): then
    the shipped files are left as they are.

    ``modal``: the second model, which starts the sweep's modal branch and feeds the mechanism and
    deciding-measurement tables; ``front``: an existing sweep to write instead of running one; ``checkpoint``:
    the sweep's checkpoint (:func:`pareto`).
    """
    from ..util.blocks import refresh_block
    from ..util.io import atomic_write_text

    if front is None:
        front = pareto(model, calib, modal=modal, progress=progress, checkpoint=checkpoint, bar=bar)
    text = section(front, default=model, modal=modal)
    here = Path(calib.source).parent
    with folder:
        front.save(folder.path)
        atomic_write_text(folder.path / "pareto.md", text)
    written, differs = [], None
    if write_models:
        shipped = here / "pareto.json"
        differs = front_differences(ParetoFront.load(shipped), front) if shipped.exists() else ["no shipped front"]
        if differs:
            front.save(here)
            notes = calibration_notes(calib.source)
            refresh_block(notes, text, markers=(SECTION, None), create=True)
            written = [str(here / "pareto.json"), str(here / "pareto.png"), str(notes)]
    return {"table": front.table(), "written": written, "run_dir": str(folder.target),
            "agrees_with_shipped": differs == [] if differs is not None else None,
            "differences": differs or [], "points": front.to_dict()["points"]}


def _summary(model: Model, calib: Calibration) -> dict[str, str]:
    from .claim import cabin_floor, claim

    m = model
    targets = paper_targets(calib)
    ev = targets.evaluate(m, extra=False)
    (t3, t5), (r3, r5) = (t.fitted for t in targets.tables), ev.errors()
    c = claim(m)
    opt = frequencies(optimal_design(m))
    return {"present seat level (dB)": f"{fixed(c.seat_db)}",
            "present cabin-floor level (dB)": f"{fixed(cabin_floor(m).level_db)}",
            "paper's optimum: seat change (dB)": f"{signed(c.seat_delta_db)}",
            "paper's optimum: cabin-floor change (dB)": f"{signed(c.floor_delta_db)}",
            "seat change under 5 cm seat moves, spread (dB)": f"{fixed(c.seat_spread_db)}",
            "worst Table 3 error, fitted modes": f"{fixed(100 * np.max(np.abs(r3[t3])))} %",
            "worst Table 5 error, fitted modes": f"{fixed(100 * np.max(np.abs(r5[t5])))} %",
            "optimum radiator / intercooler bounce (Table 5: 26.7 / 28.9 Hz)":
                f"{fixed(opt['radiator.bounce'], 1)} / {fixed(opt['intercooler.bounce'], 1)} Hz",
            **_studies_summary(m)}


def _studies_summary(model: Model) -> dict[str, str]:
    """Our optimum, the sensitivity ranking and the ODS of ``model``: the blind predictions the two calibrations
    make differently (the paper's own ranking and ODS are not targets)."""
    from ..analyses.context import AnalysisContext
    from ..analyses.ods import operating_deflection
    from ..dynamics.parametric import ParametricSystem
    from ..studies import doe, optimize

    ps = ParametricSystem.build(model)
    o = optimize.run(model, confirm=False, progress=False, ps=ps)
    anova = doe.run(model, progress=False, ps=ps).factorial_anova
    top = sorted(zip(anova.factors, anova.share_percent), key=lambda t: -t[1])[:3]
    ods = operating_deflection(model, context=AnalysisContext(model, ps.system()))
    parts = ("powertrain", "radiator", "intercooler")
    moving = max(parts, key=lambda b: ods.bodies[b].peak_amplitude_m)
    floor = ods.bodies["floor"]
    return {"our optimum in Table 4's box: seat change (dB)": f"{signed(o.delta_db)}",
            "sensitivity ranking, full-factorial ANOVA (top 3, share)":
                "<br>".join(f"`{k}` {fixed(v, 0)} %" for k, v in top),
            "ODS at idle: floor (largest segment, dominant motion, peak)":
                f"{floor.segment}, {floor.dominant_motion}, {fixed(1e6 * floor.peak_amplitude_m)} µm",
            "ODS at idle: the front-end part moving most (dominant motion, peak)":
                f"{moving}, {ods.bodies[moving].dominant_motion}, {fixed(1e6 * ods.bodies[moving].peak_amplitude_m)} µm"}


def admitted_spread(models_dir: Path, samples: int):
    """The :func:`~suv_mj.calibration.uncertainty.uncertainty` sampling of the default calibration
    (``models_dir``'s ``suv_idle.toml`` and ``calibration.toml``) over ``samples`` admitted geometries."""
    from ..calibration.spec import load_calibration
    from ..calibration.uncertainty import uncertainty
    from ..model import load

    calib = load_calibration(Path(models_dir) / "calibration.toml")
    return uncertainty(load(Path(models_dir) / "suv_idle.toml"), calib, samples, targets=paper_targets(calib))


def report_section(models_dir: str | Path | None = None, samples: int = 40, spread=None) -> str:
    """Markdown for the reproduction report: the two shipped calibrations side by side, the Pareto front, and
    the spread of the claim over ``samples`` geometries that keep the default's fitted modes in tolerance
    (``spread``: that :class:`~suv_mj.calibration.uncertainty.UncertaintyResult`, if the caller has it)."""
    from ..model import DEFAULT_MODEL_PATH, load

    here = Path(models_dir) if models_dir is not None else DEFAULT_MODEL_PATH.parent
    pairs = {"default (claim)": ("suv_idle.toml", "calibration.toml"),
             "modal only": ("suv_idle_modal.toml", "calibration_modal.toml")}
    cols = {}
    from ..calibration.spec import load_calibration

    for name, (mf, cf) in pairs.items():
        cols[name] = _summary(load(here / mf), load_calibration(here / cf))
    lines = ["## The design claim: two calibrations", "",
             "The paper's optimum lowers the seat level by 9 dB in its model. `models/suv_idle.toml` (default) is "
             "calibrated to that claim beside Tables 3 and 5; `models/suv_idle_modal.toml` to the tables only "
             "(details, mechanism and the measurement that decides between them: "
             "[CALIBRATION.md](../models/CALIBRATION.md)).", "",
             "| | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for k in next(iter(cols.values())):
        lines.append(f"| {k} | " + " | ".join(c[k] for c in cols.values()) + " |")
    if (here / "pareto.json").exists():
        lines += ["", "Pareto front between the modal tables and the claim (`suv-mj calibrate --pareto`):", "",
                  ParetoFront.load(here / "pareto.json").table()]
    if samples or spread is not None:
        calib = load_calibration(here / "calibration.toml")
        res = spread if spread is not None else admitted_spread(here, samples)
        free = len(calib.parameters) - len(calib.fitted)
        lines += ["", "How firmly the tables hold the claim: alternative geometries that keep every fitted mode in "
                  "tolerance, reached by a bounded random walk from the default (`suv-mj calibrate --uncertainty`) "
                  f"over all {len(calib.parameters)} parameters of `models/calibration.toml` (the "
                  f"{len(calib.fitted)} the fit moves and the {free} it leaves at their priors: "
                  f"{', '.join(f'`{p.name}`' for p in calib.parameters if p not in calib.fitted)}). Its acceptance is a "
                  "tolerance, not a likelihood: these are not a posterior sample.",
                  "", res.table(), _default_position(res)]
    return "\n".join(lines) + "\n"


def _default_position(res) -> str:
    """Where the default lies among the alternative geometries, prediction by prediction, and why where it lies
    outside their range (issue 33: the default's own modes lay above all the samples)."""
    from .claim import FLOOR_BOUND_DB

    rows = [{**r, "label": r["label"].removesuffix(" (not in the tables)")} for r in res.rows() if r["model"] is not None]
    inside = [r for r in rows if r["inside"]]
    outside = [r for r in rows if not r["inside"]]
    n = len(res)
    words = []
    if inside:
        words.append("The default lies inside the alternatives' range for " + ", ".join(
            f"{r['label']} ({r['below']} of {r['samples']} below it)" for r in inside) + ".")
    if outside:
        floor = res.predictions.get("paper_optimum_floor_delta_db")
        own = res.start.get("paper_optimum_floor_delta_db")
        held = ("" if floor is None or own is None else
                f" The claim's mark on the default shows in its cabin floor: {int(np.sum(np.asarray(floor) <= own))} of "
                f"the {n} change it by as much as the default does ({signed(own)} dB; the claim's bound "
                f"{signed(FLOOR_BOUND_DB, 0)} dB).")
        words.append(
            "It lies outside it for " + ", ".join(
                f"{r['label']} ({fixed(r['model'], 3)} {r['unit']}, {'above' if r['below'] == r['samples'] else 'below'} "
                f"all {r['samples']})" for r in outside)
            + ". The default is the one fit that also meets the design claim, which the walk does not hold (it asks "
            "the tables only), and the fit pulls every parameter toward its prior: so the default sits in a corner "
            "of the set the tables admit, not in its middle, and a walk of correlated steps leaves that corner and "
            "explores only part of the set (a longer walk follows in the full rendering)." + held)
    return "\n" + " ".join(words) if words else ""
