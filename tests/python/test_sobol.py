"""Sobol estimators (analysis/sensitivity.py) against analytic indices."""
import os
import sys

import numpy as np
import pytest
from scipy.stats import qmc

SRC = os.environ.get("SLUNG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(SRC, "analysis"))
import sensitivity  # noqa: E402


def saltelli_outputs(f, lo, hi, n, seed, qmc_points=True):
    d = len(lo)
    if qmc_points:
        u = qmc.Sobol(2 * d, scramble=True, seed=seed).random(n)
    else:
        u = np.random.default_rng(seed).random((n, 2 * d))
    A = lo + (hi - lo) * u[:, :d]
    B = lo + (hi - lo) * u[:, d:]
    fAB = np.column_stack([f(np.where(np.arange(d) == i, B, A)) for i in range(d)])
    return f(A), f(B), fAB


@pytest.mark.parametrize("qmc_points", [True, False])
def test_ishigami_recovered_within_ci(qmc_points):
    lo, hi = np.full(3, -np.pi), np.full(3, np.pi)
    fA, fB, fAB = saltelli_outputs(sensitivity.ishigami, lo, hi, 8192, seed=11, qmc_points=qmc_points)
    r = sensitivity.sobol_indices(fA, fB, fAB, n_boot=400, conf=0.99, seed=1)
    S1, ST = sensitivity.ishigami_indices(7.0, 0.1)
    # the analytic values of this implementation of the formulae
    np.testing.assert_allclose(S1, [0.3139, 0.4424, 0.0], atol=1e-4)
    np.testing.assert_allclose(ST, [0.5576, 0.4424, 0.2437], atol=1e-4)
    for est, ci, exact in ((r["S1"], r["S1_ci"], S1), (r["ST"], r["ST_ci"], ST)):
        assert np.all(ci[:, 0] <= exact) and np.all(exact <= ci[:, 1]), (est, ci, exact)
        np.testing.assert_allclose(est, exact, atol=0.04)
        assert np.all(ci[:, 1] - ci[:, 0] < 0.12)  # the intervals are informative
    assert r["n_used"] == 8192 and r["n_dropped"] == 0


def test_additive_linear_model():
    # f = x1 + 2 x2 + 0 x3 on U(0,1): S1 = ST = (1, 4, 0) / 5
    f = lambda x: x[:, 0] + 2 * x[:, 1]
    fA, fB, fAB = saltelli_outputs(f, np.zeros(3), np.ones(3), 4096, seed=5)
    r = sensitivity.sobol_indices(fA, fB, fAB, n_boot=200)
    np.testing.assert_allclose(r["S1"], [0.2, 0.8, 0.0], atol=0.02)
    np.testing.assert_allclose(r["ST"], [0.2, 0.8, 0.0], atol=0.02)


def test_swapping_a_and_b_rows_is_not_the_same_estimator():
    # The estimator must pair f(AB_i) with A (not B): feeding B where A goes
    # breaks ST for x3 of Ishigami (an interaction-only input).
    lo, hi = np.full(3, -np.pi), np.full(3, np.pi)
    fA, fB, fAB = saltelli_outputs(sensitivity.ishigami, lo, hi, 4096, seed=2)
    good = sensitivity.sobol_indices(fA, fB, fAB, n_boot=0)
    bad = sensitivity.sobol_indices(fB, fA, fAB, n_boot=0)
    _, ST = sensitivity.ishigami_indices()
    assert abs(good["ST"][2] - ST[2]) < 0.03
    assert abs(bad["ST"][2] - ST[2]) > 0.2


def test_failed_samples_dropped_and_split():
    rng = np.random.default_rng(0)
    n, d = 50, 2
    fA, fB, fAB = rng.random(n), rng.random(n), rng.random((n, d))
    fAB[3, 1] = np.nan
    fA[7] = np.inf
    r = sensitivity.sobol_indices(fA, fB, fAB, n_boot=50)
    assert r["n_used"] == 48 and r["n_dropped"] == 2
    # split_saltelli inverts the (sample, matrix) bookkeeping of a sweep file
    sample, matrix, values = [], [], []
    for j in range(n):
        for m, v in [(0, fA[j]), (1, fB[j])] + [(2 + i, fAB[j, i]) for i in range(d)]:
            sample.append(j)
            matrix.append(m)
            values.append(v)
    perm = rng.permutation(len(values))
    A2, B2, AB2 = sensitivity.split_saltelli(np.array(values)[perm], np.array(sample)[perm],
                                             np.array(matrix)[perm], d)
    np.testing.assert_array_equal(A2, fA)
    np.testing.assert_array_equal(B2, fB)
    np.testing.assert_array_equal(AB2, fAB)


def test_indices_do_not_depend_on_the_outputs_mean():
    # Sobol indices are invariant to f -> f + c; the uncentred Saltelli 2010
    # first-order estimator is so only in expectation, with noise ~ c²/V (a
    # metric like the min inter-agent distance, 0.9 m ± 0.03 m, gave CIs of ±3).
    lo, hi = np.full(3, -np.pi), np.full(3, np.pi)
    fA, fB, fAB = saltelli_outputs(sensitivity.ishigami, lo, hi, 256, seed=3)
    base = sensitivity.sobol_indices(fA, fB, fAB, n_boot=200, seed=0)
    c = 1e3
    shifted = sensitivity.sobol_indices(fA + c, fB + c, fAB + c, n_boot=200, seed=0)
    np.testing.assert_allclose(shifted["S1"], base["S1"], atol=1e-6)
    np.testing.assert_allclose(shifted["ST"], base["ST"], atol=1e-6)
    np.testing.assert_allclose(shifted["S1_ci"], base["S1_ci"], atol=1e-6)
    assert np.all(base["S1_ci"][:, 1] - base["S1_ci"][:, 0] < 0.6)


# ------------------------------------------------ the failure indicator
# Indices of indicator outputs f = 1{failure} on u ~ U(0,1)^3 (u3 never matters),
# derived by hand (V = Var f; S_i = Var(E[f|u_i])/V; ST_i = E[Var(f|u_~i)]/V):
#
# (a) f = 1{u1 > a}: f is a function of u1 alone, so S1 = ST1 = 1, the rest 0.
#
# (b) f = 1{u1 > a or u2 > b} = 1 − X1 X2 with X1 = 1{u1 ≤ a} ~ Bernoulli(a),
#     X2 = 1{u2 ≤ b} ~ Bernoulli(b) independent. V = Var(X1 X2) = ab(1 − ab).
#     E[f|u1] = 1 − b X1, Var = b² a(1 − a), so S1 = b(1 − a)/(1 − ab), and
#     S2 = a(1 − b)/(1 − ab). Var(f|u2) = X2² a(1 − a) = X2 a(1 − a), its mean
#     b a(1 − a), so ST1 = (1 − a)/(1 − ab), ST2 = (1 − b)/(1 − ab).
#     a = b = 1/2: S = 1/3, ST = 2/3 each.  a = 0.3, b = 0.8: S1 = 0.7·0.8/0.76,
#     S2 = 0.3·0.2/0.76, ST1 = 0.7/0.76, ST2 = 0.2/0.76.
#
# (c) f = 1{u1 + u2 > c}, 0 < c ≤ 1. p = P(f = 1) = 1 − c²/2, V = p(1 − p).
#     h(x) = E[f|u1 = x] = 1 − (c − x)⁺; E h = p;
#     E h² = ∫_0^c (1 − c + x)² dx + (1 − c) = (1 − (1 − c)³)/3 + 1 − c.
#     S1 = S2 = (E h² − p²)/V; Var(f|u2) = h(u2)(1 − h(u2)), so
#     ST1 = ST2 = (p − E h²)/V. c = 1: S = (1/3 − 1/4)/(1/4) = 1/3, ST = 2/3.
def _or_indices(a, b):
    q = 1 - a * b
    return np.array([b * (1 - a), a * (1 - b), 0]) / q, np.array([1 - a, 1 - b, 0]) / q


def _sum_indices(c):
    p = 1 - c * c / 2
    V = p * (1 - p)
    Eh2 = (1 - (1 - c) ** 3) / 3 + 1 - c
    S, ST = (Eh2 - p * p) / V, (p - Eh2) / V
    return np.array([S, S, 0.0]), np.array([ST, ST, 0.0])


INDICATORS = [
    ("u1 > 0.6", lambda u: (u[:, 0] > 0.6).astype(float), (np.array([1.0, 0, 0]), np.array([1.0, 0, 0]))),
    ("u1 > 1/2 or u2 > 1/2", lambda u: ((u[:, 0] > 0.5) | (u[:, 1] > 0.5)).astype(float),
     _or_indices(0.5, 0.5)),
    ("u1 > 0.3 or u2 > 0.8", lambda u: ((u[:, 0] > 0.3) | (u[:, 1] > 0.8)).astype(float),
     _or_indices(0.3, 0.8)),
    ("u1 + u2 > 1", lambda u: (u[:, 0] + u[:, 1] > 1.0).astype(float), _sum_indices(1.0)),
    ("u1 + u2 > 0.7", lambda u: (u[:, 0] + u[:, 1] > 0.7).astype(float), _sum_indices(0.7)),
]


def test_indicator_closed_forms_are_right():
    # the derivations above against brute force (nested Monte Carlo on a grid)
    n = 400
    x = (np.arange(n) + 0.5) / n
    u1, u2 = np.meshgrid(x, x, indexing="ij")
    for name, f, (S, ST) in INDICATORS:
        F = f(np.column_stack([u1.ravel(), u2.ravel(), np.zeros(n * n)])).reshape(n, n)
        V = F.var()
        np.testing.assert_allclose([F.mean(axis=1).var() / V, F.mean(axis=0).var() / V], S[:2], atol=0.01,
                                   err_msg=name)
        np.testing.assert_allclose([F.var(axis=1).mean() / V, F.var(axis=0).mean() / V][::-1], ST[:2],
                                   atol=0.01, err_msg=name)


@pytest.mark.parametrize("case", range(len(INDICATORS)))
def test_failure_indicator_indices(case):
    name, f, (S, ST) = INDICATORS[case]
    fA, fB, fAB = saltelli_outputs(f, np.zeros(3), np.ones(3), 8192, seed=21 + case)
    r = sensitivity.sobol_indices(fA, fB, fAB, n_boot=300, conf=0.99, seed=2)
    for est, ci, exact, key in ((r["S1"], r["S1_ci"], S, "S1"), (r["ST"], r["ST_ci"], ST, "ST")):
        np.testing.assert_allclose(est, exact, atol=0.03, err_msg="%s %s" % (name, key))
        assert np.all(ci[:, 0] - 1e-12 <= exact) and np.all(exact <= ci[:, 1] + 1e-12), (name, key, est, ci)
