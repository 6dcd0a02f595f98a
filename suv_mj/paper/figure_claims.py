"""The paper's figure claims, one by one beside this model: what Figs. 4, 5, 18–21 and the design guide say, what the
model gives, a verdict and, where one can be shown, the reason (issue 33).

The claims are those of ``What the paper's figures claim`` in the digest of the paper (sec. 2 for Figs. 4 and 5
and the ODS against the modes, sec. 5 and the conclusions for Figs. 18–21 and the guide). They are **no targets**:
nothing in :mod:`suv_mj.calibration` or :mod:`suv_mj.paper.targets` imports this module, and a test holds it so.
Every number is computed here from the report's results (:mod:`suv_mj.paper.report`): the operating deflection
shape, its decomposition on the undamped modes (q̂ = Φ η exactly, η = Φ⁻¹ q̂), the seat point's three axes, the
studies' sweeps, arrays and FRFs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics.kinematics import point_jacobian
from ..util.numbers import fixed, shortest, signed
from . import tables as paper

__all__ = ["FIG19_STRONG", "FIG20_RANKING", "HARDLY_DB", "NEAR_IDLE_HZ", "NOTCH_DB", "VERDICTS", "FigureClaim", "claims",
           "count_words", "counts", "markdown"]

#: The four verdicts, in the order the report counts them.
VERDICTS = ("agrees", "partly", "disagrees", "not testable")
#: Fig. 21's curves "hardly change" near the low modes: within this many dB.
HARDLY_DB = 1.0
#: An anti-resonance or a mode "at" or "close to" the idle frequency: within this many Hz of it.
NEAR_IDLE_HZ = 1.0
#: A dip of the FRF counts as an anti-resonance when it lies this many dB below the levels around it (within 1 Hz).
NOTCH_DB = 3.0
#: Fig. 19's variables of strong effect (sec. 5); the other four have a weaker one.
FIG19_STRONG = ("radiator.mass", "intercooler.mass", "radiator.bushing.stiffness", "intercooler.hose_lower.stiffness")
#: The conclusions' ranking of all eight variables (Fig. 20's ANOVA names the first six, in the same order but
#: for the radiator lower hose and the intercooler bushing).
FIG20_RANKING = ("radiator.bushing.stiffness", "radiator.mass", "intercooler.hose_lower.stiffness", "intercooler.mass",
                 "radiator.hose_lower.stiffness", "intercooler.bushing.stiffness", "intercooler.hose_upper.stiffness",
                 "radiator.hose_upper.stiffness")
_FLOOR = ("front_floor", "middle_floor", "rear_floor")
_MINUS = "−"


@dataclass(frozen=True)
class FigureClaim:
    """One claim: its figure, the paper's words (paraphrased, with the section), this model's result, the verdict
    (one of :data:`VERDICTS`) and the reason where one can be shown."""

    figure: str
    paper: str
    ours: str
    verdict: str
    reason: str = ""


def _num(x: float, digits: int = 2) -> str:
    return fixed(x, digits)


def _sig(x: float, digits: int = 2) -> str:
    return signed(x, digits, _MINUS)


def _um(x: float) -> str:
    return f"{_num(x * 1e6)} µm"


def _mode_terms(model, md, q: np.ndarray, body: str) -> np.ndarray:
    """Each undamped mode's share of ``body``'s motion in the response ``q``: the peak displacement (m) over the
    body's measurement points of the term φ_k η_k of q = Φ η."""
    eta = np.linalg.solve(md.shapes, q)
    jac = np.array([point_jacobian(model, body, p) for p in model.bodies[body].measurement_points])
    return np.array([np.max(np.linalg.norm(np.abs(jac @ (md.shapes[:, k] * eta[k])), axis=1))
                     for k in range(md.shapes.shape[1])])


def _top_terms(r, body: str, n: int = 2) -> list[tuple[str, float]]:
    terms = _mode_terms(r.model, r.md, r.ods.response, body)
    return [(r.ids[k], float(terms[k])) for k in np.argsort(-terms)[:n]]


def _seat_axes_db(r) -> np.ndarray:
    """The seat point's x, y and z acceleration levels at the idle frequency (dB re the model's reference, rms)."""
    m = r.model
    w2 = (2 * np.pi * r.ods.frequency_hz) ** 2
    a = np.abs(w2 * (point_jacobian(m, m.seat.body, m.seat.point) @ r.ods.response)) / np.sqrt(2)
    return 20 * np.log10(np.maximum(a, 1e-300) / m.seat.level_reference)


