"""Transfer-path analysis at the idle frequency: what each connector delivers into the floor, and its share.

The coupled steady state under the drive is q̂ = Z⁻¹ B M_t, Z = K − ω²M + iωC. Each connector instance
i is a spring-damper along its line of action: its elongation is Δ_i = r_i q̂ (r_i its row of elongation per
coordinate) and its force f_i = (k_i + iωc_i) Δ_i. The receiver is the free floor — the body that carries the seat
with the bodies jointed to it (:func:`suv_mj.analyses.cabin.floor_bodies`; the paper's three segments and their
joints C1, C2), its own coordinates, with no connector at all — whose dynamic stiffness Z_R is assembled from the
parametric parts with the source bodies' and every connector's parts removed. Its equations are
Z_R q̂_R = −Σ_i r_i,R f_i (no other force reaches the floor), so the seat acceleration is exactly Σ_i H_i f_i with
H_i = ω² J_seat Z_R⁻¹ r_i,R, the receiver's FRF from instance i's attachment point and direction to the seat. A
connector between two bodies off the floor (the paper's hoses, powertrain to radiator and intercooler) never
touches it: its r_i,R is zero and it is no path of its own (it feeds the paths of the bodies it joins).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from ..analyses.cabin import floor_bodies
from ..dynamics.orders import main_force
from ..model import Model
from ..dynamics import linear, spectrum
from ..dynamics.parametric import ParametricSystem
from . import StudyError
from ._common import SEAT, level_key, level_name, save_result
from .design import DesignSpace, ReferenceDesign
from .store import Store
from ..util.numbers import fixed, signed

__all__ = ["DesignPaths", "PathContribution", "PathsResult", "analyse", "receiver", "run"]


@dataclass(frozen=True)
class PathContribution:
    """One connector instance into the floor at the idle frequency.

    ``force`` (N, complex peak) along its line of action, ``frf`` ((m/s²)/N) of the free receiver from there
    to the seat, ``contribution`` = frf·force (m/s²) to the seat's vertical acceleration.
    """

    connector: str
    instance: int
    group: str
    force: complex
    frf: complex
    contribution: complex


@dataclass(frozen=True, eq=False)
class DesignPaths:
    """All paths of one design; ``seat_amplitude`` is the coupled model's own seat response (m/s², complex)."""

    name: str
    values: Mapping[str, float]
    seat_amplitude: complex
    level_db: float
    paths: tuple[PathContribution, ...]

    @property
    def total(self) -> complex:
        """Σ of the path contributions; equals ``seat_amplitude`` to round-off."""
        return complex(sum(p.contribution for p in self.paths))

    def groups(self) -> dict[str, complex]:
        out: dict[str, complex] = {}
        for p in self.paths:
            out[p.group] = out.get(p.group, 0j) + p.contribution
        return out

    def share_percent(self, c: complex) -> float:
        """Projection of ``c`` on the total, in % of it: shares of all paths sum to 100 (negative = cancels)."""
        a = self.seat_amplitude
        return float(100.0 * (c * np.conj(a)).real / abs(a) ** 2)


