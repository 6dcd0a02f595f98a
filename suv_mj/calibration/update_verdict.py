"""The verdict of an update: the test explained, or what the chosen variables cannot explain and what could.

**Explained** when every paired mode's frequency error lies within :data:`EXPLAINED_SIGMA` (3) of its one-sigma
uncertainty (the test's tolerance, or the identification's own) and no variable was driven to a bound. Otherwise
the variables cannot explain the test, and the verdict names the modes with the largest residuals, the variables
at their bounds, and the **parameters that could**: every mass and stiffness of the model (not only the chosen
ones), ranked by the share of the remaining misfit that changing that parameter alone would remove (the
least-squares step along its column of first-order modal sensitivities, d ln f = ½ φᵀ(p ∂K/∂p − ω² p ∂M/∂p)φ / ω²
of each paired mode, in the residuals' units), with the factor it would take.

**Consequences.** When the design quantities re-predicted after the update move by more than
:data:`SEAT_SHIFT_DB` (3 dB) of seat level, or a design's change in level turns sign, the verdict says so first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["EXPLAINED_SIGMA", "SEAT_SHIFT_DB", "Suspect", "Verdict", "design_warnings", "explaining_parameters",
           "verdict"]

#: Every frequency residual within this many of its one-sigma uncertainties: the test is explained.
EXPLAINED_SIGMA = 3.0
#: A re-predicted seat level that moves by more than this (dB) is a consequence the verdict states first.
SEAT_SHIFT_DB = 3.0
#: Parameters listed as able to explain the misfit: at most this many, each removing at least this share of it.
_SUSPECTS, _SUSPECT_SHARE = 6, 0.05


@dataclass(frozen=True)
class Suspect:
    """A model parameter that alone would remove ``share`` of the misfit at the factor ``ratio``."""

    key: str
    ratio: float
    share: float
    chosen: bool

    def to_dict(self) -> dict:
        return {"key": self.key, "ratio": self.ratio, "share_percent": 100 * self.share, "chosen": self.chosen}


@dataclass(frozen=True)
class Verdict:
    """``explained``; the frequency error rms and max (%) after; ``worst`` ((test mode, error %, residual in
    sigmas), ...) largest first; ``at_bounds`` the variables driven to a bound; ``suspects`` the parameters that
    could explain the misfit; ``warnings`` the design consequences to state first."""

    explained: bool
    rms_percent: float
    max_percent: float
    worst: tuple
    at_bounds: tuple
    suspects: tuple
    warnings: tuple = ()
    excluded: tuple = ()  # (test mode, sigmas) left out as mispaired

    def to_dict(self) -> dict:
        return {"explained": self.explained, "frequency_error_rms_percent": self.rms_percent,
                "frequency_error_max_percent": self.max_percent,
                "largest_residuals": [{"test_mode": n, "frequency_error_percent": e, "sigmas": s}
                                      for n, e, s in self.worst],
                "at_bounds": list(self.at_bounds), "could_explain": [s.to_dict() for s in self.suspects],
                "left_out_as_mispaired": [{"test_mode": n, "sigmas": x} for n, x in self.excluded],
                "warnings": list(self.warnings), "text": self.headline()}

    def headline(self) -> str:
        if self.explained:
            return (f"converged: the test is explained (frequency error rms {self.rms_percent:.2f} %, max "
                    f"{self.max_percent:.2f} %, every mode within {EXPLAINED_SIGMA:g} sigma of its uncertainty)")
        return (f"the variables cannot explain this test (frequency error rms {self.rms_percent:.2f} %, max "
                f"{self.max_percent:.2f} %)")

    def lines(self, minus: str = "-") -> list[str]:
        """The verdict as text: the warnings, the headline, and what is left unexplained."""
        from ..util.numbers import signed

        out = [f"warning: {w}" for w in self.warnings] + [self.headline()]
        if self.excluded:
            out.append("  left out as mispaired (a residual the variables cannot come near: a blend of two modes, or "
                       "one the model lacks): " + ", ".join(f"{n} ({x:.1f} sigma)" for n, x in self.excluded))
        if self.explained:
            return out
        if self.worst:
            out.append("  largest residuals: " + ", ".join(
                f"{n} {signed(e, 1, minus)} % ({s:.1f} sigma)" for n, e, s in self.worst))
        if self.at_bounds:
            out.append(f"  driven to their bounds: {', '.join(self.at_bounds)}")
        if self.suspects:
            out.append("  parameters that could explain the rest (every mass and stiffness of the model, each "
                       "alone): " + ", ".join(f"{s.key} ×{s.ratio:.3g} ({100 * s.share:.0f} %"
                                              f"{', chosen' if s.chosen else ''})" for s in self.suspects))
        return out


def explaining_parameters(ps, test, corr, chosen=()) -> tuple[Suspect, ...]:
    """The masses and stiffnesses of ``ps.model`` (the model as tested) that alone would remove the largest share
    of the frequency misfit of the pairs ``corr`` against ``test`` (see the module's docstring)."""
    from .correlate import test_band_modes

    if not corr.pairs:
        return ()
    M, K, C = ps.present_matrices
    md = test_band_modes(ps.base.with_matrices(M, K, C), test)
    ids = list(corr.model_ids)  # the correlation's names of this model's modes, in the modes' order
    cols = [ids.index(p.model_id) for p in corr.pairs]
    phi, w2 = md.shapes[:, cols], (2 * math.pi * md.frequency_hz[cols]) ** 2
    sigma = np.array([test.sigma(p.index) for p in corr.pairs])
    r = np.array([math.log(p.model_frequency_hz / p.test_frequency_hz) for p in corr.pairs]) / sigma
    rr = float(r @ r)
    if rr <= 0:
        return ()
    out = []
    from ..dynamics.parametric import ParametricSystem

    keys = [k for k in ps.keys if k.endswith((".mass", ".stiffness"))]
    for start in range(0, len(keys), 64):  # the parts a chunk at a time: a large model's would fill the memory
        chunk = ParametricSystem.build(ps.model, ps.base, keys=keys[start:start + 64])
        out += _suspects_of(chunk, phi, w2, sigma, r, rr, chosen)
    out.sort(key=lambda s: -s.share)
    return tuple(out[:_SUSPECTS])


def _suspects_of(ps, phi, w2, sigma, r, rr, chosen) -> list[Suspect]:
    out = []
    for k, P in list(ps.stiffness_parts.items()) + list(ps.mass_parts.items()):
        mass = k in ps.mass_parts
        scaled = P if mass else ps.present[k] * P  # p ∂M/∂p (the part at present) or p ∂K/∂p
        if ps.present[k] == 0:
            continue
        quad = np.sum(phi * (scaled @ phi), axis=0)
        g = (-0.5 * quad if mass else 0.5 * quad / w2) / sigma  # d ln f / d ln p, in the residuals' units
        gg = float(g @ g)
        if gg <= 1e-12 * len(g):
            continue
        step = -float(g @ r) / gg
        share = float(g @ r) ** 2 / (gg * rr)
        if share >= _SUSPECT_SHARE and abs(step) < math.log(20):
            out.append(Suspect(k, math.exp(step), share, k in set(chosen)))
    return out


def design_warnings(before, after, *, has_paper_design: bool) -> tuple[str, ...]:
    """The consequences of the update for the design quantities (``before``/``after``: DesignPrediction)."""
    from ..util.numbers import signed
    from .predictions import NULL_DB

    if before is None or after is None:
        return ()
    out = []
    shift = after.seat_level_db - before.seat_level_db
    if abs(shift) > SEAT_SHIFT_DB:
        out.append(f"the update moves the predicted seat level by {signed(shift, 2)} dB ({before.seat_level_db:.2f} "
                   f"-> {after.seat_level_db:.2f} dB), more than {SEAT_SHIFT_DB:g} dB")
    pairs = [("our optimum's change", before.optimum_delta_db, after.optimum_delta_db)]
    if has_paper_design:
        pairs.insert(0, ("the paper's optimum's change", before.paper_optimum_delta_db, after.paper_optimum_delta_db))
    if after.optimum_is_null and not before.optimum_is_null:
        out.append(f"our optimum (study optimize) of the updated model is a null of the seat response (below "
                   f"{NULL_DB:g} dB: the seat on a node at exactly the idle frequency), where before it changed the "
                   f"level by {signed(before.optimum_delta_db, 2)} dB")
        pairs = pairs[:-1]
    for name, b, a in pairs:
        if b is None or a is None:
            continue
        if (b < 0) != (a < 0) and max(abs(a), abs(b)) > 0.01:
            out.append(f"{name} in seat level turns from {signed(b, 2)} dB to {signed(a, 2)} dB: the design "
                       "claim reverses on the updated model")
        elif abs(a - b) > SEAT_SHIFT_DB:
            out.append(f"{name} in seat level moves from {signed(b, 2)} dB to {signed(a, 2)} dB")
    return tuple(out)


def verdict(fit, test, after, ps_tested, *, warnings=()) -> Verdict:
    """The verdict of ``fit`` (UpdateFit) on ``test`` with the correlation ``after`` (the model as tested; its
    parametric system ``ps_tested``, or a callable that builds it: needed only when the test is not explained)."""
    worst = []
    inside = True
    left = {n for n, _ in getattr(fit, "excluded", ())}
    kept = [p for p in after.pairs if p.test_name not in left]
    e = [p.frequency_error for p in kept]
    for p in kept:
        s = test.sigma(p.index)
        sig = abs(math.log(p.model_frequency_hz / p.test_frequency_hz)) / s
        worst.append((p.test_name, 100 * p.frequency_error, sig))
        inside &= sig <= EXPLAINED_SIGMA
    worst.sort(key=lambda w: -w[2])
    explained = inside and not fit.on_bound and bool(kept)
    from dataclasses import replace

    if not explained and callable(ps_tested):
        ps_tested = ps_tested()
    suspects = () if explained else explaining_parameters(ps_tested, test, replace(after, pairs=tuple(kept)),
                                                           fit.keys)
    rms = 100 * float(np.sqrt(np.mean(np.square(e)))) if e else math.nan
    mx = 100 * float(np.max(np.abs(e))) if e else math.nan
    return Verdict(explained, rms, mx, tuple(worst[:3]), tuple(fit.on_bound), suspects, tuple(warnings),
                   tuple(getattr(fit, "excluded", ())))
