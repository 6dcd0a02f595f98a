"""How big a study may be: each method's own limit, the bounds on designs and workers, and what a refused size costs.

Every size a study derives from its options is checked here before it evaluates anything:

- the L27 array takes at most :data:`L27_FACTORS` variables (the columns this package assigns, :mod:`.arrays`);
- a study evaluates at most :data:`MAX_DESIGNS` designs in all (its full factorial, Sobol' sample, sweeps or
  search), which keeps the largest Sobol' sample that ``--sobol-n`` allows for the eight variables of Table 4;
- ``--workers`` is at most the number of CPUs this process may run on.

A refusal is one line (:class:`~suv_mj.studies.StudyError`) that says why, what would fit, and the time and
memory the refused size would have taken (:func:`estimate`: a probe of this machine's evaluation rate, and the
bytes each design holds while a study runs).
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from . import StudyError
from .arrays import L27_COLUMNS

__all__ = [
    "GUIDE_FACTORIAL",
    "L27_FACTORS",
    "MAX_DESIGNS",
    "Estimate",
    "available_cpus",
    "check_designs",
    "check_l27",
    "check_workers",
    "design_bytes",
    "estimate",
    "factorial_designs",
    "rss_bytes",
    "sobol_designs",
]

L27_FACTORS = len(L27_COLUMNS)  #: variables the L27 array takes as assigned here (base columns' interactions apart)
#: Designs one study may evaluate in all: 2^20, above the largest Sobol' sample of Table 4's eight variables
#: (``--sobol-n 65536``: 65536 × 10) with its 3^8 factorial.
MAX_DESIGNS = 2**20
#: The largest factorial the design guide beside a search (``optimize``, ``paths``) runs for its ANOVA shares.
GUIDE_FACTORIAL = 3**10
SOBOL_RESAMPLES = 100  #: SALib's bootstrap resamples for the Sobol' confidence intervals (its default)
_PROBE = 1024  # designs in the timing probe of :func:`estimate` (two chunks)


def factorial_designs(p: int) -> int:
    """Runs of the full three-level factorial of ``p`` variables (3^p)."""
    return 3 ** int(p)


def sobol_designs(n: int, p: int) -> int:
    """Evaluations of Saltelli's sample without second-order indices: N (p + 2)."""
    return int(n) * (int(p) + 2)


def rss_bytes() -> int:
    """This process's resident memory now (bytes); its peak where the current value cannot be read."""
    try:
        with open("/proc/self/statm", "rb") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError, AttributeError):
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return int(peak if sys.platform == "darwin" else peak * 1024)  # bytes on macOS, KiB elsewhere


def _dict_entry_bytes() -> float:
    d = {i: i for i in range(4096)}
    return sys.getsizeof(d) / len(d)


#: What each design holds while a study evaluates it, besides its p values: its hash and list slot, the
#: dictionary entry that finds it, its level, complex amplitude and three index entries (bytes).
_PER_DESIGN = sys.getsizeof(bytes(32)) + 8 + _dict_entry_bytes() + 8 + 16 + 3 * 8
_COPIES = 4  # the p values exist as level codes or a Sobol' sample, ratios, SI values and the stacked batch


def design_bytes(p: int) -> float:
    """Memory (bytes) one design of ``p`` variables holds while a study evaluates it."""
    return _PER_DESIGN + _COPIES * 8 * int(p)


@dataclass(frozen=True)
class Estimate:
    """What a study of ``designs`` would take: ``seconds`` on this machine now, peak memory ``bytes``."""

    designs: int
    seconds: float | None
    bytes: float

    def text(self) -> str:
        if self.seconds is None:
            return f"about {_megabytes(self.bytes)}"
        return f"about {_duration(self.seconds)} and {_megabytes(self.bytes)}"


def _duration(s: float) -> str:
    if s < 90:
        return f"{max(1, round(s))} s"
    if s < 5400:
        return f"{round(s / 60)} min"
    return f"{s / 3600:.1f} h"


