"""The report's prose and tables, written from the numbers of stats.py, and
the rendering of the sections to markdown and HTML.

Each section function fills a Section from its numbers and the names of
the PNGs saved for it (None where a figure was not drawn).
"""
import base64
import html
import os
import re
import struct

import numpy as np

from . import columns
from .stats import fmt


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
        """One figure, or a list of files: one figure split over several (each captioned)."""
        names = name if isinstance(name, list) else [name]
        for k, n in enumerate(names):
            part = " (part %d of %d)" % (k + 1, len(names)) if len(names) > 1 else ""
            self.blocks.append(("fig", n, caption + part))

    def skip(self, reason):
        self.skipped = reason


SKIPS = {
    "not_swept": "no parameter is swept",
    "no_main_metric": "none of the main metrics is in the file",
    "one_axis": "needs two swept parameters; this file sweeps %d",
    "no_uub": "the file has no UUB bound or measured settled maxima (/uub)",
    "no_ok_value": "no run finished with status ok and a finite %s",
    "no_obstacle_param": "no obstacle parameter is swept",
    "no_clearance": "the file has no clearance metric",
    "not_random": "not a random (monte_carlo / lhs / sobol / halton) design",
    "no_numeric": "no numeric swept parameter or no main metric",
    "not_saltelli": "not a saltelli design",
    "not_morris": "not a morris design",
    "no_boundary": "the file has no /boundary group (not a boundary scan)",
    "boundary_rows": "a boundary search's rows are its scan and bisection runs, not one run per design row; "
                     "\"Where it fails\" gives the design's indices of the edge",
    "no_morris_columns": "the file lacks /params/_morris.trajectory, .step, .factor and .direction",
    "no_saltelli_columns": "the file lacks /params/_saltelli.sample and /params/_saltelli.block",
    "replicates": "some (base sample, block) pairs occur more than once (replicates?); "
                  "the estimators need one run each",
}


def skip_reason(skip):
    """The sentence for a stats.Skip."""
    t = SKIPS[skip.why]
    return t if skip.value is None else t % skip.value


def _share(n, total):
    return "%.1f %%" % (100.0 * n / max(total, 1))


# ------------------------------------------------------------ sections
def overview(s, ov):
    s.p("File `%s`: %d runs of %d UAVs; spec `%s`; design: %s." % (
        ov.file, ov.n_runs, ov.n_uav, ov.spec_name or "?", ", ".join(ov.design) or "single run"))
    s.p("Tool %s (git %s), created %s." % ov.tool)
    if ov.swept:
        s.table(["swept parameter", "distinct values", "min", "max"],
                [[lab, n, "" if lo is None else fmt(lo), "" if hi is None else fmt(hi)]
                 for lab, n, lo, hi in ov.swept])
    rows = [[columns.MAIN_METRICS[role][1], q["units"], q["column"], q["n"]] +
            [fmt(q[k]) for k in ("min", "q25", "median", "q75", "max")] for role, q in ov.quantiles.items()]
    if rows:
        s.p("Main metrics over the runs with status `ok` (linear-interpolated quantiles):")
        s.table(["metric", "unit", "column", "n", "min", "25 %", "median", "75 %", "max"], rows)
    if ov.missing:
        s.p("Not in this file: %s (see analysis/slung_analysis/columns.py)." % ", ".join(ov.missing))
    if ov.empty_roles:
        s.p("No finite value in any run, left out of every figure: %s%s." % (
            ", ".join(columns.MAIN_METRICS[k][1] for k in ov.empty_roles),
            " (the scenario has no obstacle)" if "clearance_min" in ov.empty_roles else ""))


def tuning(s, t, figs):
    a, feas, best, oos = t.attrs, t.feasible, t.best, t.oos
    s.p("%d candidates (%d feasible) x %d inner runs, %s (%d NLopt calls), stopped by: %s. Objective: %s, %s." % (
        t.objective.size, int(feas.sum()), int(a["inner_runs"]), a["algorithm"], int(a["calls"]),
        a["stop_reason"], a["objective"], a["sense"]))
    s.table(["decision variable", "best candidate %d%s" % (best, "" if feas[best] else " (infeasible)")],
            [[name, fmt(t.x[name][best])] for name in t.names])
    rows = [[a["objective"], fmt(t.objective[best]), fmt(oos["objective"]) if oos is not None else ""]]
    for k, c in enumerate(t.constraints):
        rows.append([c, fmt(t.best_constraints[k]), fmt(oos["constraints"][k]) if oos is not None else ""])
    s.table(["", "in sample (%d runs)" % int(a["inner_runs"]),
             "out of sample (%d runs)" % int(oos["runs"]) if oos is not None else "out of sample (none)"], rows)
    s.fig(figs["tune_progress"],
          "Top: objective of each candidate, feasible (o) or not (x), and the best feasible so far. "
          "Bottom: the path of the decision variables.")
    s.fig(figs["tune_candidates"],
          "The objective against the decision variable." if len(t.names) == 1 else
          "The candidates over each pair of decision variables, coloured by the objective (x: infeasible).")


