"""report.py on synthetic files that follow the layout contract (every design:
grid, random, saltelli), and the gain map's marking of failed cells. The
numbers are checked against direct h5py computations (test_report.py).
Tests that read only numbers run the report with --no-figures (drawing is
most of its time); test_report.py and test_report_layout.py draw them."""
import os
import re
import subprocess
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_report import ANALYSIS, PY, check_files, check_numbers, run_report  # noqa: E402

sys.path.insert(0, ANALYSIS)


def numbers(h5, out, *extra, via_cli=False):
    """summary.json of a report that draws no figure."""
    s = run_report(h5, out, "--no-figures", *extra, via_cli=via_cli)
    assert s["figures"] == [] and s["figures_drawn"] is False
    assert "](" not in open(os.path.join(out, "report.md")).read()  # no link to a PNG not written
    return s


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    from slung_analysis import synthetic as syn
    root = tmp_path_factory.mktemp("synthetic")
    files = {}
    for design in ("grid", "grid3", "random", "saltelli"):
        files[design] = root / ("%s.h5" % design)
        syn.write_results(str(files[design]), design, seed=4)
    return files


def test_grid_report_numbers(synthetic, tmp_path):
    s = numbers(synthetic["grid"], tmp_path)
    check_files(tmp_path, s)
    d = check_numbers(synthetic["grid"], s)
    assert s["uub"]["n_violations"] == 2  # the synthetic file has two, by construction
    assert set(s["skipped"]) == {"obstacle", "spearman", "sobol", "morris", "boundary"}
    gm = s["gain_map"]
    assert gm["axes"] == ["control.nngdac.k", "control.nngdac.rho"]
    # medians per cell equal the medians computed directly
    k, rho = d["params"]["control.nngdac.k"], d["params"]["control.nngdac.rho"]
    t = d["metrics"]["tracking_settled_max"]
    for a, kv in enumerate(np.unique(k)):
        for b, rv in enumerate(np.unique(rho)):
            m = (k == kv) & (rho == rv)
            okm = m & d["ok"]
            want = np.median(t[okm]) if okm.any() else None
            got = gm["median"][b][a]
            assert (got is None) == (want is None)
            if want is not None:
                assert got == pytest.approx(want)
            assert gm["n_failed"][b][a] == int(np.sum(m & d["done"] & ~d["ok"]))


def test_random_report_has_spearman_and_obstacle(synthetic, tmp_path):
    from scipy.stats import spearmanr
    s = numbers(synthetic["random"], tmp_path)
    check_files(tmp_path, s)
    d = check_numbers(synthetic["random"], s)
    assert "spearman" not in s["skipped"] and "obstacle" not in s["skipped"]
    v = d["params"]["plant.load.mass"]
    t = d["metrics"]["tracking_settled_max"]
    m = d["ok"]
    assert s["spearman"]["plant.load.mass"]["tracking_settled"] == pytest.approx(spearmanr(v[m], t[m])[0])
    c = np.fmin(d["metrics"]["clearance_min_uav"], d["metrics"]["clearance_min_load"])
    assert s["obstacle"]["min"] == pytest.approx(np.nanmin(c))


def test_saltelli_report_has_sobol(synthetic, tmp_path):
    s = numbers(synthetic["saltelli"], tmp_path)
    check_files(tmp_path, s)
    check_numbers(synthetic["saltelli"], s)
    sob = s["sobol"]["tracking_settled"]
    assert set(sob["params"]) == {"control.nngdac.k", "control.nngdac.rho", "plant.load.mass"}
    for v in sob["params"].values():
        assert v["S1_ci"][0] <= v["S1_ci"][1] and v["ST_ci"][0] <= v["ST_ci"][1]
    # the synthetic tracking error is 0.08 (1 + m) / (k rho): m matters least
    st = {p: v["ST"] for p, v in sob["params"].items()}
    assert st["plant.load.mass"] < min(st["control.nngdac.k"], st["control.nngdac.rho"])


