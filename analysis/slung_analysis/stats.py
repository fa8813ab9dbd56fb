"""The numbers of each report section, computed from a loaded Results.

No matplotlib and no prose: figures.py draws these numbers and text.py
writes them up. Each section function returns a dataclass, whose `summary`
holds the entries of summary.json in the order the report writes them, or
a Skip saying why the section does not apply (text.py words it).
"""
import json
import os
from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np

from . import columns
from .results import InputFileError
from .style import with_unit

MAX_CATEGORIES = 10  # a parameter with more distinct values is binned
N_BINS = 6           # quantile bins for continuous parameters
MAX_FACETS = 8       # a third gain-map axis with at most this many values: one panel each
GAIN_ORDER = ["control.nngdac.k", "control.nngdac.rho", "control.nngdac.delta"]  # MODEL.md §4.1


# why a section does not apply, and the number or name the sentence needs
Skip = namedtuple("Skip", "why value", defaults=(None,))
# a failed run
Failed = namedtuple("Failed", "run cause message")


# ------------------------------------------------------------------ helpers
CONFIDENCE = 0.95  # of every failure rate's interval in the report


def clopper_pearson(k, n, confidence=CONFIDENCE):
    """The two-sided exact (Clopper-Pearson) interval of a failure rate, k of
    n runs: each side at (1 + confidence)/2, as `slung info` prints it (the
    C++ side's stats::failure_interval). (None, None) without runs."""
    if n == 0:
        return (None, None)
    from scipy.stats import beta
    tail = (1.0 - confidence) / 2.0
    lo = 0.0 if k == 0 else float(beta.ppf(tail, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - tail, k + 1, n - k))
    return (lo, hi)


def jnum(x):
    """JSON-safe number (NaN/inf → None)."""
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def pyval(x):
    """A value as plain Python for JSON (bytes decoded, NaN → None)."""
    if isinstance(x, bytes):
        return x.decode()
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    if isinstance(x, np.ndarray):
        return x.tolist()
    return x


def fmt(x, digits=4):
    """A number as shown in tables and bin labels ("–" for none)."""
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


def best_so_far(obj, feasible, sense="minimize"):
    """The best feasible objective among candidates 0..i, for each i (NaN
    before the first feasible one)."""
    sign = -1.0 if sense == "maximize" else 1.0
    out = np.full(obj.size, np.nan)
    cur = np.nan
    for i in range(obj.size):
        if feasible[i] and np.isfinite(obj[i]) and not (sign * obj[i] >= sign * cur):
            cur = obj[i]
        out[i] = cur
    return out


def _text(v):
    return v.decode() if isinstance(v, bytes) else v


# ------------------------------------------------------------ the file
@dataclass
class Data:
    """What every section reads: the file, its swept columns, the main
    metrics that have a finite value, failure causes and UUB conditions."""
    res: object
    swept: list
    roles: dict         # role -> (values, column, label, unit, better)
    empty_roles: list   # in the file but without a finite value (no obstacle: no clearance)
    cause: np.ndarray
    hold: object        # UUB conditions per run, or None
    uub_relevant: bool

    def plabel(self, lab):
        """Axis label of a swept parameter, with its unit ("dimensionless" for a number
        without one); a parameter of names (bins_for's "categorical") has none."""
        v = dict(self.swept).get(lab)
        if v is not None and bins_for(v)[2] == "categorical":
            return lab
        return with_unit(lab, self.res.param_unit(lab))


def load(res):
    roles, empty = {}, []
    for role, spec in columns.MAIN_METRICS.items():
        v, src = res.role(role)
        if v is None:
            continue
        if np.isfinite(v).any():
            roles[role] = (v, src, spec[1], spec[2], spec[5])
        else:
            empty.append(role)
    swept = res.swept_columns()
    # UUB marks in the gain map and best runs only where they can say
    # something: a gain is swept or some run satisfies the conditions
    cond = res.role("conditions")[0]
    hold = None if cond is None else cond > 0.5
    relevant = hold is not None and (bool(np.any(hold)) or any(lab in GAIN_ORDER for lab, _ in swept))
    return Data(res, swept, roles, empty, res.failure_causes(), hold, relevant)


def head_summary(d):
    r = d.res
    return {"file": os.path.abspath(r.path), "spec_name": r.spec_name,
            "n_runs": r.n_runs, "n_uav": r.n_uav, "varied_params": r.varied,
            "design": sorted(r.design_kinds()), "skipped": {}, "figures": []}


# ------------------------------------------------------------ sections
@dataclass
class Overview:
    file: str
    n_runs: int
    n_uav: int
    spec_name: object
    design: list
    tool: tuple              # tool_version, git_sha, created
    swept: list              # (label, distinct values, min, max; None if not numeric)
    quantiles: dict          # role -> five numbers with column and units
    missing: list
    empty_roles: list
    summary: dict = field(default_factory=dict)


def overview(d):
    r = d.res
    a = r.attrs
    tool = tuple((v.decode() if isinstance(v, bytes) else str(v)) for v in
                 (a.get("tool_version", "?"), a.get("git_sha", "?"), a.get("created", "?")))
    swept = [(lab, len(np.unique(v)), np.min(v) if v.dtype.kind in "fiu" else None,
              np.max(v) if v.dtype.kind in "fiu" else None) for lab, v in d.swept]
    qs = {role: dict(quantiles(v[r.ok]), column=src, units=unit)
          for role, (v, src, lab, unit, _b) in d.roles.items()}
    missing = [k for k in columns.MAIN_METRICS if k not in d.roles and k not in d.empty_roles]
    return Overview(os.path.basename(r.path), r.n_runs, r.n_uav, r.spec_name, sorted(r.design_kinds()),
                    tool, swept, qs, missing, list(d.empty_roles), {"quantiles": qs})


