"""The NVH lab's side of the command line: ``--point``, ``--vars``, ``--uff`` on the existing commands, and the
``hammer``, ``compare-test`` and ``compare`` commands.

``app.py`` registers this module with one call (:func:`add_parsers`); the existing commands call the small
helpers here at the one place each needs them. Nothing heavy is imported at module level.
"""

from __future__ import annotations

import sys
from pathlib import Path
from ..util.numbers import fixed, signed

__all__ = ["COMMANDS", "add_parsers", "check_uff_destination", "cmd_compare", "cmd_compare_test", "cmd_hammer", "frf_points", "point_lines", "point_summary", "points_from",
           "study_objective", "study_space", "whatif_points", "write_frf_uff", "write_idle_uff",
           "write_modes_uff"]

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
    _uff_option(choices["modes"], "the measurement points (dataset 15) and the 13 mode shapes (dataset 55)")
    _uff_option(choices["frf"], "the seat (and --point) FRFs (dataset 58)")
    _uff_option(choices["idle"], "the seat time history (dataset 58)")
    ct = sub.add_parser("compare-test", parents=[common],
                        help="a measured UFF file (FRFs 58 or modes 55) against the model: overlay, MAC, table")
    ct.add_argument("uff_file", type=Path, metavar="PATH.uff", help="the test's universal file")
    ct.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    hm = sub.add_parser("hammer", parents=[common],
                        help="virtual modal test: force pulses in MuJoCo, H1 FRFs (pyFRF), LSCF modes (sdypy-EMA), MAC")
    hm.add_argument("--at", default=None, metavar="BODY:x,y,z[:DIR]",
                    help="hammer point and direction (default: the driver seat, vertical)")
    hm.add_argument("--contact", type=float, default=3.0, metavar="MS", help="half-sine contact time (ms, default 3)")
    hm.add_argument("--hits", type=int, default=4, help="hits averaged (default 4)")
    hm.add_argument("--noise", type=float, default=0.005, help="measurement noise, relative RMS (default 0.005)")
    hm.add_argument("--seed", type=int, default=0, help="random seed of force levels and noise (default 0)")
    hm.add_argument("--out", type=Path, default=None, help="run folder (default runs/<timestamp>)")
    _uff_option(hm, "the measurement points (15) and the H1 FRFs (58)")
    cmp_ = sub.add_parser("compare", help="differences between two run folders: levels, modes by id, FRF, model keys")
    cmp_.add_argument("run_a", type=Path, metavar="RUN_A", help="the first run folder (the reference)")
    cmp_.add_argument("run_b", type=Path, metavar="RUN_B", help="the second run folder")
    cmp_.add_argument("--out", type=Path, default=None, help="folder for compare.json/.png/.txt (default runs/<timestamp>)")
    cmp_.add_argument("--json", action="store_true", help="print one JSON object on stdout, nothing else")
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
    from ..analyses.points import parse_point

    return [parse_point(t, model) for t in getattr(args, "response_points", None) or []]


def point_summary(model, context, points, run=None) -> dict:
    """``{"points": [...]}`` with each point's frequency-domain level (and time-domain, given an idle ``run``)."""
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
    """Printed lines for :func:`point_summary`'s rows."""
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
    """``frf``'s ``{"points": [...]}``: each point's level in the baseline (and the variant, if any)."""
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
    """The study's :class:`~suv_mj.studies.design.DesignSpace` from ``--vars`` (None: Table 4's eight)."""
    specs = getattr(args, "vars", None) or []
    if not specs:
        return None
    from ..studies.design import DesignSpace

    return DesignSpace.from_specs(ps, specs)


# ------------------------------------------------------------------------------------------ --uff
def check_uff_destination(args) -> Path | None:
    """The ``--uff`` path of ``args``, refused (exit 2) if it exists or its folder does not."""
    path = getattr(args, "uff", None)
    if path is None:
        return None
    from .common import UsageError

    if path.exists() or path.is_symlink():
        raise UsageError(f"--uff {path}: exists; choose a new file (an existing file is never overwritten)")
    if not path.parent.is_dir():
        raise UsageError(f"--uff {path}: folder {path.parent} does not exist")
    return path


def write_modes_uff(path: Path, model, sys_, md, ids) -> str:
    """``modes --uff``: the nodes (dataset 15) and the 13 mode shapes at them (dataset 55), mass-normalised."""
    from ..lab import labtest, uff

    nodes = uff.nodes(model)
    shapes = labtest.model_shapes(model, sys_, md.shapes, nodes)
    order = sorted(range(len(ids)), key=lambda k: md.frequency_hz[k])
    sets = [uff.geometry_set(nodes)] + uff.mode_sets(nodes, shapes[order], md.frequency_hz[order],
                                                     md.damping_ratio[order], [ids[k] for k in order])
    return str(uff.write(path, sets))