def test_gain_map_marks_failed_cells():
    import matplotlib
    matplotlib.use("Agg")
    import report
    k = np.repeat([1.0, 2.0, 3.0], 4)
    rho = np.tile(np.repeat([0.5, 1.0], 2), 3)
    metric = k * rho
    ok = np.ones(12, bool)
    ok[[0, 1]] = False   # cell (k=1, rho=0.5): all failed
    ok[10] = False       # cell (k=3, rho=1.0): one of two failed
    fig, info = report.gain_map_figure(k, rho, metric, ok, ["k", "rho"], "m")
    ax = fig.axes[0]
    hatched = {(round(p.get_x() + 0.5), round(p.get_y() + 0.5)): p.get_hatch()
               for p in ax.patches if p.get_hatch()}
    assert hatched == {(0, 0): "xx", (2, 1): "///"}
    assert [(c["ix"], c["iy"], c["n_failed"]) for c in info["failed_cells"]] == [(0, 0, 2), (2, 1, 1)]
    assert info["median"][0][0] is None
    assert info["median"][1][2] == pytest.approx(3.0)  # the surviving run of (3, 1.0)
    texts = [t.get_text() for t in ax.texts]
    assert "no ok run\n2/2 failed" in texts and "3\n1/2 failed" in texts


def test_bad_input_exit_2(synthetic, tmp_path):
    rep = os.path.join(ANALYSIS, "report.py")
    for args, needle in ((["/nonexistent.h5"], "no such file"),
                         ([str(synthetic["grid"]), "--metric", "nope"], "no column"),
                         ([str(synthetic["grid"]), "--axes", "a,b"], "not a swept parameter")):
        p = subprocess.run([PY, rep] + args + ["-o", str(tmp_path)], capture_output=True, text=True)
        assert p.returncode == 2 and needle in p.stderr, p.stderr


def test_metric_and_axes_options(synthetic, tmp_path):
    # through `slung report`, which passes each option on
    s = numbers(synthetic["grid"], tmp_path, "--metric", "effort", "--axes",
                "control.nngdac.rho,control.nngdac.k", "--top", "3", via_cli=True)
    assert s["gain_map"]["metric"] == "effort"
    assert s["gain_map"]["axes"] == ["control.nngdac.rho", "control.nngdac.k"]
    assert len(s["best"]["runs"]) == 3


def test_no_figures_gives_the_numbers_and_text_of_the_full_report(synthetic, tmp_path):
    full = run_report(synthetic["random"], tmp_path / "full")
    check_files(tmp_path / "full", full)
    bare = numbers(synthetic["random"], tmp_path / "bare")
    assert full["figures"] and full["figures_drawn"] is True
    for k in ("figures", "figures_drawn"):
        del full[k], bare[k]
    assert bare == full
    def prose(d):  # report.md without its figures (a link and the blank line after it)
        return re.sub(r"!\[[^\n]*\n\n", "", open(d / "report.md").read())
    assert prose(tmp_path / "bare") == prose(tmp_path / "full")


def test_grid3_gain_map_has_one_panel_per_delta(synthetic, tmp_path):
    s = numbers(synthetic["grid3"], tmp_path)
    check_files(tmp_path, s)
    d = check_numbers(synthetic["grid3"], s)
    gm = s["gain_map"]
    # the file's spec lists delta first (canonical order): the paper's order wins
    assert gm["axes"] == ["control.nngdac.k", "control.nngdac.rho", "control.nngdac.delta"]
    assert gm["z_labels"] == ["0.01", "3"]
    k, rho, dl = (d["params"]["control.nngdac." + p] for p in ("k", "rho", "delta"))
    t = d["metrics"]["tracking_settled_max"]
    for c, dv in enumerate(np.unique(dl)):
        for a, kv in enumerate(np.unique(k)):
            for b, rv in enumerate(np.unique(rho)):
                m = (k == kv) & (rho == rv) & (dl == dv)
                okm = m & d["ok"]
                got = gm["median"][c][b][a]
                assert (got is None) == (not okm.any())
                if okm.any():
                    assert got == pytest.approx(np.median(t[okm]))
                assert gm["n_failed"][c][b][a] == int(np.sum(m & ~d["ok"]))
    want = sorted((a, b, c) for c, dv in enumerate(np.unique(dl)) for a, kv in enumerate(np.unique(k))
                  for b, rv in enumerate(np.unique(rho))
                  if np.any((k == kv) & (rho == rv) & (dl == dv) & ~d["ok"]))
    assert sorted((x["ix"], x["iy"], x["iz"]) for x in gm["failed_cells"]) == want and want
    # green frames: cells whose runs all satisfy the UUB conditions
    hold = d["uub"]["conditions_hold"] > 0.5
    want = sorted((a, b, c) for c, dv in enumerate(np.unique(dl)) for a, kv in enumerate(np.unique(k))
                  for b, rv in enumerate(np.unique(rho))
                  if np.all(hold[(k == kv) & (rho == rv) & (dl == dv)]))
    assert sorted((x["ix"], x["iy"], x["iz"]) for x in gm["uub_cells"]) == want and want
    assert gm["pooled_over"] == []


