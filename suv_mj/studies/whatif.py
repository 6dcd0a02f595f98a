"""What-if runs: one variant (or a batch of named cases) against the baseline — seat level, Δ dB, mode shifts.

A variant that changes only masses, inertias, stiffnesses or dampings is evaluated without any MJCF: the
frequency-domain level and the modes come from the parametric system's matrices (an inertia that no longer
scales with its mass is added as Jωᵀ ΔI Jω), and the time-domain level from a MuJoCo run of the baseline's
compiled model with the variant's values patched in (:func:`suv_mj.dynamics.mjcf.patch_model`). A variant that moves
geometry (a point, a direction, a mass centre) changes the Jacobians: it is linearised and compiled anew,
and the result says so.
"""

from __future__ import annotations

import csv
import io
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..dynamics import linear, mjcf, simulate
from ..analyses import modeid
from ..analyses.context import AnalysisContext
from ..model.excitation import gas_torque_amplitude
from ..util.io import read_text
from ..dynamics.spectrum import reference_text
from ..model import Model, ModelError, Override, parse_override
from ..dynamics.parametric import ParametricSystem
from . import StudyError
from ..util.numbers import fixed, signed

__all__ = ["Case", "WhatIf", "WhatIfBatch", "read_cases", "run", "run_cases"]


@dataclass(frozen=True)
class Case:
    """A named variant: ``--set``/``--scale`` overrides applied in order to the baseline."""

    name: str
    overrides: tuple[Override, ...]

    @property
    def label(self) -> str:
        return " ".join(f"--{o.op} {o.key}={o.value}" for o in self.overrides)


@dataclass(frozen=True, eq=False)
class WhatIf:
    """Baseline vs variant at the idle frequency (the documented ``whatif`` JSON keys, plus mode shifts).

    Levels are dB re the model's reference (1 µm/s², ISO 1683). ``seat_level_db`` is the variant's
    time-domain level (as ``suv-mj idle`` reports), ``baseline_db`` the baseline's, ``delta_db`` their
    difference; ``frequency_domain_db`` / ``baseline_frequency_domain_db`` are the exact linear answers.
    ``modes``: (id, baseline Hz, variant Hz) for every mode, ids from :mod:`suv_mj.analyses.modeid` (Table 3).
    ``changes``: {key: (baseline SI, variant SI)}; ``fast``: False if the geometry changed and the MJCF was rebuilt.
    """

    name: str
    label: str
    frequency_hz: float
    seat_level_db: float
    seat_accel_amplitude: float
    time_domain_db: float
    frequency_domain_db: float
    baseline_db: float
    baseline_frequency_domain_db: float
    delta_db: float
    frequency_domain_delta_db: float
    modes: tuple[tuple[str, float, float], ...]
    changes: Mapping[str, tuple] = field(repr=False)
    fast: bool = True
    converged: bool = True
    level_reference: float = 1e-6  # the variant's seat.level_reference (m/s²), for the printed label

    def to_dict(self) -> dict:
        return {
            "seat_level_db": self.seat_level_db,
            "seat_accel_amplitude": self.seat_accel_amplitude,
            "frequency_hz": self.frequency_hz,
            "time_domain_db": self.time_domain_db,
            "frequency_domain_db": self.frequency_domain_db,
            "baseline_db": self.baseline_db,
            "delta_db": self.delta_db,
            "baseline_frequency_domain_db": self.baseline_frequency_domain_db,
            "frequency_domain_delta_db": self.frequency_domain_delta_db,
            "name": self.name,
            "overrides": self.label,
            "fast_path": self.fast,
            "converged": self.converged,
            "changes": {k: {"baseline": _plain(a), "variant": _plain(b)} for k, (a, b) in self.changes.items()},
            "modes": [{"id": i, "baseline_hz": a, "variant_hz": b, "shift_hz": b - a} for i, a, b in self.modes],
        }

    def table(self, min_shift_hz: float = 0.01) -> str:
        lines = [
            f"what-if {self.name}: {self.label}",
            f"  seat level at {self.frequency_hz:g} Hz: {fixed(self.seat_level_db)} dB rms re "
            f"{reference_text(self.level_reference)} (present {fixed(self.baseline_db)} dB, change {signed(self.delta_db)} dB); "
            f"amplitude {self.seat_accel_amplitude:.4g} m/s^2 peak",
            f"  time domain {fixed(self.time_domain_db, 3)} dB, frequency domain {fixed(self.frequency_domain_db, 3)} dB"
            f" (change {signed(self.frequency_domain_delta_db, 3)} dB)"
            + ("" if self.fast else "; geometry changed: MJCF rebuilt and re-linearised"),
        ]
        moved = [(i, a, b) for i, a, b in self.modes if abs(b - a) >= min_shift_hz]
        if moved:
            lines.append("  mode shifts:")
            lines += [f"    {i:20s} {a:7.2f} -> {b:7.2f} Hz ({signed(b - a)})" for i, a, b in moved]
        else:
            lines.append(f"  no mode moved by {min_shift_hz} Hz or more")
        return "\n".join(lines)