def status(s, st, fig, top):
    s.table(["status", "runs", "share"],
            [[n, c, _share(c, st.n_runs)] for n, c in st.counts.items() if c or n == "ok"])
    s.fig(fig, "Runs by status.")
    fr = st.failed_runs
    if fr["runs"]:
        s.p("Failure rate (status not ok): %d of %d runs = %s; %s." % (
            fr["failed"], fr["runs"], fmt(fr["rate"], 4), _interval_words(fr["ci95"])))
    if st.n_not_run:
        s.p("%d runs were not run (an unfinished sweep: `slung run --resume` completes it); "
            "they are left out of every section." % st.n_not_run)
    if st.causes:
        s.p("Failure kinds. `collided` is split by what the metrics say touched: the obstacle "
            "(clearance of a UAV, the load or a cable < 0), the UAVs each other (inter-agent "
            "distance < 2·uav_radius), and of those the runs where a UAV had flipped first "
            "(max tilt > 90°: it lost its attitude; the contact only ended the run).")
        s.table(["failure kind", "runs", "share of all runs"],
                [[c, n, _share(n, st.n_runs)] for c, n in sorted(st.causes.items(), key=lambda kv: -kv[1])])
    if st.fails:
        s.p("First failed runs (run, kind, its swept parameters, message):")
        s.table(["run", "kind"] + [lab for lab, _v in st.swept] + ["message"],
                [[f.run, f.cause] + [fmt(_scalar(v[f.run])) for _lab, v in st.swept] + [f.message]
                 for f in st.fails[:top]])


def _scalar(v):
    """A parameter's value as a table cell: a number, else its text."""
    v = v.decode() if isinstance(v, bytes) else v
    try:
        return float(v)
    except (TypeError, ValueError):
        return v


def _interval(ci):
    """"[0.0021, 0.0587]" (or "–" without runs)."""
    return "–" if ci[0] is None else "[%s, %s]" % (fmt(ci[0], 4), fmt(ci[1], 4))


def _interval_words(ci):
    return ("95%% confidence interval %s (two-sided Clopper-Pearson, exact: it covers the true rate in "
            "at least 95%% of sweeps, also with no or every run failed)" % _interval(ci))


def failure_rates(s, fr, fig):
    if fig is None:
        # a figure of empty bars says nothing; the tables below still give n per value
        s.p("No run failed (0 of %d): every value of every swept parameter has failure rate 0."
            % fr.n_done)
    else:
        s.fig(fig, "Share of failed runs per value (or quantile bin) of each swept parameter.")
    for lab, d in fr.rates.items():
        s.p("`%s` (%s):" % (lab, d["binning"]))
        s.table(["value", "runs", "failed", "rate", "95% interval"] + fr.causes,
                [[row["bin"], row["n"], row["n_failed"],
                  "%.3f" % row["rate"] if row["rate"] is not None else "–", _interval(row["ci95"])] +
                 [row["causes"][kk] for kk in fr.causes] for row in d["bins"]])
    s.p("Intervals: two-sided 95% Clopper-Pearson per value; a bin of few runs has a wide one.")


def distributions_intro(s):
    s.p("Box plots over runs with status `ok` (box: quartiles, line: median, whiskers: "
        "1.5 IQR, circles: outliers; n above a box: its runs). Metrics spanning more than two "
        "decades use a log axis.")


def distribution(s, ds, roles, fig, plabel):
    s.fig(fig, "Main metrics against `%s` (%s)." % (ds.param, ds.kind))
    if ds.kind == "values":  # few values: the medians are worth reading as numbers
        s.p("Medians per value of `%s` (runs with status `ok`; n = ok runs):" % ds.param)
        s.table([plabel(ds.param), "n ok"] + ["%s (%s)" % (roles[ro][2], roles[ro][3]) for ro in ds.rows],
                [[bl, ds.n_ok[b]] + [fmt(ds.rows[ro][b]["median"]) for ro in ds.rows]
                 for b, bl in enumerate(ds.labels)])