def test_gain_map_panels_and_uub_frames():
    import matplotlib
    matplotlib.use("Agg")
    import report
    k = np.tile(np.repeat([1.0, 2.0], 2), 3)
    rho = np.tile([0.5, 1.0], 6)
    z = np.repeat([10.0, 20.0, 30.0], 4)
    metric = k * rho * z
    ok = np.ones(12, bool)
    ok[5] = False  # z = 20, k = 1, rho = 1
    hold = z > 25
    fig, info = report.gain_map_figure(k, rho, metric, ok, ["k", "rho", "z"], "m", vz=z, hold=hold)
    heat = [ax for ax in fig.axes if ax.get_images()]
    assert [ax.get_title() for ax in heat] == ["z = 10", "z = 20", "z = 30"]
    # one colour scale for all panels
    assert len({(im.norm.vmin, im.norm.vmax) for ax in heat for im in ax.get_images()}) == 1
    assert info["median"][2][1][1] == pytest.approx(2 * 1 * 30)
    assert [(c["ix"], c["iy"], c["iz"]) for c in info["failed_cells"]] == [(0, 1, 1)]
    assert sorted((c["ix"], c["iy"], c["iz"]) for c in info["uub_cells"]) == \
        [(0, 0, 2), (0, 1, 2), (1, 0, 2), (1, 1, 2)]
    frames = [p for p in heat[2].patches if p.get_edgecolor()[:3] != (1.0, 0.0, 0.0)]
    assert len(frames) == 4 and not any(p.get_hatch() for p in frames)
    assert not any(p for ax in heat[:2] for p in ax.patches if not p.get_hatch())


def test_uub_without_a_finite_bound_has_no_empty_figure(tmp_path):
    import h5py
    from slung_analysis import synthetic as syn
    h5 = tmp_path / "nobound.h5"
    syn.write_results(str(h5), "grid", seed=4)
    with h5py.File(h5, "r+") as f:
        for c in ("B_s", "B_37", "phi_bound"):
            f["uub"][c][...] = np.nan
        f["uub"]["conditions_hold"][...] = 0.0
        f["uub"]["cond_lambda_C"][...] = 0.0
    s = run_report(h5, tmp_path / "r")
    check_files(tmp_path / "r", s)
    check_numbers(h5, s)
    assert "uub.png" not in s["figures"] and s["uub"]["figure"] is False
    md = open(tmp_path / "r" / "report.md").read()
    assert "there is no figure" in md
    assert "green frame" not in md  # no cell satisfies the conditions


def test_obstacle_distance_from_the_reference_path(synthetic, tmp_path):
    import h5py
    s = numbers(synthetic["random"], tmp_path)
    with h5py.File(synthetic["random"], "r") as f:
        c = f["params/obstacles.0.center"][()]
    # the reference runs along (0,0,0) -> (15,15,15); UAV 2 is offset by (1,0,0)
    def seg(p, a, b):
        t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0, 1)
        return np.linalg.norm(p - a - t * (b - a))
    want = np.array([min(seg(p, np.zeros(3), np.full(3, 15.0)),
                         seg(p, np.array([1.0, 0, 0]), np.array([16.0, 15, 15]))) for p in c])
    pd = s["obstacle"]["path_distance"]
    width = float(pd["binning"].split()[-1])
    idx = np.floor(want / width).astype(int)
    assert [b["n"] for b in pd["bins"]] == [int(np.sum(idx == i)) for i in range(len(pd["bins"]))]
    fails = np.array([b["n_failed"] for b in pd["bins"]])
    assert fails.sum() == sum(v for k, v in s["failure_causes"].items())
    assert s["failure_causes"].get("collided: obstacle", 0) > 0  # the synthetic file has some


