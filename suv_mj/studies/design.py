"""The design space of the paper's sec. 5: the eight variables, their present values and Table 4's bounds.

Values are SI (kg, N/m); ratios are to the present design. Table 4's "present" column disagrees with Table 2
(erratum 3), so the box and the paper's optimum are applied as ratios to the model's present values;
the bounds are 80–120 % for masses and 50–200 % for stiffnesses (erratum 4).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..dynamics import linear
from ..analyses import modeid
from ..model import DESIGN_VARIABLES, Model, ModelError, Override
from ..paper.tables import TABLE4_RATIOS
from ..dynamics.parametric import ParametricSystem

__all__ = [
    "MASS_BOUNDS",
    "PARAMETRIC_RANGE",
    "STIFFNESS_BOUNDS",
    "DesignSpace",
    "NamedModes",
    "named_modes",
    "variant_model",
]

MASS_BOUNDS = (0.8, 1.2)  #: Table 4, erratum 4: masses 80–120 % of present
STIFFNESS_BOUNDS = (0.5, 2.0)  #: Table 4, erratum 4: stiffnesses 50–200 % of present
PARAMETRIC_RANGE = (0.5, 1.5)  #: the span of the one-at-a-time study (Fig. 19)


@dataclass(frozen=True, eq=False)
class DesignSpace:
    """Design variables ``keys`` with present SI values and Table 4's bounds as ratios to present.

    Attributes
    ----------
    keys : tuple of str
        Override keys (dotted model-file keys), default the eight of Table 4.
    present : (p,) array
        Present values, SI (kg, N/m).
    lower, upper : (p,) arrays
        Table 4 bounds as ratios to present (erratum 4).
    """

    keys: tuple[str, ...]
    present: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def table4(cls, ps: ParametricSystem, keys: Sequence[str] = DESIGN_VARIABLES) -> "DesignSpace":
        keys = tuple(keys)
        present = np.array([ps.present[k] for k in keys])
        lo = np.array([MASS_BOUNDS[0] if k.endswith(".mass") else STIFFNESS_BOUNDS[0] for k in keys])
        hi = np.array([MASS_BOUNDS[1] if k.endswith(".mass") else STIFFNESS_BOUNDS[1] for k in keys])
        return cls(keys, present, lo, hi)

    @classmethod
    def from_specs(cls, ps: ParametricSystem, specs: Sequence[str]) -> "DesignSpace":
        """The space of ``--vars KEY[:LO:HI]`` options: any mass, stiffness or damping of ``ps``.

        LO, HI are ratios to present (default Table 4's: 0.8–1.2 for a mass, 0.5–2 otherwise).

        Raises
        ------
        ModelError
            One line naming the option: an unknown key, malformed or empty bounds, a key given twice.
        """
        keys, lo, hi = [], [], []
        for text in specs:
            key, *bounds = [t.strip() for t in text.split(":")]
            if key not in ps.present:
                near = [k for k in ps.keys if key.split(".")[0] in k][:6] or list(ps.keys)[:6]
                raise ModelError(f"--vars {text}: {key!r} is not a mass, stiffness or damping of the model "
                                 f"(e.g. {', '.join(near)})")
            if key in keys:
                raise ModelError(f"--vars {text}: {key} is given twice")
            if bounds and len(bounds) != 2:
                raise ModelError(f"--vars {text}: expected KEY or KEY:LO:HI (ratios to present)")
            if bounds:
                try:
                    a, b = float(bounds[0]), float(bounds[1])
                except ValueError:
                    raise ModelError(f"--vars {text}: LO and HI must be numbers (ratios to present)") from None
            else:
                a, b = MASS_BOUNDS if key.endswith(".mass") else STIFFNESS_BOUNDS
            if not (np.isfinite(a) and np.isfinite(b) and 0 < a < b):
                raise ModelError(f"--vars {text}: need 0 < LO < HI (ratios to present)")
            if ps.present[key] <= 0:
                raise ModelError(f"--vars {text}: its present value is 0, so ratios to it cannot vary it")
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
        """Three-level codes 0/1/2 (n×p) → ratios lower / present (1) / upper (Table 4's three levels)."""
        codes = np.asarray(codes, dtype=int)
        table = np.stack([self.lower, np.ones_like(self.lower), self.upper])  # (3, p)
        return table[codes, np.arange(codes.shape[1])]

    def paper_optimum_ratios(self) -> np.ndarray:
        """Table 4's optimised column as ratios to its present column (erratum 3), in ``keys`` order.

        A ``--vars`` key the paper did not vary stays at present (ratio 1) in the paper's optimum.
        """
        return np.array([TABLE4_RATIOS.get(k, 1.0) for k in self.keys])

    def as_dict(self, values) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.keys, np.asarray(values, dtype=float))}


def variant_model(model: Model, values: Mapping[str, float]) -> Model:
    """The model with SI ``values`` set by key (a mass keeps its inertia in proportion, as ``--set`` does)."""
    return model.with_overrides([Override("set", k, float(v)) for k, v in values.items()])


@dataclass(frozen=True)
class NamedModes:
    """Undamped natural frequencies (Hz, eq. 26) and damping ratios of one design, by mode id (Tables 3, 5)."""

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
    variant = variant_model(ps.model, values) if values else ps.model
    ids = modeid.identify(variant, sys_, md, previous=previous)
    order = np.argsort(md.frequency_hz)
    nm = NamedModes(
        {ids[i]: float(md.frequency_hz[i]) for i in order}, {ids[i]: float(md.damping_ratio[i]) for i in order}
    )
    return nm, (md.shapes, ids)