def _fig4(r) -> FigureClaim:
    x, y, z = _seat_axes_db(r)
    verdict = "agrees" if z > max(x, y) else "disagrees"
    return FigureClaim(
        "Fig. 4 (measured)", "The driver-seat floor spectra in x, y and z show large peaks at 27.7 Hz; the seat "
        "vibration at idle is mainly vertical (sec. 2).",
        f"The seat point's harmonic amplitudes at {shortest(r.ods.frequency_hz)} Hz (the linear system's seat "
        f"Jacobians): x {_num(x, 1)} dB, y {_num(y, 1)} dB, z {_num(z, 1)} dB re "
        f"{shortest(r.model.seat.level_reference * 1e6)} µm/s² (rms): z {_num(z - x, 1)} dB above x and "
        f"{_num(z - y, 1)} dB above y.", verdict,
        "The model has one excitation, the gas torque's order, so each axis' response is a line at the idle "
        "frequency by construction; what can be compared is the axes' levels. The three-axis idle run (the seat's "
        "x, y and z spectra from MuJoCo's time domain) will add the spectra themselves: the lines besides 27.7 Hz "
        "(start-up transient, the 2 × idle harmonic of the exact kinematics) and whether 27.7 Hz is the largest "
        "in each axis.")


def _torsion_share(r) -> float:
    """The share of the floor joints' strain energy ½ k |θ|² in the ODS that their rx hinges (torsion) hold; the ry
    hinges bend."""
    strain = {"rx": 0.0, "ry": 0.0}
    dofs = tuple(r.sys.dof_names)
    for j in r.model.joints:
        for axis, hinge in j.hinges.items():
            if f"{j.child}.{axis}" in dofs and axis in strain:
                strain[axis] += 0.5 * hinge.stiffness * abs(r.ods.response[dofs.index(f"{j.child}.{axis}")]) ** 2
    return strain["rx"] / (sum(strain.values()) or 1e-300)


def _fig5_shapes(r) -> list[FigureClaim]:
    b = r.ods.bodies
    pt, rad, ic = b["powertrain"], b["radiator"], b["intercooler"]

    def motions(d, keys):
        return ", ".join(f"{k} {_um(d.motion_amplitudes[k])}" for k in keys)

    rows = [FigureClaim(
        "Fig. 5: powertrain", "The powertrain pitches about y: the torque of the transverse engine acts about y "
        "(sec. 2).", f"Dominant motion {pt.dominant_motion} ({motions(pt, ('pitch', 'roll', 'bounce'))} at its "
        "measurement points).", "agrees" if pt.dominant_motion == "pitch" else "disagrees")]
    roll = rad.dominant_motion == "roll"
    rows.append(FigureClaim(
        "Fig. 5: radiator", "The radiator rolls about x, combined with a translation in x: its hoses at the upper "
        "left and lower right carry the engine's motion (sec. 2).",
        f"Dominant motion {rad.dominant_motion} ({motions(rad, ('bounce', 'roll', 'x'))}).",
        "partly" if roll else "disagrees",
        "The 13-DOF model's radiator has bounce and roll only (sec. 3): no x motion can show. Its roll is "
        f"{_num(100 * rad.motion_amplitudes['roll'] / max(rad.motion_amplitudes['bounce'], 1e-300), 0)} % of its "
        "bounce at its corners."))
    rows.append(FigureClaim(
        "Fig. 5: intercooler", "The intercooler bounces, with a slight motion in x: its hoses are almost symmetric "
        "top and bottom (sec. 2).", f"Dominant motion {ic.dominant_motion} ({motions(ic, ('bounce', 'x'))}).",
        "partly" if ic.dominant_motion == "bounce" else "disagrees",
        "The 13-DOF model's intercooler has bounce only (sec. 3): the slight x motion cannot show."))
    share = 100 * (1 - _torsion_share(r))
    rows.append(FigureClaim(
        "Fig. 5: floor", "The floor bends and twists, bending dominant: the torque enters at the floor's front "
        "centre (sec. 2).", f"The floor joints' strain energy in the ODS: bending {_num(share, 0)} %, torsion "
        f"{_num(100 - share, 0)} %.", "agrees" if 50 < share < 100 else "disagrees"))
    peak = {"powertrain": pt.peak_amplitude_m, "intercooler": ic.peak_amplitude_m, "radiator": rad.peak_amplitude_m,
            "body floor": b["floor"].peak_amplitude_m}
    paper_order = list(peak)  # the paper's: powertrain > intercooler > radiator > body floor
    ours = sorted(peak, key=lambda k: -peak[k])
    pairs = [(a, c) for i, a in enumerate(paper_order) for c in paper_order[i + 1:]]
    kept = sum(peak[a] > peak[c] for a, c in pairs)
    verdict = "agrees" if kept == len(pairs) else "partly" if kept >= len(pairs) / 2 else "disagrees"
    rows.append(FigureClaim(
        "Fig. 5: amplitude order", "Powertrain > intercooler > radiator > body floor (sec. 2).",
        " > ".join(f"{k} {_um(peak[k])}" for k in ours) + f" (peak displacement at the measurement points; the floor "
        f"its largest segment, {b['floor'].segment}): {kept} of the {len(pairs)} pairs in the paper's order.",
        verdict, "" if verdict == "agrees" else
        "The measurement points are assumed (the paper does not publish where its accelerometers were), and the "
        f"floor's peak is the most-moving segment's: the {b['floor'].segment}'s corners. The floor segments' peaks: "
        + ", ".join(f"{seg} {_um(b[seg].peak_amplitude_m)}" for seg in _FLOOR) + "."))
    rows.append(FigureClaim(
        "Fig. 5: rigid and flexible", "The powertrain, radiator and intercooler move as rigid bodies, the floor as a "
        "flexible one (sec. 2).", "The model's parts are rigid bodies and its floor three rigid segments joined by "
        "two bending and torsion joints (sec. 3).", "not testable", "True by construction of the 13-DOF model: it "
        "cannot show otherwise."))
    return rows


