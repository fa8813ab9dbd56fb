"""A smoke sweep as a CI gate: the spec's `expect` list (`slung run` exits 3
when one is not met, naming it; `slung check` gives the same verdict from the
finished file, also after kill + resume), `slung compare` against a baseline
(identical, changed, refused), the JUnit XML of all three, and bad
expectations refused with exit 2 before any run."""
import copy
import json
import os
import re
import signal
import subprocess
import time
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

SLUNG = os.environ.get("SLUNG_BINARY")
SOURCE = os.environ.get("SLUNG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))

# 12 short runs across the load-mass cliff: some collide, so status counts move with the gains.
BASE_SPEC = {
    "name": "py_gate",
    "base": {"reference": {"kind": "min_jerk", "start": [0, 0, 0], "goal": [3, 3, 3], "duration": 5},
             "obstacles": [{"center": [1.8, 1.4, 1.9], "radius": 0}],
             "integration": {"t_end": 6, "abs_tol": 1e-4, "rel_tol": 1e-4, "dt_out": 0.02},
             "control": {"nngdac": {"k": 8}}},
    "grid": {"plant.load.mass": [0.2, 0.35, 0.4, 0.44, 0.48, 0.52]},
    "random": {"samples": 2, "method": "lhs", "seed": 3, "vary": {"plant.inertia_scale": {"uniform": [0.9, 1.1]}}},
}


def slung(*args):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    return subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=600)


def spec_with(tmp_path, expect, name="spec.json", **base):
    s = copy.deepcopy(BASE_SPEC)
    if expect is not None:
        s["expect"] = expect
    for k, v in base.items():
        s["base"]["control"]["nngdac"][k] = v
    p = tmp_path / name
    p.write_text(json.dumps(s))
    return p


def column(path, name, ok_only=False, mass_max=None):
    with h5py.File(path, "r") as f:
        v = f["metrics"][name][:]
        keep = np.ones(len(v), bool)
        if ok_only:
            keep &= f["status"][:] == 0
        if mass_max is not None:
            keep &= f["params"]["plant.load.mass"][:] <= mass_max
        return v[keep]


def table(stdout):
    """The expectation rows of the table: (result, expectation name)."""
    rows = re.finditer(r"^  (pass|FAIL) +(\S+)  (.{20}) +(\d+)  (.+)$", stdout, re.M)
    return [(m.group(1), m.group(5)) for m in rows]


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    d = tmp_path_factory.mktemp("gate")
    spec = spec_with(d, None)
    out = d / "base.h5"
    p = slung("run", spec, "-o", out, "-j", 2, "--quiet")
    assert p.returncode == 0, p.stderr
    return out


def test_statistics_match_numpy(baseline, tmp_path):
    """The values printed are numpy's (type 7 quantile) on the file's columns."""
    ok = column(baseline, "tracking_rms", ok_only=True)
    light = column(baseline, "tension_max", mass_max=0.35)
    expect = [{"metric": "tracking_rms", "statistic": "quantile", "q": 0.9, "max": 1e9, "runs": "ok"},
              {"metric": "tracking_rms", "statistic": "mean", "max": 1e9, "runs": "ok"},
              {"metric": "tension_max", "statistic": "max", "max": 1e9, "where": {"plant.load.mass": {"max": 0.35}}},
              {"metric": "tracking_rms", "statistic": "cvar", "alpha": 0.5, "max": 1e9, "runs": "ok"}]
    p = slung("check", baseline, "--spec", spec_with(tmp_path, expect))
    assert p.returncode == 0, p.stdout + p.stderr
    values = [float(v) for v in re.findall(r"^  pass +(\S+)", p.stdout, re.M)]
    tail = np.sort(ok)[::-1]
    m = 0.5 * len(ok)
    cvar = (tail[:int(m)].sum() + (m - int(m)) * (tail[int(m)] if int(m) < len(ok) else 0)) / m
    assert values == pytest.approx([np.quantile(ok, 0.9), ok.mean(), light.max(), cvar], rel=1e-5)
    assert len(light) == 4


