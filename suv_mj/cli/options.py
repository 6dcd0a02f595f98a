"""Options several commands share: ``--point`` (idle, frf, whatif, sweep, the studies), ``--vars`` (the studies)
and ``--uff`` (modes, frf, idle, hammer).

:func:`add_options` adds them to the existing subcommands with one call from ``app.py``; each command calls the
small helpers here at the one place it needs them. Nothing heavy is imported at module level.
"""

from __future__ import annotations

from pathlib import Path

from ..util.numbers import fixed, signed

__all__ = ["POINT_COMMANDS", "UFF_COMMANDS", "VAR_STUDIES", "add_options", "check_uff_destination", "frf_points",
           "point_lines", "point_summary", "points_from", "study_objective", "study_space", "uff_option",
           "whatif_points"]

#: Commands that take ``--point``, and the study subcommands that take ``--point`` and ``--vars``.
POINT_COMMANDS = ("idle", "frf", "whatif")
VAR_STUDIES = ("parametric", "doe", "sensitivity", "optimize", "paths")
UFF_COMMANDS = ("modes", "frf", "idle")


def _point_option(p) -> None:
    p.add_argument("--point", dest="response_points", action="append", default=[], metavar="BODY:x,y,z[:DIR]",
                   help="also report the level at this point (m, global at rest) in direction DIR (x, y, z or "
                        "dx,dy,dz; default z); repeatable")


def uff_option(p, what: str) -> None:
    """Add ``--uff PATH`` to ``p``: ``what`` is written there as a universal file."""
    p.add_argument("--uff", type=Path, default=None, metavar="PATH",
                   help=f"also write {what} as a universal file (UFF); PATH must not exist")


def add_options(sub, studies: dict) -> None:
    """Add ``--point``, ``--uff`` and ``--vars`` to the existing subcommands of ``sub`` and to the study
    subcommands ``studies`` (name → parser, as :func:`suv_mj.cli.studies.add_parsers` returns them)."""
    choices = sub.choices
    for name in POINT_COMMANDS:
        _point_option(choices[name])
    uff_option(choices["modes"], "the measurement points (dataset 15) and the mode shapes (dataset 55)")
    uff_option(choices["frf"], "the seat (and --point) FRFs (dataset 58)")
    uff_option(choices["idle"], "the seat time history (dataset 58)")
    for name, p in studies.items():
        p.add_argument("--point", dest="response_points", action="append", default=[], metavar="BODY:x,y,z[:DIR]",
                       help="the objective: level at this point and direction instead of the driver seat (vertical)")
        if name in VAR_STUDIES:
            p.add_argument("--vars", dest="vars", action="append", default=[], metavar="KEY[:LO:HI]",
                           help="a design variable (any mass, stiffness or damping) with bounds as ratios to present "
                                "(default the model file's, else masses 0.8:1.2, others 0.5:2); repeatable; default "
                                "the model file's [design.variables]")


# ------------------------------------------------------------------------------------------ --point
def points_from(args, model, option: str = "--point") -> list:
    """The ``--point`` options of ``args`` parsed and checked against ``model`` (ModelError: exit 2).

    Besides the text and the body's box (:func:`suv_mj.analyses.points.parse_point`), a point must move along its
    direction: a direction no coordinate of its body moves (the intercooler, which only bounces, along x) has no
    response, and its level would be −∞ dB.
    """
    from ..analyses.points import parse_point, row

    points = [parse_point(t, model, option=option) for t in getattr(args, "response_points", None) or []]
    if points:
        import numpy as np

        from ..dynamics import linear
        from ..model import ModelError
        from ..util.io import printable

        sys_ = linear.linearize(model)
        for p in points:
            if not np.any(row(model, sys_, p) != 0):
                raise ModelError(f"{option} {printable(p.label)}: no coordinate of {p.body} moves that point along "
                                 "that direction, so it has no response (its level would be -inf dB); choose "
                                 "another direction")
    return points


def point_summary(model, context, points, run=None) -> dict:
    """``{"points": [...]}`` with each point's frequency-domain level (and time-domain, given an idle ``run``);
    ``context``: ``model``'s analyses (:class:`~suv_mj.analyses.context.AnalysisContext`), if already built."""
    if not points:
        return {}
    from ..analyses.points import levels, time_domain_level

    rows = []
    for lv in levels(model, points, context=context):
        row = lv.to_dict()
        if run is not None:
            row["time_domain_db"] = time_domain_level(model, lv.point, run, context=context)
        rows.append(row)
    return {"points": rows}


