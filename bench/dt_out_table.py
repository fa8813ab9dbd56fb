#!/usr/bin/env python3
"""The table of bench/README.md "Metrics between samples": extrema, events
and counts of bench/dt_out_convergence.json's runs by stepper, cable
stiffness and dt_out (Debian's python3-h5py: run with /usr/bin/python3).

    build/release/slung run bench/dt_out_convergence.json -o /tmp/conv.h5 -j 2
    /usr/bin/python3 bench/dt_out_table.py /tmp/conv.h5
"""
import sys

import h5py

NAMES = ["tension_max", "tension_max_uav1", "tension_max_time", "liftoff_time", "slack_events",
         "swing_max_lifted", "u1_max", "tilt_max", "clearance_min_uav"]


def text(v):
    return v.decode() if isinstance(v, bytes) else v


def main(path):
    with h5py.File(path, "r") as f:
        p, m = f["params"], f["metrics"]
        stepper = [text(v) for v in p["integration.stepper"][()]]
        k = p["plant.load.cable_stiffness"][()]
        dt = p["integration.dt_out"][()]
        cols = {n: m[n][()] for n in NAMES if n in m}  # a file of an older slung lacks tension_max_time
        print("| stepper | k_c (N/m) | dt_out (ms) | " + " | ".join(NAMES) + " |")
        print("|" + "---|" * (3 + len(NAMES)))
        for i in sorted(range(len(stepper)), key=lambda i: (stepper[i], k[i], -dt[i])):
            print("| %s | %g | %g | " % (stepper[i], k[i], 1e3 * dt[i]) +
                  " | ".join("%.6g" % cols[n][i] if n in cols else "—" for n in NAMES) + " |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