@dataclass
class Tuning:
    attrs: dict
    objective: np.ndarray
    feasible: np.ndarray
    names: list
    x: dict
    constraints: list
    best: int
    best_constraints: list   # each constraint's value at the best candidate
    oos: object              # {"objective", "runs", "constraints"} or None
    best_so_far: np.ndarray
    summary: dict = field(default_factory=dict)
    x_units: dict = field(default_factory=dict)   # decision variable -> its /params units
    objective_unit: str = ""                      # the objective metric's units


def _objective_unit(f):
    """Units of the metric the tune block's objective is a statistic of ("" if unknown)."""
    try:
        metric = json.loads(_text(f.attrs["spec"]))["tune"]["objective"]["metric"]
    except (KeyError, ValueError, TypeError):
        return ""
    group, name = ("uub", metric[4:]) if metric.startswith("uub.") else ("metrics", metric)
    if metric == "failure_rate" or group not in f or name not in f[group]:
        return ""
    return _text(f[group][name].attrs.get("units", ""))


def tuning(d):
    """`slung tune` files: the search, the best candidate in and out of sample."""
    f = d.res.f
    if "tune" not in f:
        return None
    t = f["tune"]
    a = {k: _text(v) for k, v in t.attrs.items()}
    obj = t["objective"][()]
    feas = t["feasible"][()].astype(bool)
    names = json.loads(a["variables"])
    x = {n: t["x"][n][()] for n in names}
    cons = json.loads(a["constraints"])
    best = int(a["best_candidate"])
    oos = None
    if "out_of_sample" in t:
        o = t["out_of_sample"].attrs
        oos = {"objective": o["objective"], "runs": o["runs"],
               "constraints": [o["constraint.%d" % k] for k in range(len(cons))]}
    bc = [t["constraints"][str(k)][best] for k in range(len(cons))]
    summary = {"tuning": {"best": best, "best_feasible": bool(feas[best]),
                          "x": {k: jnum(v[best]) for k, v in x.items()},
                          "objective": jnum(obj[best]),
                          "objective_out_of_sample": jnum(oos["objective"]) if oos is not None else None}}
    return Tuning(a, obj, feas, names, x, cons, best, bc, oos, best_so_far(obj, feas, a["sense"]), summary,
                  {n: d.res.param_unit(n) for n in names}, _objective_unit(f))


@dataclass
class Status:
    n_runs: int
    names: list
    counts: dict
    n_not_run: int
    causes: dict
    fails: list              # Failed per failed run, in run order
    failed_runs: dict        # {runs, failed, rate, ci95}: of the runs done
    summary: dict = field(default_factory=dict)
    swept: list = field(default_factory=list)   # (label, values) of the swept parameters


def status(d):
    r = d.res
    names = [r.status_names[k] for k in sorted(r.status_names)]
    counts = {n: int(np.count_nonzero(r.status == n)) for n in names}
    fails = [Failed(i, d.cause[i], r.messages[i]) for i in np.flatnonzero(r.failed)]
    causes = {}
    for c in d.cause[r.failed]:
        causes[c] = causes.get(c, 0) + 1
    n_not_run = 0 if r.done.all() else int(np.count_nonzero(~r.done))
    n_done, n_failed = int(np.count_nonzero(r.done)), int(np.count_nonzero(r.failed))
    rate = {"runs": n_done, "failed": n_failed, "rate": n_failed / n_done if n_done else None,
            "ci95": list(clopper_pearson(n_failed, n_done))}
    return Status(r.n_runs, names, counts, n_not_run, causes, fails, rate,
                  {"status_counts": counts, "failure_causes": causes, "failed_runs": rate}, list(d.swept))


@dataclass
class FailureRates:
    kinds: list              # statuses other than ok/not_run that occur
    causes: list             # failure kinds that occur
    n_done: int
    rates: dict              # parameter -> {"binning", "bins": [{bin, n, n_failed, rate, ci95, kinds, causes}]}
    summary: dict = field(default_factory=dict)


def failure_rates(d):
    if not d.swept:
        return Skip("not_swept")
    r = d.res
    kinds = [n for n in sorted(set(r.status.tolist())) if n not in ("ok", "not_run")]
    causes = sorted(set(d.cause[r.failed].tolist()))
    out = {}
    for lab, v in d.swept:
        labels, idx, kind = bins_for(v)
        rows = []
        for b, bl in enumerate(labels):
            m = (idx == b) & r.done
            nb = int(m.sum())
            kc = {kk: int(np.count_nonzero(r.status[m] == kk)) for kk in kinds}
            cc = {kk: int(np.count_nonzero(d.cause[m] == kk)) for kk in causes}
            nf = int(np.count_nonzero(r.failed[m]))
            rows.append({"bin": bl, "n": nb, "n_failed": nf, "rate": nf / nb if nb else None,
                         "ci95": list(clopper_pearson(nf, nb)), "kinds": kc, "causes": cc})
        out[lab] = {"binning": kind, "bins": rows}
    return FailureRates(kinds, causes, int(r.done.sum()), out, {"failure_rate": out})


@dataclass
class Distribution:
    """One swept parameter: the ok runs of each main metric per bin."""
    param: str
    labels: list
    kind: str
    data: dict               # role -> [finite values per bin]
    rows: dict               # role -> [quantiles per bin, with "bin"]
    n_ok: list               # ok runs per bin


@dataclass
class Distributions:
    params: list             # a Distribution per swept parameter
    summary: dict = field(default_factory=dict)


