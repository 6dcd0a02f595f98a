"""The NVH lab's side of the command line: ``--point``, ``--vars``, ``--uff`` on the existing commands, and the
``hammer``, ``compare-test`` and ``compare`` commands.

``cli.py`` registers this module with one call (:func:`add_parsers`); the existing commands call the small
helpers here at the one place each needs them. Nothing heavy is imported at module level.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["COMMANDS", "add_parsers", "check_uff_destination", "frf_points", "point_lines", "point_summary", "points_from",
           "study_objective", "study_space", "whatif_points"]

#: Commands that take ``--point``, and the study subcommands that take ``--point`` and ``--vars``.
POINT_COMMANDS = ("idle", "frf", "whatif")
VAR_STUDIES = ("parametric", "doe", "sensitivity", "optimize")
UFF_COMMANDS = ("modes", "frf", "idle")


def _point_option(p) -> None:
    p.add_argument("--point", dest="response_points", action="append", default=[], metavar="BODY:x,y,z[:DIR]",
                   help="also report the level at this point (m, global at rest) in direction DIR (x, y, z or "
                        "dx,dy,dz; default z); repeatable")


def _uff_option(p, what: str) -> None:
    p.add_argument("--uff", type=Path, default=None, metavar="PATH",
                   help=f"also write {what} as a universal file (UFF); PATH must not exist")


def add_parsers(sub, common, parser_class) -> None:
    """Add the lab options to the existing subcommands of ``sub`` and the lab commands themselves."""
    choices = sub.choices
    for name in POINT_COMMANDS:
        _point_option(choices[name])
    if False:  # UFF: part 3
      _uff_option(choices["modes"], "the measurement points (dataset 15) and the 13 mode shapes (dataset 55)")
      _uff_option(choices["frf"], "the seat (and --point) FRFs (dataset 58)")
      _uff_option(choices["idle"], "the seat time history (dataset 58)")
    study = choices["study"]
    studies = next(a for a in study._actions if a.dest == "study").choices
    for name, p in studies.items():
        p.add_argument("--point", dest="response_points", action="append", default=[], metavar="BODY:x,y,z[:DIR]",
                       help="the objective: level at this point and direction instead of the driver seat (vertical)")
        if name in VAR_STUDIES:
            p.add_argument("--vars", dest="vars", action="append", default=[], metavar="KEY[:LO:HI]",
                           help="a design variable (any mass, stiffness or damping) with bounds as ratios to present "
                                "(default Table 4's: masses 0.8:1.2, others 0.5:2); repeatable; default Table 4's eight")


# ------------------------------------------------------------------------------------------ --point
def points_from(args, model) -> list:
    """The ``--point`` options of ``args`` parsed and checked against ``model`` (ModelError: exit 2)."""
    from .points import parse_point

    return [parse_point(t, model) for t in getattr(args, "response_points", None) or []]


def point_summary(model, sys_, points, run=None) -> dict:
    """``{"points": [...]}`` with each point's frequency-domain level (and time-domain, given an idle ``run``)."""
    if not points:
        return {}
    from .points import levels, time_domain_level

    rows = []
    for lv in levels(model, sys_, points):
        row = lv.to_json()
        if run is not None:
            row["time_domain_db"] = time_domain_level(model, sys_, lv.point, run)
        rows.append(row)
    return {"points": rows}


def point_lines(summary: dict) -> list[str]:
    """Printed lines for :func:`point_summary`'s rows."""
    out = []
    for r in summary.get("points", []):
        td = f", time domain {r['time_domain_db']:.3f} dB" if "time_domain_db" in r else ""
        extra = f", variant {r['variant_db']:.2f} dB ({r['delta_db']:+.2f} dB)" if "variant_db" in r else ""
        out.append(f"  point {r['label']}: {r['level_db']:.2f} dB (amplitude {r['accel_amplitude_m_s2']:.4g} m/s^2"
                   f"{td}){extra}")
    return out


def whatif_points(base, variant, points) -> dict:
    """Baseline and variant levels at each point (frequency domain): ``{"points": [...]}``."""
    if not points:
        return {}
    from . import linear
    from .points import levels

    b = levels(base, linear.linearize(base), points)
    v = levels(variant, linear.linearize(variant), points)
    rows = [{**x.to_json(), "variant_db": y.level_db, "delta_db": y.level_db - x.level_db} for x, y in zip(b, v)]
    return {"points": rows}


def frf_points(models: dict, systems: dict, points) -> dict:
    """``frf``'s ``{"points": [...]}``: each point's level in the baseline (and the variant, if any)."""
    if not points:
        return {}
    from .points import levels

    base = levels(models["baseline"], systems["baseline"], points)
    rows = [x.to_json() for x in base]
    if "variant" in models:
        for r, y in zip(rows, levels(models["variant"], systems["variant"], points)):
            r.update(variant_db=y.level_db, delta_db=y.level_db - r["level_db"])
    return {"points": rows}


def study_objective(args, model):
    """The study's objective as a :class:`~suv_mj.points.Point` (None: the driver seat, vertical)."""
    pts = points_from(args, model)
    if len(pts) > 1:
        from .model import ModelError

        raise ModelError("--point: a study has one objective; give --point once")
    return pts[0] if pts else None


def study_space(args, ps):
    """The study's :class:`~suv_mj.studies.design.DesignSpace` from ``--vars`` (None: Table 4's eight)."""
    specs = getattr(args, "vars", None) or []
    if not specs:
        return None
    from .studies.design import DesignSpace

    return DesignSpace.from_specs(ps, specs)


# ------------------------------------------------------------------------------------------ --uff
def check_uff_destination(args) -> Path | None:
    """The ``--uff`` path of ``args``, refused (exit 2) if it exists or its folder does not."""
    path = getattr(args, "uff", None)
    if path is None:
        return None
    from .cli import UsageError

    if path.exists() or path.is_symlink():
        raise UsageError(f"--uff {path}: exists; choose a new file (an existing file is never overwritten)")
    if not path.parent.is_dir():
        raise UsageError(f"--uff {path}: folder {path.parent} does not exist")
    return path


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


COMMANDS: dict = {}