def _ods_modes(r) -> list[FigureClaim]:
    freq = dict(zip(r.ids, r.md.frequency_hz))
    rows = []
    for body, mode, words in (("powertrain", "powertrain.pitch",
                               "The powertrain's ODS is almost its pitch mode (13.0 Hz measured), far from idle, "
                               "because of the torque's direction (sec. 2)."),
                              ("radiator", "radiator.roll", "The radiator's ODS is its roll mode (30.3 Hz, close to "
                                                            "idle) (sec. 2)."),
                              ("intercooler", "intercooler.bounce", "The intercooler's ODS is its bounce mode "
                                                                    "(29.3 Hz) (sec. 2).")):
        (top, t1), (second, t2) = _top_terms(r, body)
        reason = ""
        if top != mode:
            own = dict(_top_terms(r, body, len(r.ids)))
            reason = (f"Its own `{mode}` ({_num(freq[mode])} Hz) gives {_um(own[mode])}: the {body}'s motion at idle "
                      f"is mostly `{top}` and `{second}`, carried to it through its bushings and hoses.")
        rows.append(FigureClaim(
            f"ODS and modes: {body}", words,
            f"The largest terms of its ODS (q̂ = Φ η on the undamped modes, peak at its points): `{top}` "
            f"({_num(freq[top])} Hz) {_um(t1)}, then `{second}` {_um(t2)}.",
            "agrees" if top == mode else "partly" if second == mode else "disagrees", reason))
    terms = {}
    for seg in _FLOOR:
        for mid, t in zip(r.ids, _mode_terms(r.model, r.md, r.ods.response, seg)):
            terms[mid] = max(terms.get(mid, 0.0), float(t))
    top2 = sorted(terms, key=lambda k: -terms[k])[:2]
    idle = r.ods.frequency_hz
    between = freq["floor.bending"] < idle < freq["floor.torsion"]
    both = {"floor.bending", "floor.torsion"} <= set(top2)
    rows.append(FigureClaim(
        "ODS and modes: floor", "The floor's ODS combines its bending (23.8 Hz) and torsion (28.4 Hz) modes, with "
        "the idle frequency between them (sec. 2).",
        f"Its largest terms: " + ", ".join(f"`{k}` {_um(terms[k])}" for k in top2)
        + f" (`floor.torsion` {_um(terms['floor.torsion'])}); bending {_num(freq['floor.bending'])} Hz and torsion "
        f"{_num(freq['floor.torsion'])} Hz {'bracket' if between else 'do not bracket'} idle ({shortest(idle)} Hz).",
        "agrees" if both and between else "partly" if between or "floor.bending" in top2 else "disagrees",
        "" if both else f"The torsion mode, {_num(freq['floor.torsion'] - idle)} Hz from idle, is barely excited: "
        "the gas torque acts about y, the axis the floor bends about, and the floor's torsion strain is "
        f"{_num(100 * _torsion_share(r), 0)} % of its joints' strain in the ODS (row \"Fig. 5: floor\")."))
    return rows