def distributions(d):
    if not d.swept:
        return Skip("not_swept")
    if not d.roles:
        return Skip("no_main_metric")
    r = d.res
    out = []
    for lab, v in d.swept:
        labels, idx, kind = bins_for(v)
        data, rows = {}, {}
        for role, (mv, *_r) in d.roles.items():
            data[role], rows[role] = [], []
            for b, bl in enumerate(labels):
                x = mv[(idx == b) & r.ok]
                x = x[np.isfinite(x)]
                data[role].append(x)
                rows[role].append(dict(quantiles(x), bin=bl))
        n_ok = [int(np.count_nonzero((idx == b) & r.ok)) for b in range(len(labels))]
        out.append(Distribution(lab, labels, kind, data, rows, n_ok))
    return Distributions(out, {"distributions": {ds.param: ds.rows for ds in out}})


def metric_column(d, name):
    """(values, label, unit, better, key) for --metric: a role or a column name."""
    if name in d.roles:
        v, src, lab, unit, better = d.roles[name]
        return v, lab, unit, better, name
    v, unit = d.res.column(name)
    better = "high" if ("clearance" in name or "distance_min" in name) else "low"
    return v, name, unit, better, name


def default_metric(d, metric_arg):
    if metric_arg:
        return metric_arg
    # an obstacle-placement study asks about clearance, not tracking
    if d.swept and all(lab.startswith("obstacles.") for lab, _ in d.swept) \
            and "clearance_min" in d.roles:
        return "clearance_min"
    if "tracking_settled" in d.roles:
        return "tracking_settled"
    names = d.res.metric_names()
    if not names:
        raise InputFileError("the file has no /metrics")
    return names[0]


def gain_map_axes(d, axes_arg):
    """The swept parameters of the gain map: x, y and perhaps one panel per
    value of a third."""
    labels = [lab for lab, _ in d.swept]
    swept = dict(d.swept)
    if axes_arg:
        for a in axes_arg:
            if a not in labels:
                raise InputFileError("--axes: %r is not a swept parameter; swept: %s"
                                     % (a, ", ".join(labels) or "none"))
        return list(axes_arg)

    # the file keeps the spec canonically (keys sorted), so the order the
    # user wrote is lost: the paper's gains k, ρ, δ in that order, then
    # the grid parameters with more values first
    def key(p):
        return (GAIN_ORDER.index(p) if p in GAIN_ORDER else len(GAIN_ORDER),
                -len(np.unique(swept[p])), p)
    grid = sorted((p for p in d.res.grid_paths() if p in labels), key=key)
    ax_names = (grid + [lab for lab in labels if lab not in grid])[:2]
    # a third grid parameter with few values becomes one panel per value
    if len(grid) >= 3 and len(np.unique(swept[grid[2]])) <= MAX_FACETS:
        ax_names = grid[:3]
    return ax_names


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


@dataclass
class GainCells:
    """Cells of x × y (one panel per z value): median of the ok runs, runs,
    failed runs and whether the UUB conditions hold in every run."""
    x_labels: list
    y_labels: list
    z_labels: object         # None without a third axis
    panels: list             # (median, n, n_failed, uub) arrays [y][x] per panel
    failed_cells: list
    uub_cells: list
    scale: object            # ("log" | "linear", lo, hi) of the colours, None without a median
    flat: bool               # all medians within 2 %: scale widened to ±5 %

    def info(self):
        """The gain map's entry of summary.json (cells [y][x], or [z][y][x])."""
        info = {"x_labels": self.x_labels, "y_labels": self.y_labels, "failed_cells": self.failed_cells,
                "uub_cells": self.uub_cells, "flat_scale": self.flat}
        nx, ny = len(self.x_labels), len(self.y_labels)
        one = self.z_labels is None
        pick = (lambda f: f(self.panels[0])) if one else (lambda f: [f(st) for st in self.panels])
        info["median"] = pick(lambda st: [[jnum(st[0][b, a]) for a in range(nx)] for b in range(ny)])
        info["n"] = pick(lambda st: st[1].tolist())
        info["n_failed"] = pick(lambda st: st[2].tolist())
        if not one:
            info["z_labels"] = self.z_labels
        return info


def gain_cells(vx, vy, metric, ok, done=None, vz=None, hold=None):
    done = np.ones(len(ok), bool) if done is None else done
    xl, xi, _ = bins_for(vx)
    yl, yi, _ = bins_for(vy)
    nx, ny = len(xl), len(yl)
    if vz is None:
        zl, zi = None, np.zeros(len(ok), int)
    else:
        zl, zi, _ = bins_for(vz)
    nz = 1 if vz is None else len(zl)
    panels = [_cell_stats(xi, yi, nx, ny, metric, ok, done, hold, zi == c) for c in range(nz)]
    failed, uub_cells = [], []
    for c, (med, n, nf, uub) in enumerate(panels):
        z = {"iz": c} if vz is not None else {}
        for a in range(nx):
            for b in range(ny):
                if n[b, a] == 0:
                    continue
                if uub[b, a]:
                    uub_cells.append(dict({"ix": a, "iy": b}, **z))
                if nf[b, a]:
                    failed.append(dict({"ix": a, "iy": b, "n": int(n[b, a]), "n_failed": int(nf[b, a])}, **z))
    finite = np.concatenate([st[0][np.isfinite(st[0])] for st in panels])
    flat, scale = False, None
    if finite.size and finite.min() > 0 and finite.max() / finite.min() > 30:
        scale = ("log", finite.min(), finite.max())
    elif finite.size:
        lo, hi = finite.min(), finite.max()
        mid = 0.5 * (lo + hi)
        # medians that agree to 2 % would get the full colour range for
        # differences nobody should read: widen the scale to ±5 % of the value
        if hi - lo <= 0.02 * max(abs(lo), abs(hi)):
            flat = True
            half = 0.05 * abs(mid) if mid != 0 else 1.0
            lo, hi = mid - half, mid + half
        scale = ("linear", lo, hi)
    return GainCells(xl, yl, zl, panels, failed, uub_cells, scale, flat)


@dataclass
class GainMap:
    axes: list
    metric: str              # the role or column ranked
    label: str
    unit: str
    better: str
    pooled: list             # swept parameters the cells pool over
    uub_marked: bool         # hold was given: frames where the conditions hold
    cells: GainCells
    summary: dict = field(default_factory=dict)