def _plain(v):
    return v.tolist() if isinstance(v, np.ndarray) else v


class _Baseline:
    """What every case of a batch shares: the baseline's fast path, modes, time-domain run and compiled model."""

    def __init__(self, model: Model, ps: ParametricSystem | None = None, context=None, *, from_rest: bool = True):
        ctx = AnalysisContext(model, None if ps is None else ps.base) if context is None else context
        self.model = model
        self.ps = ctx.parametric if ps is None else ps
        self.mj = ctx.mj_model  # patched per case and restored: one compile per baseline
        if from_rest:
            self.td_db = simulate.idle(model, context=AnalysisContext(model, self.ps.base, self.mj)).level_db
        else:
            self.td_db = _steady_level(model, self.mj, self.ps.base).level_db
        self.fd_db, _ = linear.seat_level(model, self.ps.base)
        self.md = linear.modes(self.ps.base)
        self.ids = modeid.identify(model, self.ps.base, self.md)


def _variant_system(base: _Baseline, variant: Model) -> tuple[linear.LinearSystem | None, dict]:
    """The variant's LinearSystem from the baseline's parts, or None if it changed anything but M, K, C values."""
    ps, m0 = base.ps, base.model
    changed = {
        k: (m0.values[k], variant.values[k])
        for k in m0.values
        if not np.array_equal(np.asarray(m0.values[k]), np.asarray(variant.values[k]))
    }
    values, inertia = {}, {}
    for k, (_, new) in changed.items():
        if k in ps.present:
            values[k] = float(new)
        elif k.endswith(".inertia") and k[: -len(".inertia")] in m0.bodies:
            inertia[k[: -len(".inertia")]] = True
        else:
            return None, changed
    M, K, C = ps.matrices(values)
    for body in inertia:  # the fast path scales inertia with mass; add what the variant's inertia differs by
        ratio = variant.bodies[body].mass / m0.bodies[body].mass
        dI = variant.bodies[body].inertia - ratio * m0.bodies[body].inertia
        jr = ps.base.body_jacobians[body][1]
        M = M + jr.T @ dI @ jr
    return ps.base.with_matrices(M, K, C), changed


def _prepare(base: _Baseline, case: Case, *, shared: bool = True):
    """(variant, its LinearSystem, a compiled model holding it, changed keys, fast?) for one case.

    ``shared``: patch the baseline's compiled model (restored by the caller); otherwise patch a copy.
    """
    import copy

    try:
        variant = base.model.with_overrides(case.overrides)
    except ModelError as exc:
        raise ModelError(f"case {case.name!r}: {exc}") from None
    sys_, changed = _variant_system(base, variant)
    fast = sys_ is not None
    if fast:
        mjm = base.mj if shared else copy.copy(base.mj)
        try:
            mjcf.patch_model(mjm, variant)
        except ValueError:  # an inertia whose principal axes turned: the compiled frame no longer fits
            mjm = mjcf.compile_model(variant)
    else:
        sys_ = linear.linearize(variant)
        mjm = mjcf.compile_model(variant)
    return variant, sys_, mjm, changed, fast


