"""The vehicle as data: the model file (TOML with units and provenance) loaded into an immutable SI `Model`.

The loader is split by job: :mod:`~suv_mj.model.schema` (every leaf's descriptor), :mod:`~suv_mj.model.units`
(units and number checks), :mod:`~suv_mj.model.file` (reading the file), :mod:`~suv_mj.model.geometry` (the
structure, places and lines of action, checked once per geometry), :mod:`~suv_mj.model.parts` and
:mod:`~suv_mj.model.checks` (the parts and their value checks), :mod:`~suv_mj.model.model` (the model and its
variants), :mod:`~suv_mj.model.params` (typed parameters and the sets of values that make variants) and
:mod:`~suv_mj.model.toml_writer`. This package exports their public names, so ``from suv_mj.model import load``
is the one import a user needs.
"""

from .checks import MAX_TIME_STEPS, PART_FREQUENCY_BAND, part_frequencies
from .errors import ModelError
from .file import DEFAULT_MODEL_PATH, load, loads
from .geometry import MEASUREMENT_BOX_MARGIN, SEAT_BOX_MARGIN, Geometry
from .model import Model
from .params import Override, Param, ParamSet, parse_override
from .parts import Body, Connector, DesignVariable, Excitation, Hinge, Joint, ModeHint, NamedDesign, Seat, Solver
from .schema import CONNECTOR_KINDS, DECISION_KEYS, INTEGRATORS, SCHEMA
from .structure import AXES, GROUND, Structure
from .toml_writer import dumps, toml_dumps

__all__ = ["AXES", "Body", "CONNECTOR_KINDS", "Connector", "DECISION_KEYS", "DEFAULT_MODEL_PATH", "DesignVariable",
           "Excitation", "GROUND", "Geometry", "Hinge", "INTEGRATORS", "Joint", "MAX_TIME_STEPS", "MEASUREMENT_BOX_MARGIN", "ModeHint", "Model",
           "ModelError", "NamedDesign", "Override", "PART_FREQUENCY_BAND", "Param", "ParamSet", "SCHEMA",
           "SEAT_BOX_MARGIN", "Seat", "Solver", "Structure", "dumps", "load", "loads", "parse_override",
           "part_frequencies", "toml_dumps"]
