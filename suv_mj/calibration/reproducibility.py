"""How far a rerun may differ from a shipped calibration and still agree with it: the stated tolerances, the
verdicts they keep stable, and the comparison.

A multi-start bounded least squares with a budget of evaluations is chaotic in its last digits: two machines
whose BLAS round differently follow slightly different paths and stop at slightly different points. So a rerun
is not expected to repeat the shipped files byte for byte; it *agrees* with them when every quantity below is
within its tolerance, and then the shipped files are left as they are. The tolerances are an order of
magnitude above the spread measured between reruns whose inputs differ in the last digit (README, Calibration),
and far below anything the report's conclusions rest on.

A verdict on a frequency error is ``ok`` or ``MISSED`` only when the error clears its tolerance by more than
:data:`ERROR_TOLERANCE` either way; a margin inside it is reported as ``at the limit``, so a rerun that agrees
within the tolerances can never turn an ``ok`` into ``MISSED`` or back.
"""

from __future__ import annotations

from typing import Mapping, Sequence

__all__ = ["COST_TOLERANCE", "ERROR_TOLERANCE", "FREQUENCY_TOLERANCE_HZ", "LEVEL_TOLERANCE_DB", "PARAMETER_TOLERANCE",
           "SWEEP_ERROR_TOLERANCE", "SWEEP_FREQUENCY_TOLERANCE_HZ", "SWEEP_LEVEL_TOLERANCE_DB", "UNSTABLE_SEAT_SPREAD_DB",
           "calibration_differences", "differences", "seat_tolerance_db", "verdict"]

#: A fitted parameter: a fraction of its range (bounds).
PARAMETER_TOLERANCE = 1e-3
#: A frequency error (f/f_target − 1): absolute, as a fraction (5e-4 is 0.05 percentage points).
ERROR_TOLERANCE = 5e-4
#: A level measure of an extra target (the design claim's seat and cabin-floor changes): dB.
LEVEL_TOLERANCE_DB = 0.01
#: A frequency of a design (the optimum's bounce frequencies): Hz.
FREQUENCY_TOLERANCE_HZ = 0.01
#: The fit's cost (half the sum of squared residuals): relative.
COST_TOLERANCE = 1e-4

# A sweep over a weight (the Pareto front) chains its fits, each warm-started from the last, so the differences
# in the last digits grow along the chain: its points are held to wider tolerances, again several times the
# spread measured between two sweeps whose inputs differ in the last digit (README, Calibration).
#: A frequency error of a point of a sweep (0.002 is 0.2 percentage points).
SWEEP_ERROR_TOLERANCE = 2e-3
#: A level measure of a point of a sweep (dB), where the seat change is stable under seat moves.
SWEEP_LEVEL_TOLERANCE_DB = 0.2
#: An optimum frequency of a point of a sweep (Hz).
SWEEP_FREQUENCY_TOLERANCE_HZ = 0.1
#: A seat change that moves by more than this under 5 cm seat moves (dB) sits near a nodal line of the floor: a
#: fit may stop anywhere along that line, so its seat change and spread are held only to 1.5 times that spread.
UNSTABLE_SEAT_SPREAD_DB = 0.5


def verdict(error: float, tolerance: float) -> str:
    """``ok`` if ``|error|`` is below ``tolerance`` by more than :data:`ERROR_TOLERANCE`, ``MISSED`` if above it by
    more, else ``at the limit`` (a margin a rerun within the tolerances could change)."""
    margin = abs(error) - tolerance
    if margin < -ERROR_TOLERANCE:
        return "ok"
    if margin > ERROR_TOLERANCE:
        return "MISSED"
    return "at the limit"


def seat_tolerance_db(spread_db: float) -> float:
    """How closely a sweep point's seat change (and its spread) must be reproduced, given how much it moves under
    5 cm seat moves."""
    return SWEEP_LEVEL_TOLERANCE_DB if spread_db <= UNSTABLE_SEAT_SPREAD_DB else 1.5 * spread_db


def differences(expected: Mapping[str, float], actual: Mapping[str, float], tolerance: Mapping[str, float] | float,
                what: str = "") -> list[str]:
    """The keys whose values differ by more than their tolerance (``tolerance``: one for all, or by key), and
    keys missing on either side, as one line each."""
    out = []
    for k in sorted(set(expected) | set(actual)):
        if k not in expected or k not in actual:
            out.append(f"{what}{k}: only in the {'rerun' if k in actual else 'shipped'} result")
            continue
        tol = tolerance if isinstance(tolerance, (int, float)) else tolerance[k]
        d = abs(float(actual[k]) - float(expected[k]))
        if not d <= tol:
            out.append(f"{what}{k}: {float(expected[k]):.6g} shipped, {float(actual[k]):.6g} rerun "
                       f"(differ by {d:.3g}, tolerance {tol:.3g})")
    return out


def calibration_differences(shipped, rerun, *, levels: Sequence[str] = ()) -> list[str]:
    """Where the rerun's :class:`~suv_mj.calibration.fit.CalibrationResult` differs from the shipped one beyond
    the tolerances: parameters (per range), errors per table, the extra target's ``levels`` (dB), the cost."""
    c = shipped.calibration
    span = {p.name: (p.upper - p.lower) * PARAMETER_TOLERANCE for p in c.fitted}
    out = differences({p.name: v for p, v in zip(c.fitted, shipped.x)},
                      {p.name: v for p, v in zip(rerun.calibration.fitted, rerun.x)}, span, "parameter ")
    for t, a, b in zip(shipped.targets.tables, shipped.errors, rerun.errors):
        out += differences(a, b, ERROR_TOLERANCE, f"{t.label} error ")
    out += differences({k: shipped.extra[k] for k in levels if k in shipped.extra},
                       {k: rerun.extra[k] for k in levels if k in rerun.extra}, LEVEL_TOLERANCE_DB, "")
    if not abs(rerun.cost - shipped.cost) <= COST_TOLERANCE * max(shipped.cost, 1e-12):
        out.append(f"cost: {shipped.cost:.6g} shipped, {rerun.cost:.6g} rerun (relative tolerance {COST_TOLERANCE:g})")
    return out
