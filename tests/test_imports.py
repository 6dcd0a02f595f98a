"""The import graph of the package, by folder: data flows one way, util → model → dynamics → analyses →
studies | lab → calibration → recording → paper → cli → the package's face.

Every import of a ``suv_mj`` module counts, at module level or inside a function (a deferred import is still a
dependency). A module may import its own folder and the folders of lower layers; the two folders of one layer
(studies, lab) do not import each other; calibration, which updates a model against the lab's tests, sits above
the lab; the graph has no cycle.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

from helpers import source_nodes

PACKAGE = Path(__file__).resolve().parent.parent / "suv_mj"
#: The layers, lowest first; the folders of one layer are independent of each other.
LAYERS = (("util",), ("model",), ("dynamics",), ("analyses",), ("studies", "lab"), ("calibration",), ("recording",),
          ("paper",), ("cli",), ("",))
RANK = {folder: i for i, layer in enumerate(LAYERS) for folder in layer}
#: Imports across the layers allowed as exceptions: none is left.
KNOWN_UPWARD: set[tuple[str, str]] = set()


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _exists(name: str) -> bool:
    p = PACKAGE.parent / name.replace(".", "/")
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _graph() -> dict[str, set[str]]:
    """module → the suv_mj modules it imports (a fresh copy: tests may change it)."""
    return {m: set(d) for m, d in _graph_once(_package_state()).items()}


def _package_state() -> tuple:
    return tuple((str(p), p.stat().st_mtime_ns) for p in sorted(PACKAGE.rglob("*.py")))


@functools.lru_cache(maxsize=2)
def _graph_once(state: tuple) -> dict[str, set[str]]:
    graph = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        mod = _module_name(path)
        pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        deps = set()
        for node in source_nodes(path):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target == "suv_mj" or target.startswith("suv_mj."):
                    for alias in node.names:  # "from ..dynamics import linear" imports suv_mj.dynamics.linear
                        sub = f"{target}.{alias.name}"
                        deps.add(sub if _exists(sub) else target)
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name == "suv_mj" or a.name.startswith("suv_mj.")}
        graph[mod] = deps - {mod}
    return graph


def _folder(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_every_folder_has_a_layer():
    unknown = sorted({_folder(m) for m in _graph()} - set(RANK))
    assert not unknown, f"folders without a layer: {unknown}; add each to LAYERS in tests/test_imports.py"
    loose = sorted(m for m in _graph() if m.count(".") == 1 and not (PACKAGE / _folder(m) / "__init__.py").is_file())
    assert not loose, f"modules outside the layer folders: {loose}"


def _upward(graph) -> list[str]:
    out = []
    for mod, deps in graph.items():
        for dep in deps:
            a, b = _folder(mod), _folder(dep)
            if a != b and RANK[b] >= RANK[a] and (mod, dep) not in KNOWN_UPWARD:
                out.append(f"{mod} ({a or 'suv_mj'}) imports {dep} ({b or 'suv_mj'})")
    return sorted(out)


def _cycles(graph) -> list[str]:
    cycles, state = [], {}

    def visit(node, path):
        state[node] = "open"
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == "open":
                cycles.append(" → ".join(path[path.index(dep):] + [dep]))
            elif dep not in state:
                visit(dep, path + [dep])
        state[node] = "done"

    for mod in sorted(graph):
        if mod not in state:
            visit(mod, [mod])
    return cycles


def test_nothing_imports_upward_or_sideways():
    upward = _upward(_graph())
    assert not upward, "imports against the layers:\n" + "\n".join(upward)


def test_known_upward_imports_still_exist():
    """The list of known exceptions only shrinks: an entry whose import is gone must be removed."""
    graph = _graph()
    stale = sorted(f"{a} -> {b}" for a, b in KNOWN_UPWARD if b not in graph.get(a, ()))
    assert not stale, "remove from KNOWN_UPWARD: " + ", ".join(stale)


def test_no_import_cycles():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_the_checks_find_a_planted_cycle_and_upward_and_sideways_imports():
    planted = {"suv_mj.model.file": {"suv_mj.dynamics.linear"}, "suv_mj.dynamics.linear": {"suv_mj.model.file"},
               "suv_mj.lab.hammer": {"suv_mj.studies.runner"}}
    assert _cycles(planted) == ["suv_mj.dynamics.linear → suv_mj.model.file → suv_mj.dynamics.linear"]
    assert _upward(planted) == ["suv_mj.lab.hammer (lab) imports suv_mj.studies.runner (studies)",
                                "suv_mj.model.file (model) imports suv_mj.dynamics.linear (dynamics)"]


def test_only_the_command_line_and_the_face_import_paper():
    """What is specific to the paper reaches the generic commands through cli/ (and the package's face), which hand
    it down as data: no module of the layers below imports paper/ (the calibration's entries aside, above)."""
    graph = _graph()
    users = sorted(f"{mod} imports {dep}" for mod, deps in graph.items() for dep in deps
                   if _folder(dep) == "paper" and _folder(mod) not in ("paper", "cli", "")
                   and (mod, dep) not in KNOWN_UPWARD)
    assert not users, "paper/ imported below the command line:\n" + "\n".join(users)
    assert any(_folder(dep) == "paper" for mod, deps in graph.items() if _folder(mod) == "cli" for dep in deps)


def _private_crossings(path: Path, nodes=None) -> list[str]:
    """Where ``path`` (its AST ``nodes``, default its source's) takes a private name (``_x``) from another module of
    the package: ``from m import _x``, or ``m._x`` of a module ``m`` it imported."""
    nodes = list(source_nodes(path) if nodes is None else nodes)
    parts = _module_name(path).split(".")
    pkg = ".".join(parts if path.name == "__init__.py" else parts[:-1])
    modules, out = set(), []
    for node in nodes:
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("suv_mj")):
            base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else [])) if node.level else node.module
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    out.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}: from {target} import {alias.name}")
                elif _exists(f"{target}.{alias.name}"):
                    modules.add(alias.asname or alias.name)
    for node in nodes:
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in modules
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            out.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}: {node.value.id}.{node.attr}")
    return out


def test_no_private_name_crosses_a_module():
    """A module's private names (``_x``) are its own: another module of the package takes only public names,
    whether by ``from m import _x`` or as ``m._x``."""
    crossings = [c for path in sorted(PACKAGE.rglob("*.py")) for c in _private_crossings(path)]
    assert not crossings, "private names taken from other modules:\n" + "\n".join(crossings)


def test_the_private_name_check_finds_a_planted_crossing():
    planted = PACKAGE / "dynamics" / "planted.py"  # never written: its source is given
    text = "from .linear import _tendon_jacobian, linearize\nfrom . import mjcf\nx = mjcf._f(1.0) + mjcf.SEAT_POS\n"
    found = _private_crossings(planted, ast.walk(ast.parse(text)))
    assert [f.split(": ", 1)[1] for f in found] == ["from suv_mj.dynamics.linear import _tendon_jacobian", "mjcf._f"]
