"""Named designs in the model file's text: render one ``[designs.<name>]`` table and put it in a file in place.

A named design is a set of factors on present values (``--design NAME`` applies them as ``--scale``). The loader
(:mod:`~suv_mj.model.file`) reads them; this module writes one, for the command whose documented job that is
(``suv-mj study optimize --write-design NAME``), replacing that table only: every other byte of the user's file stays
as it was (its comments, its line endings, CRLF included), and so do the file's permission bits, its owner and its
hard links. :func:`check_target` refuses, before any work, a file it could not rewrite so: read-only, or its designs
written in a form this module does not replace in place (an inline table, dotted keys).
"""

from __future__ import annotations

import os
import re
import stat
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from .errors import ModelError
from .file import loads
from .toml_writer import toml_dumps

__all__ = ["DesignTarget", "check_target", "design_table", "replace_design", "write_design"]

# A [designs.<name>] header: the name bare or quoted, spaces inside the brackets and a comment after allowed.
_HEADER = re.compile(r"""^[ \t]*\[[ \t]*designs[ \t]*\.[ \t]*(?:"(?P<quoted>[^"\\]*)"|'(?P<literal>[^']*)'|"""
                     r"""(?P<bare>[A-Za-z0-9_-]+))[ \t]*\][ \t]*(?:#.*)?$""")


def _header_name(line: str) -> str | None:
    m = _HEADER.match(line.rstrip("\r\n"))
    return None if m is None else (m["quoted"] if m["quoted"] is not None else m["literal"] if m["literal"] is not None
                                   else m["bare"])


def _newline(text: str) -> str:
    """The file's line ending: CRLF where most of its lines end so, else LF."""
    crlf = text.count("\r\n")
    return "\r\n" if crlf and crlf >= text.count("\n") - crlf else "\n"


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
    header, comment lines that lead into it kept), or ``table`` appended when the file has none; ``table`` is
    written with the file's own line endings."""
    nl = _newline(text)
    table = table.replace("\r\n", "\n").replace("\n", nl)
    lines = text.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if _header_name(line) == name), None)
    if start is None:
        return text.rstrip("\r\n") + nl + nl + table
    end = start + 1
    while end < len(lines) and not lines[end].lstrip().startswith("["):
        end += 1
    if end < len(lines):  # the comments and blank lines before the next table belong to it
        while end > start + 1 and (not lines[end - 1].strip() or lines[end - 1].lstrip().startswith("#")):
            end -= 1
    tail = lines[end:]
    return "".join(lines[:start]) + table + (nl if tail else "") + "".join(tail)


def _without(doc: dict, name: str) -> dict:
    """The parsed document without ``designs.<name>`` (and without an empty ``designs`` left by that)."""
    out = dict(doc)
    designs = {k: v for k, v in out.get("designs", {}).items() if k != name}
    out.pop("designs", None)
    if designs:
        out["designs"] = designs
    return out


def _form_problem(text: str, name: str) -> str | None:
    """Why ``[designs.<name>]`` cannot be replaced in place in ``text`` (None: it can): the trial replacement must
    change ``designs.<name>`` and nothing else of the parsed document."""
    trial = design_table(name, {"x": 1.0}, "check")
    try:
        before, after = tomllib.loads(text), tomllib.loads(replace_design(text, name, trial))
    except tomllib.TOMLDecodeError:
        after = None
    if after is not None and _without(after, name) == _without(before, name) and \
            after.get("designs", {}).get(name) == tomllib.loads(trial)["designs"][name]:
        return None
    if re.search(r"(?m)^[ \t]*designs[ \t]*=", text):
        return "its designs are an inline table (designs = { ... })"
    if any(_header_name(line) is None and re.match(r"^[ \t]*\[[ \t]*designs[ \t]*\][ \t]*(#.*)?$", line.rstrip("\r\n"))
           for line in text.splitlines()):
        return "its [designs] table holds its designs inline or as dotted keys"
    return f"its [designs.{name}] is written in a form this command does not replace in place"


@dataclass(frozen=True)
class DesignTarget:
    """A model file checked for :func:`write_design` before the work: its path and the text it had then (a file
    changed while the study ran is refused, not overwritten)."""

    path: Path
    text: str


def check_target(path: str | Path, name: str) -> DesignTarget:
    """Refuse, before any work, a model file ``--write-design`` could not rewrite while keeping everything else:

    not writable (its permission bits, or the file system; a read-only file is never made writable), or its
    ``[designs]`` in a form the table cannot be replaced in (an inline table, dotted keys). Returns what
    :func:`write_design` needs to refuse a file changed in the meantime.

    Raises
    ------
    ModelError
        One line naming the file and what is wrong.
    """
    from ..util.io import printable, read_text

    path = Path(path)
    shown = printable(str(path))
    text = read_text(path, shown, ModelError)
    mode = os.stat(path).st_mode
    if not mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH) or not os.access(path, os.W_OK):
        raise ModelError(f"{shown}: is read-only (mode {stat.filemode(mode)}); --write-design does not make it "
                         "writable: make it writable yourself, or write into a copy")
    problem = _form_problem(text, name)
    if problem is not None:
        raise ModelError(f"{shown}: {problem}; --write-design {name} replaces a table [designs.{name}] of its own: "
                         f"write each design as a [designs.<name>] table")
    return DesignTarget(path, text)


def write_design(path: str | Path, name: str, ratios: Mapping[str, float], sources: Mapping[str, str] | str,
                 description: str = "", target: DesignTarget | None = None) -> Path:
    """Write ``[designs.<name>]`` into the model file ``path`` in place: that table only, every other byte, the line
    endings, the permission bits, the owner and the hard links kept (:func:`suv_mj.util.io.rewrite_file`); the new
    text must load and give back the factors before it is written.

    ``target``: from :func:`check_target` before the work; a file whose text has changed since is refused.
    """
    from ..util.io import printable, read_text, rewrite_file

    path = Path(path)
    shown = printable(str(path))
    text = read_text(path, shown, ModelError)
    if target is not None and text != target.text:
        raise ModelError(f"{shown}: changed while the study ran; [designs.{name}] is not written (the optimum is in "
                         "the run folder)")
    problem = _form_problem(text, name)
    if problem is not None:
        raise ModelError(f"{shown}: {problem}; --write-design {name} replaces a table [designs.{name}] of its own")
    new = replace_design(text, name, design_table(name, ratios, sources, description))
    loaded = loads(new, shown)  # a message names the user's file, never a temporary copy
    if dict(loaded.designs[name].ratios) != {k: float(r) for k, r in ratios.items()}:  # pragma: no cover
        raise ModelError(f"{shown}: designs.{name}: the written factors do not read back")
    with open(path, "rb") as fh:  # read_text drops a byte-order mark: the file keeps its own
        bom = fh.read(3) == b"\xef\xbb\xbf"
    return rewrite_file(path, (b"\xef\xbb\xbf" if bom else b"") + new.encode("utf-8"))