def receiver(ps: ParametricSystem, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """(floor coordinate indices (r,), Z_R (r×r complex)) of the free floor at ``omega`` (rad/s).

    Only the floor bodies' mass parts and their joints' stiffness and damping parts enter.
    """
    floor = set(floor_bodies(ps.model))
    names = ps.base.dof_names
    R = np.array([i for i, n in enumerate(names) if n.rpartition(".")[0] in floor])
    M = sum(P for k, P in ps.mass_parts.items() if k.removesuffix(".mass") in floor)
    hinges = {f"joints.{j.key}" for j in ps.model.joints if j.child in floor}  # joints.<j>.<axis>.<quantity>
    K = sum(ps.present[k] * P for k, P in ps.stiffness_parts.items() if k.rsplit(".", 2)[0] in hinges)
    C = sum(ps.present[k] * P for k, P in ps.damping_parts.items() if k.rsplit(".", 2)[0] in hinges)
    Z = linear.dynamic_stiffness(M, K, C, omega / (2 * np.pi))
    outside = np.setdiff1d(np.arange(len(names)), R)
    if np.any(Z[np.ix_(R, outside)]) or np.any(Z[np.ix_(outside, R)]):  # pragma: no cover - structural
        raise ValueError("the floor's parts reach outside the floor coordinates")
    return R, Z[np.ix_(R, R)]


def _group(model: Model, key: str) -> str:
    c = model.connector(key)
    return {"mount": "engine mounts", "suspension": "suspension"}.get(c.kind, key.replace(".", " ") + "s")


def analyse(ps: ParametricSystem, values: Mapping[str, float] | None = None, name: str = "design") -> DesignPaths:
    """Connector forces into the floor and their contributions to the seat (or the point ``ps`` is retargeted to)
    for the design ``values`` (SI).

    Raises
    ------
    StudyError
        The response point is not on the floor (the paths are the forces into the floor).
    """
    values = dict(values or {})
    model = ps.model
    f = model.excitation.frequency
    w = 2 * np.pi * f
    b = main_force(model, ps.base)
    q = linear.steady_state(ps.system(values), f, b)
    seat = complex(-(w**2) * ps.base.Jz_seat @ q)
    R, ZR = receiver(ps, w)
    floor = floor_bodies(model)
    if np.any(ps.base.Jz_seat[np.setdiff1d(np.arange(len(b)), R)]):
        raise StudyError(f"study paths: the response point must be on the floor ({', '.join(floor)}): the paths "
                         "are the connector forces into the floor")
    if np.any(b[R]) or len(R) == len(b):
        raise StudyError(f"study paths: the drive {model.excitation.drive} acts on the floor ({', '.join(floor)}), "
                         "the body that carries the seat: the paths are the connector forces into the floor from "
                         "the bodies off it, and this model has no source off the floor")
    # H_i = ω² J_seat Z_R⁻¹ r_i,R for every i at once: one solve with the transposed receiver.
    h = w**2 * np.linalg.solve(ZR.T, ps.base.Jz_seat[R])
    paths = []
    for c in model.connectors:
        k = values.get(f"{c.key}.stiffness", ps.present[f"{c.key}.stiffness"])
        d = values.get(f"{c.key}.damping", ps.present[f"{c.key}.damping"])
        for i in range(c.count):
            row = ps.base.connector_rows[f"{c.key}.{i}"]
            if not np.any(row[R]):
                continue  # between two bodies off the floor (a hose, say): not into the floor
            f = (k + 1j * w * d) * complex(row @ q)
            H = complex(h @ row[R])
            paths.append(PathContribution(c.key, i, _group(model, c.key), f, H, H * f))
    return DesignPaths(name, values, seat, spectrum.level_db(seat, model.seat.level_reference), tuple(paths))


_TABLE_ORDER = ("present", "optimum")


@dataclass(frozen=True, eq=False)
class PathsResult:
    """Paths of the present design, ours and the reference design (the paper's optimum) where one is given."""

    frequency_hz: float
    designs: tuple[DesignPaths, ...]
    objective: str = SEAT
    reference: ReferenceDesign | None = None
    guide: str = ""

    def design(self, name: str) -> DesignPaths:
        return next(d for d in self.designs if d.name == name)

    def rows(self) -> list[dict]:
        rows = []
        for d in self.designs:
            for p in d.paths:
                rows.append(
                    {
                        "design": d.name,
                        "connector": p.connector,
                        "instance": p.instance,
                        "group": p.group,
                        "force_abs_n": abs(p.force),
                        "force_phase_deg": float(np.degrees(np.angle(p.force))),
                        "frf_abs_m_s2_per_n": abs(p.frf),
                        "contribution_re_m_s2": p.contribution.real,
                        "contribution_im_m_s2": p.contribution.imag,
                        "contribution_abs_m_s2": abs(p.contribution),
                        "share_percent": d.share_percent(p.contribution),
                    }
                )
        return rows

    def to_dict(self) -> dict:
        out = {"frequency_hz": self.frequency_hz, "designs": {}}
        for d in self.designs:
            out["designs"][d.name] = {
                level_key(self.objective): d.level_db,
                "seat_amplitude": [d.seat_amplitude.real, d.seat_amplitude.imag],
                "sum_of_paths": [d.total.real, d.total.imag],
                "values": dict(d.values),
                "groups": {
                    g: {"contribution": [c.real, c.imag], "abs_m_s2": abs(c), "share_percent": d.share_percent(c)}
                    for g, c in d.groups().items()
                },
            }
        out["paths"] = self.rows()
        if self.guide:
            out["guide"] = self.guide
        return out

    def table(self) -> str:
        order = [d for n in _TABLE_ORDER for d in self.designs if d.name == n]
        order += [d for d in self.designs if d not in order]  # as ``optimize``: present, optimum, the reference
        ref = self.reference
        names = [ref.title if ref is not None and d.name == ref.name else d.name for d in order]
        keys = [(p.connector, p.instance) for p in order[0].paths]
        groups = list(order[0].groups())
        w = max(26, *(len(f"{k}.{i}") for k, i in keys), *(len(g) for g in groups)) + 1
        cw = 24
        where = level_name(self.objective).removesuffix(" level").replace("level at ", "")
        lines = [
            f"Transfer paths into the floor at {self.frequency_hz:g} Hz: contribution to the {where} acceleration "
            "(|m/s^2|, and % of the total along it)",
            f"{'path':{w}s}" + "".join(f"{n:>{cw}s}" for n in names),
        ]
        for g in groups:
            cells = [f"{abs(d.groups()[g]):10.3e} {signed(d.share_percent(d.groups()[g]), 1):>8s} %" for d in order]
            lines.append(f"{g:{w}s}" + "".join(f"{c:>{cw}s}" for c in cells))
        lines.append(f"{where + ' (sum of paths)':{w}s}"
                     + "".join(f"{f'{abs(d.total):10.3e} {fixed(d.level_db):>7s} dB':>{cw}s}" for d in order))
        lines.append("")
        lines.append(f"{'connector force |F| (N)':{w}s}" + "".join(f"{n:>{cw}s}" for n in names))
        index = {(p.connector, p.instance): j for j, p in enumerate(order[0].paths)}
        for k, i in keys:
            j = index[(k, i)]
            lines.append(f"{k + '.' + str(i):{w}s}" + "".join(f"{fixed(abs(d.paths[j].force), 3):>{cw}s}" for d in order))
        return "\n".join(lines)

    def plot(self, ax=None):
        from .figures import paths_figure

        return paths_figure(self, ax)

    def save(self, folder, extra=None):
        """``paths.csv``, ``paths.json``, ``paths.txt``, ``paths.png`` into ``folder``."""
        return save_result(self, folder, "paths", extra)


def run(
    model: Model,
    *,
    store: Store | str | Path | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    optimum=None,
    ps: ParametricSystem | None = None,
    objective: str = SEAT,
    reference: ReferenceDesign | None = None,
    guide: bool = True,
) -> PathsResult:
    """Paths of the present design, the reference design (the paper's optimum) where one is given, and ours; and the
    design guide.

    ``optimum``: an :class:`~suv_mj.studies.optimize.OptimizeResult` or ``{key: SI value}``; if None the
    optimisation runs first (through ``store``, so a resumed study does not search again); ``reference``:
    default the optimum's; ``guide``: write the design guide, from the optimum's ANOVA where it has one (else the
    factorial is run for it, :func:`suv_mj.studies.doe.factorial_for_guide`).
    """
    ps = ParametricSystem.build(model) if ps is None else ps
    if optimum is None:
        from . import optimize

        optimum = optimize.run(
            model, store=store, workers=workers, scheduler=scheduler, progress=progress, confirm=False, ps=ps,
            reference=reference, guide=guide,
        )
    if reference is None and not isinstance(optimum, Mapping):
        reference = optimum.reference
    ours = dict(optimum) if isinstance(optimum, Mapping) else optimum.values()
    designs = [analyse(ps, {}, "present")]
    if reference is not None:
        designs.append(analyse(ps, {k: r * ps.present[k] for k, r in reference.ratios.items()}, reference.name))
    designs.append(analyse(ps, ours, "optimum"))
    result = PathsResult(model.excitation.frequency, tuple(designs), objective, reference)
    if not guide:
        return result
    from dataclasses import replace

    from .doe import factorial_for_guide
    from .guide import design_guide

    searched = not isinstance(optimum, Mapping)
    anova, why = (optimum.guide_anova, optimum.guide_note) if searched and (optimum.guide_anova is not None
                                                                              or optimum.guide_note) else \
        factorial_for_guide(model, DesignSpace.declared(ps, study="study paths") if not searched else
                            DesignSpace(optimum.keys, optimum.present, optimum.lower, optimum.upper),
                            store=store, workers=workers, scheduler=scheduler, progress=progress, ps=ps)
    return replace(result, guide=design_guide(anova=anova, optimum=optimum if searched else None, paths=result,
                                              objective=objective, no_anova=why))