def _steady_level(model: Model, mj_model, sys_: linear.LinearSystem) -> simulate.BatchLevel:
    """``model``'s time-domain level from its linear steady state (:func:`suv_mj.dynamics.simulate.batch_levels`).

    MuJoCo still integrates the dynamics: a start that is not MuJoCo's harmonic solution (a linearisation that
    disagrees with it) leaves a transient, the two windows then differ and the run is redone from rest.
    """
    simulate.check_time_step(model, context=AnalysisContext(model, sys_))
    return simulate.batch_levels(model, [mj_model], [sys_], gas_torque_amplitude(model.excitation))[0]


def _evaluate(base: _Baseline, case: Case, td: simulate.BatchLevel | None = None, *,
              from_rest: bool = True) -> WhatIf:
    """One case; ``td`` is its time-domain level when a batch has already run it; ``from_rest``: otherwise
    the case runs from its linear steady state (:func:`_steady_level`)."""
    variant, sys_, mjm, changed, fast = _prepare(base, case, shared=td is None)
    if td is None and from_rest:
        run = simulate.idle(variant, context=AnalysisContext(variant, sys_, mjm))
        td = simulate.BatchLevel(run.level_db, run.amplitude, run.converged)
    elif td is None:
        td = _steady_level(variant, mjm, sys_)
    if mjm is base.mj:
        mjcf.patch_model(mjm, base.model)  # leave the shared compiled model as the baseline
    fd_db, _ = linear.seat_level(variant, sys_)
    md = linear.modes(sys_)
    ids = modeid.track(variant, sys_, base.md.shapes, base.ids, md)
    base_hz = {i: float(f) for i, f in zip(base.ids, base.md.frequency_hz)}
    var_hz = {i: float(f) for i, f in zip(ids, md.frequency_hz)}
    modes = tuple((i, base_hz[i], var_hz[i]) for i in sorted(base_hz, key=base_hz.get))
    return WhatIf(
        case.name,
        case.label,
        variant.excitation.frequency,
        td.level_db,
        abs(td.amplitude),
        td.level_db,
        fd_db,
        base.td_db,
        base.fd_db,
        td.level_db - base.td_db,
        fd_db - base.fd_db,
        modes,
        changed,
        fast,
        td.converged,
        variant.seat.level_reference,
    )


def run(
    model: Model,
    overrides: Sequence[Override],
    *,
    name: str = "variant",
    ps: ParametricSystem | None = None,
    progress: bool = False,
    context=None,
    from_rest: bool = False,
) -> WhatIf:
    """Baseline ``model`` vs ``model`` with ``overrides`` (``--set``/``--scale``), in both domains.

    Parameters
    ----------
    model : Model
        The baseline.
    name : str
        The case's name in the results.
    overrides : sequence of Override
        Applied in order; see :func:`suv_mj.model.parse_override`.
    ps : ParametricSystem, optional
        The baseline's fast path, if already built.
    progress : bool
        Accepted for the studies' common call shape; one what-if takes well under a second, so no bar.
    context : AnalysisContext, optional
        The baseline's analyses (:class:`suv_mj.analyses.context.AnalysisContext`), if already built.
    from_rest : bool
        Run both time-domain levels from rest (3 s of idle each, as ``suv-mj idle``) instead of from their
        linear steady states (two short windows each; a start that MuJoCo's dynamics do not hold is redone
        from rest). The two agree within the convergence tolerance; ``suv-mj whatif`` starts from the steady
        state, so that one case costs little more than the process start.
    """
    return _evaluate(_Baseline(model, ps, context, from_rest=from_rest), Case(name, tuple(overrides)),
                     from_rest=from_rest)


