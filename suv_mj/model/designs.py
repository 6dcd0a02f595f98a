"""Named designs in the model file's text: render one ``[designs.<name>]`` table and put it in a file in place.

A named design is a set of factors on present values (``--design NAME`` applies them as ``--scale``). The loader
(:mod:`~suv_mj.model.file`) reads them; this module writes one, for the command whose documented job that is
(``suv-mj study optimize --write-design NAME``), replacing that table only and leaving every other line of the
file, its comments included, as it is.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping

from .errors import ModelError
from .file import load
from .toml_writer import toml_dumps

__all__ = ["design_table", "replace_design", "write_design"]

_HEADER = re.compile(r"^\[designs\.(?P<name>[A-Za-z][A-Za-z0-9_-]*)\]\s*$")


def design_table(name: str, ratios: Mapping[str, float], sources: Mapping[str, str] | str,
                 description: str = "") -> str:
    """The TOML text of ``[designs.<name>]``: each factor exact (``repr`` of the float), unit "", its source.

    ``sources``: one provenance per key, or one text for all.
    """
    src = {k: sources for k in ratios} if isinstance(sources, str) else sources
    body = {**({"description": description} if description else {}),
            **{k: {"value": float(r), "unit": "", "source": src[k]} for k, r in ratios.items()}}
    return toml_dumps({"designs": {name: body}}).strip() + "\n"


def replace_design(text: str, name: str, table: str) -> str:
    """``text`` (a model file) with its ``[designs.<name>]`` table replaced by ``table`` (up to the next table
    header, comment lines that lead into it kept), or ``table`` appended when the file has none."""
    lines = text.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if (m := _HEADER.match(line)) and m["name"] == name), None)
    if start is None:
        return text.rstrip("\n") + "\n\n" + table
    end = start + 1
    while end < len(lines) and not lines[end].lstrip().startswith("["):
        end += 1
    if end < len(lines):  # the comments and blank lines before the next table belong to it
        while end > start + 1 and (not lines[end - 1].strip() or lines[end - 1].lstrip().startswith("#")):
            end -= 1
    tail = lines[end:]
    return "".join(lines[:start]) + table + ("\n" if tail else "") + "".join(tail)


def write_design(path: str | Path, name: str, ratios: Mapping[str, float], sources: Mapping[str, str] | str,
                 description: str = "") -> Path:
    """Write ``[designs.<name>]`` into the model file ``path`` in place (atomically; the new text must load)."""
    from ..util.io import atomic_write_text, read_text

    path = Path(path)
    text = replace_design(read_text(path, str(path), ModelError), name, design_table(name, ratios, sources, description))
    check = path.with_name(f".{path.name}.design-check.toml")
    try:
        atomic_write_text(check, text)
        loaded = load(check)
        if dict(loaded.designs[name].ratios) != {k: float(r) for k, r in ratios.items()}:  # pragma: no cover
            raise ModelError(f"{path}: designs.{name}: the written factors do not read back")
    finally:
        check.unlink(missing_ok=True)
    return atomic_write_text(path, text)
