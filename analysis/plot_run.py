#!/usr/bin/env python3
"""The paper's figures for one run of a slung results file, as PNGs.

    plot_run.py FILE.h5 -o DIR [--run I]

Each figure's title names the paper's figure it reproduces (PAPER_FIGURES:
the first number without obstacles, the second with); clearance.png
(clearance of UAVs, load and cables to each obstacle against time, with the
contact line and the APF influence radius, and |a_obs| below) and
tension.png have no counterpart in the paper. Fonts are 8 pt or more at the
figure's own size (STYLE).

FILE is a `slung sim` or `slung replay` file (one run: no --run needed) or a
sweep file; --run I picks run I as the sweep numbers it (the /run column; a
replay of run 72 holds run 72), which must have kept its trajectory.
Writes DIR/path_3d.png (Figs. 9, 13), positions.png (Figs. 5, 10),
attitude.png (Figs. 6, 12), distance.png (Figs. 7, 11), load_angles.png
(Figs. 8, 14), tension.png and clearance.png. Angles in degrees; the load
angles are computed here from p_uav and p_load as MODEL.md §8 defines them.
Exit 2 on bad input (no such file, run without trajectory).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slung_analysis.interp import ensure_scientific_python  # noqa: E402

ensure_scientific_python()

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from slung_analysis import geometry  # noqa: E402
from slung_analysis.style import STYLE, WIDTH  # noqa: E402
from slung_analysis.results import InputFileError, Results  # noqa: E402

FIGURES = ["path_3d.png", "positions.png", "attitude.png", "distance.png",
           "load_angles.png", "tension.png", "clearance.png"]

# The paper's figure each PNG reproduces: (without obstacles, with obstacles); None: none does.
PAPER_FIGURES = {"path_3d.png": (9, 13), "positions.png": (5, 10), "attitude.png": (6, 12),
                 "distance.png": (7, 11), "load_angles.png": (8, 14), "tension.png": None,
                 "clearance.png": None}

# Every figure WIDTH inches wide, nothing below 8 pt at that size (slung_analysis.style).
DPI = 130


def figure_title(name, what, run_title, with_obstacles):
    """`what`, and the paper's figure it reproduces, over the run's own line."""
    figs = PAPER_FIGURES.get(name)
    if figs is None:
        return "%s\n%s" % (what, run_title)
    return "%s (as the paper's Fig. %d, %s obstacle)\n%s" % (
        what, figs[1] if with_obstacles else figs[0], "with" if with_obstacles else "no", run_title)


def uav_name(i, n):
    if n == 2:
        return ("leader (UAV 1)", "follower (UAV 2)")[i]
    return "UAV %d" % (i + 1)


def offsets(res, row, tr):
    """Formation offsets Δ_i (N, 3) from /params; else the start positions
    relative to the reference (UAVs start at p_r(0) + Δ_i, MODEL.md §6)."""
    n = tr["p_uav"].shape[1]
    v = res.param_raw("formation.offsets")
    if v is not None and np.asarray(v[row]).size == 3 * n:
        return np.asarray(v[row], float).reshape(n, 3)
    rows = [res.param_raw("formation.offsets.%d" % i) for i in range(n)]
    if all(r is not None for r in rows):
        return np.array([np.asarray(r[row], float) for r in rows])
    return tr["p_uav"][0] - tr["p_ref"][0]


def obstacles(res, row):
    out = []
    k = 0
    while True:
        c = res.param_raw("obstacles.%d.center" % k)
        if c is None:
            break
        r = res.param_raw("obstacles.%d.radius" % k)
        c = np.asarray(c[row], float)
        if np.all(np.isfinite(c)):  # a run without obstacle k has NaN in a sweep's union column
            rr = float(r[row]) if r is not None else 0.0
            out.append((c, rr if np.isfinite(rr) else 0.0))
        k += 1
    return out


def lift_off(tr):
    """First sample with the load at z ≥ 0 and a cable taut (MODEL.md §8)."""
    if "tension" not in tr:
        return None
    taut = np.any(tr["tension"] > 0, axis=1) & (tr["p_load"][:, 2] >= 0)
    idx = np.flatnonzero(taut)
    return float(tr["t"][idx[0]]) if idx.size else None


def _mark_liftoff(ax, t, t_lift):
    """Grey band before lift-off: the load is on the ground, its angles say nothing."""
    if t_lift is not None and t_lift > t[0]:
        ax.axvspan(t[0], t_lift, color="0.9", zorder=0,
                   label="load on the ground (lift-off %.2f s)" % t_lift)
    ax.set_xlim(t[0], t[-1])


def _min_span(ax, data, span):
    """Keep a flat signal (e.g. yaw ≈ 1e-16°) from being blown up to full height."""
    lo, hi = np.nanmin(data), np.nanmax(data)
    if np.isfinite(lo) and hi - lo < span:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - span / 2, mid + span / 2)


def _sphere(ax, c, r, **kw):
    u, v = np.mgrid[0:2 * np.pi:40j, 0:np.pi:20j]
    ax.plot_surface(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v),
                    c[2] + r * np.cos(v), linewidth=0, antialiased=True, shade=True, **kw)


def formation_instants(tr, obs, k=5):
    """Sample indices at which the formation is drawn: the closest approach of a UAV to
    each obstacle, then k instants evenly spread along the path the team flew (not in
    time: a hover would stack them), leaving out any within 8% of the path of another."""
    p = tr["p_uav"].mean(axis=1)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
    picks = [int(np.argmin(np.linalg.norm(tr["p_uav"] - c, axis=-1).min(axis=1))) for c, _ in obs]
    for f in np.linspace(0.0, 1.0, k):
        picks.append(int(np.searchsorted(s, f * s[-1]).clip(0, len(s) - 1)))
    chosen = []
    for j in picks:
        if all(abs(s[j] - s[i]) > 0.08 * s[-1] for i in chosen):
            chosen.append(j)
    return sorted(chosen)


def plot_path(tr, obs, title, out, rho_obs=None):
    """3-D paths: reference, UAVs, load; each obstacle a sphere of its radius (solid; a
    point obstacle a marker) inside its APF influence sphere, radius + rho_obs (translucent,
    MODEL.md §5); the formation (UAVs joined, cables solid when taut, dotted when slack) at
    a few instants."""
    fig = plt.figure(figsize=(WIDTH, 6.5))
    ax = fig.add_subplot(projection="3d")
    p, pl, pr = tr["p_uav"], tr["p_load"], tr["p_ref"]
    n = p.shape[1]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ax.plot(pr[:, 0], pr[:, 1], pr[:, 2], ls="--", lw=1, color="0.45", label="reference p_r (leader)")
    for i in range(n):
        ax.plot(p[:, i, 0], p[:, i, 1], p[:, i, 2], lw=1.4, color=colors[i % len(colors)],
                label=uav_name(i, n))
    ax.plot(pl[:, 0], pl[:, 1], pl[:, 2], lw=1.4, color="k", label="load")
    for k, (c, r) in enumerate(obs):
        first = k == 0
        if rho_obs:
            _sphere(ax, c, r + rho_obs, color="tab:red", alpha=0.12)
        if r > 0:
            _sphere(ax, c, r, color="tab:red", alpha=0.85)
        ax.scatter(*c, color="darkred", marker="x" if r > 0 else "*", s=30 if r > 0 else 90, depthshade=False,
                   label=(("obstacle, radius %.2f m" % r if r > 0 else "point obstacle") if first else None))
        if first and rho_obs:  # a proxy: surfaces have no legend entry of their own
            ax.plot([], [], color="tab:red", alpha=0.3, lw=6, label="influence radius ρ_obs = %.2f m" % rho_obs)
    taut = tr["tension"] > 0 if "tension" in tr else np.ones(p.shape[:2], bool)
    for m, j in enumerate(formation_instants(tr, obs)):
        ax.plot(*p[j].T, color="0.2", lw=0.8, marker="o", ms=3,
                label="formation at the marked instants" if m == 0 else None)
        for i in range(n):
            seg = np.array([p[j, i], pl[j]])
            ax.plot(*seg.T, color="0.2", lw=0.8, ls="-" if taut[j, i] else ":")
        ax.scatter(*pl[j], color="k", s=10, depthshade=False)
        ax.text(*(p[j].mean(axis=0) + [0, 0, 0.6]), "%.0f s" % tr["t"][j], fontsize=8, ha="center")
    ax.plot([], [], color="0.2", lw=0.8, ls=":", label="cable slack (solid: taut)")
    # equal scales, so spheres are round
    pts = np.vstack([p.reshape(-1, 3), pl, pr] + [np.array([c - r - (rho_obs or 0), c + r + (rho_obs or 0)])
                                                  for c, r in obs])
    lo, hi = np.nanmin(pts, axis=0), np.nanmax(pts, axis=0)
    span = np.maximum(hi - lo, 1e-3)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(span / span.max())
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)


def clearances(tr, obs, radii):
    """{label: (kind, obstacle k, clearance (T))}: the distance from each UAV (a sphere of
    uav_radius), the load (load_radius) and each cable (the segment UAV-load, cable_radius)
    to each obstacle's surface: MODEL.md §5, the metrics' clearance_min_* at every sample."""
    p, pl = tr["p_uav"], tr["p_load"]
    n = p.shape[1]
    out = {}
    for k, (c, r) in enumerate(obs):
        tag = " to obstacle %d" % (k + 1) if len(obs) > 1 else ""
        for i in range(n):
            out["UAV %d%s" % (i + 1, tag)] = ("uav", k, np.linalg.norm(p[:, i] - c, axis=-1) - r - radii["uav"])
        out["load%s" % tag] = ("load", k, np.linalg.norm(pl - c, axis=-1) - r - radii["load"])
        for i in range(n):
            d = geometry.segment_distance(np.broadcast_to(c, pl.shape), p[:, i], pl)
            out["cable %d%s" % (i + 1, tag)] = ("cable", k, d - r - radii["cable"])
    return out


def plot_clearance(tr, obs, title, out, radii, rho_obs=None):
    """Clearance to each obstacle against time (UAVs, load, cables), with the contact line
    (clearance 0: the bodies' radii are the safety margin) and the APF's influence radius;
    below it the avoidance acceleration |a_obs| the controller added, where the file has it."""
    t = tr["t"]
    has_a = "a_obs" in tr
    fig, axes = plt.subplots(2 if has_a else 1, 1, figsize=(WIDTH, 6 if has_a else 3.8), sharex=True,
                             squeeze=False)
    ax = axes[0, 0]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = {"uav": "-", "load": "-", "cable": "--"}
    if not obs:
        ax.text(0.5, 0.5, "no obstacle in this run", transform=ax.transAxes, ha="center")
    cl = clearances(tr, obs, radii)
    n_obs = max(len(obs), 1)
    for label, (kind, k, d) in cl.items():
        i = int(label.split()[1]) - 1 if kind != "load" else None  # a cable has its UAV's colour
        ax.plot(t, d, ls=styles[kind], lw=1.6 if kind == "load" else 1.2,
                color="k" if kind == "load" else colors[(i + k * 3) % len(colors)],
                alpha=1.0 if k == 0 or n_obs == 1 else 0.8, label=label)
    if obs:
        ax.axhline(0.0, color="darkred", lw=1.6, label="contact (clearance 0)")
        if rho_obs:
            ax.axhline(rho_obs - radii["uav"], color="0.35", ls=":", lw=1.2,
                       label="a UAV inside the APF influence\nradius (ρ_obs − uav_radius = %.2f m)"
                       % (rho_obs - radii["uav"]))
        label, (kind, k, d) = min(cl.items(), key=lambda kv: np.nanmin(kv[1][2]))
        j = int(np.nanargmin(d))
        ax.plot(t[j], d[j], "v", color="darkred", ms=6)
        ax.annotate("least: %s, %.2f m at %.1f s" % (label, d[j], t[j]), (t[j], d[j]), xytext=(-10, -4),
                    textcoords="offset points", fontsize=8, color="darkred", ha="right", va="top")
        lows = [float(np.nanmin(v)) for _, _, v in cl.values()]
        ax.set_ylim(min(-0.3, min(lows) - 0.3), max(rho_obs or 0, 1.0) * 2.5)
    ax.set_ylabel("clearance to obstacle (m)")
    ax.grid(alpha=0.3)
    if obs:
        ax.legend(fontsize=8, loc="center right", framealpha=0.9,
                  title="distance to the obstacle's surface − body radius\n(UAV %.2f m, load %.2f m, cable %.2f m;"
                        " MODEL.md §5)" % (radii["uav"], radii["load"], radii["cable"]))
    ax.set_title(title)
    if has_a:
        a = np.linalg.norm(tr["a_obs"], axis=-1)
        for i in range(a.shape[1]):
            axes[1, 0].plot(t, a[:, i], lw=1.2, color=colors[i % len(colors)], label="|a_obs| of UAV %d" % (i + 1))
        axes[1, 0].set_ylabel("APF acceleration |a_obs| (m/s²)")
        axes[1, 0].grid(alpha=0.3)
        axes[1, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 0].set_xlim(t[0], t[-1])
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)


def plot_positions(tr, delta, title, out):
    t, p, pr = tr["t"], tr["p_uav"], tr["p_ref"]
    n = p.shape[1]
    fig, axes = plt.subplots(4, 1, figsize=(WIDTH, 9), sharex=True,
                             gridspec_kw={"height_ratios": [1, 1, 1, 0.8]})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for a, ax in enumerate(axes[:3]):
        for i in range(n):
            c = colors[i % len(colors)]
            ax.plot(t, p[:, i, a], color=c, lw=2, label=uav_name(i, n))
            # black dashes on top: the error is often too small to see otherwise
            ax.plot(t, pr[:, a] + delta[i, a], color="k", ls="--", lw=0.8, zorder=3,
                    label="reference p_r + Δ_i" if i == 0 else None)
        ax.set_ylabel("%s (m)" % "xyz"[a])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3)
    ax = axes[3]
    for i in range(n):
        err = np.linalg.norm(p[:, i] - pr - delta[i], axis=1)
        ax.semilogy(t, np.maximum(err, 1e-6), color=colors[i % len(colors)], lw=1.2,
                    label=uav_name(i, n))
    ax.set_ylabel("|p_i − p_r − Δ_i| (m)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)


def plot_attitude(tr, title, out):
    t = tr["t"]
    e, ec = np.degrees(tr["euler"]), np.degrees(tr["euler_cmd"])
    n = e.shape[1]
    # a column per UAV up to two (the paper's layout); more UAVs share one column, by colour
    cols = n if n <= 2 else 1
    fig, axes = plt.subplots(3, cols, figsize=(WIDTH, 7.5), sharex=True, squeeze=False)
    names = ["roll φ", "pitch θ", "yaw ψ"]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i in range(n):
        col = i if cols > 1 else 0
        c = colors[0] if cols > 1 else colors[i % len(colors)]
        who = "" if cols > 1 else "UAV %d " % (i + 1)
        for a in range(3):
            ax = axes[a, col]
            ax.plot(t, e[:, i, a], lw=1.2, color=c, label=who + "actual")
            ax.plot(t, ec[:, i, a], lw=1, ls="--", color=colors[1] if cols > 1 else c, label=who + "command")
            _min_span(ax, np.r_[e[:, i, a], ec[:, i, a]], 1.0)
            ax.set_ylabel("%s (deg)" % names[a])
            ax.grid(alpha=0.3)
    for col in range(cols):
        axes[0, col].set_title(uav_name(col, n) if cols > 1 else "all UAVs (dashed: command)")
        axes[0, col].legend(fontsize=8, ncol=1 if cols > 1 else 2)
        axes[-1, col].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)


def plot_distance(tr, delta, title, out, uav_radius=None):
    t, p = tr["t"], tr["p_uav"]
    fig, ax = plt.subplots(figsize=(WIDTH, 4))
    dist = geometry.pair_distances(p)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, ((i, j), d) in enumerate(dist.items()):
        c = colors[k % len(colors)]
        want = np.linalg.norm(delta[i] - delta[j])
        ax.plot(t, d, color=c, lw=1.5, label="|p_%d − p_%d|" % (i + 1, j + 1))
        ax.axhline(want, color=c, ls="--", lw=1, label="desired |Δ_%d − Δ_%d| = %.2f m"
                   % (i + 1, j + 1, want))
    if uav_radius:
        ax.axhline(2 * uav_radius, color="r", ls=":", lw=1,
                   label="collision distance 2·uav_radius = %.2f m" % (2 * uav_radius))
    if not dist:
        ax.text(0.5, 0.5, "one UAV: no inter-agent distance", transform=ax.transAxes, ha="center")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("inter-agent distance (m)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)


def plot_load_angles(tr, title, out, t_lift):
    t, p, pl = tr["t"], tr["p_uav"], tr["p_load"]
    n = p.shape[1]
    beta = np.degrees(geometry.cable_angles(p, pl))
    sigma = np.degrees(geometry.swing_angle(p, pl))
    fig, axes = plt.subplots(2, 1, figsize=(WIDTH, 6), sharex=True)
    for i in range(n):
        axes[0].plot(t, beta[:, i], lw=1.3, label="β_%d (cable %d to the vertical)" % (i + 1, i + 1))
    axes[0].set_ylabel("cable angle β (deg)")
    axes[1].plot(t, sigma, lw=1.3, label="swing σ (load − UAV centroid to the vertical)")
    if n == 2:
        alpha = np.degrees(geometry.out_of_plane_angle(p, pl))
        axes[1].plot(t, alpha, lw=1.3, label="α (out of the vertical plane through the UAVs)")
    axes[1].set_ylabel("load angle (deg)")
    for ax in axes:
        _mark_liftoff(ax, t, t_lift)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)


def plot_tension(tr, title, out, t_lift, peak=None):
    """peak: (time, tension) of the file's tension_max, the maximum over the whole flight, which
    the samples drawn can miss (a snatch lasts less than a sample; MODEL.md §8)."""
    fig, ax = plt.subplots(figsize=(WIDTH, 3.6))
    t = tr["t"]
    if "tension" in tr:
        T = tr["tension"]
        for i in range(T.shape[1]):
            ax.plot(tr["t"], T[:, i], lw=1.2, label="cable %d" % (i + 1))
    if peak is not None and np.all(np.isfinite(peak)):
        ax.plot([peak[0]], [peak[1]], marker="v", color="darkred", ls="none",
                label="peak %.3g N at %.4g s (tension_max, between samples)" % (peak[1], peak[0]))
    _mark_liftoff(ax, t, t_lift)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cable tension (N)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)


def _runs_text(runs):
    runs = [int(r) for r in runs]
    if runs and runs == list(range(runs[0], runs[-1] + 1)) and len(runs) > 2:
        return "%d..%d" % (runs[0], runs[-1])
    return ", ".join(map(str, runs[:50])) + (", ..." if len(runs) > 50 else "")


def choose_run(res, path, run):
    """(run, row): the run index as the sweep numbers it (--run, /run, /trajectories/<run>)
    and the row of the file that holds it. A one-run file (sim, replay) needs no --run;
    a replay file holds only the run it re-ran, under that run's number."""
    runs = res.trajectory_runs()
    if run is None:
        if res.n_runs == 1:
            run = int(res.runs[0])
        elif 0 in runs:
            run = 0
        else:
            raise InputFileError("%s has %d runs; choose one with --run (runs with "
                                 "trajectories: %s)" % (path, res.n_runs, _runs_text(runs) or "none"))
    row = res.row_of(run)
    if row is None:
        if res.replay_of:
            raise InputFileError("--run %d: %s is the replay of run %d of %s and holds that run only "
                                 "(give --run %d, or no --run)"
                                 % (run, path, res.replay_run, res.replay_of, res.replay_run))
        raise InputFileError("--run %d is out of range: %s has runs %s"
                             % (run, path, _runs_text(res.runs)))
    return run, row


def plot_run(path, outdir, run=None):
    res = Results(path)
    try:
        run, row = choose_run(res, path, run)
        tr = res.trajectory(run)
        need = ["t", "p_uav", "p_load", "p_ref", "euler", "euler_cmd"]
        missing = [k for k in need if k not in tr]
        if missing:
            raise InputFileError("trajectory of run %d lacks %s" % (run, ", ".join(missing)))
        delta = offsets(res, row, tr)
        obs = obstacles(res, row)
        def scalar(path, default=None):
            v = res.param_raw(path)
            return float(v[row]) if v is not None and np.isfinite(v[row]) else default

        ur = scalar("metrics.uav_radius")
        radii = {"uav": scalar("metrics.uav_radius", 0.0), "load": scalar("metrics.load_radius", 0.0),
                 "cable": scalar("metrics.cable_radius", 0.0)}
        rho_obs = scalar("control.apf.rho_obs")
        name = res.spec_name or os.path.basename(path)
        run_title = "%s, run %d (%s)" % (name, run, res.status[row])
        if res.replay_of:
            run_title += ", replayed from %s" % os.path.basename(res.replay_of)
        title = {f: (lambda what, f=f: figure_title(f, what, run_title, bool(obs))) for f in FIGURES}
        out = {f: os.path.join(outdir, f) for f in FIGURES}
        os.makedirs(outdir, exist_ok=True)
        t_lift = lift_off(tr)
        with plt.rc_context(STYLE):
            plot_path(tr, obs, title["path_3d.png"]("3-D path"), out["path_3d.png"], rho_obs)
            plot_positions(tr, delta, title["positions.png"]("Positions and reference"), out["positions.png"])
            plot_attitude(tr, title["attitude.png"]("Attitude and its command"), out["attitude.png"])
            plot_distance(tr, delta, title["distance.png"]("Inter-agent distance"), out["distance.png"], ur)
            plot_load_angles(tr, title["load_angles.png"]("Load angles"), out["load_angles.png"], t_lift)
            peak = None
            if "tension_max_time" in res.metric_names():
                peak = (float(res.column("tension_max_time")[0][row]), float(res.column("tension_max")[0][row]))
            plot_tension(tr, title["tension.png"]("Cable tensions"), out["tension.png"], t_lift, peak)
            plot_clearance(tr, obs, title["clearance.png"]("Clearance to the obstacles"), out["clearance.png"],
                           radii, rho_obs)
        return [out[f] for f in FIGURES]
    finally:
        res.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file", help="results file (.h5) from `slung sim`, `slung run` or `slung replay`")
    ap.add_argument("-o", "--out", required=True, help="output directory for the PNGs")
    ap.add_argument("--run", type=int, default=None,
                    help="run index (default 0; a sweep's run must have kept its trajectory)")
    a = ap.parse_args(argv)
    if not os.path.isfile(a.file):
        sys.stderr.write("plot_run: error: no such file: %s\n" % a.file)
        return 2
    try:
        files = plot_run(a.file, a.out, a.run)
    except InputFileError as e:
        sys.stderr.write("plot_run: error: %s\n" % e)
        return 2
    for f in files:
        print(f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