def test_gain_map_does_not_stretch_colours_over_equal_medians():
    import matplotlib
    matplotlib.use("Agg")
    import report
    k = np.repeat([1.0, 2.0, 3.0], 2)
    rho = np.tile([0.5, 1.0], 3)
    metric = 0.00916 + 1e-6 * k  # like the settled error of an obstacle study: all equal
    fig, info = report.gain_map_figure(k, rho, metric, np.ones(6, bool), ["k", "rho"], "m")
    im = fig.axes[0].get_images()[0]
    assert info["flat_scale"]
    assert im.norm.vmax - im.norm.vmin == pytest.approx(0.1 * np.mean([metric.min(), metric.max()]))
    fig, info = report.gain_map_figure(k, rho, k * rho, np.ones(6, bool), ["k", "rho"], "m")
    assert not info["flat_scale"]
    assert fig.axes[0].get_images()[0].norm.vmin == pytest.approx(0.5)


def test_obstacle_study_ranks_by_clearance(tmp_path):
    import h5py
    from slung_analysis import synthetic as syn
    h5 = tmp_path / "obst.h5"
    syn.write_results(str(h5), "random", seed=4)
    with h5py.File(h5, "r+") as f:
        f.attrs["varied_params"] = '["obstacles.0.center"]'
    s = numbers(h5, tmp_path / "r")
    assert s["best"]["metric"] == "clearance_min" and s["best"]["better"] == "high"
    assert s["gain_map"]["metric"] == "clearance_min"
    vals = [r["value"] for r in s["best"]["runs"]]
    assert vals == sorted(vals, reverse=True)


def test_bin_labels_are_readable():
    import report
    v = np.random.default_rng(0).normal(0.0, 0.5, 200)  # a wind component around 0
    labels, idx, kind = report.bins_for(v)
    assert kind == "quantile bins" and len(labels) == report.N_BINS
    assert not any("e-" in lab or "e+" in lab for lab in labels), labels
    assert all(lab.count(".") <= 2 for lab in labels)
    labels, _, _ = report.bins_for(np.linspace(0.8, 1.2, 50))
    assert labels[0].startswith("[0.800, ")  # the spread 0.4 needs three decimals


def test_failed_runs_far_from_the_obstacle_sit_at_the_top(tmp_path):
    import h5py
    from slung_analysis import synthetic as syn
    h5 = tmp_path / "far.h5"
    syn.write_results(str(h5), "random", seed=4)
    with h5py.File(h5, "r+") as f:
        st = f["status"][()]
        bad = np.flatnonzero(st != 0)[:3]
        for name in ("clearance_min_uav", "clearance_min_load"):
            c = f["metrics"][name][()]
            c[bad] = 40.0  # lost control early: the partial run never came close
            f["metrics"][name][...] = c
        cl = np.fmin(f["metrics/clearance_min_uav"][()], f["metrics/clearance_min_load"][()])
        ok = st == 0
    s = numbers(h5, tmp_path / "r")
    top = 1.25 * np.nanmax(cl[ok])
    assert s["obstacle"]["n_drawn_at_top"] == int(np.sum(cl > top)) >= 3


def test_the_report_counts_failures_by_status_alone(synthetic, tmp_path):
    # an ok run with a large tilt stays ok (the simulator decides: a flip is status flipped);
    # flipped and not_delivered runs fail, read by the names of the file's enum
    import shutil
    import h5py
    from slung_analysis import synthetic as syn
    h5 = tmp_path / "statuses.h5"
    shutil.copy(synthetic["grid"], h5)
    with h5py.File(h5, "r+") as f:
        ok_runs = np.flatnonzero(f["status"][()] == 0)
        f["metrics/tilt_max"][ok_runs[:2]] = np.radians(175.0)
        code = f["status"][()]
        code[ok_runs[2:4]] = [syn.STATUSES.index("flipped"), syn.STATUSES.index("not_delivered")]
        f["status"][...] = code
    s = numbers(h5, tmp_path / "report")
    check_numbers(h5, s)
    assert "flipped_ok" not in s
    assert s["status_counts"]["ok"] == len(ok_runs) - 2
    assert s["failure_causes"]["flipped"] == 1 and s["failure_causes"]["not_delivered"] == 1
    assert s["failed_runs"]["failed"] == int(np.count_nonzero(code != 0))


