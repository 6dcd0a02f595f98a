"""Atomic file output: a reader never sees a half-written file, a crash never leaves one."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
from .errors import SuvMjError

__all__ = ["MAX_INPUT_BYTES", "MAX_RUN_FILE_BYTES", "NonFiniteError", "OutputPathError", "atomic_create_text",
           "atomic_write_bytes", "atomic_write_chunks", "atomic_write_json", "atomic_write_text", "check_input_file",
           "check_output_path", "csv_lines", "csv_text", "json_text", "keep_interrupts", "printable",
           "protected_roots", "read_text", "rewrite_file", "to_jsonable"]

#: Input files (model, calibration, cases) larger than this are refused unread: they are a few kB.
MAX_INPUT_BYTES = 1_000_000
#: A file of a run folder read back (``compare``: summary.json, frf.csv; a test's UFF file) may be this large:
#: a ``whatif --cases`` table of 10,000 cases or an FRF of 10^6 lines is tens of MB.
MAX_RUN_FILE_BYTES = 200_000_000


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to a temporary file beside ``path``, fsync it, then rename it over ``path``."""
    return atomic_write_chunks(path, (data,))


def atomic_write_chunks(path: Path, chunks: Iterable[bytes | str], *, like: os.stat_result | None = None) -> Path:
    """:func:`atomic_write_bytes` of the concatenated ``chunks`` (bytes, or text written as UTF-8), written as they
    come: a large table never has to exist in memory at once. ``like``: the ``os.stat`` of the file being replaced,
    whose permission bits, owner and group the new file gets (else the usual permissions of a new file)."""
    import stat

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask() if like is None else stat.S_IMODE(like.st_mode))  # mkstemp makes 0600
        if like is not None:
            try:
                os.chown(tmp, like.st_uid, like.st_gid)
            except OSError:  # not allowed to give it the owner's group: it keeps the file's mode all the same
                pass
        with os.fdopen(fd, "wb") as fh:
            for data in chunks:
                fh.write(data.encode("utf-8") if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_create_text(path: Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` as a new file: whole or not at all, and never over a file that exists (one
    made since the caller checked raises :class:`FileExistsError`, which the CLI reports in one line).

    The text goes to a hidden temporary beside ``path`` first, which is then hard-linked to ``path`` (the link fails
    if ``path`` exists); where the file system has no hard links, ``path`` is created exclusively and written.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(text.encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())
        try:
            os.link(tmp, path)
        except FileExistsError:
            raise FileExistsError(f"{printable(str(path))}: exists (made while this command ran); it is never "
                                  "replaced") from None
        except OSError:  # no hard links here (FAT, some network file systems)
            with open(path, "xb") as fh:
                fh.write(text.encode("utf-8"))
    finally:
        Path(tmp).unlink(missing_ok=True)
    return path


def rewrite_file(path: Path, data: bytes) -> Path:
    """Replace the contents of the user's existing file ``path`` with ``data``, keeping the file itself: its
    permission bits, its owner and group, and every hard link to it.

    A file with one link is replaced atomically (a temporary beside it given the file's mode and owner, then
    renamed over it: a reader never sees half of it); a file with several links, or in a folder this process cannot
    create files in, is rewritten in place (every link then sees the new text), with Ctrl-C and SIGTERM held until
    the write is complete.
    """
    import signal
    import threading

    path = Path(path)
    st = os.stat(path)
    if st.st_nlink == 1 and os.access(path.parent, os.W_OK | os.X_OK):
        return atomic_write_chunks(path, (data,), like=st)
    held = threading.current_thread() is threading.main_thread()
    signals = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, signals) if held else None
    try:
        with open(path, "r+b") as fh:
            fh.write(data)
            fh.truncate()
            fh.flush()
            os.fsync(fh.fileno())
    finally:
        if held:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: Path, text: str) -> Path:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj: Any) -> Any:
    """Numpy scalars/arrays and nested containers → plain JSON types."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


class NonFiniteError(SuvMjError, ValueError):
    """A result holds a number that is not finite (NaN, ±infinity): it is never printed or written as a result."""


def _finite_or_refuse(obj: Any, where: str) -> None:
    """Raise :class:`NonFiniteError` naming the first key path of ``obj`` (plain JSON types) that is not finite."""
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise NonFiniteError(f"{where or 'the result'}: the result is {obj} (not a finite number); it is not "
                                 "printed or saved: check the inputs that lead to it (a zero or huge value, a "
                                 "direction, a frequency)")
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _finite_or_refuse(v, f"{where}.{k}" if where else str(k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            _finite_or_refuse(v, f"{where}[{i}]")


def json_text(obj: Any, *, indent: int | None = None) -> str:
    """``obj`` as JSON text: the one JSON writer of the CLI's ``--json`` and of every run folder's JSON file.

    Numpy values are converted (:func:`to_jsonable`); a number that is not finite is refused with
    :class:`NonFiniteError` naming its key path (``points[0].level_db``), so neither NaN nor ±Infinity, which
    are not JSON, is ever printed or written.
    """
    plain = to_jsonable(obj)
    _finite_or_refuse(plain, "")
    return json.dumps(plain, indent=indent, sort_keys=False, allow_nan=False)


def atomic_write_json(path: Path, obj: Any) -> Path:
    """:func:`atomic_write_text` of ``obj`` as indented JSON (:func:`json_text`: numpy converted, finite only)."""
    return atomic_write_text(path, json_text(obj, indent=2) + "\n")


@contextlib.contextmanager
def keep_interrupts():
    """Within this block a Ctrl-C (SIGINT) is a :class:`KeyboardInterrupt`, whatever a library makes of it.

    Some libraries (pyuff's writers) catch every exception and raise their own ``Exception`` instead, so an
    interrupt would end in a traceback. The handler notes the signal before raising, and any exception that
    leaves the block after one is raised as ``KeyboardInterrupt``. Outside the main thread the block does nothing.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    seen: list[int] = []

    def on_sigint(signum, frame):
        seen.append(signum)
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGINT, on_sigint)
    try:
        yield
    except BaseException:
        if seen:
            raise KeyboardInterrupt from None
        raise
    finally:
        signal.signal(signal.SIGINT, old)


def check_input_file(path: Path, label: str, error: type[Exception], limit: int = MAX_INPUT_BYTES) -> int:
    """Refuse, before a byte is read, an input that is missing, not a regular file or over ``limit`` bytes.

    A device (``/dev/zero``), a FIFO or a folder is refused, so an endless input can neither grow the process nor
    block it. Returns the file's size; the error's one line starts with ``label``.
    """
    import stat

    label = printable(label)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{label}: no such file") from None
    except (OSError, ValueError) as exc:
        raise error(f"{label}: cannot read ({exc.__class__.__name__})") from None
    if not stat.S_ISREG(st.st_mode):
        what = "a folder" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode) else "not a regular file"
        raise error(f"{label}: is {what}; give a regular file")
    if st.st_size > limit:
        raise error(f"{label}: {st.st_size} bytes, larger than the {limit} bytes an input file may have")
    return st.st_size


def read_text(path: Path, label: str, error: type[Exception], limit: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of an input file (a leading byte-order mark dropped), or ``error`` with one line:
    "<label>: no such file" / "cannot read".

    Only a regular file of at most ``limit`` bytes (:data:`MAX_INPUT_BYTES`) is read (:func:`check_input_file`).
    A leading byte-order mark (a spreadsheet's or an editor's "UTF-8 with BOM") is the encoding's, not the text's:
    every input parsed is read without it (a file rewritten in place keeps its bytes: :mod:`suv_mj.model.designs`).
    """
    check_input_file(path, label, error, limit)
    label = printable(label)
    try:
        with open(path, "rb") as fh:  # the size may have changed since stat: read one byte past the cap at most
            data = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"{label}: cannot read ({exc.__class__.__name__})") from None
    if len(data) > limit:
        raise error(f"{label}: larger than the {limit} bytes an input file may have")
    try:  # a byte-order mark (a spreadsheet's CSV, Notepad's TOML) is an encoding mark, not a first character
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise error(f"{label}: cannot read (not UTF-8 text)") from None


def printable(text: str) -> str:
    """``text`` on one printable line: undecodable bytes of a file name (surrogate escapes) and control
    characters (a newline in a name) are shown as ``\\xNN``, so a message naming it stays one line."""
    text = str(text).encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    return "".join(c if c.isprintable() or c == " " else f"\\x{ord(c):02x}" if ord(c) < 256 else f"\\u{ord(c):04x}"
                   for c in text)


# ------------------------------------------------------------------------------------------ output paths
class OutputPathError(SuvMjError, ValueError):
    """An output path that must not or cannot be written; the message is one line naming the option."""


_SYSTEM_ROOTS = ("/proc", "/sys", "/dev")
_MAX_NAME = 230  # file systems allow 255 bytes; the hidden temporary name beside it needs the rest


def protected_roots() -> dict[str, Path]:
    """What no command writes into unless that is its documented job: the package source, and, in a checkout,
    ``models/``, ``reports/``, ``tests/``, ``scripts/``, ``docs/`` and the files beside them (README.md, ...);
    a ``.git`` folder anywhere is refused as well."""
    pkg = Path(__file__).resolve().parents[1]
    roots = {"the package source": pkg}
    root = pkg.parent
    if (root / "pyproject.toml").is_file():
        roots.update({"models/": root / "models", "reports/": root / "reports", "tests/": root / "tests",
                      "scripts/": root / "scripts", "docs/": root / "docs"})
        roots.update({f"the checkout's {p.name}": p for p in root.iterdir() if p.is_file()})  # README.md, ...
    return roots


def _inside(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


def check_output_path(path: str | Path, option: str = "--out", kind: str = "dir", *, force: bool = False,
                      allow: tuple[str | Path, ...] = (), can_force: bool = True) -> Path:
    """Refuse, before any work starts, an output the command must not or cannot write; return it as a Path.

    Parameters
    ----------
    path : str or Path
        The output: a folder to be created (``kind="dir"``; an existing empty folder is accepted) or a file
        (``kind="file"``).
    option : str
        The option that gave it, named in the message (``--out``).
    kind : {"dir", "file"}
        What will be written there.
    force : bool
        ``kind="file"`` only: an existing regular file may be replaced (never a symlink or a device).
    allow : tuple of str or Path
        Protected folders this command may write into because that is its documented job and it was asked.
    can_force : bool
        ``kind="file"``: whether the command has ``--force`` (the message for an existing file offers it).

    Raises
    ------
    OutputPathError
        One line naming ``option``: an existing file or non-empty folder, a symlink, a non-regular file, a path
        inside the package source, ``.git``, ``models/`` or ``reports/``, a system file system, a name that is
        too long or not UTF-8, a file used as a folder, or a parent that cannot be written.
    """
    import stat

    raw = str(path)
    shown = printable(raw)
    where = f"{option} {shown}"
    if not raw.strip():
        raise OutputPathError(f"{option}: empty path")
    try:
        raw.encode("utf-8")
    except UnicodeEncodeError:
        raise OutputPathError(f"{where}: the name is not valid UTF-8; choose another name") from None
    path = Path(raw)
    for part in path.parts:
        if len(os.fsencode(part)) > _MAX_NAME:
            raise OutputPathError(f"{where[:80]}...: a name longer than {_MAX_NAME} bytes; choose a shorter one")
    if len(os.fsencode(raw)) > 4000:
        raise OutputPathError(f"{option}: a path longer than 4000 bytes; choose a shorter one")
    if ".git" in path.parts:
        raise OutputPathError(f"{where}: inside a .git folder; choose another place")
    try:
        resolved = path.resolve(strict=False)
    except (OSError, RuntimeError) as exc:  # a symlink loop
        raise OutputPathError(f"{where}: cannot be resolved ({exc.__class__.__name__})") from None
    for sys_root in _SYSTEM_ROOTS:
        if _inside(resolved, Path(sys_root)):
            raise OutputPathError(f"{where}: inside {sys_root}, a system file system; choose another place")
    allowed = [Path(a).resolve(strict=False) for a in allow]
    for what, root in protected_roots().items():
        if _inside(resolved, root) and not any(_inside(resolved, a) for a in allowed):
            raise OutputPathError(f"{where}: inside {what} ({root}), which this command does not write; "
                                  "choose another place")
    if os.path.islink(path):
        raise OutputPathError(f"{where}: is a symbolic link; give a new path (its target is never replaced)")
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        st = None  # a file used as a parent folder: named below
    except OSError as exc:
        raise OutputPathError(f"{where}: cannot be used ({exc.strerror or exc.__class__.__name__})") from None
    if st is not None:
        if kind == "dir":
            if not stat.S_ISDIR(st.st_mode):
                raise OutputPathError(f"{where}: exists and is not a folder; choose a new folder")
            try:
                empty = not any(Path(path).iterdir())
            except OSError as exc:
                raise OutputPathError(f"{where}: cannot be read ({exc.strerror or exc.__class__.__name__})") from None
            if not empty:
                raise OutputPathError(f"{where}: exists and is not empty; choose a new folder")
        else:
            if stat.S_ISDIR(st.st_mode):
                raise OutputPathError(f"{where}: is a folder; give a file name")
            if not stat.S_ISREG(st.st_mode):
                raise OutputPathError(f"{where}: exists and is not a regular file; it is never replaced")
            if not force:
                raise OutputPathError(f"{where}: exists; " + ("add --force to replace it, or choose a new name"
                                                              if can_force else "choose a new name (an existing file "
                                                              "is never overwritten)"))
    # The nearest existing ancestor must be a folder this process can create files in.
    parent = Path(os.path.abspath(path)).parent
    while True:
        try:
            pst = os.stat(parent)
            break
        except FileNotFoundError:
            parent = parent.parent
        except NotADirectoryError:
            parent = parent.parent
        except OSError as exc:
            raise OutputPathError(f"{where}: cannot be used ({exc.strerror or exc.__class__.__name__})") from None
    if not stat.S_ISDIR(pst.st_mode):
        raise OutputPathError(f"{where}: {printable(str(parent))} is a file, not a folder")
    try:  # os.access says yes to root on a read-only file system: try it
        probe = tempfile.mkdtemp(prefix=".suv-mj-probe.", dir=parent)
        os.rmdir(probe)
    except OSError as exc:
        raise OutputPathError(f"{where}: cannot write in {printable(str(parent))} "
                              f"({exc.strerror or exc.__class__.__name__})") from None
    return path


def csv_lines(table, digits: int) -> str:
    """The rows of a 2-D numeric ``table`` as CSV lines (no header, no final newline), each number printed as
    ``format(x, f".{digits}g")`` prints it; one %-format a row, several times faster than a format per number."""
    import numpy as np

    table = np.asarray(table)
    row = ",".join([f"%.{digits}g"] * table.shape[1])
    return "\n".join(row % tuple(r) for r in table.tolist())


def csv_text(rows: Sequence[dict]) -> str:
    """Rows (dicts with the same keys) as CSV text, floats with 9 significant digits."""
    if not rows:
        return ""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()
