"""suv-mj: idle vibration of a vehicle on MuJoCo, from a model file (``suv-mj --help``; ``suv-mj models``).

The public API, each name imported on first use (``import suv_mj`` loads no numerical library)::

    import suv_mj

    model = suv_mj.load()                   # the shipped suv_idle; suv_mj.load(path, overrides) for another
    r = suv_mj.idle(model)                  # the analyses: idle, modes, frf, ods, sweep, whatif, hammer
    print(r.table()); r.to_dict(); r.plot(); r.save("runs/mine")
    suv_mj.studies.optimize.run(model)      # the design studies, one module each

Every analysis returns a frozen result with ``to_dict()``, ``table()``, ``plot(ax=None)`` and ``save(folder)``
(:class:`suv_mj.util.results.Result`) and takes the state computed earlier as ``context=``
(:class:`suv_mj.analyses.context.AnalysisContext`). Every error the package raises on purpose derives from
:class:`SuvMjError`; a bad model file or override raises :class:`ModelError`.
"""

from __future__ import annotations

from .util.errors import SuvMjError

__all__ = ["Model", "ModelError", "SuvMjError", "frf", "hammer", "idle", "load", "modes", "ods", "studies", "sweep",
           "whatif"]

#: Names served by :func:`__getattr__`: the model file's loader and types, and the studies' package.
_LAZY = {"load": "model", "Model": "model", "ModelError": "model", "studies": None}


def __getattr__(name: str):
    """``load``, ``Model``, ``ModelError`` (:mod:`suv_mj.model`) and ``studies`` (:mod:`suv_mj.studies`), on use."""
    import importlib

    if name not in _LAZY:
        raise AttributeError(f"module 'suv_mj' has no attribute {name!r}")
    module = importlib.import_module(f".{_LAZY[name] or name}", __name__)
    value = module if _LAZY[name] is None else getattr(module, name)
    globals()[name] = value  # once: later lookups find it without this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def idle(model, **kwargs):
    """The ``suv-mj idle`` pipeline: an :class:`~suv_mj.analyses.idle_run.IdleResult`.

    Parameters
    ----------
    model : Model
        The model to run (:func:`load`).
    **kwargs
        As :func:`suv_mj.analyses.idle_run.idle` (``context``, ``overrides``, ``progress``, ``references``; on the
        paper's vehicle Table 3 by default, as the command gives it). No file is written: ``.save(folder)`` writes the
        run folder ``suv-mj idle`` writes (``recorder=`` adds its recording).
    """
    from .analyses.idle_run import idle as run
    from .paper.vehicle import mode_references

    kwargs.setdefault("references", mode_references(model))
    return run(model, **kwargs)


def modes(model, *, energy: bool = False, context=None, references=None):
    """The ``suv-mj modes`` table: a :class:`~suv_mj.analyses.mode_table.ModeTable` (``energy`` adds the modal
    energy shares and contributions; ``.save(folder)`` writes the mode shapes, AutoMAC and figures; ``references``:
    columns beside the modes, by default Table 3 on the paper's vehicle and none on another)."""
    from .analyses.mode_table import mode_table
    from .paper.vehicle import mode_references

    refs = mode_references(model) if references is None else references
    return mode_table(model, energy=energy, context=context, references=refs)


def frf(model, variant=None, **kwargs):
    """The ``suv-mj frf`` curves: a :class:`~suv_mj.analyses.frf_run.FrfResult` of ``model`` (and ``variant``, a
    model with overrides, beside it); ``kwargs`` as :func:`suv_mj.analyses.frf_run.frf_run`."""
    from .analyses.frf_run import frf_run

    return frf_run(model, variant, **kwargs)


def ods(model, **kwargs):
    """The operating deflection shape at the idle frequency: an
    :class:`~suv_mj.analyses.ods.OperatingDeflection`; ``kwargs`` as :func:`suv_mj.analyses.ods.operating_deflection`."""
    from .analyses.ods import operating_deflection

    return operating_deflection(model, **kwargs)


def sweep(model, rpm=(650.0, 1100.0), points: int = 451, **kwargs):
    """The seat level against engine speed: a :class:`~suv_mj.analyses.sweep.SweepResult`; ``kwargs`` as
    :func:`suv_mj.analyses.sweep.sweep` (``variant``, ``band``, ``context``)."""
    from .analyses.sweep import sweep as run

    return run(model, rpm, points, **kwargs)


def whatif(model, overrides=(), **kwargs):
    """One what-if against ``model``: a :class:`~suv_mj.studies.whatif.WhatIf`.

    Parameters
    ----------
    model : Model
        The present design.
    overrides : sequence
        :class:`~suv_mj.model.Override` objects, or ``("set", "KEY=VALUE")`` / ``("scale", "KEY=FACTOR")`` pairs
        as the command line gives them (``("scale", "radiator.mass=1.2")``).
    **kwargs
        As :func:`suv_mj.studies.whatif.run` (``context``, ``from_rest``, ...).
    """
    from .model import Override, parse_override
    from .studies.whatif import run

    parsed = [o if isinstance(o, Override) else parse_override(*o) for o in overrides]
    return run(model, parsed, **kwargs)


def hammer(model, at: str | None = None, **settings):
    """The virtual hammer test: a :class:`~suv_mj.lab.hammer.HammerTest`.

    Parameters
    ----------
    model : Model
        The model under test.
    at : str, optional
        Where and in which direction the hammer hits, as ``--at`` gives it (``BODY:x,y,z[:DIR]``, metres);
        default the driver seat, vertical.
    **settings
        Fields of :class:`~suv_mj.lab.hammer.HammerSettings` (``hits``, ``noise``, ``seed``, ...). On the paper's
        vehicle Table 3's experiment column is set beside the modes, as the command sets it.
    """
    from .analyses.points import parse_point, seat_point
    from .lab.hammer import HammerSettings, hammer_test
    from .paper.vehicle import test_reference

    point = seat_point(model) if at is None else parse_point(at, model, option="at")
    return hammer_test(model, point, HammerSettings(**settings), reference=test_reference(model))
