"""What the tests share: comparing generated documents, the repository's paths, the owned-tree snapshot.

Tests import this module, never each other.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import os
import re
from decimal import Decimal
from pathlib import Path

import numpy as np

from suv_mj.analyses.plots import MAX_LEGEND_LABEL

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"

# A number as documents print it: optional sign (ASCII or U+2212), digits, decimals, exponent.
_NUMBER = re.compile(r"(?<![\w.])([-+\u2212]?)(\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)(?![\w])")


def _tokens(text: str) -> list[tuple[str, str]]:
    """The text as (kind, token): numbers apart from the words between them."""
    out, pos = [], 0
    for m in _NUMBER.finditer(text):
        if m.start() > pos:
            out.append(("text", text[pos:m.start()]))
        out.append(("number", m.group(0)))
        pos = m.end()
    if pos < len(text):
        out.append(("text", text[pos:]))
    return out


def _value_and_unit(token: str) -> tuple[float, float]:
    """The number a token prints and one unit of its last printed digit."""
    sign = -1.0 if token[:1] in "-\u2212" else 1.0
    body = token.lstrip("+-\u2212")
    d = Decimal(body)
    return sign * float(d), float(Decimal(1).scaleb(d.as_tuple().exponent))


def document_differences(expected: str, actual: str, limit: int = 8) -> list[str]:
    """Where ``actual`` differs from ``expected``, word for word, each number allowed one unit of its last digit.

    Two machines whose BLAS round differently print ``78.81`` and ``78.82``, or ``+0.00`` and ``-0.00``, for the
    same result; any other difference (a word, a number off by more, a number missing) is reported, with its line.
    """
    a, b = _tokens(expected), _tokens(actual)
    if [k for k, _ in a] != [k for k, _ in b] or any(x != y for (k, x), (_, y) in zip(a, b) if k == "text"):
        diff = difflib.unified_diff(expected.splitlines(), actual.splitlines(), "expected", "actual", lineterm="", n=0)
        return [line for line in diff][2:2 + limit] or ["the texts differ in their words"]
    out = []
    line = 1
    for (kind, x), (_, y) in zip(a, b):
        if kind == "number" and x != y:
            (vx, ux), (vy, uy) = _value_and_unit(x), _value_and_unit(y)
            if not math.isclose(vx, vy, rel_tol=0.0, abs_tol=max(ux, uy) * (1 + 1e-9)):
                out.append(f"line {line}: {x} != {y}")
        line += x.count("\n")
    return out[:limit]


def assert_same_document(expected: str, actual: str, what: str, fix: str = "") -> None:
    """Fail naming ``what`` (and how to regenerate it) when the documents differ beyond the last printed digit."""
    diffs = document_differences(expected, actual)
    assert not diffs, f"{what} is out of date{': ' + fix if fix else ''}\n" + "\n".join(diffs)


def tree_digest(*roots: Path) -> dict[str, str]:
    """Every file and link under ``roots``: path → content digest (or link target / kind); Python's bytecode
    caches (``__pycache__``, ``*.pyc``), which the interpreter writes as it imports, are left out."""
    out = {}
    for root in roots:
        paths = [root] if not root.is_dir() or root.is_symlink() else [root, *root.rglob("*")]
        for p in paths:
            if "__pycache__" in p.parts or p.suffix == ".pyc":
                continue
            if p.is_symlink():
                out[str(p)] = "-> " + os.readlink(p)
            elif p.is_file():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
            elif p.exists():
                out[str(p)] = "dir" if p.is_dir() else "special"
    return out


def owned_tree() -> dict[str, str]:
    """What the user owns in a checkout: models/, reports/, README.md and the package source."""
    return tree_digest(MODELS, ROOT / "reports", ROOT / "README.md", ROOT / "suv_mj")


def readme_between(begin: str, end: str) -> str:
    """The README's text between two markers."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return text.split(begin, 1)[1].split(end, 1)[0]


def figure_texts(fig):
    """(artist, its axes or None) for every visible text the figure draws: titles, labels, notes, legends."""
    out = [(t, None) for t in fig.texts]
    for ax in fig.axes:
        out += [(t, ax) for t in ax.texts]
        out += [(t, None) for t in (ax.title, ax.xaxis.label, ax.yaxis.label) if t.get_text()]
        if ax.get_legend() is not None:
            out.append((ax.get_legend(), ax))
    return [(t, ax) for t, ax in out if t.get_visible()]


def check_figure_layout(fig, cover_check=True):
    """Nothing drawn outside its axes or the figure, legends short and over no curve, no figure says "baseline"."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    box = fig.bbox
    for t, ax in figure_texts(fig):
        e = t.get_window_extent(r)
        assert box.x0 - 1 <= e.x0 and e.x1 <= box.x1 + 1 and box.y0 - 1 <= e.y0 and e.y1 <= box.y1 + 1, t
        if ax is not None:  # annotations and legends sit inside their axes
            a = ax.get_window_extent(r)
            assert a.x0 - 1 <= e.x0 and e.x1 <= a.x1 + 1 and a.y0 - 1 <= e.y0 and e.y1 <= a.y1 + 1, t
    for ax in fig.axes:
        if ax.get_legend() is not None:
            for t in ax.get_legend().get_texts():
                assert len(t.get_text()) <= MAX_LEGEND_LABEL
            if cover_check:  # no curve point under the legend
                legend = ax.get_legend().get_window_extent(r)
                for line in ax.get_lines():
                    xy = line.get_transform().transform(np.column_stack(line.get_data()))
                    inside = ((xy[:, 0] > legend.x0) & (xy[:, 0] < legend.x1)
                              & (xy[:, 1] > legend.y0) & (xy[:, 1] < legend.y1))
                    assert not np.any(inside), line.get_label()
    words = " ".join(t.get_text() for t, _ in figure_texts(fig) if hasattr(t, "get_text"))
    words += " ".join(x.get_text() for ax in fig.axes if ax.get_legend() for x in ax.get_legend().get_texts())
    assert "baseline" not in words
    return words


def band_script_and_block():
    """``scripts/band_readme.py`` as a module, and the README's band block it writes."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("band_readme", ROOT / "scripts" / "band_readme.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod, readme_between(mod.BEGIN, mod.END)


def assert_lines_in_document(lines, document: str, what: str, fix: str = "") -> None:
    """Each of ``lines`` is a line of ``document``, word for word, numbers within one unit of their last digit."""
    have = document.splitlines()
    missing = [line for line in lines if not any(not document_differences(line, h) for h in have)]
    assert not missing, f"{what} is out of date{': ' + fix if fix else ''}\nmissing: " + "\n".join(missing)


def refused(capsys, argv, *needles, where: Path | None = None) -> str:
    """Run ``suv-mj argv`` in-process: exit 2, one stderr line naming every needle, no traceback, and nothing
    created, changed or removed in ``where`` (default: the working folder) or in what the user owns."""
    from suv_mj.cli import app as cli

    where = Path.cwd() if where is None else where
    before, owned = tree_digest(where), owned_tree()
    code = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("suv-mj: error:") and len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, (n, err)
    assert tree_digest(where) == before, "a file was created, changed or removed"
    assert owned_tree() == owned, "models/, reports/, README.md or the package source changed"
    return err
