"""The design space of the studies: the design variables, their present values and bounds, and reference designs.

The variables and their bounds (ratios to present) are the model file's ``[design.variables]``
(:attr:`suv_mj.model.Model.design`; the paper's file declares Table 4's eight, 80–120 % for a mass and 50–200 % for a
stiffness, erratum 4); ``--vars KEY[:LO:HI]`` chooses others. A file without ``[design.variables]`` gives no default:
the studies that need variables are refused and ask for ``--vars``. Values are SI (kg, N/m); ratios are to the
present design. A :class:`ReferenceDesign` (the paper's optimum on the paper's vehicle, handed down by the command
line) is set beside the optimum as ratios to present.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from ..dynamics import linear
from ..analyses import modeid
from ..model import Model, ModelError
from ..dynamics.parametric import ParametricSystem

__all__ = [
    "DEFAULT_MASS_RATIOS",
    "DEFAULT_RATIOS",
    "PARAMETRIC_RANGE",
    "DesignSpace",
    "NamedModes",
    "ReferenceDesign",
    "named_modes",
]

#: ``--vars KEY`` without bounds, for a key the model file does not declare: a mass 80–120 % of present, any other
#: variable 50–200 % (the paper's Table 4 box, erratum 4, kept as the default of any vehicle).
DEFAULT_MASS_RATIOS = (0.8, 1.2)
DEFAULT_RATIOS = (0.5, 2.0)
PARAMETRIC_RANGE = (0.5, 1.5)  #: the span of the one-at-a-time study (Fig. 19)
#: What a design space from the model file's ``[design.variables]`` is called in the studies' lines.
DECLARED_LABEL = "the model's design box"
VARS_LABEL = "the --vars box"


@dataclass(frozen=True)
class ReferenceDesign:
    """A design set beside the optimum: ratios to the present values by key (a key it does not give stays at 1).

    ``name`` keys it in the results (``<name>_optimum`` in the JSON, its design ``<name>``) and names it in the
    lines (``the <name>'s optimum (<source>)``); the paper's optimum is ``name="paper"``, ``source="Table 4
    ratios"`` (:func:`suv_mj.paper.vehicle.paper_optimum`).
    """

    name: str
    source: str
    ratios: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def title(self) -> str:
        """Its column header: ``paper optimum``."""
        return f"{self.name} optimum"

    @property
    def short(self) -> str:
        """``the paper's optimum``."""
        return f"the {self.name}'s optimum"

    @property
    def label(self) -> str:
        """``the paper's optimum (Table 4 ratios)``."""
        return f"{self.short} ({self.source})"


@dataclass(frozen=True, eq=False)
class DesignSpace:
    """Design variables ``keys`` with present SI values and bounds as ratios to present.

    Attributes
    ----------
    keys : tuple of str
        Override keys (dotted model-file keys), default the model file's ``[design.variables]``.
    present : (p,) array
        Present values, SI (kg, N/m).
    lower, upper : (p,) arrays
        Bounds as ratios to present.
    label : str
        What the studies call the box (``the model's design box``, ``the --vars box``; ``Table 4's box`` for the
        paper's declared variables, :func:`suv_mj.paper.vehicle.design_space`).
    """

    keys: tuple[str, ...]
    present: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    label: str = VARS_LABEL

    @classmethod
    def declared(cls, ps: ParametricSystem, label: str = DECLARED_LABEL, *, study: str = "the studies") -> "DesignSpace":
        """The model file's design variables (``[design.variables]``) with their declared bounds.

        Raises
        ------
        StudyError
            The model declares none (one line naming ``study`` and how to give them).
        """
        from . import StudyError

        design = ps.model.design
        if not design:
            raise StudyError(f"{study}: {ps.model.source} declares no design variables ([design.variables]); give "
                             "--vars KEY[:LO:HI] (any mass, stiffness or damping) or declare them in the model file")
        keys = tuple(d.key for d in design)
        return cls(keys, np.array([ps.present[k] for k in keys]), np.array([d.lower for d in design]),
                   np.array([d.upper for d in design]), label)

    @classmethod
    def from_specs(cls, ps: ParametricSystem, specs: Sequence[str], *, option: str = "--vars") -> "DesignSpace":
        """The space of ``--vars KEY[:LO:HI]`` options: any mass, stiffness or damping of ``ps`` (``option``: how
        the messages name the option, ``--setup`` for ``update``'s).

        LO, HI are ratios to present; without them the model file's bounds of a declared variable, else 0.8–1.2 for
        a mass and 0.5–2 otherwise (:data:`DEFAULT_MASS_RATIOS`, :data:`DEFAULT_RATIOS`).

        Raises
        ------
        ModelError
            One line naming the option: an unknown key, malformed or empty bounds, a key given twice.
        """
        declared = {ps.model.canonical_key(d.key): (d.lower, d.upper) for d in ps.model.design}
        keys, lo, hi = [], [], []
        for text in specs:
            key, *bounds = [t.strip() for t in text.split(":")]
            if key not in ps.present:
                near = [k for k in ps.keys if key.split(".")[0] in k][:6] or list(ps.keys)[:6]
                raise ModelError(f"{option} {text}: {key!r} is not a mass, stiffness or damping of the model "
                                 f"(e.g. {', '.join(near)})")
            same = next((k for k in keys if Model.canonical_key(k) == Model.canonical_key(key)), None)
            if same is not None:  # an alias is the same parameter (schema 1's joint keys)
                raise ModelError(f"{option} {text}: {key} is given twice" if same == key else
                                 f"{option} {text}: the same parameter as {option} {same} ({Model.canonical_key(key)})")
            if bounds and len(bounds) != 2:
                raise ModelError(f"{option} {text}: expected KEY or KEY:LO:HI (ratios to present)")
            if bounds:
                try:
                    a, b = float(bounds[0]), float(bounds[1])
                except ValueError:
                    raise ModelError(f"{option} {text}: LO and HI must be numbers (ratios to present)") from None
            else:
                a, b = declared.get(ps.model.canonical_key(key),
                                    DEFAULT_MASS_RATIOS if key.endswith(".mass") else DEFAULT_RATIOS)
            if not (np.isfinite(a) and np.isfinite(b) and 0 < a < b):
                raise ModelError(f"{option} {text}: need 0 < LO < HI (ratios to present)")
            if ps.present[key] <= 0:
                raise ModelError(f"{option} {text}: its present value is 0, so ratios to it cannot vary it")
            keys.append(key)
            lo.append(a)
            hi.append(b)
        return cls(tuple(keys), np.array([ps.present[k] for k in keys]), np.array(lo), np.array(hi))

    def values(self, ratios) -> np.ndarray:
        """Ratios to present (n×p or p) → SI values."""
        return np.asarray(ratios, dtype=float) * self.present

    def ratios(self, values) -> np.ndarray:
        return np.asarray(values, dtype=float) / self.present

    def level_ratios(self, codes) -> np.ndarray:
        """Three-level codes 0/1/2 (n×p) → ratios lower / present (1) / upper (the box's three levels)."""
        codes = np.asarray(codes, dtype=int)
        table = np.stack([self.lower, np.ones_like(self.lower), self.upper])  # (3, p)
        return table[codes, np.arange(codes.shape[1])]

    def reference_ratios(self, reference: ReferenceDesign) -> np.ndarray:
        """``reference``'s ratios to present in ``keys`` order; a key it does not give stays at present (1)."""
        ratios = {Model.canonical_key(k): r for k, r in reference.ratios.items()}
        return np.array([ratios.get(Model.canonical_key(k), 1.0) for k in self.keys])

    def as_dict(self, values) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.keys, np.asarray(values, dtype=float))}


@dataclass(frozen=True)
class NamedModes:
    """Undamped natural frequencies (Hz, eq. 26) and damping ratios of one design, by mode id."""

    frequency_hz: Mapping[str, float]
    damping_ratio: Mapping[str, float]


def named_modes(
    ps: ParametricSystem,
    values: Mapping[str, float] | None = None,
    previous: tuple[np.ndarray, tuple[str, ...]] | None = None,
) -> tuple[NamedModes, tuple]:
    """Modes of the design ``values`` (SI by key) from the fast path, named by :func:`suv_mj.analyses.modeid.identify`.

    Returns the named modes and ``(shapes, ids)`` to pass as ``previous`` to the next design of a sweep.
    """
    values = dict(values or {})
    sys_ = ps.system(values)
    md = linear.modes(sys_)
    variant = ps.model.with_params(values)
    ids = modeid.identify(variant, sys_, md, previous=previous)
    order = np.argsort(md.frequency_hz)
    nm = NamedModes(
        {ids[i]: float(md.frequency_hz[i]) for i in order}, {ids[i]: float(md.damping_ratio[i]) for i in order}
    )
    return nm, (md.shapes, ids)