def _megabytes(b: float) -> str:
    if b >= 1e12:
        return f"{b / 1e12:.1f} TB"
    return f"{b / 1e9:.1f} GB" if b >= 1e9 else f"{max(1, round(b / 1e6))} MB"


def estimate(designs: int, p: int, kernel: Callable[[np.ndarray], object] | None = None, *,
             present: Sequence[float] | None = None, extra_bytes: float = 0.0) -> Estimate:
    """Time and memory of evaluating ``designs`` designs of ``p`` variables (nothing is written).

    Parameters
    ----------
    designs, p
        The size.
    kernel : callable, optional
        Evaluates an (n, p) array of SI designs; timed on one chunk of designs near ``present``. Without it the
        time is not probed (``seconds`` is None).
    present : sequence of float, optional
        The present SI values of the p variables (the probe's centre).
    extra_bytes : float
        Memory the method needs besides its designs (Sobol's bootstrap, say).
    """
    seconds = None
    if kernel is not None:
        centre = np.ones(p) if present is None else np.asarray(present, float)
        X = centre * np.random.default_rng(0).uniform(0.8, 1.2, (_PROBE, p))
        kernel(X[:8])  # warm the imports and caches, then time the probe twice: the faster is the machine's rate
        best = math.inf
        for _ in range(2):
            t0 = time.perf_counter()
            kernel(X)
            best = min(best, time.perf_counter() - t0)
        seconds = best / _PROBE * designs
    return Estimate(int(designs), seconds, rss_bytes() + design_bytes(p) * designs + extra_bytes)


def check_designs(parts: Sequence[tuple[str, int]], p: int, *, option: str, advice: str,
                  kernel: Callable | None = None, present=None, limit: int = MAX_DESIGNS,
                  extra_bytes: float = 0.0) -> int:
    """The total of ``parts`` ((what, designs) pairs), or :class:`StudyError` if it exceeds ``limit``.

    The message names ``option``, the parts, the bound and the estimate of what the refused size would take,
    and ends with ``advice`` (what would fit).
    """
    total = sum(int(n) for _, n in parts)
    if total <= limit:
        return total
    est = estimate(total, p, kernel, present=present, extra_bytes=extra_bytes)
    what = " + ".join(f"{w} ({n:,})" for w, n in parts)
    raise StudyError(f"{option}: {total:,} designs ({what}), more than the {limit:,} a study evaluates "
                     f"({est.text()}); {advice}")


def check_l27(p: int, option: str = "study doe") -> None:
    """Refuse an L27 design of more variables than the array takes as assigned here."""
    if p > L27_FACTORS:
        cols = ", ".join(map(str, L27_COLUMNS))
        raise StudyError(
            f"{option}: {p} --vars, but the L27 array takes at most {L27_FACTORS} variables (columns {cols}, which "
            f"keep the base columns' interactions apart); give at most {L27_FACTORS} --vars, or run study sensitivity "
            f"for the full-factorial ANOVA of all {p} (3^{p} = {factorial_designs(p):,} designs)")


