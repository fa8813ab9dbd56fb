"""analysis/plot_run.py: the paper's figures for one run, and the load angles
of MODEL.md §8 checked against constructions with known angles."""
import os
import subprocess
import sys

import numpy as np
import pytest

SRC = os.environ.get("SLUNG_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
ANALYSIS = os.path.join(SRC, "analysis")
PY = os.environ.get("SLUNG_PYTHON", sys.executable)
BIN = os.environ.get("SLUNG_BINARY")
sys.path.insert(0, ANALYSIS)

FIGURES = ["path_3d.png", "positions.png", "attitude.png", "distance.png", "load_angles.png",
           "tension.png", "clearance.png"]


def test_load_angles_of_known_configurations():
    from slung_analysis import geometry
    # two UAVs 1 m apart, cables of 1 m: the hanging load makes β = 30° (sin β = 0.5)
    p = np.array([[[0.0, 0, 5], [1.0, 0, 5]]] * 4)
    h = np.sqrt(0.75)
    # rotate the load about the UAV axis (x) by 0, 20, 45, 90 degrees
    th = np.radians([0.0, 20.0, 45.0, 90.0])
    load = np.column_stack([np.full(4, 0.5), h * np.sin(th), 5 - h * np.cos(th)])
    beta = np.degrees(geometry.cable_angles(p, load))
    alpha = np.degrees(geometry.out_of_plane_angle(p, load))
    sigma = np.degrees(geometry.swing_angle(p, load))
    np.testing.assert_allclose(alpha, [0, 20, 45, 90], atol=1e-9)
    np.testing.assert_allclose(sigma, [0, 20, 45, 90], atol=1e-9)
    # the cable angle to the vertical: cos β = cos 30° cos θ
    np.testing.assert_allclose(beta[:, 0], np.degrees(np.arccos(np.cos(np.radians(30)) * np.cos(th))), atol=1e-9)
    np.testing.assert_allclose(beta[:, 0], beta[:, 1], atol=1e-12)
    np.testing.assert_allclose(beta[0], [30, 30], atol=1e-9)
    # undefined angles are 0: load at the UAVs' mean point; stacked UAVs
    q = np.array([[[0.0, 0, 5], [0.0, 0, 6]]])
    assert geometry.out_of_plane_angle(q, np.array([[1.0, 0, 3]]))[0] == 0.0
    assert geometry.swing_angle(p[:1], np.array([[0.5, 0, 5]]))[0] == 0.0
    d = geometry.pair_distances(np.array([[[0.0, 0, 0], [3.0, 4, 0], [0, 0, 1]]]))
    assert d[(0, 1)][0] == pytest.approx(5.0) and d[(1, 2)][0] == pytest.approx(np.sqrt(26))


def check_figures(out):
    for f in FIGURES:
        path = os.path.join(out, f)
        assert os.path.getsize(path) > 10000, f
        with open(path, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def plot(h5, out, *extra):
    return subprocess.run([PY, os.path.join(ANALYSIS, "plot_run.py"), str(h5), "-o", str(out)] + list(extra),
                          capture_output=True, text=True, timeout=300)


def test_synthetic_sim_file_all_figures(tmp_path):
    from slung_analysis import synthetic
    h5 = tmp_path / "sim.h5"
    synthetic.write_results(str(h5), "sim")
    p = plot(h5, tmp_path / "figs")
    assert p.returncode == 0, p.stderr
    check_figures(tmp_path / "figs")


def drawn_figures(monkeypatch, h5, out, run=None):
    """Runs plot_run in this process and records, for every figure as it is saved: its file
    name, title texts, the smallest visible font (pt, at the figure's own size) and the axes
    whose tick labels show but whose label names no unit "(...)"."""
    import re
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.figure
    import matplotlib.text
    import plot_run
    seen = {}
    save = matplotlib.figure.Figure.savefig

    def spy(fig, path, *a, **kw):
        fig.canvas.draw()
        texts = [t for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text().strip()]
        no_unit = []
        for ax in fig.axes:
            for name in ("xaxis", "yaxis", "zaxis"):
                axis = getattr(ax, name, None)
                if axis is None:
                    continue
                shown = [t for t in axis.get_ticklabels() if t.get_visible() and t.get_text().strip()]
                if shown and not re.search(r"\([^()]*[A-Za-z°][^()]*\)\s*$", axis.get_label_text()):
                    no_unit.append((ax.get_title(), name, axis.get_label_text()))
        titles = [ax.get_title() for ax in fig.axes] + ([fig._suptitle.get_text()] if fig._suptitle else [])
        seen[os.path.basename(str(path))] = {"min_pt": min(t.get_fontsize() for t in texts), "no_unit": no_unit,
                                             "titles": " | ".join(titles), "width_in": fig.get_size_inches()[0]}
        return save(fig, path, *a, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    plot_run.plot_run(str(h5), str(out), run)
    return seen


def test_every_figure_readable_with_units_and_the_papers_number(tmp_path, monkeypatch):
    from slung_analysis import synthetic
    h5 = tmp_path / "sim.h5"
    synthetic.write_results(str(h5), "sim")
    seen = drawn_figures(monkeypatch, h5, tmp_path / "figs")
    assert sorted(seen) == sorted(FIGURES)
    for name, f in seen.items():
        # >= 8 pt at a paper's text width: the figure is no wider than that, its fonts no smaller
        assert f["min_pt"] >= 8 and f["width_in"] <= 7.0, (name, f["min_pt"], f["width_in"])
        assert f["no_unit"] == [], (name, f["no_unit"])
    # the synthetic run has an obstacle: the figures of the paper's obstacle scenario
    for name, number in (("path_3d.png", 13), ("positions.png", 10), ("attitude.png", 12),
                         ("distance.png", 11), ("load_angles.png", 14)):
        assert "Fig. %d," % number in seen[name]["titles"], (name, seen[name]["titles"])
    assert "Fig." not in seen["clearance.png"]["titles"] and "Fig." not in seen["tension.png"]["titles"]


def test_clearance_figure_draws_the_metrics_clearance(tmp_path):
    """clearances() is MODEL.md §5's clearance: on a real run its minima over the samples are the file's
    metrics to a millimetre (the metrics' minima lie between samples, never above them)."""
    if not BIN:
        pytest.skip("SLUNG_BINARY is not set (ctest sets it)")
    import h5py
    import plot_run
    sc = tmp_path / "near.json"
    sc.write_text('{"obstacles": [{"center": [8.2, 7.4, 9.0], "radius": 0.3}], "integration": {"t_end": 14}}')
    p = subprocess.run([BIN, "sim", str(sc), "-o", str(tmp_path / "run.h5")], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    with h5py.File(tmp_path / "run.h5", "r") as f:
        tr = {k: v[()] for k, v in f["trajectories/0"].items()}
        m = {k: float(f["metrics"][k][0]) for k in ("clearance_min_uav", "clearance_min_load", "clearance_min_cable")}
        radii = {k: float(f["params/metrics.%s_radius" % k][0]) for k in ("uav", "load", "cable")}
    cl = plot_run.clearances(tr, [(np.array([8.2, 7.4, 9.0]), 0.3)], radii)
    for kind in ("uav", "load", "cable"):
        got = min(np.min(d) for k, _, d in cl.values() if k == kind)
        # The metric is the minimum over the whole flight (MODEL.md §8), the figure's over the 10 ms
        # samples: never below the metric (to 1e-6 m), and within a millimetre of it.
        assert m["clearance_min_" + kind] <= got + 1e-6, kind
        assert got - m["clearance_min_" + kind] < 1e-3, kind


def test_sweep_run_without_trajectory_lists_the_ones_with(tmp_path):
    from slung_analysis import synthetic
    h5 = tmp_path / "grid.h5"
    synthetic.write_results(str(h5), "grid", trajectory_runs=(2, 5))
    p = plot(h5, tmp_path / "a", "--run", "3")
    assert p.returncode == 2 and "runs with trajectories: 2, 5" in p.stderr, p.stderr
    p = plot(h5, tmp_path / "b")  # a sweep file needs --run when run 0 kept nothing
    assert p.returncode == 2 and "--run" in p.stderr
    p = plot(h5, tmp_path / "c", "--run", "5")
    assert p.returncode == 0, p.stderr
    check_figures(tmp_path / "c")


def test_real_sim_file_all_figures(tmp_path):
    if not BIN:
        pytest.skip("SLUNG_BINARY is not set (ctest sets it)")
    sc = tmp_path / "obstacle.json"
    sc.write_text('{"obstacles": [{"center": [8.2, 7.4, 9.0]}]}')
    p = subprocess.run([BIN, "sim", str(sc), "-o", str(tmp_path / "run.h5")], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    p = subprocess.run([BIN, "plot", str(tmp_path / "run.h5"), "-o", str(tmp_path / "figs")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    check_figures(tmp_path / "figs")
    # the load angles plotted are the simulator's own, computed independently
    import h5py
    from slung_analysis import geometry
    with h5py.File(tmp_path / "run.h5", "r") as f:
        g = f["trajectories/0"]
        if "beta" in g:
            np.testing.assert_allclose(geometry.cable_angles(g["p_uav"][()], g["p_load"][()]),
                                       g["beta"][()], atol=1e-9)
        if "alpha" in g:
            np.testing.assert_allclose(geometry.out_of_plane_angle(g["p_uav"][()], g["p_load"][()]),
                                       g["alpha"][()], atol=1e-9)


def test_replay_then_plot_with_the_run_number_and_without(tmp_path):
    """`slung replay FILE --run 2 -o r.h5` records which run of which file it is; `slung plot r.h5`
    takes --run 2 (the number the user knows) or no --run, and refuses another number by name."""
    if not BIN:
        pytest.skip("SLUNG_BINARY is not set (ctest sets it)")
    import json
    spec = {"name": "replay_plot", "seed": 3,
            "base": {"reference": {"kind": "min_jerk", "start": [0, 0, 0], "goal": [3, 3, 3], "duration": 4},
                     "obstacles": [{"center": [1.8, 1.4, 1.9], "radius": 0.2}],
                     "integration": {"t_end": 5, "abs_tol": 1e-4, "rel_tol": 1e-4}},
            "grid": {"plant.load.mass": [0.1, 0.2, 0.3]},
            "output": {"file": str(tmp_path / "sweep.h5"), "trajectories": {"runs": "none"}}}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    run = lambda *a: subprocess.run([BIN] + [str(x) for x in a], capture_output=True, text=True, timeout=300)
    p = run("run", tmp_path / "spec.json", "-j", "1", "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    p = run("replay", tmp_path / "sweep.h5", "--run", 2, "-o", tmp_path / "replay2.h5")
    assert p.returncode == 0, p.stdout + p.stderr
    import h5py
    with h5py.File(tmp_path / "replay2.h5", "r") as f:
        assert f.attrs["replay_of"] == str(tmp_path / "sweep.h5") and int(f.attrs["replay_run"]) == 2
        assert list(f["run"][()]) == [2] and "2" in f["trajectories"]
    p = run("info", tmp_path / "replay2.h5")
    assert p.returncode == 0 and "replay of run 2 of %s" % (tmp_path / "sweep.h5") in p.stdout, p.stdout
    for extra, out in ((["--run", 2], "with"), ([], "without")):
        p = run("plot", tmp_path / "replay2.h5", "-o", tmp_path / out, *extra)
        assert p.returncode == 0, (extra, p.stdout + p.stderr)
        check_figures(tmp_path / out)
    p = run("plot", tmp_path / "replay2.h5", "-o", tmp_path / "bad", "--run", 0)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "replay of run 2 of %s" % (tmp_path / "sweep.h5") in p.stderr and "--run 2" in p.stderr, p.stderr
    # the sweep itself kept no trajectory of run 2: plot says so and names replay
    p = run("plot", tmp_path / "sweep.h5", "-o", tmp_path / "none", "--run", 2)
    assert p.returncode == 2 and "slung replay" in p.stderr, p.stderr
