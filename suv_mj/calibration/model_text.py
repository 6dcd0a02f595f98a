"""The updated model file: the user's file text with the changed values rewritten, each with its new provenance.

A leaf line ``key = { value = "53.3 N/mm", source = "paper:Table 2" }`` (or ``value = [...], unit = "..."``) of a
changed key gets the new value in the line's own unit and ``source = "updated: <test> (prior 53.3 N/mm;
paper:Table 2)"``; every other line, comments included, stays as it is. The unit factor is read off the line
itself (its number over the model's SI value), so no unit is parsed here. A file whose leaves are written
otherwise (dotted keys, multi-line tables) is written whole from the model instead (SI units, every provenance:
:func:`suv_mj.model.dumps`). Either text must load back to the updated model; that is checked by the caller.
"""

from __future__ import annotations

import re
from dataclasses import replace
from typing import Mapping

import numpy as np

__all__ = ["changed_keys", "updated_text"]

_HEADER = re.compile(r"^\[([^\]]+)\]\s*$")
_SCALAR = re.compile(r'^(?P<leaf>\w+) = \{ value = "(?P<num>[-+0-9.eE]+)(?P<unit>[^"]*)", source = "(?P<src>[^"]*)" \}\s*$')
_VECTOR = re.compile(r'^(?P<leaf>\w+) = \{ value = (?P<arr>\[.*\]), unit = "(?P<unit>[^"]*)", '
                     r'source = "(?P<src>[^"]*)" \}\s*$')


def changed_keys(before, after, rtol: float = 1e-12) -> tuple[str, ...]:
    """The numeric keys whose values differ between two models (a mass and the inertia that follows it)."""
    out = []
    for key, v in after.values.items():
        w = before.values[key]
        if isinstance(v, (str, tuple)) or isinstance(w, (str, tuple)):
            continue  # names (kinds, bodies, a body's dofs), not numbers
        if not np.allclose(np.asarray(v, float), np.asarray(w, float), rtol=rtol, atol=0.0):
            out.append(key)
    return tuple(out)


def _number(x: float) -> str:
    """Enough digits to load back within 1e-9 relative; −0 written 0."""
    v = float(f"{float(x):.10g}")
    return "0" if v == 0 else f"{v:.10g}"


def _array_text(a: np.ndarray) -> str:
    if a.ndim == 0:
        return _number(float(a))
    return "[" + ", ".join(_array_text(r) for r in a) + "]"


def _factor(text_values: np.ndarray, si: np.ndarray) -> float | None:
    """The unit factor of a line: its printed numbers over the model's SI values (None if they disagree)."""
    nz = np.abs(si) > 0
    if not np.any(nz):
        return None
    ratios = text_values[nz] / si[nz]
    f = float(np.median(ratios))
    return f if np.allclose(ratios, f, rtol=1e-6) and f > 0 else None


def updated_text(text: str, before, after, provenance: Mapping[str, str]) -> str:
    """The model file ``text`` (of ``before``) rewritten for ``after``: each changed key's line, new provenance.

    Parameters
    ----------
    text : str
        The model file as the user wrote it (the prior model, before any ``--set``/``--scale``).
    before, after : Model
        The model of ``text`` and the updated model (same keys).
    provenance : mapping
        ``{key: source}`` for every changed key (``updated: <test file>``); the prior value and source follow
        it in parentheses.
    """
    keys = set(changed_keys(before, after))
    lines = text.splitlines(keepends=True)
    table, done = "", set()
    for i, line in enumerate(lines):
        head = _HEADER.match(line)
        if head:
            table = head.group(1).strip()
            continue
        m = _SCALAR.match(line) or _VECTOR.match(line)
        if not m:
            continue
        key = f"{table}.{m['leaf']}"
        if key not in keys:
            continue
        old = np.asarray(before.values[key], float)
        new = np.asarray(after.values[key], float)
        printed = np.asarray(float(m["num"]) if "num" in m.groupdict() else _parse_array(m["arr"]), float)
        factor = _factor(np.atleast_1d(printed).ravel(), np.atleast_1d(old).ravel())
        if factor is None or np.shape(printed) != np.shape(old):
            continue
        was = f'prior {m["num"]}{m["unit"]}; ' if "num" in m.groupdict() else "prior: "
        src = f"{provenance[key]} ({was}{m['src']})".replace('"', "'")
        if "num" in m.groupdict():
            value = f'"{_number(float(new) * factor)}{m["unit"]}"'
            lines[i] = f'{m["leaf"]} = {{ value = {value}, source = "{src}" }}\n'
        else:
            lines[i] = (f'{m["leaf"]} = {{ value = {_array_text(new * factor)}, unit = "{m["unit"]}", '
                        f'source = "{src}" }}\n')
        done.add(key)
    if done == keys:
        return "".join(lines)
    from ..model import dumps

    prov = dict(after.provenance)
    prov.update({k: provenance[k] for k in keys})
    return dumps(replace(after, provenance=prov))


def _parse_array(text: str) -> np.ndarray:
    import json

    try:
        return np.asarray(json.loads(text), float)
    except (ValueError, TypeError):
        return np.asarray(np.nan)
