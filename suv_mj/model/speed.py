"""Engine speed and the idle-speed band: rpm ↔ order frequency, a model at another idle speed, ``--rpm`` parsing.

The excitation is the ``excitation.order``-th engine order (2 for the four-cylinder gas torque of eq. 6), so an
engine speed of N rpm excites at f = order × N / 60 Hz (830 rpm → 27.67 Hz, which the paper rounds to 27.7 Hz).
The gas torque amplitude of eq. 6 is taken as the same at every speed of the band (an assumption: the idle gas
pressure is not published against speed).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from . import Model

__all__ = ["IDLE_BAND_HALF_WIDTH_RPM", "RPM_RANGE", "add_rpm_option", "at_engine_speed", "default_band",
           "order_frequency", "parse_rpm", "parse_rpm_range", "rpm_for_frequency", "rpm_range_type"]

#: Engine speeds the commands accept (rpm): below 100 rpm the FFT windows outgrow ``solver.max_duration``.
RPM_RANGE = (100.0, 10000.0)
#: Half width of the default idle-speed band (rpm): idle wanders by ±50–100 rpm with load (A/C, alternator, cold start).
IDLE_BAND_HALF_WIDTH_RPM = 50.0


def order_frequency(model: Model, rpm) -> np.ndarray | float:
    """Excitation frequency (Hz) of ``model``'s engine order at engine speed ``rpm``: order × rpm / 60."""
    f = model.excitation.order * np.asarray(rpm, dtype=float) / 60.0
    return float(f) if np.ndim(f) == 0 else f


def rpm_for_frequency(model: Model, frequency_hz) -> np.ndarray | float:
    """Engine speed (rpm) whose order frequency is ``frequency_hz``: 60 f / order."""
    r = 60.0 * np.asarray(frequency_hz, dtype=float) / model.excitation.order
    return float(r) if np.ndim(r) == 0 else r


def at_engine_speed(model: Model, rpm: float | None) -> Model:
    """``model`` idling at ``rpm`` (engine speed and excitation frequency order × rpm / 60 together); None: as is."""
    if rpm is None:
        return model
    return model.with_params({"excitation.engine_speed": float(rpm) * 2.0 * math.pi / 60.0,
                              "excitation.frequency": model.excitation.order * float(rpm) / 60.0})


def default_band(model: Model) -> tuple[float, float]:
    """The idle-speed band (rpm) a command marks by default: the model's idle speed ± 50 rpm (780–880 rpm)."""
    r = round(model.excitation.rpm)
    return (r - IDLE_BAND_HALF_WIDTH_RPM, r + IDLE_BAND_HALF_WIDTH_RPM)


def _check(value: float, what: str) -> float:
    lo, hi = RPM_RANGE
    if not math.isfinite(value) or not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"{what}: choose engine speeds between {lo:g} and {hi:g} rpm")
    return value


def parse_rpm(text: str) -> float:
    """``--rpm N``: an engine speed in rpm (a number, optionally followed by 'rpm')."""
    t = str(text).strip().removesuffix("rpm").strip()
    try:
        value = float(t)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an engine speed in rpm, e.g. --rpm 850") from None
    return _check(value, f"{text} rpm")


def parse_rpm_range(text: str, option: str = "--rpm") -> tuple[float, float]:
    """``LOW:HIGH`` in rpm (``LOW < HIGH``), e.g. ``650:1100``."""
    lo, sep, hi = str(text).partition(":")
    try:
        a, b = float(lo), float(hi)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LOW:HIGH in rpm, e.g. {option} 780:880") from None
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LOW:HIGH in rpm, e.g. {option} 780:880")
    _check(a, text)
    _check(b, text)
    if not a < b:
        raise argparse.ArgumentTypeError(f"{text}: LOW must be below HIGH")
    return a, b


def rpm_range_type(option: str):
    """An argparse ``type`` for ``LOW:HIGH`` in rpm whose messages name ``option`` (:func:`parse_rpm_range`)."""
    def parse(text: str) -> tuple[float, float]:
        return parse_rpm_range(text, option)

    parse.__name__ = "rpm range"
    return parse


def add_rpm_option(parser: argparse.ArgumentParser, *, band: bool = False) -> None:
    """Add ``--rpm N`` (evaluate at another idle speed) and, with ``band``, ``--rpm-band LOW:HIGH`` to ``parser``.

    The one definition every command that takes an engine speed uses (idle, whatif, frf, ods, the studies).
    """
    parser.add_argument("--rpm", type=parse_rpm, default=None, metavar="N",
                        help="idle at N rpm: the excitation at order × N / 60 Hz (default: the model's excitation.engine_speed)")
    if band:
        parser.add_argument("--rpm-band", type=rpm_range_type("--rpm-band"), default=None, metavar="LOW:HIGH",
                            help="also evaluate over this idle-speed band (rpm), LOW:HIGH around the model's idle speed")