def gain_map(s, gm, fig):
    ax_names, cells = gm.axes, gm.cells
    three = cells.z_labels is not None
    s.p("Median of **%s** over the runs with status `ok` in each cell of `%s` × `%s`%s%s. "
        "Yellow is better (%s values). Hatched cells had failed runs (the label says how many); "
        "grey cells with a cross had no run that finished `ok`%s. `--metric` and `--axes` "
        "(P1,P2 or P1,P2,P3 for one panel per value of P3) choose." % (
            gm.label, ax_names[0], ax_names[1],
            ", one panel per value of `%s`" % ax_names[2] if three else "",
            "; each cell pools the runs over %s" % ", ".join("`%s`" % p for p in gm.pooled)
            if gm.pooled else "", "lower" if gm.better == "low" else "higher",
            "; a green frame marks the %d cells where the UUB conditions (MODEL.md §9) hold in "
            "every run" % len(cells.uub_cells) if cells.uub_cells else
            "; the UUB conditions (MODEL.md §9) hold in no cell" if gm.uub_marked else ""))
    s.fig(fig, "Gain map of %s." % gm.label)
    if cells.failed_cells:
        s.table(list(ax_names[:3]) + ["runs", "failed"],
                [[cells.x_labels[c["ix"]], cells.y_labels[c["iy"]]] +
                 ([cells.z_labels[c["iz"]]] if three else []) + [c["n"], c["n_failed"]]
                 for c in cells.failed_cells])


UUB_CONDITIONS = {"cond_lambda_C": ("λ_min(C) > 0", "λ_min(C)"),
                  "cond_delta_gt_gamma": ("δ > γ", "δ − γ"),
                  "cond_k_ge_k_min": ("k ≥ k_min", "k − k_min")}
UUB_RATIOS = {"e1": "|e1|/B_s", "r": "|r|/B_s", "phi": "|φ|/φ-bound"}


def uub(s, u, fig, top):
    get = u.get
    crow = [[UUB_CONDITIONS[name][0], nh, u.n_done, UUB_CONDITIONS[name][1], fmt(q["min"], 3),
             fmt(q["median"], 3), fmt(q["max"], 3)] for name, nh, q in u.conditions]
    if crow:
        crow.append(["all three", u.n_hold_done, u.n_done, "", "", "", ""])
    if u.n_vacuous:
        s.p("%d of the runs where the conditions hold have no network (m = 0, no bias neuron): "
            "∇_m = 0 makes γ = 0, so δ > γ holds for free and the bound (B_s up to %s m) says "
            "nothing about the NN controller." % (u.n_vacuous, fmt(u.vacuous_bmax, 3)))
    if fig is not None:
        s.fig(fig, "Bound against measurement, log–log.")
    bad = u.violations
    s.p("The three conditions (λ_min(C) > 0, δ > γ, k ≥ k_min) hold in **%d** of %d runs. "
        "Runs where they hold and a measured settled maximum still exceeds its bound "
        "(|e1| or |r| > B_s, or |φ| > B_s/σ_min(L̃)) contradict the theory: **%d**."
        % (u.hold.sum(), u.n_runs, bad.size))
    if crow:
        s.p("Each condition, with its margin over the runs (a condition holds where its "
            "margin is > 0; ≥ 0 for k − k_min):")
        s.table(["condition", "runs where it holds", "of", "margin", "min", "median", "max"], crow)
    rq = [(k, u.per[k]["ratio_quantiles"]) for k in ("e1", "r", "phi") if k in u.per]
    if u.bound_quantiles is not None:
        s.p("Measured / bound where the conditions hold (median, max): " + "; ".join(
            "%s %s, %s" % (UUB_RATIOS[k], fmt(q["median"], 3), fmt(q["max"], 3)) for k, q in rq if q["n"]) + ".")
        qb = u.bound_quantiles
        s.p("B_s where the conditions hold: min %s, median %s, max %s (it bounds the stacked "
            "s = (|e1|, |r|, |M̃|), so it is compared with |e1| in m and |r| in m/s alike)."
            % (fmt(qb["min"], 3), fmt(qb["median"], 3), fmt(qb["max"], 3)))
    if u.n_no_bound:
        s.p("%d runs have no finite positive B_s (λ_min(C) ≤ 0: the bound does not exist) "
            "and are not in the plots." % u.n_no_bound)
    if fig is None:
        s.p("No run has a finite bound and a measurement, so there is no figure: the gains "
            "of this file never satisfy the conditions (see the margins above).")
    if u.n_violations_b37 is not None:
        s.p("Against the paper's closed form B_37 (not a valid bound in general, MODEL.md §9): "
            "%d runs exceed it." % u.n_violations_b37)
    if bad.size:
        rows = []
        for i in bad[:max(top, 50)]:
            rows.append([int(i), u.status[i]] + [fmt(get[k][i]) if get[k] is not None else "–"
                                                 for k in ("e1", "r", "phi", "B_s", "phi_bound")])
        s.table(["run", "status", "|e1|", "|r|", "|φ|", "B_s", "B_s/σ_min(L̃)"], rows)
        if bad.size > len(rows):
            s.p("… and %d more (all in summary.json)." % (bad.size - len(rows)))


