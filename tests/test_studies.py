"""Study machinery against closed forms and well-kept references: ANOVA of known functions, L27, the
optimiser on functions with known minima, Sobol indices of the Ishigami function, the results store."""

import multiprocessing

import numpy as np
import pytest

from suv_mj.studies import anova, arrays
from suv_mj.studies.optimize import minimize_box
from suv_mj.studies.sensitivity import sobol_indices
from suv_mj.studies.store import Store, design_hashes


# ------------------------------------------------------------------------------------------ ANOVA
G = np.array([[-1.0, 0.0, 2.0], [0.0, 3.0, 0.0], [1.0, 1.0, -2.0], [0.5, 0.0, 0.0]])  # g_j(level) per factor


def _shares_closed_form(g):
    var = g.var(axis=1)  # population variance over three equally likely levels
    return 100 * var / var.sum()


def test_anova_of_an_additive_function_gives_its_variance_shares():
    codes = arrays.full_factorial(4)
    y = sum(G[j][codes[:, j]] for j in range(4))
    a = anova.main_effects(codes, y, ["a", "b", "c", "d"])
    np.testing.assert_allclose(a.share_percent, _shares_closed_form(G), atol=1e-10)
    assert a.residual_percent == pytest.approx(0.0, abs=1e-10)
    assert a.ranking == ("b", "c", "a", "d")


def test_anova_residual_is_the_interaction_share():
    codes = arrays.full_factorial(4)
    u = np.array([-1.0, 0.0, 1.0])  # zero mean: u(x1)·u(x2) has no main effect
    y = sum(G[j][codes[:, j]] for j in range(4)) + 2.0 * u[codes[:, 0]] * u[codes[:, 1]]
    a = anova.main_effects(codes, y, "abcd")
    v_main = G.var(axis=1)
    v_int = 4.0 * u.var() ** 2
    assert a.residual_percent == pytest.approx(100 * v_int / (v_main.sum() + v_int), abs=1e-9)
    np.testing.assert_allclose(a.share_percent, 100 * v_main / (v_main.sum() + v_int), atol=1e-9)


def test_anova_refuses_an_unbalanced_design():
    with pytest.raises(ValueError, match="balanced"):
        anova.main_effects(np.array([[0], [0], [1]]), np.ones(3), ["a"])


# ------------------------------------------------------------------------------------------ arrays
def test_l27_is_the_tabulated_array_and_orthogonal():
    pytest.importorskip("pyDOE3")
    from pyDOE3.doe_taguchi import get_orthogonal_array

    ref = np.asarray(get_orthogonal_array("L27(2^1 3^12)"), dtype=int)
    ours = arrays.l27_full()
    assert ours.shape == (27, 13) and set(np.unique(ours)) == {0, 1, 2}
    np.testing.assert_array_equal(ours, ref - ref.min())
    assert arrays.is_orthogonal(ours, 2)
    L = arrays.l27(8)
    assert L.shape == (27, 8) and arrays.is_orthogonal(L, 2)
    assert not arrays.is_orthogonal(ours, 3)  # 27 runs cannot hold all 3^3 combinations of every triple


def test_l27_main_effects_of_an_additive_function_equal_the_full_factorial():
    L = arrays.l27(4)
    full = arrays.full_factorial(4)
    f = lambda c: sum(G[j][c[:, j]] for j in range(4))  # noqa: E731
    a_l = anova.main_effects(L, f(L), "abcd")
    a_f = anova.main_effects(full, f(full), "abcd")
    np.testing.assert_allclose(a_l.share_percent, a_f.share_percent, atol=1e-10)
    np.testing.assert_allclose(a_l.level_means, a_f.level_means, atol=1e-12)


def test_full_factorial_and_orthogonality_check():
    F = arrays.full_factorial(3)
    assert F.shape == (27, 3) and len({tuple(r) for r in F}) == 27
    assert arrays.is_orthogonal(F, 3)
    assert not arrays.is_orthogonal(np.array([[0, 0], [1, 1], [2, 2], [0, 1], [1, 2], [2, 0], [0, 0], [1, 1], [2, 2]]))


# ------------------------------------------------------------------------------------------ optimiser
def test_minimize_box_finds_a_minimum_on_the_bounds():
    c = np.array([0.3, -2.0, 5.0, 1.0])
    lo, hi = np.zeros(4), np.array([1.0, 1.0, 2.0, 3.0])
    best = minimize_box(lambda X: np.sum((X - c) ** 2, axis=1), lo, hi, seed=3)
    np.testing.assert_allclose(best.x, np.clip(c, lo, hi), atol=1e-6)
    assert best.fun == pytest.approx(np.sum((np.clip(c, lo, hi) - c) ** 2), abs=1e-10)


