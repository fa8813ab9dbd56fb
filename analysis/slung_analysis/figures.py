"""The report's figures, drawn from the numbers of stats.py (Agg backend).

Each function returns a matplotlib figure; save() writes and closes it.
"""
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.transforms as mtransforms  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from .stats import fmt, short  # noqa: E402

STATUS_COLORS = {"ok": "tab:green", "diverged": "tab:purple", "collided": "tab:red",
                 "step_failed": "tab:brown", "timeout": "tab:gray", "cable_overstretched": "tab:orange",
                 "invalid": "black", "not_run": "lightgray", "flipped": "#3d0c5c", "not_delivered": "tab:olive"}

# collisions in shades of red: light = UAV contact, dark = after a flip
CAUSE_COLORS = {"collided: obstacle": "tab:red", "collided: UAVs": "#ff9896",
                "collided: UAVs, flipped": "#7f0000"}


def cause_color(c):
    return CAUSE_COLORS.get(c) or STATUS_COLORS.get(c.split(":")[0], "tab:red")


def save(fig, path):
    fig.savefig(path, dpi=100)
    plt.close(fig)  # a sweep's report draws dozens: free each one


def _hide_unused(axes, n):
    """Hides the panels after the first n of a grid (its last row may be short)."""
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)


def _tick_labels(ax, labels, kind):
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels(labels, rotation=30 if kind == "quantile bins" else 0,
                       ha="right" if kind == "quantile bins" else "center", fontsize=8)


def tune_progress(t):
    obj, feas, x = t.objective, t.feasible, t.x
    idx = np.arange(obj.size)
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    axs[0].plot(idx[feas], obj[feas], "o", ms=4, color="tab:blue", label="feasible")
    axs[0].plot(idx[~feas], obj[~feas], "x", ms=4, color="tab:red", label="infeasible")
    axs[0].step(idx, t.best_so_far, where="post", color="k", lw=1, label="best feasible so far")
    axs[0].set_xlabel("candidate (evaluation order)")
    axs[0].set_ylabel(t.attrs["objective"])
    axs[0].legend(fontsize=8)
    for name in t.names:
        v = x[name]
        lo, hi = np.min(v), np.max(v)
        axs[1].plot(idx, (v - lo) / (hi - lo) if hi > lo else 0 * v, lw=1, label="%s [%s, %s]" % (name, fmt(lo), fmt(hi)))
    axs[1].set_xlabel("candidate")
    axs[1].set_ylabel("decision variable, scaled to its explored range")
    axs[1].legend(fontsize=8)
    fig.tight_layout()
    return fig


def _log_if_wide(ax_set, v):
    if np.all(v > 0) and np.max(v) / np.min(v) > 10:
        ax_set("log")


def _tune_pair(fig, ax, t, x_name, y_name, colorbar):
    """The candidates over two decision variables, coloured by the objective."""
    obj, feas = t.objective, t.feasible
    a0, a1 = t.x[x_name], t.x[y_name]
    sc = ax.scatter(a0[feas], a1[feas], c=obj[feas], s=20, cmap="viridis", label="feasible")
    ax.scatter(a0[~feas], a1[~feas], c="tab:red", marker="x", s=20, label="infeasible")
    ax.scatter([a0[t.best]], [a1[t.best]], facecolors="none", edgecolors="k", s=120, label="best")
    if colorbar and feas.any():
        fig.colorbar(sc, ax=ax, label=t.attrs["objective"])
    _log_if_wide(ax.set_xscale, a0)
    _log_if_wide(ax.set_yscale, a1)
    ax.set_xlabel(x_name)
    ax.set_ylabel(y_name)


