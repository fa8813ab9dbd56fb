"""Every PNG the report and `slung plot` write stays readable in print: at most 7 in wide
and 9 in tall at its own size (the PNG's pixels over its dpi), no text below 8 pt at that
size, and every axis that shows numbers ends its label in a unit, "(m)" or "[m]"
("dimensionless", "count" or "index" where it has none); an axis of names (statuses,
parameters) is marked by figures.categorical and needs only a label."""
import os
import re
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_report import ANALYSIS, BIN  # noqa: E402

sys.path.insert(0, ANALYSIS)

MAX_WIDTH, MAX_HEIGHT, MIN_PT = 7.0, 9.0, 8.0
# what the report writes, over the synthetic designs below (dist_NN: one per swept parameter)
REPORT_FIGURES = {"tune_progress.png", "tune_candidates.png", "status_counts.png", "failure_rate.png",
                  "dist_00.png", "gain_map.png", "uub.png", "obstacle_clearance.png", "spearman.png",
                  "sobol.png", "sobol_failure.png", "morris.png", "boundary.png"}
PLOT_FIGURES = {"path_3d.png", "positions.png", "attitude.png", "distance.png", "load_angles.png",
                "tension.png", "clearance.png"}

UNIT_WORDS = {"dimensionless", "count", "index", "1"}
# an SI symbol with an optional prefix and power: m, kg, 1/s, m²/s³, m^2, deg, °, N
SYMBOL = re.compile(r"^(?:[kcmµn]?(?:m|s|g|N|J|W|Hz|Pa|rad)|deg|°|%|1)$")


def unit_of(label):
    """The unit that ends an axis label, or None: "(ok runs)" is not one, "(m)" is."""
    m = re.search(r"[(\[]([^()\[\]]+)[)\]]\s*$", label)
    if not m:
        return None
    u = m.group(1).strip()
    if u in UNIT_WORDS:
        return u
    toks = [re.sub(r"(\^-?\d+|[²³])$", "", t) for t in re.split(r"[/·*\s]+", u) if t]
    return u if toks and all(SYMBOL.match(t) for t in toks) else None


def test_unit_rule():
    assert unit_of("x (m)") == "m" and unit_of("effort (m²/s³)") and unit_of("k (1/s)")
    assert unit_of("a [m/s^2]") and unit_of("roll φ (deg)") and unit_of("runs (count)")
    assert unit_of("quantile of tracking (ok runs) (m)") == "m"
    for bad in ("quantile of tracking (ok runs)", "runs", "candidate (evaluation order)", "x (m) and y"):
        assert unit_of(bad) is None, bad


def inspect(fig):
    """Width, height (in), the texts below MIN_PT and the axes without a unit, as drawn."""
    import matplotlib.text
    from slung_analysis.style import CATEGORIES
    fig.canvas.draw()
    small = [(t.get_text()[:40], t.get_fontsize()) for t in fig.findobj(matplotlib.text.Text)
             if t.get_visible() and t.get_text().strip() and t.get_fontsize() < MIN_PT]
    no_unit = []
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        for name in ("xaxis", "yaxis", "zaxis"):
            axis = getattr(ax, name, None)
            if axis is None or not any(t.get_visible() and t.get_text().strip() for t in axis.get_ticklabels()):
                continue
            label = axis.get_label_text()
            if not (unit_of(label) or (getattr(axis, CATEGORIES, False) and label.strip())):
                no_unit.append((ax.get_title()[:30], name, label))
    w, h = fig.get_size_inches()
    return {"width": w, "height": h, "small": small, "no_unit": no_unit}


