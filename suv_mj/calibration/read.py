"""Read a test file, whichever kind it is: a TOML frequency table, or a UFF file of modes or of FRFs."""

from __future__ import annotations

from pathlib import Path

from .frequency_table import read_table
from .measured_modes import ModalTest, UpdateError
from .uff_modes import read_uff_test

__all__ = ["PLAUSIBLE_FACTOR", "check_against_model", "file_digest", "read_test"]

#: A test frequency further than this factor below the model's lowest mode or above its highest is not a mode of
#: this vehicle (a test of another one, or a unit slip: Hz for rad/s, kHz for Hz).
PLAUSIBLE_FACTOR = 10.0


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_test(path: str | Path, model, sys, md, ids, *, frequency_tolerance: float | None = None,
              label: str | None = None) -> ModalTest:
    """The modal test in ``path``: a ``.toml`` frequency table, else a UFF file (modes 55, or FRFs 58 identified).

    Parameters
    ----------
    path : path
        The test file.
    model, sys, md, ids
        The model before the update, its linear system, modes and mode ids (they match the test's nodes to
        bodies, give the channels' rows, the known mode ids and the EMA's pre-test guesses).
    frequency_tolerance : float, optional
        Relative one-sigma frequency uncertainty (default: the table's ``tolerance``, else 1 %).
    label : str, optional
        How messages, the result and the updated model's provenance name the file (default: the path as given).

    Raises
    ------
    UpdateError
        A missing or malformed file, an unknown mode id, a file with no usable mode (one line, naming the file).
    """
    from ..util.io import printable

    path = Path(path)
    label = printable(str(path)) if label is None else label
    if not path.is_file():
        raise UpdateError(f"{label}: no such test file" if not path.exists() else f"{label}: is not a regular file")
    if path.suffix.lower() == ".toml":
        test = read_table(path, ids, label=label)
    else:
        test = read_uff_test(path, model, sys, md, ids, label=label)
    from dataclasses import replace

    if frequency_tolerance is not None:
        test = replace(test, frequency_tolerance=float(frequency_tolerance))
    check_against_model(test, md.frequency_hz, label)
    return replace(test, digest=file_digest(path))


def check_against_model(test: ModalTest, model_hz, label: str) -> None:
    """Refuse a test the model cannot be updated against, before any work: more test modes than the model has
    modes (a test of another vehicle), or a frequency outside any plausible range for the model (more than
    :data:`PLAUSIBLE_FACTOR` below its lowest mode or above its highest, or not a finite positive number).

    Raises
    ------
    UpdateError
        One line naming the file and the mode.
    """
    import math

    lo, hi = float(min(model_hz)), float(max(model_hz))
    if len(test.modes) > len(model_hz):
        raise UpdateError(f"{label}: {len(test.modes)} test modes, more than the {len(model_hz)} the model has: a "
                          "test of another vehicle? (compare-test shows which of its modes pair with this model)")
    for t in test.modes:
        f = t.frequency_hz
        where = f"modes.{t.mode_id}" if test.kind == "frequencies" else f"mode {t.name!r}"
        if not (math.isfinite(f) and f > 0):
            raise UpdateError(f"{label}: {where}: {f!r} Hz is not a positive frequency")
        if not lo / PLAUSIBLE_FACTOR <= f <= hi * PLAUSIBLE_FACTOR:
            raise UpdateError(f"{label}: {where}: {f:.4g} Hz lies more than {PLAUSIBLE_FACTOR:g} times outside the "
                              f"model's modes ({lo:.3g}-{hi:.3g} Hz): not a mode of this vehicle (a test of another "
                              "one, or a unit slip?)")
