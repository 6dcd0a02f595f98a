"""The cases of ``whatif --cases``: named variants read from a TOML or CSV file, each checked as it is read."""

from __future__ import annotations

import csv
import io
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..model import ModelError, Override, parse_override
from ..util.io import read_text
from . import StudyError

__all__ = ["Case", "read_cases"]


@dataclass(frozen=True)
class Case:
    """A named variant: ``--set``/``--scale`` overrides applied in order to the baseline."""

    name: str
    overrides: tuple[Override, ...]

    @property
    def label(self) -> str:
        return " ".join(f"--{o.op} {o.key}={o.value}" for o in self.overrides)


def read_cases(path: str | Path) -> list[Case]:
    """Read named cases from a TOML or CSV file.

    TOML: ``[[case]]`` tables with ``name`` and optional ``set`` / ``scale`` tables, e.g.
    ``set = { "radiator.bushing.stiffness" = "106.6 N/mm" }``, ``scale = { "intercooler.mass" = 1.2 }``.
    CSV: a ``name`` column and columns headed ``set:KEY`` or ``scale:KEY``; an empty cell leaves KEY as it is.

    Raises
    ------
    StudyError
        One line naming the file (and case or line) and what is wrong.
    """
    path = Path(path)
    text = read_text(path, f"--cases {path}", StudyError)
    if path.suffix.lower() == ".toml":
        cases = _toml_cases(path, text)
    elif path.suffix.lower() == ".csv":
        cases = _csv_cases(path, text)
    else:
        raise StudyError(f"--cases {path}: expected a .toml or .csv file")
    if not cases:
        raise StudyError(f"--cases {path}: no cases in the file")
    from collections import Counter

    dup = sorted(n for n, k in Counter(c.name for c in cases).items() if k > 1)  # linear: a file may hold 50,000
    if dup:
        raise StudyError(f"--cases {path}: case name {dup[0]!r} is used twice")
    return cases


def _once(overrides: list[Override], where: str) -> tuple[Override, ...]:
    """``overrides`` if each model key appears once (a schema-1 alias is its schema-2 key): a key set and scaled,
    or scaled twice, in one case would compound or replace in silence."""
    from ..model.schema1 import canonical_key

    seen: dict[str, Override] = {}
    for o in overrides:
        key = canonical_key(o.key)
        if key in seen:
            first = seen[key]
            raise StudyError(f"{where}: {o.key}: given twice ({first.op} {first.key}, then {o.op} {o.key}); give "
                             "each key once")
        seen[key] = o
    return tuple(overrides)


def _override(op: str, key: str, value, where: str) -> Override:
    if op == "scale" and isinstance(value, (int, float)) and not isinstance(value, bool):
        value = str(value)
    if not isinstance(value, str):
        raise StudyError(f"{where}: {op} {key}: expected a string with a unit (set) or a number (scale)")
    try:
        return parse_override(op, f"{key}={value}")
    except ModelError as exc:
        raise StudyError(f"{where}: {exc}") from None


def _toml_cases(path: Path, text: str) -> list[Case]:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"--cases {path}: malformed TOML: {exc}") from None
    extra = set(doc) - {"case"}
    if extra:
        raise StudyError(f"--cases {path}: unknown key {sorted(extra)[0]!r} (cases are [[case]] tables)")
    tables = doc.get("case", [])
    if not isinstance(tables, list):
        raise StudyError(f"--cases {path}: 'case' must be an array of tables ([[case]])")
    cases = []
    for n, t in enumerate(tables, 1):
        where = f"--cases {path}: case {n}"
        if not isinstance(t, dict) or not isinstance(t.get("name"), str) or not t["name"].strip():
            raise StudyError(f"{where}: needs a name")
        where = f"--cases {path}: case {t['name']!r}"
        bad = set(t) - {"name", "set", "scale"}
        if bad:
            raise StudyError(f"{where}: unknown key {sorted(bad)[0]!r} (use name, set, scale)")
        ovs = []
        for op in ("set", "scale"):
            sub = t.get(op, {})
            if not isinstance(sub, dict):
                raise StudyError(f"{where}: {op} must be a table of KEY = VALUE")
            ovs += [_override(op, k, v, where) for k, v in sub.items()]
        cases.append(Case(t["name"].strip(), _once(ovs, where)))
    return cases


def _csv_cases(path: Path, text: str) -> list[Case]:
    reader = csv.reader(io.StringIO(text))
    try:
        header = next(reader)
    except StopIteration:
        return []
    header = [h.strip() for h in header]
    if not header or header[0] != "name":
        raise StudyError(f"--cases {path}: the first column must be 'name'")
    cols = []
    for h in header[1:]:
        op, sep, key = h.partition(":")
        if not sep or op not in ("set", "scale") or not key.strip():
            raise StudyError(f"--cases {path}: column {h!r}: expected 'set:KEY' or 'scale:KEY'")
        cols.append((op, key.strip()))
    cases = []
    for line, row in enumerate(reader, 2):
        if not any(c.strip() for c in row):
            continue
        where = f"--cases {path}: line {line}"
        if len(row) != len(header):
            raise StudyError(f"{where}: {len(row)} cells for {len(header)} columns")
        name = row[0].strip()
        if not name:
            raise StudyError(f"{where}: the case needs a name")
        ovs = [
            _override(op, key, cell.strip(), f"{where} ({name!r})")
            for (op, key), cell in zip(cols, row[1:])
            if cell.strip()
        ]
        cases.append(Case(name, _once(ovs, f"{where} ({name!r})")))
    return cases
