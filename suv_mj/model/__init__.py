"""The vehicle as data: the model file (TOML with units and provenance) loaded into an immutable SI `Model`.

The loader lives in :mod:`~suv_mj.model.file`; this package exports its public names, so ``from suv_mj.model.file import
load`` is the one import a user needs.
"""

from .file import *  # noqa: F401,F403
from .file import __all__ as _file_all
from .file import CONNECTOR_KINDS, GROUND, INTEGRATORS, toml_dumps  # noqa: F401

__all__ = [*_file_all, "CONNECTOR_KINDS", "GROUND", "INTEGRATORS", "toml_dumps"]
