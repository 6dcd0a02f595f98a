"""The fit of an update: masses, stiffnesses and dampings moved so that the model's modes match a test's.

The unknowns are the log-ratios u = ln(value / prior) of the chosen variables (priors: the model file's
values), bounded by the ``--vars`` ratios. The residuals, in units of what the test can tell:

- per pair, the frequency error ln(f_model / f_test) over the test's frequency tolerance (1 % unless the test
  says otherwise);
- per pair with shapes, (1 − MAC) over ``mac_tolerance``;
- per variable, the pull toward the prior, ``regularization`` × u / ln(HI / LO): weak, it holds only what the
  test leaves free.

The model is the fast parametric path on the numpy assembly (:mod:`suv_mj.dynamics.parametric` on
:func:`suv_mj.dynamics.assembly.assemble`; no MJCF). Bounded least squares (scipy's trust-region reflective)
runs in rounds of ``round_evals`` evaluations: each round starts from the pairs of the model where the last
ended (shape pairs are re-assigned at every evaluation, by greatest summed MAC; id and frequency pairs keep
their model mode id), and each finished round is one line of the checkpoint, so an interrupted update
resumes where it was and gives what an uninterrupted one gives. The fit stops when a round converges with the
pairs it started from, or when ``max_evals`` are spent.

At the end, the Jacobian of the test's residuals says what the test pins: its singular values with the columns
per whole log range (as the calibration's: above 1, the test confines that combination of variables to less
than its range), and, with the prior's rows, the covariance s²(JᵀJ)⁻¹ of u, where s² is the residual's mean
square per degree of freedom when the test has more residuals than variables (else 1: the tolerances).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..dynamics import linear
from ..util.numbers import significant
from .checkpoint import Checkpoint, key
from .correlate import MIN_MAC, assign_by_shape, correlate, model_modes, no_pairs, shape_mac
from .modal_test import ModalTest, UpdateError

__all__ = ["FitSettings", "UpdateFit", "fit"]


@dataclass(frozen=True)
class FitSettings:
    """How the update fits: ``mac_tolerance`` (the unit of 1 − MAC), ``regularization`` (the prior's weight),
    ``min_mac`` (shape pairs below it are not the same mode), ``max_evals`` (residual evaluations in all, as
    scipy counts them), ``round_evals`` (per round, between checkpoints), ``max_rounds``."""

    mac_tolerance: float = 0.1
    regularization: float = 0.02
    min_mac: float = MIN_MAC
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
        SI values before and after.
    lower, upper : (p,) arrays
        Bounds as ratios to the prior.
    cost : float
        Half the sum of squared residuals at the end (scipy's).
    evaluations, rounds : int
        Residual evaluations (as scipy counts them) and rounds.
    singular_values : (p,) array
        Of the test residuals' Jacobian, columns per whole log range, descending.
    combinations : (p, p) array
        The right singular vectors (rows), in the order of ``singular_values``.
    sigma : (p,) array
        One-sigma uncertainty of ln(value) (multiply by 100 for a per-cent uncertainty, small values).
    on_bound : tuple of str
        Variables that ended within 0.1 % of the log range of a bound.
    converged : bool
        The last round converged with the pairs it started from.
    residual_scale : float
        s, the factor the uncertainties carry: the residuals' root mean square per degree of freedom (1 where
        the test has no more residuals than variables).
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

    @property
    def ratios(self) -> np.ndarray:
        return self.values / self.prior

    @property
    def pinned(self) -> tuple[str, ...]:
        """Variables with weight over 0.5 in the combinations the test confines (singular value > 1)."""
        strong = self.singular_values > 1.0
        weight = np.sqrt(np.sum(self.combinations[strong] ** 2, axis=0))
        return tuple(k for k, w in zip(self.keys, weight) if w > 0.5)

    @property
    def free(self) -> tuple[str, ...]:
        return tuple(k for k in self.keys if k not in self.pinned)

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
    """The residuals of the log-ratios ``u`` for one round's pairs (see the module's docstring)."""

    def __init__(self, ps, keys, prior, lo, hi, test: ModalTest, settings: FitSettings):
        self.ps, self.keys, self.prior = ps, tuple(keys), np.asarray(prior, float)
        self.log_lo, self.log_hi = np.log(lo), np.log(hi)
        self.test, self.settings = test, settings
        self.shaped: list[int] = []
        self.by_id: list[tuple[int, str]] = []
        self.evaluations = 0

    def values(self, u) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.keys, self.prior * np.exp(u))}

    def modes(self, u, need_ids: bool):
        """(model modes at the test's channels, the mode ids or None) of the design ``u``."""
        values = self.values(u)
        sys_ = self.ps.system(values)
        md = linear.modes(sys_)
        ids = None
        if need_ids:
            from ..analyses import modeid

            ids = modeid.identify(self.ps.model.with_params(values), sys_, md)
        return model_modes(self.test, sys_, md, ids or tuple(f"mode {j}" for j in range(len(md.frequency_hz)))), ids

    def set_pairs(self, u) -> tuple:
        """The round's pairs from the model at ``u``: shape pairs by MAC, the others by model mode id."""
        mm, ids = self.modes(u, True)
        corr = correlate(self.test, mm, min_mac=self.settings.min_mac)
        self.shaped = sorted(p.index for p in corr.pairs if p.by == "MAC")
        self.by_id = sorted((p.index, p.model_id) for p in corr.pairs if p.by != "MAC")
        return tuple(self.shaped), tuple(self.by_id)

    def data(self, u) -> np.ndarray:
        """The test's residuals (tolerance units)."""
        self.evaluations += 1
        mm, ids = self.modes(u, bool(self.by_id))
        tol = self.test.frequency_tolerance
        out = []
        if self.shaped:
            macs = shape_mac(self.test, mm)
            pick = assign_by_shape(self.test, mm, macs, self.shaped)
            for i in self.shaped:
                j = pick[i]
                out += [math.log(mm.frequency_hz[j] / self.test.modes[i].frequency_hz) / tol,
                        (1.0 - macs[i, j]) / self.settings.mac_tolerance]
        for i, mode_id in self.by_id:
            j = ids.index(mode_id)
            out.append(math.log(mm.frequency_hz[j] / self.test.modes[i].frequency_hz) / tol)
        return np.array(out)

    def prior_rows(self, u) -> np.ndarray:
        return self.settings.regularization * np.asarray(u) / (self.log_hi - self.log_lo)

    def __call__(self, u) -> np.ndarray:
        return np.concatenate([self.data(u), self.prior_rows(u)])


def _round_key(model_digest: str, test: ModalTest, keys, lo, hi, settings: FitSettings, u0, pairs, budget) -> str:
    """What a round's result depends on: the model, the test, the variables and bounds, the settings, its start,
    pairs and budget."""
    return key(model_digest, test.digest, test.kind, test.frequency_tolerance, list(keys), list(map(float, lo)),
               list(map(float, hi)), repr(settings), [float(x) for x in u0], [list(p) for p in pairs], int(budget))


def _jacobian(fun: Callable, u: np.ndarray, lo: np.ndarray, hi: np.ndarray, h: float = 1e-3) -> np.ndarray:
    """Differences in u with steps ``h`` in ln(value): central, or the one-sided of smaller size where the two
    sides disagree (a mode id that changes hands within the step: the other side is the smooth one)."""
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
    return np.array(cols).T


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
    from scipy.optimize import least_squares

    settings = settings or FitSettings()
    keys = tuple(keys)
    prior = np.array([ps.present[k] for k in keys], float)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    obj = _Objective(ps, keys, prior, lo, hi, test, settings)
    ulo, uhi = np.log(lo), np.log(hi)
    span = uhi - ulo
    u = np.zeros(len(keys))
    done = Checkpoint(checkpoint)
    spent, rounds, converged, cost = 0, 0, False, math.nan
    pairs = obj.set_pairs(u)
    if not any(pairs):
        raise no_pairs(test.source, settings.min_mac)
    while spent < settings.max_evals and rounds < settings.max_rounds:
        budget = min(settings.round_evals, settings.max_evals - spent)
        k = _round_key(ps.model.digest, test, keys, lo, hi, settings, u, pairs, budget)
        rec = done.get(k)
        if rec is None:
            # Solved in z = 1 + (u − LO)/(HI − LO) ∈ [1, 2]: each variable in units of its range, and away from 0,
            # because trust-region reflective starts with a trust radius of |z0| (a start at 0 would crawl).
            z0 = np.clip(1 + (u - ulo) / span, 1 + 1e-9, 2 - 1e-9)
            sol = least_squares(lambda z: obj(ulo + (z - 1) * span), z0, bounds=(1.0, 2.0), diff_step=1e-5,
                                max_nfev=budget)
            sol.x = ulo + (sol.x - 1) * span
            rec = {"round": rounds, "u": sol.x.tolist(), "nfev": int(sol.nfev), "status": int(sol.status),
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
        if converged or stalled or not any(pairs):
            break
    if not any(pairs):
        raise UpdateError(f"{test.source}: the update lost every pair of test and model modes")
    J = _jacobian(obj, u, ulo, uhi)
    n = len(keys)
    Jd = J[: J.shape[0] - n]
    _, sv, vt = np.linalg.svd(Jd * span[None, :], full_matrices=False)
    if len(sv) < n:  # fewer residuals than variables: the rest of the combinations are not seen at all
        sv = np.concatenate([sv, np.zeros(n - len(sv))])
        vt = np.vstack([vt, _complement(vt, n)])
    r = obj.data(u)
    dof = len(r) - n
    s2 = float(r @ r / dof) if dof > 0 else 1.0
    cov = s2 * np.linalg.inv(J.T @ J)
    sigma = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    on_bound = tuple(k for k, x, a, b in zip(keys, u, ulo, uhi) if min(x - a, b - x) < 1e-3 * (b - a))
    return UpdateFit(keys, prior, prior * np.exp(u), lo, hi, cost, spent, rounds, sv, vt, sigma, on_bound, converged,
                     float(np.sqrt(s2)))


def _complement(vt: np.ndarray, n: int) -> np.ndarray:
    """An orthonormal basis of what the rows of ``vt`` leave out (n − rows vectors of length n)."""
    q, _ = np.linalg.qr(np.vstack([vt, np.eye(n)]).T)
    return q[:, len(vt):n].T
