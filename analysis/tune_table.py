#!/usr/bin/env python3
"""README's table of gain sets on one tuning study's runs: each (k, rho,
delta) is evaluated on the study's inner runs and its out-of-sample check by
a one-candidate `slung tune` (the same seeds), and the 90% quantile of the
objective metric, the largest tension and the UUB conditions are printed as
a Markdown table.

    /usr/bin/python3 analysis/tune_table.py SLUNG SPEC.json "paper:8,1,0.01" "tuned:6.42,2.14,0.001" ...
"""
import json
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np


def evaluate(slung, spec, gains, work):
    s = json.loads(json.dumps(spec))
    base_dir = os.path.dirname(os.path.abspath(SPEC_PATH))
    if "base_file" in s:
        s["base_file"] = os.path.join(base_dir, s["base_file"])
    s.pop("$schema", None)
    for path, value in zip(("control.nngdac.k", "control.nngdac.rho", "control.nngdac.delta"), gains):
        s["tune"]["vary"][path]["start"] = value
    s["tune"]["max_evaluations"] = 1
    s["tune"]["algorithm"] = "cobyla"
    for key in ("refine", "global_share", "population"):
        s["tune"].pop(key, None)
    p = os.path.join(work, "one.json")
    with open(p, "w") as f:
        json.dump(s, f)
    out = os.path.join(work, "one.h5")
    r = subprocess.run([slung, "tune", p, "-o", out, "--overwrite", "-q"], capture_output=True, text=True)
    if r.returncode not in (0, 3, 4):
        sys.exit("slung tune failed: " + r.stderr)
    with h5py.File(out, "r") as f:
        sample = f["tune"]["sample"][()]
        m = f["metrics"]
        status = f["status"][()]
        metric = s["tune"]["objective"]["metric"]
        q90 = [np.quantile(m[metric][()][sample == k], 0.9) for k in (0, 1)]
        tmax = [np.max(m["tension_max"][()][sample == k]) for k in (0, 1)]
        fail = [np.mean(status[sample == k] != 0) for k in (0, 1)]
        cond = [np.min(f["uub"]["conditions_hold"][()][sample == k]) for k in (0, 1)]
    return q90, tmax, fail, cond


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    slung, SPEC_PATH = sys.argv[1], sys.argv[2]
    with open(SPEC_PATH) as f:
        spec = json.load(f)
    print("| gains (k, ρ, δ) | q90 in / out of sample | max tension in / out | failed in / out | UUB conditions |")
    print("| --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as work:
        for item in sys.argv[3:]:
            label, values = item.split(":")
            gains = [float(v) for v in values.split(",")]
            q90, tmax, fail, cond = evaluate(slung, spec, gains, work)
            print("| %s (%s) | %.3g / %.3g mm | %.1f / %.1f N | %.0f%% / %.0f%% | %s |" % (
                label, ", ".join("%g" % g for g in gains), 1e3 * q90[0], 1e3 * q90[1], tmax[0], tmax[1],
                100 * fail[0], 100 * fail[1], "yes" if min(cond) == 1 else "no"))