def gain_map(d, metric_arg=None, axes_arg=None):
    r = d.res
    ax_names = gain_map_axes(d, axes_arg)
    if len(ax_names) < 2:
        return Skip("one_axis", len(d.swept))
    mv, mlab, unit, better, mkey = metric_column(d, default_metric(d, metric_arg))
    swept = dict(d.swept)
    vz = swept[ax_names[2]] if len(ax_names) > 2 else None
    hold = d.hold if d.uub_relevant else None
    cells = gain_cells(swept[ax_names[0]], swept[ax_names[1]], mv, r.ok, r.done, vz=vz, hold=hold)
    pooled = [lab for lab, _ in d.swept if lab not in ax_names]
    info = cells.info()
    info.update({"metric": mkey, "axes": ax_names})
    info["pooled_over"] = pooled
    return GainMap(ax_names, mkey, mlab, unit, better, pooled, hold is not None, cells, {"gain_map": info})


@dataclass
class Uub:
    n_runs: int
    status: np.ndarray
    n_done: int
    hold: np.ndarray
    get: dict                # role -> values or None (columns.UUB)
    conditions: list         # (name, n holding, margin quantiles) per condition in the file
    n_hold_done: int
    n_vacuous: int           # conditions hold without a network (m = 0, no bias)
    vacuous_bmax: object
    plot: list               # (measured role, bound role, finite positive mask)
    per: dict
    violations: np.ndarray
    n_violations_b37: object
    bound_quantiles: dict    # B_s where the conditions hold
    n_no_bound: int
    summary: dict = field(default_factory=dict)


UUB_PAIRS = [("e1", "B_s"), ("r", "B_s"), ("phi", "phi_bound")]


def uub(d):
    r = d.res
    get = {k: r.role(k)[0] for k in columns.UUB}
    if get["B_s"] is None or (get["e1"] is None and get["r"] is None and get["phi"] is None):
        return Skip("no_uub")
    cond = get["conditions"]
    hold = (cond > 0.5) if cond is not None else np.zeros(r.n_runs, bool)
    done = r.done
    # the three conditions one by one, with their margins: how far from holding
    ucol = lambda n: (np.asarray(r.f["uub"][n][()], float) if n in r.f["uub"] else None)
    margins = [("cond_lambda_C", ucol("lambda_min_C")),
               ("cond_delta_gt_gamma", ucol("delta") - ucol("gamma") if ucol("delta") is not None and
                ucol("gamma") is not None else None),
               ("cond_k_ge_k_min", ucol("k") - ucol("k_min") if ucol("k") is not None and
                ucol("k_min") is not None else None)]
    conds, csum = [], {}
    for name, marg in margins:
        c = ucol(name)
        if c is None:
            continue
        nh = int(np.count_nonzero((c > 0.5) & done))
        q = quantiles(marg[done]) if marg is not None else quantiles([])
        csum[name] = {"n_hold": nh, "margin": q}
        conds.append((name, nh, q))
    # m = 0 without bias: no network, ∇_m = 0, γ = 0, so δ > γ holds for free
    neurons, bias = r.param("control.rbf.neurons"), r.param("control.rbf.bias")
    nn_off = (np.zeros(r.n_runs, bool) if neurons is None or bias is None else
              (np.asarray(neurons, float) == 0) & ~np.asarray(bias, bool))
    n_vac = int(np.count_nonzero(hold & done & nn_off))
    bmax = np.nanmax(get["B_s"][hold & done & nn_off]) if n_vac else None
    viol = np.zeros(r.n_runs, bool)
    per, plot = {}, []
    for mk, bk in UUB_PAIRS:
        meas, bnd = get[mk], get[bk]
        if meas is None or bnd is None:
            continue
        ok = np.isfinite(meas) & np.isfinite(bnd) & (bnd > 0) & (meas > 0)
        v = ok & hold & (meas > bnd)
        viol |= v
        per[mk] = {"n_plotted": int(ok.sum()), "n_violations": int(v.sum()),
                   "ratio_quantiles": quantiles(meas[ok & hold] / bnd[ok & hold])}
        if ok.any():
            plot.append((mk, bk, ok))
    bad = np.flatnonzero(viol)
    b37_viol = None
    if get["B_37"] is not None and get["e1"] is not None:
        with np.errstate(invalid="ignore"):
            b37_viol = int(np.count_nonzero(hold & np.isfinite(get["B_37"]) &
                                            ((get["e1"] > get["B_37"]) |
                                             ((get["r"] > get["B_37"]) if get["r"] is not None
                                              else False))))
    qb = None
    if any(per[k]["ratio_quantiles"]["n"] for k in ("e1", "r", "phi") if k in per):
        qb = quantiles(get["B_s"][hold & np.isfinite(get["B_s"])])
    nob = int(np.count_nonzero(~(np.isfinite(get["B_s"]) & (get["B_s"] > 0))))
    summary = {"uub_hold_without_network": n_vac,
               "uub": {"n_conditions_hold": int(hold.sum()),
                       "n_bound_finite": int(np.count_nonzero(np.isfinite(get["B_s"]))),
                       "n_violations": int(bad.size), "violations": bad.tolist(),
                       "n_violations_B37": b37_viol, "per_quantity": per,
                       "conditions": csum, "figure": bool(plot)}}
    return Uub(r.n_runs, r.status, int(done.sum()), hold, get, conds, int(np.count_nonzero(hold & done)),
               n_vac, bmax, plot, per, bad, b37_viol, qb, nob, summary)


@dataclass
class BestRuns:
    metric: str
    label: str
    unit: str
    better: str
    params: list             # swept parameters
    others: list             # other main metrics shown beside the ranked one
    runs: list               # summary rows: run, value, params[, uub_conditions]
    other_values: list       # per run, the others' values
    with_conditions: bool
    summary: dict = field(default_factory=dict)


