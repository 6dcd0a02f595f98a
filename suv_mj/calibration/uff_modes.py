"""A modal test from a UFF file: mode shapes (dataset 55) as they are, or FRFs (dataset 58) identified first.

The file's nodes are matched to the model's bodies by their geometry (:func:`suv_mj.lab.labtest.match_nodes`:
one of this project's nodes within 1 mm, else the nearest body box); a node on no body is left out and named
in the notes. A file with mode shapes is read as measured modes: a normal mode (analysis type 2) with its real shape and its
frequency, undamped where an ID line says so (:data:`suv_mj.lab.uff.UNDAMPED_MARK`, as ``modes --uff`` writes
it), else the damped pole's; a complex mode (3 or 7, what modal-analysis software exports) with its complex shape
and the frequency and damping of its eigenvalue. An axis whose entries are all zero in every mode was not
measured and is left out. A file with FRFs (accelerance per unit of
its reference: a force at a node along an axis, or the gas torque) is identified through the lab's EMA path
(:func:`suv_mj.lab.identification.identify`: the data's own stable poles and LSFD constants, named by the model
before the update as a pre-test analysis names them); only the reference with the most FRFs is used. A file with both uses its modes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .measured_modes import ModalTest, TestMode, UpdateError

__all__ = ["read_uff_test"]


def read_uff_test(path: Path, model, sys, md, ids, *, label: str | None = None) -> ModalTest:
    """The modal test of a UFF file (see the module's docstring).

    Raises
    ------
    UpdateError
        The file cannot be read, or it holds no mode or FRF at a node on the model.
    """
    from ..lab import labtest, uff

    label = label or str(path)
    try:
        content = uff.read(path)
    except uff.UffError as exc:
        raise UpdateError(str(exc)) from None
    if not (content.geometry or content.functions or content.modes or content.skipped):
        raise UpdateError(f"{label}: not a universal file: pyuff finds no dataset in it")
    nodes = labtest.match_nodes(model, content)
    _check_nodes(label, content, nodes)
    skipped = tuple(sorted({int(t) for t in content.skipped if t is not None}))
    notes = (f"datasets skipped: {', '.join(map(str, skipped))}",) if skipped else ()
    if content.modes:
        return _from_modes(label, content, nodes, model, sys, ids, notes)
    frfs = [f for f in content.functions if f.func_type == 4]
    if frfs:
        return _from_frfs(label, frfs, nodes, model, sys, md, ids, notes)
    raise UpdateError(f"{label}: no mode shape (dataset 55) and no FRF (dataset 58, function type 4) in the file "
                      f"({len(content.functions)} other functions, datasets {list(skipped) or 'none'} skipped)")


def _check_nodes(label: str, content, nodes) -> None:
    """Refuse a file most of whose measured nodes lie on no body of the model: a test of another vehicle."""
    used = {int(n) for m in content.modes for n in m.node_nums} | {int(f.rsp[0]) for f in content.functions
                                                                   if f.func_type == 4}
    off = sorted(n for n in used if n not in nodes)
    if used and len(off) * 2 > len(used):
        raise UpdateError(f"{label}: {len(off)} of its {len(used)} measured nodes lie on no body of the model "
                          f"(e.g. node {off[0]}): a test of another vehicle? (dataset 15 gives the node positions; "
                          "see compare-test)")


def _row(model, sys, node, direction: int) -> np.ndarray:
    """The model's displacement at ``node`` along the UFF ``direction`` per coordinate (n,)."""
    from ..dynamics.kinematics import point_jacobian
    from ..lab import uff

    return uff.direction_vector(direction) @ point_jacobian(model, node.body, node.position)


def _unmatched(numbers, nodes) -> tuple[str, ...]:
    out = sorted({int(n) for n in numbers if int(n) not in nodes})
    return (f"nodes on no body of the model, left out: {', '.join(map(str, out[:12]))}"
            + (f" and {len(out) - 12} more" if len(out) > 12 else ""),) if out else ()


def _from_modes(label, content, nodes, model, sys, ids, notes) -> ModalTest:
    from ..lab import uff

    records = content.modes
    common = set(int(n) for n in records[0].node_nums)
    for rec in records[1:]:
        common &= {int(n) for n in rec.node_nums}
    keep = sorted(n for n in common if n in nodes)
    if not keep:
        raise UpdateError(f"{label}: no node of its {len(records)} mode shapes lies on a body of the model "
                          "(dataset 15 gives the node positions; see compare-test)")
    kinds = {rec.frequency for rec in records}
    if len(kinds) > 1:
        raise UpdateError(f"{label}: its mode shapes mix damped poles (complex modes, or normal modes without "
                          f"\"{uff.UNDAMPED_MARK}\" in an ID line) and undamped natural frequencies: give one kind")
    complex_modes = any(np.iscomplexobj(rec.shape) and np.any(np.imag(rec.shape) != 0) for rec in records)
    shapes = []
    for rec in records:
        where = {int(n): i for i, n in enumerate(rec.node_nums)}
        shapes.append(np.array([rec.shape[where[n]] for n in keep], complex if complex_modes else float))
    stack = np.array(shapes)  # (modes, nodes, 3)
    measured = [(i, d) for i in range(len(keep)) for d in range(3) if np.any(stack[:, i, d] != 0)]
    if not measured:
        raise UpdateError(f"{label}: every mode shape is zero at the nodes on the model: no usable mode")
    channels = tuple((keep[i], d + 1) for i, d in measured)
    rows = np.array([_row(model, sys, nodes[n], d) for n, d in channels])
    modes = []
    for rec, s in zip(records, stack):
        if not (np.isfinite(rec.frequency_hz) and rec.frequency_hz > 0):
            raise UpdateError(f"{label}: mode {rec.name or '?'}: frequency {rec.frequency_hz} is not positive")
        vec = np.array([s[i, d] for i, d in measured])
        modes.append(TestMode(rec.name or f"mode {len(modes) + 1}", float(rec.frequency_hz),
                              float(rec.damping_ratio) if rec.damping_ratio else None,
                              vec if np.any(vec != 0) else None, rec.name if rec.name in ids else None))
    modes.sort(key=lambda t: t.frequency_hz)
    modes = _unique_names(modes)
    notes = notes + _unmatched([n for r in records for n in r.node_nums], nodes)
    return ModalTest(label, "modes", tuple(modes), channels, rows, notes=notes, frequency=kinds.pop())


def _unique_names(modes: list) -> list:
    """The modes with a name given twice told apart (``name (2)``): a table row per mode."""
    from dataclasses import replace

    seen: dict[str, int] = {}
    out = []
    for m in modes:
        seen[m.name] = seen.get(m.name, 0) + 1
        out.append(m if seen[m.name] == 1 else replace(m, name=f"{m.name} ({seen[m.name]})"))
    return out


def _from_frfs(label, frfs, nodes, model, sys, md, ids, notes) -> ModalTest:
    from ..lab import uff
    from ..util.numbers import fixed

    usable = [f for f in frfs if f.rsp[0] in nodes and abs(f.rsp[1]) in (1, 2, 3)]
    by_ref: dict[tuple, list] = {}
    for f in usable:
        if f.ref == uff.drive_reference(model) or (f.ref[0] in nodes and abs(f.ref[1]) in (1, 2, 3)):
            by_ref.setdefault(f.ref, []).append(f)
    if not by_ref:
        raise UpdateError(f"{label}: none of its {len(frfs)} FRFs has its response and reference at nodes on the "
                          "model along an axis: no usable mode")
    ref = max(by_ref, key=lambda r: len(by_ref[r]))
    group = by_ref[ref]
    if len(by_ref) > 1:
        notes = notes + (f"FRFs of {len(by_ref) - 1} other references left out (the EMA path takes one reference)",)
    f0 = group[0].x
    for f in group[1:]:
        if len(f.x) != len(f0) or not np.allclose(f.x, f0, rtol=1e-9, atol=1e-12):
            raise UpdateError(f"{label}: FRF {f.name!r} has other frequency lines than {group[0].name!r}: the EMA "
                              "path needs one frequency axis")
    if len(f0) < 16 or not np.all(np.isfinite(f0)) or np.any(np.diff(f0) <= 0):
        raise UpdateError(f"{label}: the FRFs' frequency axis is not increasing or has under 16 lines")
    channels = tuple((f.rsp[0], f.rsp[1]) for f in group)
    rows = np.array([_row(model, sys, nodes[n], d) for n, d in channels])
    b = sys.B if ref == uff.drive_reference(model) else _row(model, sys, nodes[ref[0]], ref[1])
    H = np.array([np.asarray(f.data, complex) for f in group])
    H = np.where(np.isfinite(H), H, 0.0)
    f0 = np.asarray(f0, float)
    from ..lab.identification import analysed_band, identify

    # The analysed band is the pre-test plan (the model's modes), within the FRFs' lines; the poles come from the
    # data alone; the model names them by frequency and shape (the pairing rule of compare-test and update).
    band = analysed_band(md.frequency_hz, 1.0 / max(f0[1] - f0[0], 1e-9), f0[-1])
    ident = identify(f0, H, sys, md, ids, b, rows, band)
    modes = [TestMode(f"EMA {fixed(fn, 2)} Hz", fn, xi, np.asarray(ident.shapes[k]),
                      frequency_sigma=float(ident.sigma[k])) for k, (fn, xi, _, _) in ident.found.items()]
    if not modes:
        raise UpdateError(f"{label}: the EMA path (LSCF stabilisation charts, LSFD) identified no mode in its "
                          f"{len(group)} FRFs that pairs with a model mode: no usable mode")
    left = [f"{fixed(m.frequency_hz, 2)} Hz ({why})" for m, why in ident.unpaired]
    if left:
        notes = notes + (f"identified but left out: {'; '.join(left[:6])}" + (f" and {len(left) - 6} more"
                                                                           if len(left) > 6 else ""),)
    modes = _unique_names(sorted(modes, key=lambda t: t.frequency_hz))
    notes = notes + _unmatched([f.rsp[0] for f in frfs], nodes) + (
        f"identified by LSCF/LSFD from {len(group)} FRFs (reference node {ref[0]}, direction {ref[1]}; analysed "
        f"band {fixed(band[0], 2)}-{fixed(band[1], 1)} Hz)",)
    return ModalTest(label, "frfs", tuple(modes), channels, rows, notes=notes)
