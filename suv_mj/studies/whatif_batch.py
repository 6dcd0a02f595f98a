"""``whatif --cases``: a batch of named cases against one baseline, at the speed of the studies.

Each case is checked as the model loader checks an override (its variant model is built, so a bad value is
refused with its case and row before any work); a case that changes only masses, inertias, stiffnesses or
dampings and keeps the baseline's drive, solver and dB reference is a *fast* case: its modes are named by
tracking (:func:`suv_mj.analyses.modeid.track` on :func:`suv_mj.dynamics.linear.natural_modes`), and its seat
and cabin-floor levels come from the batched frequency-domain path (:meth:`ParametricSystem.responses`, chunks of
:data:`CHUNK` cases). A case that moves geometry, or changes the drive, the solver or the dB reference, is
*rebuilt*: linearised anew, as a single ``whatif`` does.

The time domain runs only where asked (``time_domain=True``, ``--time-domain``): MuJoCo then confirms every
case, the fast ones in rollouts of :data:`TD_CHUNK` patched models from their steady states (memory bounded by the
chunk), the rebuilt ones from rest, and ``seat_level_db`` is the time-domain level as ``suv-mj idle`` reports
it. Without it, ``seat_level_db``, ``baseline_db`` and ``delta_db`` are the exact frequency-domain levels and
``time_domain_db`` is null. The numbers of cases are bounded (:data:`MAX_CASES`, :data:`MAX_TIME_DOMAIN_CASES`,
:data:`MAX_REBUILT_CASES`) and a batch beyond them is refused before any work with its estimate. The result
keeps its cases as columns, and writes and prints them as a stream.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Mapping, Sequence

import numpy as np

from ..dynamics import linear, mjcf, simulate, spectrum
from ..analyses import modeid
from ..analyses.cabin import finite_or_none
from ..analyses.context import AnalysisContext
from ..model import Model, ModelError
from ..dynamics import order_run
from ..util.numbers import fixed, signed
from . import StudyError, sizes
from .cases import Case
from .runner import progress_bar
from .whatif import Baseline, WhatIf, cabin_floor_change, cabin_floor_db, cabin_floor_levels, evaluate

__all__ = ["CHUNK", "MAX_CASES", "MAX_REBUILT_CASES", "MAX_TIME_DOMAIN_CASES", "TD_CHUNK", "WhatIfBatch",
           "check_size", "run"]

MAX_CASES = 50_000  #: cases one batch may hold (a few minutes on this project's machine, frequency domain)
MAX_TIME_DOMAIN_CASES = 20_000  #: cases the time domain confirms in one batch (about 2 min of MuJoCo)
MAX_REBUILT_CASES = 500  #: cases that move geometry or change the drive: each is linearised anew
CHUNK = 256  #: cases per batched frequency-domain solve
TD_CHUNK = 64  #: cases per MuJoCo rollout (each holds a patched copy of the compiled model)
_ROW_BYTES = 1500  # what a case keeps until the batch is written (name, label, changes, a dozen modes, levels), about


class _Undamped:
    """The undamped modes a mode tracking reads: ``frequency_hz`` (ascending) and ``shapes`` (columns)."""

    def __init__(self, frequency_hz: np.ndarray, shapes: np.ndarray):
        self.frequency_hz, self.shapes = frequency_hz, shapes


@dataclass(frozen=True, eq=False)
class WhatIfBatch:
    """A batch of what-if cases against one baseline, case by case in columns (n cases).

    Attributes
    ----------
    names, labels : (n,) the cases' names and overrides
    frequency_hz : (n,) each case's excitation frequency (Hz)
    fd_db, fd_amplitude : (n,) the frequency-domain seat level (dB) and peak amplitude (m/s²)
    td_db, td_amplitude, converged : (n,) the time-domain level, amplitude and convergence (NaN / False where
        the time domain did not run); ``time_domain``: whether it ran
    baseline_fd_db, baseline_td_db : the present design's levels (the latter None without the time domain)
    mode_ids : the m mode ids in the present design's order; ``baseline_hz`` (m,), ``variant_hz`` (n, m)
    changes : (n,) {key: (present SI, variant SI)}; ``fast`` (n,) False where the case was rebuilt
    cabin_db : (n,) the cabin-floor level (dB), ``baseline_cabin_db`` the present design's
    level_reference : (n,) the dB reference of each case (m/s²)
    """

    names: tuple[str, ...]
    labels: tuple[str, ...]
    frequency_hz: np.ndarray
    fd_db: np.ndarray
    fd_amplitude: np.ndarray
    td_db: np.ndarray
    td_amplitude: np.ndarray
    converged: np.ndarray
    time_domain: bool
    baseline_fd_db: float
    baseline_td_db: float | None
    mode_ids: tuple[str, ...]
    baseline_hz: np.ndarray
    variant_hz: np.ndarray
    changes: tuple[dict, ...]
    fast: np.ndarray
    cabin_db: np.ndarray
    baseline_cabin_db: float
    level_reference: np.ndarray

    def __len__(self) -> int:
        return len(self.names)

    @property
    def domain(self) -> str:
        """"time" or "frequency": the domain of ``seat_level_db``, ``baseline_db`` and ``delta_db``."""
        return "time" if self.time_domain else "frequency"

    @property
    def baseline_db(self) -> float:
        return self.baseline_td_db if self.time_domain else self.baseline_fd_db

    @property
    def seat_level_db(self) -> np.ndarray:
        return self.td_db if self.time_domain else self.fd_db

    @property
    def delta_db(self) -> np.ndarray:
        return self.seat_level_db - self.baseline_db

    @property
    def cases(self) -> tuple[WhatIf, ...]:
        """Each case as a :class:`~suv_mj.studies.whatif.WhatIf` (built on request: a batch keeps columns)."""
        return tuple(self.case(i) for i in range(len(self)))

    def case(self, i: int) -> WhatIf:
        """Case ``i`` as a :class:`~suv_mj.studies.whatif.WhatIf` (without the time domain: its levels are the
        frequency domain's, ``time_domain_db`` NaN)."""
        td = self.time_domain
        level = float(self.td_db[i] if td else self.fd_db[i])
        modes = tuple((k, float(a), float(b)) for k, a, b in zip(self.mode_ids, self.baseline_hz, self.variant_hz[i]))
        return WhatIf(name=self.names[i], label=self.labels[i], frequency_hz=float(self.frequency_hz[i]),
                      seat_level_db=level, seat_accel_amplitude=float(self.td_amplitude[i] if td else self.fd_amplitude[i]),
                      time_domain_db=float(self.td_db[i]), frequency_domain_db=float(self.fd_db[i]),
                      baseline_db=self.baseline_db, baseline_frequency_domain_db=self.baseline_fd_db,
                      delta_db=level - self.baseline_db, frequency_domain_delta_db=float(self.fd_db[i]) - self.baseline_fd_db,
                      modes=modes, changes=self.changes[i], fast=bool(self.fast[i]), converged=bool(self.converged[i]),
                      level_reference=float(self.level_reference[i]))

    def case_dict(self, i: int) -> dict:
        """Case ``i`` as ``whatif --json`` gives one case (``time_domain_db`` and ``converged`` null without the
        time domain), with its cabin floor."""
        d = self.case(i).to_dict()
        d["cabin_floor_db"] = finite_or_none(self.cabin_db[i])  # null: no vertical motion over the seat's body
        d["cabin_floor_delta_db"] = finite_or_none(self.cabin_db[i] - self.baseline_cabin_db)
        return d

    def _head(self) -> dict:
        return {"baseline_db": self.baseline_db, "time_domain": self.time_domain}

    def to_dict(self) -> dict:
        """The whole batch as one JSON-ready dict (for a large batch, :meth:`json_chunks` streams the same)."""
        return {**self._head(), "cases": [self.case_dict(i) for i in range(len(self))]}

    def json_chunks(self, extra: Mapping | None = None, indent: int | None = None) -> Iterator[str]:
        """The text of ``json_text({**to_dict(), **extra})`` (:func:`suv_mj.util.io.json_text`: finite numbers only),
        piece by piece: a batch never exists as one string."""
        from ..util.io import NonFiniteError, json_text

        head = {**self._head(), **dict(extra or {})}
        sep = ", " if indent is None else ",\n"
        yield "{" + "".join(f"{json_text(str(k))}: {json_text(v, indent=indent)}{sep}" for k, v in head.items())
        yield '"cases": ['
        for i in range(len(self)):
            try:
                text = json_text(self.case_dict(i), indent=indent)
            except NonFiniteError as exc:  # name the case: the key path alone is the same in every case
                raise NonFiniteError(f"cases[{i}] ({self.names[i]}): {exc}") from None
            yield ("" if i == 0 else sep) + text
        yield "]}\n"

    def rows(self) -> Iterator[dict]:
        """The CSV table, one row per case: levels, cabin floor, each mode's frequency (Hz)."""
        keys = ("seat_level_db", "delta_db", "time_domain_db", "frequency_domain_db", "frequency_domain_delta_db",
                "baseline_db", "seat_accel_amplitude", "fast_path", "converged", "cabin_floor_db", "cabin_floor_delta_db")
        for i in range(len(self)):
            d = self.case_dict(i)
            row = {"name": d["name"], "overrides": d["overrides"],
                   **{k: ("" if d[k] is None else d[k]) for k in keys}}
            row.update({f"{m['id']}_hz": m["variant_hz"] for m in d["modes"]})
            yield row

    def _csv_chunks(self) -> Iterator[str]:
        from ..util.io import csv_text

        rows, first = [], True
        for row in self.rows():
            rows.append(row)
            if len(rows) == CHUNK:
                text = csv_text(rows)
                yield text if first else text.split("\n", 1)[1]
                rows, first = [], False
        if rows:
            text = csv_text(rows)
            yield text if first else text.split("\n", 1)[1]

    def save(self, folder, extra: Mapping | None = None, *, progress: bool = False) -> Path:
        """Write ``whatif.csv`` (:meth:`rows`) and ``whatif.json`` (:meth:`to_dict` and ``extra``, the run's
        provenance say) into ``folder`` (a path or a run folder, :class:`suv_mj.util.results.Output`), each
        atomically and as a stream. Returns the folder."""
        from ..util.io import atomic_write_chunks
        from ..util.results import Output

        out = Output(folder)
        with out as path, progress_bar(2, "whatif: writing", progress, unit="file") as bar:
            atomic_write_chunks(path / "whatif.csv", self._csv_chunks())
            bar.update(1)
            atomic_write_chunks(path / "whatif.json", self.json_chunks(extra, indent=2))
            bar.update(1)
        return out.target

    def table_lines(self) -> Iterator[str]:
        """The printed table, line by line."""
        ref = "" if self.time_domain else " (frequency domain; add --time-domain to confirm each case in MuJoCo)"
        yield f"present seat level {fixed(self.baseline_db)} dB; {len(self)} cases{ref}"
        yield f"{'case':24s} {'level dB':>9s} {'change dB':>10s} {'FD dB':>9s}  overrides"
        level, delta = self.seat_level_db, self.delta_db
        for i in range(len(self)):
            yield (f"{self.names[i][:24]:24s} {fixed(level[i]):>9s} {signed(delta[i]):>10s} "
                   f"{fixed(self.fd_db[i], 3):>9s}  {self.labels[i]}")

    def table(self) -> str:
        return "\n".join(self.table_lines())

    def plot(self, ax=None):
        """Each case's seat level change against the present design, in the cases' order."""
        from .figures import whatif_batch_figure

        return whatif_batch_figure(self, ax)


# ------------------------------------------------------------------------------------------ sizes
def _rebuilt_by_keys(model: Model, case: Case) -> bool:
    """Whether a case is evaluated on its own, judged from its keys alone (before any model is built): it touches a
    key that is not a part's mass, inertia, stiffness or damping (:class:`~suv_mj.model.Param` roles)."""
    return any(o.key not in model.params or model.params[o.key].role != "part" for o in case.overrides)


def check_size(model: Model, cases: Sequence[Case], *, time_domain: bool) -> None:
    """Refuse a batch with more cases than it may hold, before any work, with the estimate of what it would take.

    Raises
    ------
    StudyError
        One line naming ``--cases`` (or ``--time-domain``), the count, the bound, the estimate and what would fit.
    """
    n = len(cases)
    rebuilt = sum(_rebuilt_by_keys(model, c) for c in cases)
    over = [(n, MAX_CASES, "cases", "split the file")]
    if time_domain:
        over.append((n, MAX_TIME_DOMAIN_CASES, "cases in the time domain", "leave out --time-domain"))
    over.append((rebuilt, MAX_REBUILT_CASES, "cases that move geometry or change the drive, the solver or the dB "
                                             "reference (each linearised anew)", "split the file"))
    for count, bound, what, advice in over:
        if count > bound:
            est = _estimate(model, cases, time_domain, rebuilt)
            option = "--cases" if what == "cases" or "geometry" in what else "--cases with --time-domain"
            raise StudyError(f"{option}: {count:,} {what}, more than the {bound:,} a batch takes ({est}); {advice} "
                             f"into batches of at most {bound:,}")


def _estimate(model: Model, cases: Sequence[Case], time_domain: bool, rebuilt: int) -> str:
    """"about T and M" for the batch: its first cases checked and timed, the MuJoCo steps at this machine's rate."""
    probe = cases[: min(8, len(cases))]
    t0 = time.perf_counter()
    for c in probe:
        try:
            model.with_overrides(c.overrides)
        except ModelError:
            pass
    per_case = (time.perf_counter() - t0) / max(1, len(probe))
    seconds = per_case * len(cases)
    t0 = time.perf_counter()
    linear.linearize(model)
    seconds += (time.perf_counter() - t0) * rebuilt * (10 if time_domain else 1)
    if time_domain:
        s = model.solver
        seconds += len(cases) * 2 * 4 * s.steps_per_period * _step_seconds(model)
    memory = sizes.rss_bytes() + _ROW_BYTES * len(cases)
    return sizes.Estimate(len(cases), seconds, memory).text()


def _step_seconds(model: Model) -> float:
    """Seconds per MuJoCo time step of ``model`` on this machine (a short rollout timed)."""
    import mujoco

    mjm = mjcf.compile_model(model)
    ctrl = np.zeros(200)
    data = mujoco.MjData(mjm)
    state = np.zeros(mujoco.mj_stateSize(mjm, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(mjm, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    t0 = time.perf_counter()
    simulate.rollout(mjm, data, state, ctrl)
    return (time.perf_counter() - t0) / len(ctrl)


# ------------------------------------------------------------------------------------------ the batch
def _case_error(case: Case, row: int, exc: Exception) -> ModelError:
    return ModelError(f"case {case.name!r} (row {row}): {exc}")


def run(model: Model, cases: Sequence[Case], *, progress: bool = True, time_domain: bool = False,
        context=None) -> WhatIfBatch:
    """Every case against one baseline (built, identified and, with ``time_domain``, simulated once).

    Parameters
    ----------
    model : Model
        The baseline.
    cases : sequence of Case
        From :func:`suv_mj.studies.cases.read_cases`.
    progress : bool
        A progress bar on stderr through every phase (checking, frequency domain, time domain, rebuilt cases)
        where it takes over a second.
    time_domain : bool
        Confirm every case in MuJoCo's time domain (``seat_level_db`` is then the time-domain level).
    context : AnalysisContext, optional
        The baseline's analyses, if already built.

    Raises
    ------
    StudyError
        A batch beyond the bounds (:func:`check_size`), before any work.
    ModelError
        A case that cannot be built or run, naming the case and its row (before any level is computed, for a
        bad value).
    """
    context = AnalysisContext(model) if context is None else context
    check_size(model, cases, time_domain=time_domain)
    base = Baseline(model, context=context, time_domain=time_domain)
    ps = base.ps
    n = len(cases)
    base_order = np.argsort(base.md.frequency_hz)
    mode_ids = tuple(base.ids[i] for i in base_order)
    column = {k: j for j, k in enumerate(mode_ids)}
    variant_hz = np.empty((n, len(mode_ids)))
    changes: list[dict] = [{}] * n
    values: list[dict] = [{}] * n
    inertia: dict[int, np.ndarray] = {}
    fast = np.zeros(n, dtype=bool)
    rebuilt: list[int] = []
    with progress_bar(n, "whatif: checking cases", progress, unit="case") as bar:
        for i, c in enumerate(cases):
            try:
                plan = base.context.plan(c.overrides)
                variant, changes[i] = plan.model, dict(plan.changes)
                if not plan.fast or not plan.shares_drive:
                    rebuilt.append(i)
                    if not plan.shares_drive:  # its own time step: refused now, not after the batch
                        simulate.check_time_step(variant, context=base.context.variant(plan))
                else:
                    fast[i] = True
                    values[i] = dict(plan.values)
                    if plan.inertia:
                        inertia[i] = base.context.inertia_delta(plan)  # an inertia of its own (kept: rare)
                    sys_ = base.context.variant_system(plan)
                    freq, shapes = linear.natural_modes(sys_.M, sys_.K)
                    if freq[0] < linear.RIGID_BODY_HZ:
                        linear.modes(sys_)  # raises its DegenerateModelError, naming the free coordinates
                    ids = modeid.track(variant, sys_, base.md.shapes, base.ids, _Undamped(freq, shapes))
                    variant_hz[i, [column[k] for k in ids]] = freq
            except (ModelError, simulate.DivergedError) as exc:
                raise _case_error(c, i + 1, exc) from None
            bar.update(1)
    n_fast = int(fast.sum())
    fd_db, fd_amp, cabin = np.empty(n), np.empty(n), np.empty(n)
    frequency, reference = np.full(n, model.excitation.frequency), np.full(n, model.seat.level_reference)
    td_db, td_amp, converged = np.full(n, math.nan), np.full(n, math.nan), np.zeros(n, dtype=bool)
    base_cabin = cabin_floor_db(model)
    idx = np.flatnonzero(fast)
    union = sorted({k for i in idx for k in values[i]}) or [next(iter(ps.present))]
    present = np.array([ps.present[k] for k in union])
    w2 = (2 * np.pi * model.excitation.frequency) ** 2
    with progress_bar(n_fast, "whatif: frequency domain", progress, unit="case") as bar:
        for start in range(0, n_fast, CHUNK):
            part = idx[start:start + CHUNK]
            X = np.tile(present, (len(part), 1))
            for r, i in enumerate(part):
                for k, v in values[i].items():
                    X[r, union.index(k)] = v
            dM = None
            if any(i in inertia for i in part):
                dM = np.zeros((len(part), *ps.base.M.shape))
                for r, i in enumerate(part):
                    if i in inertia:
                        dM[r] = inertia[i]
            q = ps.responses(union, X, mass_delta=dM)
            a = -w2 * q @ ps.base.Jz_seat
            fd_db[part], fd_amp[part] = spectrum.level_db(a, model.seat.level_reference), np.abs(a)
            cabin[part] = cabin_floor_levels(model, q)
            bar.update(len(part))
    del values, inertia
    if time_domain and n_fast:
        _time_domain(base, cases, idx, td_db, td_amp, converged, progress)
    with progress_bar(len(rebuilt), "whatif: rebuilt cases", progress, unit="case") as bar:
        for i in rebuilt:
            c = cases[i]
            try:
                r, fd_amp[i] = _rebuilt_case(base, c, time_domain)
            except (ModelError, simulate.DivergedError) as exc:
                raise _case_error(c, i + 1, exc) from None
            frequency[i], reference[i] = r.frequency_hz, r.level_reference
            fd_db[i] = r.frequency_domain_db
            td_db[i], td_amp[i], converged[i] = ((r.time_domain_db, r.seat_accel_amplitude, r.converged)
                                                 if time_domain else (math.nan, math.nan, False))
            variant_hz[i] = [b for _, _, b in r.modes]
            changes[i] = dict(r.changes)
            level = cabin_floor_change(model, c.overrides, base_cabin)["cabin_floor_db"]
            cabin[i] = math.nan if level is None else level
            bar.update(1)
    return WhatIfBatch(tuple(c.name for c in cases), tuple(c.label for c in cases), frequency, fd_db, fd_amp,
                       td_db, td_amp, converged, time_domain, base.fd_db, base.td_db, mode_ids,
                       base.md.frequency_hz[base_order].copy(), variant_hz, tuple(changes), fast, cabin, base_cabin,
                       reference)


def _time_domain(base: Baseline, cases, idx, td_db, td_amp, converged, progress: bool) -> None:
    """The fast cases ``idx`` in MuJoCo's time domain, :data:`TD_CHUNK` patched models per rollout."""
    model = base.model
    with progress_bar(len(idx), "whatif: time domain", progress, unit="case") as bar:
        for start in range(0, len(idx), TD_CHUNK):
            part = idx[start:start + TD_CHUNK]
            mjms, systems = [], []
            for i in part:
                c = cases[i]
                try:
                    ctx = base.context.variant(c.overrides)
                    simulate.check_time_step(ctx.model, context=ctx)
                except ModelError as exc:
                    raise _case_error(c, i + 1, exc) from None
                mjms.append(ctx.mj_model)
                systems.append(ctx.system)
            try:
                levels = order_run.batch_main_levels(model, mjms, systems)
            except simulate.DivergedError:  # find the case, to name it
                for i, mjm, sys_ in zip(part, mjms, systems):
                    try:
                        order_run.batch_main_levels(model, [mjm], [sys_])
                    except simulate.DivergedError as exc:
                        raise _case_error(cases[i], i + 1, exc) from None
                raise
            for i, lv in zip(part, levels):
                td_db[i], td_amp[i], converged[i] = lv.level_db, abs(lv.amplitude), lv.converged
            bar.update(len(part))


def _rebuilt_case(base: Baseline, case: Case, time_domain: bool) -> tuple[WhatIf, float]:
    """A case off the batch's path, as a single ``whatif`` runs it (the time domain from rest, where asked), and its
    frequency-domain amplitude (m/s²)."""
    plan = base.plan(case)
    variant, changed, fast = plan.model, dict(plan.changes), plan.fast
    sys_ = base.context.variant(plan).system
    fd_db, fd_amp = linear.seat_level(variant, sys_)
    if time_domain:
        return evaluate(base, case), abs(fd_amp)
    md = linear.modes(sys_)
    ids = modeid.track(variant, sys_, base.md.shapes, base.ids, md)
    base_hz = {i: float(f) for i, f in zip(base.ids, base.md.frequency_hz)}
    var_hz = {i: float(f) for i, f in zip(ids, md.frequency_hz)}
    modes = tuple((i, base_hz[i], var_hz[i]) for i in sorted(base_hz, key=base_hz.get))
    return WhatIf(name=case.name, label=case.label, frequency_hz=variant.excitation.frequency, seat_level_db=fd_db,
                  seat_accel_amplitude=abs(fd_amp), time_domain_db=math.nan, frequency_domain_db=fd_db,
                  baseline_db=base.fd_db, baseline_frequency_domain_db=base.fd_db, delta_db=fd_db - base.fd_db,
                  frequency_domain_delta_db=fd_db - base.fd_db, modes=modes, changes=changed, fast=fast,
                  converged=False, level_reference=variant.seat.level_reference), abs(fd_amp)


def print_batch(batch: WhatIfBatch, *, as_json: bool, extra: Mapping | None = None, out=None) -> None:
    """Print ``batch`` to ``out`` (stdout) line by line: its JSON (with ``extra``) or its table."""
    out = sys.stdout if out is None else out
    for piece in (batch.json_chunks(extra) if as_json else (line + "\n" for line in batch.table_lines())):
        out.write(piece)
