"""The import graph of the package: data flows one way, model → mjcf → analyses → studies → outputs → cli.

Every import of a ``suv_mj`` module counts, at module level or inside a function (a deferred import is still a
dependency). No module may import one of a higher layer, and the graph may have no cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "suv_mj"
ORDER = ("base", "model", "mjcf", "analyses", "studies", "outputs", "cli")
#: The layer of every module. A new module needs an entry here: the layer whose modules it may import.
LAYERS = {
    # leaves that import nothing of the package: files, units of output, small numerics, the paper's tables
    "suv_mj.io": "base", "suv_mj.runs": "base", "suv_mj.plots": "base", "suv_mj.spectrum": "base",
    "suv_mj.assignment": "base", "suv_mj.paper": "base", "suv_mj.ports": "base",
    "suv_mj.model": "model", "suv_mj.excitation": "model", "suv_mj.speed": "model",
    "suv_mj.mjcf": "mjcf",
    "suv_mj.linear": "analyses", "suv_mj.simulate": "analyses", "suv_mj.lagrange": "analyses",
    "suv_mj.modeid": "analyses", "suv_mj.ods": "analyses", "suv_mj.energy": "analyses",
    "suv_mj.parametric": "analyses", "suv_mj.context": "analyses", "suv_mj.calibrate": "analyses",
    "suv_mj.assembly": "analyses", "suv_mj.claim": "analyses", "suv_mj.discriminate": "analyses",
    "suv_mj.points": "analyses", "suv_mj.uff": "analyses", "suv_mj.labtest": "analyses", "suv_mj.hammer": "analyses",
    "suv_mj.studies": "studies", "suv_mj.sweep": "studies", "suv_mj.tradeoff": "studies", "suv_mj.runup": "studies",
    "suv_mj.record": "outputs", "suv_mj.report": "outputs", "suv_mj.idle_run": "outputs",
    "suv_mj.bench_report": "outputs", "suv_mj.runup_record": "outputs", "suv_mj.mode_export": "outputs",
    "suv_mj.compare": "outputs", "suv_mj.mode_table": "outputs", "suv_mj.frf_run": "outputs",
    "suv_mj.cli": "cli", "suv_mj.cli_common": "cli", "suv_mj.cli_studies": "cli", "suv_mj.cli_sweep": "cli", "suv_mj.cli_lab": "cli",
    "suv_mj": "cli",  # the package's face: ``suv_mj.idle`` calls the pipeline
}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _exists(name: str) -> bool:
    p = PACKAGE.parent / name.replace(".", "/")
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _graph() -> dict[str, set[str]]:
    files = sorted(PACKAGE.glob("*.py")) + sorted(PACKAGE.glob("studies/*.py"))
    graph = {}
    for path in files:
        mod = _module_name(path)
        pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target == "suv_mj" or target.startswith("suv_mj."):
                    for alias in node.names:  # "from . import linear" imports the module suv_mj.linear
                        sub = f"{target}.{alias.name}"
                        deps.add(sub if _exists(sub) else target)
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name == "suv_mj" or a.name.startswith("suv_mj.")}
        graph[mod] = deps - {mod}
    return graph


def _layer(mod: str) -> str:
    if mod in LAYERS:
        return LAYERS[mod]
    if mod.startswith("suv_mj.studies."):
        return "studies"
    raise KeyError(mod)


def test_every_module_has_a_layer():
    unknown = [m for m in _graph() if m not in LAYERS and not m.startswith("suv_mj.studies.")]
    assert not unknown, (f"modules without a layer: {', '.join(unknown)}; add each to LAYERS in "
                         f"tests/test_imports.py with the layer it belongs to ({' → '.join(ORDER)})")


def _upward(graph) -> list[str]:
    out = []
    for mod, deps in graph.items():
        if mod not in LAYERS and not mod.startswith("suv_mj.studies."):
            continue  # reported by test_every_module_has_a_layer
        for dep in deps:
            if ORDER.index(_layer(dep)) > ORDER.index(_layer(mod)):
                out.append(f"{mod} ({_layer(mod)}) imports {dep} ({_layer(dep)})")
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


def test_nothing_imports_upward():
    upward = _upward(_graph())
    assert not upward, "upward imports:\n" + "\n".join(upward)


def test_no_import_cycles():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_the_checks_find_a_planted_cycle_and_upward_import():
    planted = {"suv_mj.model": {"suv_mj.linear"}, "suv_mj.linear": {"suv_mj.model"}}
    assert _cycles(planted) == ["suv_mj.linear → suv_mj.model → suv_mj.linear"]
    assert _upward(planted) == ["suv_mj.model (model) imports suv_mj.linear (analyses)"]
