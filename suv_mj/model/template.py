"""A new model file from a template (``suv-mj init``): a copy of a model in which every number's provenance says it
is the template's value, still to be replaced.

The copy keeps the template's text (its comments, units and layout); only the ``source`` of every numeric leaf, the
design variables, the named designs and the added-mass blocks, and ``meta.name`` and ``meta.description``, change.
The result is checked before it is returned: its document is the template's with exactly those strings changed, and
it loads as a model with the template's values (the same digest) and every provenance the template's mark.
"""

from __future__ import annotations

import json
import re
import tomllib
from typing import Any

from .file import ModelError, loads

__all__ = ["mark", "template_text"]

_KEY = re.compile(r"source\s*=\s*")
_META_KEY = re.compile(r"^(\s*)(name|description)(\s*=\s*)")


def mark(name: str) -> str:
    """The provenance every number of a file made from the template ``name`` carries until it is replaced."""
    return f"template: {name} — replace with your vehicle's value"


def _string_end(line: str, start: int) -> int | None:
    """The index after the TOML basic ('"...", escapes) or literal (''...'') one-line string at ``start``."""
    quote = line[start]
    i = start + 1
    while i < len(line):
        if quote == '"' and line[i] == "\\":
            i += 2
            continue
        if line[i] == quote:
            return i + 1
        i += 1
    return None


def _replace_sources(line: str, text: str) -> str:
    """``line`` with the value of every ``source = "..."`` key (in an inline table or at the start of the line; not
    inside a string or a comment) set to ``text``."""
    out, i, done = [], 0, 0
    while i < len(line):
        c = line[i]
        if c == "#":
            break
        if c in "\"'":
            end = _string_end(line, i)
            if end is None:
                break
            i = end
            continue
        m = _KEY.match(line, i)
        before = line[:i].rstrip()
        if m and (not before or before[-1] in "{,") and line[m.end():m.end() + 1] in ("\"", "'"):
            end = _string_end(line, m.end())
            if end is None:
                break
            out += [line[done:m.end()], json.dumps(text, ensure_ascii=False)]
            i = done = end
            continue
        i += 1
    return "".join(out) + line[done:]


def _expected(doc: Any, text: str) -> Any:
    """``doc`` with every table that has a ``value`` and a ``source`` given ``text`` as its source."""
    if isinstance(doc, dict):
        new = {k: _expected(v, text) for k, v in doc.items()}
        if "value" in new and "source" in new:
            new["source"] = text
        return new
    if isinstance(doc, list):
        return [_expected(v, text) for v in doc]
    return doc


def _provenances(model) -> list[str]:
    """Every provenance of a model's numbers: its leaves (names and choices read "file"), its design variables,
    named designs and added-mass blocks."""
    st = model.study
    return ([p for p in model.provenance.values() if p != "file"] + [d.source for d in st.design]
            + [s for d in st.designs.values() for s in d.sources.values()] + list(st.added_mass_source.values()))


def template_text(text: str, source: str, template: str, name: str) -> tuple[str, int]:
    """The text of a new model file named ``name`` made from the model file ``text`` (read from ``source``, the
    template ``template``): every provenance :func:`mark` (``template``), ``meta.name`` ``name``, a
    ``meta.description`` and a first comment that say where the file came from. Returns the text and the number
    of provenances marked.

    Raises
    ------
    ModelError
        When the template does not load, or its text is one this copy cannot change exactly (a ``source`` in a
        multi-line string, say): nothing is returned half-marked.
    """
    model = loads(text, source)
    doc = tomllib.loads(text)
    marked = mark(template)
    description = (f"a new vehicle started from the shipped model {template} (suv-mj init): every number is the "
                   f"template's until replaced")
    lines, in_meta, seen = text.splitlines(keepends=True), False, set()
    for i, line in enumerate(lines):
        stripped = line.strip()
        if stripped.startswith("["):
            in_meta = stripped.split("#")[0].strip() == "[meta]"
            continue
        m = _META_KEY.match(line) if in_meta else None
        end = _string_end(line, m.end()) if m and line[m.end():m.end() + 1] in ("\"", "'") else None
        if m and end is not None and m.group(2) not in seen:
            value = {"name": name, "description": description}[m.group(2)]
            lines[i] = line[:m.end()] + json.dumps(value, ensure_ascii=False) + line[end:]
            seen.add(m.group(2))
            continue
        lines[i] = _replace_sources(line, marked)
    header = (f"# Written by suv-mj init from the shipped model {template}: every number's source reads\n"
              f"# \"{marked}\" until you give it your vehicle's value and\n"
              "# its provenance. The comments below are the template's own.\n\n")
    out = header + "".join(lines)
    if "description" not in seen and "name" in seen:  # a [meta] without a description gets one after its name
        out = re.sub(r"(?m)^(\s*name\s*=.*\n)", lambda g: f"{g.group(1)}description = "
                     f"{json.dumps(description, ensure_ascii=False)}\n", out, count=1)
    want = _expected(doc, marked)
    want["meta"] = {**want["meta"], "name": name, "description": description}
    try:
        got = tomllib.loads(out)
    except tomllib.TOMLDecodeError:
        got = None
    copy = loads(out, source) if got == want else None
    if copy is None or copy.digest != model.digest or any(p != marked for p in _provenances(copy)):
        raise ModelError(f"{source}: cannot be copied as a template exactly (a provenance or meta line this copy "
                         "cannot rewrite in place); copy it by hand")
    return out, len(_provenances(copy))
