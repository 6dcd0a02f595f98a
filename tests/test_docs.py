"""Documentation standards (python-control style): every module says its job and lists its public names, every
public function and class has a docstring, and a numpydoc "Parameters" section documents every argument."""

import importlib
import inspect
import pkgutil
import re

import pytest

import suv_mj

MODULES = sorted(m.name for m in pkgutil.walk_packages(suv_mj.__path__, "suv_mj.") if not m.name.endswith("__main__"))


@pytest.mark.parametrize("name", MODULES)
def test_module_docstring_and_all(name):
    mod = importlib.import_module(name)
    assert (mod.__doc__ or "").strip(), f"{name} has no docstring"
    if name.endswith(("cli", "cli_studies")) or name.split(".")[-1].startswith("_"):
        return
    assert hasattr(mod, "__all__"), f"{name} has no __all__"
    for public in mod.__all__:
        assert hasattr(mod, public) or f"{name}.{public}" in MODULES, f"{name}.__all__ names {public}, which does not exist"


def _public_callables():
    for name in MODULES:
        mod = importlib.import_module(name)
        for public in getattr(mod, "__all__", ()):
            obj = getattr(mod, public, None)  # a package's __all__ may name its submodules
            if inspect.isfunction(obj) or inspect.isclass(obj):
                yield f"{name}.{public}", obj


@pytest.mark.parametrize("qualname,obj", list(_public_callables()), ids=lambda x: x if isinstance(x, str) else "")
def test_public_callables_are_documented(qualname, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc.strip(), f"{qualname} has no docstring"
    if not inspect.isfunction(obj) or "Parameters\n----------" not in doc:
        return
    section = doc.split("Parameters\n----------", 1)[1]
    section = re.split(r"\n\n[A-Z][a-z]+\n-{3,}", section, maxsplit=1)[0]
    names = set()  # numpydoc entries: "name : type", "a, b : type" or a bare "a, b" line
    for line in re.findall(r"^(\w+(?:\s*,\s*\w+)*)\s*(?::.*)?$", section, re.M):
        names |= {p.strip() for p in line.split(",")}
    params = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls") and not p.startswith("_")]
    missing = [p for p in params if p not in names and f"**{p}" not in section and f"*{p}" not in section]
    assert not missing, f"{qualname}: parameters not documented: {missing}"