def best_runs(s, b, roles):
    rows = []
    for run, vals in zip(b.runs, b.other_values):
        pv = run["params"]
        rows.append([run["run"], fmt(run["value"])] +
                    [fmt(pv[l]) if isinstance(pv[l], float) else pv[l] for l in b.params] +
                    [fmt(v) for v in vals] +
                    (["yes" if run["uub_conditions"] else "no"] if b.with_conditions else []))
    s.p("The %d runs with status `ok` with the %s **%s**%s, with other main metrics%s:" % (
        len(b.runs), "lowest" if b.better == "low" else "highest", b.label,
        " (%s)" % b.unit if b.unit else "",
        " and whether the UUB conditions hold" if b.with_conditions else ""))
    # headed by the column shown (role "swing_max" is the column swing_max_settled)
    s.table(["run", b.metric] + b.params +
            ["%s (%s)" % (str(roles[ro][1]).split("/")[-1], roles[ro][3]) for ro in b.others] +
            (["UUB conditions"] if b.with_conditions else []), rows)


def obstacle(s, ob, fig, n_top_failed):
    s.fig(fig, "Min clearance vs obstacle position.")
    sm = ob.summary["obstacle"]
    s.p("Min clearance over all runs: %s %s; %d runs below 0." % (fmt(sm["min"]), ob.unit, sm["n_negative"]))
    if sm["n_drawn_at_top"]:
        s.p("%d runs (%d of them failed) have a clearance above %s m, 1.25 × the largest of the "
            "runs that finished `ok`, and are drawn as triangles at the top: a failed run keeps "
            "the clearance of the part it flew, and these mostly ended before they reached "
            "the obstacle." % (sm["n_drawn_at_top"], n_top_failed, fmt(ob.ytop, 2)))
    if ob.path_bins is not None:
        out = ob.path_bins["bins"]
        s.p("By the distance of the obstacle's centre from the nearest UAV's straight reference "
            "path (start + Δ_i → goal + Δ_i; the obstacle's radius is not subtracted), %s:"
            % ob.path_bins["binning"])
        s.table(["distance (m)", "runs", "failed"] + list(out[0]["causes"]) +
                ["median clearance of ok runs (%s)" % ob.unit],
                [[row["bin"], row["n"], row["n_failed"]] + list(row["causes"].values()) +
                 [fmt(row["clearance_median_ok"])] for row in out])


def spearman(s, sp, fig):
    s.p("Spearman ρ over the runs with status `ok` (|ρ| near 1: the metric rises or falls "
        "monotonically with the parameter).")
    s.table(["parameter"] + sp.roles,
            [[lab] + [fmt(sp.rho[a, b], 2) for b in range(len(sp.roles))] for a, lab in enumerate(sp.params)])
    s.fig(fig, "Spearman rank correlations.")
    s.p("Runs each column left out: the failed ones (status not ok) and the ok ones whose "
        "metric is not finite.")
    s.table(["metric", "runs used", "dropped", "of them failed", "of them ok, metric not finite"],
            [[role, v["n_used"], v["n_dropped"], v["failed"], v["nonfinite"]] for role, v in sp.dropped.items()])
    failure_spearman(s, sp.params, sp.failure, sp.summary["spearman_failure"])


def failure_spearman(s, params, rho, fs):
    """Which parameters make it fail, by rank correlation with the indicator."""
    if not fs["n_failed"]:
        s.p("No run failed (0 of %d): the failure indicator is constant and has no correlation." % fs["n_used"])
        return
    s.p("Which parameters make it fail: Spearman ρ of each parameter with the failure indicator "
        "1{status not ok} over the %d runs done (%d failed; ρ > 0: failures grow with the "
        "parameter)." % (fs["n_used"], fs["n_failed"]))
    s.table(["parameter", "ρ with failure"], [[p, fmt(rho[a], 2)] for a, p in enumerate(params)])