def test_uub_conditions_met_without_a_network_are_called_vacuous(synthetic, tmp_path):
    # m = 0 and no bias neuron: γ = 0, so δ > γ holds trivially (rbf_neurons.json has such runs)
    import shutil
    import h5py
    h5 = tmp_path / "nn_off.h5"
    shutil.copy(synthetic["grid"], h5)
    with h5py.File(h5, "r+") as f:
        n = f["status"].shape[0]
        hold = f["uub/conditions_hold"][()] > 0.5
        assert hold.any()
        f.create_dataset("params/control.rbf.neurons", data=np.where(hold, 0, 25).astype(np.int64))
        f.create_dataset("params/control.rbf.bias", data=np.zeros(n, dtype=np.uint8))
    s = numbers(h5, tmp_path / "report")
    assert s["uub_hold_without_network"] == int(np.count_nonzero(hold))
    assert "have no network" in (tmp_path / "report" / "report.md").read_text()


@pytest.mark.parametrize("rule", ["k", "k_or_rho"])
def test_failure_indicator_sobol_end_to_end(rule, tmp_path):
    """A synthetic Saltelli file whose runs fail by a rule with known indicator
    indices (tests/python/test_sobol.py derives them), through the report's summary.json.
    k ~ U(4, 12), rho ~ U(0.5, 2), mass ~ U(0.05, 0.4): k > 8 is u1 > 1/2, rho > 1.25 is u2 > 1/2.
    1{u1 > 1/2}: S = ST = (1, 0, 0). 1{u1 > 1/2 or u2 > 1/2}: S = (1/3, 1/3, 0), ST = (2/3, 2/3, 0)."""
    from slung_analysis import synthetic as syn
    if rule == "k":
        fails = lambda p: p["control.nngdac.k"] > 8.0
        S, ST = [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]
    else:
        fails = lambda p: (p["control.nngdac.k"] > 8.0) | (p["control.nngdac.rho"] > 1.25)
        S, ST = [1 / 3, 1 / 3, 0.0], [2 / 3, 2 / 3, 0.0]
    h5 = tmp_path / "salt.h5"
    d = syn.write_results(str(h5), "saltelli", seed=5, n_base=2048, fails=fails)
    s = numbers(h5, tmp_path / "r")
    fs = s["sobol_failure"]
    assert fs["n_failed"] == int(np.count_nonzero(d["status"] != 0)) > 0
    assert fs["n_base"] == 2048 and fs["n_used"] == 2048 and fs["n_dropped"] == 0
    names = ["control.nngdac.k", "control.nngdac.rho", "plant.load.mass"]
    for i, p in enumerate(names):
        v = fs["params"][p]
        # Monte Carlo points (not QMC): N = 2048 gives S1 within ±0.06
        assert v["S1"] == pytest.approx(S[i], abs=0.06), (p, v)
        assert v["ST"] == pytest.approx(ST[i], abs=0.06), (p, v)
        assert v["ST_ci"][0] - 0.02 <= ST[i] <= v["ST_ci"][1] + 0.02, (p, v)
    # the ranking in Spearman ρ agrees: mass has none
    rho = s["spearman_failure"]["params"]
    assert abs(rho["plant.load.mass"]) < 0.05 < rho["control.nngdac.k"]
    # every metric's Sobol entry says what it dropped: metrics here are all finite
    for role, e in s["sobol"].items():
        assert e["n_dropped"] == 0 and e["dropped_rows"] == {"failed": 0, "ok": 0, "not_run": 0, "missing": 0}


