"""Variance-based sensitivity (Sobol) indices from a Saltelli design.

Saltelli et al. (2010), "Variance based sensitivity analysis of model output",
Comput. Phys. Commun. 181: with N base samples, matrices A and B (N × d) and
AB_i = A with column i taken from B,
    first order  S_i  = mean((f(B) − f0) (f(AB_i) − f(A))) / V  (Saltelli 2010, Table 2 (b);
                                                                f0 = mean over A and B)
    total        ST_i = mean((f(A) − f(AB_i))²) / (2V)       (Jansen 1999, Table 2 (f))
with V the variance of f over the 2N points of A and B. Confidence intervals
by bootstrap over the base samples j (the rows of A, B, AB_i move together).

Morris (1991) elementary effects from a trajectory design (`random.method`
"morris", design.hpp): within a trajectory, step m moves one factor (or one
group, Campolongo, Cariboni & Saltelli 2007) by ±Δ in unit coordinates, and
    EE = direction · (f(step m) − f(step m−1)) / Δ;
per factor μ = mean EE, μ* = mean |EE| (Campolongo 2007: no cancellation of
effects of both signs, and the only measure for groups, whose dimensions move
in different directions), σ = sample standard deviation of EE (Morris 1991:
large σ = non-linear or interacting).
Pure numpy; no file access.
"""
import numpy as np


def _indices(fA, fB, fAB):
    f_all = np.concatenate([fA, fB])
    V = np.var(f_all)
    if not np.isfinite(V) or V <= 0:
        nan = np.full(fAB.shape[1], np.nan)
        return nan, nan.copy(), V
    # centred by the mean f0: the same estimator in expectation, but without
    # the mean its noise grows with f0²/V (a metric like the min distance,
    # 0.9 m ± 0.03 m, gave S1 CIs of ±3 at N = 256)
    f0 = np.mean(f_all)
    S1 = np.mean((fB - f0)[:, None] * (fAB - fA[:, None]), axis=0) / V
    ST = 0.5 * np.mean((fA[:, None] - fAB) ** 2, axis=0) / V
    return S1, ST, V


def sobol_indices(fA, fB, fAB, n_boot=1000, conf=0.95, seed=0):
    """First-order and total Sobol indices with bootstrap CIs.

    fA, fB: (N,) model outputs on A and B; fAB: (N, d), column i = f(AB_i).
    Base samples with any non-finite output are dropped (a failed run).
    Returns dict: S1, ST (d,), S1_ci, ST_ci (d, 2) percentile intervals at
    `conf`, variance, n_used, n_dropped.
    """
    fA = np.asarray(fA, dtype=float)
    fB = np.asarray(fB, dtype=float)
    fAB = np.asarray(fAB, dtype=float)
    if fAB.ndim == 1:
        fAB = fAB[:, None]
    if not (fA.shape == fB.shape == fAB.shape[:1]):
        raise ValueError("fA (%s), fB (%s), fAB (%s) disagree in N"
                         % (fA.shape, fB.shape, fAB.shape))
    keep = np.isfinite(fA) & np.isfinite(fB) & np.all(np.isfinite(fAB), axis=1)
    fA, fB, fAB = fA[keep], fB[keep], fAB[keep]
    n, d = fAB.shape
    S1, ST, V = _indices(fA, fB, fAB)
    lo, hi = (1 - conf) / 2 * 100, (1 + conf) / 2 * 100
    S1_ci = np.full((d, 2), np.nan)
    ST_ci = np.full((d, 2), np.nan)
    if n >= 2 and n_boot > 0 and np.all(np.isfinite(S1)):
        rng = np.random.default_rng(seed)
        bs1 = np.empty((n_boot, d))
        bst = np.empty((n_boot, d))
        for b in range(n_boot):
            j = rng.integers(0, n, n)
            bs1[b], bst[b], _ = _indices(fA[j], fB[j], fAB[j])
        S1_ci = np.nanpercentile(bs1, [lo, hi], axis=0).T
        ST_ci = np.nanpercentile(bst, [lo, hi], axis=0).T
    return {"S1": S1, "ST": ST, "S1_ci": S1_ci, "ST_ci": ST_ci,
            "variance": float(V) if np.isfinite(V) else float("nan"),
            "n_used": int(n), "n_dropped": int(np.count_nonzero(~keep)), "conf": conf}


def split_saltelli(values, sample, matrix, d):
    """Arrange per-run outputs into fA (N,), fB (N,), fAB (N, d).

    sample[r] = base sample j of run r; matrix[r] = 0 for A, 1 for B, 1 + i
    for AB_i (i = 1..d, so AB_i's column index is i − 1). Missing entries are NaN.
    """
    values = np.asarray(values, dtype=float)
    sample = np.asarray(sample).astype(np.int64)
    matrix = np.asarray(matrix).astype(np.int64)
    n = int(sample.max()) + 1 if sample.size else 0
    fA = np.full(n, np.nan)
    fB = np.full(n, np.nan)
    fAB = np.full((n, d), np.nan)
    for v, j, m in zip(values, sample, matrix):
        if m == 0:
            fA[j] = v
        elif m == 1:
            fB[j] = v
        elif 2 <= m <= d + 1:
            fAB[j, m - 2] = v
    return fA, fB, fAB