def _dropped_words(d_):
    w = d_["dropped_rows"]
    parts = ["%d in failed runs" % w["failed"], "%d in ok runs" % w["ok"]]
    if w["not_run"]:
        parts.append("%d not run" % w["not_run"])
    if w["missing"]:
        parts.append("%d absent from the file" % w["missing"])
    return "; rows without a finite value: " + ", ".join(parts)


def sobol(s, sb, fig, fig_failure):
    s.p("First-order (Saltelli 2010) and total (Jansen) indices with 95 %% bootstrap intervals "
        "over the base samples. A base sample j is dropped when any of its d + 2 rows (A_j, B_j, "
        "AB_j^(1..d)) has no finite value; a failed run keeps the metrics gathered until it failed "
        "(MODEL.md §7) and counts where they are finite. Of %d base samples:" % sb.n_base)
    s.table(["metric", "N used", "N dropped", "why (rows)"],
            [[role, d_["n_used"], d_["n_dropped"], _dropped_words(d_)[2:]]
             for role, d_ in sb.summary["sobol"].items()])
    s.fig(fig, "Sobol indices per metric.")
    rows = []
    for role, d_ in sb.summary["sobol"].items():
        for p, v in d_["params"].items():
            rows.append([role, p] + _sobol_cells(v) + [d_["n_used"], d_["n_dropped"]])
    s.table(["metric", "parameter", "S1", "S1 95 % CI", "ST", "ST 95 % CI", "N used", "N dropped"], rows)
    fs = sb.summary["sobol_failure"]
    if not fs["n_failed"]:
        s.p("No run failed: the failure indicator is constant, it has no Sobol index.")
        return
    s.p("Which parameters make it fail: first-order and total indices of the failure indicator "
        "1{status not ok} (%d of %d runs failed), the same estimators and bootstrap; S_Ti is the "
        "share of the indicator's variance that goes away when parameter i is known with the "
        "others, S_i with it alone. N = %d base samples used, %d dropped%s." % (
            fs["n_failed"], fs["n_done"], fs["n_used"], fs["n_dropped"], _dropped_words(fs) if fs["n_dropped"] else ""))
    s.fig(fig_failure, "Sobol indices of the failure indicator.")
    s.table(["parameter", "S1", "S1 95 % CI", "ST", "ST 95 % CI", "ρ with failure"],
            [[p] + _sobol_cells(v) + [fmt(sb.failure_rho[i], 2)] for i, (p, v) in enumerate(fs["params"].items())])


def _sobol_cells(v):
    return [fmt(v["S1"], 3), "[%s, %s]" % (fmt(v["S1_ci"][0], 3), fmt(v["S1_ci"][1], 3)),
            fmt(v["ST"], 3), "[%s, %s]" % (fmt(v["ST_ci"][0], 3), fmt(v["ST_ci"][1], 3))]


def morris(s, mo, fig):
    s.p("Elementary effects (Morris 1991) of %d trajectories, p = %d levels, Δ = %s of each unit "
        "coordinate: EE = ±(f(after) − f(before))/Δ of the one factor a step moves; μ* = mean |EE| "
        "(Campolongo, Cariboni & Saltelli 2007) ranks the factors, σ large against μ* marks a "
        "non-linear or interacting one. EE are in the output's unit per unit coordinate (the "
        "parameter's whole range maps to 1). An effect whose two runs do not both have a finite "
        "value is dropped; a failed run keeps its metrics so far and counts where they are finite."
        % (mo.trajectories, mo.levels, fmt(mo.delta, 3)))
    if any(len(m) > 1 for m in mo.members):
        s.table(["factor (group)", "swept parameters it moves"],
                [[f, ", ".join(m)] for f, m in zip(mo.factors, mo.members) if len(m) > 1])
        s.p("A group's dimensions move in their own directions: its μ and σ mix signs; read μ* only.")
    fs = mo.summary["morris"]["failure"]
    if fs["n_failed"]:
        s.p("Which parameters make it fail: the elementary effects of the failure indicator "
            "1{status not ok} (%d of %d runs failed), ranked by μ* (the share of steps of a "
            "factor that switch a run between ok and failed, over Δ)." % (fs["n_failed"], fs["n_done"]))
        rows = sorted(fs["factors"].items(), key=lambda kv: -(kv[1]["mu_star"] or 0))
        s.table(["factor", "μ*", "μ", "σ", "effects", "dropped"],
                [[f, fmt(v["mu_star"], 3), fmt(v["mu"], 3), fmt(v["sigma"], 3), v["n_used"], v["n_dropped"]]
                 for f, v in rows])
    else:
        s.p("No run failed: the failure indicator has no elementary effect.")
    s.fig(fig, "μ* against σ per output; dashed: σ = μ*.")
    rows = []
    for role, ent in mo.summary["morris"]["metrics"].items():
        for f, v in ent.items():
            rows.append([role, f, fmt(v["mu_star"], 3), fmt(v["mu"], 3), fmt(v["sigma"], 3), v["n_used"],
                         v["n_dropped"]])
    s.table(["metric", "factor", "μ*", "μ", "σ", "effects", "dropped"], rows)


