"""``suv-mj models`` (the shipped models and what each is), ``suv-mj init`` (a new model file from one of them) and
``--model NAME`` (a shipped model by name), for a package installed anywhere."""

from __future__ import annotations

from pathlib import Path

from .common import UsageError

__all__ = ["add_parsers", "cmd_init", "cmd_models", "describe", "resolve_model", "version"]


def add_parsers(sub) -> dict:
    """Add ``models`` and ``init`` to the subparsers ``sub``; returns their command functions by name."""
    m = sub.add_parser("models", help="list the shipped models (use one with --model NAME) and what each is")
    m.add_argument("--json", action="store_true", help="print one JSON object on stdout, nothing else")
    i = sub.add_parser("init", help="write a new model file to start your vehicle from: a copy of a shipped model, "
                                    "every number marked as the template's")
    i.add_argument("path", type=Path, metavar="FILE.toml", help="the new model file (never replaces a file)")
    i.add_argument("--from", dest="template", default=None, metavar="NAME",
                   help="the shipped model (suv-mj models lists them) or a model file to start from "
                        "(default: the default model)")
    i.add_argument("--json", action="store_true", help="print one JSON object on stdout, nothing else")
    return {"models": cmd_models, "init": cmd_init}


def version() -> str:
    """``suv-mj --version``: the installed package's version."""
    from importlib import metadata

    try:
        return f"suv-mj {metadata.version('suv-mj')}"
    except metadata.PackageNotFoundError:  # run from a source tree that was never installed
        return "suv-mj (not installed: version unknown)"


def resolve_model(given, option: str = "--model"):
    """``given`` as a path: an existing file, a path with a folder or a suffix, or the file of the shipped model of
    that name; a bare name that is neither is refused (:class:`UsageError`), listing the shipped models."""
    from ..model import shipped
    from ..util.io import printable

    if given is None:
        return None
    path = Path(given)
    if path.exists() or path.suffix or len(path.parts) != 1:
        return path
    found = shipped.path_of(str(path))
    if found is None:
        raise UsageError(f"{option} {printable(str(given))}: no such file, and no shipped model has that name "
                         f"(shipped: {', '.join(shipped.names())}; suv-mj models lists them)")
    return found


def describe() -> list[dict]:
    """Each shipped model, loaded and checked: its name, file, ``meta.description`` and what the loader builds
    (bodies, coordinates, joints, connector groups, the drive, the idle speed and frequency, the named designs)."""
    from ..model import load, shipped

    out = []
    for name, path in shipped.names().items():
        m = load(path)
        out.append({"name": name, "path": str(path), "default": name == shipped.DEFAULT_NAME,
                    "example": path.parent.name == "examples", "description": m.study.description,
                    "bodies": len(m.bodies), "coordinates": m.structure.size, "joints": len(m.joints),
                    "connector_groups": len(m.connectors), "drive": m.excitation.drive,
                    "engine_speed_rpm": m.excitation.rpm, "frequency_hz": m.excitation.frequency,
                    "designs": list(m.designs), "design_variables": len(m.design)})
    return out


def cmd_models(args) -> int:
    """``suv-mj models``: each shipped model's name, what it is, its structure and its file; the test tables."""
    from ..model import shipped
    from ..util.io import json_text
    from ..util.numbers import fixed, shortest

    models = describe()
    tests = {name: str(path) for name, path in shipped.test_tables().items()}
    if args.json:
        print(json_text({"models_dir": str(shipped.models_dir()), "models": models, "test_tables": tests}))
        return 0
    width = max(len(m["name"]) for m in models)
    print(f"shipped models ({shipped.models_dir()}); use one with --model NAME, or start your own with "
          "suv-mj init my_car.toml --from NAME:")
    for m in models:
        tag = " (default)" if m["default"] else " (example)" if m["example"] else ""
        print(f"  {m['name']:<{width}}  {m['description']}{tag}")
        designs = f"; designs {', '.join(m['designs'])}" if m["designs"] else ""
        counts = ", ".join(_count(m[k], w) for k, w in (("bodies", "body"), ("coordinates", "coordinate"),
                                                          ("joints", "joint"), ("connector_groups", "connector group")))
        print(f"  {'':<{width}}  {counts}; drive {m['drive']} at {shortest(round(m['engine_speed_rpm'], 1))} rpm "
              f"({fixed(m['frequency_hz'])} Hz){designs}")
    if tests:
        print("modal-test tables (suv-mj update TABLE):")
        for name, path in tests.items():
            print(f"  {name}: {path}")
    return 0


_PLURAL = {"body": "bodies"}


def _count(n: int, word: str) -> str:
    return f"{n} {word if n == 1 else _PLURAL.get(word, word + 's')}"


def cmd_init(args) -> int:
    """``suv-mj init FILE.toml [--from NAME]``: a copy of a shipped model whose every number is marked
    ``template: <name> — replace with your vehicle's value``; an existing file is never replaced."""
    from ..model import ModelError, shipped
    from ..model.template import mark, template_text
    from ..util.io import atomic_create_text, check_output_path, printable, read_text

    path = Path(args.path)
    if path.suffix.lower() != ".toml":
        raise UsageError(f"init {printable(str(path))}: a model file name ends in .toml")
    check_output_path(path, "init", "file", can_force=False)
    if not path.parent.is_dir():
        raise UsageError(f"init {printable(str(path))}: folder {printable(str(path.parent))} does not exist")
    name = args.template or shipped.DEFAULT_NAME
    source = resolve_model(name, "--from")
    template = source.stem if shipped.path_of(source.stem) == source else printable(str(source))
    try:
        text, marked = template_text(read_text(source, str(source), ModelError), printable(str(source)), template,
                             path.stem)
    except ModelError as exc:
        raise UsageError(f"--from {exc}") from None
    try:
        atomic_create_text(path, text)
    except OSError as exc:
        if isinstance(exc, FileExistsError):
            raise
        raise UsageError(f"init {printable(str(path))}: cannot write ({exc.strerror or exc.__class__.__name__})") from None
    if args.json:
        from ..util.io import json_text

        print(json_text({"path": str(path), "template": template, "template_path": str(source), "marked": marked}))
        return 0
    print(f"wrote {printable(str(path))} from {template}: {marked} numbers marked '{mark(template)}'")
    print(f"  next: give each number your vehicle's value and provenance (docs/model-file.md of the source lists every key), then suv-mj modes --model {printable(str(path))}")
    return 0
