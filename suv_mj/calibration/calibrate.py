"""Calibration's names in one place: the specification, the geometry, the fit, checkpoints, rewriting, uncertainty.

Each job has its own module (``spec``, ``geometry``, ``targets``, ``fit``, ``checkpoint``, ``rewrite``,
``uncertainty``, ``report``, ``reproducibility``); this one re-exports the names ``calibrate.py`` has always had,
so ``from suv_mj.calibration import calibrate as cal`` keeps working. The engine knows no paper: the targets
(which frequencies, which extra residuals) come from the caller — the paper's are in :mod:`suv_mj.paper.targets`.
"""

from __future__ import annotations

from .fit import CalibrationResult, assess, calibrate, check_moves, feasibility, residuals, start_key
from .geometry import apply, current
from .rewrite import check_rewritable, write_calibrated
from .spec import DEFAULT_CALIBRATION, Calibration, CalibrationFileError, Parameter, check_against, load_calibration
from .targets import ExtraTarget, FrequencyTable, Targets, frequencies, modal_frequencies
from .uncertainty import UncertaintyResult, uncertainty, within

__all__ = ["DEFAULT_CALIBRATION", "Calibration", "CalibrationFileError", "CalibrationResult", "ExtraTarget",
           "FrequencyTable", "Parameter", "Targets", "UncertaintyResult", "apply", "assess", "calibrate",
           "check_against", "check_moves", "check_rewritable", "current", "feasibility", "frequencies",
           "load_calibration", "modal_frequencies", "residuals", "start_key", "uncertainty", "within",
           "write_calibrated"]