def boundary(s, bd, fig):
    info = bd.summary["boundary"]
    unit = " " + bd.axis_units if bd.axis_units else ""
    s.p("A boundary scan along `%s` over [%s, %s]%s (%s scan points, then bisection to a tolerance of "
        "%s%s): a run fails when %s. Per outer point the bracket of its first failure: the last ok "
        "run before it and the first failed run; the edge is their midpoint." % (
            bd.axis, fmt(bd.attrs["range_lo"]), fmt(bd.attrs["range_hi"]), unit, fmt(bd.attrs["scan_points"]),
            fmt(bd.attrs["tolerance"]), unit, bd.fails or "its status is not ok"))
    n = info["n_points"]
    words = ["%d outer points" % n]
    if info["edge_min"] is not None:
        words.append("edge from %s to %s%s" % (fmt(info["edge_min"]), fmt(info["edge_max"]), unit))
    if info["n_fail_at_start"]:
        words.append("failing from the first scan point (the boundary is below the range): %d"
                     % info["n_fail_at_start"])
    if info["n_no_failure"]:
        words.append("never failing in the range (the boundary is above it): %d" % info["n_no_failure"])
    if info["n_nonmonotone"]:
        words.append("non-monotone (the status changes back to ok along the scan: every bracket is drawn and "
                     "listed; the first is the edge): %d" % info["n_nonmonotone"])
    s.p("; ".join(words) + ".")
    if info["runs"] is not None:
        cost = "The search took %d runs" % info["runs"]
        if np.isfinite(bd.attrs["rounds"]):
            cost += " in %d rounds" % int(bd.attrs["rounds"])
        if np.isfinite(bd.attrs["dense_grid_runs"]):
            cost += "; a grid of the tolerance's resolution over the range would take %d" % int(
                bd.attrs["dense_grid_runs"])
        if np.isfinite(bd.attrs["scan_step"]):
            cost += ". The scan step, %s%s, is its resolution: a failure between two ok scan values closer " \
                    "than that is not seen" % (fmt(bd.attrs["scan_step"]), unit)
        s.p(cost + ".")
    if fig is not None:
        nonmono = bool((~bd.monotone).any())
        s.fig(fig, "The %s at failure per outer point: dot = edge, bar = bracket [last ok, first failed]%s."
              % (bd.axis, ("; colour = edge" + (", red frame = non-monotone" if nonmono else "")) if len(bd.outer) == 2
                 else ("; hollow = non-monotone (its brackets beside it: red ok → failed, green failed → ok)"
                       if nonmono else "")))
    s.table([p for p, _v, _u in bd.outer] + ["last ok", "first failed", "edge", "monotone", "changes", "runs"],
            [[fmt(_scalar(v)) for v in pt["outer"].values()] +
             [fmt(pt["last_ok"]), fmt(pt["first_failed"]), fmt(pt["edge"]), "yes" if pt["monotone"] else "**no**",
              fmt(pt["changes"]), fmt(pt["runs"])] for pt in info["points"]])
    br = bd.brackets
    nm = [i for i in range(n) if not bd.monotone[i]]
    if nm and br["point"].size:
        rows = [[int(p), fmt(a), fmt(b_), "ok → failed" if dr > 0 else "failed → ok"]
                for p, a, b_, dr in zip(br["point"], br["lo"], br["hi"], br["direction"]) if int(p) in nm]
        s.p("Every status change of the non-monotone points (bracket after bisection):")
        s.table(["point", "lo", "hi", "change"], rows)
    fr = bd.rate
    if fr["runs"]:
        s.p("Failure rate of the runs done: %d of %d = %s; %s. The scan and bisection choose their runs, so "
            "this is a rate of this sweep's runs, not a failure probability of the outer parameters' "
            "distribution." % (fr["failed"], fr["runs"], fmt(fr["rate"], 4), _interval_words(fr["ci95"])))
    if bd.subset is not None:
        sb = bd.subset
        cov = sb["cov"]
        s.p("Subset simulation: P_f = %s ± %s (coefficient of variation %s) from %s runs." % (
            fmt(sb["P_f"], 4), fmt(sb["P_f"] * cov, 3) if cov == cov else "–", fmt(cov, 3), fmt(sb["runs"])))
    if bd.drivers:
        s.p("The parameters that drive failure, strongest first: the outer design's indices of the edge (which "
            "parameters move the boundary; points failing from the range's start or never drop out) and the "
            "failure indicator's indices of this report:")
        s.table(["measure", "parameter", "value", "95 % CI"],
                [[x["method"], x["param"], fmt(x["value"], 3),
                  "" if not x["ci"] else "[%s, %s]" % (fmt(x["ci"][0], 3), fmt(x["ci"][1], 3))] for x in bd.drivers])
    else:
        s.p("Which parameters drive failure needs points of a saltelli or morris design (their indices of the "
            "edge), or a random, saltelli or morris design of runs with failures; this file has neither.")