def point_lines(summary: dict) -> list[str]:
    """Printed lines for :func:`point_summary`'s rows: each names its point (never "the seat")."""
    out = []
    for r in summary.get("points", []):
        td = f", time domain {fixed(r['time_domain_db'], 3)} dB" if "time_domain_db" in r else ""
        extra = f", variant {fixed(r['variant_db'])} dB ({signed(r['delta_db'])} dB)" if "variant_db" in r else ""
        out.append(f"  point {r['label']}: {fixed(r['level_db'])} dB (amplitude {r['accel_amplitude_m_s2']:.4g} m/s^2"
                   f"{td}){extra}")
    return out


def whatif_points(base, variant, points) -> dict:
    """Baseline and variant levels at each point (frequency domain): ``{"points": [...]}``."""
    if not points:
        return {}
    from ..analyses.points import levels

    b = levels(base, points)
    v = levels(variant, points)
    rows = [{**x.to_dict(), "variant_db": y.level_db, "delta_db": y.level_db - x.level_db} for x, y in zip(b, v)]
    return {"points": rows}


def frf_points(models: dict, contexts: dict, points) -> dict:
    """``frf``'s ``{"points": [...]}``: each point's level in the baseline (and the variant, if any); ``contexts``
    the models' analyses by the same names."""
    if not points:
        return {}
    from ..analyses.points import levels

    base = levels(models["baseline"], points, context=contexts["baseline"])
    rows = [x.to_dict() for x in base]
    if "variant" in models:
        for r, y in zip(rows, levels(models["variant"], points, context=contexts["variant"])):
            r.update(variant_db=y.level_db, delta_db=y.level_db - r["level_db"])
    return {"points": rows}


def study_objective(args, model):
    """The study's objective as a :class:`~suv_mj.analyses.points.Point` (None: the driver seat, vertical)."""
    pts = points_from(args, model)
    if len(pts) > 1:
        from ..model import ModelError

        raise ModelError("--point: a study has one objective; give --point once")
    return pts[0] if pts else None


def study_space(args, ps):
    """The study's :class:`~suv_mj.studies.design.DesignSpace` from ``--vars`` (None: the model file's variables)."""
    specs = getattr(args, "vars", None) or []
    if not specs:
        return None
    from ..studies.design import DesignSpace

    return DesignSpace.from_specs(ps, specs)


# ------------------------------------------------------------------------------------------ --uff
def check_uff_destination(args) -> Path | None:
    """The ``--uff`` path of ``args`` checked as ``--out`` is, and claimed; None without ``--uff``
    (:func:`check_output_file`)."""
    path = getattr(args, "uff", None)
    return None if path is None else check_output_file(path, "--uff", getattr(args, "out", None))


def check_output_file(path: Path, option: str, out: Path | None = None) -> Path:
    """A new output file of ``option`` checked as ``--out`` is, and claimed.

    The one check every such file goes through, before any work (:func:`suv_mj.util.io.check_output_path`, file
    kind: never into the package source, ``models/``, ``.git``, a system file system, an existing file, an
    over-long name or a folder that cannot be written), then: its folder must exist, it must not be the run
    folder of ``--out`` or lie inside it, and no other run may be writing it (its lock is held until the command
    ends, :func:`suv_mj.util.runs.claim`).
    """
    from .common import UsageError
    from ..util.io import check_output_path, printable
    from ..util.runs import claim

    path = Path(path)
    check_output_path(path, option, "file", can_force=False)
    shown = printable(str(path))
    if out is not None:
        a, b = Path(path).resolve(), Path(out).resolve()
        if a == b or b in a.parents:
            raise UsageError(f"{option} {shown}: is the run folder of --out or inside it; give the file a place of its "
                             "own")
    if not path.parent.is_dir():
        raise UsageError(f"{option} {shown}: folder {printable(str(path.parent))} does not exist")
    claim(path, option)
    return path


def mode_shapes_output(model, context, path: Path | None, inline: bool) -> dict:
    """``modes``' shapes at the measurement points: written to ``path`` (``--shapes``) if given, and for ``--json``
    the keys to add: ``shapes`` inline where they hold at most
    :data:`suv_mj.analyses.mode_export.INLINE_SHAPE_NUMBERS` numbers, else ``shapes_file`` or a note."""
    from ..analyses.mode_export import INLINE_SHAPE_NUMBERS, mode_shapes
    from ..util.io import atomic_write_text, json_text

    if path is None and not inline:
        return {}
    shapes = mode_shapes(model, context=context).point_shapes()
    if path is not None:
        atomic_write_text(path, json_text(shapes) + "\n")
        return {"shapes_file": str(path)}
    numbers = sum(3 * len(m["shape"]) for m in shapes["modes"])
    if numbers <= INLINE_SHAPE_NUMBERS:
        return {"shapes": shapes}
    return {"shapes_note": f"{numbers} numbers, more than {INLINE_SHAPE_NUMBERS} inline: give --shapes FILE"}
