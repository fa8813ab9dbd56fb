"""The report's figures, drawn from the numbers of stats.py (Agg backend).

Each function returns a matplotlib figure, or a list of them where its panels
would not fit one page; save() writes and closes them. Every figure is at most
style.WIDTH inches wide and style.MAX_HEIGHT tall, its fonts at least 8 pt at
that size, and every axis label ends in its unit (or the axis is marked as
categories: categorical()).
"""
import functools
import os
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.transforms as mtransforms  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from .stats import fmt, short  # noqa: E402
from .style import CATEGORIES, DIMENSIONLESS, MAX_HEIGHT, STYLE, WIDTH, with_unit  # noqa: E402

# pixels per inch of the PNGs: a 7-inch figure is 1400 px, sharp in print and on screen
DPI = 200

STATUS_COLORS = {"ok": "tab:green", "diverged": "tab:purple", "collided": "tab:red",
                 "step_failed": "tab:brown", "timeout": "tab:gray", "cable_overstretched": "tab:orange",
                 "invalid": "black", "not_run": "lightgray", "flipped": "#3d0c5c", "not_delivered": "tab:olive"}

# collisions in shades of red: light = UAV contact, dark = after a flip
CAUSE_COLORS = {"collided: obstacle": "tab:red", "collided: UAVs": "#ff9896",
                "collided: UAVs, flipped": "#7f0000"}


def cause_color(c):
    return CAUSE_COLORS.get(c) or STATUS_COLORS.get(c.split(":")[0], "tab:red")


def save(figs, path):
    """Writes a figure to `path`, or a list of them to path, path_2.png, ...; returns
    the files' names."""
    root, ext = os.path.splitext(path)
    names = []
    with plt.rc_context(STYLE):
        for k, fig in enumerate(figs if isinstance(figs, list) else [figs]):
            p = path if k == 0 else "%s_%d%s" % (root, k + 1, ext)
            fig.savefig(p, dpi=DPI)
            plt.close(fig)  # a sweep's report draws dozens: free each one
            names.append(os.path.basename(p))
    return names


def _styled(draw):
    """Draws under the print style (style.STYLE)."""
    @functools.wraps(draw)
    def wrapped(*a, **kw):
        with plt.rc_context(STYLE):
            return draw(*a, **kw)
    return wrapped


def categorical(axis):
    """Marks an axis whose ticks are names (statuses, parameters): its label has no unit."""
    setattr(axis, CATEGORIES, True)


def _one_or_list(figs):
    return figs[0] if len(figs) == 1 else figs


def _wrap(label, chars):
    return "\n".join(textwrap.wrap(label, chars, break_on_hyphens=False)) if len(label) > chars else label


