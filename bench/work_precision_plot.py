#!/usr/bin/env python3
"""The work-precision diagram of bench/work_precision's CSV files, as a PNG.

    work_precision_plot.py OUT.png CSV [CSV ...]

One panel per CSV (one scenario each): the worst relative error over every
metric against the CPU time per run, one line per stepper series, a filled
marker where the setting meets the accuracy bar (positions within 1e-5 m,
every metric within 1e-3 relative), a hollow one where it does not; the bar
as a dashed line and the shipped default (bs3, rates x10, 4e-6) ringed.
Exit 2 on bad input.
"""
import csv
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "analysis"))
from slung_analysis.interp import ensure_scientific_python  # noqa: E402

ensure_scientific_python()

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

METRIC_BAR = 1e-3
DEFAULT = ("bs3 rates x10", 4e-6)
STYLE = {"rk4": ("tab:gray", "s"), "dopri5": ("tab:blue", "o"), "dopri5 rates x10": ("tab:green", "D"),
         "ark4": ("tab:red", "^"), "bs3": ("tab:orange", "v"), "bs3 rates x10": ("tab:purple", "P")}
FIELDS = ("t_end", "stiffness", "series", "setting", "evaluations", "cpu_ms", "worst_rel_error", "meets")


def read(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        print("work_precision_plot: %s: %s" % (path, e.strerror), file=sys.stderr)
        sys.exit(2)
    if not rows or any(k not in rows[0] for k in FIELDS):
        print("work_precision_plot: %s: not a work_precision CSV (needs %s)" % (path, ", ".join(FIELDS)),
              file=sys.stderr)
        sys.exit(2)
    return rows


def panel(ax, rows):
    floor = 1e-8  # an exact match plots at the floor of the log axis
    for series in dict.fromkeys(r["series"] for r in rows):
        pts = [r for r in rows if r["series"] == series]
        colour, marker = STYLE.get(series, ("black", "x"))
        x = [float(r["cpu_ms"]) for r in pts]
        y = [max(float(r["worst_rel_error"]), floor) for r in pts]
        ax.plot(x, y, "-", color=colour, lw=1, label=series)
        for xi, yi, r in zip(x, y, pts):
            ax.plot(xi, yi, marker, color=colour, mfc=colour if r["meets"] == "1" else "white", ms=6)
            if r["series"] == DEFAULT[0] and abs(float(r["setting"]) - DEFAULT[1]) < 1e-12:
                ax.plot(xi, yi, "o", color="black", mfc="none", ms=14)
    ax.axhline(METRIC_BAR, color="black", ls="--", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("CPU per run (ms)")
    ax.set_ylabel("worst metric, relative error (dimensionless)")
    r0 = rows[0]
    ax.set_title("paper obstacle, t_end %s s, cables x%s" % (r0["t_end"], r0["stiffness"]))
    ax.grid(True, which="both", alpha=0.3)


def main():
    if len(sys.argv) < 3:
        print(__doc__.strip(), file=sys.stderr)
        sys.exit(2)
    out, paths = sys.argv[1], sys.argv[2:]
    tables = [read(p) for p in paths]
    # a panel a row, 7 in wide and at most 9 tall: printed at a paper's width its fonts stay >= 8 pt
    fig, axes = plt.subplots(len(tables), 1, figsize=(7.0, min(4.0 * len(tables), 9.0)), squeeze=False)
    for ax, rows in zip(axes[:, 0], tables):
        panel(ax, rows)
    axes[0][0].legend(loc="upper right", fontsize=8)
    fig.suptitle("work against precision: filled = meets 1e-5 m and 1e-3 on every metric;\nringed = default",
                 fontsize=10)
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=110)
    except OSError as e:
        print("work_precision_plot: %s: %s" % (out, e.strerror), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
