#!/usr/bin/env python3
"""Subset simulation against plain Monte Carlo on bench/subset_case.json
(bench/README.md "Subset simulation against plain Monte Carlo").

usage: bench/subset_vs_mc.py [--slung build/release/slung] [--out /tmp/subset_bench]
                             [--mc-runs 100000] [--big 5000] [--seeds 10] [--small 1000] [-j 2]

Runs the case's distributions as plain Monte Carlo (--mc-runs runs, another
seed) and as subset simulations: one with --big samples per level, and
--seeds independent ones (spec seeds 101, 102, ...) with --small samples per
level. Prints the Monte Carlo estimate with its Clopper-Pearson 95% interval,
each subset estimate with its stated CoV, a 95% interval from it (lognormal)
and its runs, whether the intervals overlap, and the spread of the small
estimates against their stated CoV."""
import argparse
import copy
import json
import math
import os
import subprocess
import sys
import time

import h5py
import numpy as np
from scipy import stats

HERE = os.path.dirname(os.path.abspath(__file__))


def run(slung, spec, out, threads):
    t0 = time.time()
    p = subprocess.run([slung, "run", spec, "-o", out, "-j", str(threads), "--overwrite", "--quiet"],
                       capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{spec}: exit {p.returncode}\n{p.stderr}")
    return time.time() - t0


def write(spec, path):
    with open(path, "w") as f:
        json.dump(spec, f)
    return path


def lognormal_interval(pf, cov):
    s = math.sqrt(math.log(1 + cov * cov))
    return pf * math.exp(-1.96 * s), pf * math.exp(1.96 * s)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--slung", default=os.path.join(HERE, "..", "build", "release", "slung"))
    ap.add_argument("--out", default="/tmp/subset_bench")
    ap.add_argument("--mc-runs", type=int, default=100000)
    ap.add_argument("--big", type=int, default=5000)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--small", type=int, default=1000)
    ap.add_argument("-j", type=int, default=2)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(HERE, "subset_case.json")) as f:
        case = json.load(f)
    case["base_file"] = os.path.join(HERE, case["base_file"])
    case.pop("$schema", None)
    bound = case["subset"]["fails"]["above"]

    mc = copy.deepcopy(case)
    del mc["subset"]
    mc["name"], mc["seed"], mc["random"]["samples"] = "subset_case_mc", 11, a.mc_runs
    out = os.path.join(a.out, "mc.h5")
    wall = run(a.slung, write(mc, os.path.join(a.out, "mc.json")), out, a.j)
    with h5py.File(out, "r") as f:
        k = int(np.sum((f["metrics/tension_max"][:] >= bound) | (f["status"][:] != 0)))
        n = len(f["status"])
    lo = stats.beta.ppf(0.025, k, n - k + 1) if k else 0.0
    hi = stats.beta.ppf(0.975, k + 1, n - k)
    print(f"plain Monte Carlo: {k} of {n} failed: P = {k / n:.4g}, 95% [{lo:.4g}, {hi:.4g}] "
          f"(CoV {math.sqrt((1 - k / n) / k):.3f}), {wall:.0f} s")

    def subset(samples, seed, name):
        s = copy.deepcopy(case)
        s["name"], s["seed"], s["random"]["samples"] = name, seed, samples
        out = os.path.join(a.out, name + ".h5")
        wall = run(a.slung, write(s, os.path.join(a.out, name + ".json")), out, a.j)
        with h5py.File(out, "r") as f:
            g = f["subset"].attrs
            return float(g["p_f"]), float(g["cov"]), float(g["cov_upper"]), int(g["runs"]), int(g["levels"]), wall

    pf, cov, cov_up, runs, levels, wall = subset(a.big, 3, "subset_big")
    slo, shi = lognormal_interval(pf, cov)
    overlap = slo <= hi and lo <= shi
    print(f"subset, {a.big} per level: P_f = {pf:.4g}, CoV {cov:.3f} (fully correlated {cov_up:.3f}), 95% "
          f"[{slo:.4g}, {shi:.4g}], {runs} runs in {levels} levels ({runs / n:.3f} of Monte Carlo's), {wall:.0f} s; "
          f"intervals overlap: {'yes' if overlap else 'NO'}; Monte Carlo at this CoV: "
          f"{(1 - pf) / (pf * cov * cov):.0f} runs")
    small = [subset(a.small, 100 + i, f"subset_small_{i}") for i in range(a.seeds)]
    p = np.array([x[0] for x in small])
    c = np.array([x[1] for x in small])
    r = np.array([x[3] for x in small])
    inside = sum(1 for x in small if lognormal_interval(x[0], x[1])[0] <= hi and lo <= lognormal_interval(x[0], x[1])[1])
    print(f"subset, {a.seeds} seeds x {a.small} per level: P_f " + ", ".join(f"{x:.4g}" for x in p))
    print(f"  mean {p.mean():.4g} (s.e. {p.std(ddof=1) / math.sqrt(len(p)):.2g}), empirical CoV "
          f"{p.std(ddof=1) / p.mean():.3f} against stated {c.mean():.3f}; runs {r.min()}-{r.max()} each, "
          f"{r.sum()} in all; {inside} of {a.seeds} intervals overlap Monte Carlo's")
    return 0 if overlap and runs * 5 <= n else 1


if __name__ == "__main__":
    sys.exit(main())
