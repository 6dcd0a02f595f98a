"""Designs in MuJoCo's time domain in batches (studies/time_kernel.py): the batched rollouts give each design's
frequency-domain level (superposition, a steady engine), the kernel survives pickling (worker processes, Dask), and a
study runs on it."""

import pickle
from pathlib import Path

import numpy as np
import pytest

from suv_mj.analyses.context import AnalysisContext
from suv_mj.model import loads
from suv_mj.studies.objectives import Objective
from suv_mj.studies.time_kernel import time_kernel

ROOT = Path(__file__).resolve().parent.parent
COMPACT = ROOT / "models" / "examples" / "compact_3cyl_engine.toml"


@pytest.fixture(scope="module")
def steady():
    text = COMPACT.read_text()
    start = text.index("[excitation.speed]")
    m = loads(text[:start] + text[text.index("\n[", start + 1) + 1:], "steady", folder=COMPACT.parent)
    return m, AnalysisContext(m)


def test_batched_rollouts_give_each_designs_levels_and_the_kernel_pickles(steady):
    m, ctx = steady
    ps = ctx.parametric
    keys = ["powertrain.torque_rod.stiffness", "cooling_module.mass", "joints.b_pillar.rx.damping"]
    X = np.array([[ps.present[k] * f for k in keys] for f in (0.6, 1.0, 1.4)])
    for quantity in (None, Objective("order", 1.0), Objective("weighted")):
        kernel = time_kernel(m, ps, keys, quantity=quantity, context=ctx, threads=2)
        td, _ = pickle.loads(pickle.dumps(kernel))(X)
        if quantity is None:
            fd = ps.seat_levels(keys, X)
        else:
            fd = quantity.evaluate(m, ps.base, ps.stacked_system(keys, X),
                                   m.structure.point_jacobian(m.seat.body, m.seat.point))[0]
        np.testing.assert_allclose(td, fd, atol=0.05)  # the main order, order 1, a_v: within 0.05 dB


def test_a_time_domain_study_runs_on_the_batched_kernel(steady):
    from suv_mj.studies import parametric

    m, ctx = steady
    fd = parametric.run(m, points=2, ps=ctx.parametric, progress=False)
    td = parametric.run(m, points=2, ps=ctx.parametric, progress=False, time_domain=True)
    np.testing.assert_allclose(td.span_db, fd.span_db, atol=0.05)