def best_runs(d, metric_arg=None, top=10):
    r = d.res
    mv, mlab, unit, better, mkey = metric_column(d, default_metric(d, metric_arg))
    sel = np.flatnonzero(r.ok & np.isfinite(mv))
    if sel.size == 0:
        return Skip("no_ok_value", mlab)
    order = sel[np.argsort(mv[sel] if better == "low" else -mv[sel], kind="stable")][:top]
    cond = r.role("conditions")[0] if d.uub_relevant else None
    # the other main metrics beside the ranked one: a run that tracks best
    # may swing or pull hardest
    others = [ro for ro in d.roles if ro != mkey][:4]
    out, vals = [], []
    for i in order:
        row = {"run": int(i), "value": jnum(mv[i]), "params": {lab: pyval(v[i]) for lab, v in d.swept}}
        if cond is not None:
            row["uub_conditions"] = bool(cond[i] > 0.5)
        out.append(row)
        vals.append([d.roles[ro][0][i] for ro in others])
    summary = {"best": {"metric": mkey, "better": better, "runs": out}}
    return BestRuns(mkey, mlab, unit, better, [lab for lab, _ in d.swept], others, out, vals,
                    cond is not None, summary)


@dataclass
class Obstacle:
    clearance: np.ndarray
    label: str
    unit: str
    panels: list             # (key, x values): "path_distance" or a swept parameter
    marker_param: object     # a few-valued obstacle parameter shown as marker shapes, or None
    marker_bins: object      # its bins_for
    kind: np.ndarray         # failure cause of failed runs, else the status
    ytop: float              # the y axis ends here; runs above sit at the top edge
    path_bins: object        # {"binning", "bins"} by distance from the reference path, or None
    summary: dict = field(default_factory=dict)


def obstacle(d):
    r = d.res
    obs = [(lab, v) for lab, v in d.swept if lab.startswith("obstacles.")]
    if not obs:
        return Skip("no_obstacle_param")
    if "clearance_min" not in d.roles:
        return Skip("no_clearance")
    cv, src, clab, unit, _b = d.roles["clearance_min"]
    # few-valued obstacle parameters (a radius grid) become marker shapes,
    # not a panel of their own (a strip of points over two x values)
    cat = [(lab, v) for lab, v in obs if bins_for(v)[2] != "quantile bins"]
    cont = [(lab, v.astype(float)) for lab, v in obs if bins_for(v)[2] == "quantile bins"]
    dpath = r.obstacle_path_distance(0) if any(lab.startswith("obstacles.0.center")
                                               for lab, _ in obs) else None
    panels = ([("path_distance", dpath)] if dpath is not None else []) + [(lab, v) for lab, v in cont]
    if not panels:
        panels = [(lab, np.asarray(v, float)) for lab, v in cat]
        cat = []
    # a failed run that ended (lost control) before reaching the obstacle
    # keeps a clearance of metres that says nothing about the obstacle:
    # the y axis spans the runs that flew past it, the others sit at the top
    fin = np.isfinite(cv)
    ref = cv[fin & r.ok] if np.any(fin & r.ok) else cv[fin]
    ytop = 1.25 * max(float(np.max(ref)) if ref.size else 1.0, 0.1)
    mlab, mval = (cat[0][0], bins_for(cat[0][1])) if cat else (None, None)
    kind = np.where(r.failed, d.cause, r.status)
    m = np.isfinite(cv)
    summ = {"n": int(m.sum()), "n_negative": int(np.count_nonzero(cv[m] < 0)),
            "min": jnum(cv[m].min()) if m.any() else None}
    summ["n_drawn_at_top"] = int(np.count_nonzero(fin & (cv > ytop)))
    path = None
    if dpath is not None:
        labels, idx, bkind = fixed_bins(dpath)
        out = []
        for b, bl in enumerate(labels):
            mm = (idx == b) & r.done
            cc = {c: int(np.count_nonzero(d.cause[mm] == c))
                  for c in sorted(set(d.cause[r.failed].tolist()))}
            q = quantiles(cv[mm & r.ok])
            out.append({"bin": bl, "n": int(mm.sum()), "n_failed": int(np.count_nonzero(r.failed[mm])),
                        "causes": cc, "clearance_median_ok": q["median"]})
        path = {"binning": bkind, "bins": out}
        summ["path_distance"] = path
    ob = Obstacle(cv, clab, unit, panels, mlab, mval, kind, ytop, path, {"obstacle": summ})
    return ob


def n_failed_at_top(d, ob):
    fin = np.isfinite(ob.clearance)
    return int(np.count_nonzero(fin & (ob.clearance > ob.ytop) & d.res.failed))


@dataclass
class Spearman:
    params: list             # numeric swept parameters
    roles: list
    rho: np.ndarray          # [parameter, role]
    dropped: dict            # role -> {n_used, n_dropped, failed, nonfinite}: runs each column left out
    failure: np.ndarray      # ρ of each parameter with the failure indicator 1{status not ok} (done runs)
    n_failure: int           # done runs in the failure column
    summary: dict = field(default_factory=dict)


def dropped_runs(r, used):
    """Why the done runs outside `used` were left out: `failed` (status not
    ok) or `nonfinite` (ok, but the metric or parameter is NaN/inf)."""
    out = r.done & ~used
    return {"n_used": int(np.count_nonzero(used)), "n_dropped": int(np.count_nonzero(out)),
            "failed": int(np.count_nonzero(out & r.failed)), "nonfinite": int(np.count_nonzero(out & r.ok))}


def _spearman_rho(x, y):
    from scipy.stats import spearmanr
    if x.size > 2 and np.ptp(x) > 0 and np.ptp(y) > 0:
        return float(spearmanr(x, y)[0])
    return np.nan


