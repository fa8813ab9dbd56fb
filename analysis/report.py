#!/usr/bin/env python3
"""Robustness, gain-map, sensitivity and UUB report of a slung sweep file.

    report.py FILE.h5 -o DIR [--metric NAME] [--axes P1,P2] [--top K]

Writes DIR/report.html (self-contained: figures embedded as base64 PNG),
DIR/report.md (links the PNGs next to it), DIR/*.png and DIR/summary.json
(every number shown, for tests and scripts). Sections that do not apply to
the file are listed with a one-line reason. Exit 2 on bad input.
"""
import argparse
import base64
import html
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slung_analysis.interp import ensure_scientific_python  # noqa: E402

ensure_scientific_python()

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.transforms as mtransforms  # noqa: E402

# numpy's warnings are silenced only where a NaN is expected
# (slung_analysis.columns.nan_expected), not for the whole process.
from matplotlib.patches import Rectangle  # noqa: E402
import numpy as np  # noqa: E402

import sensitivity  # noqa: E402
from slung_analysis import columns  # noqa: E402
from slung_analysis.results import FLIPPED_OK, InputFileError, Results  # noqa: E402

MAX_CATEGORIES = 10  # a parameter with more distinct values is binned
N_BINS = 6           # quantile bins for continuous parameters
MAX_FACETS = 8       # a third gain-map axis with at most this many values: one panel each
GAIN_ORDER = ["control.nngdac.k", "control.nngdac.rho", "control.nngdac.delta"]  # MODEL.md §4.1


# ------------------------------------------------------------------ helpers
def jnum(x):
    """JSON-safe number (NaN/inf → None)."""
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def fmt(x, digits=4):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "–"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if x == 0:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 1e-3:
        return "%.*e" % (digits - 1, x)
    return "%.*g" % (digits, x)


def quantiles(v):
    """The five-number summary used everywhere (numpy's default linear quantiles)."""
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"n": 0, "min": None, "q25": None, "median": None, "q75": None, "max": None}
    q = np.quantile(v, [0.25, 0.5, 0.75])
    return {"n": int(v.size), "min": jnum(v.min()), "q25": jnum(q[0]), "median": jnum(q[1]),
            "q75": jnum(q[2]), "max": jnum(v.max())}


def edge_fmt(x, edges):
    """A bin edge with as many decimals as the spread of all edges needs
    (3.38e-04 next to 0.473 reads as noise; 0.000 does not)."""
    span = float(np.max(edges) - np.min(edges))
    if not np.isfinite(span) or span <= 0 or max(abs(float(np.max(edges))), abs(float(np.min(edges)))) >= 1e5:
        return fmt(x, 3)
    dec = int(max(0, 2 - np.floor(np.log10(span))))
    t = "%.*f" % (dec, x)
    return "0" if float(t) == 0 else t


def bins_for(values):
    """(labels, index per run, kind): a parameter's runs grouped into bins,
    exact values when there are few, else quantile bins [lo, hi)."""
    v = np.asarray(values)
    if v.dtype.kind in "OSUb" or v.dtype == np.uint8:
        keys = [x.decode() if isinstance(x, bytes) else str(x) for x in v.tolist()]
        uniq = sorted(set(keys))
        idx = np.array([uniq.index(k) for k in keys])
        return uniq, idx, "categorical"
    v = v.astype(float)
    uniq = np.unique(v[np.isfinite(v)])
    if uniq.size <= MAX_CATEGORIES:
        idx = np.searchsorted(uniq, v)
        return [fmt(u) for u in uniq], idx, "values"
    edges = np.unique(np.quantile(v[np.isfinite(v)], np.linspace(0, 1, N_BINS + 1)))
    idx = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, len(edges) - 2)
    labels = ["[%s, %s%s" % (edge_fmt(edges[k], edges), edge_fmt(edges[k + 1], edges),
                             "]" if k == len(edges) - 2 else ")") for k in range(len(edges) - 1)]
    return labels, idx, "quantile bins"


def fixed_bins(values, max_bins=12):
    """(labels, index per run, kind): bins [lo, hi) of a round width from 0
    (distances: where failures start matters more than equal counts)."""
    v = np.asarray(values, float)
    top = np.nanmax(v) if np.isfinite(v).any() else 1.0
    width = next(w for w in (0.1, 0.25, 0.5, 1, 2, 5, 10, 25, 50, 100, np.inf) if top / w < max_bins)
    if not np.isfinite(width):
        return bins_for(values)
    nb = int(np.floor(top / width)) + 1
    idx = np.clip(np.floor(v / width), 0, nb - 1).astype(int)
    labels = ["[%s, %s)" % (fmt(k * width, 3), fmt((k + 1) * width, 3)) for k in range(nb)]
    return labels, idx, "bins of %s" % fmt(width)


def short(label):
    """A parameter path for tick labels: drop a leading `control.`/`plant.`
    (always, so that labels of one axis look alike)."""
    for head in ("control.", "plant."):
        if label.startswith(head):
            return label[len(head):]
    return label


# collisions in shades of red: light = UAV contact, dark = after a flip
CAUSE_COLORS = {"collided: obstacle": "tab:red", "collided: UAVs": "#ff9896",
                "collided: UAVs, flipped": "#7f0000", FLIPPED_OK: "#3d0c5c"}


def cause_color(c):
    return CAUSE_COLORS.get(c) or STATUS_COLORS.get(c.split(":")[0], "tab:red")


STATUS_COLORS = {"ok": "tab:green", "diverged": "tab:purple", "collided": "tab:red",
                 "step_failed": "tab:brown", "timeout": "tab:gray", "cable_overstretched": "tab:orange",
                 "invalid": "black", "not_run": "lightgray"}


class Section:
    def __init__(self, key, title):
        self.key, self.title = key, title
        self.blocks = []  # ("p", text) | ("table", header, rows) | ("fig", file, caption)
        self.skipped = None

    def p(self, text):
        self.blocks.append(("p", text))

    def table(self, header, rows):
        self.blocks.append(("table", header, rows))

    def fig(self, name, caption):
        self.blocks.append(("fig", name, caption))

    def skip(self, reason):
        self.skipped = reason


