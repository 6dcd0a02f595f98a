"""No module outside ``paper/`` knows the paper's vehicle: its bodies, coordinates and mode ids, or its tables.

The rule, checked on the package source by its syntax tree: outside ``suv_mj/paper/`` and ``suv_mj/model/schema1.py``
(schema 1 always described the paper's vehicle), no **code** names one of the paper's six bodies (as a word, so also
any coordinate ``<body>.<axis>`` or connector key under it), one of its mode ids (``floor.bounce`` …), its joints
(``joints.c1``) or one of its tables (``TABLE3`` …). Code is every string literal (f-strings' text included) that is
not documentation, every name, attribute, argument and definition. Documentation is free to cite the paper's
vehicle as its example: docstrings (a bare string statement, the first of a module, class or function or after an
attribute) and comments (which the syntax tree leaves out). So ``"powertrain"`` in ``analyses/`` fails, a docstring
that says "the powertrain's pitch" does not.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "suv_mj"
#: Where the paper's vehicle may be named: its own modules, and the conversion of the format that was only it.
ALLOWED = ("paper/", "model/schema1.py")
#: Modules allowed to name the paper's vehicle while they are rewritten (none now): each entry must still be needed
#: (a test fails when it no longer is), so the list only shrinks.
KNOWN: set[str] = set()
PAPER_BODIES = ("powertrain", "radiator", "intercooler", "front_floor", "middle_floor", "rear_floor")
_WORDS = re.compile(r"(?<![A-Za-z0-9])(" + "|".join(PAPER_BODIES) + r")(?![A-Za-z0-9])", re.IGNORECASE)
_IDS = re.compile(r"\bfloor\.(bounce|pitch|roll|bending|torsion)(_2)?\b|\bjoints\.c[12]\b")
_TABLES = re.compile(r"\b(TABLE[345]\w*|EQ6)\b")


def _documentation(nodes) -> set[int]:
    """ids of the string constants that are documentation: every bare string expression statement."""
    out = set()
    for node in nodes:
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            out.add(id(node.value))
    return out


#: The field that holds a node's code text: strings, names, attributes, arguments, definitions, imports, keywords.
_CODE_FIELDS = {ast.Constant: "value", ast.Name: "id", ast.Attribute: "attr", ast.arg: "arg", ast.FunctionDef: "name",
                ast.AsyncFunctionDef: "name", ast.ClassDef: "name", ast.alias: "asname", ast.keyword: "arg"}


def code_words(source: str | Path, filename: str = "<source>") -> list[tuple[int, str]]:
    """(line, text) of every piece of code in ``source`` (text, or a file's path): non-documentation strings and
    every identifier."""
    if isinstance(source, Path):  # the package's files: parsed once a process (helpers.source_nodes)
        from helpers import source_nodes

        nodes = source_nodes(source)
    else:
        nodes = tuple(ast.walk(ast.parse(source, filename)))
    docs = _documentation(nodes)
    out = []
    for node in nodes:  # one type lookup a node (the syntax tree's classes are not subclassed)
        field = _CODE_FIELDS.get(type(node))
        if field is None:
            continue
        line = getattr(node, "lineno", 0)
        if field == "value":
            if isinstance(node.value, str) and id(node) not in docs:
                out.append((line, node.value))
        elif field == "asname":
            out.append((line, node.asname or node.name))
        elif getattr(node, field):
            out.append((line, getattr(node, field)))
    return out


def paper_names(source: str | Path, filename: str = "<source>") -> list[str]:
    """Where ``source``'s code names the paper's vehicle or its tables: ``line: text`` per hit."""
    hits = []
    for line, text in code_words(source, filename):
        for pattern in (_WORDS, _IDS, _TABLES):
            m = pattern.search(text)
            if m:
                hits.append(f"{line}: {m.group(0)!r} in {text[:60]!r}")
                break
    return hits


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if not rel.startswith(ALLOWED):
            yield rel, path


def test_no_module_outside_paper_names_the_papers_vehicle():
    found = {}
    for rel, path in _modules():
        if rel in KNOWN:
            continue
        hits = paper_names(path)
        if hits:
            found[rel] = hits
    assert not found, "the paper's vehicle named outside paper/:\n" + "\n".join(
        f"  suv_mj/{rel}:{h}" for rel, hits in found.items() for h in hits[:5])


def test_known_exceptions_still_exist():
    stale = sorted(rel for rel in KNOWN if not (PACKAGE / rel).is_file()
                   or not paper_names(PACKAGE / rel))
    assert not stale, "remove from KNOWN: " + ", ".join(stale)


def test_the_rule_catches_code_and_leaves_documentation():
    """The scan itself: code that names the paper's vehicle is caught, documentation is not."""
    caught = [
        'BODY = "powertrain"',
        'x = model.bodies["radiator"].mass',
        'ids = ("floor.bounce", "x")',
        'label = f"{n} intercooler bushings"',
        'from ..paper.tables import TABLE3',
        'RADIATOR_BLOCKS_KG = (1.0, 2.0)',
        'def run(front_floor=None): pass',
        'key = "joints.c1.ry.stiffness"',
        'y = z.TABLE4_RATIOS',
        'name = "powertrain_x"',  # "_" joins words: a paper body's name in a longer identifier is still caught
    ]
    for src in caught:
        assert paper_names(src), src
    free = [
        '"""The powertrain\'s pitch, as the paper names it (floor.bounce, joints.c1)."""',
        'def f():\n    """Drive the radiator."""\n    return 1  # the intercooler, in a comment',
        'x = 1\n"""Attribute documentation: the middle_floor."""',
        'floor = "floor"  # the ODS key, a word of any vehicle',
        'kind = "radiators2"',  # not the word
    ]
    for src in free:
        assert not paper_names(src), src
