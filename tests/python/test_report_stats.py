"""slung_analysis.stats, the report's numbers, on small inputs whose answers
can be checked by hand (no file, no matplotlib)."""
import math
import os
import sys
from types import SimpleNamespace

import numpy as np
import pytest

SRC = os.environ.get("SLUNG_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
sys.path.insert(0, os.path.join(SRC, "analysis"))
from slung_analysis import stats  # noqa: E402
from slung_analysis.results import InputFileError  # noqa: E402


def fake(status, swept=(), roles=None, failed=None, cause=None, tilt=None, messages=None):
    """A Data over a stand-in for Results: what the section functions read."""
    status = np.array(status, dtype=object)
    n = status.size
    failed = status != "ok" if failed is None else np.asarray(failed, bool)
    names = ["ok", "diverged", "collided", "not_run"]
    res = SimpleNamespace(
        n_runs=n, status=status, status_names=dict(enumerate(names)),
        done=status != "not_run", failed=failed & (status != "not_run"),
        ok=~failed & (status == "ok"),
        messages=messages or [""] * n,
        metric_names=lambda: ["tilt_max"] if tilt is not None else [],
        column=lambda name: (np.asarray(tilt, float), "deg"),
        param_unit=lambda lab: "")
    cause = np.where(res.failed, status, status) if cause is None else np.array(cause, dtype=object)
    return stats.Data(res, [(lab, np.asarray(v)) for lab, v in swept], roles or {}, [], cause, None, False)


def test_quantiles_are_numpys_linear_ones_over_the_finite_values():
    q = stats.quantiles([4.0, 1.0, np.nan, 3.0, 2.0, np.inf])
    assert q == {"n": 4, "min": 1.0, "q25": 1.75, "median": 2.5, "q75": 3.25, "max": 4.0}
    assert stats.quantiles([np.nan])["n"] == 0 and stats.quantiles([])["median"] is None


def test_best_so_far_skips_infeasible_and_follows_the_sense():
    obj = np.array([5.0, 3.0, 4.0, 1.0, 2.0, np.nan])
    feas = np.array([False, True, True, False, True, True])
    got = stats.best_so_far(obj, feas)
    np.testing.assert_array_equal(got, [np.nan, 3, 3, 3, 2, 2])  # 1.0 is infeasible
    np.testing.assert_array_equal(stats.best_so_far(obj, feas, "maximize"), [np.nan, 3, 4, 4, 4, 4])


def test_failure_share_per_value_of_a_swept_parameter():
    d = fake(["ok", "diverged", "ok", "ok", "collided", "collided", "not_run"],
             swept=[("k", [1.0, 1.0, 2.0, 2.0, 2.0, 3.0, 3.0])])
    fr = stats.failure_rates(d)
    assert fr.kinds == ["collided", "diverged"] and fr.n_done == 6
    bins = fr.rates["k"]["bins"]
    assert fr.rates["k"]["binning"] == "values"
    assert [b["bin"] for b in bins] == ["1", "2", "3"]
    assert [b["n"] for b in bins] == [2, 3, 1]  # the run not run is left out
    assert [b["rate"] for b in bins] == [0.5, pytest.approx(1 / 3), 1.0]
    assert bins[1]["causes"] == {"collided": 1, "diverged": 0}
    assert bins[2]["ci95"] == [pytest.approx(0.025), 1.0]  # 1 of 1: p^1 = 0.025
    assert bins[0]["ci95"] == pytest.approx([1 - 0.975 ** 0.5, 0.975 ** 0.5])  # 1 of 2: symmetric
    assert fr.summary == {"failure_rate": fr.rates}


def test_status_counts_causes_and_failures_by_status_alone():
    d = fake(["ok", "flipped", "diverged", "collided", "collided"],
             cause=["", "flipped", "diverged", "collided: UAVs", "collided: UAVs"],
             messages=["", "UAV 1 flipped", "left the sphere", "", ""])
    d.res.status_names = dict(enumerate(["ok", "diverged", "collided", "not_run", "flipped"]))
    st = stats.status(d)
    assert st.counts == {"ok": 1, "diverged": 1, "collided": 2, "not_run": 0, "flipped": 1}
    assert st.causes == {"flipped": 1, "diverged": 1, "collided: UAVs": 2}
    assert st.n_not_run == 0
    assert [f.run for f in st.fails] == [1, 2, 3, 4]
    assert st.fails[0].message == "UAV 1 flipped" and st.fails[1].message == "left the sphere"
    assert list(st.summary) == ["status_counts", "failure_causes", "failed_runs"]
    assert st.failed_runs["runs"] == 5 and st.failed_runs["failed"] == 4 and st.failed_runs["rate"] == 0.8
    lo, hi = st.failed_runs["ci95"]
    assert lo == pytest.approx(_binomial_limit(4, 5, 0.025, upper=False), abs=1e-10)
    assert hi == pytest.approx(_binomial_limit(4, 5, 0.025, upper=True), abs=1e-10)


def _binomial_cdf(k, n, p):
    """P(X <= k), X ~ Binomial(n, p), summed term by term."""
    return sum(math.comb(n, i) * p ** i * (1 - p) ** (n - i) for i in range(k + 1))


def _binomial_limit(k, n, tail, upper):
    """By bisection on the binomial sums: upper, the p with P(X <= k) = tail; lower, P(X >= k) = tail."""
    f = (lambda p: _binomial_cdf(k, n, p)) if upper else (lambda p: 1.0 - _binomial_cdf(k - 1, n, p))
    lo, hi = 0.0, 1.0
    for _ in range(200):  # f falls (upper) or rises (lower) with p
        mid = 0.5 * (lo + hi)
        if (f(mid) > tail) == upper:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def test_clopper_pearson_intervals_against_binomial_sums():
    # 0 of 300: (1 - p)^300 = 0.025; 300 of 300 its mirror; 3 of 300 by bisection on the sums
    assert stats.clopper_pearson(0, 300) == (0.0, pytest.approx(1 - 0.025 ** (1 / 300), abs=1e-14))
    assert stats.clopper_pearson(0, 300)[1] == pytest.approx(0.012221, abs=1e-6)
    assert stats.clopper_pearson(300, 300) == (pytest.approx(0.025 ** (1 / 300), abs=1e-14), 1.0)
    lo, hi = stats.clopper_pearson(3, 300)
    assert lo == pytest.approx(_binomial_limit(3, 300, 0.025, upper=False), abs=1e-10)
    assert hi == pytest.approx(_binomial_limit(3, 300, 0.025, upper=True), abs=1e-10)
    assert lo < 0.01 < hi
    lo, hi = stats.clopper_pearson(3, 300, 0.9)
    assert hi == pytest.approx(_binomial_limit(3, 300, 0.05, upper=True), abs=1e-10)
    assert stats.clopper_pearson(0, 0) == (None, None)


def test_bins_exact_values_then_quantile_bins_then_round_widths():
    labels, idx, kind = stats.bins_for([0.5, 2.0, 0.5, 1.0])
    assert (labels, idx.tolist(), kind) == (["0.5", "1", "2"], [0, 2, 0, 1], "values")
    labels, idx, kind = stats.bins_for(np.arange(12.0))  # 12 values > MAX_CATEGORIES
    assert kind == "quantile bins" and len(labels) == stats.N_BINS
    # edges at 11·i/6; a spread of 11 gets one decimal, and 0 is "0"
    assert labels[0] == "[0, 1.8)" and labels[-1] == "[9.2, 11.0]"
    assert np.bincount(idx).tolist() == [2, 2, 2, 2, 2, 2]
    labels, idx, kind = stats.fixed_bins([0.05, 0.3, 1.3])  # 1.3 / 0.1: 13 bins, too many
    assert kind == "bins of 0.25" and len(labels) == 6 and labels[1] == "[0.25, 0.5)"
    assert idx.tolist() == [0, 1, 5]


def test_gain_cells_medians_failures_and_uub_frames():
    k = np.array([1.0, 1.0, 2.0, 2.0, 1.0, 2.0])
    rho = np.array([0.5, 0.5, 0.5, 0.5, 1.0, 1.0])
    metric = np.array([1.0, 3.0, 10.0, 99.0, 5.0, 7.0])
    ok = np.array([True, True, True, False, True, True])
    hold = np.array([True, True, False, False, True, True])
    c = stats.gain_cells(k, rho, metric, ok, hold=hold)
    med, n, nf, uub = c.panels[0]
    np.testing.assert_array_equal(med, [[2.0, 10.0], [5.0, 7.0]])  # [rho][k]; the failed 99 is out
    assert n.tolist() == [[2, 2], [1, 1]] and nf.tolist() == [[0, 1], [0, 0]]
    assert c.failed_cells == [{"ix": 1, "iy": 0, "n": 2, "n_failed": 1}]
    assert c.uub_cells == [{"ix": 0, "iy": 0}, {"ix": 0, "iy": 1}, {"ix": 1, "iy": 1}]
    assert c.scale == ("linear", 2.0, 10.0) and not c.flat
    assert c.info()["median"] == [[2.0, 10.0], [5.0, 7.0]]
    # medians within 2 %: the colour scale is widened to ±5 % around their middle
    c = stats.gain_cells(k, rho, 100.0 + 0.1 * k, np.ones(6, bool))
    assert c.flat and c.scale[1:] == (pytest.approx(100.15 * 0.95), pytest.approx(100.15 * 1.05))


def test_best_runs_rank_by_the_better_end_and_keep_ties_in_run_order():
    mv = np.array([0.3, 0.1, np.nan, 0.3, 0.9])
    roles = {"distance_min": (mv, "metrics/distance_min", "min inter-agent distance", "m", "high")}
    d = fake(["ok", "ok", "ok", "ok", "diverged"], swept=[("k", [1.0, 2.0, 3.0, 4.0, 5.0])], roles=roles)
    b = stats.best_runs(d, "distance_min", top=3)
    assert [r["run"] for r in b.runs] == [0, 3, 1]  # 0.9 failed, NaN has no value
    assert [r["params"]["k"] for r in b.runs] == [1.0, 4.0, 2.0]
    assert b.better == "high" and b.label == "min inter-agent distance"
    d.res.ok[:] = False
    assert stats.best_runs(d, "distance_min") == stats.Skip("no_ok_value", "min inter-agent distance")


def test_every_skip_has_its_sentence():
    import re
    from slung_analysis import text
    with open(stats.__file__) as f:
        whys = set(re.findall(r'Skip\("(\w+)"', f.read()))
    assert whys and whys == set(text.SKIPS)
    assert text.skip_reason(stats.Skip("one_axis", 1)) == "needs two swept parameters; this file sweeps 1"
    d = fake(["ok"])
    assert stats.failure_rates(d) == stats.distributions(d) == stats.Skip("not_swept")


def test_default_metric_without_metrics_is_an_input_error():
    d = fake(["ok"])
    with pytest.raises(InputFileError, match="no /metrics"):
        stats.default_metric(d, None)
    assert stats.default_metric(d, "effort") == "effort"


def test_saltelli_order_is_read_from_which_column_changes():
    # base sample j: A (block 0), B (block 1), AB_1, AB_2; AB_1 takes column "b" from B
    sample = [0, 0, 0, 0, 1, 1, 1, 1]
    block = [0, 1, 2, 3, 0, 1, 2, 3]
    a = [1.0, 5.0, 1.0, 5.0, 2.0, 6.0, 2.0, 6.0]
    b = [7.0, 8.0, 8.0, 7.0, 3.0, 4.0, 4.0, 3.0]
    assert stats.saltelli_param_order([("a", a), ("b", b)], sample, block) == [1, 0]


@pytest.mark.parametrize("n_vars, panels", [(1, 1), (2, 1), (3, 3), (4, 6)])
def test_tune_region_figure_has_a_panel_per_pair_of_variables(n_vars, panels):
    """The explored region is drawn for any number of decision variables:
    objective against x for one, a panel per pair for more."""
    import matplotlib
    matplotlib.use("Agg")
    from slung_analysis import figures

    rng = np.random.default_rng(1)
    names = ["v%d" % k for k in range(n_vars)]
    t = SimpleNamespace(names=names, x={n: rng.uniform(1, 2, 12) for n in names},
                        objective=rng.uniform(0, 1, 12), feasible=np.arange(12) % 3 != 0, best=4,
                        attrs={"objective": "tracking_rms"})
    fig = figures.tune_candidates(t)
    shown = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]
    assert len(shown) == panels
    # a file without units: the labels say "dimensionless" (figures print a unit on every axis)
    labels = {(ax.get_xlabel(), ax.get_ylabel()) for ax in shown}
    d = lambda n: n + " (dimensionless)"
    if n_vars == 1:
        assert labels == {(d("v0"), d("tracking_rms"))}
    else:
        assert labels == {(d(a), d(b)) for i, a in enumerate(names) for b in names[i + 1:]}