@pytest.fixture
def drawn(monkeypatch):
    """Records inspect() of every figure as it is saved, by file name."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.figure
    seen = {}
    save = matplotlib.figure.Figure.savefig

    def spy(fig, path, *a, **kw):
        seen[os.path.basename(str(path))] = inspect(fig)
        return save(fig, path, *a, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", spy)
    return seen


def png_inches(path):
    from PIL import Image
    with Image.open(path) as im:
        dpi = im.info.get("dpi")
        assert dpi and dpi[0] > 0, (path, "no dpi in the PNG")
        return im.size[0] / dpi[0], im.size[1] / dpi[1]


def check(seen, outdir):
    """Each PNG in outdir was inspected and is readable; returns their names."""
    names = sorted(f for f in os.listdir(outdir) if f.endswith(".png"))
    bad = []
    for n in names:
        assert n in seen, (n, "saved without Figure.savefig")
        f = seen[n]
        w, h = png_inches(os.path.join(outdir, n))
        # the PNG's own size is the figure's: its dpi is only the pixel density
        assert abs(w - f["width"]) < 0.02 and abs(h - f["height"]) < 0.02, (n, w, h, f)
        if w > MAX_WIDTH + 1e-3 or h > MAX_HEIGHT + 1e-3 or f["small"] or f["no_unit"]:
            bad.append((n, round(w, 2), round(h, 2), f["small"][:3], f["no_unit"][:3]))
    assert not bad, "\n".join(map(str, bad))
    return set(names)


def test_every_report_figure_prints_readable(tmp_path, drawn):
    import report
    from slung_analysis import synthetic
    written = set()
    for design in ("grid", "grid3", "random", "saltelli", "morris", "boundary1", "boundary2"):
        h5 = str(tmp_path / (design + ".h5"))
        synthetic.write_results(h5, "grid" if design.startswith("boundary") else design, seed=4)
        if design == "grid":
            synthetic.add_tune(h5)
        if design.startswith("boundary"):
            synthetic.add_boundary(h5, int(design[-1]))
        out = tmp_path / design
        assert report.main([h5, "-o", str(out)]) == 0
        written |= check(drawn, out)
        drawn.clear()
    assert REPORT_FIGURES <= written, REPORT_FIGURES - written


def test_every_plot_figure_prints_readable(tmp_path, drawn):
    import plot_run
    from slung_analysis import synthetic
    h5 = tmp_path / "sim.h5"
    synthetic.write_results(str(h5), "sim")
    plot_run.plot_run(str(h5), str(tmp_path / "figs"))
    assert check(drawn, tmp_path / "figs") == PLOT_FIGURES


def test_slung_plot_writes_pngs_of_their_print_size(tmp_path):
    """The PNGs `slung plot` writes carry their size: pixels over dpi are at most 7 in."""
    if not BIN:
        pytest.skip("SLUNG_BINARY is not set (ctest sets it)")
    from slung_analysis import synthetic
    synthetic.write_results(str(tmp_path / "sim.h5"), "sim")
    p = subprocess.run([BIN, "plot", str(tmp_path / "sim.h5"), "-o", str(tmp_path / "figs")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    names = sorted(os.listdir(tmp_path / "figs"))
    assert set(names) == PLOT_FIGURES
    for n in names:
        w, h = png_inches(tmp_path / "figs" / n)
        assert w <= MAX_WIDTH + 1e-3 and h <= MAX_HEIGHT + 1e-3, (n, w, h)


def figures_of(f):
    return f if isinstance(f, list) else [f]


def test_many_panels_become_several_figures_of_a_page_each(tmp_path, drawn):
    """Ten pairs of tuned variables, nine swept parameters, twelve gain-map panels: rows of
    at most two panels, as many figures as they need, each within the page."""
    from slung_analysis import figures
    rng = np.random.default_rng(1)
    names = ["control.nngdac.v%d" % k for k in range(5)]
    t = SimpleNamespace(names=names, x={n: rng.uniform(1, 2, 12) for n in names}, objective=rng.uniform(0, 1, 12),
                        feasible=np.arange(12) % 3 != 0, best=4, attrs={"objective": "tracking_rms"},
                        x_units={n: "1/s" for n in names}, objective_unit="m")
    tune = figures_of(figures.tune_candidates(t))
    rows = [{"bin": "%d" % b, "n": 4, "n_failed": b % 3, "causes": {"diverged": b % 3}} for b in range(6)]
    fr = SimpleNamespace(rates={"p%d" % k: {"bins": rows, "binning": "values"} for k in range(9)},
                         causes=["diverged"])
    fail = figures_of(figures.failure_rate(fr, lambda lab: lab + " (m)"))
    panel = (np.arange(12.0).reshape(4, 3), np.full((4, 3), 2), np.zeros((4, 3), int), np.zeros((4, 3), bool))
    cells = SimpleNamespace(x_labels=["1", "2", "3"], y_labels=["a", "b", "c", "d"], z_labels=list("abcdefghijkl"),
                            panels=[panel] * 12, scale=("linear", 0.0, 11.0), failed_cells=[], uub_cells=[],
                            flat=False)
    gain = figures_of(figures.gain_map(cells, ["k (1/s)", "rho (1/s)", "z (m)"], "tracking (m)"))
    assert len(tune) >= 2 and len(fail) >= 2 and len(gain) >= 2, (len(tune), len(fail), len(gain))
    written = figures.save(tune, str(tmp_path / "tune.png")) + figures.save(fail, str(tmp_path / "fail.png")) + \
        figures.save(gain, str(tmp_path / "gain.png"))
    assert written[:2] == ["tune.png", "tune_2.png"]
    check(drawn, tmp_path)