def test_sobol_and_spearman_dropped_counts(synthetic, tmp_path):
    """NaN metrics in a few runs: each index counts the runs (Spearman) or base
    samples (Sobol: any of a sample's d + 2 rows) it dropped, and why."""
    import shutil
    import h5py
    for design in ("saltelli", "random"):
        h5 = tmp_path / ("%s.h5" % design)
        shutil.copy(synthetic[design], h5)
        with h5py.File(h5, "a") as f:
            t = f["metrics/tracking_settled_max"]
            v = t[()]
            st = f["status"][()]
            ok_rows = np.flatnonzero(st == 0)[:3]
            bad_rows = np.flatnonzero(st != 0)[:2]
            v[ok_rows] = np.nan
            v[bad_rows] = np.nan
            t[...] = v
            if design == "saltelli":
                j = f["params/_saltelli.sample"][()]
        s = numbers(h5, tmp_path / design)
        if design == "saltelli":
            e = s["sobol"]["tracking_settled"]
            assert e["n_dropped"] == len(set(j[np.r_[ok_rows, bad_rows]].tolist()))
            assert e["n_used"] + e["n_dropped"] == e["n_base"] == j.max() + 1
            assert e["dropped_rows"] == {"failed": len(bad_rows), "ok": len(ok_rows), "not_run": 0, "missing": 0}
            md = open(tmp_path / design / "report.md").read()
            assert "%d in failed runs, %d in ok runs" % (len(bad_rows), len(ok_rows)) in md
        else:
            e = s["spearman_runs"]["tracking_settled"]
            nf = int(np.count_nonzero(st != 0))
            assert e == {"n_used": len(st) - nf - len(ok_rows), "n_dropped": nf + len(ok_rows),
                         "failed": nf, "nonfinite": len(ok_rows)}


def test_morris_report_end_to_end(tmp_path):
    """A synthetic Morris file (p = 4: levels 0, 1/3, 2/3, 1, Δ = 2/3) whose runs
    fail when k > 8, i.e. u_k > 1/2: every step of k goes 0 ↔ 2/3 or 1/3 ↔ 1 and
    crosses 1/2, so each k effect of the failure indicator is +1/Δ = 1.5
    (μ = μ* = 1.5, σ = 0) and the others 0. A metric linear in a parameter's unit
    coordinate has EE = its coefficient."""
    import h5py
    from slung_analysis import synthetic as syn
    h5 = tmp_path / "morris.h5"
    syn.write_results(str(h5), "morris", seed=2, n_base=12, fails=lambda p: p["control.nngdac.k"] > 8.0)
    with h5py.File(h5, "a") as f:  # effort = 3 u_k − 2 u_mass: EE 3 and −2
        k, m = f["params/control.nngdac.k"][()], f["params/plant.load.mass"][()]
        f["metrics/effort"][...] = 3 * (k - 4) / 8 - 2 * (m - 0.05) / 0.35
    s = numbers(h5, tmp_path / "r")
    assert "morris" not in s["skipped"] and "spearman" in s["skipped"]
    mo = s["morris"]
    assert mo["factors"] == ["control.nngdac.k", "control.nngdac.rho", "plant.load.mass"]
    assert mo["trajectories"] == 12 and mo["levels"] == 4 and mo["delta"] == pytest.approx(2 / 3)
    fk = mo["failure"]["factors"]
    assert fk["control.nngdac.k"]["mu_star"] == pytest.approx(1.5)
    assert fk["control.nngdac.k"]["mu"] == pytest.approx(1.5)
    assert fk["control.nngdac.k"]["sigma"] == pytest.approx(0, abs=1e-12)
    for p in ("control.nngdac.rho", "plant.load.mass"):
        assert fk[p]["mu_star"] == 0 and fk[p]["n_used"] == 12
    e = mo["metrics"]["effort"]
    assert e["control.nngdac.k"]["mu"] == pytest.approx(3.0)
    assert e["plant.load.mass"]["mu"] == pytest.approx(-2.0)
    assert e["control.nngdac.rho"]["mu_star"] == pytest.approx(0, abs=1e-12)
    md = open(tmp_path / "r" / "report.md").read()
    assert "Which parameters make it fail: the elementary effects" in md


def test_morris_report_groups(tmp_path):
    """Groups (random.groups) are named in the report; a group {k, rho} that holds
    the failing k gets every switch (μ* = 1.5), the mass none."""
    from slung_analysis import synthetic as syn
    h5 = tmp_path / "morris_g.h5"
    syn.write_results(str(h5), "morris", seed=3, n_base=10, fails=lambda p: p["control.nngdac.k"] > 8.0,
                      groups={"gains": ["control.nngdac.k", "control.nngdac.rho"]})
    s = numbers(h5, tmp_path / "r")
    mo = s["morris"]
    assert mo["factors"] == ["gains", "plant.load.mass"]
    assert mo["members"]["gains"] == ["control.nngdac.k", "control.nngdac.rho"]
    assert mo["failure"]["factors"]["gains"]["mu_star"] == pytest.approx(1.5)
    assert mo["failure"]["factors"]["plant.load.mass"]["mu_star"] == 0
    assert "read μ* only" in open(tmp_path / "r" / "report.md").read()


