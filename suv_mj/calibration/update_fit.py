"""The fit of an update: masses, stiffnesses and dampings moved so that the model's modes match a test's.

The unknowns are the log-ratios u = ln(value / prior) of the chosen variables (priors: the model file's
values), bounded by the ``--vars`` ratios. The residuals, in units of what the test can tell:

- per pair, the frequency error ln(f_model / f_test) over that mode's one-sigma uncertainty (an identification's
  own, or the test's tolerance: 1 % unless the test says otherwise);
- per pair with shapes, (1 − MAC) over ``mac_tolerance``;
- per variable, the pull toward the prior, ``regularization`` × u / ln(HI / LO): weak, it holds only what the
  test leaves free.

The model is the fast parametric path on the numpy assembly (:mod:`suv_mj.dynamics.parametric` on
:func:`suv_mj.dynamics.assembly.assemble`; no MJCF, only the chosen variables' parts added to the prior's
matrices). Bounded least squares (scipy's trust-region reflective) runs in rounds of ``round_evals`` evaluations:
each round starts from the pairs of the model where the last ended (:func:`suv_mj.calibration.correlate.correlate`,
the pairing rule of the lab), and within a round each paired model mode is followed by its shape (mass-weighted
MAC with the round's start), so the residuals stay smooth. Each finished round is one line of the checkpoint: an
interrupted update resumes where it was and gives what an uninterrupted one gives. The fit stops when a round
converges with the pairs it started from, or when ``max_evals`` are spent.

**What the test pins.** The singular values of the Jacobian of the test's residuals, with the columns per whole
log range (as the calibration's: above 1, the test confines that combination of variables to less than its
range), and the **uncertainty**: the residual-scaled Gauss–Newton covariance s²(JᵀJ)⁻¹ of u, J with the prior's
rows, s² = max(1, the data residuals' sum of squares per degree of freedom): the stated uncertainties, widened
when the misfit is larger than they allow. The 95 % interval is u ± q σ, q Student's t quantile of the degrees of
freedom where the residuals scale it, else the normal one (1.96). Each variable is then

- **not identified** when the test cannot see it: its σ with the stated uncertainties alone (s = 1: what the
  test would tell of it were the model right) is wider than :data:`WEAK_SHARE` (25 %) of its log range
  ln(HI/LO). It is held at its prior (the least seen such variable is held and the fit run again without it, until
  every variable left is seen) and written unchanged;
- **identified**: seen, and its σ (residual-scaled) at most :data:`IDENTIFIED_SHARE` (2 %) of its log range
  (±2.8 % for a stiffness bounded by half and twice its prior);
- **weakly identified**: seen, and its σ wider than that (a misfit the variables cannot remove can make it wide:
  the table gives it);
- **driven to its bound**: seen, and within 0.1 % of the log range of a bound: the test asks for more than the
  bounds allow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..lab.pairing import FREQUENCY_WINDOW
from ..util.numbers import significant
from .checkpoint import Checkpoint, key
from .correlate import MIN_MAC, correlate, model_modes, no_pairs, test_band_modes
from .measured_modes import ModalTest, UpdateError

__all__ = ["CONFIDENCE", "IDENTIFIED_SHARE", "WEAK_SHARE", "FitSettings", "UpdateFit", "fit"]

#: The posterior σ of ln(value) as a share of the variable's log range ln(HI/LO): at most this, identified ...
IDENTIFIED_SHARE = 0.02
#: ... at most this, weakly identified; wider, not identified (held at its prior).
WEAK_SHARE = 0.25
#: The reported interval's probability.
CONFIDENCE = 0.95
_NORMAL_975 = 1.959963984540054  #: the standard normal's 97.5 % quantile
#: Student's t 97.5 % quantiles for 3-10 degrees of freedom (the standard tables, e.g. Abramowitz & Stegun 26.10)
_T_975 = {3: 3.182446305, 4: 2.776445105, 5: 2.570581836, 6: 2.446911851, 7: 2.364624252, 8: 2.306004135,
          9: 2.262157163, 10: 2.228138852}
#: A variable within this share of its log range of a bound is driven to that bound.
BOUND_SHARE = 1e-3
#: After the fit, a test mode paired by shape or frequency (not named by id) whose frequency residual exceeds this
#: many sigmas, and this many times the residuals' robust scale, is left out as mispaired and the fit run again:
#: an identified pole that blends two modes, or one the model does not have.
OUTLIER_SIGMA = 5.0


@dataclass(frozen=True)
class FitSettings:
    """How the update fits: ``mac_tolerance`` (the unit of 1 − MAC), ``regularization`` (the prior's weight),
    ``min_mac`` and ``window`` (the pairing rule: least MAC, relative frequency window), ``max_evals`` (residual
    evaluations in all, as scipy counts them), ``round_evals`` (per round, between checkpoints), ``max_rounds``."""

    mac_tolerance: float = 0.1
    regularization: float = 0.02
    min_mac: float = MIN_MAC
    window: float = FREQUENCY_WINDOW
    max_evals: int = 400
    round_evals: int = 60
    max_rounds: int = 12


@dataclass(frozen=True, eq=False)
class UpdateFit:
    """The fitted variables and what the test says about them.

    Attributes
    ----------
    keys : tuple of str
        The variables.
    prior, values : (p,) arrays
        SI values before and after (a variable not identified: its prior).
    lower, upper : (p,) arrays
        Bounds as ratios to the prior.
    cost : float
        Half the sum of squared residuals at the end (scipy's).
    evaluations, rounds : int
        Residual evaluations (as scipy counts them) and rounds, every pass of the fit together.
    singular_values : (p,) array
        Of the test residuals' Jacobian at the end (every variable, columns per whole log range), descending.
    combinations : (p, p) array
        The right singular vectors (rows), in the order of ``singular_values``.
    sigma : (p,) array
        One-sigma uncertainty of ln(value) (multiply by 100 for a per-cent uncertainty, small values).
    on_bound : tuple of str
        Variables within 0.1 % of the log range of a bound.
    converged : bool
        The last round converged with the pairs it started from.
    residual_scale : float
        s, the factor the uncertainties carry (at least 1).
    labels : tuple of str
        Per variable: ``identified``, ``weakly identified``, ``not identified``, ``driven to its lower bound`` or
        ``driven to its upper bound``.
    quantile : float
        q of the 95 % interval u ± q σ.
    dof : int
        The data residuals' degrees of freedom (residuals less the variables fitted).
    residuals : (r,) array
        The data residuals at the end (tolerance units), frequency first then (1 − MAC) per pair.
    excluded : tuple of (str, float)
        Test modes left out as mispaired after a fit (name, frequency residual in sigmas then).
    """

    keys: tuple[str, ...]
    prior: np.ndarray
    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    cost: float
    evaluations: int
    rounds: int
    singular_values: np.ndarray
    combinations: np.ndarray
    sigma: np.ndarray
    on_bound: tuple[str, ...]
    converged: bool
    residual_scale: float = 1.0
    labels: tuple = ()
    quantile: float = _NORMAL_975
    dof: int = 0
    residuals: np.ndarray = None
    excluded: tuple = ()

    @property
    def ratios(self) -> np.ndarray:
        return self.values / self.prior

    @property
    def interval(self) -> np.ndarray:
        """(p, 2) the 95 % interval of each ratio, exp(u ± q σ)."""
        u = np.log(self.ratios)
        return np.exp(np.column_stack([u - self.quantile * self.sigma, u + self.quantile * self.sigma]))

    def label(self, key: str) -> str:
        return self.labels[self.keys.index(key)]

    @property
    def pinned(self) -> tuple[str, ...]:
        """The identified variables (σ at most :data:`IDENTIFIED_SHARE` of the log range)."""
        return tuple(k for k, lab in zip(self.keys, self.labels) if lab == "identified")

    @property
    def weak(self) -> tuple[str, ...]:
        return tuple(k for k, lab in zip(self.keys, self.labels) if lab == "weakly identified")

    @property
    def free(self) -> tuple[str, ...]:
        """The variables not identified: held at their prior."""
        return tuple(k for k, lab in zip(self.keys, self.labels) if lab == "not identified")

    def combination_text(self, i: int, threshold: float = 0.25, minus: str = "-") -> str:
        """The ``i``-th combination as ``+0.71 ln key -0.70 ln key`` (components above ``threshold``; ``minus``: the
        minus sign)."""
        from ..util.numbers import signed

        v = self.combinations[i]
        v = v * (1 if v[np.argmax(np.abs(v))] > 0 else -1)  # the sign of a singular vector is arbitrary
        parts = [f"{signed(c, 2, minus)} ln {k}" for c, k in sorted(zip(v, self.keys), key=lambda t: -abs(t[0]))
                 if abs(c) >= threshold]
        return " ".join(parts)


class _Objective:
    """The residuals of the log-ratios ``u`` of the variables ``keys`` for one round's pairs (see the module's
    docstring)."""

    def __init__(self, ps, keys, prior, lo, hi, test: ModalTest, settings: FitSettings, exclude=()):
        self.ps, self.keys, self.prior = ps, tuple(keys), np.asarray(prior, float)
        self.exclude = set(exclude)
        self.log_lo, self.log_hi = np.log(lo), np.log(hi)
        self.test, self.settings = test, settings
        self.pairs: list[tuple[int, int, bool]] = []  # (test mode, model mode at the round's start, with a shape)
        self.by_id: dict[int, str] = {}  # test mode → the model mode id it names
        self.start: np.ndarray | None = None  # the paired model modes' shapes at the round's start
        self.sigma = np.array([test.sigma(i) for i in range(len(test.modes))])
        self.evaluations = 0

    def values(self, u) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.keys, self.prior * np.exp(u))}

    def system(self, u):
        """The linear system of the design ``u``: the prior's matrices plus the chosen variables' parts."""
        M, K, C = self.ps.stacked(self.keys, (self.prior * np.exp(u))[None, :])
        return self.ps.base.with_matrices(M[0], K[0], C[0])

    def set_pairs(self, u) -> tuple:
        """The round's pairs from the model at ``u`` (the pairing rule), as (test mode, model mode id)."""
        from ..analyses import modeid

        sys_ = self.system(u)
        md = test_band_modes(sys_, self.test)
        ids = modeid.identify(self.ps.model.with_params(self.values(u)), sys_, md)
        corr = correlate(self.test, model_modes(self.test, sys_, md, ids), min_mac=self.settings.min_mac,
                         window=self.settings.window)
        self.pairs = [(p.index, ids.index(p.model_id), p.mac is not None) for p in corr.pairs
                      if p.index not in self.exclude]
        self.by_id = {p.index: p.model_id for p in corr.pairs if p.by == "id"}
        self.start = md.shapes[:, [j for _, j, _ in self.pairs]]
        self.mass = sys_.M
        return tuple((i, ids[j]) for i, j, _ in self.pairs)

    def data(self, u) -> np.ndarray:
        """The test's residuals (tolerance units): the frequency of every pair, then (1 − MAC) of those with
        shapes."""
        from ..util.assignment import linear_sum_assignment
        from ..util.mac import mac

        self.evaluations += 1
        sys_ = self.system(u)
        md = test_band_modes(sys_, self.test)
        # each paired model mode followed by its shape: the mode of greatest mass-weighted MAC with its start; a
        # mode the test names by id is that id's mode wherever it goes (the test says which mode it is)
        follow = mac(self.start, md.shapes, weight=self.mass)
        _, cols = linear_sum_assignment(-follow)
        if self.by_id:
            from ..analyses import modeid

            ids = modeid.identify(self.ps.model.with_params(self.values(u)), sys_, md)
            cols = [ids.index(self.by_id[i]) if i in self.by_id else j for (i, _, _), j in zip(self.pairs, cols)]
        mm = model_modes(self.test, sys_, md, tuple(f"mode {j}" for j in range(len(md.frequency_hz))))
        freq, shape = [], []
        for (i, _, shaped), j in zip(self.pairs, cols):
            t = self.test.modes[i]
            freq.append(math.log(mm.frequency_hz[j] / t.frequency_hz) / self.sigma[i])
            if shaped:
                shape.append((1.0 - float(mac(t.shape, mm.shapes[:, j])[0, 0])) / self.settings.mac_tolerance)
        return np.array(freq + shape)

    def prior_rows(self, u) -> np.ndarray:
        return self.settings.regularization * np.asarray(u) / (self.log_hi - self.log_lo)

    def __call__(self, u) -> np.ndarray:
        return np.concatenate([self.data(u), self.prior_rows(u)])


def _round_key(model_digest: str, test: ModalTest, keys, lo, hi, settings: FitSettings, u0, pairs, budget) -> str:
    """What a round's result depends on: the model, the test, the variables and bounds, the settings, its start,
    pairs and budget."""
    return key(model_digest, test.digest, test.kind, test.frequency, test.frequency_tolerance,
               [m.frequency_sigma for m in test.modes], list(keys), list(map(float, lo)), list(map(float, hi)),
               repr(settings), [float(x) for x in u0], [list(p) for p in pairs], int(budget))


def _jacobian(fun: Callable, u: np.ndarray, lo: np.ndarray, hi: np.ndarray, h: float = 1e-3) -> np.ndarray:
    """Differences in u with steps ``h`` in ln(value): central, or the one-sided of smaller size where the two
    sides disagree (a mode that changes hands within the step: the other side is the smooth one)."""
    f0 = fun(u)
    cols = []
    for i in range(len(u)):
        a, b = u.copy(), u.copy()
        a[i], b[i] = max(lo[i], u[i] - h), min(hi[i], u[i] + h)
        fa, fb = fun(a), fun(b)
        back = (f0 - fa) / (u[i] - a[i]) if a[i] < u[i] else None
        fwd = (fb - f0) / (b[i] - u[i]) if b[i] > u[i] else None
        if back is None or fwd is None:
            cols.append(fwd if back is None else back)
            continue
        central = (fb - fa) / (b[i] - a[i])
        jump = np.abs(fwd - back) > 0.5 * np.maximum(np.abs(fwd), np.abs(back)) + 1e-6
        cols.append(np.where(jump, np.where(np.abs(fwd) < np.abs(back), fwd, back), central))
    return np.array(cols).T if cols else np.zeros((len(f0), 0))


def _rounds(obj: _Objective, u: np.ndarray, ulo, uhi, settings: FitSettings, done: Checkpoint, spent: int,
            rounds: int, progress) -> tuple:
    """The rounds of one pass of the fit from ``u``: (u, evaluations, rounds, converged, cost, pairs)."""
    from scipy.optimize import least_squares

    span = uhi - ulo
    converged, cost = False, math.nan
    pairs = obj.set_pairs(u)
    if not pairs:
        raise no_pairs(obj.test.source, settings.min_mac, settings.window)
    while spent < settings.max_evals and rounds < settings.max_rounds:
        budget = min(settings.round_evals, settings.max_evals - spent)
        k = _round_key(obj.ps.model.digest, obj.test, obj.keys, np.exp(ulo), np.exp(uhi), settings, u, pairs,
                       budget)
        rec = done.get(k)
        if rec is None:
            # Solved in z = 1 + (u − LO)/(HI − LO) ∈ [1, 2]: each variable in units of its range, and away from 0,
            # because trust-region reflective starts with a trust radius of |z0| (a start at 0 would crawl).
            z0 = np.clip(1 + (u - ulo) / span, 1 + 1e-9, 2 - 1e-9)
            sol = least_squares(lambda z: obj(ulo + (z - 1) * span), z0, bounds=(1.0, 2.0), diff_step=1e-5,
                                max_nfev=budget)
            x = ulo + (sol.x - 1) * span
            rec = {"round": rounds, "u": x.tolist(), "nfev": int(sol.nfev), "status": int(sol.status),
                   "cost": float(sol.cost)}
            done.add(k, rec)
            note = ""
        else:
            note = " (from the checkpoint)"
        moved = not np.array_equal(np.asarray(rec["u"], float), u)
        u = np.asarray(rec["u"], float)
        spent += int(rec["nfev"])
        rounds += 1
        cost = float(rec["cost"])
        new_pairs = obj.set_pairs(u)
        if progress:
            progress(f"round {rounds}: cost {significant(cost, 4)} after {spent} evaluations{note}")
        converged = int(rec["status"]) > 0 and new_pairs == pairs
        stalled = not moved and new_pairs == pairs  # the next round would repeat this one exactly
        pairs = new_pairs
        if converged or stalled or not pairs:
            break
    if not pairs:
        raise UpdateError(f"{obj.test.source}: the update lost every pair of test and model modes")
    return u, spent, rounds, converged, cost, pairs


def _covariance(obj: _Objective, u: np.ndarray, ulo, uhi) -> tuple:
    """(σ₀ of u with the stated uncertainties, data residuals, s, dof, Jacobian of the data rows) of the Gauss–Newton
    covariance (JᵀJ)⁻¹, J with the prior's rows; the residual-scaled σ is s σ₀."""
    J = _jacobian(obj, u, ulo, uhi)
    n = len(u)
    r = obj.data(u)
    dof = len(r) - n
    s2 = max(1.0, float(r @ r / dof)) if dof > 0 else 1.0
    cov = np.linalg.pinv(J.T @ J) if n else np.zeros((0, 0))
    return np.sqrt(np.clip(np.diag(cov), 0.0, None)), r, math.sqrt(s2), dof, J[: len(r)]


def _labels(keys, u, sigma0, scale, ulo, uhi) -> list[str]:
    """Each variable's label: not identified where the test cannot see it (σ₀, wherever the fit left it), then a seen
    one at a bound is driven to it, else identified or weakly by its residual-scaled σ = ``scale`` σ₀."""
    out = []
    for x, s0, a, b in zip(u, sigma0, ulo, uhi):
        span, s = b - a, scale * s0
        if s0 > WEAK_SHARE * span:
            out.append("not identified")
        elif x - a < BOUND_SHARE * span:
            out.append("driven to its lower bound")
        elif b - x < BOUND_SHARE * span:
            out.append("driven to its upper bound")
        elif s <= IDENTIFIED_SHARE * span:
            out.append("identified")
        else:
            out.append("weakly identified")
    return out


def fit(ps, keys: Sequence[str], lower, upper, test: ModalTest, settings: FitSettings | None = None, *,
        checkpoint: str | Path | None = None, progress: Callable[[str], None] | None = None) -> UpdateFit:
    """Fit the variables ``keys`` (bounds ``lower``/``upper`` as ratios to present) of ``ps.model`` to ``test``.

    Parameters
    ----------
    ps : ParametricSystem
        The model before the update, on the fast path (``ParametricSystem.build(model, assemble(model))``).
    keys, lower, upper
        The variables and their bounds (ratios to the prior, LO ≤ 1 ≤ HI).
    test : ModalTest
        The measured modes.
    settings : FitSettings, optional
    checkpoint : path, optional
        A JSON-lines file that gets each round as it completes; rounds in it (same model, test, variables,
        settings and start) are not run again.
    progress : callable, optional
        Called with one line per round.

    Raises
    ------
    UpdateError
        If no test mode pairs with a model mode.
    """
    settings = settings or FitSettings()
    keys = tuple(keys)
    prior = np.array([ps.present[k] for k in keys], float)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    ulo, uhi = np.log(lo), np.log(hi)
    u = np.zeros(len(keys))
    done = Checkpoint(checkpoint)
    spent = rounds = 0
    converged, cost = False, math.nan
    active = list(range(len(keys)))
    excluded: dict[int, float] = {}
    # Passes: fit the active variables, label them; those the test cannot see go back to their prior and the
    # others are fitted again without them, until every active variable is seen (or none is left); a mispaired
    # test mode (OUTLIER_SIGMA) leaves the test and the fit is run again.
    while True:
        obj = _Objective(ps, [keys[i] for i in active], prior[active], lo[active], hi[active], test, settings,
                         excluded)
        ua, spent, rounds, converged, cost, _ = _rounds(obj, u[active], ulo[active], uhi[active], settings, done,
                                                         spent, rounds, progress)
        u[active] = ua
        sig_a, r, s, dof, _ = _covariance(obj, ua, ulo[active], uhi[active])
        outliers = _outliers(obj, r)
        if outliers:
            excluded.update(outliers)
            if progress:
                progress("left out as mispaired: " + ", ".join(f"{test.modes[i].name} ({x:.1f} sigma)"
                                                                for i, x in outliers.items()))
            continue
        labels_a = _labels([keys[i] for i in active], ua, sig_a, s, ulo[active], uhi[active])
        unseen = [(sig_a[n] / (uhi[i] - ulo[i]), i) for n, (i, lab) in enumerate(zip(active, labels_a))
                  if lab == "not identified"]
        if not unseen:
            break
        # one at a time, the least seen first: without it the others may be seen (more degrees of freedom, and
        # the combinations it blurred come apart)
        unseen = [max(unseen)[1]]
        if progress:
            progress(f"not identified, held at the prior: {', '.join(keys[i] for i in unseen)}")
        u[unseen] = 0.0
        active = [i for i in active if i not in unseen]
        if not active:
            break
    # The whole picture: every variable's column (the held ones at their prior) for what the test pins, and the σ
    # of the held ones (what the test would say of them).
    whole = _Objective(ps, keys, prior, lo, hi, test, settings, excluded)
    whole.set_pairs(u)
    sig_all, _, s_all, _, Jd = _covariance(whole, u, ulo, uhi)
    n = len(keys)
    span = uhi - ulo
    _, sv, vt = np.linalg.svd(Jd * span[None, :], full_matrices=False)
    if len(sv) < n:  # fewer residuals than variables: the rest of the combinations are not seen at all
        sv = np.concatenate([sv, np.zeros(n - len(sv))])
        vt = np.vstack([vt, _complement(vt, n)])
    labels = ["not identified"] * n
    sigma = s_all * sig_all
    if active:  # the fitted variables: the last pass's covariance (the held ones fixed)
        sigma[active] = s * sig_a
        for i, lab in zip(active, _labels([keys[i] for i in active], u[active], sig_a, s, ulo[active], uhi[active])):
            labels[i] = lab
        res, dof = r, len(r) - len(active)
    else:
        res, dof, s = whole.data(u), 0, 1.0
        s = 1.0
    on_bound = tuple(keys[i] for i in range(n) if labels[i].startswith("driven"))
    q = t_quantile(0.5 + CONFIDENCE / 2, dof) if dof > 0 and s > 1.0 else _NORMAL_975
    return UpdateFit(keys, prior, prior * np.exp(u), lo, hi, cost, spent, rounds, sv, vt, sigma, on_bound, converged,
                     s, tuple(labels), q, int(dof), res,
                     tuple((test.modes[i].name, x) for i, x in excluded.items()))


def _outliers(obj: _Objective, r: np.ndarray) -> dict[int, float]:
    """{test mode: |frequency residual|} of the pairs not named by id whose residual after the fit exceeds
    :data:`OUTLIER_SIGMA`, and that many times the residuals' robust scale (1.4826 × their median absolute
    value): at most the worst one, and never the last few pairs (three are kept)."""
    freq = np.abs(r[: len(obj.pairs)])
    if len(freq) <= 3:
        return {}
    scale = max(1.0, 1.4826 * float(np.median(freq)))
    worst = int(np.argmax(freq))
    i = obj.pairs[worst][0]
    if freq[worst] > OUTLIER_SIGMA * scale and obj.test.modes[i].mode_id is None:
        return {i: float(freq[worst])}
    return {}


def t_quantile(p: float, dof: int) -> float:
    """Student's t quantile (``p`` = 0.975 here): exact for 1 and 2 degrees of freedom, the tables' values for 3 to
    10, the Cornish–Fisher expansion in the normal quantile beyond (Abramowitz & Stegun 26.7.5; within 1e-6 of
    the exact value from 11 on), without importing scipy.stats (seconds a process)."""
    if dof == 1:
        return math.tan(math.pi * (p - 0.5))
    if dof == 2:
        return (2 * p - 1) / math.sqrt(2 * p * (1 - p))
    if p != 0.975:
        raise ValueError("t_quantile: only the 97.5 % quantile is written out")
    if dof <= 10:
        return _T_975[dof]
    z, v = _NORMAL_975, float(dof)
    return (z + (z**3 + z) / (4 * v) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * v**2)
            + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * v**3)
            + (79 * z**9 + 776 * z**7 + 1482 * z**5 - 1920 * z**3 - 945 * z) / (92160 * v**4))


def _complement(vt: np.ndarray, n: int) -> np.ndarray:
    """An orthonormal basis of what the rows of ``vt`` leave out (n − rows vectors of length n)."""
    q, _ = np.linalg.qr(np.vstack([vt, np.eye(n)]).T)
    return q[:, len(vt):n].T