class Report:
    def __init__(self, res, outdir, metric=None, axes=None, top=10):
        self.res, self.outdir, self.top = res, outdir, top
        self.metric_arg, self.axes_arg = metric, axes
        self.sections = []
        self.summary = {"file": os.path.abspath(res.path), "spec_name": res.spec_name,
                        "n_runs": res.n_runs, "n_uav": res.n_uav, "varied_params": res.varied,
                        "design": sorted(res.design_kinds()), "skipped": {}, "figures": []}
        self.swept = res.swept_columns()
        self.roles = {}
        self.empty_roles = []  # in the file but without a finite value (no obstacle: no clearance)
        for role, spec in columns.MAIN_METRICS.items():
            v, src = res.role(role)
            if v is None:
                continue
            if np.isfinite(v).any():
                self.roles[role] = (v, src, spec[1], spec[2], spec[5])
            else:
                self.empty_roles.append(role)
        self.cause = res.failure_causes()
        # UUB marks in the gain map and best runs only where they can say
        # something: a gain is swept or some run satisfies the conditions
        cond = res.role("conditions")[0]
        self.hold = None if cond is None else cond > 0.5
        self.uub_relevant = self.hold is not None and (
            bool(np.any(self.hold)) or any(lab in GAIN_ORDER for lab, _ in self.swept))

    def plabel(self, lab):
        """Axis label of a swept parameter, with its unit."""
        u = self.res.param_unit(lab)
        return "%s (%s)" % (lab, u) if u else lab

    def section(self, key, title):
        s = Section(key, title)
        self.sections.append(s)
        return s

    def savefig(self, fig, name):
        fig.savefig(os.path.join(self.outdir, name), dpi=100)
        plt.close(fig)
        self.summary["figures"].append(name)
        return name

    # ------------------------------------------------------------ sections
    def overview(self):
        r = self.res
        s = self.section("overview", "Overview")
        s.p("File `%s`: %d runs of %d UAVs; spec `%s`; design: %s." % (
            os.path.basename(r.path), r.n_runs, r.n_uav, r.spec_name or "?",
            ", ".join(sorted(r.design_kinds())) or "single run"))
        a = r.attrs
        s.p("Tool %s (git %s), created %s." % tuple(
            (v.decode() if isinstance(v, bytes) else str(v)) for v in
            (a.get("tool_version", "?"), a.get("git_sha", "?"), a.get("created", "?"))))
        if self.swept:
            s.table(["swept parameter", "distinct values", "min", "max"],
                    [[lab, len(np.unique(v)), fmt(np.min(v)) if v.dtype.kind in "fiu" else "",
                      fmt(np.max(v)) if v.dtype.kind in "fiu" else ""] for lab, v in self.swept])
        rows, qs = [], {}
        for role, (v, src, lab, unit, _b) in self.roles.items():
            q = quantiles(v[r.ok])
            qs[role] = dict(q, column=src, units=unit)
            rows.append([lab, unit, src, q["n"]] + [fmt(q[k]) for k in
                                                    ("min", "q25", "median", "q75", "max")])
        self.summary["quantiles"] = qs
        if rows:
            s.p("Main metrics over the runs with status `ok` (linear-interpolated quantiles):")
            s.table(["metric", "unit", "column", "n", "min", "25 %", "median", "75 %", "max"], rows)
        missing = [k for k in columns.MAIN_METRICS if k not in self.roles and k not in self.empty_roles]
        if missing:
            s.p("Not in this file: %s (see analysis/slung_analysis/columns.py)." % ", ".join(missing))
        if self.empty_roles:
            s.p("No finite value in any run, left out of every figure: %s%s." % (
                ", ".join(columns.MAIN_METRICS[k][1] for k in self.empty_roles),
                " (the scenario has no obstacle)" if "clearance_min" in self.empty_roles else ""))

    def tuning(self):
        """`slung tune` files: the search, the best candidate in and out of sample."""
        f = self.res.f
        if "tune" not in f:
            return
        t = f["tune"]
        s = self.section("tuning", "Tuning")
        a = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in t.attrs.items()}
        obj = t["objective"][()]
        feas = t["feasible"][()].astype(bool)
        names = json.loads(a["variables"])
        x = {n: t["x"][n][()] for n in names}
        cons = json.loads(a["constraints"])
        best = int(a["best_candidate"])
        n = obj.size
        s.p("%d candidates (%d feasible) x %d inner runs, %s (%d NLopt calls), stopped by: %s. Objective: %s, %s." % (
            n, int(feas.sum()), int(a["inner_runs"]), a["algorithm"], int(a["calls"]), a["stop_reason"],
            a["objective"], a["sense"]))
        rows = [[name, fmt(x[name][best])] for name in names]
        s.table(["decision variable", "best candidate %d%s" % (best, "" if feas[best] else " (infeasible)")], rows)
        oos = t["out_of_sample"].attrs if "out_of_sample" in t else None
        fig_rows = [[a["objective"], fmt(obj[best]), fmt(oos["objective"]) if oos is not None else ""]]
        for k, c in enumerate(cons):
            fig_rows.append([c, fmt(t["constraints"][str(k)][best]),
                             fmt(oos["constraint.%d" % k]) if oos is not None else ""])
        s.table(["", "in sample (%d runs)" % int(a["inner_runs"]),
                 "out of sample (%d runs)" % int(oos["runs"]) if oos is not None else "out of sample (none)"], fig_rows)
        self.summary["tuning"] = {"best": best, "best_feasible": bool(feas[best]),
                                  "x": {k: jnum(v[best]) for k, v in x.items()},
                                  "objective": jnum(obj[best]),
                                  "objective_out_of_sample": jnum(oos["objective"]) if oos is not None else None}
        sign = -1.0 if a["sense"] == "maximize" else 1.0
        best_so_far = np.full(n, np.nan)
        cur = np.nan
        for i in range(n):
            if feas[i] and np.isfinite(obj[i]) and not (sign * obj[i] >= sign * cur):
                cur = obj[i]
            best_so_far[i] = cur
        idx = np.arange(n)
        fig, axs = plt.subplots(1, 2, figsize=(11, 4))
        axs[0].plot(idx[feas], obj[feas], "o", ms=4, color="tab:blue", label="feasible")
        axs[0].plot(idx[~feas], obj[~feas], "x", ms=4, color="tab:red", label="infeasible")
        axs[0].step(idx, best_so_far, where="post", color="k", lw=1, label="best feasible so far")
        axs[0].set_xlabel("candidate (evaluation order)")
        axs[0].set_ylabel(a["objective"])
        axs[0].legend(fontsize=8)
        for name in names:
            v = x[name]
            lo, hi = np.min(v), np.max(v)
            axs[1].plot(idx, (v - lo) / (hi - lo) if hi > lo else 0 * v, lw=1, label="%s [%s, %s]" % (name, fmt(lo), fmt(hi)))
        axs[1].set_xlabel("candidate")
        axs[1].set_ylabel("decision variable, scaled to its explored range")
        axs[1].legend(fontsize=7)
        fig.tight_layout()
        s.fig(self.savefig(fig, "tune_progress.png"),
              "Left: objective of each candidate, feasible (o) or not (x), and the best feasible so far. "
              "Right: the path of the decision variables.")
        if len(names) >= 2:
            fig, ax = plt.subplots(figsize=(6, 5))
            a0, a1 = x[names[0]], x[names[1]]
            sc = ax.scatter(a0[feas], a1[feas], c=obj[feas], s=20, cmap="viridis", label="feasible")
            ax.scatter(a0[~feas], a1[~feas], c="tab:red", marker="x", s=20, label="infeasible")
            ax.scatter([a0[best]], [a1[best]], facecolors="none", edgecolors="k", s=120, label="best")
            if feas.any():
                fig.colorbar(sc, ax=ax, label=a["objective"])
            for ax_set, name in ((ax.set_xscale, names[0]), (ax.set_yscale, names[1])):
                v = x[name]
                if np.all(v > 0) and np.max(v) / np.min(v) > 10:
                    ax_set("log")
            ax.set_xlabel(names[0])
            ax.set_ylabel(names[1])
            ax.legend(fontsize=8)
            fig.tight_layout()
            s.fig(self.savefig(fig, "tune_candidates.png"),
                  "The candidates over the first two decision variables, coloured by the objective.")

    def status_counts(self):
        r = self.res
        s = self.section("status", "Status counts")
        names = [r.status_names[k] for k in sorted(r.status_names)]
        counts = {n: int(np.count_nonzero(r.status == n)) for n in names}
        self.summary["status_counts"] = counts
        s.table(["status", "runs", "share"],
                [[n, c, "%.1f %%" % (100.0 * c / max(r.n_runs, 1))] for n, c in counts.items()
                 if c or n == "ok"])
        fig, ax = plt.subplots(figsize=(7, 3.2))
        shown = [n for n in names if counts[n]] or ["ok"]
        ax.bar(shown, [counts[n] for n in shown], color=[STATUS_COLORS.get(n, "tab:red") for n in shown])
        for i, n in enumerate(shown):
            ax.text(i, counts[n], str(counts[n]), ha="center", va="bottom")
        ax.set_ylabel("runs")
        ax.set_title("Run status (%d runs)" % r.n_runs)
        fig.tight_layout()
        s.fig(self.savefig(fig, "status_counts.png"), "Runs by status.")
        tilt = r.column("tilt_max")[0] if "tilt_max" in r.metric_names() else None  # deg

        def message(i):
            if r.flipped_ok[i] and tilt is not None:
                return ("max tilt %.0f° (status ok)" % tilt[i]) + ("; " + r.messages[i] if r.messages[i] else "")
            return r.messages[i]
        fails = [(i, r.status[i], message(i)) for i in np.flatnonzero(r.failed)]
        if not r.done.all():
            s.p("%d runs were not run (an unfinished sweep: `slung run --resume` completes it); "
                "they are left out of every section." % np.count_nonzero(~r.done))
        causes = {}
        for c in self.cause[r.failed]:
            causes[c] = causes.get(c, 0) + 1
        self.summary["failure_causes"] = causes
        n_flipped_ok = int(np.count_nonzero(r.flipped_ok))
        self.summary["flipped_ok"] = n_flipped_ok
        if n_flipped_ok:
            s.p("%d run(s) ended with status `ok` although a UAV had flipped (max tilt > 90°): "
                "it crashed without leaving divergence_radius or touching anything. They count as "
                "failed, of kind `%s`, in every section below (and are left out of the "
                "distributions of `ok` runs)." % (n_flipped_ok, FLIPPED_OK))
        if causes:
            s.p("Failure kinds. `collided` is split by what the metrics say touched: the obstacle "
                "(clearance of a UAV, the load or a cable < 0), the UAVs each other (inter-agent "
                "distance < 2·uav_radius), and of those the runs where a UAV had flipped first "
                "(max tilt > 90°: it lost its attitude; the contact only ended the run). "
                "`%s`: status `ok`, but a UAV flipped." % FLIPPED_OK)
            s.table(["failure kind", "runs", "share of all runs"],
                    [[c, n, "%.1f %%" % (100.0 * n / max(r.n_runs, 1))]
                     for c, n in sorted(causes.items(), key=lambda kv: -kv[1])])
        if fails:
            s.p("First failed runs (run, kind, message):")
            s.table(["run", "kind", "message"], [[i, self.cause[i], m] for i, st, m in fails[:self.top]])

    def failure_rates(self):
        r = self.res
        s = self.section("failures", "Failure rate against each swept parameter")
        if not self.swept:
            s.skip("no parameter is swept")
            return
        kinds = [n for n in sorted(set(r.status.tolist())) if n not in ("ok", "not_run")]
        causes = sorted(set(self.cause[r.failed].tolist()))
        out = {}
        for lab, v in self.swept:
            labels, idx, kind = bins_for(v)
            rows = []
            for b, bl in enumerate(labels):
                m = (idx == b) & r.done
                nb = int(m.sum())
                kc = {kk: int(np.count_nonzero(r.status[m] == kk)) for kk in kinds}
                cc = {kk: int(np.count_nonzero(self.cause[m] == kk)) for kk in causes}
                nf = int(np.count_nonzero(r.failed[m]))
                rows.append({"bin": bl, "n": nb, "n_failed": nf,
                             "rate": nf / nb if nb else None, "kinds": kc, "causes": cc})
            out[lab] = {"binning": kind, "bins": rows}
        self.summary["failure_rate"] = out
        if not kinds:
            # a figure of empty bars says nothing; the tables below still give n per value
            s.p("No run failed (0 of %d): every value of every swept parameter has failure rate 0."
                % int(r.done.sum()))
        else:
            ncol = min(3, len(self.swept))
            nrow = int(np.ceil(len(self.swept) / ncol))
            fig, axes = plt.subplots(nrow, ncol, figsize=(5 * ncol, 3.6 * nrow), squeeze=False)
            for k, (lab, v) in enumerate(self.swept):
                rows = out[lab]["bins"]
                kind = out[lab]["binning"]
                labels = [row["bin"] for row in rows]
                ax = axes[k // ncol, k % ncol]
                bottom = np.zeros(len(labels))
                for kk in causes:
                    h = np.array([row["causes"][kk] / row["n"] if row["n"] else 0 for row in rows])
                    ax.bar(range(len(labels)), h, bottom=bottom, label=kk, color=cause_color(kk))
                    bottom += h
                ax.set_xticks(range(len(labels)))
                ax.set_xticklabels(labels, rotation=30 if kind == "quantile bins" else 0,
                                   ha="right" if kind == "quantile bins" else "center", fontsize=8)
                ax.set_ylim(0, 1.12)
                ax.set_xlabel(self.plabel(lab))
                ax.set_ylabel("failure rate")
                ax.grid(alpha=0.3, axis="y")
                for b, row in enumerate(rows):
                    ax.text(b, bottom[b] + 0.02, "%d/%d" % (row["n_failed"], row["n"]), ha="center",
                            va="bottom", fontsize=7)
                if k == 0:
                    ax.legend(fontsize=7, title="failure kind", title_fontsize=7, loc="upper left")
            for k in range(len(self.swept), nrow * ncol):
                axes[k // ncol, k % ncol].set_visible(False)
            # one 5-inch panel cannot hold the title on one line
            fig.suptitle("Failure rate by swept parameter" + ("\n" if ncol == 1 else " ") +
                         "(bars stacked by failure kind; label: failed/runs)")
            fig.tight_layout()
            s.fig(self.savefig(fig, "failure_rate.png"),
                  "Share of failed runs per value (or quantile bin) of each swept parameter.")
        for lab, d in out.items():
            s.p("`%s` (%s):" % (lab, d["binning"]))
            s.table(["value", "runs", "failed", "rate"] + causes,
                    [[row["bin"], row["n"], row["n_failed"],
                      "%.3f" % row["rate"] if row["rate"] is not None else "–"] +
                     [row["causes"][kk] for kk in causes] for row in d["bins"]])

    def distributions(self):
        r = self.res
        s = self.section("distributions", "Distributions of the main metrics against each swept parameter")
        if not self.swept:
            s.skip("no parameter is swept")
            return
        if not self.roles:
            s.skip("none of the main metrics is in the file")
            return
        s.p("Box plots over runs with status `ok` (box: quartiles, line: median, whiskers: "
            "1.5 IQR, circles: outliers; n above a box: its runs). Metrics spanning more than two "
            "decades use a log axis.")
        out = {}
        for k, (lab, v) in enumerate(self.swept):
            labels, idx, kind = bins_for(v)
            n = len(self.roles)
            ncol = 3
            nrow = int(np.ceil(n / ncol))
            fig, axes = plt.subplots(nrow, ncol, figsize=(15, 3.8 * nrow), squeeze=False)
            per = {}
            for j, (role, (mv, src, mlab, unit, _b)) in enumerate(self.roles.items()):
                ax = axes[j // ncol, j % ncol]
                data, rows = [], []
                for b, bl in enumerate(labels):
                    x = mv[(idx == b) & r.ok]
                    x = x[np.isfinite(x)]
                    data.append(x)
                    rows.append(dict(quantiles(x), bin=bl))
                per[role] = rows
                pos = [b for b in range(len(labels)) if data[b].size]
                if pos:
                    ax.boxplot([data[b] for b in pos], positions=pos, widths=0.6)
                    top = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
                    for b in pos:  # a box of 3 survivors must not look like one of 30
                        ax.text(b, 0.98, "n=%d" % data[b].size, transform=top, ha="center", va="top",
                                fontsize=6, color="0.35")
                    allv = np.concatenate([data[b] for b in pos])
                    if allv.size and allv.min() > 0 and allv.max() / allv.min() > 100:
                        ax.set_yscale("log")
                ax.set_xticks(range(len(labels)))
                ax.set_xticklabels(labels, rotation=30 if kind == "quantile bins" else 0,
                                   ha="right" if kind == "quantile bins" else "center", fontsize=8)
                ax.set_xlim(-0.5, len(labels) - 0.5)
                ax.set_xlabel(self.plabel(lab))
                ax.set_ylabel("%s (%s)" % (mlab, unit) if unit else mlab, fontsize=9)
                ax.grid(alpha=0.3, axis="y")
            for j in range(n, nrow * ncol):
                axes[j // ncol, j % ncol].set_visible(False)
            fig.suptitle("Main metrics against %s (runs with status ok)" % lab)
            fig.tight_layout()
            name = "dist_%02d.png" % k
            s.fig(self.savefig(fig, name), "Main metrics against `%s` (%s)." % (lab, kind))
            out[lab] = per
            if kind == "values":  # few values: the medians are worth reading as numbers
                s.p("Medians per value of `%s` (runs with status `ok`; n = ok runs):" % lab)
                s.table([self.plabel(lab), "n ok"] +
                        ["%s (%s)" % (self.roles[ro][2], self.roles[ro][3]) for ro in per],
                        [[bl, int(np.count_nonzero((idx == b) & r.ok))] + [fmt(per[ro][b]["median"]) for ro in per]
                         for b, bl in enumerate(labels)])
        self.summary["distributions"] = out

    def _metric_column(self, name):
        """(values, label, unit, better) for --metric: a role or a column name."""
        if name in self.roles:
            v, src, lab, unit, better = self.roles[name]
            return v, lab, unit, better, name
        v, unit = self.res.column(name)
        better = "high" if ("clearance" in name or "distance_min" in name) else "low"
        return v, name, unit, better, name

    def default_metric(self):
        if self.metric_arg:
            return self.metric_arg
        # an obstacle-placement study asks about clearance, not tracking
        if self.swept and all(lab.startswith("obstacles.") for lab, _ in self.swept) \
                and "clearance_min" in self.roles:
            return "clearance_min"
        if "tracking_settled" in self.roles:
            return "tracking_settled"
        names = self.res.metric_names()
        if not names:
            raise InputFileError("the file has no /metrics")
        return names[0]

    def gain_map(self):
        r = self.res
        s = self.section("gain_map", "Gain map")
        labels = [lab for lab, _ in self.swept]
        swept = dict(self.swept)
        if self.axes_arg:
            ax_names = self.axes_arg
            for a in ax_names:
                if a not in labels:
                    raise InputFileError("--axes: %r is not a swept parameter; swept: %s"
                                         % (a, ", ".join(labels) or "none"))
        else:
            # the file keeps the spec canonically (keys sorted), so the order the
            # user wrote is lost: the paper's gains k, ρ, δ in that order, then
            # the grid parameters with more values first
            def key(p):
                return (GAIN_ORDER.index(p) if p in GAIN_ORDER else len(GAIN_ORDER),
                        -len(np.unique(swept[p])), p)
            grid = sorted((p for p in r.grid_paths() if p in labels), key=key)
            ax_names = (grid + [lab for lab in labels if lab not in grid])[:2]
            # a third grid parameter with few values becomes one panel per value
            if len(grid) >= 3 and len(np.unique(swept[grid[2]])) <= MAX_FACETS:
                ax_names = grid[:3]
        if len(ax_names) < 2:
            s.skip("needs two swept parameters; this file sweeps %d" % len(labels))
            return
        metric = self.default_metric()
        mv, mlab, unit, better, mkey = self._metric_column(metric)
        vx, vy = swept[ax_names[0]], swept[ax_names[1]]
        vz = swept[ax_names[2]] if len(ax_names) > 2 else None
        hold = self.hold if self.uub_relevant else None
        fig, info = gain_map_figure(vx, vy, mv, r.ok, [self.plabel(a) for a in ax_names],
                                    "%s (%s)" % (mlab, unit) if unit else mlab, r.done,
                                    vz=vz, better=better, hold=hold)
        info.update({"metric": mkey, "axes": ax_names})
        pooled = [lab for lab in labels if lab not in ax_names]
        info["pooled_over"] = pooled
        self.summary["gain_map"] = info
        s.p("Median of **%s** over the runs with status `ok` in each cell of `%s` × `%s`%s%s. "
            "Yellow is better (%s values). Hatched cells had failed runs (the label says how many); "
            "grey cells with a cross had no run that finished `ok`%s. `--metric` and `--axes` "
            "(P1,P2 or P1,P2,P3 for one panel per value of P3) choose." % (
                mlab, ax_names[0], ax_names[1],
                ", one panel per value of `%s`" % ax_names[2] if vz is not None else "",
                "; each cell pools the runs over %s" % ", ".join("`%s`" % p for p in pooled)
                if pooled else "", "lower" if better == "low" else "higher",
                "; a green frame marks the %d cells where the UUB conditions (MODEL.md §9) hold in "
                "every run" % len(info["uub_cells"]) if info["uub_cells"] else
                "; the UUB conditions (MODEL.md §9) hold in no cell" if hold is not None else ""))
        s.fig(self.savefig(fig, "gain_map.png"), "Gain map of %s." % mlab)
        if info["failed_cells"]:
            head = list(ax_names[:3])
            s.table(head + ["runs", "failed"],
                    [[info["x_labels"][c["ix"]], info["y_labels"][c["iy"]]] +
                     ([info["z_labels"][c["iz"]]] if vz is not None else []) + [c["n"], c["n_failed"]]
                     for c in info["failed_cells"]])

    def uub(self):
        r = self.res
        s = self.section("uub", "UUB bound against measurement")
        get = {k: r.role(k)[0] for k in columns.UUB}
        if get["B_s"] is None or (get["e1"] is None and get["r"] is None and get["phi"] is None):
            s.skip("the file has no UUB bound or measured settled maxima (/uub)")
            return
        cond = get["conditions"]
        hold = (cond > 0.5) if cond is not None else np.zeros(r.n_runs, bool)
        done = r.done
        # the three conditions one by one, with their margins: how far from holding
        ucol = lambda n: (np.asarray(r.f["uub"][n][()], float) if n in r.f["uub"] else None)
        margins = [("cond_lambda_C", "λ_min(C) > 0", "λ_min(C)", ucol("lambda_min_C")),
                   ("cond_delta_gt_gamma", "δ > γ", "δ − γ",
                    ucol("delta") - ucol("gamma") if ucol("delta") is not None and
                    ucol("gamma") is not None else None),
                   ("cond_k_ge_k_min", "k ≥ k_min", "k − k_min",
                    ucol("k") - ucol("k_min") if ucol("k") is not None and
                    ucol("k_min") is not None else None)]
        crow, csum = [], {}
        for name, text, mtext, marg in margins:
            c = ucol(name)
            if c is None:
                continue
            nh = int(np.count_nonzero((c > 0.5) & done))
            q = quantiles(marg[done]) if marg is not None else quantiles([])
            csum[name] = {"n_hold": nh, "margin": q}
            crow.append([text, nh, int(done.sum()), mtext, fmt(q["min"], 3), fmt(q["median"], 3),
                         fmt(q["max"], 3)])
        if crow:
            crow.append(["all three", int(np.count_nonzero(hold & done)), int(done.sum()), "", "", "", ""])
        # m = 0 without bias: no network, ∇_m = 0, γ = 0, so δ > γ holds for free
        neurons, bias = r.param("control.rbf.neurons"), r.param("control.rbf.bias")
        nn_off = (np.zeros(r.n_runs, bool) if neurons is None or bias is None else
                  (np.asarray(neurons, float) == 0) & ~np.asarray(bias, bool))
        self.summary["uub_hold_without_network"] = int(np.count_nonzero(hold & done & nn_off))
        if np.any(hold & done & nn_off):
            bmax = np.nanmax(get["B_s"][hold & done & nn_off])
            s.p("%d of the runs where the conditions hold have no network (m = 0, no bias neuron): "
                "∇_m = 0 makes γ = 0, so δ > γ holds for free and the bound (B_s up to %s m) says "
                "nothing about the NN controller." % (np.count_nonzero(hold & done & nn_off), fmt(bmax, 3)))
        pairs = [("e1", "B_s", "|e1| settled max (m)"), ("r", "B_s", "|r| settled max (m/s)"),
                 ("phi", "phi_bound", "|φ| settled max (m)")]
        viol = np.zeros(r.n_runs, bool)
        per = {}
        plot = []
        for mk, bk, ylab in pairs:
            meas, bnd = get[mk], get[bk]
            if meas is None or bnd is None:
                continue
            ok = np.isfinite(meas) & np.isfinite(bnd) & (bnd > 0) & (meas > 0)
            v = ok & hold & (meas > bnd)
            viol |= v
            per[mk] = {"n_plotted": int(ok.sum()), "n_violations": int(v.sum()),
                       "ratio_quantiles": quantiles(meas[ok & hold] / bnd[ok & hold])}
            if ok.any():
                plot.append((mk, bk, ylab, meas, bnd, ok))
        if plot:
            fig, axes = plt.subplots(1, len(plot), figsize=(5 * len(plot), 4.8), squeeze=False)
            for ax, (mk, bk, ylab, meas, bnd, ok) in zip(axes[0], plot):
                bname = "B_s" if bk == "B_s" else "B_s/σ_min(L̃)"
                for sel, col, lab in ((ok & hold, "tab:green", "conditions hold"),
                                      (ok & ~hold, "tab:red", "conditions fail")):
                    if sel.any():
                        ax.scatter(bnd[sel], meas[sel], s=14, c=col, alpha=0.7,
                                   label="%s, %s (%d)" % (bname, lab, sel.sum()))
                b37 = get["B_37"]
                xs = [bnd[ok], meas[ok]]
                if bk == "B_s" and b37 is not None:
                    for sel, col, lab in ((hold, "tab:green", "hold"), (~hold, "tab:red", "fail")):
                        m37 = np.isfinite(b37) & (b37 > 0) & np.isfinite(meas) & (meas > 0) & sel
                        if m37.any():
                            ax.scatter(b37[m37], meas[m37], s=24, facecolors="none", edgecolors=col,
                                       label="paper's B_37, conditions %s (%d)" % (lab, m37.sum()))
                            xs += [b37[m37], meas[m37]]
                xs = np.concatenate(xs)
                lo, hi = xs.min() / 2, xs.max() * 2
                ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="y = x (measured = bound)")
                ax.set_xscale("log")
                ax.set_yscale("log")
                ax.set_xlim(lo, hi)
                ax.set_ylim(lo, hi)
                ax.set_xlabel("bound: B_s (filled), B_37 (open)" if bk == "B_s"
                              else "bound B_s / σ_min(L̃) (m)")
                ax.set_ylabel(ylab)
                ax.grid(alpha=0.3, which="both")
                ax.legend(fontsize=7, loc="upper left")
            fig.suptitle("UUB: bound vs measured settled maxima (above the dashed line the "
                         "measurement exceeds the bound)")
            fig.tight_layout()
            s.fig(self.savefig(fig, "uub.png"), "Bound against measurement, log–log.")
        bad = np.flatnonzero(viol)
        b37_viol = None
        if get["B_37"] is not None and get["e1"] is not None:
            with np.errstate(invalid="ignore"):
                b37_viol = int(np.count_nonzero(hold & np.isfinite(get["B_37"]) &
                                                ((get["e1"] > get["B_37"]) |
                                                 ((get["r"] > get["B_37"]) if get["r"] is not None
                                                  else False))))
        self.summary["uub"] = {"n_conditions_hold": int(hold.sum()),
                               "n_bound_finite": int(np.count_nonzero(np.isfinite(get["B_s"]))),
                               "n_violations": int(bad.size), "violations": bad.tolist(),
                               "n_violations_B37": b37_viol, "per_quantity": per,
                               "conditions": csum, "figure": bool(plot)}
        s.p("The three conditions (λ_min(C) > 0, δ > γ, k ≥ k_min) hold in **%d** of %d runs. "
            "Runs where they hold and a measured settled maximum still exceeds its bound "
            "(|e1| or |r| > B_s, or |φ| > B_s/σ_min(L̃)) contradict the theory: **%d**."
            % (hold.sum(), r.n_runs, bad.size))
        if crow:
            s.p("Each condition, with its margin over the runs (a condition holds where its "
                "margin is > 0; ≥ 0 for k − k_min):")
            s.table(["condition", "runs where it holds", "of", "margin", "min", "median", "max"], crow)
        rq = [(k, per[k]["ratio_quantiles"]) for k in ("e1", "r", "phi") if k in per]
        if any(q["n"] for _, q in rq):
            s.p("Measured / bound where the conditions hold (median, max): " + "; ".join(
                "%s %s, %s" % ({"e1": "|e1|/B_s", "r": "|r|/B_s", "phi": "|φ|/φ-bound"}[k],
                               fmt(q["median"], 3), fmt(q["max"], 3)) for k, q in rq if q["n"]) + ".")
            qb = quantiles(get["B_s"][hold & np.isfinite(get["B_s"])])
            s.p("B_s where the conditions hold: min %s, median %s, max %s (it bounds the stacked "
                "s = (|e1|, |r|, |M̃|), so it is compared with |e1| in m and |r| in m/s alike)."
                % (fmt(qb["min"], 3), fmt(qb["median"], 3), fmt(qb["max"], 3)))
        nob = int(np.count_nonzero(~(np.isfinite(get["B_s"]) & (get["B_s"] > 0))))
        if nob:
            s.p("%d runs have no finite positive B_s (λ_min(C) ≤ 0: the bound does not exist) "
                "and are not in the plots." % nob)
        if not plot:
            s.p("No run has a finite bound and a measurement, so there is no figure: the gains "
                "of this file never satisfy the conditions (see the margins above).")
        if b37_viol is not None:
            s.p("Against the paper's closed form B_37 (not a valid bound in general, MODEL.md §9): "
                "%d runs exceed it." % b37_viol)
        if bad.size:
            rows = []
            for i in bad[:max(self.top, 50)]:
                rows.append([int(i), r.status[i]] + [fmt(get[k][i]) if get[k] is not None else "–"
                                                     for k in ("e1", "r", "phi", "B_s", "phi_bound")])
            s.table(["run", "status", "|e1|", "|r|", "|φ|", "B_s", "B_s/σ_min(L̃)"], rows)
            if bad.size > len(rows):
                s.p("… and %d more (all in summary.json)." % (bad.size - len(rows)))

    def best_runs(self):
        r = self.res
        s = self.section("best", "Best runs")
        metric = self.default_metric()
        mv, mlab, unit, better, mkey = self._metric_column(metric)
        sel = np.flatnonzero(r.ok & np.isfinite(mv))
        if sel.size == 0:
            s.skip("no run finished with status ok and a finite %s" % mlab)
            return
        order = sel[np.argsort(mv[sel] if better == "low" else -mv[sel], kind="stable")][:self.top]
        labs = [lab for lab, _ in self.swept]
        cond = r.role("conditions")[0] if self.uub_relevant else None
        # the other main metrics beside the ranked one: a run that tracks best
        # may swing or pull hardest
        others = [ro for ro in self.roles if ro != mkey][:4]
        rows, out = [], []
        for i in order:
            pv = {lab: _pyval(v[i]) for lab, v in self.swept}
            row = {"run": int(i), "value": jnum(mv[i]), "params": pv}
            if cond is not None:
                row["uub_conditions"] = bool(cond[i] > 0.5)
            out.append(row)
            rows.append([int(i), fmt(mv[i])] + [fmt(pv[l]) if isinstance(pv[l], float) else pv[l]
                                                for l in labs] +
                        [fmt(self.roles[ro][0][i]) for ro in others] +
                        (["yes" if cond[i] > 0.5 else "no"] if cond is not None else []))
        self.summary["best"] = {"metric": mkey, "better": better, "runs": out}
        s.p("The %d runs with status `ok` with the %s **%s**%s, with other main metrics%s:" % (
            len(order), "lowest" if better == "low" else "highest", mlab,
            " (%s)" % unit if unit else "",
            " and whether the UUB conditions hold" if cond is not None else ""))
        # headed by the column shown (role "swing_max" is the column swing_max_settled)
        s.table(["run", mkey] + labs + ["%s (%s)" % (str(self.roles[ro][1]).split("/")[-1], self.roles[ro][3]) for ro in others] +
                (["UUB conditions"] if cond is not None else []), rows)

    def obstacle(self):
        r = self.res
        s = self.section("obstacle", "Clearance against obstacle position")
        obs = [(lab, v) for lab, v in self.swept if lab.startswith("obstacles.")]
        if not obs:
            s.skip("no obstacle parameter is swept")
            return
        if "clearance_min" not in self.roles:
            s.skip("the file has no clearance metric")
            return
        cv, src, clab, unit, _b = self.roles["clearance_min"]
        # few-valued obstacle parameters (a radius grid) become marker shapes,
        # not a panel of their own (a strip of points over two x values)
        cat = [(lab, v) for lab, v in obs if bins_for(v)[2] != "quantile bins"]
        cont = [(lab, v.astype(float)) for lab, v in obs if bins_for(v)[2] == "quantile bins"]
        dpath = r.obstacle_path_distance(0) if any(lab.startswith("obstacles.0.center")
                                                   for lab, _ in obs) else None
        panels = ([("distance of obstacle 0's centre from the nearest UAV's reference path (m)",
                    dpath, "path_distance")] if dpath is not None else []) + \
            [(self.plabel(lab), v, lab) for lab, v in cont]
        if not panels:
            panels = [(self.plabel(lab), np.asarray(v, float), lab) for lab, v in cat]
            cat = []
        markers = "osDv<>px*"  # "^" marks runs drawn at the top edge
        # a failed run that ended (lost control) before reaching the obstacle
        # keeps a clearance of metres that says nothing about the obstacle:
        # the y axis spans the runs that flew past it, the others sit at the top
        fin = np.isfinite(cv)
        ref = cv[fin & r.ok] if np.any(fin & r.ok) else cv[fin]
        ytop = 1.25 * max(float(np.max(ref)) if ref.size else 1.0, 0.1)
        mlab, mval = (cat[0][0], bins_for(cat[0][1])) if cat else (None, None)
        n = len(panels)
        ncol = min(n, 4)
        nrow = int(np.ceil(n / ncol))
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.8 * ncol, 4 * nrow), squeeze=False)
        for k, (xlab, v, key) in enumerate(panels):
            ax = axes[k // ncol, k % ncol]
            groups = [(None, np.ones(r.n_runs, bool))] if mval is None else \
                [(lb, mval[1] == b) for b, lb in enumerate(mval[0])]
            kind = np.where(r.failed, self.cause, r.status)
            for g, (glab, gm) in enumerate(groups):
                for st in sorted(set(kind.tolist()), key=lambda x: (x != "ok", x)):
                    m = (kind == st) & np.isfinite(cv) & gm & np.isfinite(v)
                    lo_ = m & (cv <= ytop)
                    hi_ = m & (cv > ytop)
                    if lo_.any():
                        ax.scatter(v[lo_], cv[lo_], s=16 if st == "ok" else 22, alpha=0.7,
                                   marker=markers[g % len(markers)], c=cause_color(st),
                                   label="%s%s (%d)" % (st, "" if glab is None else
                                                        ", %s = %s" % (short(mlab), glab), lo_.sum()))
                    if hi_.any():
                        ax.scatter(v[hi_], np.full(hi_.sum(), 0.97 * ytop), s=26, alpha=0.8,
                                   marker="^", c=cause_color(st),
                                   label="%s, clearance > %s m, drawn at the top (%d)"
                                   % (st, fmt(ytop, 2), hi_.sum()))
            ax.set_ylim(min(-0.05 * ytop, np.nanmin(np.r_[cv[np.isfinite(cv)], 0]) * 1.1), ytop)
            ax.axhline(0, color="r", ls="--", lw=1, label="contact (clearance 0)")
            ax.set_xlabel(xlab, fontsize=9)
            ax.set_ylabel("%s (%s)" % (clab, unit))
            ax.grid(alpha=0.3)
        for k in range(n, nrow * ncol):
            axes[k // ncol, k % ncol].set_visible(False)
        fig.suptitle("Minimum obstacle clearance (UAVs, load, cables) against obstacle position")
        # one legend below the panels: inside, it hid the points near the contact line
        handles, hl = axes[0, 0].get_legend_handles_labels()
        lrows = int(np.ceil(len(hl) / 3))
        h_in = fig.get_size_inches()[1]
        fig.set_size_inches(fig.get_size_inches()[0], h_in + 0.22 * lrows + 0.2)
        fig.legend(handles, hl, loc="lower center", ncol=3, fontsize=8, frameon=False)
        fig.tight_layout(rect=(0, (0.22 * lrows + 0.2) / (h_in + 0.22 * lrows + 0.2), 1, 1))
        s.fig(self.savefig(fig, "obstacle_clearance.png"), "Min clearance vs obstacle position.")
        m = np.isfinite(cv)
        self.summary["obstacle"] = {"n": int(m.sum()), "n_negative": int(np.count_nonzero(cv[m] < 0)),
                                    "min": jnum(cv[m].min()) if m.any() else None}
        s.p("Min clearance over all runs: %s %s; %d runs below 0." % (
            fmt(self.summary["obstacle"]["min"]), unit, self.summary["obstacle"]["n_negative"]))
        n_top = int(np.count_nonzero(fin & (cv > ytop)))
        self.summary["obstacle"]["n_drawn_at_top"] = n_top
        if n_top:
            s.p("%d runs (%d of them failed) have a clearance above %s m, 1.25 × the largest of the "
                "runs that finished `ok`, and are drawn as triangles at the top: a failed run keeps "
                "the clearance of the part it flew, and these mostly ended before they reached "
                "the obstacle." % (n_top, int(np.count_nonzero(fin & (cv > ytop) & r.failed)), fmt(ytop, 2)))
        if dpath is not None:
            labels, idx, kind = fixed_bins(dpath)
            rows, out = [], []
            for b, bl in enumerate(labels):
                mm = (idx == b) & r.done
                cc = {c: int(np.count_nonzero(self.cause[mm] == c))
                      for c in sorted(set(self.cause[r.failed].tolist()))}
                q = quantiles(cv[mm & r.ok])
                out.append({"bin": bl, "n": int(mm.sum()), "n_failed": int(np.count_nonzero(r.failed[mm])),
                            "causes": cc, "clearance_median_ok": q["median"]})
                rows.append([bl, int(mm.sum()), int(np.count_nonzero(r.failed[mm]))] + list(cc.values()) +
                            [fmt(q["median"])])
            self.summary["obstacle"]["path_distance"] = {"binning": kind, "bins": out}
            s.p("By the distance of the obstacle's centre from the nearest UAV's straight reference "
                "path (start + Δ_i → goal + Δ_i; the obstacle's radius is not subtracted), %s:" % kind)
            s.table(["distance (m)", "runs", "failed"] + list(out[0]["causes"]) +
                    ["median clearance of ok runs (%s)" % unit], rows)

    def spearman(self):
        r = self.res
        s = self.section("spearman", "Spearman rank correlation (random designs)")
        if "random" not in r.design_kinds():
            s.skip("not a random (monte_carlo / lhs / sobol / halton) design")
            return
        from scipy.stats import spearmanr
        num = [(lab, v.astype(float)) for lab, v in self.swept if v.dtype.kind in "fiub"]
        if not num or not self.roles:
            s.skip("no numeric swept parameter or no main metric")
            return
        out, rows = {}, []
        mat = np.full((len(num), len(self.roles)), np.nan)
        for a, (lab, v) in enumerate(num):
            out[lab] = {}
            row = [lab]
            for b, (role, (mv, *_)) in enumerate(self.roles.items()):
                m = r.ok & np.isfinite(mv) & np.isfinite(v)
                rho = np.nan
                if m.sum() > 2 and np.ptp(v[m]) > 0 and np.ptp(mv[m]) > 0:
                    rho = float(spearmanr(v[m], mv[m])[0])
                mat[a, b] = rho
                out[lab][role] = jnum(rho)
                row.append(fmt(rho, 2))
            rows.append(row)
        self.summary["spearman"] = out
        s.p("Spearman ρ over the runs with status `ok` (|ρ| near 1: the metric rises or falls "
            "monotonically with the parameter).")
        s.table(["parameter"] + list(self.roles), rows)
        fig, ax = plt.subplots(figsize=(1.6 * len(self.roles) + 3, 0.5 * len(num) + 2))
        im = ax.imshow(mat, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
        for a in range(mat.shape[0]):
            for b in range(mat.shape[1]):
                ax.text(b, a, fmt(mat[a, b], 2), ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(self.roles)))
        ax.set_xticklabels(list(self.roles), rotation=30, ha="right")
        ax.set_yticks(range(len(num)))
        ax.set_yticklabels([l for l, _ in num])
        fig.colorbar(im, ax=ax, label="Spearman ρ")
        ax.set_title("Rank correlation of parameter and metric")
        fig.tight_layout()
        s.fig(self.savefig(fig, "spearman.png"), "Spearman rank correlations.")

    def sobol(self):
        r = self.res
        s = self.section("sobol", "Sobol sensitivity indices (Saltelli design)")
        if "saltelli" not in r.design_kinds():
            s.skip("not a saltelli design")
            return
        sb = r.saltelli_columns()
        if sb is None:
            s.skip("the file lacks /params/_saltelli.sample and /params/_saltelli.block")
            return
        sample, matrix = sb
        # a grid or zip around the Saltelli design repeats the base samples:
        # each (grid point, j) is a base sample of its own
        outer = [v for lab, v in self.swept if lab.split("[")[0] in
                 set(r.grid_paths()) | set((r.spec.get("zip") or {}).keys())]
        if outer:
            keys = {}
            sample = np.array([keys.setdefault((int(j),) + tuple(np.asarray(v[i]).tolist() for v in outer),
                                               len(keys)) for i, j in enumerate(sample)])
        pairs = set(zip(sample.tolist(), matrix.tolist()))
        if len(pairs) != len(sample):
            s.skip("some (base sample, block) pairs occur more than once (replicates?); "
                   "the estimators need one run each")
            return
        inner = [(lab, v) for lab, v in self.swept
                 if lab.split("[")[0] not in set(r.grid_paths()) | set((r.spec.get("zip") or {}).keys())]
        names = [lab for lab, _ in inner]
        order = saltelli_param_order(inner, sample, matrix)
        d = len(order)
        out = {}
        nm = len(self.roles)
        ncol = min(3, nm)
        nrow = int(np.ceil(nm / ncol))
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.8 * ncol, 3.6 * nrow), squeeze=False)
        for j, (role, (mv, *_)) in enumerate(self.roles.items()):
            ax = axes[j // ncol, j % ncol]
            fA, fB, fAB = sensitivity.split_saltelli(mv, sample, matrix, d)
            res = sensitivity.sobol_indices(fA, fB, fAB, n_boot=1000, seed=0)
            out[role] = {"n_used": res["n_used"], "n_dropped": res["n_dropped"], "params": {
                names[order[i]]: {"S1": jnum(res["S1"][i]), "ST": jnum(res["ST"][i]),
                                  "S1_ci": [jnum(x) for x in res["S1_ci"][i]],
                                  "ST_ci": [jnum(x) for x in res["ST_ci"][i]]} for i in range(d)}}
            ax.set_title("%s (N = %d)" % (self.roles[role][2], res["n_used"]), fontsize=9)
            ax.set_xticks(np.arange(d))
            ax.set_xticklabels([short(names[order[i]]) for i in range(d)], rotation=20, ha="right", fontsize=8)
            if not np.all(np.isfinite(res["S1"])):
                ax.text(0.5, 0.5, "no variance (or no complete base sample)", ha="center",
                        transform=ax.transAxes, fontsize=8)
                continue
            x = np.arange(d)
            for off, key, lab in ((-0.18, "S1", "first order S_i"), (0.18, "ST", "total S_Ti")):
                val = res[key]
                ci = res[key + "_ci"]
                err = np.abs(np.vstack([val - ci[:, 0], ci[:, 1] - val]))
                ax.bar(x + off, val, width=0.36, label=lab,
                       yerr=np.where(np.isfinite(err), err, 0), capsize=3)
            # indices live in [0, 1]; small N gives wild estimates: clip the view, say so
            lo = min(-0.1, np.nanmin(np.r_[res["S1_ci"][:, 0], res["ST_ci"][:, 0]]))
            hi = max(1.1, np.nanmax(np.r_[res["S1_ci"][:, 1], res["ST_ci"][:, 1]]))
            if lo < -0.5 or hi > 1.6:
                ax.text(0.02, 0.96, "view clipped to [−0.5, 1.6]: N too small", fontsize=7,
                        transform=ax.transAxes, va="top", color="tab:red")
            ax.set_ylim(max(lo, -0.5), min(hi, 1.6))
            ax.axhline(0, color="k", lw=0.5)
            ax.grid(alpha=0.3, axis="y")
            ax.set_ylabel("Sobol index")
        for j in range(nm, nrow * ncol):
            axes[j // ncol, j % ncol].set_visible(False)
        fig.suptitle("Sobol indices per metric (bars: estimate; whiskers: 95 % bootstrap CI)")
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()
        self.summary["sobol"] = out
        s.p("First-order (Saltelli 2010) and total (Jansen) indices with 95 % bootstrap intervals "
            "over the base samples; base samples with a failed run are dropped.")
        s.fig(self.savefig(fig, "sobol.png"), "Sobol indices per metric.")
        rows = []
        for role, d_ in out.items():
            for p, v in d_["params"].items():
                rows.append([role, p, fmt(v["S1"], 3), "[%s, %s]" % (fmt(v["S1_ci"][0], 3), fmt(v["S1_ci"][1], 3)),
                             fmt(v["ST"], 3), "[%s, %s]" % (fmt(v["ST_ci"][0], 3), fmt(v["ST_ci"][1], 3)),
                             d_["n_used"], d_["n_dropped"]])
        s.table(["metric", "parameter", "S1", "S1 95 % CI", "ST", "ST 95 % CI", "N used", "N dropped"], rows)

    # ------------------------------------------------------------- render
    def build(self):
        os.makedirs(self.outdir, exist_ok=True)
        for step in (self.overview, self.tuning, self.status_counts, self.failure_rates, self.distributions,
                     self.gain_map, self.uub, self.best_runs, self.obstacle, self.spearman,
                     self.sobol):
            step()
        for s in self.sections:
            if s.skipped:
                self.summary["skipped"][s.key] = s.skipped
        self.summary["sections"] = [s.key for s in self.sections]
        with open(os.path.join(self.outdir, "summary.json"), "w") as f:
            json.dump(self.summary, f, indent=1, default=_pyval)
        with open(os.path.join(self.outdir, "report.md"), "w") as f:
            f.write(self.markdown())
        with open(os.path.join(self.outdir, "report.html"), "w") as f:
            f.write(self.html())
        return self.summary

    def title(self):
        return "slung report: %s" % (self.res.spec_name or os.path.basename(self.res.path))

    def markdown(self):
        out = ["# " + self.title(), ""]
        for s in self.sections:
            out += ["## " + s.title, ""]
            if s.skipped:
                out += ["*Skipped: %s.*" % s.skipped, ""]
                continue
            for b in s.blocks:
                if b[0] == "p":
                    out += [b[1], ""]
                elif b[0] == "fig":
                    out += ["![%s](%s)" % (b[2], b[1]), ""]
                else:
                    out.append("| " + " | ".join(str(h) for h in b[1]) + " |")
                    out.append("|" + "---|" * len(b[1]))
                    for row in b[2]:
                        out.append("| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |")
                    out.append("")
        return "\n".join(out) + "\n"

    def html(self):
        def inline(text):
            t = html.escape(text)
            parts = t.split("`")
            t = "".join("<code>%s</code>" % p if k % 2 else p for k, p in enumerate(parts))
            parts = t.split("**")
            return "".join("<b>%s</b>" % p if k % 2 else p for k, p in enumerate(parts))
        out = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>%s</title>" % html.escape(self.title()),
               "<style>body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
               "table{border-collapse:collapse;margin:0.5em 0;font-size:0.9em}"
               "td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}"
               "th{background:#eee}img{max-width:100%%}.skip{color:#777;font-style:italic}"
               "nav a{margin-right:1em}</style></head><body>",
               "<h1>%s</h1><nav>" % html.escape(self.title())]
        out += ["<a href='#%s'>%s</a>" % (s.key, html.escape(s.title)) for s in self.sections]
        out.append("</nav>")
        for s in self.sections:
            out.append("<h2 id='%s'>%s</h2>" % (s.key, html.escape(s.title)))
            if s.skipped:
                out.append("<p class='skip'>Skipped: %s.</p>" % html.escape(s.skipped))
                continue
            for b in s.blocks:
                if b[0] == "p":
                    out.append("<p>%s</p>" % inline(b[1]))
                elif b[0] == "fig":
                    with open(os.path.join(self.outdir, b[1]), "rb") as f:
                        data = base64.b64encode(f.read()).decode()
                    out.append("<figure><img alt='%s' src='data:image/png;base64,%s'>"
                               "<figcaption>%s (%s)</figcaption></figure>"
                               % (html.escape(b[2]), data, inline(b[2]), html.escape(b[1])))
                else:
                    out.append("<table><tr>%s</tr>" % "".join("<th>%s</th>" % html.escape(str(h)) for h in b[1]))
                    for row in b[2]:
                        out.append("<tr>%s</tr>" % "".join("<td>%s</td>" % html.escape(str(c)) for c in row))
                    out.append("</table>")
        out.append("</body></html>")
        return "\n".join(out) + "\n"


def _pyval(x):
    if isinstance(x, bytes):
        return x.decode()
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    if isinstance(x, np.ndarray):
        return x.tolist()
    return x


def saltelli_param_order(swept, sample, matrix):
    """order[i] = index into `swept` of the parameter that AB_{i+1} takes from B,
    found from the data (the column where AB_i differs from A for the same base
    sample), so the report does not depend on the sweep's column order."""
    sample = np.asarray(sample).astype(int)
    matrix = np.asarray(matrix).astype(int)
    d = int(matrix.max()) - 1
    vals = [np.asarray(v, float) for _, v in swept]
    a_row = {j: r for r, (j, m) in enumerate(zip(sample, matrix)) if m == 0}
    order = []
    for i in range(d):
        hits = np.zeros(len(vals), int)
        for r in np.flatnonzero(matrix == 2 + i):
            ra = a_row.get(sample[r])
            if ra is None:
                continue
            for k, v in enumerate(vals):
                hits[k] += v[r] != v[ra]
        order.append(int(np.argmax(hits)) if hits.any() else i)
    return order


def _cell_stats(xi, yi, nx, ny, metric, ok, done, hold, sel):
    med = np.full((ny, nx), np.nan)
    n = np.zeros((ny, nx), int)
    nf = np.zeros((ny, nx), int)
    uub = np.zeros((ny, nx), bool)
    for a in range(nx):
        for b in range(ny):
            m = (xi == a) & (yi == b) & done & sel
            n[b, a] = m.sum()
            nf[b, a] = np.count_nonzero(m & ~ok)
            if hold is not None and n[b, a]:
                uub[b, a] = bool(np.all(hold[m]))
            v = metric[m & ok]
            v = v[np.isfinite(v)]
            if v.size:
                med[b, a] = np.median(v)
    return med, n, nf, uub


def gain_map_figure(vx, vy, metric, ok, names, metric_label, done=None, vz=None, better="low",
                    hold=None):
    """Heatmap of the median of `metric` (ok runs) over cells of vx × vy, one
    panel per value of vz if given (shared colour scale). Cells with failed
    runs are hatched and labelled; cells without an ok run are grey with a
    cross; with `hold` (UUB conditions per run) cells where every run holds
    get a green frame. Yellow is the better end. Returns (fig, info); info's
    median/n/n_failed are [y][x], or [z][y][x] with panels."""
    done = np.ones(len(ok), bool) if done is None else done
    xl, xi, _ = bins_for(vx)
    yl, yi, _ = bins_for(vy)
    nx, ny = len(xl), len(yl)
    if vz is None:
        zl, zi = [None], np.zeros(len(ok), int)
    else:
        zl, zi, _ = bins_for(vz)
    stats = [_cell_stats(xi, yi, nx, ny, metric, ok, done, hold, zi == c) for c in range(len(zl))]
    finite = np.concatenate([st[0][np.isfinite(st[0])] for st in stats])
    flat = False
    if finite.size and finite.min() > 0 and finite.max() / finite.min() > 30:
        norm = matplotlib.colors.LogNorm(finite.min(), finite.max())
    elif finite.size:
        lo, hi = finite.min(), finite.max()
        mid = 0.5 * (lo + hi)
        # medians that agree to 2 % would get the full colour range for
        # differences nobody should read: widen the scale to ±5 % of the value
        if hi - lo <= 0.02 * max(abs(lo), abs(hi)):
            flat = True
            half = 0.05 * abs(mid) if mid != 0 else 1.0
            lo, hi = mid - half, mid + half
        norm = matplotlib.colors.Normalize(lo, hi)
    else:
        norm = None
    nz = len(zl)
    ncol = min(nz, 2)  # two panels across keep cell labels readable at page width
    nrow = int(np.ceil(nz / ncol))
    if vz is None:
        size = (1.1 * nx + 4, 0.8 * ny + 2.5)
    else:
        size = ((0.85 * nx + 1.6) * ncol + 1.5, (0.55 * ny + 1.6) * nrow + 0.6)
    fig, axs = plt.subplots(nrow, ncol, figsize=size, squeeze=False, layout="constrained")
    cmap = "viridis_r" if better == "low" else "viridis"
    failed, uub_cells, im = [], [], None
    for c, (med, n, nf, uub) in enumerate(stats):
        ax = axs[c // ncol, c % ncol]
        im = ax.imshow(np.ma.masked_invalid(med), origin="lower", cmap=cmap, norm=norm,
                       aspect="auto", extent=(-0.5, nx - 0.5, -0.5, ny - 0.5))
        ax.set_facecolor("0.85")
        for a in range(nx):
            for b in range(ny):
                if n[b, a] == 0:
                    continue
                txt = fmt(med[b, a], 3) if np.isfinite(med[b, a]) else "no ok run"
                if uub[b, a]:
                    ax.add_patch(Rectangle((a - 0.44, b - 0.44), 0.88, 0.88, fill=False,
                                           edgecolor="limegreen", lw=2.5))
                    uub_cells.append(dict({"ix": a, "iy": b}, **({"iz": c} if vz is not None else {})))
                if nf[b, a]:
                    allf = nf[b, a] == n[b, a]
                    ax.add_patch(Rectangle((a - 0.5, b - 0.5), 1, 1, fill=False,
                                           hatch="xx" if allf else "///", edgecolor="red", lw=1.5))
                    txt += "\n%d/%d failed" % (nf[b, a], n[b, a])
                    cell = {"ix": a, "iy": b, "n": int(n[b, a]), "n_failed": int(nf[b, a])}
                    if vz is not None:
                        cell["iz"] = c
                    failed.append(cell)
                ax.text(a, b, txt, ha="center", va="center", fontsize=7 if vz is not None else 8,
                        color="k", bbox=dict(boxstyle="round,pad=0.15", fc="white", alpha=0.7, lw=0))
        ax.set_xticks(range(nx))
        ax.set_xticklabels(xl, rotation=30 if sum(len(l) for l in xl) > 40 else 0)
        ax.set_yticks(range(ny))
        ax.set_yticklabels(yl)
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        if vz is not None:
            ax.set_title("%s = %s" % (short(names[2]), zl[c]), fontsize=10)
    for c in range(nz, nrow * ncol):
        axs[c // ncol, c % ncol].set_visible(False)
    if im is not None and finite.size:
        fig.colorbar(im, ax=axs.ravel().tolist(), label="median " + metric_label, shrink=0.9)
    title = "median %s" % metric_label
    if failed:
        title += "; red hatching: cells with failed runs"
    if uub_cells:
        title += "; green frame: UUB conditions hold"
    if flat:
        title += "\n(all medians within 2 %: colour scale widened to ±5 %)"
    fig.suptitle(title, fontsize=10)
    info = {"x_labels": xl, "y_labels": yl, "failed_cells": failed, "uub_cells": uub_cells,
            "flat_scale": flat}
    pick = (lambda f: f(stats[0])) if vz is None else (lambda f: [f(st) for st in stats])
    info["median"] = pick(lambda st: [[jnum(st[0][b, a]) for a in range(nx)] for b in range(ny)])
    info["n"] = pick(lambda st: st[1].tolist())
    info["n_failed"] = pick(lambda st: st[2].tolist())
    if vz is not None:
        info["z_labels"] = zl
    return fig, info


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file", help="sweep results file (.h5) from `slung run`")
    ap.add_argument("-o", "--out", required=True, help="output directory")
    ap.add_argument("--metric", help="metric for the gain map and best runs: a /metrics column "
                    "name or one of: " + ", ".join(columns.MAIN_METRICS) +
                    " (default tracking_settled)")
    ap.add_argument("--axes", help="swept parameters for the gain map, P1,P2 (x, y) or P1,P2,P3 "
                    "(one panel per value of P3); default: the grid parameters, k, rho, delta first")
    ap.add_argument("--top", type=int, default=10, help="rows in the best-runs table (default 10)")
    a = ap.parse_args(argv)
    if not os.path.isfile(a.file):
        sys.stderr.write("report: error: no such file: %s\n" % a.file)
        return 2
    axes = None
    if a.axes:
        axes = [x.strip() for x in a.axes.split(",") if x.strip()]
        if len(axes) not in (2, 3):
            sys.stderr.write("report: error: --axes takes two or three parameters, P1,P2[,P3] "
                             "(got %r)\n" % a.axes)
            return 2
    if a.top < 1:
        sys.stderr.write("report: error: --top must be at least 1\n")
        return 2
    try:
        res = Results(a.file)
    except InputFileError as e:
        sys.stderr.write("report: error: %s\n" % e)
        return 2
    try:
        rep = Report(res, a.out, a.metric, axes, a.top)
        if a.metric and a.metric not in rep.roles:
            res.column(a.metric)  # raises with the list of names
        rep.build()
    except InputFileError as e:
        sys.stderr.write("report: error: %s\n" % e)
        return 2
    finally:
        res.close()
    print(os.path.join(a.out, "report.html"))
    print(os.path.join(a.out, "report.md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
