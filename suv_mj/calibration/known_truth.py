"""Known-truth tests of the update: a model perturbed by known factors, tested, and the unperturbed model updated.

Two kinds of test of the perturbed model ("the truth"):

- :func:`hammer_truth`: the virtual hammer (:func:`suv_mj.lab.hammer.hammer_test`: MuJoCo's time domain, H1 FRFs
  with measurement noise), its FRFs written to UFF and read back as a test would be (the EMA path first);
- :func:`synthetic_truth`: the truth's own modes (the damped poles |λ|/2π and complex shapes at the seat and the
  measurement points, z), each frequency scattered by a stated relative noise and given that noise as its
  uncertainty: the fit's statistics alone, without the identification.

:func:`recover` updates the unperturbed model against either and returns what came back beside the truth: the
ratios, their 95 % intervals, the labels. ``scripts/update_truth.py`` runs them over seeds and vehicles (the
coverage demonstration: the truth inside the reported 95 % interval).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

__all__ = ["Recovery", "hammer_truth", "recover", "synthetic_truth", "truth_model"]


def truth_model(model, factors: Mapping[str, float]):
    """``model`` with each of ``factors`` applied as ``--scale`` applies it."""
    from ..model import Override

    return model.with_overrides([Override("scale", k, f) for k, f in factors.items()])


def hammer_truth(model, factors: Mapping[str, float], *, noise: float, seed: int, hits: int | None = None,
                 duration_s: float = 8.0):
    """The test (:class:`~suv_mj.calibration.measured_modes.ModalTest`, kind ``frfs``) of a virtual hammer test at the
    driver seat of the truth, read through UFF against ``model``; ``hits`` default 1 without noise, else 4."""
    from ..analyses import modeid
    from ..analyses.points import seat_point
    from ..dynamics import linear
    from ..dynamics.assembly import assemble
    from ..lab import hammer, uff
    from .read import read_test

    truth = truth_model(model, factors)
    hits = (1 if noise == 0 else 4) if hits is None else hits
    run = hammer.hammer_test(truth, seat_point(truth), hammer.HammerSettings(hits=hits, noise=noise, seed=seed,
                                                                             duration_s=duration_s))
    with tempfile.TemporaryDirectory() as tmp:
        path = uff.write(Path(tmp) / "truth.uff", run.uff_sets())
        sys_ = assemble(model)
        md = linear.modes(sys_)
        return read_test(path, model, sys_, md, modeid.identify(model, sys_, md), label="the truth's hammer test")


def synthetic_truth(model, factors: Mapping[str, float], *, noise: float, seed: int, max_hz: float | None = None):
    """The truth's own damped modes at the measurement points and the seat (z), each frequency times (1 + noise ε),
    ε standard normal, and ``noise`` its stated uncertainty; modes up to ``max_hz``."""
    from ..dynamics import linear
    from ..dynamics.assembly import assemble
    from ..dynamics.kinematics import point_jacobian
    from .measured_modes import ModalTest, TestMode

    truth = truth_model(model, factors)
    sys_ = assemble(truth)
    md = linear.modes(sys_)
    points = [(b, p) for b, body in truth.bodies.items() for p in body.measurement_points]
    points.append((truth.seat.body, truth.seat.point))
    rows = np.array([point_jacobian(truth, b, p)[2] for b, p in points])  # z at every point
    zeta = np.clip(md.damping_ratio, 0.0, 0.999999)
    pole = md.damped_frequency_hz / np.sqrt(1 - zeta**2)
    rng = np.random.default_rng(seed)
    modes = []
    for k in np.argsort(pole):
        if max_hz is not None and pole[k] > max_hz:
            continue
        f = float(pole[k] * (1 + noise * rng.standard_normal()))
        modes.append(TestMode(f"mode at {f:.3f} Hz", f, float(md.damping_ratio[k]), rows @ md.damped_shapes[:, k],
                              frequency_sigma=max(noise, 1e-6)))
    channels = tuple((i, 3) for i in range(len(points)))
    return ModalTest("the truth's modes", "modes", tuple(modes), channels, rows, frequency_tolerance=max(noise, 1e-4),
                     digest=f"synthetic-{seed}-{noise}")


@dataclass(frozen=True)
class Recovery:
    """What an update recovered: per variable ``truth`` (factor), ``ratio``, ``interval`` (95 %, ratios) and
    ``label``; ``inside`` whether each truth lies in its interval; ``explained`` the verdict."""

    keys: tuple
    truth: np.ndarray
    ratio: np.ndarray
    interval: np.ndarray
    labels: tuple
    explained: bool

    @property
    def error(self) -> np.ndarray:
        """Relative error of each recovered ratio."""
        return self.ratio / self.truth - 1.0

    @property
    def inside(self) -> np.ndarray:
        return (self.interval[:, 0] <= self.truth) & (self.truth <= self.interval[:, 1])

    def to_dict(self) -> dict:
        return {"keys": list(self.keys), "truth": self.truth.tolist(), "ratio": self.ratio.tolist(),
                "interval": self.interval.tolist(), "labels": list(self.labels), "explained": self.explained}


def recover(model, test, factors: Mapping[str, float], variables=None, *, settings=None) -> Recovery:
    """Update ``model`` against ``test`` with ``variables`` (``--vars`` specs; default the keys of ``factors``,
    default bounds) and set what came back beside ``factors`` (a variable the truth does not change: factor 1)."""
    from ..dynamics.assembly import assemble
    from ..dynamics.parametric import ParametricSystem
    from . import update as up

    specs = list(variables) if variables is not None else list(factors)
    space = up.variables(ParametricSystem.build(model, assemble(model)), specs)
    res = up.update(model, test, space, settings=settings, predict=False)
    f = res.fit
    truth = np.array([factors.get(k, 1.0) for k in f.keys])
    return Recovery(f.keys, truth, f.ratios.copy(), f.interval, f.labels, bool(res.verdict.explained))
