#!/usr/bin/env python3
"""An animation of one run of a slung results file, as MP4 (ffmpeg) or GIF (Pillow).

    animate_run.py FILE.h5 -o run.mp4|run.gif [--run I] [--fps F] [--speed S]

Two 3-D views of the kept trajectory: the whole flight (reference, paths so
far, each obstacle as a sphere of its radius inside its translucent APF
influence sphere, radius + rho_obs), and a close-up that follows the team:
each UAV drawn with its attitude (its two arms and thrust axis rotated by
its Euler angles, ZYX; not to scale), each cable solid while taut (tension >
0) and dotted while slack, the load, the obstacles. A time stamp on every
frame; progress on stderr. One frame every S/F seconds of the run (default
F = 20 frames per second at S = 4 times real time), from its first sample
to its last: frames = floor((t_end - t_0) F / S + 1e-9) + 1. FILE and --run
as for plot_run.py. Exit 2 on bad input (no such file, run without
trajectory, an output that is neither .mp4 nor .gif, no ffmpeg for .mp4).
"""
import argparse
import os
import shutil
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slung_analysis.interp import ensure_scientific_python  # noqa: E402

ensure_scientific_python()

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.animation as manimation  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import plot_run  # noqa: E402
from slung_analysis.results import InputFileError, Results  # noqa: E402

OBSTACLE_COLOR = "tab:red"  # nothing else in the frames is red (the tests count its pixels)
FIGSIZE, DPI = (10, 5.2), 100  # 1000 x 520 pixels: even, as libx264's yuv420p needs


def frame_times(t, fps, speed):
    """The run's times of the frames: every speed/fps seconds from t[0] to t[-1]."""
    n = int(np.floor((t[-1] - t[0]) * fps / speed + 1e-9)) + 1
    return t[0] + np.arange(n) * speed / fps


def rotation(euler):
    """(N, 3, 3) body-to-world rotations of Euler angles (N, 3) = roll φ, pitch θ, yaw ψ,
    Z-Y-X (MODEL.md §1.1)."""
    ph, th, ps = euler[:, 0], euler[:, 1], euler[:, 2]
    c, s = np.cos, np.sin
    r = np.empty((len(euler), 3, 3))
    r[:, 0] = np.stack([c(ps) * c(th), c(ps) * s(th) * s(ph) - s(ps) * c(ph), c(ps) * s(th) * c(ph) + s(ps) * s(ph)], -1)
    r[:, 1] = np.stack([s(ps) * c(th), s(ps) * s(th) * s(ph) + c(ps) * c(ph), s(ps) * s(th) * c(ph) - c(ps) * s(ph)], -1)
    r[:, 2] = np.stack([-s(th), c(th) * s(ph), c(th) * c(ph)], -1)
    return r


def _sphere_mesh(c, r, n=20):
    u, v = np.mgrid[0:2 * np.pi:complex(0, 2 * n), 0:np.pi:complex(0, n)]
    return c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v)


def draw_obstacles(ax, obs, rho_obs):
    """Each obstacle as a sphere of its radius (a point obstacle as a star) inside its
    translucent influence sphere of radius + rho_obs."""
    for c, r in obs:
        if rho_obs:
            ax.plot_surface(*_sphere_mesh(c, r + rho_obs), color=OBSTACLE_COLOR, alpha=0.15, linewidth=0)
        if r > 0:
            ax.plot_surface(*_sphere_mesh(c, r), color=OBSTACLE_COLOR, alpha=0.9, linewidth=0)
        else:
            ax.scatter(*c, color=OBSTACLE_COLOR, marker="*", s=120, depthshade=False)


