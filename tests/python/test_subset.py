"""Subset simulation through `slung run` (a spec's `subset` block) on the
simulator: on a slung-load case with P_f about 1e-2 it agrees with plain
Monte Carlo of the same distributions within the two estimates' intervals,
with a quarter of the runs; -j 1 and -j 2 write the same file; SIGKILL then
--resume writes the same file; `slung replay` reproduces a chain's row; bad
subset blocks exit 2 naming the file and the JSON path. The long comparison
is bench/subset_vs_mc.py (bench/README.md); over MPI: test_mpi_tune.py."""
import copy
import json
import math
import os
import signal
import subprocess

import h5py
import numpy as np
import pytest
from scipy import stats

from test_resume_kill import contents, freeze, journal_rows, signal_frozen, start, wait_rows

SLUNG = os.environ.get("SLUNG_BINARY")
SOURCE = os.environ.get("SLUNG_SOURCE_DIR", "")

# The paper's obstacle scenario for 10 s (lift-off and the climb, where the
# cable tension peaks), with the load mass, cable angle and inertia mismatch
# random: tension_max >= 24.5 N has P about 1e-2 (10^4 plain runs: 1.0e-2).
CASE = {
    "name": "py_subset",
    "base": {"plant": {"load": {"model": "dynamic", "mass": 0.2, "cable_length": 1.0}},
             "reference": {"kind": "min_jerk", "start": [0, 0, 0], "goal": [15, 15, 15], "duration": 20},
             "obstacles": [{"center": [8.2, 7.4, 9], "radius": 0}],
             "integration": {"t_end": 10}},
    "seed": 3,
    "random": {"samples": 500, "vary": {
        "plant.load.mass": {"normal": {"mean": 0.25, "std": 0.05, "truncate": [0.05, 0.6]}},
        "plant.load.cable_angle_deg": {"uniform": [20, 40]},
        "plant.inertia_scale": {"uniform": [0.8, 1.2]}}},
    "subset": {"fails": {"metric": "tension_max", "above": 24.5}},
}


def slung(*args, timeout=900):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    return subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def write(tmp_path, spec, name="spec.json"):
    p = tmp_path / name
    p.write_text(json.dumps(spec))
    return p


def with_samples(samples, **subset):
    s = copy.deepcopy(CASE)
    s["random"]["samples"] = samples
    s["subset"].update(subset)
    return s


def test_agrees_with_plain_monte_carlo(tmp_path):
    sub = tmp_path / "subset.h5"
    p = slung("run", write(tmp_path, CASE), "-o", sub, "-j", 2)
    assert p.returncode == 0, p.stderr
    assert "P_f = " in p.stderr and "CoV" in p.stderr
    with h5py.File(sub, "r") as f:
        g = f["subset"]
        pf, cov, runs = float(g.attrs["p_f"]), float(g.attrs["cov"]), int(g.attrs["runs"])
        assert int(f.attrs["n_runs"]) == runs == len(f["subset/level"]) == len(f["metrics/tension_max"])
        assert int(g.attrs["converged"]) == 1
        # each row's margin from its metric, -inf for a run that is not ok
        margin = f["subset/margin"][:]
        ok = f["status"][:] == 0
        assert np.array_equal(margin[ok], 24.5 - f["metrics/tension_max"][:][ok])
        assert np.all(margin[~ok] == -np.inf)
        assert np.prod(g["probability"][:]) == pytest.approx(pf, rel=1e-12)
    # plain Monte Carlo of the same distributions, another seed, four times the runs
    mc = copy.deepcopy(CASE)
    del mc["subset"]
    mc["name"], mc["seed"], mc["random"]["samples"] = "py_subset_mc", 11, 4 * runs
    out = tmp_path / "mc.h5"
    p = slung("run", write(tmp_path, mc, "mc.json"), "-o", out, "-j", 2, "--quiet")
    assert p.returncode == 0, p.stderr
    with h5py.File(out, "r") as f:
        k = int(np.sum((f["metrics/tension_max"][:] >= 24.5) | (f["status"][:] != 0)))
        n = len(f["status"])
    lo = stats.beta.ppf(0.025, k, n - k + 1) if k else 0.0  # Clopper-Pearson 95%
    hi = stats.beta.ppf(0.975, k + 1, n - k)
    # the subset estimate's 95% interval from its stated CoV (lognormal, as P_f > 0)
    s = math.sqrt(math.log(1 + cov * cov))
    sub_lo, sub_hi = pf * math.exp(-1.96 * s), pf * math.exp(1.96 * s)
    print(f"subset {pf:.4g} CoV {cov:.3f} [{sub_lo:.4g}, {sub_hi:.4g}] in {runs} runs; "
          f"Monte Carlo {k}/{n} = {k / n:.4g} [{lo:.4g}, {hi:.4g}]")
    assert 1e-3 < k / n < 5e-2, "the case is not a ~1e-2 failure probability any more"
    assert sub_lo <= hi and lo <= sub_hi, "the two intervals do not overlap"


def test_threads_give_the_same_file(tmp_path):
    spec = write(tmp_path, with_samples(100))
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    assert slung("run", spec, "-o", a, "-j", 1, "--quiet").returncode == 0
    assert slung("run", spec, "-o", b, "-j", 2, "--quiet").returncode == 0
    ca, cb = contents(a), contents(b)
    assert "subset/margin" in ca and "subset/u/0" in ca
    assert ca == cb
    info = slung("info", a)
    assert info.returncode == 0 and "subset simulation of P(tension_max >= 24.5" in info.stdout, info.stdout