def morris_indices(values, trajectory, step, factor, direction, delta, k):
    """μ, μ*, σ of each of the k factors from per-run outputs of a Morris design.

    values, trajectory, step, factor, direction: one entry per run (any order);
    factor = the factor the run's step moved (−1 at step 0), direction ±1.
    An effect whose two runs are not both finite is dropped (counted).
    Returns dict: mu, mu_star, sigma (k,), ee (list of k arrays), n_used,
    n_dropped (k,) effects.
    """
    values = np.asarray(values, dtype=float)
    trajectory = np.asarray(trajectory).astype(np.int64)
    step = np.asarray(step).astype(np.int64)
    factor = np.asarray(factor).astype(np.int64)
    direction = np.asarray(direction, dtype=float)
    at = {(t, m): i for i, (t, m) in enumerate(zip(trajectory.tolist(), step.tolist()))}
    if len(at) != len(values):
        raise ValueError("some (trajectory, step) pairs occur more than once")
    ee = [[] for _ in range(k)]
    dropped = np.zeros(k, dtype=int)
    for (t, m), i in at.items():
        if m == 0 or not 0 <= factor[i] < k:
            continue
        prev = at.get((t, m - 1))
        if prev is None or not (np.isfinite(values[i]) and np.isfinite(values[prev])):
            dropped[factor[i]] += 1
            continue
        ee[factor[i]].append(direction[i] * (values[i] - values[prev]) / delta)
    ee = [np.asarray(e, dtype=float) for e in ee]
    mean = lambda e: float(np.mean(e)) if e.size else np.nan
    mu = np.array([mean(e) for e in ee])
    mu_star = np.array([mean(np.abs(e)) for e in ee])
    sigma = np.array([float(np.std(e, ddof=1)) if e.size > 1 else np.nan for e in ee])
    return {"mu": mu, "mu_star": mu_star, "sigma": sigma, "ee": ee,
            "n_used": np.array([e.size for e in ee]), "n_dropped": dropped}


def morris_1991(x, seed=1):
    """The 20-factor test function of Morris (1991, section 4) on x ∈ [0,1]^20:
    w_i = 2(x_i − 1/2), but w_i = 2(1.1 x_i/(x_i + 0.1) − 1/2) for i = 3, 5, 7;
    y = Σ β_i w_i + Σ β_ij w_i w_j + Σ β_ijl w_i w_j w_l + Σ β_ijls w_i w_j w_l w_s
    with β_i = 20 (i ≤ 10), β_ij = −15 (i, j ≤ 6), β_ijl = −10 (i, j, l ≤ 5),
    β_ijls = 5 (i, j, l, s ≤ 4); the other β_i and β_ij from N(0, 1) (here
    seeded), the other third and fourth order ones 0."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    rng = np.random.default_rng(seed)
    b1 = rng.standard_normal(20)
    b1[:10] = 20.0
    b2 = rng.standard_normal((20, 20))
    b2[:6, :6] = -15.0
    w = 2.0 * (x - 0.5)
    for i in (2, 4, 6):  # factors 3, 5, 7 (1-based)
        w[:, i] = 2.0 * (1.1 * x[:, i] / (x[:, i] + 0.1) - 0.5)
    y = w @ b1
    for i in range(20):
        for j in range(i + 1, 20):
            y = y + b2[i, j] * w[:, i] * w[:, j]
    for i in range(5):
        for j in range(i + 1, 5):
            for l in range(j + 1, 5):
                y = y - 10.0 * w[:, i] * w[:, j] * w[:, l]
    return y + 5.0 * w[:, 0] * w[:, 1] * w[:, 2] * w[:, 3]


def sobol_g(x, a):
    """Sobol's G function Π (|4x_i − 2| + a_i)/(1 + a_i) on [0,1]^d: the smaller
    a_i, the more x_i matters (first-order share ∝ 1/(3(1 + a_i)²))."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    a = np.asarray(a, dtype=float)
    return np.prod((np.abs(4 * x - 2) + a) / (1 + a), axis=1)


def ishigami(x, a=7.0, b=0.1):
    """Ishigami function on x ∈ [−π, π]³ (the standard test of these estimators)."""
    x = np.atleast_2d(x)
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a=7.0, b=0.1):
    """Analytic (S1, ST) of the Ishigami function."""
    pi = np.pi
    V1 = 0.5 * (1 + b * pi ** 4 / 5) ** 2
    V2 = a ** 2 / 8
    V13 = b ** 2 * pi ** 8 * (1 / 18 - 1 / 50)
    V = V1 + V2 + V13
    S1 = np.array([V1, V2, 0.0]) / V
    ST = np.array([V1 + V13, V2, V13]) / V
    return S1, ST