def write_frf_uff(path: Path, models: dict, systems: dict, points, f) -> str:
    """``frf --uff``: the nodes (15) and, per model, the seat and each axis-aligned ``--point`` FRF (58)."""
    from ..lab import labtest, uff

    base = models["baseline"]
    nodes = uff.nodes(base, points)
    by_num = {n.number: n for n in nodes}
    targets = [(uff.SEAT_NODE, 3)] + [(uff.SEAT_NODE + k, uff.direction_code(p.direction))
                                      for k, p in enumerate(points, start=1)]
    sets = [uff.geometry_set(nodes)]
    for name, m in models.items():
        for num, d in targets:
            if d == 0:
                continue  # a vector direction has no UFF code; its level is in the JSON
            h = labtest.transfer(m, systems[name], by_num[num], d, None, 0, f)
            sets.append(uff.frf_set(f"{name} {by_num[num].label}"[:80], f, h, (num, d), uff.GAS_TORQUE_REF))
    return str(uff.write(path, sets))


def write_idle_uff(path: Path, model, run) -> str:
    """``idle --uff``: the seat's vertical acceleration and the gas torque as time histories (58, type 1)."""
    from ..lab import uff

    sets = [uff.geometry_set(uff.nodes(model)),
            uff.time_set("seat accel z", run.time, run.seat_accel[:, 2], (uff.SEAT_NODE, 3)),
            uff.time_set("gas torque", run.time, run.drive, uff.GAS_TORQUE_REF, spec=13, unit="N*m")]
    return str(uff.write(path, sets))


def cmd_compare_test(args) -> int:
    """``suv-mj compare-test PATH.uff``: measured FRFs or modes against the model at the matching points."""
    from ..lab import labtest, uff
    from .common import _load
    from ..util.runs import RunFolder

    model = _load(args)
    folder = RunFolder(args.out)  # the output is checked before the file is read and compared
    content = uff.read(args.uff_file)
    return _save_and_print(args, folder, "compare_test", labtest.compare(model, content, source=str(args.uff_file)))


def _save_and_print(args, folder, stem: str, result) -> int:
    """Write ``result``'s JSON, table and figure as ``stem``.json/.txt/.png into ``folder``; print JSON or the table."""
    import json

    from ..util.io import atomic_write_bytes, atomic_write_json, atomic_write_text

    with folder:
        atomic_write_json(folder.path / f"{stem}.json", _clean(result.to_json()))
        atomic_write_text(folder.path / f"{stem}.txt", result.table() + "\n")
        atomic_write_bytes(folder.path / f"{stem}.png", _png(result.plot()))
    out = {**result.to_json(), "run_dir": str(folder.target)}
    if args.json:
        print(json.dumps(_clean(out)))
    else:
        print(result.table())
        print(f"  run folder: {folder.target}")
    return 0


def cmd_hammer(args) -> int:
    """``suv-mj hammer``: the virtual hammer test, its mode table beside Table 3, PNG and JSON."""
    import json

    import numpy as np

    from ..lab import hammer, uff
    from ..dynamics import linear
    from .common import _load
    from ..util.io import atomic_write_bytes, atomic_write_json, atomic_write_text
    from ..analyses.points import parse_point, seat_point
    from ..util.runs import RunFolder

    model = _load(args)
    dest = check_uff_destination(args)
    point = parse_point(args.at, model, option="--at") if args.at else seat_point(model)
    settings = hammer.HammerSettings(contact_s=args.contact * 1e-3, hits=args.hits, noise=args.noise, seed=args.seed)
    settings.check()
    folder = RunFolder(args.out)
    if not args.json:
        _progress(f"hammer at {point.label}: {settings.hits} hits of {args.contact:g} ms, simulating and identifying ...")
    result = hammer.hammer_test(model, point, settings, sys=linear.linearize(model))
    with folder:
        atomic_write_json(folder.path / "hammer.json", _clean(result.to_json()))
        atomic_write_text(folder.path / "hammer.txt", result.table() + "\n")
        atomic_write_bytes(folder.path / "hammer.png", _png(result.plot()))
        f = result.frequency_hz
        keep = f <= 50.0
        cols = [f[keep]] + [x for h in result.frf for x in (np.abs(h[keep]), np.degrees(np.angle(h[keep])))]
        head = "frequency_hz," + ",".join(f"n{n}d{d}_abs_m_s2_per_N,n{n}d{d}_phase_deg" for n, d in result.channels)
        atomic_write_text(folder.path / "hammer_frf.csv", head + "\n" + "\n".join(
            ",".join(f"{x:.7g}" for x in row) for row in np.column_stack(cols)) + "\n")
    out = {**result.to_json(), "run_dir": str(folder.target)}
    if dest is not None:
        out["uff"] = str(uff.write(dest, result.uff_sets()))
    if args.json:
        print(json.dumps(_clean(out)))
    else:
        print(result.table())
        print(f"  run folder: {folder.target}" + (f"; UFF {out['uff']}" if dest is not None else ""))
    return 0


def cmd_compare(args) -> int:
    """``suv-mj compare RUN_A RUN_B``: print, plot and save the differences between two run folders."""
    from ..lab.compare import compare
    from ..util.runs import RunFolder

    folder = RunFolder(args.out)
    return _save_and_print(args, folder, "compare", compare(args.run_a, args.run_b))


def _png(fig) -> bytes:
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _clean(obj):
    """NaN/inf → None, so that ``--json`` stays valid JSON."""
    import math

    from ..util.io import to_jsonable

    obj = to_jsonable(obj)
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


COMMANDS: dict = {"compare-test": cmd_compare_test, "hammer": cmd_hammer, "compare": cmd_compare}