def spearman(d):
    r = d.res
    if "random" not in r.design_kinds():
        return Skip("not_random")
    num = [(lab, v.astype(float)) for lab, v in d.swept if v.dtype.kind in "fiub"]
    if not num or not d.roles:
        return Skip("no_numeric")
    out, dropped = {}, {}
    mat = np.full((len(num), len(d.roles)), np.nan)
    for a, (lab, v) in enumerate(num):
        out[lab] = {}
        for b, (role, (mv, *_r)) in enumerate(d.roles.items()):
            m = r.ok & np.isfinite(mv) & np.isfinite(v)
            mat[a, b] = _spearman_rho(v[m], mv[m])
            out[lab][role] = jnum(mat[a, b])
    for role, (mv, *_r) in d.roles.items():
        # the parameters of a random design are finite: one count per metric
        dropped[role] = dropped_runs(r, r.ok & np.isfinite(mv))
    fail, fsum = failure_spearman(r, num)
    summary = {"spearman": out, "spearman_runs": dropped, "spearman_failure": fsum}
    return Spearman([lab for lab, _ in num], list(d.roles), mat, dropped, fail,
                    int(np.count_nonzero(r.done)), summary)


def failure_spearman(r, num):
    """Spearman ρ of each numeric swept parameter with the failure indicator
    1{status not ok} over the runs done: (ρ per parameter, summary entry)."""
    ind = r.failed.astype(float)
    fail = np.full(len(num), np.nan)
    for a, (lab, v) in enumerate(num):
        m = r.done & np.isfinite(v)
        fail[a] = _spearman_rho(v[m], ind[m])
    return fail, {"n_used": int(np.count_nonzero(r.done)), "n_failed": int(np.count_nonzero(r.failed)),
                  "params": {lab: jnum(fail[a]) for a, (lab, _v) in enumerate(num)}}


def per_outer_point(d, ids):
    """A grid or zip around a Saltelli or Morris design repeats its base samples
    (trajectories): each (grid point, id) is one of its own. Returns the new
    ids and the swept columns of the design itself (not the grid's or zip's)."""
    r = d.res
    outer_paths = set(r.grid_paths()) | set((r.spec.get("zip") or {}).keys())
    outer = [v for lab, v in d.swept if lab.split("[")[0] in outer_paths]
    if outer:
        keys = {}
        ids = np.array([keys.setdefault((int(j),) + tuple(np.asarray(v[i]).tolist() for v in outer), len(keys))
                        for i, j in enumerate(ids)])
    return ids, [(lab, v) for lab, v in d.swept if lab.split("[")[0] not in outer_paths]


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


@dataclass
class Sobol:
    params: list             # parameter of each index, in the estimator's order
    indices: dict            # role -> sensitivity.sobol_indices result
    failure: dict            # sobol_indices of the failure indicator 1{status not ok}
    n_base: int              # base samples of the design
    failure_rho: np.ndarray  # Spearman ρ of each parameter (params order) with the indicator
    summary: dict = field(default_factory=dict)


def _sobol_entry(s, params, n_base, why):
    return {"n_base": n_base, "n_used": s["n_used"], "n_dropped": s["n_dropped"], "dropped_rows": why,
            "params": {p: {"S1": jnum(s["S1"][i]), "ST": jnum(s["ST"][i]),
                           "S1_ci": [jnum(x) for x in s["S1_ci"][i]],
                           "ST_ci": [jnum(x) for x in s["ST_ci"][i]]} for i, p in enumerate(params)}}


def _sobol_rows_why(r, v, n_rows):
    """The rows that make a base sample drop out: non-finite value in a failed
    run, in an ok run, rows not run, and rows absent from the file (a shard)."""
    bad = ~np.isfinite(v)
    return {"failed": int(np.count_nonzero(bad & r.failed)), "ok": int(np.count_nonzero(bad & r.ok)),
            "not_run": int(np.count_nonzero(~r.done)), "missing": int(n_rows - v.size)}


def sobol(d):
    import sensitivity  # analysis/sensitivity.py, on the path of report.py and the tests
    r = d.res
    if "saltelli" not in r.design_kinds():
        return Skip("not_saltelli")
    if r.boundary() is not None:
        return Skip("boundary_rows")
    sb = r.saltelli_columns()
    if sb is None:
        return Skip("no_saltelli_columns")
    sample, matrix = sb
    sample, inner = per_outer_point(d, sample)
    if len(set(zip(sample.tolist(), matrix.tolist()))) != len(sample):
        return Skip("replicates")
    order = saltelli_param_order(inner, sample, matrix)
    dim = len(order)
    params = [inner[order[i]][0] for i in range(dim)]
    n_base = int(sample.max()) + 1 if sample.size else 0
    res, out = {}, {}
    for role, (mv, *_r) in d.roles.items():
        fA, fB, fAB = sensitivity.split_saltelli(mv, sample, matrix, dim)
        s = res[role] = sensitivity.sobol_indices(fA, fB, fAB, n_boot=1000, seed=0)
        out[role] = _sobol_entry(s, params, n_base, _sobol_rows_why(r, mv, n_base * (dim + 2)))
    # which parameters make it fail: the indicator 1{status not ok} of each
    # run done as the output (NaN for a run not done: its base sample drops)
    ind = np.where(r.done, r.failed.astype(float), np.nan)
    fA, fB, fAB = sensitivity.split_saltelli(ind, sample, matrix, dim)
    fail = sensitivity.sobol_indices(fA, fB, fAB, n_boot=1000, seed=0)
    rho, fsum = failure_spearman(r, [(p, np.asarray(dict(inner)[p], float)) for p in params])
    summary = {"sobol": out, "sobol_failure": dict(
        _sobol_entry(fail, params, n_base, _sobol_rows_why(r, ind, n_base * (dim + 2))),
        n_failed=int(np.count_nonzero(r.failed)), n_done=int(np.count_nonzero(r.done))),
        "spearman_failure": fsum}
    return Sobol(params, res, fail, n_base, rho, summary)


