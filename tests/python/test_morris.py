"""Morris elementary effects (analysis/sensitivity.py morris_indices) on
functions whose screening result is known: a linear function (EE_i = c_i
exactly), Morris's (1991) 20-factor function (factors 1-10 important, 1-7 of
them non-linear or interacting: large σ; Morris 1991 Fig. 2, Campolongo et al.
2007 Fig. 2) and Sobol's G function (μ* ordered by 1/(1 + a_i)), on
trajectories built here from Morris's (1991) B* formula, independent of the
C++ design; and on the C++ design itself through `slung expand`."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

SRC = os.environ.get("SLUNG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(SRC, "analysis"))
import sensitivity  # noqa: E402

BIN = os.environ.get("SLUNG_BINARY")


def b_star(k, p, rng, groups=None):
    """One trajectory, Morris (1991) eq. (2) with Campolongo et al. (2007)
    groups: B* = J x* + (Δ/2)[(2 B Gᵀ − J) D* + J] with B the (g+1) × g strictly
    lower-triangular ones, G the k × g group matrix permuted, D* random signs,
    x* on the levels {0, ..., 1 − Δ}."""
    delta = p / (2.0 * (p - 1))
    G = np.eye(k) if groups is None else np.asarray(groups, float)
    g = G.shape[1]
    B = np.tril(np.ones((g + 1, g)), -1)
    G = G[:, rng.permutation(g)]
    x0 = rng.integers(0, p // 2, k) / (p - 1.0)
    D = np.diag(rng.choice([-1.0, 1.0], k))
    J = np.ones((g + 1, k))
    return J * x0 + (delta / 2) * ((2 * B @ G.T - J) @ D + J)


def design(k, r, p, seed, groups=None):
    """(x, trajectory, step, factor, direction) of r trajectories; factor and
    direction read off the points (the group whose columns changed)."""
    rng = np.random.default_rng(seed)
    G = np.eye(k) if groups is None else np.asarray(groups, float)
    xs, tr, st, fa, di = [], [], [], [], []
    for t in range(r):
        X = b_star(k, p, rng, groups)
        for m in range(X.shape[0]):
            xs.append(X[m])
            tr.append(t)
            st.append(m)
            if m == 0:
                fa.append(-1)
                di.append(0)
                continue
            dx = X[m] - X[m - 1]
            moved = np.flatnonzero(np.abs(dx) > 1e-12)
            f = int(np.flatnonzero(G[moved[0]])[0])
            assert set(np.flatnonzero(G[:, f])) == set(moved.tolist())
            fa.append(f)
            di.append(int(np.sign(dx[moved[0]])))
    return np.array(xs), np.array(tr), np.array(st), np.array(fa), np.array(di)


def test_linear_function_effects_are_its_coefficients():
    c = np.array([3.0, -2.0, 0.5, 0.0])
    x, t, s, f, d = design(4, 12, 4, seed=0)
    r = sensitivity.morris_indices(x @ c, t, s, f, d, 4 / 6, 4)
    np.testing.assert_allclose(r["mu"], c, atol=1e-12)
    np.testing.assert_allclose(r["mu_star"], np.abs(c), atol=1e-12)
    np.testing.assert_allclose(r["sigma"], 0, atol=1e-12)
    assert list(r["n_used"]) == [12] * 4 and list(r["n_dropped"]) == [0] * 4
    # the direction matters: without it μ of a linear function is ~0, not c
    bad = sensitivity.morris_indices(x @ c, t, s, f, np.abs(d), 4 / 6, 4)
    assert abs(bad["mu"][0] - 3.0) > 0.5


def test_rows_in_any_order_and_nan_dropped():
    c = np.array([1.0, 2.0, 3.0])
    x, t, s, f, d = design(3, 6, 4, seed=1)
    y = x @ c
    y[5] = np.nan  # row 5 = trajectory 1, step 1: its effect and the next one drop
    perm = np.random.default_rng(2).permutation(len(y))
    r = sensitivity.morris_indices(y[perm], t[perm], s[perm], f[perm], d[perm], 4 / 6, 3)
    assert r["n_dropped"].sum() == 2 and r["n_used"].sum() == 6 * 3 - 2
    assert r["n_dropped"][f[5]] >= 1 and r["n_dropped"][f[6]] >= 1
    np.testing.assert_allclose(r["mu"], c, atol=1e-12)


def test_morris_1991_function_screening():
    # Morris (1991, section 4) and Campolongo et al. (2007, section 4.1): factors 1-10 have
    # non-negligible effects, 11-20 negligible; 1-7 are non-linear or
    # interacting (large σ), 8-10 nearly linear (σ small against μ*).
    x, t, s, f, d = design(20, 50, 4, seed=3)
    r = sensitivity.morris_indices(sensitivity.morris_1991(x), t, s, f, d, 4 / 6, 20)
    ms, sg = r["mu_star"], r["sigma"]
    assert ms[:10].min() > 2 * ms[10:].max(), ms
    assert sg[:7].min() > 2 * sg[7:10].max(), sg
    assert np.all(sg[7:10] < 0.5 * ms[7:10])   # linear: EE nearly constant
    assert np.all(sg[:7] > 0.5 * ms[:7])       # non-linear / interacting


G_A = np.array([0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0])  # a common choice: four important, four not


def _check_g_order(ms):
    # μ* decreasing in a_i; the four a = 99 factors below the a = 9 one
    assert ms[0] > ms[1] > ms[2] > ms[3] > ms[4:].max(), ms


def test_sobol_g_ranking():
    x, t, s, f, d = design(8, 40, 4, seed=4)
    r = sensitivity.morris_indices(sensitivity.sobol_g(x, G_A), t, s, f, d, 4 / 6, 8)
    _check_g_order(r["mu_star"])


def test_sobol_g_groups():
    # Campolongo et al. (2007) groups: {x1, x2} matters most, {x5..x8} least
    groups = np.zeros((8, 3))
    groups[[0, 1], 0] = 1
    groups[[2, 3], 1] = 1
    groups[4:, 2] = 1
    x, t, s, f, d = design(8, 40, 4, seed=5, groups=groups)
    r = sensitivity.morris_indices(sensitivity.sobol_g(x, G_A), t, s, f, d, 4 / 6, 3)
    assert r["mu_star"][0] > r["mu_star"][1] > 3 * r["mu_star"][2], r["mu_star"]


@pytest.mark.skipif(not BIN, reason="needs SLUNG_BINARY (ctest sets it)")
def test_g_ranking_on_the_cpp_design(tmp_path):
    """The C++ design (`slung expand`) with the G function of its unit
    coordinates (uniform [0, 1] ranges mapped back) ranks as the G function must."""
    # seven scalars and one 3-vector: 10 dimensions, the vector's components factors of their own
    scalars = ["control.nngdac.k", "control.nngdac.rho", "control.nngdac.delta", "plant.load.mass",
               "plant.inertia_scale"]
    lo, hi = 1.0, 2.0
    vary = {p: {"uniform": [lo, hi]} for p in scalars}
    vary["reference.goal"] = {"uniform": [lo, hi]}
    spec = {"name": "g", "random": {"method": "morris", "trajectories": 40, "levels": 4, "seed": 9, "vary": vary}}
    (tmp_path / "g.json").write_text(json.dumps(spec))
    out = subprocess.run([BIN, "expand", str(tmp_path / "g.json"), "--format", "json"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    # the design's dimensions: random.vary in sorted order, a vector's components in turn
    x = np.array([np.hstack([np.atleast_1d(row["varied"][p]) for p in sorted(vary)]) for row in rows])
    x = (x - lo) / (hi - lo)
    assert x.shape == (40 * 9, 8)
    col = lambda k: np.array([row["varied"]["_morris." + k] for row in rows])
    # a = 0 on dimension 6 (reference.goal[1]), 1 on 0, 4.5 on 3, 9 on 7, 99 elsewhere
    a = np.full(8, 99.0)
    a[[6, 0, 3, 7]] = G_A[:4]
    r = sensitivity.morris_indices(sensitivity.sobol_g(x, a), col("trajectory"), col("step"), col("factor"),
                                   col("direction"), 4 / 6, 8)
    _check_g_order(r["mu_star"][[6, 0, 3, 7, 1, 2, 4, 5]])


@pytest.mark.skipif(not BIN, reason="needs SLUNG_BINARY (ctest sets it)")
def test_morris_sweep_file_is_the_same_for_any_thread_count(tmp_path):
    """A Morris sweep through `slung run`: r(k+1) rows, the bookkeeping columns
    with a description, bit-identical /params and /metrics at -j 1 and -j 2."""
    import h5py
    spec = {"name": "morris_j", "base_file": os.path.join(SRC, "sweeps", "scenarios", "paper.json"),
            "base": {"integration": {"t_end": 2.0}},
            "random": {"method": "morris", "trajectories": 2, "levels": 4, "seed": 3,
                       "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}, "control.nngdac.k": {"uniform": [4, 12]}}}}
    (tmp_path / "m.json").write_text(json.dumps(spec))
    files = []
    for j in (1, 2):
        out = tmp_path / ("m%d.h5" % j)
        p = subprocess.run([BIN, "run", str(tmp_path / "m.json"), "-o", str(out), "-j", str(j), "-q"],
                           capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stderr
        files.append(h5py.File(out, "r"))
    a, b = files
    assert a.attrs["n_runs"] == 2 * 3
    for g in ("params", "metrics"):
        for k in (x for x in a[g] if x != "wall_seconds"):  # the documented nondeterministic column
            x, y = a[g][k][()], b[g][k][()]
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (g, k)
    assert "Morris" in a["params/_morris.factor"].attrs["description"]
    assert list(a["params/_morris.step"][()]) == [0, 1, 2, 0, 1, 2]