def _pages(n, ncol, row_h, extra_h):
    """Panel indices of each figure: rows of ncol panels row_h inches tall, as many
    rows to a figure as fit MAX_HEIGHT with extra_h inches of titles and legends."""
    per = ncol * max(1, int((MAX_HEIGHT - extra_h) // row_h))
    return [list(range(k, min(k + per, n))) for k in range(0, n, per)]


def _grid(idx, ncol, row_h, extra_h, **kw):
    """A figure WIDTH wide for the panels idx: (fig, axes in panel order); unused ones hidden."""
    nrow = int(np.ceil(len(idx) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(WIDTH, row_h * nrow + extra_h), squeeze=False, **kw)
    _hide_unused(axes, len(idx))
    return fig, axes.ravel()[:len(idx)]


def _legend_below(fig, handles, labels, ncol, rect_top=1.0):
    """One legend under the panels (inside, it hides points); tight_layout leaves it room."""
    if not labels:
        fig.tight_layout(rect=(0, 0, 1, rect_top))
        return
    w, h = fig.get_size_inches()
    # columns that fit the width: about 14 characters an inch at 8 pt, a marker's width beside each label
    ncol = max(1, min(ncol, int(w * 14 // (max(len(str(lb)) for lb in labels) + 6))))
    rows = int(np.ceil(len(labels) / ncol))
    extra = 0.2 * rows + 0.15
    fig.set_size_inches(w, h + extra)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, extra / (h + extra), 1, rect_top))


def _hide_unused(axes, n):
    """Hides the panels after the first n of a grid (its last row may be short)."""
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)


def _tick_labels(ax, labels, kind):
    if kind == "categorical":
        categorical(ax.xaxis)
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels(labels, rotation=30 if kind == "quantile bins" else 0,
                       ha="right" if kind == "quantile bins" else "center", fontsize=8)


def _tune_labels(t):
    """(objective's axis label, {variable: axis label}), with units where the file has them."""
    xu = getattr(t, "x_units", {})
    return (_wrap(with_unit(t.attrs["objective"], getattr(t, "objective_unit", "")), 45),
            {n: with_unit(n, xu.get(n, "")) for n in t.names})


@_styled
def tune_progress(t):
    obj, feas, x = t.objective, t.feasible, t.x
    idx = np.arange(obj.size)
    olab, _ = _tune_labels(t)
    fig, axs = plt.subplots(2, 1, figsize=(WIDTH, 6.4), sharex=True)
    axs[0].plot(idx[feas], obj[feas], "o", ms=4, color="tab:blue", label="feasible")
    axs[0].plot(idx[~feas], obj[~feas], "x", ms=4, color="tab:red", label="infeasible")
    axs[0].step(idx, t.best_so_far, where="post", color="k", lw=1, label="best feasible so far")
    axs[0].set_ylabel(olab)
    axs[0].legend(fontsize=8)
    xu = getattr(t, "x_units", {})
    for name in t.names:
        v = x[name]
        lo, hi = np.min(v), np.max(v)
        u = xu.get(name, "")
        axs[1].plot(idx, (v - lo) / (hi - lo) if hi > lo else 0 * v, lw=1,
                    label="%s [%s, %s]%s" % (name, fmt(lo), fmt(hi), " " + u if u else ""))
    axs[1].set_xlabel("candidate, in evaluation order (index)")
    axs[1].set_ylabel("decision variable, scaled to\nits explored range (dimensionless)")
    axs[1].legend(fontsize=8)
    fig.tight_layout()
    return fig


def _log_if_wide(ax_set, v):
    if np.all(v > 0) and np.max(v) / np.min(v) > 10:
        ax_set("log")


def _tune_pair(fig, ax, t, x_name, y_name, colorbar):
    """The candidates over two decision variables, coloured by the objective."""
    obj, feas = t.objective, t.feasible
    olab, xlab = _tune_labels(t)
    a0, a1 = t.x[x_name], t.x[y_name]
    sc = ax.scatter(a0[feas], a1[feas], c=obj[feas], s=20, cmap="viridis", label="feasible")
    ax.scatter(a0[~feas], a1[~feas], c="tab:red", marker="x", s=20, label="infeasible")
    ax.scatter([a0[t.best]], [a1[t.best]], facecolors="none", edgecolors="k", s=120, label="best")
    if colorbar and feas.any():
        fig.colorbar(sc, ax=ax, label=olab)
    _log_if_wide(ax.set_xscale, a0)
    _log_if_wide(ax.set_yscale, a1)
    ax.set_xlabel(xlab[x_name])
    ax.set_ylabel(xlab[y_name])
    return sc


@_styled
def tune_candidates(t):
    """The explored region: with one decision variable the objective against
    it; with two the candidates over both, coloured by the objective; with
    more, one such panel per pair of variables (objective colours shared),
    two panels a row, as many figures as the pairs need."""
    obj, feas, names = t.objective, t.feasible, t.names
    olab, xlab = _tune_labels(t)
    if len(names) == 1:
        fig, ax = plt.subplots(figsize=(WIDTH, 4.2))
        v = t.x[names[0]]
        ax.plot(v[feas], obj[feas], "o", ms=4, color="tab:blue", label="feasible")
        ax.plot(v[~feas], obj[~feas], "x", ms=4, color="tab:red", label="infeasible")
        ax.plot([v[t.best]], [obj[t.best]], "o", ms=12, mfc="none", mec="k", label="best")
        _log_if_wide(ax.set_xscale, v)
        ax.set_xlabel(xlab[names[0]])
        ax.set_ylabel(olab)
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig
    pairs = [(names[a], names[b]) for a in range(len(names)) for b in range(a + 1, len(names))]
    if len(pairs) == 1:
        fig, ax = plt.subplots(figsize=(WIDTH, 5.5))
        _tune_pair(fig, ax, t, *pairs[0], colorbar=True)
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig
    figs = []
    for page in _pages(len(pairs), 2, 2.8, 0.3):
        fig, axs = _grid(page, 2, 2.8, 0.3, layout="constrained")
        for ax, k in zip(axs, page):
            sc = _tune_pair(fig, ax, t, *pairs[k], colorbar=False)
        if feas.any():  # one colour scale for the page: every panel draws the same objectives
            fig.colorbar(sc, ax=list(axs), label=olab, shrink=0.8)
        axs[0].legend(fontsize=8)
        figs.append(fig)
    return _one_or_list(figs)


@_styled
def status_counts(st):
    counts = st.counts
    fig, ax = plt.subplots(figsize=(WIDTH, 3.2))
    shown = [n for n in st.names if counts[n]] or ["ok"]
    ax.bar(shown, [counts[n] for n in shown], color=[STATUS_COLORS.get(n, "tab:red") for n in shown])
    for i, n in enumerate(shown):
        ax.text(i, counts[n], str(counts[n]), ha="center", va="bottom")
    ax.margins(y=0.12)  # room for the count over the tallest bar
    if len(shown) > 5:  # eight statuses side by side overlap at 8 pt
        ax.tick_params(axis="x", labelrotation=20)
    ax.set_xlabel("status")
    categorical(ax.xaxis)
    ax.set_ylabel("runs (count)")
    ax.set_title("Run status (%d runs)" % st.n_runs)
    fig.tight_layout()
    return fig


@_styled
def failure_rate(fr, plabel):
    """Bars per bin of each swept parameter, stacked by failure kind; two panels a row."""
    params = list(fr.rates)
    ncol = 1 if len(params) == 1 else 2
    title = "Failure rate by swept parameter\n(bars stacked by failure kind; label: failed/runs)"
    figs = []
    for page in _pages(len(params), ncol, 3.0, 1.4):
        fig, axs = _grid(page, ncol, 3.0, 0.6)
        for ax, k in zip(axs, page):
            lab = params[k]
            rows = fr.rates[lab]["bins"]
            kind = fr.rates[lab]["binning"]
            labels = [row["bin"] for row in rows]
            bottom = np.zeros(len(labels))
            for kk in fr.causes:
                h = np.array([row["causes"][kk] / row["n"] if row["n"] else 0 for row in rows])
                ax.bar(range(len(labels)), h, bottom=bottom, label=kk, color=cause_color(kk))
                bottom += h
            _tick_labels(ax, labels, kind)
            # a label per bar: upright while they fit beside each other, else turned (more room above)
            turn = len(labels) * 6 > (45 if ncol == 2 else 90)
            ax.set_ylim(0, 1.4 if turn else 1.12)
            ax.set_yticks(np.linspace(0, 1, 6))  # a rate: no tick above 1 in the labels' room
            ax.set_xlabel(_wrap(plabel(lab), 45 if ncol == 2 else 90))
            ax.set_ylabel("failure rate (dimensionless)")
            ax.grid(alpha=0.3, axis="y")
            for b, row in enumerate(rows):
                ax.text(b, bottom[b] + 0.02, "%d/%d" % (row["n_failed"], row["n"]), ha="center",
                        va="bottom", fontsize=8, rotation=90 if turn else 0)
        fig.suptitle(title)
        h, lb = axs[0].get_legend_handles_labels()
        _legend_below(fig, h, lb, 3, rect_top=1.0)
        figs.append(fig)
    return _one_or_list(figs)


@_styled
def distribution(ds, roles, plabel):
    """Box plots of each main metric per bin of one swept parameter, two panels a row."""
    labels = ds.labels
    items = list(roles.items())
    figs = []
    for page in _pages(len(items), 2, 2.6, 0.5):
        fig, axs = _grid(page, 2, 2.6, 0.5)
        for ax, j in zip(axs, page):
            role, (_v, _src, mlab, unit, _b) = items[j]
            data = ds.data[role]
            pos = [b for b in range(len(labels)) if data[b].size]
            if pos:
                ax.boxplot([data[b] for b in pos], positions=pos, widths=0.6)
                top = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
                for b in pos:  # a box of 3 survivors must not look like one of 30
                    ax.text(b, 0.98, "n=%d" % data[b].size, transform=top, ha="center", va="top",
                            fontsize=8, color="0.35", rotation=90 if len(labels) > 6 else 0)
                allv = np.concatenate([data[b] for b in pos])
                if allv.size and allv.min() > 0 and allv.max() / allv.min() > 100:
                    ax.set_yscale("log")
            _tick_labels(ax, labels, ds.kind)
            ax.set_xlim(-0.5, len(labels) - 0.5)
            ax.set_xlabel(_wrap(plabel(ds.param), 45))
            ax.set_ylabel(_wrap(with_unit(mlab, unit), 30))
            ax.grid(alpha=0.3, axis="y")
        fig.suptitle(_wrap("Main metrics against %s (runs with status ok)" % ds.param, 90))
        fig.tight_layout()
        figs.append(fig)
    return _one_or_list(figs)


def _panel_title(name, value):
    """"delta = 3", "mass = 0.2 kg": a panel's value of the third parameter, its unit after it."""
    lab, _, unit = name.rpartition(" (") if name.endswith(")") else (name, "", "")
    unit = unit[:-1] if unit else ""
    return "%s = %s%s" % (short(lab or name), value, " " + unit if unit and unit != DIMENSIONLESS else "")


@_styled
def gain_map(cells, names, metric_label, better="low"):
    """Heatmap of the cells' medians, one panel per z value (shared colour
    scale), as many figures as the panels need. Cells with failed runs are
    hatched and labelled; cells without an ok run are grey; cells where the UUB
    conditions hold in every run get a green frame. Yellow is the better end."""
    xl, yl, zl = cells.x_labels, cells.y_labels, cells.z_labels
    nx, ny = len(xl), len(yl)
    norm = None
    if cells.scale is not None:
        kind, lo, hi = cells.scale
        norm = (matplotlib.colors.LogNorm if kind == "log" else matplotlib.colors.Normalize)(lo, hi)
    nz = len(cells.panels)
    # two panels across while a cell keeps about half an inch for its label
    ncol = 2 if nz > 1 and nx <= 5 else 1
    row_h = min(0.42 * ny + 1.5, MAX_HEIGHT - 1.2) if zl is not None else min(0.5 * ny + 2.2, MAX_HEIGHT - 1.2)
    title = "median %s" % metric_label
    if cells.failed_cells:
        title += "; red hatching: cells with failed runs"
    if cells.uub_cells:
        title += "; green frame: UUB conditions hold"
    # wrapped to the figure's width (at 10 pt about 14 characters an inch), not cut off at its edges
    title = "\n".join(textwrap.wrap(title, int(WIDTH * 13)))
    if cells.flat:
        title += "\n(all medians within 2 %: colour scale widened to ±5 %)"
    cmap = "viridis_r" if better == "low" else "viridis"
    figs = []
    for page in _pages(nz, ncol, row_h, 0.9):
        fig, axs = _grid(page, ncol, row_h, 0.9, layout="constrained")
        im = None
        for ax, c in zip(axs, page):
            med, n, nf, uub = cells.panels[c]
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
                    if nf[b, a]:
                        allf = nf[b, a] == n[b, a]
                        ax.add_patch(Rectangle((a - 0.5, b - 0.5), 1, 1, fill=False,
                                               hatch="xx" if allf else "///", edgecolor="red", lw=1.5))
                        txt += "\n%d/%d failed" % (nf[b, a], n[b, a])
                    ax.text(a, b, txt, ha="center", va="center", fontsize=8, color="k",
                            bbox=dict(boxstyle="round,pad=0.15", fc="white", alpha=0.7, lw=0))
            ax.set_xticks(range(nx))
            ax.set_xticklabels(xl, rotation=30 if sum(len(l) for l in xl) > 40 / ncol else 0)
            ax.set_yticks(range(ny))
            ax.set_yticklabels(yl)
            ax.set_xlabel(_wrap(names[0], 45 * (3 - ncol)))
            ax.set_ylabel(_wrap(names[1], int(row_h * 12)))
            if zl is not None:
                ax.set_title(_panel_title(names[2], zl[c]), fontsize=10)
        if im is not None and cells.scale is not None:
            fig.colorbar(im, ax=list(axs), label=_wrap("median " + metric_label, int(row_h * 12)),
                         shrink=0.9)
        fig.suptitle(title, fontsize=10)
        figs.append(fig)
    return _one_or_list(figs)


UUB_YLABELS = {"e1": "|e1| settled max (m)", "r": "|r| settled max (m/s)", "phi": "|φ| settled max (m)"}
# B_s (unit 1) bounds |e1| in metres and |r| in metres a second: the x axis takes the y axis' unit
UUB_XLABELS = {"e1": "bound on |e1|: B_s (filled), B_37 (open) (m)",
               "r": "bound on |r|: B_s (filled), B_37 (open) (m/s)",
               "phi": "bound B_s / σ_min(L̃) (m)"}


@_styled
def uub(u):
    """Bound against measured settled maximum, log–log, one panel per quantity, two a row."""
    get, hold = u.get, u.hold
    ncol = 1 if len(u.plot) == 1 else 2
    fig, axes = _grid(range(len(u.plot)), ncol, 3.4 if ncol == 2 else 4.4, 0.5)
    for ax, (mk, bk, ok) in zip(axes, u.plot):
        meas, bnd = get[mk], get[bk]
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
        ax.set_xlabel(_wrap(UUB_XLABELS[mk], 40 * ncol))
        ax.set_ylabel(UUB_YLABELS[mk])
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle("UUB: bound vs measured settled maxima\n(above the dashed line the "
                 "measurement exceeds the bound)")
    fig.tight_layout()
    return fig


PATH_DISTANCE_LABEL = "distance of obstacle 0's centre from the nearest UAV's reference path (m)"


@_styled
def obstacle_clearance(ob, plabel):
    """Min clearance against each obstacle position panel, two a row; runs above ytop
    are drawn as triangles at the top edge."""
    cv, ytop, kind = ob.clearance, ob.ytop, ob.kind
    markers = "osDv<>px*"  # "^" marks runs drawn at the top edge
    n = len(ob.panels)
    ncol = min(n, 2)
    figs = []
    for page in _pages(n, ncol, 3.0, 2.0):
        fig, axes = _grid(page, ncol, 3.0, 0.5)
        for ax, k in zip(axes, page):
            key, v = ob.panels[k]
            groups = [(None, np.ones(cv.size, bool))] if ob.marker_bins is None else \
                [(lb, ob.marker_bins[1] == b) for b, lb in enumerate(ob.marker_bins[0])]
            for g, (glab, gm) in enumerate(groups):
                for st in sorted(set(kind.tolist()), key=lambda x: (x != "ok", x)):
                    m = (kind == st) & np.isfinite(cv) & gm & np.isfinite(v)
                    lo_ = m & (cv <= ytop)
                    hi_ = m & (cv > ytop)
                    if lo_.any():
                        ax.scatter(v[lo_], cv[lo_], s=16 if st == "ok" else 22, alpha=0.7,
                                   marker=markers[g % len(markers)], c=cause_color(st),
                                   label="%s%s (%d)" % (st, "" if glab is None else
                                                        ", %s = %s" % (short(ob.marker_param), glab),
                                                        lo_.sum()))
                    if hi_.any():
                        ax.scatter(v[hi_], np.full(hi_.sum(), 0.97 * ytop), s=26, alpha=0.8,
                                   marker="^", c=cause_color(st),
                                   label="%s, clearance > %s m, drawn at the top (%d)"
                                   % (st, fmt(ytop, 2), hi_.sum()))
            ax.set_ylim(min(-0.05 * ytop, np.nanmin(np.r_[cv[np.isfinite(cv)], 0]) * 1.1), ytop)
            ax.axhline(0, color="r", ls="--", lw=1, label="contact (clearance 0)")
            ax.set_xlabel(_wrap(PATH_DISTANCE_LABEL if key == "path_distance" else plabel(key),
                                45 if ncol == 2 else 90))
            ax.set_ylabel(_wrap(with_unit(ob.label, ob.unit), 30))
            ax.grid(alpha=0.3)
        fig.suptitle("Minimum obstacle clearance (UAVs, load, cables)\nagainst obstacle position")
        handles, hl = axes[0].get_legend_handles_labels()
        _legend_below(fig, handles, hl, 2)
        figs.append(fig)
    return _one_or_list(figs)


@_styled
def spearman(sp):
    mat = sp.rho
    fig, ax = plt.subplots(figsize=(WIDTH, min(0.35 * len(sp.params) + 2.6, MAX_HEIGHT)))
    im = ax.imshow(mat, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    for a in range(mat.shape[0]):
        for b in range(mat.shape[1]):
            ax.text(b, a, fmt(mat[a, b], 2), ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(sp.roles)))
    ax.set_xticklabels(sp.roles, rotation=30, ha="right")
    ax.set_yticks(range(len(sp.params)))
    ax.set_yticklabels(sp.params)
    ax.set_xlabel("main metric")
    ax.set_ylabel("swept parameter")
    categorical(ax.xaxis)
    categorical(ax.yaxis)
    fig.colorbar(im, ax=ax, label="Spearman ρ (dimensionless)")
    ax.set_title("Rank correlation of parameter and metric")
    fig.tight_layout()
    return fig


def _sobol_panel(ax, res, params, title):
    """S1 and ST bars with their bootstrap whiskers on one axis."""
    d = len(params)
    ax.set_title(_wrap(title, 45), fontsize=9)
    ax.set_xticks(np.arange(d))
    ax.set_xticklabels([short(p) for p in params], rotation=20, ha="right", fontsize=8)
    ax.set_xlim(-0.5, d - 0.5)
    ax.set_xlabel("swept parameter")
    categorical(ax.xaxis)
    ax.set_ylabel("Sobol index (dimensionless)")
    if not np.all(np.isfinite(res["S1"])):
        ax.text(0.5, 0.5, "no variance (or no complete base sample)", ha="center",
                transform=ax.transAxes, fontsize=8)
        return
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
        ax.text(0.02, 0.96, "view clipped to [−0.5, 1.6]: N too small", fontsize=8,
                transform=ax.transAxes, va="top", color="tab:red")
    ax.set_ylim(max(lo, -0.5), min(hi, 1.6))
    ax.axhline(0, color="k", lw=0.5)
    ax.grid(alpha=0.3, axis="y")


@_styled
def sobol(sb, roles):
    """Bars of S1 and ST with bootstrap whiskers, one panel per main metric, two a row."""
    items = list(roles)
    figs = []
    for page in _pages(len(items), 2, 2.6, 0.9):
        fig, axes = _grid(page, 2, 2.6, 0.4)
        for ax, j in zip(axes, page):
            role = items[j]
            res = sb.indices[role]
            _sobol_panel(ax, res, sb.params, "%s (N = %d)" % (roles[role][2], res["n_used"]))
        fig.suptitle("Sobol indices per metric\n(bars: estimate; whiskers: 95 % bootstrap CI)")
        h, lb = axes[0].get_legend_handles_labels()
        _legend_below(fig, h, lb, 2)
        figs.append(fig)
    return _one_or_list(figs)


@_styled
def sobol_failure(sb):
    """S1 and ST of the failure indicator 1{status not ok}: which parameters make it fail."""
    fig, ax = plt.subplots(figsize=(WIDTH, 3.2))
    res = sb.failure
    _sobol_panel(ax, res, sb.params, "1{status not ok} (N = %d base samples)" % res["n_used"])
    h, lb = ax.get_legend_handles_labels()
    fig.suptitle("Which parameters make it fail: Sobol indices of the failure indicator\n"
                 "(bars: estimate; whiskers: 95 % bootstrap CI)")
    _legend_below(fig, h, lb, 2)
    return fig


def _morris_panel(ax, res, factors, title, unit):
    """μ* against σ, one labelled point per factor; the line σ = μ* (above it the
    effects are mostly non-linear or interacting, Morris 1991)."""
    ms, sg = res["mu_star"], res["sigma"]
    ax.set_title(_wrap(title, 45), fontsize=9)
    ax.set_xlabel(with_unit("μ* (mean |elementary effect|)", unit))
    ax.set_ylabel(with_unit("σ of the elementary effects", unit))
    ok = np.isfinite(ms) & np.isfinite(sg)
    if not ok.any():
        ax.text(0.5, 0.5, "no effect (needs two trajectories with finite values)", ha="center",
                transform=ax.transAxes, fontsize=8)
        return
    top = max(float(np.max(ms[ok])), float(np.max(sg[ok])), 1e-12) * 1.15
    ax.plot([0, top], [0, top], ls="--", color="0.5", lw=0.8)
    ax.scatter(ms[ok], sg[ok], s=18, color="tab:blue", zorder=3)
    for i in np.flatnonzero(ok):
        ax.annotate(_wrap(short(factors[i]), 18), (ms[i], sg[i]), fontsize=8, xytext=(3, 3),
                    textcoords="offset points")
    ax.set_xlim(0, top)
    ax.set_ylim(0, top)
    ax.grid(alpha=0.3)


@_styled
def morris(mo, roles):
    """μ*–σ plane of the failure indicator (first panel, if any run failed) and of
    each main metric, two a row."""
    items = ([("failure", mo.failure, "failure indicator 1{status not ok}", "")]
             if mo.summary["morris"]["failure"]["n_failed"] else [])
    items += [(role, mo.indices[role], roles[role][2], roles[role][3]) for role in roles]
    figs = []
    for page in _pages(len(items), 2, 3.0, 0.7):
        fig, axes = _grid(page, 2, 3.0, 0.5)
        for ax, j in zip(axes, page):
            _key, res, label, unit = items[j]
            _morris_panel(ax, res, mo.factors, label, unit)
        fig.suptitle("Morris screening: μ* against σ per output (%d trajectories, p = %d, Δ = %s)"
                     % (mo.trajectories, mo.levels, fmt(mo.delta, 3)))
        fig.tight_layout(rect=(0, 0, 1, 0.95))
        figs.append(fig)
    return _one_or_list(figs)


def _boundary_panel(ax, bd, x, xlabel, sel=None, color="tab:blue", name="", off_k=0):
    """The axis value at failure against one outer parameter, for the points
    `sel` (all by default): the edge with its bracket [last ok, first failed] as
    error bar (hollow: non-monotone, its every bracket drawn beside it: red
    ok → failed, green failed → ok); points failing from the first scan value
    (▼ at the range's start) and never failing (▲ at its end) marked."""
    n = x.size
    sel = np.ones(n, bool) if sel is None else sel
    lo_r, hi_r = bd.attrs["range_lo"], bd.attrs["range_hi"]
    e, lo, hi = bd.edge, bd.last_ok, bd.first_failed
    both = np.isfinite(e) & sel
    mono = bd.monotone
    span = np.ptp(x[np.isfinite(x)]) if np.isfinite(x).any() else 1.0
    step = 0.012 * (span if span > 0 else 1.0)
    dx = off_k * step  # series side by side
    order = np.argsort(x[both], kind="stable")
    if both.sum() > 1 and name:
        ax.plot((x[both] + dx)[order], e[both][order], color=color, lw=0.8, alpha=0.6)
    for m, filled in ((both & mono, True), (both & ~mono, False)):
        if m.any():
            lab = (name or "edge (bar: bracket last ok – first failed)") if filled else None
            ax.errorbar(x[m] + dx, e[m], yerr=np.vstack([e[m] - lo[m], hi[m] - e[m]]), fmt="o", ms=4,
                        color=color, capsize=3, label=lab, mfc=color if filled else "white")
    br = bd.brackets
    for p, a, b_, dr in zip(br["point"].astype(int), br["lo"], br["hi"], br["direction"]):
        if p >= n or mono[p] or not sel[p]:
            continue
        ax.plot([x[p] + dx + step] * 2, [a, b_], color="tab:red" if dr > 0 else "tab:green", lw=2.5,
                solid_capstyle="butt")
    start = ~np.isfinite(lo) & np.isfinite(hi) & sel
    never = ~np.isfinite(hi) & sel
    if start.any():
        ax.plot(x[start] + dx, np.full(start.sum(), lo_r), "v", color=color, ms=6)
    if never.any():
        ax.plot(x[never] + dx, np.full(never.sum(), hi_r), "^", color=color, mfc="white", ms=6)
    for yv in (lo_r, hi_r):
        if np.isfinite(yv):
            ax.axhline(yv, color="0.6", lw=0.7, ls=":")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(with_unit("%s at failure" % short(bd.axis), bd.axis_units))
    ax.grid(alpha=0.3)


def _boundary_handles(bd):
    """Legend entries of the marks that occur: special points and brackets."""
    from matplotlib.lines import Line2D
    h, lb = [], []
    if (~np.isfinite(bd.last_ok) & np.isfinite(bd.first_failed)).any():
        h.append(Line2D([], [], ls="", marker="v", color="0.3", ms=6))
        lb.append("fails from the range's start")
    if (~np.isfinite(bd.first_failed)).any():
        h.append(Line2D([], [], ls="", marker="^", color="0.3", mfc="white", ms=6))
        lb.append("no failure in range")
    if (~bd.monotone).any():
        h += [Line2D([], [], ls="", marker="o", color="0.3", mfc="white", ms=5),
              Line2D([], [], color="tab:red", lw=2.5), Line2D([], [], color="tab:green", lw=2.5)]
        lb += ["non-monotone (hollow): its brackets beside it", "bracket ok → failed", "bracket failed → ok"]
    return h, lb


def boundary_layout(outer):
    """How to draw the boundary of these outer parameters: ("none"), ("line", x)
    for one, ("map",) for two, else ("series", x, others, key per point, keys) or
    ("panels",). x: the parameter with the most distinct values; the others as
    series when they take at most 8 combinations (a zip of gain sets beside an
    angle grid: sweeps/load_capacity.json), else a panel per parameter."""
    if not outer:
        return ("none",)
    if len(outer) == 1:
        return ("line", 0)
    vals = [np.asarray(v, float) for _p, v, _u in outer]
    counts = [len(np.unique(v[np.isfinite(v)])) for v in vals]
    ix = int(np.argmax(counts))
    others = [j for j in range(len(outer)) if j != ix]
    keys = [tuple(vals[j][i] for j in others) for i in range(vals[0].size)]
    uniq = list(dict.fromkeys(keys))
    if len(outer) == 2:
        return ("map",)
    if len(uniq) <= 8:
        return ("series", ix, others, keys, uniq)
    return ("panels",)


@_styled
def boundary(bd):
    """The axis value at failure per outer point (boundary_layout): against the
    outer parameter; two: a map over both, colour = edge; more: against the one
    with most values, a series per combination of the others."""
    outer = bd.outer
    lay = boundary_layout(outer)
    title = "Where it fails: %s at the first failure (%s)" % (short(bd.axis), bd.fails or "status not ok")
    if lay[0] == "map":
        (p0, x0, u0), (p1, x1, u1) = outer
        x0, x1 = np.asarray(x0, float), np.asarray(x1, float)
        fig, ax = plt.subplots(figsize=(WIDTH, 5.0))
        e = bd.edge
        fin = np.isfinite(e)
        sc = ax.scatter(x0[fin], x1[fin], c=e[fin], cmap="viridis", marker="s", s=120,
                        edgecolors=np.where(bd.monotone[fin], "none", "tab:red"), linewidths=2)
        cb = fig.colorbar(sc, ax=ax)
        cb.set_label(with_unit("%s at failure (edge)" % short(bd.axis), bd.axis_units))
        start = ~np.isfinite(bd.last_ok) & np.isfinite(bd.first_failed)
        never = ~np.isfinite(bd.first_failed)
        if start.any():
            ax.scatter(x0[start], x1[start], marker="v", s=70, color="black", label="fails from the range's start")
        if never.any():
            ax.scatter(x0[never], x1[never], marker="^", s=70, facecolors="white", edgecolors="black",
                       label="no failure in range")
        if (~bd.monotone).any():
            ax.scatter([], [], marker="s", s=60, facecolors="none", edgecolors="tab:red", linewidths=2,
                       label="non-monotone (red frame)")
        ax.set_xlabel(with_unit(p0, u0))
        ax.set_ylabel(with_unit(p1, u1))
        ax.set_title(_wrap(title, 70))
        ax.grid(alpha=0.3)
        h, lb = ax.get_legend_handles_labels()
        _legend_below(fig, h, lb, 3)
        return fig
    if lay[0] in ("line", "series"):
        ix = lay[1]
        p, x, u = outer[ix]
        x = np.asarray(x, float)
        fig, ax = plt.subplots(figsize=(WIDTH, 4.2))
        if lay[0] == "line":
            _boundary_panel(ax, bd, x, with_unit(p, u))
        else:
            _i, _x, others, keys, uniq = lay
            colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
            for k, key in enumerate(uniq):
                sel = np.array([kk == key for kk in keys])
                name = ", ".join("%s = %s" % (short(outer[j][0]), fmt(v, 4)) for j, v in zip(others, key))
                _boundary_panel(ax, bd, x, with_unit(p, u), sel, colors[k % len(colors)], name,
                                off_k=k - (len(uniq) - 1) / 2)
        ax.set_title(_wrap(title, 70))
        h, lb = ax.get_legend_handles_labels()
        bh, bl = _boundary_handles(bd)
        _legend_below(fig, h + bh, lb + bl, 2)
        return fig
    figs = []
    for page in _pages(len(outer), 1, 3.6, 1.0):
        fig, axes = _grid(page, 1, 3.6, 0.8)
        for ax, j in zip(axes, page):
            p, x, u = outer[j]
            _boundary_panel(ax, bd, np.asarray(x, float), with_unit(p, u))
        fig.suptitle(_wrap(title, 70))
        h, lb = axes[0].get_legend_handles_labels()
        bh, bl = _boundary_handles(bd)
        _legend_below(fig, h + bh, lb + bl, 2, rect_top=0.95)
        figs.append(fig)
    return _one_or_list(figs)
