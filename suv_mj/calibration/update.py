"""Update the model against a modal test: correlate, fit the chosen variables, correlate again, re-predict.

:func:`variables` turns ``--vars KEY[:LO:HI]`` into the variables (the studies' spelling and default bounds; the
bounds must contain the prior, ratio 1). :func:`update` pairs the test's modes with the model's
(:mod:`~suv_mj.calibration.correlate`), fits (:mod:`~suv_mj.calibration.update_fit`), writes the updated model file's
text (:mod:`~suv_mj.calibration.model_text`, provenance ``updated: <test file>``) and re-predicts the design
quantities on the model before and after (:mod:`~suv_mj.calibration.predictions`). It returns an
:class:`~suv_mj.calibration.update_result.UpdateResult`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from .checkpoint import Checkpoint, key
from .update_fit import FitSettings, fit
from .measured_modes import ModalTest, UpdateError

__all__ = ["Variables", "correlation_of", "update", "variables"]


class Variables:
    """The update's variables: ``keys``, bounds ``lower``/``upper`` as ratios to the prior (LO ≤ 1 ≤ HI), and
    ``setup``: the keys that describe the test's set-up rather than the vehicle (fitted, then put back to their
    prior in the updated model and its re-predictions: the vehicle in service)."""

    def __init__(self, keys, lower, upper, setup=()):
        self.keys, self.lower, self.upper = tuple(keys), np.asarray(lower, float), np.asarray(upper, float)
        self.setup = tuple(setup)


def variables(ps, specs: Sequence[str], setup: Sequence[str] = ()) -> Variables:
    """The variables of ``--vars`` options and of ``--setup`` options (the same spelling, KEY[:LO:HI]).

    Without either, the model's design variables with their declared bounds (as the studies). Any model file
    takes ``--vars``: a key without bounds gets its declared bounds where the file declares it, else the
    studies' defaults.

    Raises
    ------
    ModelError
        One line naming where the fault is: the option (``--vars`` or ``--setup``) for an unknown key, malformed
        bounds, bounds that exclude the present value, a key given twice; the model file's
        ``design.variables.<key>`` for declared bounds that exclude it.
    """
    from ..studies.design import DesignSpace

    specs, setup = list(specs), list(setup)
    if not specs and not setup:
        space = DesignSpace.declared(ps, study="update")
        where = [f"{ps.model.source}: design.variables.{k}" for k in space.keys]
    else:
        parts = [DesignSpace.from_specs(ps, specs, option="--vars"), DesignSpace.from_specs(ps, setup, option="--setup")]
        seen = {}
        for option, texts, part in zip(("--vars", "--setup"), (specs, setup), parts):
            for text, k in zip(texts, part.keys):
                canon = ps.model.canonical_key(k)
                if canon in seen:
                    raise UpdateError(f"{option} {text}: {k} is given twice (also {seen[canon]})")
                seen[canon] = f"{option} {text}"
        space = DesignSpace(parts[0].keys + parts[1].keys, np.concatenate([parts[0].present, parts[1].present]),
                            np.concatenate([parts[0].lower, parts[1].lower]),
                            np.concatenate([parts[0].upper, parts[1].upper]))
        declared = {ps.model.canonical_key(d.key) for d in ps.model.design}
        where = [f"{ps.model.source}: design.variables.{t.split(':')[0].strip()} (the bounds of {option} {t})"
                 if ":" not in t and ps.model.canonical_key(t.strip()) in declared else f"{option} {t}"
                 for option, texts in (("--vars", specs), ("--setup", setup)) for t in texts]
    for text, k, a, b in zip(where, space.keys, space.lower, space.upper):
        if not a <= 1.0 <= b:
            raise UpdateError(f"{text}: the bounds {a:g}:{b:g} exclude the present value (ratio 1); an "
                              f"update starts from the model file's value of {k}")
    return Variables(space.keys, space.lower, space.upper, space.keys[len(specs):] if setup else ())


def correlation_of(model, test: ModalTest, *, min_mac: float, window: float | None = None, sys=None):
    """The correlation of ``model`` (fast numpy assembly) with ``test``, its modes named by id."""
    from ..analyses import modeid
    from ..dynamics.assembly import assemble
    from .correlate import correlate, model_modes

    from ..lab.pairing import FREQUENCY_WINDOW
    from .correlate import test_band_modes

    sys_ = assemble(model) if sys is None else sys
    md = test_band_modes(sys_, test)
    ids = modeid.identify(model, sys_, md)

    return correlate(test, model_modes(test, sys_, md, ids), min_mac=min_mac,
                     window=FREQUENCY_WINDOW if window is None else window)


def _prediction(model, paper_ratios, done: Checkpoint, say, bars: bool = False):
    """:func:`~suv_mj.calibration.predictions.predict`, kept in the checkpoint by model digest and ratios."""
    from .predictions import DesignPrediction, predict

    k = key("prediction", model.digest, sorted((paper_ratios or {}).items()))
    rec = done.get(k)
    if rec is not None:
        return DesignPrediction.from_dict(rec["prediction"])
    say(f"design quantities of {model.digest[:12]}: seat level, the given design, study optimize ...")
    pred = predict(model, paper_ratios=paper_ratios, progress=bars)
    done.add(k, {"prediction": pred.to_dict()})
    return pred


def update(model, test: ModalTest, space: Variables, *, settings: FitSettings | None = None,
           paper_ratios: Mapping[str, float] | None = None, model_text: str | None = None, file_model=None,
           checkpoint: str | Path | None = None, progress: Callable[[str], None] | None = None,
           predict: bool = True, progress_bars: bool = False):
    """Update ``model`` against ``test`` by moving the variables of ``space``.

    Parameters
    ----------
    model : Model
        The model before the update (the model file with any ``--set``/``--scale``): the priors.
    test : ModalTest
        The measured modes (:func:`~suv_mj.calibration.read.read_test`).
    space : Variables
        The variables and their bounds (:func:`variables`); its ``setup`` keys are fitted to the test, then left
        at their prior in the updated model, the model file and the predictions after (the vehicle in service).
    settings : FitSettings, optional
    paper_ratios : mapping, optional
        ``{key: ratio to present}`` of the paper's optimum (Table 4's ratios; paper data, given by the caller),
        re-predicted before and after; None: left out.
    model_text, file_model : optional
        The model file's text and the model it loads to (without overrides): the updated file is that text
        with the changed lines rewritten. Default: the model written whole (:func:`suv_mj.model.dumps`).
    checkpoint : path, optional
        JSON-lines file of the finished rounds and predictions (resume).
    progress : callable, optional
        One line per stage and round.
    predict : bool
        Re-predict the design quantities before and after (two ``study optimize`` runs); False leaves them out.
    progress_bars : bool
        The re-predictions' progress bars on stderr.
    """
    from ..dynamics.assembly import assemble
    from ..dynamics.parametric import ParametricSystem
    from ..model import dumps, loads
    from .model_text import changed_keys, updated_text
    from .update_result import UpdateResult

    settings = settings or FitSettings()
    say = progress or (lambda msg: None)
    sys_ = assemble(model)
    ps = ParametricSystem.build(model, sys_, keys=space.keys)  # the chosen variables' parts only
    before = correlation_of(model, test, min_mac=settings.min_mac, window=settings.window, sys=sys_)
    say(f"fitting {len(space.keys)} variables to {len(test.modes)} test modes "
        f"({len(before.pairs)} paired before the update) ...")
    result = fit(ps, space.keys, space.lower, space.upper, test, settings, checkpoint=checkpoint, progress=say)
    # the variables the test does not see keep their prior (exactly: the fit held them there)
    fitted_values = {k: v for k, v, lab in zip(result.keys, result.values.tolist(), result.labels)
                     if lab != "not identified"}
    as_tested = model.with_params(fitted_values)
    updated = model.with_params({k: v for k, v in fitted_values.items() if k not in space.setup})
    sys_tested = assemble(as_tested)
    after = correlation_of(as_tested, test, min_mac=settings.min_mac, window=settings.window, sys=sys_tested)
    done = Checkpoint(checkpoint)
    pred_before = _prediction(model, paper_ratios, done, say, progress_bars) if predict else None
    pred_after = _prediction(updated, paper_ratios, done, say, progress_bars) if predict else None
    from .update_verdict import design_warnings, verdict

    warnings = design_warnings(pred_before, pred_after, has_paper_design=paper_ratios is not None)
    judged = verdict(result, test, after, lambda: ParametricSystem.build(as_tested, sys_tested, keys=()),
                     warnings=warnings)
    file_model = model if file_model is None else file_model
    note = f"updated: {test.source}"
    fitted = set(changed_keys(model, updated))
    provenance = {k: note if k in fitted else f"{model.provenance.get(k, 'file')}; set by --set/--scale before "
                  f"the update" for k in changed_keys(file_model, updated)}
    text = updated_text(model_text if model_text is not None else dumps(file_model), file_model, updated, provenance)
    check = loads(text, "the updated model file")
    for k, v in updated.values.items():
        w = check.values[k]
        if isinstance(v, (str, tuple)) or isinstance(w, (str, tuple)):  # names, not numbers
            continue
        if not np.allclose(np.asarray(w, float), np.asarray(v, float), rtol=1e-8, atol=1e-12):
            raise UpdateError(f"the updated model file does not load back to the updated model ({k})")
    return UpdateResult(test, result, before, after, pred_before, pred_after, text, updated, model.source,
                        paper_ratios is not None, space.setup, judged)