# ------------------------------------------------------------- render
def markdown(title, sections):
    out = ["# " + title, ""]
    for s in sections:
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


def _inline(text):
    t = html.escape(text)
    parts = t.split("`")
    t = "".join("<code>%s</code>" % p if k % 2 else p for k, p in enumerate(parts))
    parts = t.split("**")
    return "".join("<b>%s</b>" % p if k % 2 else p for k, p in enumerate(parts))


# The page fits any window from about 600 px up, and prints: the text column is at most
# 1200 px; figures scale down to it (never up); a table wider than the column scrolls in
# its own box (.scroll), not the page; headers wrap, even inside a long column name.
# tests/python/test_report_layout.py measures it in headless Chromium at 1280 and 1920 px.
# In print each figure takes its own width (--w, from the PNG: at most 7 in, its fonts
# >= 8 pt there), inside 0.5-in margins of A4 or Letter (7.27 or 7.5 in); a table is at
# 8 pt and wraps its headers after `_ . / ,` instead of scrolling; a table whose headers
# cannot fit side by side so (.tight) wraps them anywhere; one whose columns cannot stand
# side by side prints as several tables of a few columns each (.print-only), each led by
# the first column, and a column too wide alone (.wide) wraps inside its numbers too; no
# background, no link bar.
# tests/python/test_report_print.py prints it to PDF and measures the pages.
PAGE_CSS = (
    "*,*::before,*::after{box-sizing:border-box}"
    "body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em;line-height:1.35}"
    "figure{margin:1em 0}img{display:block;max-width:100%;height:auto}"
    "figcaption{font-size:0.9em;color:#333}"
    "p,figcaption,li{overflow-wrap:break-word}"
    ".scroll{max-width:100%;overflow-x:auto}"
    "table{border-collapse:collapse;margin:0.5em 0;font-size:0.9em}"
    "td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}"
    "th{background:#eee}.skip{color:#777;font-style:italic}"
    "nav a{margin-right:1em;display:inline-block}.print-only{display:none}"
    "@page{margin:0.5in}"
    "@media print{body{max-width:none;padding:0;font-size:10pt;background:none;color:#000}"
    "nav,.screen-only{display:none}.print-only{display:block}img{width:var(--w,100%);max-width:100%}"
    ".scroll{overflow:visible}table{font-size:8pt;max-width:100%}"
    "td,th{padding:1px 3px;overflow-wrap:break-word}th{background:none}"
    ".tight th,.wide td,.wide th{overflow-wrap:anywhere}"
    "code{overflow-wrap:anywhere}figcaption{font-size:9pt}"
    "h1,h2{break-after:avoid}figure,tr{break-inside:avoid}}")


def png_inches(data):
    """(width, height) in inches of a PNG from its pHYs chunk (matplotlib writes the dpi
    there), or None without one."""
    w, h = struct.unpack(">II", data[16:24])
    k = data.find(b"pHYs")
    if k < 0 or data[k + 12] != 1:  # unit 1: pixels per metre
        return None
    px, py = struct.unpack(">II", data[k + 4:k + 12])
    return w / px / 0.0254, h / py / 0.0254


# what a table needs side by side in print: 8-pt characters about 4.6 pt wide (5 in bold
# headers), 8 pt of padding and borders a column; the page's text is 7.27 in (A4) = 523 pt
PRINT_TABLE_PT = 520


