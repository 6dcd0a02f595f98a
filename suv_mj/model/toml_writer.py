"""Write a model back as a model file (schema 2, SI units, every provenance), and a small TOML writer for
model-file shaped data (the named designs' tables, the calibration's files)."""

from __future__ import annotations

import json
import math
import re
from typing import Any, Mapping

import numpy as np

from .schema import SCHEMA, Flag, Names, Str, spec_for

__all__ = ["dumps", "toml_dumps"]


def dumps(model) -> str:
    """The model as a model file (schema 2) in SI units, with every provenance: :func:`loads` gives the same model
    back."""
    st = model.study
    doc: dict[str, Any] = {"meta": {"name": st.name or "model", "schema": SCHEMA,
                                    "description": f"resolved from {model.source} (SI units)"},
                           "decisions": dict(model.decisions)}
    for key, v in model.values.items():
        *path, leaf = key.split(".")
        node = doc
        for part in path:
            node = node.setdefault(part, {})
        spec = spec_for(key, model.values)
        if isinstance(spec, Str):
            node[leaf] = v
        elif isinstance(spec, Flag):
            node[leaf] = bool(v)
        elif isinstance(spec, Names):
            node[leaf] = list(v)
        elif np.ndim(v) == 0:
            node[leaf] = {"value": f"{float(v)!r} {spec.si}".strip(), "source": model.provenance.get(key, "file")}
        else:
            node[leaf] = {"value": np.asarray(v).tolist(), "unit": spec.si, "source": model.provenance.get(key, "file")}
    design: dict[str, Any] = {}
    if st.design:
        design["variables"] = {d.key: {"value": [d.lower, d.upper], "unit": "", "source": d.source} for d in st.design}
    if st.added_mass:
        design["added_mass"] = {b: {"value": list(v), "unit": "kg", "source": st.added_mass_source[b]}
                                for b, v in st.added_mass.items()}
    if design:
        doc["design"] = design
    if st.designs:
        doc["designs"] = {d.name: {**({"description": d.description} if d.description else {}),
                                   **{k: {"value": r, "unit": "", "source": d.sources[k]} for k, r in d.ratios.items()}}
                          for d in st.designs.values()}
    if st.allowed:
        doc["plausibility"] = dict(st.allowed)
    if st.mode_hints:
        doc["mode_names"] = {h.name: {k: v for k, v in (
            ("kinetic", list(h.kinetic)), ("strain", list(h.strain)), ("pattern", list(h.pattern)),
            ("order", h.order)) if v and not (k == "order" and v == 1)} for h in st.mode_hints}
    return toml_dumps(doc)


def toml_dumps(doc: Mapping[str, Any]) -> str:
    """A small TOML writer for model-file shaped data: tables of scalars, lists and one-level inline tables."""
    out: list[str] = []

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
        if isinstance(v, str):
            return json.dumps(v, ensure_ascii=False)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{_toml_key(k)} = {value(x)}" for k, x in v.items()) + " }"
        raise TypeError(f"cannot write {type(v).__name__} as TOML")

    def table(name: str, node: Mapping[str, Any]) -> None:
        leaves = {k: v for k, v in node.items() if not (isinstance(v, dict) and not _is_leaf_table(v))}
        subs = {k: v for k, v in node.items() if k not in leaves}
        if name and (leaves or not subs):
            out.append(f"\n[{name}]")
        for k, v in leaves.items():
            out.append(f"{_toml_key(k)} = {value(v)}")
        for k, v in subs.items():
            table(f"{name}.{_toml_key(k)}" if name else _toml_key(k), v)

    table("", doc)
    return "\n".join(out).lstrip("\n") + "\n"


def _is_leaf_table(v: Mapping[str, Any]) -> bool:
    return "value" in v and not any(isinstance(x, dict) for x in v.values())


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)