def _boundary_file(tmp_path, design="grid", n_outer=1, subset=None):
    from slung_analysis import synthetic as syn
    h5 = tmp_path / ("b_%s_%d.h5" % (design, n_outer))
    d = syn.write_results(str(h5), design, seed=4)
    b = syn.add_boundary(str(h5), n_outer, subset=subset)
    return h5, d, b


@pytest.mark.parametrize("n_outer", [1, 2])
def test_where_it_fails_section(tmp_path, n_outer):
    """The /boundary group (synthetic.add_boundary: edge 0.2 + 0.02 (k − 4)
    [+ 0.05 (rho − 0.5)] kg) read back point by point, with its special points."""
    from slung_analysis import synthetic as syn
    h5, d, b = _boundary_file(tmp_path, n_outer=n_outer, subset=(1.2e-3, 0.25, 4000) if n_outer == 1 else None)
    s = numbers(h5, tmp_path / "r")
    assert s["sections"].index("boundary") == s["sections"].index("failures") + 1
    assert "boundary" not in s["skipped"]
    bd = s["boundary"]
    assert bd["axis"] == "plant.load.mass" and bd["axis_units"] == "kg" and bd["fails"] == "status not ok"
    assert bd["n_points"] == b["n"] and bd["n_nonmonotone"] == 1 and bd["n_brackets"] == len(b["brackets"]["point"])
    assert bd["n_fail_at_start"] == 1 and bd["n_no_failure"] == 1
    assert bd["outer"] == sorted(b["outer"])
    for i, pt in enumerate(bd["points"]):
        for key in ("last_ok", "first_failed", "edge"):
            want = b[key][i]
            assert (pt[key] is None) == (not np.isfinite(want)), (i, key)
            if np.isfinite(want):
                assert pt[key] == pytest.approx(want)
        assert pt["monotone"] == bool(b["monotone"][i]) and pt["changes"] == b["changes"][i]
        k = pt["outer"]["control.nngdac.k"]
        rho = pt["outer"].get("control.nngdac.rho")
        if pt["edge"] is not None:  # the edge brackets the synthetic boundary within the tolerance
            assert abs(pt["edge"] - syn.boundary_edge(k, rho)) < 0.005
    fins = [syn.boundary_edge(p["outer"]["control.nngdac.k"], p["outer"].get("control.nngdac.rho"))
            for p in bd["points"] if p["edge"] is not None]
    assert bd["edge_min"] == pytest.approx(min(fins), abs=0.005)
    md = open(tmp_path / "r" / "report.md").read()
    assert "## Where it fails" in md and "failed → ok" in md
    assert md.count("| 2 | ") >= 3  # the non-monotone point's three brackets are listed
    if n_outer == 1:
        assert s["subset"] == {"P_f": pytest.approx(1.2e-3), "cov": pytest.approx(0.25), "runs": 4000}
        assert "P_f = 0.0012 ± 3.00e-04" in md
    else:
        assert "subset" not in s
    assert s["failure_drivers"] == []  # a grid: no failure-indicator indices
    assert bd["runs"] == 19 * b["n"]
    assert "a grid of the tolerance's resolution over the range would take %d" % (111 * b["n"]) in md


def test_where_it_fails_names_the_drivers(tmp_path):
    """With runs of a random design the section lists the parameters that drive
    failure by the failure indicator's Spearman ρ, strongest |ρ| first, as the
    Spearman section has them; /boundary points that are not one Saltelli design
    (rows of a saltelli file, points of their own) give no edge indices."""
    h5, d, b = _boundary_file(tmp_path, design="random")
    s = numbers(h5, tmp_path / "r")
    dr = s["failure_drivers"]
    sf = s["spearman_failure"]["params"]
    assert [x["param"] for x in dr] == sorted(sf, key=lambda p: -abs(sf[p]))[:5]
    assert dr[0]["value"] == pytest.approx(sf[dr[0]["param"]])
    assert "The parameters that drive failure" in open(tmp_path / "r" / "report.md").read()
    h5, d, b = _boundary_file(tmp_path, design="saltelli")
    s = numbers(h5, tmp_path / "s")
    assert "edge_sensitivity" not in s and s["failure_drivers"] == []
    assert s["skipped"]["sobol"].startswith("a boundary search")