@dataclass(frozen=True, eq=False)
class WhatIfBatch:
    """A batch of what-if cases against one baseline: one results table.

    ``cabin_floor``: per case, ``{"cabin_floor_db", "cabin_floor_delta_db"}`` (the design claim's second
    measure, :func:`suv_mj.paper.claim.cabin_floor_change`), as a single ``whatif --json`` gives it.
    """

    cases: tuple[WhatIf, ...]
    cabin_floor: tuple[dict, ...] = ()

    @property
    def baseline_db(self) -> float:
        return self.cases[0].baseline_db if self.cases else math.nan

    def _floor(self, i: int) -> dict:
        return self.cabin_floor[i] if i < len(self.cabin_floor) else {}

    def rows(self) -> list[dict]:
        out = []
        for n, c in enumerate(self.cases):
            d = c.to_dict()
            row = {"name": c.name, "overrides": c.label}
            row.update(
                {
                    k: d[k]
                    for k in (
                        "seat_level_db",
                        "delta_db",
                        "time_domain_db",
                        "frequency_domain_db",
                        "frequency_domain_delta_db",
                        "baseline_db",
                        "seat_accel_amplitude",
                        "fast_path",
                        "converged",
                    )
                }
            )
            row.update(self._floor(n))
            for i, a, b in c.modes:
                row[f"{i}_hz"] = b
            out.append(row)
        return out

    def to_dict(self) -> dict:
        return {"baseline_db": self.baseline_db,
                "cases": [{**c.to_dict(), **self._floor(n)} for n, c in enumerate(self.cases)]}

    def save(self, folder: str | Path, extra: Mapping | None = None) -> Path:
        """Write ``whatif.csv`` (:meth:`rows`) and ``whatif.json`` (:meth:`to_dict` and ``extra``, the run's
        provenance say) into ``folder``, each atomically. Returns ``folder``."""
        from ..util.io import atomic_write_json, atomic_write_text
        from ..util.io import csv_text

        folder = Path(folder)
        atomic_write_text(folder / "whatif.csv", csv_text(self.rows()))
        atomic_write_json(folder / "whatif.json", {**self.to_dict(), **(extra or {})})
        return folder

    def table(self) -> str:
        lines = [
            f"present seat level {fixed(self.baseline_db)} dB; {len(self.cases)} cases",
            f"{'case':24s} {'level dB':>9s} {'change dB':>10s} {'FD dB':>9s}  overrides",
        ]
        lines += [
            f"{c.name[:24]:24s} {c.seat_level_db:9.2f} {c.delta_db:+10.2f} {c.frequency_domain_db:9.3f}  {c.label}"
            for c in self.cases
        ]
        return "\n".join(lines)


def run_cases(model: Model, cases: Sequence[Case], *, progress: bool = True) -> WhatIfBatch:
    """Every case against one baseline (built, simulated and identified once)."""
    from .runner import progress_bar

    shared = []
    for row, c in enumerate(cases, 1):  # every case must be valid before the first one runs
        try:
            variant = model.with_overrides(c.overrides)
        except ModelError as exc:
            raise ModelError(f"case {c.name!r} (row {row}): {exc}") from None
        shared.append(_shares_drive(model, variant))
        if not shared[-1]:  # its own time step: refused now, not after the baseline has run
            try:
                simulate.check_time_step(variant)
            except ModelError as exc:
                raise ModelError(f"case {c.name!r} (row {row}): {exc}") from None
    base = _Baseline(model)  # the baseline runs from rest: the check of the steady-state starts below
    # The time domain of every case that keeps the baseline's drive, time step and dB reference in one
    # mujoco.rollout call: per-case patched models, each started at its own linear steady state (exact), so
    # two short windows suffice. A case that changes any of them runs alone, as a single what-if does.
    batch = [c for c, ok in zip(cases, shared) if ok]
    levels = {}
    if batch:
        prepared = [_prepare(base, c, shared=False) for c in batch]
        levels = dict(zip((id(c) for c in batch), simulate.batch_levels(
            model, [p[2] for p in prepared], [p[1] for p in prepared], gas_torque_amplitude(model.excitation))))
    out = []
    with progress_bar(len(cases), "whatif", progress) as bar:
        for row, c in enumerate(cases, 1):
            try:
                out.append(_evaluate(base, c, levels.get(id(c))))
            except (ModelError, simulate.DivergedError) as exc:
                raise ModelError(f"case {c.name!r} (row {row}): {exc}") from None
            bar.update(1)
    from ..paper.claim import cabin_floor, cabin_floor_change

    base_db = cabin_floor(model).level_db  # once: every case is compared with the same present design
    return WhatIfBatch(tuple(out), tuple(cabin_floor_change(model, c.overrides, base_db=base_db) for c in cases))


def _shares_drive(model: Model, variant: Model) -> bool:
    """Whether ``variant`` can join the baseline's batched rollout: same excitation, solver and dB reference."""
    return (variant.excitation == model.excitation and variant.solver == model.solver
            and variant.seat.level_reference == model.seat.level_reference)


