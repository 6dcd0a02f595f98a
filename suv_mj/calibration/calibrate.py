"""Calibrate the unpublished geometry to the paper's natural frequencies, and sample what the data leave free.

The calibration file (``models/calibration.toml``) lists every unpublished quantity the fit may move, each
with a prior, bounds and a reason. The fit is a bounded, seeded, multi-start least squares on
log-frequency errors against Table 3's simulation column and, jointly, Table 5's optimal column with
Table 4's ratios applied (erratum 3); modes are matched by id (``modeid``); a weak pull toward the prior
keeps parameters the data do not pin where the prior put them. The Jacobian's singular vectors then say
which parameters the data pin down and which they leave free; the uncertainty sampler walks the set of
geometries that keep every targeted mode within tolerance and reports the spread of the predictions.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..dynamics import linear
from ..analyses import modeid
from ..paper import tables as paper
from ..model import Model, ModelError, Override
from ..util.numbers import fixed, signed

__all__ = ["Calibration", "CalibrationResult", "Parameter", "UncertaintyResult", "apply", "calibrate",
           "frequencies", "load_calibration", "residuals", "uncertainty", "write_calibrated"]

DEFAULT_CALIBRATION = Path(__file__).resolve().parents[2] / "models" / "calibration.toml"


@dataclass(frozen=True)
class Parameter:
    """One unpublished quantity: where it goes in the model, its prior, bounds (SI; degrees for tilts) and why.

    ``kind``: ``component`` sets ``key[target]`` for each target index; ``tilt_yz``/``tilt_xz`` set the
    direction ``key[target]`` to the vertical turned by the angle (deg) in that plane, ``sign`` giving the side.
    ``fit`` False: not pinned by any natural frequency (seat point, damping); sampled in the uncertainty only.
    """

    name: str
    key: str
    kind: str
    targets: tuple[tuple[int, ...], ...]
    prior: float
    lower: float
    upper: float
    unit: str
    reason: str
    sign: float = 1.0
    fit: bool = True
    signs: tuple[float, ...] = ()

    def target_signs(self) -> tuple[float, ...]:
        return self.signs or (self.sign,) * len(self.targets)


@dataclass(frozen=True)
class Calibration:
    parameters: tuple[Parameter, ...]
    seed: int = 1
    starts: int = 6
    max_evals: int = 150
    regularization: float = 0.02
    table3_tolerance: float = 0.02
    table5_tolerance: float = 0.03
    exclude: tuple[str, ...] = ()
    exclude_table5: tuple[str, ...] = ()
    exclude_reason: str = ""
    claim_weight: float = 0.0
    claim_tolerance_db: float = 1.0
    floor_claim_db: float = -7.0
    source: str = ""

    def targeted(self) -> tuple[np.ndarray, np.ndarray]:
        """Boolean masks over Table 3's and Table 5's modes: which errors the fit uses."""
        t3 = np.array([k not in self.exclude for k in paper.TABLE3])
        t5 = np.array([k not in self.exclude and k not in self.exclude_table5 for k in paper.TABLE5_OPTIMAL])
        return t3, t5

    @property
    def fitted(self) -> tuple[Parameter, ...]:
        return tuple(p for p in self.parameters if p.fit)

    def prior(self, which: Sequence[Parameter] | None = None) -> np.ndarray:
        return np.array([p.prior for p in (which or self.fitted)])

    def bounds(self, which: Sequence[Parameter] | None = None) -> tuple[np.ndarray, np.ndarray]:
        which = which or self.fitted
        return np.array([p.lower for p in which]), np.array([p.upper for p in which])


def load_calibration(path: str | Path | None = None) -> Calibration:
    """Read and check the calibration file (prior inside bounds, known kinds)."""
    from ..util.io import read_text

    path = Path(path) if path is not None else DEFAULT_CALIBRATION
    try:
        doc = tomllib.loads(read_text(path, str(path), ModelError))
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{path}: malformed TOML: {exc}") from None
    settings = doc.get("settings", {})
    params = []
    for i, p in enumerate(doc.get("parameter", [])):
        where = f"{path}: parameter[{i}]"
        try:
            lo, hi = (float(x) for x in p["bounds"])
            par = Parameter(str(p["name"]), str(p["key"]), str(p["kind"]),
                            tuple(tuple(int(k) for k in t) for t in p["targets"]), float(p["prior"]), lo, hi,
                            str(p["unit"]), str(p["reason"]), float(p.get("sign", 1.0)), bool(p.get("fit", True)),
                            tuple(float(x) for x in p.get("signs", ())))
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"{where}: {exc.__class__.__name__}: {exc}") from None
        if par.kind not in ("component", "tilt_yz", "tilt_xz"):
            raise ModelError(f"{where} ({par.name}): unknown kind {par.kind!r}")
        if par.signs and len(par.signs) != len(par.targets):
            raise ModelError(f"{where} ({par.name}): {len(par.signs)} signs for {len(par.targets)} targets")
        if not (lo <= par.prior <= hi) or lo >= hi:
            raise ModelError(f"{where} ({par.name}): prior {par.prior} is not inside the bounds [{lo}, {hi}]")
        params.append(par)
    known = {"seed", "starts", "max_evals", "regularization", "table3_tolerance", "table5_tolerance", "exclude", "exclude_table5",
             "exclude_reason", "claim_weight", "claim_tolerance_db", "floor_claim_db"}
    for k in settings:
        if k not in known:
            raise ModelError(f"{path}: settings.{k}: unknown key")
    settings = dict(settings)
    settings["exclude"] = tuple(settings.get("exclude", ()))
    settings["exclude_table5"] = tuple(settings.get("exclude_table5", ()))
    for k in settings["exclude"] + settings["exclude_table5"]:
        if k not in paper.TABLE3:
            raise ModelError(f"{path}: settings.exclude: {k!r} is not a mode of Table 3")
    return Calibration(tuple(params), source=str(path), **settings)


def apply(model: Model, params: Sequence[Parameter], x: Sequence[float]) -> Model:
    """The model with parameter values ``x`` written into it (geometry changes: fast, no unit parsing)."""
    changes: dict[str, np.ndarray] = {}
    # A direction is e = (sin a cos b, sin b, cos a cos b): a = tilt in x-z, b = lean toward y. A tilt the
    # parameters leave out keeps the angle the model has, so a lone tilt_yz or tilt_xz is the plain
    # vertical turned in its plane, as before, and the two compose when both are freed.
    angles: dict[tuple[str, tuple[int, ...]], list[float]] = {}
    for p, v in zip(params, x):
        arr = changes.get(p.key)
        if arr is None:
            arr = changes[p.key] = np.array(model.values[p.key], dtype=float)
        for t, sign in zip(p.targets, p.target_signs()):
            if p.kind == "component":
                arr[t] = sign * v
                continue
            ab = angles.get((p.key, t))
            if ab is None:
                ab = angles[(p.key, t)] = list(_angles(arr[t]))
            ab[0 if p.kind == "tilt_xz" else 1] = sign * math.radians(v)
    for (key, t), (a, b) in angles.items():
        changes[key][t] = [math.sin(a) * math.cos(b), math.sin(b), math.cos(a) * math.cos(b)]
    return model.with_values(changes)


def _angles(e: np.ndarray) -> tuple[float, float]:
    """(tilt in x-z, lean toward y) of the unit direction ``e``, radians (inverse of :func:`apply`'s map)."""
    e = np.asarray(e, dtype=float) / np.linalg.norm(e)
    return math.atan2(e[0], e[2]), math.asin(max(-1.0, min(1.0, e[1])))


def frequencies(model: Model, *, mujoco: bool = False) -> dict[str, float]:
    """Natural frequencies (Hz) by mode id: from the fast numpy assembly, or MuJoCo's linearisation.

    The two agree to about 1e-10 (``tests/test_assembly.py``); the fit uses the fast one.
    """
    from ..dynamics.assembly import assemble

    sys_ = linear.linearize(model) if mujoco else assemble(model)
    L = np.linalg.cholesky(sys_.M)
    Linv = np.linalg.inv(L)
    w2, psi = np.linalg.eigh(Linv @ sys_.K @ Linv.T)  # undamped modes only: the tables are eq. 26's roots
    f = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
    md = linear.Modes(f, Linv.T @ psi, np.zeros_like(f), f, np.zeros((len(f), len(f)), complex))
    return dict(zip(modeid.identify(model, sys_, md), f.tolist()))


def optimal_design(model: Model) -> Model:
    """Table 4's optimum applied to the present design as ratios (erratum 3)."""
    return model.with_overrides([Override("scale", k, r) for k, r in paper.TABLE4_RATIOS.items()])


def _target_residuals(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """log(f/f_paper) for Table 3 (simulation column) then Table 5 (optimal); and the tolerance of each."""
    present, optimal = frequencies(model), frequencies(optimal_design(model))
    r3 = [math.log(present[k] / v[0]) for k, v in paper.TABLE3.items()]
    r5 = [math.log(optimal[k] / v) for k, v in paper.TABLE5_OPTIMAL.items()]
    return np.array(r3), np.array(r5)


def residuals(model: Model, calib: Calibration, x: np.ndarray, *, only: Sequence[str] | None = None,
              params: Sequence[Parameter] | None = None) -> np.ndarray:
    """Least-squares residuals: log-frequency errors scaled by their tolerance, then the pull to the prior.

    Modes in ``calib.exclude`` are left out (unless ``only`` names the modes to fit instead).
    """
    params = calib.fitted if params is None else params
    lo, hi = calib.bounds(params)
    t3, t5 = calib.targeted()
    if only is not None:
        t3 = t5 = np.array([k in only for k in paper.TABLE3])
    m = apply(model, params, x)
    r3, r5 = _target_residuals(m)
    prior = calib.regularization * (np.asarray(x) - calib.prior(params)) / (hi - lo)
    out = [r3[t3] / calib.table3_tolerance, r5[t5] / calib.table5_tolerance]
    if calib.claim_weight > 0:
        out.append(calib.claim_weight * claim_residuals(m, calib))
    return np.concatenate(out + [prior])


def claim_residuals(model: Model, calib: Calibration) -> np.ndarray:
    """The design claim as residuals (in units of ``calib.claim_tolerance_db``), before the claim's weight.

    Seat change minus −9 dB; cabin-floor change above ``floor_claim_db`` (one-sided); seat change moving
    by more than 1 dB under 5 cm seat moves (one-sided).
    """
    from ..paper.claim import CLAIM_DB, claim

    c = claim(model)
    tol = calib.claim_tolerance_db
    return np.array([(c.seat_delta_db - CLAIM_DB) / tol, max(0.0, c.floor_delta_db - calib.floor_claim_db) / tol,
                     max(0.0, c.seat_spread_db - 1.0) / tol])


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """The best fit: parameter values, per-mode errors (fractions), bound hits and identifiability."""

    calibration: Calibration
    x: np.ndarray
    cost: float
    table3_error: dict
    table5_error: dict
    on_bound: tuple[str, ...]
    singular_values: np.ndarray
    pinned: tuple[str, ...]
    free: tuple[str, ...]
    starts: tuple[float, ...] = field(default=())
    claim: dict = field(default_factory=dict)

    def missed(self) -> tuple[str, ...]:
        """Targeted (not excluded) modes outside their tolerance in either table."""
        c = self.calibration
        t3, t5 = c.targeted()
        return tuple(k for k, a, b in zip(paper.TABLE3, t3, t5) if (a and abs(self.table3_error[k]) > c.table3_tolerance)
                     or (b and abs(self.table5_error[k]) > c.table5_tolerance))

    def report(self) -> str:
        c = self.calibration
        lines = ["# Calibration report", "", f"calibration file: {Path(c.source).name}; seed {c.seed}; {len(self.starts)} starts; "
                 f"best cost {self.cost:.4g} (costs of the starts: {', '.join(f'{s:.3g}' for s in self.starts)})", "",
                 "| mode | Table 3 error | target 2 % | Table 5 error | target 3 % |", "|---|---|---|---|---|"]
        t3, t5 = c.targeted()
        for k, a, b in zip(paper.TABLE3, t3, t5):
            e3, e5 = self.table3_error[k], self.table5_error[k]
            v3 = ("ok" if abs(e3) <= c.table3_tolerance else "MISSED") + ("" if a else " (not fitted)")
            v5 = ("ok" if abs(e5) <= c.table5_tolerance else "MISSED") + ("" if b else " (not fitted)")
            lines.append(f"| {k} | {signed(100 * e3)} % | {v3} | {signed(100 * e5)} % | {v5} |")
        lines += ["", "| parameter | prior | calibrated | bounds | unit |", "|---|---|---|---|---|"]
        for p, v in zip(c.fitted, self.x):
            flag = " (on a bound)" if p.name in self.on_bound else ""
            lines.append(f"| {p.name} | {p.prior:g} | {v:.4g}{flag} | [{p.lower:g}, {p.upper:g}] | {p.unit} |")
        lines += ["", "Singular values of the Jacobian of the targeted log-frequency errors (in tolerance units, per "
                  f"whole parameter range): {', '.join(f'{s:.3g}' for s in self.singular_values)}; "
                  f"{int(np.sum(self.singular_values > 1))} combinations are confined by the data (value > 1).", "",
                  f"Pinned by the data (weight > 0.5 in those combinations): {', '.join(self.pinned) or 'none'}.", "",
                  f"Left free by the data (held by the prior): {', '.join(self.free) or 'none'}."]
        if self.claim:
            k = self.claim
            lines += ["", f"Design claim (Table 4's optimum, target -9 dB at the seat, cabin floor <= "
                      f"{c.floor_claim_db:g} dB; claim weight {c.claim_weight:g}): seat change "
                      f"{signed(k['seat_delta_db'])} dB, cabin-floor RMS change {signed(k['floor_delta_db'])} dB, "
                      f"seat change moves by at most {fixed(k['seat_spread_db'])} dB for 5 cm seat moves; "
                      f"present seat level {fixed(k['seat_db'])} dB."]
        return "\n".join(lines) + "\n"


def _start_key(model: Model, calib: Calibration, x0: np.ndarray, max_nfev: int) -> str:
    """What a start's result depends on: the model, the fit's settings and parameters, its initial point."""
    import hashlib
    import json

    spec = [model.digest, repr(calib.parameters), calib.regularization, calib.table3_tolerance,
            calib.table5_tolerance, calib.exclude, calib.exclude_table5, max_nfev, x0.tolist()]
    if calib.claim_weight > 0:  # keeps the keys of modal-only checkpoints as they were
        spec += [calib.claim_weight, calib.claim_tolerance_db, calib.floor_claim_db]
    spec = json.dumps(spec)
    return hashlib.sha256(spec.encode()).hexdigest()


def calibrate(model: Model, calib: Calibration, *, starts: int | None = None, max_nfev: int = 200,
              progress: Callable[[str], None] | None = None, checkpoint: str | Path | None = None,
              x0: np.ndarray | None = None, bar: bool = False) -> CalibrationResult:
    """Bounded multi-start least squares (scipy ``least_squares``, trust-region reflective), seeded.

    The first start is the prior; the others are drawn uniformly inside the bounds with ``calib.seed``.

    Parameters
    ----------
    model : Model
        The model whose unpublished quantities are fitted (its fitted values are replaced, not used).
    calib : Calibration
        Parameters, priors, bounds, tolerances and exclusions.
    starts : int, optional
        Number of starts (default ``calib.starts``).
    max_nfev : int
        Residual evaluations per start.
    progress : callable, optional
        Called with one line per finished start.
    checkpoint : path, optional
        A JSON-lines file that gets each start's result as it completes; starts already in it (same model,
        settings and initial point) are not run again, so an interrupted calibration resumes.
    x0 : array, optional
        The first start (default: the prior); the others are drawn as always.
    bar : bool
        Show a tqdm progress bar on stderr (starts, with the evaluations of the running one).
    """
    import json

    from scipy.optimize import least_squares

    params = calib.fitted
    lo, hi = calib.bounds()
    n_starts = calib.starts if starts is None else starts
    rng = np.random.default_rng(calib.seed)
    first = calib.prior() if x0 is None else np.clip(np.asarray(x0, dtype=float), lo, hi)
    x0s = [first] + [lo + rng.random(len(lo)) * (hi - lo) for _ in range(n_starts - 1)]
    evals = [0]
    pbar = None
    if bar:
        from tqdm import tqdm

        pbar = tqdm(total=len(x0s), unit="start", desc="calibrate", leave=False, dynamic_ncols=True)

    def fun(x):
        evals[0] += 1
        if pbar is not None and evals[0] % 64 == 0:
            pbar.set_postfix_str(f"{evals[0]} evaluations", refresh=True)
        return residuals(model, calib, x)

    done: dict[str, dict] = {}
    if checkpoint is not None and Path(checkpoint).exists():
        for line in Path(checkpoint).read_text().splitlines():
            try:
                rec = json.loads(line)
                done[rec["key"]] = rec
            except (ValueError, KeyError, TypeError):  # a line cut short by the crash: run that start again
                continue
    best_x, best_cost, costs = None, math.inf, []
    for i, x0 in enumerate(x0s):
        key = _start_key(model, calib, x0, max_nfev)
        if key in done:
            x_i, cost = np.array(done[key]["x"], dtype=float), float(done[key]["cost"])
            note = " (from the checkpoint)"
        else:
            try:
                sol = least_squares(fun, x0, bounds=(lo, hi), x_scale=hi - lo, diff_step=1e-4, max_nfev=max_nfev)
            except (ValueError, np.linalg.LinAlgError) as exc:  # a start in a degenerate corner: skip it
                if progress:
                    progress(f"start {i + 1}/{len(x0s)}: failed ({exc})")
                continue
            x_i, cost, note = sol.x, float(sol.cost), ""
            if checkpoint is not None:
                with open(checkpoint, "a", encoding="utf-8") as fh:  # one line per start, flushed at once
                    fh.write(json.dumps({"key": key, "start": i, "x": x_i.tolist(), "cost": cost}) + "\n")
                    fh.flush()
                    os.fsync(fh.fileno())
        costs.append(cost)
        if pbar is not None:
            pbar.update(1)
        if progress:
            progress(f"start {i + 1}/{len(x0s)}: cost {cost:.4g}{note}")
        if cost < best_cost:
            best_x, best_cost = x_i, cost
    if pbar is not None:
        pbar.close()
    if best_x is None:
        raise ModelError(f"{calib.source}: no start of the calibration converged")
    x = best_x
    fitted = apply(model, params, x)
    r3, r5 = _target_residuals(fitted)
    span = hi - lo
    on_bound = tuple(p.name for p, v, a, b in zip(params, x, lo, hi) if min(v - a, b - v) < 1e-3 * (b - a))
    J = _jacobian(lambda y: residuals(model, calib, y), x, lo, hi)
    # Frequency rows are in tolerance units, columns per whole range: a singular value above 1 is a
    # combination of parameters the targets confine to less than its range.
    J = J[: J.shape[0] - len(params)] * span[None, :]
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    strong = sv > 1.0
    weight = np.sqrt(np.sum((vt[strong] ** 2), axis=0))
    pinned = tuple(p.name for p, w in zip(params, weight) if w > 0.5)
    free = tuple(p.name for p, w in zip(params, weight) if w <= 0.5)
    exp = lambda r: {k: math.expm1(v) for k, v in zip(paper.TABLE3, r)}  # noqa: E731
    from ..paper.claim import claim

    return CalibrationResult(calib, x, float(best_cost), exp(r3), {k: math.expm1(v) for k, v in
                             zip(paper.TABLE5_OPTIMAL, r5)}, on_bound, sv, pinned, free, tuple(costs),
                             claim(fitted).to_json())


def _jacobian(fun: Callable, x: np.ndarray, lo: np.ndarray, hi: np.ndarray, rel: float = 0.005) -> np.ndarray:
    """Central-difference Jacobian with steps of ``rel`` × each range (one-sided at a bound)."""
    cols = []
    for i in range(len(x)):
        h = rel * (hi[i] - lo[i])
        a, b = x.copy(), x.copy()
        a[i], b[i] = max(lo[i], x[i] - h), min(hi[i], x[i] + h)
        cols.append((fun(b) - fun(a)) / (b[i] - a[i]))
    return np.array(cols).T


def feasibility(model: Model, calib: Calibration, *, starts: int = 2, max_nfev: int = 150) -> "CalibrationResult":
    """The same fit with the excluded modes put back in: the evidence behind an exclusion.

    If the best compromise over all modes still misses the excluded ones badly, or drives parameters to
    their bounds, no plausible geometry meets them together with the rest.
    """
    return calibrate(model, replace(calib, exclude=(), exclude_table5=()), starts=starts, max_nfev=max_nfev)


def _format_array(a: np.ndarray) -> str:
    if a.ndim == 1:
        return "[" + ", ".join(f"{v:.6g}" for v in a) + "]"
    return "[" + ", ".join(_format_array(r) for r in a) + "]"


def write_calibrated(model_path: str | Path, model: Model, result: CalibrationResult) -> str:
    """The model file's text with each calibrated leaf rewritten (value and ``source = "calibrated ..."``).

    Only the lines of the calibrated keys change; comments and everything else stay as they are.
    """
    calibrated = apply(model, result.calibration.fitted, result.x)
    text = Path(model_path).read_text()
    keys = sorted({p.key for p in result.calibration.fitted})
    lines = text.splitlines(keepends=True)
    table = ""
    for i, line in enumerate(lines):
        header = re.match(r"^\[([^\]]+)\]\s*$", line)
        if header:
            table = header.group(1)
            continue
        m = re.match(r"^(\w+) = \{ value = (.*), unit = \"([^\"]*)\", source = \"([^\"]*)\" \}\s*$", line)
        if not m or f"{table}.{m.group(1)}" not in keys:
            continue
        key = f"{table}.{m.group(1)}"
        names = ", ".join(p.name for p in result.calibration.fitted if p.key == key)
        value = np.asarray(calibrated.values[key], dtype=float)
        if m.group(3) != "m" and m.group(3) != "":
            raise ModelError(f"{model_path}: {key}: calibrated values are written in m or dimensionless, not {m.group(3)!r}")
        lines[i] = (f'{m.group(1)} = {{ value = {_format_array(value)}, unit = "{m.group(3)}", '
                    f'source = "calibrated ({Path(result.calibration.source).name}: {names})" }}\n')
    return "".join(lines)


@dataclass(frozen=True, eq=False)
class UncertaintyResult:
    """Predictions over the admitted geometries: one row per accepted sample."""

    names: tuple[str, ...]
    samples: np.ndarray
    seat_level_db: np.ndarray
    paper_optimum_delta_db: np.ndarray
    untabulated_hz: dict
    acceptance: float
    paper_optimum_floor_delta_db: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def table(self) -> str:
        def row(label, v, unit):
            return (f"| {label} | {fixed(np.median(v), 3)} | {fixed(np.percentile(v, 5), 3)} | {fixed(np.percentile(v, 95), 3)} "
                    f"| {fixed(np.min(v), 3)} | {fixed(np.max(v), 3)} | {unit} |")
        lines = [f"{len(self.seat_level_db)} admitted geometries (acceptance {fixed(100 * self.acceptance, 0)} %)", "",
                 "| prediction | median | 5 % | 95 % | min | max | unit |", "|---|---|---|---|---|---|---|",
                 row("seat level at 27.7 Hz", self.seat_level_db, "dB"),
                 row("paper optimum (Table 4 ratios), level change", self.paper_optimum_delta_db, "dB")]
        if len(self.paper_optimum_floor_delta_db):
            lines.append(row("paper optimum, cabin-floor RMS change", self.paper_optimum_floor_delta_db, "dB"))
        for k, v in self.untabulated_hz.items():
            lines.append(row(f"{k} (not in the tables)", v, "Hz"))
        return "\n".join(lines) + "\n"

    def plot(self):
        from ..analyses.plots import uncertainty_figure

        return uncertainty_figure(self)


def _within(model: Model, calib: Calibration, reference: tuple[np.ndarray, np.ndarray] | None = None) -> bool:
    """Every targeted mode within tolerance; a mode the calibration could not meet may not get worse than
    it is in ``reference`` (its errors at the calibrated point) plus the tolerance."""
    r3, r5 = (np.abs(np.expm1(r)) for r in _target_residuals(model))
    k3, k5 = calib.targeted()
    lim3 = np.full(len(r3), calib.table3_tolerance)
    lim5 = np.full(len(r5), calib.table5_tolerance)
    if reference is not None:
        lim3 = np.maximum(lim3, reference[0] + calib.table3_tolerance / 2)
        lim5 = np.maximum(lim5, reference[1] + calib.table5_tolerance / 2)
    return bool(np.all(r3[k3] <= lim3[k3]) and np.all(r5[k5] <= lim5[k5]))


def uncertainty(model: Model, calib: Calibration, n: int, *, step: float = 0.02, seed: int | None = None,
                progress: Callable[[int, int], None] | None = None) -> UncertaintyResult:
    """Bounded random walk over every listed parameter (fitted and unfitted), from the calibrated model.

    A step moves each parameter by a normal draw of ``step`` × its range (reflected at the bounds; the step
    adapts to keep about a quarter of the proposals) and is accepted when every targeted mode stays within
    its tolerance (a mode the calibration could not meet may not get worse by more than half its tolerance);
    ``n`` accepted samples are returned.
    ``model`` must already hold the calibrated values (the walk starts from it).
    """
    from ..dynamics.assembly import assemble
    from ..paper.claim import claim

    params = calib.parameters
    lo, hi = calib.bounds(params)
    x = np.array([_current(model, p) for p in params])
    rng = np.random.default_rng(calib.seed if seed is None else seed)
    start = apply(model, params, x)
    reference = tuple(np.abs(np.expm1(r)) for r in _target_residuals(start))
    if not _within(start, calib, reference):  # pragma: no cover - cannot fail by construction
        raise ModelError("the starting model is not admitted")
    rows, levels, deltas, floor = [], [], [], []
    extra = {k: [] for k in ("floor.roll", "floor.bending_2", "floor.torsion_2")}
    tried = accepted_recent = 0
    while len(rows) < n and tried < 50 * n:
        tried += 1
        if tried % 20 == 0:  # keep the acceptance near a quarter: smaller steps when most are refused
            step *= 0.6 if accepted_recent < 3 else (1.4 if accepted_recent > 10 else 1.0)
            accepted_recent = 0
        y = x + rng.normal(0.0, step, len(x)) * (hi - lo)
        y = np.where(y < lo, 2 * lo - y, y)
        y = np.where(y > hi, 2 * hi - y, y)
        y = np.clip(y, lo, hi)
        m = apply(model, params, y)
        if not _within(m, calib, reference):
            continue
        x = y
        accepted_recent += 1
        sys_ = assemble(m)  # the numpy assembly: MuJoCo's linearisation to 1e-10, without a compile
        md = linear.modes(sys_)
        ids = modeid.identify(m, sys_, md)
        c = claim(m, sys_)
        rows.append(y)
        levels.append(c.seat_db)
        deltas.append(c.seat_delta_db)
        floor.append(c.floor_delta_db)
        for k in extra:
            extra[k].append(md.frequency_hz[ids.index(k)])
        if progress:
            progress(len(rows), n)
    return UncertaintyResult(tuple(p.name for p in params), np.array(rows), np.array(levels), np.array(deltas),
                             {k: np.array(v) for k, v in extra.items()}, len(rows) / max(tried, 1), np.array(floor))


def _current(model: Model, p: Parameter) -> float:
    """The value ``p`` has in ``model`` now (inverse of :func:`apply` for its first target)."""
    arr = np.asarray(model.values[p.key], dtype=float)
    v, sign = arr[p.targets[0]], p.target_signs()[0]
    if p.kind == "component":
        return float(sign * v)
    a, b = _angles(v)
    return math.degrees(sign * (b if p.kind == "tilt_yz" else a))