@dataclass
class Morris:
    factors: list            # name of each factor (a parameter or a group), in the design's order
    members: list            # the swept columns each factor moves
    delta: float
    levels: int
    trajectories: int
    indices: dict            # role -> sensitivity.morris_indices result
    failure: dict            # the same of the failure indicator 1{status not ok}
    summary: dict = field(default_factory=dict)


def morris_factors(inner, traj, step, factor, k, groups):
    """(name, swept columns moved) of each Morris factor, read off the data: the
    columns in which a step's run differs from the one before; a group of the
    spec's random.groups is named by its name."""
    row_of = {(t, m): i for i, (t, m) in enumerate(zip(traj.tolist(), step.tolist()))}
    members = [set() for _ in range(k)]
    for i in np.flatnonzero(factor >= 0):
        prev = row_of.get((int(traj[i]), int(step[i]) - 1))
        if prev is None:
            continue
        for lab, v in inner:
            if v[i] != v[prev]:
                members[factor[i]].add(lab)
    names = []
    for f in range(k):
        paths = {lab.split("[")[0] for lab in members[f]}
        g = [name for name, ps in groups.items() if paths and paths <= set(ps)]
        names.append(g[0] if g else " + ".join(sorted(members[f])) or "factor %d" % f)
    return names, [sorted(m) for m in members]


def _morris_entry(m, factors):
    return {f: {"mu": jnum(m["mu"][i]), "mu_star": jnum(m["mu_star"][i]), "sigma": jnum(m["sigma"][i]),
                "n_used": int(m["n_used"][i]), "n_dropped": int(m["n_dropped"][i])}
            for i, f in enumerate(factors)}


def morris(d):
    """Elementary effects of a Morris design (sensitivity.morris_indices)."""
    import sensitivity  # analysis/sensitivity.py
    r = d.res
    if "morris" not in r.design_kinds():
        return Skip("not_morris")
    if r.boundary() is not None:
        return Skip("boundary_rows")
    cols = r.morris_columns()
    if cols is None:
        return Skip("no_morris_columns")
    traj, step, factor, direction = cols
    rnd = r.spec.get("random") or {}
    levels = int(rnd.get("levels", 4))
    delta = levels / (2.0 * (levels - 1))
    traj, inner = per_outer_point(d, traj)
    if len(set(zip(traj.tolist(), step.tolist()))) != len(traj):
        return Skip("replicates")
    k = int(factor.max()) + 1 if factor.size else 0
    names, members = morris_factors(inner, traj, step, factor, k, rnd.get("groups") or {})
    res, out = {}, {}
    for role, (mv, *_r) in d.roles.items():
        res[role] = sensitivity.morris_indices(mv, traj, step, factor, direction, delta, k)
        out[role] = _morris_entry(res[role], names)
    ind = np.where(r.done, r.failed.astype(float), np.nan)
    fail = sensitivity.morris_indices(ind, traj, step, factor, direction, delta, k)
    n_traj = len(set(traj.tolist()))
    summary = {"morris": {"levels": levels, "delta": delta, "trajectories": n_traj, "factors": names,
                          "members": dict(zip(names, members)), "metrics": out,
                          "failure": {"n_failed": int(np.count_nonzero(r.failed)),
                                      "n_done": int(np.count_nonzero(r.done)),
                                      "factors": _morris_entry(fail, names)}}}
    return Morris(names, members, delta, levels, n_traj, res, fail, summary)


@dataclass
class Boundary:
    axis: str
    axis_units: str
    fails: str
    attrs: dict              # tolerance, range_lo, range_hi, scan_points, n_points, n_nonmonotone
    outer: list              # (path, values, units) per outer parameter
    last_ok: np.ndarray
    first_failed: np.ndarray
    edge: np.ndarray
    monotone: np.ndarray
    changes: np.ndarray
    runs: np.ndarray
    brackets: dict           # point, lo, hi, direction
    rate: dict               # the status section's failure rate of the runs done
    subset: object           # {P_f, cov, runs} or None
    drivers: list            # {method, param, value, ci} from the failure-indicator indices
    summary: dict = field(default_factory=dict)


def failure_drivers(summary, top=5):
    """The parameters that make runs fail, from the failure-indicator indices the
    report computed (summary entries sobol_failure, morris, spearman_failure),
    strongest first: ST, μ*, |ρ|."""
    out = []
    sf = summary.get("sobol_failure")
    if sf and sf.get("n_failed"):
        ps = sorted(sf["params"].items(), key=lambda kv: -(kv[1]["ST"] if kv[1]["ST"] is not None else -1))
        out += [{"method": "Sobol total index S_T of 1{failed}", "param": p, "value": v["ST"], "ci": v["ST_ci"]}
                for p, v in ps[:top]]
    mo = summary.get("morris")
    if mo and mo["failure"]["n_failed"]:
        fs = sorted(mo["failure"]["factors"].items(), key=lambda kv: -(kv[1]["mu_star"] or 0))
        out += [{"method": "Morris μ* of 1{failed}", "param": p, "value": v["mu_star"], "ci": None}
                for p, v in fs[:top]]
    sp = summary.get("spearman_failure")
    if sp and sp.get("n_failed") and not sf:
        ps = sorted(sp["params"].items(), key=lambda kv: -abs(kv[1] or 0))
        out += [{"method": "Spearman ρ with 1{failed}", "param": p, "value": v, "ci": None} for p, v in ps[:top]]
    return out