# where a cell may wrap: at spaces, and after `_`, `.`, `/`, `,` before a letter (names,
# not numbers: 0.0123 stays whole)
_BREAK = re.compile(r"\s+|(?<=[_./,])(?=[A-Za-z{\[])")


def _print_needs(header, rows, with_header=True):
    """Points each column needs in print, wrapped where it may wrap (padding included)."""
    longest = lambda cells, pt: [pt * max(len(w) for c in col for w in _BREAK.split(c)) for col in cells]
    need = longest(zip(*[[str(c) for c in row] for row in rows]), 4.6) if rows else [0] * len(header)
    if with_header:
        need = [max(a, b) for a, b in zip(need, longest([[str(h)] for h in header], 5.0))]
    return [w + 8 for w in need]


def _print_class(header, rows):
    if sum(_print_needs(header, rows, with_header=False)) > PRINT_TABLE_PT:
        return "wide"
    return "tight" if sum(_print_needs(header, rows)) > PRINT_TABLE_PT else ""


def _column_groups(header, rows):
    """The columns in groups that fit the printed page side by side, each led by the first
    column (what a row is: the run, the value); one group when they all fit."""
    need = _print_needs(header, rows)
    groups, cur, width = [], [], need[0]
    for j in range(1, len(need)):
        if cur and width + need[j] > PRINT_TABLE_PT:
            groups.append([0] + cur)
            cur, width = [], need[0]
        cur.append(j)
        width += need[j]
    return groups + [[0] + cur] if cur or not groups else groups


def _table(header, rows, cls=""):
    out = ["<table%s><tr>%s</tr>" % (" class='%s'" % cls if cls else "",
                                     "".join("<th>%s</th>" % _header(h) for h in header))]
    out += ["<tr>%s</tr>" % "".join("<td>%s</td>" % _cell(c) for c in row) for row in rows]
    return out + ["</table>"]


def _cell(text):
    """A table cell that may wrap inside a long name (after `_`, `.`, `/`, `,`)."""
    return re.sub(r"([_./,])(?=[A-Za-z{\[])", r"\1<wbr>", html.escape(str(text)))


def _header(text):
    """A table header that may wrap after `_`, `.`, `/` and `,` too (long column names)."""
    return re.sub(r"([_./,])(?=\w)", r"\1<wbr>", html.escape(str(text)))


def html_page(title, sections, outdir):
    """Self-contained: the PNGs in `outdir` are embedded as base64."""
    out = ["<!DOCTYPE html><html><head><meta charset='utf-8'>"
           "<meta name='viewport' content='width=device-width, initial-scale=1'><title>%s</title>"
           % html.escape(title),
           "<style>%s</style></head><body>" % PAGE_CSS,
           "<h1>%s</h1><nav>" % html.escape(title)]
    out += ["<a href='#%s'>%s</a>" % (s.key, html.escape(s.title)) for s in sections]
    out.append("</nav>")
    for s in sections:
        out.append("<h2 id='%s'>%s</h2>" % (s.key, html.escape(s.title)))
        if s.skipped:
            out.append("<p class='skip'>Skipped: %s.</p>" % html.escape(s.skipped))
            continue
        for b in s.blocks:
            if b[0] == "p":
                out.append("<p>%s</p>" % _inline(b[1]))
            elif b[0] == "fig":
                with open(os.path.join(outdir, b[1]), "rb") as f:
                    raw = f.read()
                size = png_inches(raw)
                width = " style='--w:%.2fin'" % size[0] if size else ""
                out.append("<figure><img alt='%s'%s src='data:image/png;base64,%s'>"
                           "<figcaption>%s (%s)</figcaption></figure>"
                           % (html.escape(b[2]), width, base64.b64encode(raw).decode(), _inline(b[2]),
                              html.escape(b[1])))
            else:
                header, rows = b[1], b[2]
                groups = _column_groups(header, rows)
                if len(groups) == 1:
                    out += ["<div class='scroll'>"] + _table(header, rows, _print_class(header, rows)) + ["</div>"]
                    continue
                # too wide for the printed page: on screen it scrolls, in print it is
                # several tables of a few columns each
                out += ["<div class='scroll screen-only'>"] + _table(header, rows) + ["</div><div class='print-only'>"]
                for g in groups:
                    sub_h, sub_r = [header[j] for j in g], [[row[j] for j in g] for row in rows]
                    out += _table(sub_h, sub_r, _print_class(sub_h, sub_r))
                out.append("</div>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"