class Scene:
    """The artists of both views, updated frame by frame."""

    def __init__(self, tr, obs, rho_obs, title, half_width):
        self.tr, self.obs = tr, obs
        self.t = tr["t"]
        p, pl, pr = tr["p_uav"], tr["p_load"], tr["p_ref"]
        self.n = p.shape[1]
        self.taut = tr["tension"] > 0 if "tension" in tr else np.ones(p.shape[:2], bool)
        self.euler = tr["euler"] if "euler" in tr else np.zeros(p.shape)
        self.half = half_width
        self.arm = 0.18 * half_width  # drawn arm length: a UAV is visible at the close-up's scale
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        self.colors = [colors[i % len(colors)] for i in range(self.n)]
        self.fig = plt.figure(figsize=FIGSIZE)
        self.fig.suptitle(title, fontsize=10, y=0.985)
        self.whole = self.fig.add_subplot(1, 2, 1, projection="3d")
        self.near = self.fig.add_subplot(1, 2, 2, projection="3d")
        pts = np.vstack([p.reshape(-1, 3), pl, pr] + [np.array([c - r - (rho_obs or 0), c + r + (rho_obs or 0)])
                                                      for c, r in obs])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        draw_obstacles(self.whole, obs, rho_obs)
        self.rho_obs = rho_obs
        self.near_obs = []  # the close-up's obstacles, drawn anew each frame, cut at its box
        for ax in (self.whole, self.near):
            ax.set_xlabel("x (m)", fontsize=8)
            ax.set_ylabel("y (m)", fontsize=8)
            ax.set_zlabel("z (m)", fontsize=8)
            ax.tick_params(labelsize=8)
        self.whole.set_xlim(lo[0], hi[0])
        self.whole.set_ylim(lo[1], hi[1])
        self.whole.set_zlim(lo[2], hi[2])
        self.whole.set_box_aspect(np.maximum(hi - lo, 1e-3) / np.maximum(hi - lo, 1e-3).max())
        self.near.set_box_aspect((1, 1, 1))
        self.whole.plot(pr[:, 0], pr[:, 1], pr[:, 2], ls="--", lw=0.8, color="0.5", label="reference")
        self.whole.set_title("whole flight", fontsize=9)
        self.near.set_title("close-up (UAV arms not to scale)", fontsize=9)
        self.trail = [self.whole.plot([], [], [], lw=1.2, color=self.colors[i], label=plot_run.uav_name(i, self.n))[0]
                      for i in range(self.n)]
        self.trail_load = self.whole.plot([], [], [], lw=1.2, color="k", label="load")[0]
        self.team = self.whole.plot([], [], [], "o", ms=3, color="0.2")[0]
        self.arms = [[self.near.plot([], [], [], lw=2.2, color=self.colors[i])[0] for _ in range(2)]
                     for i in range(self.n)]
        self.axis = [self.near.plot([], [], [], lw=1.0, color="0.3")[0] for _ in range(self.n)]
        self.cables = [self.near.plot([], [], [], lw=1.2, color="0.15")[0] for _ in range(self.n)]
        self.load = self.near.plot([], [], [], "o", ms=7, color="k")[0]
        self.near_trail = self.near.plot([], [], [], lw=0.8, color="k", alpha=0.5)[0]
        self.whole.plot([], [], [], color="0.15", lw=1.2, label="cable taut")
        self.whole.plot([], [], [], color="0.15", lw=1.2, ls=":", label="cable slack")
        if obs:
            self.whole.plot([], [], [], color=OBSTACLE_COLOR, lw=6, alpha=0.4,
                            label="obstacle, influence radius %.1f m" % rho_obs if rho_obs else "obstacle")
        self.whole.legend(loc="upper left", fontsize=8, framealpha=0.8)
        self.stamp = self.fig.text(0.5, 0.915, "", ha="center", fontsize=10, family="monospace")
        self.fig.subplots_adjust(left=0.0, right=0.97, bottom=0.04, top=0.86, wspace=0.05)

    def update(self, time):
        j = int(np.clip(np.searchsorted(self.t, time, side="right") - 1, 0, len(self.t) - 1))
        p, pl = self.tr["p_uav"], self.tr["p_load"]
        for i in range(self.n):
            self.trail[i].set_data_3d(p[:j + 1, i, 0], p[:j + 1, i, 1], p[:j + 1, i, 2])
        self.trail_load.set_data_3d(pl[:j + 1, 0], pl[:j + 1, 1], pl[:j + 1, 2])
        self.team.set_data_3d(np.r_[p[j, :, 0], pl[j, 0]], np.r_[p[j, :, 1], pl[j, 1]], np.r_[p[j, :, 2], pl[j, 2]])
        rot = rotation(self.euler[j])
        for i in range(self.n):
            c = p[j, i]
            for k, body in enumerate((np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))):
                a = rot[i] @ body * self.arm
                self.arms[i][k].set_data_3d([c[0] - a[0], c[0] + a[0]], [c[1] - a[1], c[1] + a[1]],
                                            [c[2] - a[2], c[2] + a[2]])
            z = rot[i] @ np.array([0, 0, 1.0]) * 0.6 * self.arm
            self.axis[i].set_data_3d([c[0], c[0] + z[0]], [c[1], c[1] + z[1]], [c[2], c[2] + z[2]])
            self.cables[i].set_data_3d([c[0], pl[j, 0]], [c[1], pl[j, 1]], [c[2], pl[j, 2]])
            self.cables[i].set_linestyle("-" if self.taut[j, i] else ":")
        self.load.set_data_3d([pl[j, 0]], [pl[j, 1]], [pl[j, 2]])
        mid = np.vstack([p[j], pl[j][None]]).mean(axis=0)
        lo, hi = mid - self.half, mid + self.half
        trail = pl[max(0, j - 200):j + 1].copy()  # the load's recent path, inside the box only
        trail[np.any((trail < lo) | (trail > hi), axis=1)] = np.nan
        self.near_trail.set_data_3d(trail[:, 0], trail[:, 1], trail[:, 2])
        self.near.set_xlim(lo[0], hi[0])
        self.near.set_ylim(lo[1], hi[1])
        self.near.set_zlim(lo[2], hi[2])
        # matplotlib does not clip 3-D surfaces at the axes: the sphere's points are clamped
        # to the box instead (what lies outside it is flattened onto its faces)
        for a in self.near_obs:
            a.remove()
        self.near_obs = []
        inside = []
        for k, (c, r) in enumerate(self.obs):
            if np.all(c + max(r, 0.05) >= lo) and np.all(c - max(r, 0.05) <= hi):
                if r > 0:
                    x, y, z = (np.clip(v, lo[m], hi[m]) for m, v in enumerate(_sphere_mesh(c, r, 14)))
                    self.near_obs.append(self.near.plot_surface(x, y, z, color=OBSTACLE_COLOR, alpha=0.9,
                                                                linewidth=0))
                else:
                    self.near_obs.append(self.near.scatter(*c, color=OBSTACLE_COLOR, marker="*", s=160,
                                                           depthshade=False))
            if self.rho_obs and np.any(np.linalg.norm(p[j] - c, axis=-1) - r <= self.rho_obs):
                inside.append(k + 1)
        slack = [i + 1 for i in range(self.n) if not self.taut[j, i]]
        self.stamp.set_text("t = %6.2f s   %s%s" % (
            self.t[j], "cables %s slack" % ",".join(map(str, slack)) if slack else "all cables taut",
            "   in the influence region of obstacle %s" % ",".join(map(str, inside)) if inside else ""))


