"""The vehicle as data: the model file (TOML with units and provenance) loaded into an immutable SI `Model`.

The loader lives in :mod:`~suv_mj.model.file`, the structure it builds (bodies, coordinates, the kinematic tree of
joints, the drive) in :mod:`~suv_mj.model.structure`; this package exports their public names, so
``from suv_mj.model import load`` is the one import a user needs.
"""

from .file import *  # noqa: F401,F403
from .file import __all__ as _file_all
from .file import CONNECTOR_KINDS, INTEGRATORS, toml_dumps  # noqa: F401
from .structure import AXES, GROUND, Structure  # noqa: F401

__all__ = [*_file_all, "AXES", "CONNECTOR_KINDS", "GROUND", "INTEGRATORS", "Structure", "toml_dumps"]

