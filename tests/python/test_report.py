"""slung report / analysis/report.py: every section and figure is there, and
the numbers it shows equal those computed here directly from the file with
h5py (independently of analysis/slung_analysis)."""
import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

SRC = os.environ.get("SLUNG_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
ANALYSIS = os.path.join(SRC, "analysis")
PY = os.environ.get("SLUNG_PYTHON", sys.executable)
BIN = os.environ.get("SLUNG_BINARY")
sys.path.insert(0, ANALYSIS)

SECTIONS = ["overview", "status", "failures", "boundary", "distributions", "gain_map", "uub", "best",
            "obstacle", "spearman", "sobol", "morris"]


def run_report(h5, out, *extra, via_cli=False):
    if via_cli:
        cmd = [BIN, "report", str(h5), "-o", str(out)] + list(extra)
    else:
        cmd = [PY, os.path.join(ANALYSIS, "report.py"), str(h5), "-o", str(out)] + list(extra)
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


# ----------------------------------------------------- direct computations
def direct(h5):
    """The numbers a report must show, computed straight from the file."""
    with h5py.File(h5, "r") as f:
        enum = h5py.check_enum_dtype(f["status"].dtype)
        names = {v: k for k, v in enum.items()}
        code = f["status"][()]
        status = np.array([names[int(c)] for c in code])
        ok = status == "ok"  # the simulator decides (flipped, not_delivered are failures)
        done = status != "not_run"
        varied = json.loads(f.attrs["varied_params"])
        metrics = {k: f["metrics"][k][()] for k in f["metrics"]}
        units = {k: f["metrics"][k].attrs["units"] for k in f["metrics"]}
        uub = {k: f["uub"][k][()] for k in f["uub"]}
        params = {}
        for p in varied:
            if "params/" + p in f:
                params[p] = f["params/" + p][()]
        r_uav = f["params/metrics.uav_radius"][()] if "params/metrics.uav_radius" in f else None
    # failure kinds: collided split by what touched (clearance < 0: obstacle;
    # distance < 2 r_uav: the UAVs; with tilt > 90°: after a flip)
    n = len(status)
    clear = np.fmin.reduce([metrics.get(k, np.full(n, np.nan)) for k in
                            ("clearance_min_uav", "clearance_min_load", "clearance_min_cable")])
    cause = np.array([s if s not in ("ok", "not_run") else "" for s in status], dtype=object)
    for i in np.flatnonzero(status == "collided"):
        if clear[i] < 0:
            cause[i] = "collided: obstacle"
        elif r_uav is not None and metrics["distance_min"][i] < 2 * r_uav[i]:
            cause[i] = ("collided: UAVs, flipped" if metrics["tilt_max"][i] > np.pi / 2
                        else "collided: UAVs")
    return dict(status=status, ok=ok, done=done, names=names, varied=varied, metrics=metrics,
                units=units, uub=uub, params=params, cause=cause)


def to_deg(d, name):
    v = d["metrics"][name].astype(float)
    return np.degrees(v) if d["units"][name] in ("rad", b"rad") else v


def check_numbers(h5, s, tracking="tracking_settled_max"):
    d = direct(h5)
    n = len(d["status"])
    assert s["n_runs"] == n
    # status counts
    for name in d["names"].values():
        assert s["status_counts"][name] == int(np.sum(d["status"] == name)), name
    assert sum(s["status_counts"].values()) == n
    # failure rate per value of each swept scalar parameter with few values
    for p, v in d["params"].items():
        if p.startswith("_") or v.ndim != 1 or not 2 <= len(np.unique(v)) <= 10:
            continue
        bins = s["failure_rate"][p]["bins"]
        assert len(bins) == len(np.unique(v))
        for b, val in zip(bins, np.unique(v)):
            m = (v == val) & d["done"]
            assert b["n"] == int(m.sum())
            assert b["n_failed"] == int(np.sum(~d["ok"][m]))
            assert b["rate"] == pytest.approx(np.mean(~d["ok"][m]))
            for kind, c in b["kinds"].items():
                assert c == int(np.sum(d["status"][m] == kind))
    # quantiles of the settled tracking error over ok runs
    x = d["metrics"][tracking][d["ok"]]
    x = x[np.isfinite(x)]
    q = s["quantiles"]["tracking_settled"]
    assert q["n"] == x.size
    if x.size:
        np.testing.assert_allclose([q["min"], q["q25"], q["median"], q["q75"], q["max"]],
                                   [x.min(), *np.quantile(x, [0.25, 0.5, 0.75]), x.max()], rtol=1e-12)
    # swing quantiles (degrees in the report), of the settled window: the
    # after-lift-off maximum reads the angle of the load dragged on the ground
    y = to_deg(d, "swing_max_settled")[d["ok"]]
    y = y[np.isfinite(y)]
    assert s["quantiles"]["swing_max"]["column"] == "metrics/swing_max_settled"
    assert s["quantiles"]["swing_max"]["median"] == pytest.approx(np.median(y), rel=1e-12)
    # failure kinds, and per value of a few-valued parameter
    want = {}
    for c in d["cause"][~d["ok"] & d["done"]]:
        want[c] = want.get(c, 0) + 1
    assert s["failure_causes"] == want
    for p, v in d["params"].items():
        if p.startswith("_") or v.ndim != 1 or not 2 <= len(np.unique(v)) <= 10:
            continue
        for b, val in zip(s["failure_rate"][p]["bins"], np.unique(v)):
            m = (v == val) & d["done"]
            for kind, c in b["causes"].items():
                assert c == int(np.sum(d["cause"][m] == kind)), (p, val, kind)
            # medians per value of each main metric over ok runs
            x = d["metrics"]["tracking_settled_max"][m & d["ok"]]
            x = x[np.isfinite(x)]
            got = s["distributions"][p]["tracking_settled"][list(np.unique(v)).index(val)]["median"]
            assert (got is None) == (x.size == 0)
            if x.size:
                assert got == pytest.approx(np.median(x))
    # a failure figure only when something failed (empty bars say nothing)
    if s["figures_drawn"]:  # a report with --no-figures lists none
        assert ("failure_rate.png" in s["figures"]) == bool(want)
    # best run by the default metric among ok runs: the settled tracking error
    # (lowest), or for a study that varies only the obstacle the clearance (highest)
    obstacle_only = all(p.startswith("obstacles.") for p in d["varied"] if not p.startswith("_"))
    if s["best"]["metric"] == "clearance_min":
        assert obstacle_only
        t = -np.fmin.reduce([d["metrics"][k] for k in ("clearance_min_uav", "clearance_min_load",
                                                       "clearance_min_cable") if k in d["metrics"]])
    else:
        assert s["best"]["metric"] == "tracking_settled" and not obstacle_only
        t = d["metrics"][tracking]
    cand = np.flatnonzero(d["ok"] & np.isfinite(t))
    if cand.size:
        best = cand[np.argmin(t[cand])]
        sign = -1 if s["best"]["metric"] == "clearance_min" else 1
        assert s["best"]["runs"][0]["run"] == int(best)
        assert s["best"]["runs"][0]["value"] == pytest.approx(sign * t[best])
        vals = [sign * r["value"] for r in s["best"]["runs"]]
        assert vals == sorted(vals)
        assert len(vals) == min(10, cand.size)
    # runs where the UUB conditions hold and a measurement exceeds its bound
    u = d["uub"]
    hold = u["conditions_hold"] > 0.5
    with np.errstate(invalid="ignore"):
        viol = hold & ((u["e1_settled_max"] > u["B_s"]) | (u["r_settled_max"] > u["B_s"]) |
                       (u["phi_settled_max"] > u["phi_bound"]))
    assert s["uub"]["n_conditions_hold"] == int(hold.sum())
    assert s["uub"]["n_violations"] == int(viol.sum())
    assert s["uub"]["violations"] == np.flatnonzero(viol).tolist()
    for c in ("cond_lambda_C", "cond_delta_gt_gamma", "cond_k_ge_k_min"):
        assert s["uub"]["conditions"][c]["n_hold"] == int(np.sum((u[c] > 0.5) & d["done"])), c
    if "lambda_min_C" in u:
        assert s["uub"]["conditions"]["cond_lambda_C"]["margin"]["min"] == \
            pytest.approx(np.nanmin(u["lambda_min_C"][d["done"]]))
    # the UUB figure exists exactly when some run has a finite positive bound
    with np.errstate(invalid="ignore"):
        plottable = np.isfinite(u["B_s"]) & (u["B_s"] > 0) & (u["e1_settled_max"] > 0)
    assert s["uub"]["figure"] == bool(plottable.any())
    if s["figures_drawn"]:
        assert ("uub.png" in s["figures"]) == bool(plottable.any())
    # the best runs say whether the conditions hold where that can matter:
    # a gain is swept or some run satisfies them
    gains = hold.any() or any(p in d["params"] for p in
                              ("control.nngdac.k", "control.nngdac.rho", "control.nngdac.delta"))
    for row in s["best"]["runs"]:
        assert ("uub_conditions" in row) == gains
        if gains:
            assert row["uub_conditions"] == bool(hold[row["run"]])
    return d


def check_files(out, s):
    for name in ("report.html", "report.md", "summary.json"):
        assert os.path.getsize(os.path.join(out, name)) > 200, name
    assert s["sections"] == SECTIONS
    md = open(os.path.join(out, "report.md")).read()
    html = open(os.path.join(out, "report.html")).read()
    for fig in s["figures"]:
        path = os.path.join(out, fig)
        assert os.path.getsize(path) > 5000, fig
        with open(path, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
        assert "](%s)" % fig in md
    assert html.count("data:image/png;base64,") == len(s["figures"])
    assert "src='" + "status_counts.png" not in html  # embedded, self-contained
    for key, reason in s["skipped"].items():
        assert ("Skipped: %s" % reason) in md


# ------------------------------------------------- real sweeps made by the tool
BASE = {"integration": {"t_end": 12}, "reference": {"goal": [3, 3, 3], "duration": 6},
        "control": {"nngdac": {"delta": 3}}}
SPECS = {
    # k = 2, rho = 0.3 lets the UAVs collide with each other: a failed cell
    "grid": {"name": "report_grid", "base": dict(BASE, obstacles=[{"center": [1.5, 2.2, 1.5], "radius": 0.2}]),
             "grid": {"control.nngdac.k": [2, 8, 14], "control.nngdac.rho": [0.3, 1.0, 3.0]},
             "output": {"trajectories": {"runs": "first:2"}}},
    "random": {"name": "report_random",
               "base": dict(BASE, obstacles=[{"center": [1.5, 2.2, 1.5], "radius": 0.2}]),
               "random": {"samples": 24, "method": "lhs", "seed": 5, "vary": {
                   "plant.load.mass": {"uniform": [0.05, 0.4]},
                   "obstacles.0.center": {"normal": {"mean": [1.5, 2.0, 1.5], "std": 0.4}}}}},
    "saltelli": {"name": "report_saltelli", "base": BASE,
                 "random": {"samples": 16, "method": "saltelli", "seed": 5, "vary": {
                     "control.nngdac.k": {"uniform": [4, 14]},
                     "control.nngdac.rho": {"uniform": [0.5, 2]},
                     "plant.load.mass": {"uniform": [0.1, 0.3]}}}},
}


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    if not BIN:
        pytest.skip("SLUNG_BINARY is not set (ctest sets it)")
    root = tmp_path_factory.mktemp("real")
    files = {}
    for key, spec in SPECS.items():
        sp = root / ("%s.json" % key)
        sp.write_text(json.dumps(spec))
        files[key] = root / ("%s.h5" % key)
        p = subprocess.run([BIN, "run", str(sp), "-o", str(files[key]), "-j", "2", "--quiet"],
                           capture_output=True, text=True, timeout=600)
        assert p.returncode == 0, p.stdout + p.stderr
    return files


def direct_clearance(h5):
    with h5py.File(h5, "r") as f:
        cols = [f["metrics"][k][()] for k in ("clearance_min_uav", "clearance_min_load", "clearance_min_cable")
                if k in f["metrics"]]
    return np.fmin.reduce(cols)


def test_real_grid_report_via_cli(real, tmp_path):
    s = run_report(real["grid"], tmp_path, via_cli=True)
    check_files(tmp_path, s)
    d = check_numbers(real["grid"], s)
    assert set(s["skipped"]) == {"obstacle", "spearman", "sobol", "morris", "boundary"}
    assert s["status_counts"]["ok"] < 9  # the spec makes at least one failure
    # k = 2, rho = 0.3: the UAVs touch each other, not the obstacle
    assert set(s["failure_causes"]) <= {"collided: UAVs", "collided: UAVs, flipped", "flipped"}
    gm = s["gain_map"]
    k, rho = d["params"]["control.nngdac.k"], d["params"]["control.nngdac.rho"]
    want = [(a, b, int(np.sum((k == kv) & (rho == rv) & ~d["ok"])))
            for b, rv in enumerate(np.unique(rho)) for a, kv in enumerate(np.unique(k))]
    want = sorted((a, b, n) for a, b, n in want if n)
    assert sorted((c["ix"], c["iy"], c["n_failed"]) for c in gm["failed_cells"]) == want
    assert want  # the gain map has a failed cell to mark
    t = d["metrics"]["tracking_settled_max"]
    for a, kv in enumerate(np.unique(k)):
        for b, rv in enumerate(np.unique(rho)):
            m = (k == kv) & (rho == rv) & d["ok"]
            got = gm["median"][b][a]
            assert (got is None) == (not m.any())
            if m.any():
                assert got == pytest.approx(np.median(t[m]))


def test_real_random_report(real, tmp_path):
    from scipy.stats import spearmanr
    s = run_report(real["random"], tmp_path)
    check_files(tmp_path, s)
    d = check_numbers(real["random"], s)
    assert {"spearman", "obstacle"}.isdisjoint(s["skipped"])
    m = d["ok"]
    v = d["params"]["plant.load.mass"]
    for col, role in (("tracking_settled_max", "tracking_settled"), ("tension_max", "tension_max")):
        x = d["metrics"][col]
        mm = m & np.isfinite(x)
        assert s["spearman"]["plant.load.mass"][role] == pytest.approx(spearmanr(v[mm], x[mm])[0])
    c = direct_clearance(real["random"])
    assert s["obstacle"]["min"] == pytest.approx(np.nanmin(c))
    assert s["obstacle"]["n_negative"] == int(np.sum(c < 0))


def test_real_saltelli_report(real, tmp_path):
    import sensitivity
    s = run_report(real["saltelli"], tmp_path)
    check_files(tmp_path, s)
    check_numbers(real["saltelli"], s)
    assert "sobol" not in s["skipped"]
    # no obstacle: the clearance has no finite value and no panel anywhere
    assert "clearance_min" not in s["sobol"] and "clearance_min" not in s["quantiles"]
    assert set(s["sobol"]) == {"tracking_settled", "swing_max", "distance_min", "tension_max", "effort"}
    with h5py.File(real["saltelli"], "r") as f:
        j = f["params/_saltelli.sample"][()]
        blk = f["params/_saltelli.block"][()]
        t = f["metrics/tracking_settled_max"][()]
        X = np.column_stack([f["params/" + p][()] for p in
                             ("control.nngdac.k", "control.nngdac.rho", "plant.load.mass")])
    n = j.max() + 1
    A = {jj: t[(j == jj) & (blk == 0)][0] for jj in range(n)}
    B = {jj: t[(j == jj) & (blk == 1)][0] for jj in range(n)}
    fA = np.array([A[jj] for jj in range(n)])
    fB = np.array([B[jj] for jj in range(n)])
    fAB = np.full((n, 3), np.nan)
    for r in np.flatnonzero(blk >= 2):
        ra = np.flatnonzero((j == j[r]) & (blk == 0))[0]
        i = int(blk[r]) - 2  # spec.hpp: block 1 + i is AB_i, i = 1..d in `vary` order
        assert set(np.flatnonzero(X[r] != X[ra])) <= {i}  # AB_i differs from A in column i only
        fAB[j[r], i] = t[r]
    want = sensitivity.sobol_indices(fA, fB, fAB, n_boot=0)
    got = s["sobol"]["tracking_settled"]["params"]
    for i, p in enumerate(("control.nngdac.k", "control.nngdac.rho", "plant.load.mass")):
        assert got[p]["S1"] == pytest.approx(want["S1"][i])
        assert got[p]["ST"] == pytest.approx(want["ST"][i])


def test_real_plot_and_cli_errors(real, tmp_path):
    p = subprocess.run([BIN, "plot", str(real["grid"]), "-o", str(tmp_path / "p"), "--run", "1"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert len(list((tmp_path / "p").glob("*.png"))) == 7  # plot_run.FIGURES
    p = subprocess.run([BIN, "plot", str(real["grid"]), "-o", str(tmp_path / "q"), "--run", "5"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "runs with trajectories: 0, 1" in p.stderr, p.stderr
    p = subprocess.run([BIN, "report", str(tmp_path / "missing.h5"), "-o", str(tmp_path / "r")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "missing.h5" in p.stderr
    p = subprocess.run([BIN, "report", str(real["grid"]), "-o", str(tmp_path / "r"), "--metric", "bogus"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "bogus" in p.stderr and "tracking_settled_max" in p.stderr