def test_minimize_box_finds_the_global_minimum_of_rastrigin():
    def rastrigin(X):
        return 10 * X.shape[1] + np.sum(X**2 - 10 * np.cos(2 * np.pi * X), axis=1)

    best = minimize_box(rastrigin, np.full(3, -5.12), np.full(3, 5.12), seed=1)
    assert best.fun == pytest.approx(0.0, abs=1e-8)
    np.testing.assert_allclose(best.x, 0.0, atol=1e-5)


# ------------------------------------------------------------------------------------------ Sobol
def test_sobol_indices_of_the_ishigami_function():
    from SALib.test_functions import Ishigami

    a, b = 7.0, 0.1
    v1 = 0.5 * (1 + b * np.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * np.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    s1 = np.array([v1, v2, 0.0]) / v
    st = np.array([v1 + v13, v2, v13]) / v
    res = sobol_indices(Ishigami.evaluate, [(-np.pi, np.pi)] * 3, ["x1", "x2", "x3"], n=2048, seed=11)
    np.testing.assert_allclose(res.S1, s1, atol=0.04)
    np.testing.assert_allclose(res.ST, st, atol=0.04)
    assert res.ranking[0] == "x1" and res.n_evaluations == 2048 * 5
    again = sobol_indices(Ishigami.evaluate, [(-np.pi, np.pi)] * 3, n=2048, seed=11)
    np.testing.assert_array_equal(again.S1, res.S1)  # a fixed seed reproduces the estimate exactly


# ------------------------------------------------------------------------------------------ store
def _writer(path, start, stop):
    keys = ("a", "b")
    with Store(path) as s:
        for i in range(start, stop, 7):  # many small transactions, interleaved with the other writer
            X = np.array([[j, 2.0 * j] for j in range(i, min(i + 7, stop))], dtype=float)
            s.put("m", "t", keys, X, design_hashes("m", keys, X), X[:, 0], X[:, 0] + 1j)


def test_two_writers_store_each_design_once(tmp_path):
    path = tmp_path / "store.sqlite"
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=_writer, args=(path, 0, 300)), ctx.Process(target=_writer, args=(path, 150, 450))]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    with Store(path) as s:
        assert s.count() == 450 and s.count("m") == 450 and s.count("other") == 0
        X = np.array([[10.0, 20.0], [449.0, 898.0], [500.0, 1000.0]])
        hashes = design_hashes("m", ("a", "b"), X)
        got = s.get(hashes)
        assert len(got) == 2 and got[hashes[0]] == (10.0, 10 + 1j)
        assert s.get(design_hashes("other", ("a", "b"), X)) == {}  # another model's designs are other designs


def test_design_hash_is_exact_and_keyed():
    X = np.array([[1.0, 2.0]])
    h = design_hashes("m", ("a", "b"), X)[0]
    assert design_hashes("m", ("a", "b"), X + [[0.0, 1e-12]])[0] != h
    assert design_hashes("m", ("b", "a"), X)[0] != h
    assert design_hashes("n", ("a", "b"), X)[0] != h
    assert design_hashes("m", ("a", "b"), X.astype(np.float32).astype(float))[0] == h


def test_a_progress_callback_does_not_stop_the_search():
    calls = []

    def tick():  # like tqdm's update(), which returns True whenever it redraws the bar
        calls.append(1)
        return True

    quadratic = lambda X: np.sum((X - 0.3) ** 2, axis=1)  # noqa: E731
    best = minimize_box(quadratic, np.zeros(2), np.ones(2), seed=0, callback=tick)
    ref = minimize_box(quadratic, np.zeros(2), np.ones(2), seed=0)
    assert best.generations == ref.generations == len(calls) > 5


def test_the_studies_write_their_design_guide_in_python(model, monkeypatch):
    """The design guide comes with the study's result (`studies.optimize.run(model)` in Python gives it too), drawn
    from that study's own numbers: the optimum's variables and the full factorial's ranking."""
    from helpers import small_search
    from suv_mj.studies import doe, optimize, paths

    small_search(monkeypatch)
    o = optimize.run(model, confirm=False, progress=False)
    assert o.guide.startswith("Design guide") and o.to_dict()["guide"] == o.guide
    assert o.guide_anova is not None and o.guide_anova.ranking[0] in o.guide
    assert optimize.run(model, confirm=False, progress=False, guide=False).guide == ""
    d = doe.run(model, progress=False)
    assert d.guide.startswith("Design guide") and d.factorial_anova.ranking[0] in d.guide
    p = paths.run(model, optimum=o, progress=False)
    assert p.guide.startswith("Design guide") and "path" in p.guide.lower()