# ------------------------------------------------------------------------------------------ case files
def read_cases(path: str | Path) -> list[Case]:
    """Read named cases from a TOML or CSV file.

    TOML: ``[[case]]`` tables with ``name`` and optional ``set`` / ``scale`` tables, e.g.
    ``set = { "radiator.bushing.stiffness" = "106.6 N/mm" }``, ``scale = { "intercooler.mass" = 1.2 }``.
    CSV: a ``name`` column and columns headed ``set:KEY`` or ``scale:KEY``; an empty cell leaves KEY as it is.

    Raises
    ------
    StudyError
        One line naming the file (and case or line) and what is wrong.
    """
    path = Path(path)
    text = read_text(path, f"--cases {path}", StudyError)
    if path.suffix.lower() == ".toml":
        cases = _toml_cases(path, text)
    elif path.suffix.lower() == ".csv":
        cases = _csv_cases(path, text)
    else:
        raise StudyError(f"--cases {path}: expected a .toml or .csv file")
    if not cases:
        raise StudyError(f"--cases {path}: no cases in the file")
    names = [c.name for c in cases]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise StudyError(f"--cases {path}: case name {dup[0]!r} is used twice")
    return cases


def _override(op: str, key: str, value, where: str) -> Override:
    if op == "scale" and isinstance(value, (int, float)) and not isinstance(value, bool):
        value = str(value)
    if not isinstance(value, str):
        raise StudyError(f"{where}: {op} {key}: expected a string with a unit (set) or a number (scale)")
    try:
        return parse_override(op, f"{key}={value}")
    except ModelError as exc:
        raise StudyError(f"{where}: {exc}") from None


def _toml_cases(path: Path, text: str) -> list[Case]:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"--cases {path}: malformed TOML: {exc}") from None
    extra = set(doc) - {"case"}
    if extra:
        raise StudyError(f"--cases {path}: unknown key {sorted(extra)[0]!r} (cases are [[case]] tables)")
    tables = doc.get("case", [])
    if not isinstance(tables, list):
        raise StudyError(f"--cases {path}: 'case' must be an array of tables ([[case]])")
    cases = []
    for n, t in enumerate(tables, 1):
        where = f"--cases {path}: case {n}"
        if not isinstance(t, dict) or not isinstance(t.get("name"), str) or not t["name"].strip():
            raise StudyError(f"{where}: needs a name")
        where = f"--cases {path}: case {t['name']!r}"
        bad = set(t) - {"name", "set", "scale"}
        if bad:
            raise StudyError(f"{where}: unknown key {sorted(bad)[0]!r} (use name, set, scale)")
        ovs = []
        for op in ("set", "scale"):
            sub = t.get(op, {})
            if not isinstance(sub, dict):
                raise StudyError(f"{where}: {op} must be a table of KEY = VALUE")
            ovs += [_override(op, k, v, where) for k, v in sub.items()]
        cases.append(Case(t["name"].strip(), tuple(ovs)))
    return cases


def _csv_cases(path: Path, text: str) -> list[Case]:
    reader = csv.reader(io.StringIO(text))
    try:
        header = next(reader)
    except StopIteration:
        return []
    header = [h.strip() for h in header]
    if not header or header[0] != "name":
        raise StudyError(f"--cases {path}: the first column must be 'name'")
    cols = []
    for h in header[1:]:
        op, sep, key = h.partition(":")
        if not sep or op not in ("set", "scale") or not key.strip():
            raise StudyError(f"--cases {path}: column {h!r}: expected 'set:KEY' or 'scale:KEY'")
        cols.append((op, key.strip()))
    cases = []
    for line, row in enumerate(reader, 2):
        if not any(c.strip() for c in row):
            continue
        where = f"--cases {path}: line {line}"
        if len(row) != len(header):
            raise StudyError(f"{where}: {len(row)} cells for {len(header)} columns")
        name = row[0].strip()
        if not name:
            raise StudyError(f"{where}: the case needs a name")
        ovs = tuple(
            _override(op, key, cell.strip(), f"{where} ({name!r})")
            for (op, key), cell in zip(cols, row[1:])
            if cell.strip()
        )
        cases.append(Case(name, ovs))
    return cases