def tune_candidates(t):
    """The explored region: with one decision variable the objective against
    it; with two the candidates over both, coloured by the objective; with
    more, one such panel per pair of variables (objective colours shared)."""
    obj, feas, names = t.objective, t.feasible, t.names
    if len(names) == 1:
        fig, ax = plt.subplots(figsize=(6, 4))
        v = t.x[names[0]]
        ax.plot(v[feas], obj[feas], "o", ms=4, color="tab:blue", label="feasible")
        ax.plot(v[~feas], obj[~feas], "x", ms=4, color="tab:red", label="infeasible")
        ax.plot([v[t.best]], [obj[t.best]], "o", ms=12, mfc="none", mec="k", label="best")
        _log_if_wide(ax.set_xscale, v)
        ax.set_xlabel(names[0])
        ax.set_ylabel(t.attrs["objective"])
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig
    pairs = [(names[a], names[b]) for a in range(len(names)) for b in range(a + 1, len(names))]
    if len(pairs) == 1:
        fig, ax = plt.subplots(figsize=(6, 5))
        _tune_pair(fig, ax, t, *pairs[0], colorbar=True)
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig
    cols = min(3, len(pairs))
    rows = (len(pairs) + cols - 1) // cols
    fig, axs = plt.subplots(rows, cols, figsize=(4.5 * cols, 4 * rows), squeeze=False)
    for k, (x_name, y_name) in enumerate(pairs):
        _tune_pair(fig, axs[k // cols][k % cols], t, x_name, y_name, colorbar=k == len(pairs) - 1)
    axs[0][0].legend(fontsize=8)
    _hide_unused(axs, len(pairs))
    fig.tight_layout()
    return fig


def status_counts(st):
    counts = st.counts
    fig, ax = plt.subplots(figsize=(7, 3.2))
    shown = [n for n in st.names if counts[n]] or ["ok"]
    ax.bar(shown, [counts[n] for n in shown], color=[STATUS_COLORS.get(n, "tab:red") for n in shown])
    for i, n in enumerate(shown):
        ax.text(i, counts[n], str(counts[n]), ha="center", va="bottom")
    ax.set_ylabel("runs")
    ax.set_title("Run status (%d runs)" % st.n_runs)
    fig.tight_layout()
    return fig


def failure_rate(fr, plabel):
    """Bars per bin of each swept parameter, stacked by failure kind."""
    params = list(fr.rates)
    ncol = min(3, len(params))
    nrow = int(np.ceil(len(params) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(5 * ncol, 3.6 * nrow), squeeze=False)
    for k, lab in enumerate(params):
        rows = fr.rates[lab]["bins"]
        kind = fr.rates[lab]["binning"]
        labels = [row["bin"] for row in rows]
        ax = axes[k // ncol, k % ncol]
        bottom = np.zeros(len(labels))
        for kk in fr.causes:
            h = np.array([row["causes"][kk] / row["n"] if row["n"] else 0 for row in rows])
            ax.bar(range(len(labels)), h, bottom=bottom, label=kk, color=cause_color(kk))
            bottom += h
        _tick_labels(ax, labels, kind)
        ax.set_ylim(0, 1.12)
        ax.set_xlabel(plabel(lab))
        ax.set_ylabel("failure rate")
        ax.grid(alpha=0.3, axis="y")
        for b, row in enumerate(rows):
            ax.text(b, bottom[b] + 0.02, "%d/%d" % (row["n_failed"], row["n"]), ha="center",
                    va="bottom", fontsize=8)
        if k == 0:
            ax.legend(fontsize=8, title="failure kind", title_fontsize=8, loc="upper left")
    _hide_unused(axes, len(params))
    # one 5-inch panel cannot hold the title on one line
    fig.suptitle("Failure rate by swept parameter" + ("\n" if ncol == 1 else " ") +
                 "(bars stacked by failure kind; label: failed/runs)")
    fig.tight_layout()
    return fig


def distribution(ds, roles, plabel):
    """Box plots of each main metric per bin of one swept parameter."""
    labels = ds.labels
    n = len(roles)
    ncol = 3
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(15, 3.8 * nrow), squeeze=False)
    for j, (role, (_v, _src, mlab, unit, _b)) in enumerate(roles.items()):
        ax = axes[j // ncol, j % ncol]
        data = ds.data[role]
        pos = [b for b in range(len(labels)) if data[b].size]
        if pos:
            ax.boxplot([data[b] for b in pos], positions=pos, widths=0.6)
            top = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
            for b in pos:  # a box of 3 survivors must not look like one of 30
                ax.text(b, 0.98, "n=%d" % data[b].size, transform=top, ha="center", va="top",
                        fontsize=8, color="0.35")
            allv = np.concatenate([data[b] for b in pos])
            if allv.size and allv.min() > 0 and allv.max() / allv.min() > 100:
                ax.set_yscale("log")
        _tick_labels(ax, labels, ds.kind)
        ax.set_xlim(-0.5, len(labels) - 0.5)
        ax.set_xlabel(plabel(ds.param))
        ax.set_ylabel("%s (%s)" % (mlab, unit) if unit else mlab, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    _hide_unused(axes, n)
    fig.suptitle("Main metrics against %s (runs with status ok)" % ds.param)
    fig.tight_layout()
    return fig


def gain_map(cells, names, metric_label, better="low"):
    """Heatmap of the cells' medians, one panel per z value (shared colour
    scale). Cells with failed runs are hatched and labelled; cells without an
    ok run are grey; cells where the UUB conditions hold in every run get a
    green frame. Yellow is the better end."""
    xl, yl, zl = cells.x_labels, cells.y_labels, cells.z_labels
    nx, ny = len(xl), len(yl)
    norm = None
    if cells.scale is not None:
        kind, lo, hi = cells.scale
        norm = (matplotlib.colors.LogNorm if kind == "log" else matplotlib.colors.Normalize)(lo, hi)
    nz = len(cells.panels)
    ncol = min(nz, 2)  # two panels across keep cell labels readable at page width
    nrow = int(np.ceil(nz / ncol))
    if zl is None:
        size = (1.1 * nx + 4, 0.8 * ny + 2.5)
    else:
        size = ((0.85 * nx + 1.6) * ncol + 1.5, (0.55 * ny + 1.6) * nrow + 0.6)
    fig, axs = plt.subplots(nrow, ncol, figsize=size, squeeze=False, layout="constrained")
    cmap = "viridis_r" if better == "low" else "viridis"
    im = None
    for c, (med, n, nf, uub) in enumerate(cells.panels):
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
                if nf[b, a]:
                    allf = nf[b, a] == n[b, a]
                    ax.add_patch(Rectangle((a - 0.5, b - 0.5), 1, 1, fill=False,
                                           hatch="xx" if allf else "///", edgecolor="red", lw=1.5))
                    txt += "\n%d/%d failed" % (nf[b, a], n[b, a])
                ax.text(a, b, txt, ha="center", va="center", fontsize=8,
                        color="k", bbox=dict(boxstyle="round,pad=0.15", fc="white", alpha=0.7, lw=0))
        ax.set_xticks(range(nx))
        ax.set_xticklabels(xl, rotation=30 if sum(len(l) for l in xl) > 40 else 0)
        ax.set_yticks(range(ny))
        ax.set_yticklabels(yl)
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        if zl is not None:
            ax.set_title("%s = %s" % (short(names[2]), zl[c]), fontsize=10)
    _hide_unused(axs, nz)
    if im is not None and cells.scale is not None:
        fig.colorbar(im, ax=axs.ravel().tolist(), label="median " + metric_label, shrink=0.9)
    title = "median %s" % metric_label
    if cells.failed_cells:
        title += "; red hatching: cells with failed runs"
    if cells.uub_cells:
        title += "; green frame: UUB conditions hold"
    # wrapped to the figure's width (at 10 pt about 14 characters an inch), not cut off at its edges
    title = "\n".join(textwrap.wrap(title, max(30, int(size[0] * 14))))
    if cells.flat:
        title += "\n(all medians within 2 %: colour scale widened to ±5 %)"
    fig.suptitle(title, fontsize=10)
    return fig


UUB_YLABELS = {"e1": "|e1| settled max (m)", "r": "|r| settled max (m/s)", "phi": "|φ| settled max (m)"}


def uub(u):
    """Bound against measured settled maximum, log–log, one panel per quantity."""
    get, hold = u.get, u.hold
    fig, axes = plt.subplots(1, len(u.plot), figsize=(5 * len(u.plot), 4.8), squeeze=False)
    for ax, (mk, bk, ok) in zip(axes[0], u.plot):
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
        ax.set_xlabel("bound: B_s (filled), B_37 (open)" if bk == "B_s"
                      else "bound B_s / σ_min(L̃) (m)")
        ax.set_ylabel(UUB_YLABELS[mk])
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="upper left")
    fig.suptitle("UUB: bound vs measured settled maxima (above the dashed line the "
                 "measurement exceeds the bound)")
    fig.tight_layout()
    return fig


PATH_DISTANCE_LABEL = "distance of obstacle 0's centre from the nearest UAV's reference path (m)"


def obstacle_clearance(ob, plabel):
    """Min clearance against each obstacle position panel; runs above ytop
    are drawn as triangles at the top edge."""
    cv, ytop, kind = ob.clearance, ob.ytop, ob.kind
    markers = "osDv<>px*"  # "^" marks runs drawn at the top edge
    n = len(ob.panels)
    ncol = min(n, 4)
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.8 * ncol, 4 * nrow), squeeze=False)
    for k, (key, v) in enumerate(ob.panels):
        ax = axes[k // ncol, k % ncol]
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
                                                    ", %s = %s" % (short(ob.marker_param), glab), lo_.sum()))
                if hi_.any():
                    ax.scatter(v[hi_], np.full(hi_.sum(), 0.97 * ytop), s=26, alpha=0.8,
                               marker="^", c=cause_color(st),
                               label="%s, clearance > %s m, drawn at the top (%d)"
                               % (st, fmt(ytop, 2), hi_.sum()))
        ax.set_ylim(min(-0.05 * ytop, np.nanmin(np.r_[cv[np.isfinite(cv)], 0]) * 1.1), ytop)
        ax.axhline(0, color="r", ls="--", lw=1, label="contact (clearance 0)")
        ax.set_xlabel(PATH_DISTANCE_LABEL if key == "path_distance" else plabel(key), fontsize=9)
        ax.set_ylabel("%s (%s)" % (ob.label, ob.unit))
        ax.grid(alpha=0.3)
    _hide_unused(axes, n)
    fig.suptitle("Minimum obstacle clearance (UAVs, load, cables) against obstacle position")
    # one legend below the panels: inside, it hid the points near the contact line
    handles, hl = axes[0, 0].get_legend_handles_labels()
    lrows = int(np.ceil(len(hl) / 3))
    h_in = fig.get_size_inches()[1]
    fig.set_size_inches(fig.get_size_inches()[0], h_in + 0.22 * lrows + 0.2)
    fig.legend(handles, hl, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, (0.22 * lrows + 0.2) / (h_in + 0.22 * lrows + 0.2), 1, 1))
    return fig