def test_first_failed_runs_list_their_parameters(synthetic, tmp_path):
    numbers(synthetic["grid"], tmp_path)
    md = open(tmp_path / "report.md").read()
    head = "| run | kind | control.nngdac.k | control.nngdac.rho | message |"
    assert head in md
    from slung_analysis.results import Results
    res = Results(str(synthetic["grid"]))
    first = int(np.flatnonzero(res.failed)[0])
    k, rho = res.param("control.nngdac.k")[first], res.param("control.nngdac.rho")[first]
    res.close()
    after = md[md.index(head):].splitlines()[2]
    assert after.startswith("| %d | " % first) and "| %g | %g |" % (k, rho) in after, after


def test_boundary_layout():
    """One outer parameter: a line; two: a map; an angle grid beside a zip of
    two gain sets (sweeps/load_capacity.json): the angle on x, a series per gain set."""
    from slung_analysis.figures import boundary_layout
    ang = np.tile(np.arange(15, 61, 5.0), 2)
    k, rho = np.repeat([8.0, 6.4], 10), np.repeat([1.0, 2.1], 10)
    assert boundary_layout([])[0] == "none"
    assert boundary_layout([("a", ang, "deg")]) == ("line", 0)
    assert boundary_layout([("a", ang, "deg"), ("k", k, "1/s")])[0] == "map"
    lay = boundary_layout([("k", k, "1/s"), ("a", ang, "deg"), ("rho", rho, "1/s")])
    assert lay[0] == "series" and lay[1] == 1 and lay[2] == [0, 2] and lay[4] == [(8.0, 1.0), (6.4, 2.1)]
    assert boundary_layout([("a", ang, ""), ("b", np.arange(20.0), ""), ("c", np.arange(20.0) ** 2, "")])[0] == "panels"


@pytest.mark.parametrize("design", ["saltelli", "morris"])
def test_edge_sensitivity_of_the_outer_design(tmp_path, design):
    """Points of a Saltelli or Morris design with the edge 0.2 + 0.1 u_k + 0.05 u_rho
    (u: the unit coordinate; mass plays no part). Sobol of a linear additive
    output: S_T = (0.1², 0.05², 0)/(0.1² + 0.05²) = (0.8, 0.2, 0). Morris: EE = the
    coefficients exactly, μ* = (0.1, 0.05, 0)."""
    from slung_analysis import synthetic as syn
    h5 = tmp_path / (design + ".h5")
    syn.write_results(str(h5), design, seed=6, n_base=1024 if design == "saltelli" else 8)
    uk = lambda p: (p["control.nngdac.k"] - 4) / 8
    ur = lambda p: (p["control.nngdac.rho"] - 0.5) / 1.5
    syn.add_boundary_over_rows(str(h5), lambda p: 0.2 + 0.1 * uk(p) + 0.05 * ur(p))
    s = numbers(h5, tmp_path / "r")
    assert s["skipped"].get(design if design == "morris" else "sobol", "").startswith("a boundary search")
    e = s["edge_sensitivity"]
    assert e["method"] == ("sobol" if design == "saltelli" else "morris") and e["output"] == "edge"
    if design == "saltelli":
        st = {p: v["ST"] for p, v in e["params"].items()}
        assert st["control.nngdac.k"] == pytest.approx(0.8, abs=0.06)
        assert st["control.nngdac.rho"] == pytest.approx(0.2, abs=0.06)
        assert st["plant.load.mass"] == pytest.approx(0.0, abs=1e-12)
    else:
        ms = {p: v["mu_star"] for p, v in e["factors"].items()}
        assert ms["control.nngdac.k"] == pytest.approx(0.1)
        assert ms["control.nngdac.rho"] == pytest.approx(0.05)
        assert ms["plant.load.mass"] == pytest.approx(0.0, abs=1e-12)
    assert s["failure_drivers"][0]["param"] == "control.nngdac.k"
    assert "move the boundary" in open(tmp_path / "r" / "report.md").read()