def test_kill9_then_resume_is_identical(tmp_path):
    spec_json = with_samples(400)
    spec_json["base"]["integration"]["t_end"] = 30  # slower runs, so the kill lands mid-simulation
    spec = write(tmp_path, spec_json)
    ref = tmp_path / "ref.h5"
    p = slung("run", spec, "-o", ref, "-j", 2, "--quiet")
    assert p.returncode == 0, p.stderr
    with h5py.File(ref, "r") as f:
        total = int(f.attrs["n_runs"])
        assert int(f["subset"].attrs["levels"]) >= 2
    out = tmp_path / "out.h5"
    ckpt = str(out) + ".ckpt"
    proc = start(spec, out, "-j", 2, "--quiet")
    wait_rows(ckpt, proc, 450)  # into level 1's chains
    still_running = freeze(proc)
    signal_frozen(proc, signal.SIGKILL)
    proc.wait()
    assert still_running, "the simulation ended before it could be killed: the test proved nothing"
    done = journal_rows(ckpt)
    assert 450 <= done < total
    info = slung("info", ckpt)
    assert info.returncode == 0 and "unfinished subset simulation" in info.stdout, info.stdout + info.stderr
    assert f"runs done: {done} (the simulation takes at most 3640)" in info.stdout, info.stdout
    p = slung("run", spec, "-o", out, "-j", 1, "--quiet")
    assert p.returncode == 2 and "--resume" in p.stderr
    p = slung("run", spec, "-o", out, "--resume", "-j", 2)
    assert p.returncode == 0, p.stderr
    assert f"{done} from the checkpoint" in p.stderr, p.stderr
    assert contents(out) == contents(ref)
    # a row of a level-1 chain replays alone, bit for bit
    with h5py.File(ref, "r") as f:
        row = int(np.argmax(f["subset/level"][:] == 1)) + 3
    r = slung("replay", ref, "--run", row, "-o", tmp_path / "one.h5")
    assert r.returncode == 0 and "identical to the stored row: yes" in r.stdout, r.stdout + r.stderr


BAD = [
    ("no random", lambda s: s.pop("random"), "`subset`", "needs a `random` design"),
    ("grid beside", lambda s: s.update(grid={"plant.load.cable_length": [1.0, 1.2]}), "`subset`", "no `grid`"),
    ("choice", lambda s: s["random"]["vary"].update({"control.nngdac.k": {"choice": [5, 8]}}),
     "`random.vary.control.nngdac.k`", "continuous"),
    ("method", lambda s: s["random"].update(method="sobol"), "`random.method`", "monte_carlo"),
    ("p0 large", lambda s: s["subset"].update(p0=0.6), "`subset.p0`", "(0, 0.5]"),
    ("p0 x N", lambda s: s["subset"].update(p0=0.003), "`subset.p0`", "whole number"),
    ("metric", lambda s: s["subset"]["fails"].update(metric="tension_mux"), "`subset.fails.metric`", "tension_max"),
    ("both bounds", lambda s: s["subset"]["fails"].update(below=1), "`subset.fails`", "exactly one"),
    ("no bound", lambda s: s["subset"]["fails"].pop("above"), "`subset.fails`", "exactly one"),
    ("expect", lambda s: s.update(expect=[{"metric": "failure_rate", "max": 0.1}]), "`expect`", "not i.i.d."),
    ("unknown key", lambda s: s["subset"].update(samples_per_level=100), "subset", "samples_per_level"),
    ("max_levels", lambda s: s["subset"].update(max_levels=0), "`subset.max_levels`", ""),
]


@pytest.mark.parametrize("name,edit,path,words", BAD, ids=[b[0] for b in BAD])
def test_bad_subset_blocks_are_refused(tmp_path, name, edit, path, words):
    s = copy.deepcopy(CASE)
    edit(s)
    spec = write(tmp_path, s)
    for cmd in (["validate", spec], ["run", spec, "-o", tmp_path / "x.h5"]):
        p = slung(*cmd)
        assert p.returncode == 2, (name, cmd[0], p.stdout, p.stderr)
        assert str(spec) in p.stderr and path in p.stderr and words in p.stderr, (name, p.stderr)
    assert not (tmp_path / "x.h5").exists()


def test_tune_and_subset_blocks_are_not_combined(tmp_path):
    s = copy.deepcopy(CASE)
    s["tune"] = {"vary": {"control.nngdac.k": {"bounds": [4, 16]}},
                 "objective": {"metric": "tracking_rms", "statistic": "mean"}}
    spec = write(tmp_path, s)
    for cmd in ("run", "tune"):
        p = slung(cmd, spec, "-o", tmp_path / "x.h5")
        assert p.returncode == 2 and "not both" in p.stderr and str(spec) in p.stderr, (cmd, p.stderr)
    assert not (tmp_path / "x.h5").exists()


def test_dry_run_and_validate_say_the_most_runs(tmp_path):
    spec = write(tmp_path, CASE)
    for cmd in ("validate", "run"):
        p = slung(cmd, spec, *(["--dry-run"] if cmd == "run" else []))
        assert p.returncode == 0, p.stderr
        assert "subset simulation" in p.stdout and "at most 4550 runs (500 + 9 x 450)" in p.stdout, p.stdout
    p = slung("run", spec, "--shard", "1/2")
    assert p.returncode == 2 and "sharded" in p.stderr