def _fig18(r) -> FigureClaim:
    a = r.added_mass
    trends = []
    for body in a.added_kg:
        d = np.asarray(a.levels_db[body]) - a.baseline_db
        k = int(np.argmax(np.abs(d)))
        trends.append(f"{body} block: {', '.join(_sig(x) for x in d)} dB for "
                      f"{', '.join(shortest(x) for x in a.added_kg[body])} kg (largest {_sig(d[k])} dB)")
    return FigureClaim(
        "Fig. 18 (added mass)", "Simulated and measured seat levels \"differ slightly\", their increasing and "
        "decreasing trends \"notably similar\" (the added-mass check).", "; ".join(trends) + ".", "not testable",
        "The paper publishes neither curve's values, and this model has no measurement to set beside them.")


def _fig19(r) -> FigureClaim:
    from ..dynamics import linear

    p = r.parametric
    span = {k: float(np.ptp(p.span_db[j])) for j, k in enumerate(p.keys)}
    ours = sorted(span, key=lambda k: -span[k])[:len(FIG19_STRONG)]
    shared = [k for k in FIG19_STRONG if k in ours]
    verdict = ("agrees" if len(shared) == len(FIG19_STRONG) else "partly" if len(shared) >= 2 else "disagrees")
    missing = [k for k in FIG19_STRONG if k not in ours]
    reason = []
    for key in missing:  # erratum 3: the paper's sweeps may start from Table 4's printed present value
        printed = paper.TABLE4[key][0]
        if printed is None or key.endswith(".mass"):
            continue
        present = printed * 1e3
        lv = [linear.seat_level(r.model, r.ps.system({key: x * present}))[0] for x in p.span_ratios]
        reason.append(f"`{key}` spans {_num(span[key])} dB at Table 2's {shortest(r.ps.present[key] / 1e3)} N/mm; "
                      f"swept from Table 4's printed present value, {shortest(printed)} N/mm (erratum 3), it spans "
                      f"{_num(float(np.ptp(lv)))} dB")
    return FigureClaim(
        "Fig. 19 (one at a time, 0.5–1.5)", "Strong effect: the radiator and intercooler masses, the radiator "
        "bushing stiffness and the intercooler's lower hose stiffness; weaker: the other four (sec. 5).",
        "Largest ranges over 0.5–1.5: " + ", ".join(f"`{k}` {_num(span[k])} dB" for k in ours)
        + f"; {len(shared)} of the paper's {len(FIG19_STRONG)} strong ones among them.", verdict,
        ("; ".join(reason) + ": the paper may have swept the hoses from Table 4's values.") if reason else "")


def _fig20(r) -> FigureClaim:
    from scipy.stats import spearmanr

    d = r.doe
    ours = list(d.factorial_anova.ranking)
    l27 = [k for _, k in sorted(zip(-np.asarray(d.l27_anova.share_percent), d.keys))]
    rho = float(spearmanr([FIG20_RANKING.index(k) for k in ours], range(len(ours)))[0])
    rho27 = float(spearmanr([FIG20_RANKING.index(k) for k in l27], range(len(l27)))[0])
    same = next((i for i, (a, b) in enumerate(zip(FIG20_RANKING, ours)) if a != b), len(ours))
    third = FIG20_RANKING[2]
    j = d.keys.index(third)
    l27_share, full_share = d.l27_anova.share_percent[j], d.factorial_anova.share_percent[j]
    reason = (f"The paper's third, `{third}`, holds {_num(l27_share)} % of the variance in this model's L27 (ranked "
              f"{l27.index(third) + 1}) and {_num(full_share)} % in the full factorial: the L27 aliasing artefact of "
              "section \"DOE and ANOVA\" (its column carries the interaction of the two radiator variables), which an "
              "orthogonal-array ANOVA, the paper's, reports as a main effect." if l27_share > 2 * full_share else "")
    return FigureClaim(
        "Fig. 20 (ANOVA)", "In decreasing order: " + " > ".join(f"`{k}`" for k in FIG20_RANKING)
        + " (sec. 5 and the conclusions).",
        "The full factorial's: " + " > ".join(f"`{k}`" for k in ours) + f". Spearman ρ {_num(rho)} against the "
        f"paper's (the L27's own ranking: ρ {_num(rho27)}); the first {same} agree.",
        "agrees" if same == len(ours) else "partly" if same >= 2 else "disagrees", reason)


