#!/usr/bin/env python3
"""Robustness, gain-map, sensitivity and UUB report of a slung sweep file.

    report.py FILE.h5 -o DIR [--metric NAME] [--axes P1,P2] [--top K] [--no-figures]

Writes DIR/report.html (self-contained: figures embedded as base64 PNG),
DIR/report.md (links the PNGs next to it), DIR/*.png and DIR/summary.json
(every number shown, for tests and scripts). Sections that do not apply to
the file are listed with a one-line reason. Exit 2 on bad input.
--no-figures draws no figure (the same numbers and prose, pages without
images): for scripts and tests that read only summary.json.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from slung_analysis.interp import ensure_scientific_python  # noqa: E402

ensure_scientific_python()

# numpy's warnings are silenced only where a NaN is expected
# (slung_analysis.columns.nan_expected), not for the whole process.
from slung_analysis import columns, stats, text  # noqa: E402
from slung_analysis.results import InputFileError, Results  # noqa: E402
# tests reach the binning through this module
from slung_analysis.stats import N_BINS, bins_for  # noqa: E402,F401


def gain_map_figure(vx, vy, metric, ok, names, metric_label, done=None, vz=None, better="low",
                    hold=None):
    """(figure, summary entry) of the gain map of `metric` over vx × vy
    (one panel per value of vz); see stats.gain_cells and figures.gain_map."""
    from slung_analysis import figures
    cells = stats.gain_cells(vx, vy, metric, ok, done, vz=vz, hold=hold)
    return figures.gain_map(cells, names, metric_label, better), cells.info()


class Report:
    """Runs each section: its numbers (stats), figures (figures) and prose
    (text), in the order of the page; collects summary.json on the way."""

    def __init__(self, res, outdir, metric=None, axes=None, top=10, draw=True):
        self.res, self.outdir, self.top, self.draw = res, outdir, top, draw
        self.metric_arg, self.axes_arg = metric, axes
        self.sections = []
        self.data = stats.load(res)
        self.roles = self.data.roles
        self.summary = stats.head_summary(self.data)

    def section(self, key, title):
        s = text.Section(key, title)
        self.sections.append(s)
        return s

    def savefig(self, name, plot, *args):
        """Saves figures.<plot>(*args) as `name`: `name`, or the list of names
        where the figure is several (name, name_2.png, ...). Without drawing
        neither it nor matplotlib runs (most of a report's time) and `name`
        is returned, so the prose is the same."""
        if not self.draw:
            return name
        from slung_analysis import figures
        names = figures.save(getattr(figures, plot)(*args), os.path.join(self.outdir, name))
        self.summary["figures"] += names
        return names[0] if len(names) == 1 else names

    def _numbers(self, s, numbers):
        """The section's numbers with their summary entries added, or None
        with the section marked skipped."""
        if isinstance(numbers, stats.Skip):
            s.skip(text.skip_reason(numbers))
            return None
        self.summary.update(numbers.summary)
        return numbers

    # ------------------------------------------------------------ sections
    def overview(self):
        s = self.section("overview", "Overview")
        text.overview(s, self._numbers(s, stats.overview(self.data)))

    def tuning(self):
        t = stats.tuning(self.data)
        if t is None:  # not a `slung tune` file: no section at all
            return
        s = self.section("tuning", "Tuning")
        self._numbers(s, t)
        figs = {"tune_progress": self.savefig("tune_progress.png", "tune_progress", t),
                "tune_candidates": self.savefig("tune_candidates.png", "tune_candidates", t)}
        text.tuning(s, t, figs)

    def status_counts(self):
        s = self.section("status", "Status counts")
        st = self._numbers(s, stats.status(self.data))
        text.status(s, st, self.savefig("status_counts.png", "status_counts", st), self.top)

    def failure_rates(self):
        s = self.section("failures", "Failure rate against each swept parameter")
        fr = self._numbers(s, stats.failure_rates(self.data))
        if fr:
            fig = self.savefig("failure_rate.png", "failure_rate", fr, self.data.plabel) if fr.kinds else None
            text.failure_rates(s, fr, fig)

    def distributions(self):
        s = self.section("distributions", "Distributions of the main metrics against each swept parameter")
        dists = stats.distributions(self.data)
        if isinstance(dists, stats.Skip):
            self._numbers(s, dists)
            return
        text.distributions_intro(s)
        for k, ds in enumerate(dists.params):
            fig = self.savefig("dist_%02d.png" % k, "distribution", ds, self.roles, self.data.plabel)
            text.distribution(s, ds, self.roles, fig, self.data.plabel)
        self._numbers(s, dists)

    def gain_map(self):
        s = self.section("gain_map", "Gain map")
        gm = self._numbers(s, stats.gain_map(self.data, self.metric_arg, self.axes_arg))
        if gm:
            fig = self.savefig("gain_map.png", "gain_map", gm.cells, [self.data.plabel(a) for a in gm.axes],
                               "%s (%s)" % (gm.label, gm.unit) if gm.unit else gm.label, gm.better)
            text.gain_map(s, gm, fig)

    def uub(self):
        s = self.section("uub", "UUB bound against measurement")
        u = self._numbers(s, stats.uub(self.data))
        if u:
            text.uub(s, u, self.savefig("uub.png", "uub", u) if u.plot else None, self.top)

    def best_runs(self):
        s = self.section("best", "Best runs")
        b = self._numbers(s, stats.best_runs(self.data, self.metric_arg, self.top))
        if b:
            text.best_runs(s, b, self.roles)

    def obstacle(self):
        s = self.section("obstacle", "Clearance against obstacle position")
        ob = self._numbers(s, stats.obstacle(self.data))
        if ob:
            fig = self.savefig("obstacle_clearance.png", "obstacle_clearance", ob, self.data.plabel)
            text.obstacle(s, ob, fig, stats.n_failed_at_top(self.data, ob))

    def spearman(self):
        s = self.section("spearman", "Spearman rank correlation (random designs)")
        sp = self._numbers(s, stats.spearman(self.data))
        if sp:
            text.spearman(s, sp, self.savefig("spearman.png", "spearman", sp))

    def sobol(self):
        s = self.section("sobol", "Sobol sensitivity indices (Saltelli design)")
        sb = self._numbers(s, stats.sobol(self.data))
        if sb:
            fig_failure = (self.savefig("sobol_failure.png", "sobol_failure", sb)
                           if sb.summary["sobol_failure"]["n_failed"] else None)
            text.sobol(s, sb, self.savefig("sobol.png", "sobol", sb, self.roles), fig_failure)

    def morris(self):
        s = self.section("morris", "Morris screening (elementary effects)")
        mo = self._numbers(s, stats.morris(self.data))
        if mo:
            text.morris(s, mo, self.savefig("morris.png", "morris", mo, self.roles))

    def where_it_fails(self):
        """Runs last (it reads the failure indices of the sections before it) but
        stands after the failure rates on the page."""
        s = self.section("boundary", "Where it fails")
        bd = self._numbers(s, stats.boundary(self.data, self.summary))
        if bd:
            fig = self.savefig("boundary.png", "boundary", bd) if bd.outer else None
            text.boundary(s, bd, fig)
        keys = [x.key for x in self.sections]
        self.sections.insert(keys.index("failures") + 1 if "failures" in keys else 0, self.sections.pop())

    # ------------------------------------------------------------- render
    def build(self):
        os.makedirs(self.outdir, exist_ok=True)
        for step in (self.overview, self.tuning, self.status_counts, self.failure_rates, self.distributions,
                     self.gain_map, self.uub, self.best_runs, self.obstacle, self.spearman,
                     self.sobol, self.morris, self.where_it_fails):
            step()
        for s in self.sections:
            if s.skipped:
                self.summary["skipped"][s.key] = s.skipped
        self.summary["sections"] = [s.key for s in self.sections]
        self.summary["figures_drawn"] = self.draw
        if not self.draw:  # the pages link no PNG that was not written
            for s in self.sections:
                s.blocks = [b for b in s.blocks if b[0] != "fig"]
        with open(os.path.join(self.outdir, "summary.json"), "w") as f:
            json.dump(self.summary, f, indent=1, default=stats.pyval)
        with open(os.path.join(self.outdir, "report.md"), "w") as f:
            f.write(text.markdown(self.title(), self.sections))
        with open(os.path.join(self.outdir, "report.html"), "w") as f:
            f.write(text.html_page(self.title(), self.sections, self.outdir))
        return self.summary

    def title(self):
        return "slung report: %s" % (self.res.spec_name or os.path.basename(self.res.path))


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
    ap.add_argument("--no-figures", action="store_true",
                    help="draw no figure: the same numbers (summary.json) and text, without images")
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
        rep = Report(res, a.out, a.metric, axes, a.top, draw=not a.no_figures)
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
