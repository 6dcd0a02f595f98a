"""What a study or a what-if minimises or reports (``--objective``): the seat level (the default: the main order's
vertical level, ``seat_level_db``), the level of one engine order, or the ISO 2631-1 weighted r.m.s. at the seat in
three axes (the vibration total value a_v with the comfort factors, as a level).

Each is computed on the fast path for a stack of designs at once, by superposition of the orders
(:meth:`suv_mj.dynamics.orders.OrderDrive.response`): an order's level is 20·log10(|â|/√2 / reference) of the
objective's response (the seat's vertical, or a ``--point``'s direction); the weighted r.m.s. is
a_v = √(Σ_axes k² Σ_k |W(f_k)·â_k|²/2) over the seat's x, y and z (:func:`suv_mj.analyses.idle_axes.weighted_rms_estimate`),
its level 20·log10(a_v / reference). In the time domain the same quantities come from the three-axis run's orders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import ModelError

__all__ = ["OBJECTIVES", "Objective", "objective_change", "parse_objective"]

#: The objectives ``--objective`` takes (an order as ``order:K``).
OBJECTIVES = ("seat", "order:K", "weighted-rms")


@dataclass(frozen=True)
class Objective:
    """``kind`` ``"order"`` (engine order ``order`` of the objective's response) or ``"weighted"`` (the seat's
    vibration total value, ``factors``); the seat level itself is no Objective (None)."""

    kind: str
    order: float | None = None
    factors: tuple[float, float, float] = (1.0, 1.0, 1.0)

    @property
    def label(self) -> str:
        """How lines and figures name it: ``order 4 at the seat``, ``ISO 2631-1 a_v at the seat``."""
        if self.kind == "order":
            return f"order {self.order:g} at the seat"
        return "ISO 2631-1 a_v at the seat"

    @property
    def key(self) -> str:
        """Its JSON key: ``order_level_db`` or ``weighted_rms_db``."""
        return "order_level_db" if self.kind == "order" else "weighted_rms_db"

    def to_dict(self) -> dict:
        return {"objective": self.kind, "label": self.label, **({"order": self.order} if self.order else {}),
                **({"factors": list(self.factors)} if self.kind == "weighted" else {})}

    def evaluate(self, model, base, stacked, seat_rows) -> tuple[np.ndarray, np.ndarray]:
        """(levels dB (D,), amplitudes (D,) complex) of the designs of the ``stacked`` system (its base ``base``):
        the order's complex amplitude at the objective's response, or a_v·√2 for the weighted r.m.s. (an r.m.s.
        given as the peak of its level)."""
        from ..dynamics.orders import order_drive
        from ..dynamics.spectrum import level_db

        ref = model.seat.level_reference
        if self.kind == "order":
            amp = order_drive(model, base, orders=[self.order]).response(stacked)[..., 0, 0]
            return level_db(amp, ref), np.asarray(amp, dtype=complex)
        from ..analyses.idle_axes import weighted_rms_estimate

        d = order_drive(model, base)
        amp = d.response(stacked, outputs=seat_rows)  # (D, K, 3)
        f = np.asarray(d.frequency_hz, dtype=float)
        aw = np.stack([weighted_rms_estimate(f, a) for a in np.reshape(amp, (-1, *amp.shape[-2:]))])
        av = np.sqrt(np.sum((np.asarray(self.factors) * aw) ** 2, axis=-1)).reshape(amp.shape[:-2])
        return 20 * np.log10(av / ref), (av * math.sqrt(2)).astype(complex)


def parse_objective(text: str | None, model, *, option: str = "--objective") -> Objective | None:
    """``--objective`` as given (None or ``seat``: the seat level, returned as None), checked against ``model``: an
    order must be one its excitation drives.

    Raises
    ------
    ModelError
        One line naming the option.
    """
    if text is None or text == "seat":
        return None
    if text == "weighted-rms":
        return Objective("weighted")
    if text.startswith("order:"):
        try:
            order = float(text.partition(":")[2])
        except ValueError:
            order = math.nan
        ex = model.excitation
        driven = {float(ex.order)} if not ex.has_orders else (
            {c.order for c in ex.components} | (set(np.arange(1, int(round(2 * ex.max_order)) + 1) / 2.0)
                                               if ex.engine is not None else set()))
        if not math.isfinite(order) or not any(abs(order - o) < 1e-9 for o in driven):
            raise ModelError(f"{option} {text}: order {text.partition(':')[2]!r} is not an order the excitation drives "
                             f"({', '.join(f'{o:g}' for o in sorted(driven))})")
        return Objective("order", order)
    raise ModelError(f"{option} {text}: expected seat, order:K (an engine order) or weighted-rms")


def objective_change(base, variant, quantity: Objective, *, context=None) -> dict:
    """``{"objective": {...}}``: ``quantity`` at the present design (``base``) and the ``variant`` (frequency domain),
    and its change (dB), for ``whatif --objective``; the variant built by the one variant rule."""
    from ..dynamics.context import ModelContext

    ctx = ModelContext(base) if context is None else context
    rows = base.structure.point_jacobian(base.seat.body, base.seat.point)
    b = float(np.asarray(quantity.evaluate(base, ctx.system, ctx.system, rows)[0]))
    vctx = ctx.variant(variant)
    v = float(np.asarray(quantity.evaluate(vctx.model, vctx.system, vctx.system, rows)[0]))
    return {"objective": {**quantity.to_dict(), "baseline_db": b, "variant_db": v, "delta_db": v - b,
                          "domain": "frequency"}}