def spearman(sp):
    mat = sp.rho
    fig, ax = plt.subplots(figsize=(1.6 * len(sp.roles) + 3, 0.5 * len(sp.params) + 2))
    im = ax.imshow(mat, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    for a in range(mat.shape[0]):
        for b in range(mat.shape[1]):
            ax.text(b, a, fmt(mat[a, b], 2), ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(sp.roles)))
    ax.set_xticklabels(sp.roles, rotation=30, ha="right")
    ax.set_yticks(range(len(sp.params)))
    ax.set_yticklabels(sp.params)
    fig.colorbar(im, ax=ax, label="Spearman ρ")
    ax.set_title("Rank correlation of parameter and metric")
    fig.tight_layout()
    return fig


def sobol(sb, roles):
    """Bars of S1 and ST with bootstrap whiskers, one panel per main metric."""
    nm = len(roles)
    d = len(sb.params)
    ncol = min(3, nm)
    nrow = int(np.ceil(nm / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.8 * ncol, 3.6 * nrow), squeeze=False)
    for j, role in enumerate(roles):
        ax = axes[j // ncol, j % ncol]
        res = sb.indices[role]
        ax.set_title("%s (N = %d)" % (roles[role][2], res["n_used"]), fontsize=9)
        ax.set_xticks(np.arange(d))
        ax.set_xticklabels([short(p) for p in sb.params], rotation=20, ha="right", fontsize=8)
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
            ax.text(0.02, 0.96, "view clipped to [−0.5, 1.6]: N too small", fontsize=8,
                    transform=ax.transAxes, va="top", color="tab:red")
        ax.set_ylim(max(lo, -0.5), min(hi, 1.6))
        ax.axhline(0, color="k", lw=0.5)
        ax.grid(alpha=0.3, axis="y")
        ax.set_ylabel("Sobol index")
    _hide_unused(axes, nm)
    fig.suptitle("Sobol indices per metric (bars: estimate; whiskers: 95 % bootstrap CI)")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return fig