def available_cpus() -> int:
    """CPUs this process may run on (its affinity where the system tells it, else the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def check_workers(workers) -> int:
    """``workers`` as an int, or :class:`StudyError` if it is not a whole number from 1 to :func:`available_cpus`."""
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise StudyError(f"--workers {workers}: must be a whole number of at least 1")
    cpus = available_cpus()
    if workers > cpus:
        raise StudyError(f"--workers {workers}: this process may run on {cpus} CPU{'s' if cpus > 1 else ''}; more "
                         f"worker processes than CPUs only wait for each other and each holds its own copy of the "
                         f"model; use at most --workers {cpus}, or --scheduler for a cluster")
    return int(workers)


def search_designs(p: int, popsize: int = 15, maxiter: int = 400) -> int:
    """Most designs :func:`~suv_mj.studies.optimize.minimize_box` evaluates: every generation of differential
    evolution (popsize·p each, maxiter + 1 of them) and 200 batched gradients (2p + 1 designs each) of the polish."""
    return int(popsize) * int(p) * (int(maxiter) + 1) + (2 * int(p) + 1) * 200


def guide_factorial(p: int) -> bool:
    """Whether the design guide beside a search runs its factorial ANOVA (3^p ≤ :data:`GUIDE_FACTORIAL`)."""
    return factorial_designs(p) <= GUIDE_FACTORIAL


def _most_vars(fits: Callable[[int], bool], p: int) -> str:
    """"use at most Q --vars": the most variables below ``p`` that fit (every size grows with them)."""
    lo, hi = 0, p - 1  # fits(lo) holds (or lo is 0); the answer is in [lo, hi]
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid - 1)
    return f"use at most {lo} --vars" if lo >= 1 else "use fewer --vars"


def study_parts(study: str, p: int, *, points: int = 41, sobol_n: int = 1024, popsize: int = 15,
                maxiter: int = 400, band: bool = False) -> list[tuple[str, int]]:
    """The designs ``suv-mj study STUDY`` evaluates with ``p`` variables, as (what, count) pairs (an upper bound
    for the searches), the design guide included."""
    if study == "added-mass":
        return [("present and 8 blocks", 9)]
    if study == "parametric":
        return [("present", 1), (f"2 sweeps x {p} variables x {points} points", 2 * p * points)]
    if study == "doe":
        return [("present and L27", 28), (f"3^{p} factorial", factorial_designs(p))]
    if study == "sensitivity":
        return [("present", 1), (f"3^{p} factorial", factorial_designs(p)),
                (f"Sobol' {sobol_n} x ({p} + 2)", sobol_designs(sobol_n, p))]
    parts = [("present and the paper's optimum", 2), (f"search of {p} variables (at most)", search_designs(p, popsize,
                                                                                                      maxiter))]
    if band:
        parts.append(("band search (at most)", search_designs(p, popsize, maxiter)))
    if study == "paths":
        parts.append(("paths of 3 designs", 3))
    if guide_factorial(p):
        parts.append((f"the guide's 3^{p} factorial", factorial_designs(p) + 28))
    return parts


def check_study(study: str, p: int, *, points: int = 41, sobol_n: int = 1024, popsize: int = 15, maxiter: int = 400,
                band: bool = False, kernel: Callable | None = None, present=None) -> int:
    """Refuse a study whose method cannot take ``p`` variables or whose designs exceed :data:`MAX_DESIGNS`.

    Returns the number of designs it evaluates (at most). Raises :class:`StudyError` naming the option, the
    size, the estimate (time, memory) and what would fit.
    """
    if study == "doe":
        check_l27(p)
    opts = dict(points=points, sobol_n=sobol_n, popsize=popsize, maxiter=maxiter, band=band)
    parts = study_parts(study, p, **opts)

    def fits(q: int, **kw) -> bool:
        return sum(n for _, n in study_parts(study, q, **{**opts, **kw})) <= MAX_DESIGNS

    advice = _most_vars(fits, p)
    if study == "parametric":
        most = (MAX_DESIGNS - 1) // (2 * p)
        if most >= 2:
            advice = f"use at most --points {most} with {p} --vars, or fewer --vars"
    elif study == "sensitivity" and factorial_designs(p) + 1 < MAX_DESIGNS:
        n = sobol_n
        while n > 64 and not fits(p, sobol_n=n):
            n //= 2
        if fits(p, sobol_n=n):
            advice = f"use --sobol-n {n} or less with {p} --vars, or {advice.removeprefix('use ')}"
    name = f"study {study}" + (f" with {p} --vars" if study != "added-mass" else "")
    # SALib's bootstrap of the confidence intervals: 100 resamples of N, a few arrays of them at once
    extra = sobol_n * SOBOL_RESAMPLES * 8 * 4 if study == "sensitivity" else 0.0
    return check_designs(parts, p, option=name, advice=advice, kernel=kernel, present=present, extra_bytes=extra)