def progress(i, n):
    """A bar redrawn in place on a terminal; elsewhere (a log) a line at every tenth."""
    width, k = 30, i + 1
    tty = sys.stderr.isatty()
    if not tty and k != n and k * 10 // n == (k - 1) * 10 // n:
        return
    done = width * k // max(n, 1)
    sys.stderr.write("%sanimate: [%s%s] %d/%d frames%s" % ("\r" if tty else "", "#" * done, "." * (width - done), k, n,
                                                       "\n" if k == n or not tty else ""))
    sys.stderr.flush()


def writer_for(out, fps):
    ext = os.path.splitext(out)[1].lower()
    if ext == ".gif":
        return manimation.PillowWriter(fps=fps)
    if ext == ".mp4":
        if not shutil.which(matplotlib.rcParams["animation.ffmpeg_path"]):
            raise InputFileError("%s: an .mp4 needs ffmpeg (Debian: apt-get install ffmpeg; it is in "
                                 "deps/apt.txt), or write a .gif" % out)
        return manimation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    raise InputFileError("-o %s: the animation is written as .mp4 (ffmpeg) or .gif (Pillow)" % out)


def animate_run(path, out, run=None, fps=20.0, speed=4.0, quiet=False):
    """Writes the animation; returns the number of frames."""
    if not (fps > 0 and speed > 0):
        raise InputFileError("--fps and --speed must be > 0 (got %g, %g)" % (fps, speed))
    writer = writer_for(out, fps)
    res = Results(path)
    try:
        run, row = plot_run.choose_run(res, path, run)
        tr = res.trajectory(run)
        missing = [k for k in ("t", "p_uav", "p_load") if k not in tr]
        if missing:
            raise InputFileError("trajectory of run %d lacks %s" % (run, ", ".join(missing)))
        obs = plot_run.obstacles(res, row)
        rho = res.param_raw("control.apf.rho_obs")
        rho_obs = float(rho[row]) if rho is not None and np.isfinite(rho[row]) else None
        name = res.spec_name or os.path.basename(path)
        title = "%s, run %d (%s)" % (name, run, res.status[row])
        cable = res.param_raw("plant.load.cable_length")
        cable = float(np.nanmax(cable[row])) if cable is not None else 1.0
        half = max(1.5, 1.6 * cable)
    finally:
        res.close()
    times = frame_times(tr["t"], fps, speed)
    scene = Scene(tr, obs, rho_obs, title, half)
    anim = manimation.FuncAnimation(scene.fig, scene.update, frames=times, blit=False,
                                    cache_frame_data=False, repeat=False)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    anim.save(out, writer=writer, dpi=DPI, progress_callback=None if quiet else progress)
    plt.close(scene.fig)
    return len(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file", help="results file (.h5) from `slung sim`, `slung run` or `slung replay`")
    ap.add_argument("-o", "--out", required=True, help="output file: .mp4 (ffmpeg) or .gif (Pillow)")
    ap.add_argument("--run", type=int, default=None, help="run index, as for plot_run.py")
    ap.add_argument("--fps", type=float, default=20.0, help="frames per second of the video (default 20)")
    ap.add_argument("--speed", type=float, default=4.0, help="run seconds per video second (default 4)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    if not os.path.isfile(a.file):
        sys.stderr.write("animate_run: error: no such file: %s\n" % a.file)
        return 2
    try:
        n = animate_run(a.file, a.out, a.run, a.fps, a.speed, a.quiet)
    except InputFileError as e:
        sys.stderr.write("animate_run: error: %s\n" % e)
        return 2
    print("%s (%d frames)" % (a.out, n))
    return 0


if __name__ == "__main__":
    sys.exit(main())