def _meets_claim(r) -> bool:
    """Whether this model gives the paper's −9 dB for its optimum (within the claim's slack): a model calibrated to
    the claim, whose Fig. 21 misses are the claim's price."""
    from .claim import CLAIM_DB, SEAT_SLACK_DB

    return abs(r.optimum.reference_db - r.optimum.baseline_db - CLAIM_DB) <= SEAT_SLACK_DB


def _notches(f: np.ndarray, h_db: np.ndarray, lo: float, hi: float) -> list[tuple[float, float]]:
    """Local minima of ``h_db`` between ``lo`` and ``hi`` Hz: (frequency, depth below the lower of the highest
    levels within 1 Hz either side), deepest first."""
    out = []
    for i in range(1, len(f) - 1):
        if lo <= f[i] <= hi and h_db[i] < h_db[i - 1] and h_db[i] <= h_db[i + 1]:
            left = h_db[(f >= f[i] - 1) & (f < f[i])].max()
            right = h_db[(f > f[i]) & (f <= f[i] + 1)].max()
            out.append((float(f[i]), float(min(left, right) - h_db[i])))
    return sorted(out, key=lambda n: -n[1])


def _fig21(r) -> list[FigureClaim]:
    o = r.optimum
    f, idle = o.frf_hz, r.model.excitation.frequency
    freq = dict(zip(r.ids, r.md.frequency_hz))
    h = {k: 20 * np.log10(np.maximum(np.abs(v), 1e-300)) for k, v in o.frf.items()}
    low = ("floor.bounce", "floor.pitch", "powertrain.bounce", "powertrain.pitch")
    change = {k: float(np.interp(freq[k], f, h["paper"]) - np.interp(freq[k], f, h["present"])) for k in low}
    rows = [FigureClaim(
        "Fig. 21: low modes", "Near the peaks at 1.2, 1.7, 6.7 and 15.3 Hz (floor and powertrain bounce and pitch) "
        "the present and optimal FRFs hardly change (sec. 5).",
        "The paper's optimum against the present design at those modes: " + ", ".join(
            f"`{k}` ({_num(freq[k])} Hz) {_sig(change[k])} dB" for k in low) + ".",
        "agrees" if max(abs(v) for v in change.values()) <= HARDLY_DB else "disagrees",
        f"\"Hardly\" read as within {shortest(HARDLY_DB)} dB.")]
    dips = _notches(f, h["paper"], idle - 5, idle + 5)
    notches = [n for n in dips if n[1] >= NOTCH_DB]
    near = [n for n in notches if abs(n[0] - idle) <= NEAR_IDLE_HZ]
    shallow = [n for n in dips if abs(n[0] - idle) <= NEAR_IDLE_HZ and n[1] < NOTCH_DB]
    ours_n = [n for n in _notches(f, h["optimum"], idle - 5, idle + 5)
              if abs(n[0] - idle) <= NEAR_IDLE_HZ and n[1] >= NOTCH_DB]
    words = ("The paper's optimum's dips within 5 Hz of idle: "
             + (", ".join(f"{_num(x)} Hz ({_num(dep, 1)} dB deep)" for x, dep in dips) or "none")
             + f" (depth: below the lower of the highest levels within 1 Hz either side; a notch from "
             f"{shortest(NOTCH_DB)} dB).")
    reason = ""
    if not near:
        reason = ((f"Its notch lies at {_num(notches[0][0])} Hz, {_sig(notches[0][0] - idle)} Hz from idle"
                   if notches else "It has no notch near idle")
                  + (f"; at idle only a {_num(shallow[0][1], 1)} dB dip ({_num(shallow[0][0])} Hz)" if shallow else "")
                  + (". The calibration fits the paper's −9 dB at idle, not where a notch lies: the level changes "
                     f"{_sig(o.reference_db - o.baseline_db)} dB there without one" if _meets_claim(r)
                     else "")
                  + (f". Our optimum (`our-optimum`) has its notch at idle: {_num(ours_n[0][1], 1)} dB deep at "
                     f"{_num(ours_n[0][0])} Hz" if ours_n else "") + ".")
    rows.append(FigureClaim(
        "Fig. 21: anti-resonance", "The optimum's FRF has an anti-resonance at the idle frequency (sec. 5).", words,
        "agrees" if near else "disagrees", reason))
    m = o.modes_hz["paper"]
    rad, ic = m["radiator.bounce"], m["intercooler.bounce"]
    close = [k for k, v in (("radiator", rad), ("intercooler", ic)) if abs(v - idle) <= 2 * NEAR_IDLE_HZ]
    rows.append(FigureClaim(
        "Fig. 21: absorbers", "The optimum moves the radiator and intercooler bounce modes to 26.7 and 28.9 Hz, "
        "close to idle, so that both act as vibration absorbers (sec. 5; Table 5).",
        f"The paper's optimum in this model: radiator bounce {_num(rad)} Hz ({_sig(rad - idle)} Hz from idle), "
        f"intercooler bounce {_num(ic)} Hz ({_sig(ic - idle)} Hz).",
        "agrees" if len(close) == 2 and rad < idle < ic else "partly" if close else "disagrees",
        "Both lie within 2 Hz of idle, but the radiator above it, where Table 5 puts it below: the price of the "
        "design claim (section \"Table 5\"; `models/CALIBRATION.md`)."
        if len(close) == 2 and not rad < idle and _meets_claim(r) else ""))
    return rows