def edge_sensitivity(d, b, top=5):
    """Which outer parameters move the boundary: when the points are a Saltelli
    or Morris design, its indices with the edge as the output (a point whose
    edge is NaN, failing from the range's start or never, drops out). The
    points' design columns are those of their rows (/boundary/rows/point)."""
    import sensitivity
    r = d.res
    rows = b["rows"]
    kinds = r.design_kinds()
    if not rows or "point" not in rows or not ({"saltelli", "morris"} & kinds):
        return None
    n = b["edge"].size
    pt = np.asarray(rows["point"], np.int64)
    first = np.full(n, -1)
    for i in range(pt.size - 1, -1, -1):
        if 0 <= pt[i] < n:
            first[pt[i]] = i
    if (first < 0).any():
        return None
    y = b["edge"]
    axis = b["axis"]
    swept = [(lab, v[first]) for lab, v in d.swept if lab.split("[")[0] != axis]
    sub = Data(r, swept, {}, [], None, None, False)
    unit = b["axis_units"]
    if "saltelli" in kinds and r.saltelli_columns() is not None:
        sample, block = (c[first] for c in r.saltelli_columns())
        sample, inner = per_outer_point(sub, sample)
        if len(set(zip(sample.tolist(), block.tolist()))) != n or int(block.max()) - 1 > len(inner):
            return None  # the points are not one Saltelli design
        order = saltelli_param_order(inner, sample, block)
        params = [inner[order[i]][0] for i in range(len(order))]
        fA, fB, fAB = sensitivity.split_saltelli(y, sample, block, len(order))
        s = sensitivity.sobol_indices(fA, fB, fAB, n_boot=1000, seed=0)
        n_base = int(sample.max()) + 1 if sample.size else 0
        entry = dict(_sobol_entry(s, params, n_base, {"nan_edge": int(np.count_nonzero(~np.isfinite(y)))}),
                     method="sobol", output="edge", units=unit)
        ps = sorted(entry["params"].items(), key=lambda kv: -(kv[1]["ST"] if kv[1]["ST"] is not None else -1))
        drivers = [{"method": "Sobol total index S_T of the edge", "param": p, "value": v["ST"], "ci": v["ST_ci"]}
                   for p, v in ps[:top]]
        return {"summary": entry, "drivers": drivers}
    cols = r.morris_columns()
    if cols is None:
        return None
    traj, step, factor, direction = (c[first] for c in cols)
    traj, inner = per_outer_point(sub, traj)
    if len(set(zip(traj.tolist(), step.tolist()))) != n:
        return None  # the points are not one Morris design
    rnd = r.spec.get("random") or {}
    levels = int(rnd.get("levels", 4))
    delta = levels / (2.0 * (levels - 1))
    k = int(factor.max()) + 1 if factor.size else 0
    names, _members = morris_factors(inner, traj, step, factor, k, rnd.get("groups") or {})
    m = sensitivity.morris_indices(y, traj, step, factor, direction, delta, k)
    entry = {"method": "morris", "output": "edge", "units": unit, "levels": levels, "delta": delta,
             "factors": _morris_entry(m, names)}
    fs = sorted(entry["factors"].items(), key=lambda kv: -(kv[1]["mu_star"] or 0))
    drivers = [{"method": "Morris μ* of the edge (%s per unit coordinate)" % (unit or "axis units"),
                "param": p, "value": v["mu_star"], "ci": None} for p, v in fs[:top]]
    return {"summary": entry, "drivers": drivers}


def boundary(d, summary):
    """The boundary scan's /boundary group (results.read_boundary): per outer
    point the bracket of the first failure along the axis."""
    r = d.res
    b = r.boundary()
    if b is None:
        return Skip("no_boundary")
    n = b["edge"].size
    outer = b["outer"]
    points = []
    for i in range(n):
        points.append({"point": i, "outer": {p: pyval(v[i]) for p, v, _u in outer},
                       "last_ok": jnum(b["last_ok"][i]), "first_failed": jnum(b["first_failed"][i]),
                       "edge": jnum(b["edge"][i]), "monotone": bool(b["monotone"][i]),
                       "changes": jnum(b["changes"][i]), "runs": jnum(b["runs"][i])})
    attrs = {k: b[k] for k in ("tolerance", "range_lo", "range_hi", "scan_points", "scan_step", "n_points",
                               "n_nonmonotone", "rounds", "max_runs", "dense_grid_runs")}
    fin = b["edge"][np.isfinite(b["edge"])]
    fr = summary.get("failed_runs") or status(d).failed_runs
    sub = r.subset()
    info = {"axis": b["axis"], "axis_units": b["axis_units"], "fails": b["fails"],
            **{k: jnum(v) for k, v in attrs.items()},
            "n_points": n, "n_nonmonotone": int(np.count_nonzero(~b["monotone"])),
            "n_fail_at_start": int(np.count_nonzero(~np.isfinite(b["last_ok"]) & np.isfinite(b["first_failed"]))),
            "n_no_failure": int(np.count_nonzero(~np.isfinite(b["first_failed"]))),
            "edge_min": jnum(fin.min()) if fin.size else None, "edge_max": jnum(fin.max()) if fin.size else None,
            "n_brackets": int(b["brackets"]["point"].size), "outer": [p for p, _v, _u in outer],
            "runs": int(np.nansum(b["runs"])) if np.isfinite(b["runs"]).any() else None,
            "points": points}
    edge_idx = edge_sensitivity(d, b)
    drivers = (edge_idx["drivers"] if edge_idx else []) + failure_drivers(summary)
    out = {"boundary": info, "failure_drivers": drivers}
    if edge_idx:
        out["edge_sensitivity"] = edge_idx["summary"]
    if sub is not None:
        out["subset"] = {k: jnum(v) for k, v in sub.items()}
    return Boundary(b["axis"], b["axis_units"], b["fails"], attrs, outer, b["last_ok"], b["first_failed"],
                    b["edge"], b["monotone"], b["changes"], b["runs"], b["brackets"], fr, sub, drivers, out)