def test_expectations_met_exit_0_and_one_just_past_exits_3_naming_it(baseline, tmp_path):
    worst = float(column(baseline, "tracking_settled_max", ok_only=True).max())
    met = [{"metric": "tracking_settled_max", "statistic": "max", "max": worst, "runs": "ok"},
           {"metric": "failure_rate", "max": 0.6}]
    p = slung("run", spec_with(tmp_path, met, "met.json"), "-o", tmp_path / "met.h5", "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    assert table(p.stdout) == [("pass", "max of tracking_settled_max (ok runs)"), ("pass", "failure_rate")]
    assert "all 2 expectations met" in p.stdout

    past = copy.deepcopy(met)
    past[0]["max"] = float(np.nextafter(worst, -np.inf))  # the bound is inclusive: one ulp below fails
    past[0]["name"] = "worst settled tracking"
    p = slung("run", spec_with(tmp_path, past, "past.json"), "-o", tmp_path / "past.h5", "--quiet")
    assert p.returncode == 3, p.stdout + p.stderr
    assert table(p.stdout) == [("FAIL", "worst settled tracking"), ("pass", "failure_rate")]
    assert "1 of 2 expectations NOT met" in p.stdout


def test_a_nan_metric_does_not_pass(baseline, tmp_path):
    # A collided run keeps the metrics up to the collision; a run's NaN is a metric it does not define
    # (here the UUB bound, whose conditions fail): NaN is never within a bound.
    with h5py.File(baseline, "r") as f:
        failed = int((f["status"][:] != 0).sum())
        nan = int(np.isnan(f["uub"]["B_s"][:]).sum())
    assert failed > 0 and nan > 0, "no failed run and no NaN: the test proves nothing"
    expect = [{"metric": "uub.B_s", "statistic": "max", "max": 1e9},
              {"metric": "uub.B_s", "statistic": "quantile", "q": 0, "min": -1e9, "runs": "ok"}]
    p = slung("check", baseline, "--spec", spec_with(tmp_path, expect))
    assert p.returncode == 3, p.stdout
    assert table(p.stdout) == [("FAIL", "max of uub.B_s"), ("FAIL", "quantile(q=0) of uub.B_s (ok runs)")]
    assert "have no value (NaN" in p.stdout and re.search(r"^  FAIL +nan", p.stdout, re.M), p.stdout
    p = slung("check", baseline, "--spec", spec_with(tmp_path, [{"metric": "failure_rate", "max": 0}], "f.json"))
    assert p.returncode == 3 and table(p.stdout) == [("FAIL", "failure_rate")]
    empty = [{"metric": "tracking_rms", "statistic": "mean", "max": 1e9, "where": {"plant.load.mass": {"min": 5}}}]
    p = slung("check", baseline, "--spec", spec_with(tmp_path, empty, "e.json"))
    assert p.returncode == 3 and "no run is selected" in p.stdout, p.stdout


def test_a_confidence_passes_on_enough_runs_and_says_how_many_on_too_few(baseline, tmp_path):
    """`confidence` bounds the one-sided Clopper-Pearson upper limit: 0 failures pass max 0.3 at 95% from
    ln(0.05)/ln(0.7) = 8.4 runs on, so the light runs (too few) fail saying 9 are needed, and the whole
    sweep's k failures fail with the count scipy gives at the observed rate."""
    from scipy.stats import beta
    with h5py.File(baseline, "r") as f:
        failed = f["status"][:] != 0
        mass = f["params"]["plant.load.mass"][:]
    light = mass <= 0.35
    k, n = int(failed.sum()), len(failed)
    assert light.sum() == 4 and not failed[light].any(), "the light runs are not 4 ok runs"
    assert 0 < k and k / n < 0.6, "no failure in the sweep (the k > 0 case proves nothing), or too many"
    where = {"plant.load.mass": {"max": 0.35}}
    # 4 ok runs: upper limit 1 - 0.05^(1/4) = 0.527
    expect = [{"metric": "failure_rate", "max": 0.6, "confidence": 0.95, "where": where},
              {"metric": "failure_rate", "max": 0.3, "confidence": 0.95, "where": where, "name": "light"},
              {"metric": "failure_rate", "max": 0.6, "confidence": 0.95}]
    p = slung("check", baseline, "--spec", spec_with(tmp_path, expect))
    upper = beta.ppf(0.95, k + 1, n - k)
    rate = k / n
    need = next(m for m in range(n, 100000) if beta.ppf(0.95, rate * m + 1, m - rate * m) <= 0.6)
    verdict = [("pass", "failure_rate (upper 95% limit) where plant.load.mass <= 0.35"), ("FAIL", "light"),
               ("pass" if upper <= 0.6 else "FAIL", "failure_rate (upper 95% limit)")]
    assert table(p.stdout) == verdict, p.stdout
    assert p.returncode == 3, p.stdout
    assert "0 of 4 runs failed (rate 0): the upper 95% confidence limit 0.527129 is not <= 0.3" in p.stdout, p.stdout
    assert "it needs at least 9 runs" in p.stdout, p.stdout
    if upper > 0.6:
        assert "it needs at least %d runs" % need in p.stdout, p.stdout
    else:  # the whole sweep passes: its rate and interval are printed
        assert "%d of %d runs failed: rate, 95%% interval" % (k, n) in p.stdout, p.stdout
    assert re.search(r"^  pass +0\.527129 ", p.stdout, re.M), p.stdout  # the value is the limit


def test_info_and_the_run_summary_give_the_failure_rate_with_its_interval(baseline, tmp_path):
    """Two-sided 95% Clopper-Pearson, as scipy's beta quantiles give it."""
    from scipy.stats import beta
    with h5py.File(baseline, "r") as f:
        k, n = int((f["status"][:] != 0).sum()), len(f["status"])
    lo = 0.0 if k == 0 else beta.ppf(0.025, k, n - k + 1)
    hi = 1.0 if k == n else beta.ppf(0.975, k + 1, n - k)
    p = slung("info", baseline)
    assert p.returncode == 0, p.stderr
    want = "failure rate (status not ok): %d of %d = %.6g [%.6g, %.6g]" % (k, n, k / n, lo, hi)
    assert want in p.stdout, p.stdout
    s = copy.deepcopy(BASE_SPEC)
    s["grid"] = {"plant.load.mass": [0.2]}  # 2 ok runs
    spec = tmp_path / "two.json"
    spec.write_text(json.dumps(s))
    p = slung("run", spec, "-o", tmp_path / "two.h5")
    assert p.returncode == 0, p.stderr
    assert "failure rate (status not ok): 0 of 2 = 0 [0, %.6g]" % (1 - 0.025 ** 0.5) in p.stderr, p.stderr

def test_check_gives_the_verdict_of_run(tmp_path):
    for bound, rc in ((1e9, 0), (1e-9, 3)):
        expect = [{"metric": "tension_max", "statistic": "quantile", "q": 0.5, "max": bound},
                  {"metric": "failure_rate", "max": 1}]
        spec = spec_with(tmp_path, expect, "s%d.json" % rc)
        out = tmp_path / ("o%d.h5" % rc)
        ran = slung("run", spec, "-o", out, "--quiet", "--junit", tmp_path / "run.xml")
        checked = slung("check", out, "--junit", tmp_path / "check.xml")  # the stored spec's expectations
        assert ran.returncode == checked.returncode == rc, ran.stdout + ran.stderr + checked.stdout + checked.stderr
        assert table(ran.stdout) == table(checked.stdout) and len(table(ran.stdout)) == 2
        strip = lambda x: re.sub(r'timestamp="[^"]*"', "", x)
        assert strip((tmp_path / "run.xml").read_text()) == strip((tmp_path / "check.xml").read_text())


def test_shards_skip_the_check_and_the_merged_file_gives_the_verdict(tmp_path):
    expect = [{"metric": "tension_max", "statistic": "max", "max": 1e-9}, {"metric": "failure_rate", "max": 1}]
    spec = spec_with(tmp_path, expect)
    whole = slung("run", spec, "-o", tmp_path / "whole.h5", "--quiet")
    assert whole.returncode == 3
    for k in (1, 2):
        p = slung("run", spec, "--shard", "%d/2" % k, "-o", tmp_path / ("s%d.h5" % k), "--quiet")
        assert p.returncode == 0 and "not checked on a shard" in p.stderr, p.stdout + p.stderr
    assert slung("merge", tmp_path / "s1.h5", tmp_path / "s2.h5", "-o", tmp_path / "m.h5").returncode == 0
    merged = slung("check", tmp_path / "m.h5")
    assert merged.returncode == 3 and table(merged.stdout) == table(whole.stdout)


def junit_cases(path):
    """Parses a JUnit report and checks the schema's shape; returns {name: failure message or None}."""
    root = ET.parse(path).getroot()
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert len(suites) == 1
    s = suites[0]
    for a in ("name", "tests", "failures", "errors", "skipped", "time", "timestamp"):
        assert a in s.attrib, a
    cases = {}
    for c in s:
        assert c.tag == "testcase", c.tag
        assert c.get("name") and c.get("classname") and float(c.get("time")) >= 0
        children = list(c)
        assert all(x.tag in ("failure", "system-out") for x in children)
        f = c.find("failure")
        assert f is None or f.get("message")
        cases[c.get("name")] = None if f is None else f.get("message")
    assert int(s.get("tests")) == len(cases) == int(root.get("tests"))
    assert int(s.get("failures")) == sum(m is not None for m in cases.values()) == int(root.get("failures"))
    assert int(s.get("errors")) == 0
    return cases


def test_junit_lists_each_expectation_escaped(baseline, tmp_path):
    expect = [{"metric": "tension_max", "statistic": "max", "max": 1e9, "name": "tension <max> & \"rating\""},
              {"metric": "failure_rate", "max": 0, "note": "no run may fail"},
              {"metric": "tracking_rms", "statistic": "min", "min": 0, "runs": "ok"}]
    xml = tmp_path / "r.xml"
    p = slung("check", baseline, "--spec", spec_with(tmp_path, expect), "--junit", xml)
    assert p.returncode == 3
    cases = junit_cases(xml)
    assert list(cases) == ["tension <max> & \"rating\"", "failure_rate", "min of tracking_rms (ok runs)"]
    assert cases["tension <max> & \"rating\""] is None and cases["min of tracking_rms (ok runs)"] is None
    assert "failure_rate" in cases["failure_rate"]
    assert "no run may fail" in ET.parse(xml).getroot().find("testsuite/testcase/failure").text


def test_compare_with_itself_is_identical(baseline, tmp_path):
    xml, md = tmp_path / "c.xml", tmp_path / "c.md"
    p = slung("compare", baseline, baseline, "--junit", xml, "--markdown", md)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "identical" in p.stdout and "status changes: none" in p.stdout
    cases = junit_cases(xml)
    assert "status" in cases and "tracking_rms" in cases and "wall_seconds" not in cases
    assert all(m is None for m in cases.values())
    assert "**identical**" in md.read_text()


def test_compare_of_other_gains_reports_changes_and_exits_3(baseline, tmp_path):
    spec = spec_with(tmp_path, None, k=20)
    new = tmp_path / "k20.h5"
    assert slung("run", spec, "-o", new, "--quiet").returncode == 0
    xml, md = tmp_path / "c.xml", tmp_path / "c.md"
    p = slung("compare", new, baseline, "--rtol", 1e-6, "--junit", xml, "--markdown", md)
    assert p.returncode == 3, p.stdout + p.stderr
    assert "same varied parameters" in p.stdout  # the spec hash differs, the runs are the same
    assert re.search(r"^  ok -> flipped +[1-9]", p.stdout, re.M), p.stdout
    assert re.search(r"^tracking_settled_max +\S+ +\d+ ", p.stdout, re.M), p.stdout  # a key metric
    assert "BEYOND tolerance" in p.stdout
    cases = junit_cases(xml)
    assert cases["status"] and "ok -> flipped" in cases["status"]
    assert cases["tracking_rms"] and "beyond tolerance" in cases["tracking_rms"]
    text = md.read_text()
    assert "| ok -> flipped |" in text and "| `tracking_settled_max` |" in text
    # --metrics narrows it; a huge tolerance passes the metrics but not the status change
    p = slung("compare", new, baseline, "--metrics", "tracking_rms", "--rtol", 1e9, "--atol", 1e9)
    assert p.returncode == 3 and "1 of 1 metrics changed, 0 beyond tolerance" in p.stdout, p.stdout


KEY_METRICS = ["tracking_settled_max", "swing_max_settled", "distance_min", "clearance_min_uav",
               "clearance_min_load", "clearance_min_cable", "tension_max", "effort"]


def table_rows(stdout):
    """(title, [(metric, max rel, runs beyond)]) of each metric table compare printed, in order."""
    tables = []
    for line in stdout.splitlines():
        w = line.split()
        if "max |abs|" in line:
            tables.append((line.split("  ")[0].strip(), []))
        elif tables and len(w) >= 5 and re.fullmatch(r"\d+", w[2]) and re.fullmatch(r"\d+", w[4]):
            tables[-1][1].append((w[0], float(w[3]), int(w[11])))
    return tables


def test_compare_key_metrics_first_then_a_count_or_all(baseline, tmp_path):
    new = tmp_path / "k10.h5"
    assert slung("run", spec_with(tmp_path, None, k=10), "-o", new, "--quiet").returncode == 0
    # a huge tolerance: only a value that became or stopped being NaN (a collision time) is beyond it
    p = slung("compare", new, baseline, "--rtol", 1e9, "--atol", 1e9)
    tables = table_rows(p.stdout)
    assert tables[0][0] == "key metric" and [r[0] for r in tables[0][1]] == KEY_METRICS, p.stdout
    assert [t for t, _ in tables[1:]] in ([], ["other metric beyond tolerance (largest rel first)"]), p.stdout
    shown_beyond = tables[1][1] if len(tables) > 1 else []
    assert all(b > 0 for _, _, b in shown_beyond), p.stdout
    n_total, n_changed = (int(re.search(r"^(\d+) of (\d+) metrics changed", p.stdout, re.M).group(k)) for k in (2, 1))
    m = re.search(r"^(?:(\d+) more beyond tolerance, )?(\d+) other metric\(s\) changed within tolerance, (\d+) "
                  r"unchanged \(--all lists every metric\)$", p.stdout, re.M)
    assert m and int(m.group(2)) > 10, p.stdout  # beyond tolerance past the ten shown: counted ("N more beyond")
    hidden = int(m.group(1) or 0)
    assert hidden == 0 or len(shown_beyond) == 10, p.stdout
    assert len(KEY_METRICS) + len(shown_beyond) + hidden + int(m.group(2)) + int(m.group(3)) == n_total
    p_all = slung("compare", new, baseline, "--rtol", 1e9, "--atol", 1e9, "--all")
    tables = table_rows(p_all.stdout)
    assert [t for t, _ in tables] == ["key metric", "other metric (largest rel first)"], p_all.stdout
    assert [r[0] for r in tables[0][1]] == KEY_METRICS
    rel = [r[1] for r in tables[1][1]]
    assert len(tables[0][1]) + len(rel) == n_total and rel == sorted(rel, reverse=True) and rel[0] > rel[-1]
    assert sum(r > 0 for r in rel) + sum(r[1] > 0 for r in tables[0][1]) <= n_changed
    assert p_all.returncode == p.returncode and "--all lists" not in p_all.stdout
    # tight tolerance: the ten largest other changes beyond it follow the key metrics, the rest counted
    p = slung("compare", new, baseline, "--rtol", 1e-6)
    tables = table_rows(p.stdout)
    assert [t for t, _ in tables] == ["key metric", "other metric beyond tolerance (largest rel first)"], p.stdout
    assert len(tables[1][1]) == 10 and all(b > 0 for _, _, b in tables[1][1])
    assert [r[0] for r in tables[1][1]] == [r[0] for r in table_rows(p_all.stdout)[1][1][:10]]
    m = re.search(r"^(\d+) more beyond tolerance, (\d+) other metric\(s\) changed within tolerance, (\d+) unchanged "
                  r"\(--all lists every metric\)$", p.stdout, re.M)
    assert m and len(KEY_METRICS) + 10 + sum(int(x) for x in m.groups()) == n_total, p.stdout


def test_compare_metrics_comma_list_equals_repeated(baseline, tmp_path):
    new = tmp_path / "k12.h5"
    assert slung("run", spec_with(tmp_path, None, k=12), "-o", new, "--quiet").returncode == 0
    names = ["tracking_rms", "effort", "uub.B_s"]
    comma = slung("compare", new, baseline, "--metrics", ",".join(names), "--markdown", tmp_path / "a.md")
    repeated = slung("compare", new, baseline, *[x for n in names for x in ("--metrics", n)],
                     "--markdown", tmp_path / "b.md")
    assert comma.returncode == repeated.returncode == 3, comma.stdout + comma.stderr
    assert comma.stdout.replace("a.md", "b.md") == repeated.stdout.replace("a.md", "b.md")
    assert (tmp_path / "a.md").read_text() == (tmp_path / "b.md").read_text()
    assert [r[0] for r in table_rows(comma.stdout)[0][1]] == names, comma.stdout
    assert re.search(r"^\d of 3 metrics changed", comma.stdout, re.M), comma.stdout
    p = slung("compare", new, baseline, "--metrics", "tracking_rms,effortt")
    assert p.returncode == 2 and "effortt" in p.stderr and "did you mean `effort`" in p.stderr, p.stderr


def test_compare_refuses_other_runs(baseline, tmp_path):
    s = copy.deepcopy(BASE_SPEC)
    s["grid"]["plant.load.mass"] = [0.2, 0.35, 0.4, 0.44, 0.48, 0.5]
    spec = tmp_path / "other.json"
    spec.write_text(json.dumps(s))
    other = tmp_path / "other.h5"
    assert slung("run", spec, "-o", other, "--quiet").returncode == 0
    p = slung("compare", other, baseline)
    assert p.returncode == 2
    assert "cannot compare" in p.stderr and "`plant.load.mass` differs at run 10" in p.stderr, p.stderr
    p = slung("compare", baseline, baseline, "--metrics", "tracking_rmss")
    assert p.returncode == 2 and "did you mean `tracking_rms`" in p.stderr, p.stderr


BAD = [
    ({"metric": "tracking_rmss", "statistic": "max", "max": 1}, "`expect.0.metric`: unknown metric", "tracking_rms"),
    ({"metric": "tracking_rms", "statistic": "quantile", "max": 1}, "`expect.0.q`: missing", "q"),
    ({"metric": "tracking_rms", "statistic": "mean", "min": 2, "max": 1}, "`expect.0.min`", "greater than max"),
    ({"metric": "tracking_rms", "statistic": "mean", "max": 1, "where": {"plant.load.mas": {"max": 0.3}}},
     "`expect.0.where.plant.load.mas`", "plant.load.mass"),
    ({"metric": "tracking_rms", "statistic": "avg", "max": 1}, "`expect.0.statistic`", "unknown statistic"),
    ({"metric": "tracking_rms", "max": 1}, "`expect.0.statistic`: missing", "quantile"),
    ({"metric": "failure_rate", "statistic": "mean", "max": 0}, "`expect.0.statistic`", "no statistic"),
    ({"metric": "tracking_rms", "statistic": "mean"}, "`expect.0`", "`max` and/or `min`"),
    ({"metric": "tracking_rms", "statistic": "cvar", "alpha": 1, "max": 1}, "`expect.0.alpha`", "[0, 1)"),
    ({"metric": "failure_rate", "max": 0.01, "confidence": 1}, "`expect.0.confidence`", "(0, 1)"),
    ({"metric": "failure_rate", "max": 0.01, "confidence": 0}, "`expect.0.confidence`", "(0, 1)"),
    ({"metric": "tracking_rms", "statistic": "mean", "max": 1, "confidence": 0.9}, "`expect.0.confidence`",
     "only `failure_rate`"),
    ({"metric": "failure_rate", "min": 0, "max": 0.5, "confidence": 0.9}, "`expect.0.min`", "give `max` only"),
]


@pytest.mark.parametrize("entry,path,hint", BAD, ids=[b[1] for b in BAD])
def test_bad_expectations_exit_2_before_any_run(tmp_path, entry, path, hint):
    spec = spec_with(tmp_path, [entry])
    out = tmp_path / "never.h5"
    p = slung("run", spec, "-o", out, "--quiet")
    assert p.returncode == 2, p.stdout + p.stderr
    assert str(spec) in p.stderr and path in p.stderr and hint in p.stderr, p.stderr
    assert not out.exists() and not os.path.exists(str(out) + ".ckpt")


def test_an_unwritable_junit_report_is_refused_before_any_run(tmp_path):
    out = tmp_path / "never.h5"
    p = slung("run", spec_with(tmp_path, None), "-o", out, "--junit", "/proc/slung_nope/r.xml", "--quiet")
    assert p.returncode == 2 and "cannot write the JUnit report" in p.stderr, p.stderr
    assert not out.exists()


def test_check_without_expectations_is_bad_input(baseline):
    p = slung("check", baseline)
    assert p.returncode == 2 and "no `expect` list" in p.stderr, p.stderr


def killed_mid_sweep(spec, out, runs):
    """`slung run SPEC -o OUT` SIGKILLed once its checkpoint holds 6 of its `runs` runs."""
    from test_resume_kill import freeze, journal_rows, signal_frozen, wait_rows
    proc = subprocess.Popen([SLUNG, "run", str(spec), "-o", str(out), "-j", "2", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_rows(str(out) + ".ckpt", proc, 6)
    running = freeze(proc)
    signal_frozen(proc, signal.SIGKILL)
    proc.wait()
    assert running, "the sweep ended before it could be killed: the test proved nothing"
    assert 6 <= journal_rows(str(out) + ".ckpt") < runs


def test_killed_and_resumed_sweep_gives_the_same_verdict(tmp_path):
    s = copy.deepcopy(BASE_SPEC)
    s["base"]["integration"]["t_end"] = 8
    s["random"]["samples"] = 40  # 240 runs: rows reach the checkpoint in batches, the kill must land mid-sweep
    s["expect"] = [{"metric": "tracking_rms", "statistic": "quantile", "q": 0.5, "max": 1e9, "runs": "ok"},
                   {"metric": "failure_rate", "max": 0.1},
                   {"metric": "tension_max", "statistic": "mean", "max": 1e9, "where": {"plant.load.mass": {"max": 0.4}}}]
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(s))
    ref = slung("run", spec, "-o", tmp_path / "ref.h5", "-j", 1, "--quiet")
    assert ref.returncode == 3, ref.stdout + ref.stderr  # runs collide past the cliff

    out = tmp_path / "out.h5"
    killed_mid_sweep(spec, out, 240)
    resumed = slung("run", spec, "-o", out, "--resume", "--quiet")
    assert resumed.returncode == 3, resumed.stdout + resumed.stderr
    assert table(resumed.stdout) == table(ref.stdout) and len(table(ref.stdout)) == 3
    values = lambda t: re.findall(r"^  (?:pass|FAIL) +(\S+)", t, re.M)
    assert values(resumed.stdout) == values(ref.stdout)
    again = slung("run", spec, "-o", out, "--resume", "--quiet")  # already complete: the verdict again
    assert again.returncode == 3 and table(again.stdout) == table(ref.stdout)


def test_fail_on_failed_runs_gives_one_verdict_from_run_resume_and_check(tmp_path):
    # The four commands on one file and spec: a fresh run, a killed
    # then resumed run, --resume on the finished file and check all exit 1
    # (runs collide past the cliff; the one expectation is met).
    s = copy.deepcopy(BASE_SPEC)
    s["random"]["samples"] = 20  # 120 runs: the kill lands mid-sweep
    s["fail_on_failed_runs"] = True
    s["expect"] = [{"metric": "failure_rate", "max": 1}]
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(s))
    fresh = slung("run", spec, "-o", tmp_path / "fresh.h5", "-j", 2, "--quiet")
    assert fresh.returncode == 1 and "fail_on_failed_runs" in fresh.stderr, fresh.stdout + fresh.stderr
    with h5py.File(tmp_path / "fresh.h5", "r") as f:
        assert int(f.attrs["n_failed"]) > 0

    out = tmp_path / "out.h5"
    killed_mid_sweep(spec, out, 120)
    resumed = slung("run", spec, "-o", out, "--resume", "--quiet")
    finished = slung("run", spec, "-o", out, "--resume", "--quiet")  # already complete
    assert "already complete" in finished.stderr, finished.stderr
    checked = slung("check", out)
    checked_fresh = slung("check", tmp_path / "fresh.h5", "--spec", spec)
    for p in (resumed, finished, checked, checked_fresh):
        assert p.returncode == fresh.returncode, p.stdout + p.stderr
        assert "fail_on_failed_runs" in p.stderr and table(p.stdout) == table(fresh.stdout), p.stdout + p.stderr
    # Without an `expect` list the verdict is still there: fail_on_failed_runs alone is something to check.
    del s["expect"]
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps(s))
    p = slung("check", out, "--spec", bare)
    assert p.returncode == 1 and "fail_on_failed_runs" in p.stderr, p.stdout + p.stderr


def test_shipped_ci_smoke_meets_its_expectations(tmp_path):
    spec = os.path.join(SOURCE, "sweeps", "ci_smoke.json")
    p = slung("run", spec, "-o", tmp_path / "smoke.h5", "-j", 2, "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    with open(spec) as f:
        assert len(table(p.stdout)) == len(json.load(f)["expect"]) >= 8