def _guide(r) -> FigureClaim:
    o = r.optimum
    idle = r.model.excitation.frequency
    m = o.modes_hz["optimum"]
    rad, ic = m["radiator.bounce"], m["intercooler.bounce"]
    close = [k for k, v in (("radiator", rad), ("intercooler", ic)) if abs(v - idle) <= 2 * NEAR_IDLE_HZ]
    return FigureClaim(
        "Design guide", "Put the radiator and intercooler bounce modes close to the idle frequency (conclusions).",
        f"This model's own optimum in Table 4's box (`our-optimum`): radiator bounce {_num(rad)} Hz "
        f"({_sig(rad - idle)} Hz from idle), intercooler bounce {_num(ic)} Hz ({_sig(ic - idle)} Hz).",
        "agrees" if len(close) == 2 else "partly" if close else "disagrees",
        "" if len(close) == 2 else _guide_reason(o, close))


def _guide_reason(o, close) -> str:
    """What our optimum does to the part whose bounce it leaves far from idle: its design variables' ratios."""
    far = [k for k in ("radiator", "intercooler") if k not in close]
    moves = [f"`{k}` × {_num(o.optimum_ratios[o.keys.index(k)])}" for k in o.keys if k.split(".")[0] in far]
    return (f"This model's lowest seat level in Table 4's box leaves the {' and '.join(far)} bounce far from idle: "
            "our optimum sets " + ", ".join(moves) + ", so the guide's advice does not hold for "
            + ("it" if len(far) == 1 else "them") + " here.")


def claims(r) -> tuple[FigureClaim, ...]:
    """Every claim of the paper's figures beside this model's result, from the report's results ``r``."""
    return (_fig4(r), *_fig5_shapes(r), *_ods_modes(r), _fig18(r), _fig19(r), _fig20(r), *_fig21(r), _guide(r))


def counts(rows) -> dict[str, int]:
    """How many claims get each verdict, in the order of :data:`VERDICTS`."""
    return {v: sum(c.verdict == v for c in rows) for v in VERDICTS}


def count_words(rows) -> str:
    """The verdicts counted in words: "6 agree, 7 partly, 3 disagree, 2 not testable"."""
    verbs = {"agrees": "agree", "disagrees": "disagree"}
    return ", ".join(f"{v} {verbs.get(k, k) if v != 1 else k}" for k, v in counts(rows).items())


def markdown(rows) -> str:
    """The report's section: a table of the claims and the verdicts counted."""
    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    lines = ["## The paper's claims, one by one", "",
             "What the paper says its figures show (its text; the figures themselves are not available), beside what "
             "this model computes, with a verdict and, where one can be shown, the reason. None of these claims is a "
             "calibration target or weight (a test holds it so): they are the model's test, not its input.", "",
             "| figure | the paper (paraphrased, section) | this model | verdict | why |",
             "| --- | --- | --- | --- | --- |"]
    lines += [f"| {c.figure} | {cell(c.paper)} | {cell(c.ours)} | **{c.verdict}** | {cell(c.reason)} |" for c in rows]
    lines += ["", f"{len(rows)} claims: {count_words(rows)}."]
    return "\n".join(lines)
