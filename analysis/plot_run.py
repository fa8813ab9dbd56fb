#!/usr/bin/env python3
"""The paper's figures for one run of a slung results file, as PNGs.

    plot_run.py FILE.h5 -o DIR [--run I]

FILE is a `slung sim` or `slung replay` file (one run: no --run needed) or a
sweep file; --run I picks run I as the sweep numbers it (the /run column; a
replay of run 72 holds run 72), which must have kept its trajectory. Writes DIR/path_3d.png (Figs. 9, 13), positions.png
(Figs. 5, 10), attitude.png (Figs. 6, 12), distance.png (Figs. 7, 11),
load_angles.png (Figs. 8, 14) and tension.png. Angles in degrees; the load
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
from slung_analysis.results import InputFileError, Results  # noqa: E402

FIGURES = ["path_3d.png", "positions.png", "attitude.png", "distance.png",
           "load_angles.png", "tension.png"]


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
        out.append((np.asarray(c[row], float), float(r[row]) if r is not None else 0.0))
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


def plot_path(tr, obs, title, out, rho_obs=None):
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    p, pl, pr = tr["p_uav"], tr["p_load"], tr["p_ref"]
    n = p.shape[1]
    for i in range(n):
        ax.plot(p[:, i, 0], p[:, i, 1], p[:, i, 2], lw=1.5, label=uav_name(i, n))
    ax.plot(pl[:, 0], pl[:, 1], pl[:, 2], lw=1.5, color="k", label="load")
    ax.plot(pr[:, 0], pr[:, 1], pr[:, 2], ls="--", lw=1, color="0.5", label="reference (leader)")
    ax.scatter(*p[0].T, marker="o", color="g", s=20, label="start")
    ax.scatter(*p[-1].T, marker="s", color="b", s=20, label="end")
    for k, (c, r) in enumerate(obs):
        lab = "obstacle" if k == 0 else None
        if r > 0:
            u, v = np.mgrid[0:2 * np.pi:24j, 0:np.pi:12j]
            ax.plot_wireframe(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v),
                              c[2] + r * np.cos(v), color="r", lw=0.5, alpha=0.6)
            ax.scatter(*c, color="r", marker="x", s=40, label=lab)
        else:
            ax.scatter(*c, color="r", marker="*", s=120, label=(lab and "obstacle (point)"))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_positions(tr, delta, title, out):
    t, p, pr = tr["t"], tr["p_uav"], tr["p_ref"]
    n = p.shape[1]
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True,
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
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_attitude(tr, title, out):
    t = tr["t"]
    e, ec = np.degrees(tr["euler"]), np.degrees(tr["euler_cmd"])
    n = e.shape[1]
    fig, axes = plt.subplots(3, n, figsize=(5 * n, 8), sharex=True, squeeze=False)
    names = ["roll φ", "pitch θ", "yaw ψ"]
    for i in range(n):
        for a in range(3):
            ax = axes[a, i]
            ax.plot(t, e[:, i, a], lw=1.2, label="actual")
            ax.plot(t, ec[:, i, a], lw=1, ls="--", label="command")
            _min_span(ax, np.r_[e[:, i, a], ec[:, i, a]], 1.0)
            ax.set_ylabel("%s (deg)" % names[a])
            ax.grid(alpha=0.3)
        axes[0, i].set_title(uav_name(i, n))
        axes[0, i].legend(fontsize=8)
        axes[-1, i].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_distance(tr, delta, title, out, uav_radius=None):
    t, p = tr["t"], tr["p_uav"]
    fig, ax = plt.subplots(figsize=(9, 4.5))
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
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_load_angles(tr, title, out, t_lift):
    t, p, pl = tr["t"], tr["p_uav"], tr["p_load"]
    n = p.shape[1]
    beta = np.degrees(geometry.cable_angles(p, pl))
    sigma = np.degrees(geometry.swing_angle(p, pl))
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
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
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_tension(tr, title, out, t_lift):
    fig, ax = plt.subplots(figsize=(9, 4))
    t = tr["t"]
    if "tension" in tr:
        T = tr["tension"]
        for i in range(T.shape[1]):
            ax.plot(tr["t"], T[:, i], lw=1.2, label="cable %d" % (i + 1))
    _mark_liftoff(ax, t, t_lift)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cable tension (N)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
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
        ur = res.param_raw("metrics.uav_radius")
        ur = float(ur[row]) if ur is not None else None
        name = res.spec_name or os.path.basename(path)
        title = "%s, run %d (%s)" % (name, run, res.status[row])
        os.makedirs(outdir, exist_ok=True)
        t_lift = lift_off(tr)
        plot_path(tr, obs, title, os.path.join(outdir, FIGURES[0]))
        plot_positions(tr, delta, title, os.path.join(outdir, FIGURES[1]))
        plot_attitude(tr, title, os.path.join(outdir, FIGURES[2]))
        plot_distance(tr, delta, title, os.path.join(outdir, FIGURES[3]), ur)
        plot_load_angles(tr, title, os.path.join(outdir, FIGURES[4]), t_lift)
        plot_tension(tr, title, os.path.join(outdir, FIGURES[5]), t_lift)
        return [os.path.join(outdir, f) for f in FIGURES]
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
