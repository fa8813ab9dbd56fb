"""The HTML report fits 1280 px and 1920 px windows, measured in a real browser
(headless Chromium, deps/apt.txt): the page never scrolls sideways, every figure
is loaded, shown and inside the text column, a wide table scrolls in its own box,
and no table header runs out of its cell. The report is that of a synthetic
random design (every section with a table or a figure but Sobol's)."""
import json
import os
import re
import shutil
import subprocess
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_report import ANALYSIS, run_report  # noqa: E402

sys.path.insert(0, ANALYSIS)

WIDTHS = (1280, 1920)

# Runs after the page has loaded; writes what it measured into the page, which
# --dump-dom prints. Elements inside a horizontally scrolling box may be wider
# than the column: that is what the box is for (the box itself must fit).
PROBE = r"""
<script>
window.addEventListener('load', function () {
  var W = window.innerWidth, de = document.documentElement;
  var body = document.body.getBoundingClientRect();
  var cs = getComputedStyle(document.body);
  var right = body.right - parseFloat(cs.paddingRight) + 0.5;
  function scrolls(e) {
    for (var p = e.parentElement; p && p !== document.body; p = p.parentElement) {
      var o = getComputedStyle(p).overflowX;
      if (o === 'auto' || o === 'scroll') return true;
    }
    return false;
  }
  function name(e) { return e.tagName.toLowerCase() + ':' + (e.alt || e.textContent || '').slice(0, 60); }
  var out = {width: W, scroll_width: de.scrollWidth, column_right: right, figures: [], outside: [],
             headers: []};
  document.querySelectorAll('img').forEach(function (im) {
    var r = im.getBoundingClientRect();
    out.figures.push({alt: im.alt, loaded: im.complete && im.naturalWidth > 0, natural: im.naturalWidth,
                      left: r.left, right: r.right, width: r.width, height: r.height,
                      shown: getComputedStyle(im).visibility === 'visible' && r.width > 0 && r.height > 0});
  });
  document.querySelectorAll('body *').forEach(function (e) {
    if (e.tagName === 'SCRIPT' || scrolls(e)) return;
    var r = e.getBoundingClientRect();
    if (r.width > 0 && (r.right > right || r.left < -0.5)) out.outside.push([name(e), r.left, r.right]);
  });
  document.querySelectorAll('th').forEach(function (th) {
    if (th.scrollWidth > th.clientWidth + 1) out.headers.push([name(th), th.scrollWidth, th.clientWidth]);
  });
  out.n_tables = document.querySelectorAll('table').length;
  out.boxes = [];  // each table's scroll box: its width, and how far its table reaches
  document.querySelectorAll('.scroll').forEach(function (b) {
    out.boxes.push({client: b.clientWidth, scroll: b.scrollWidth, right: b.getBoundingClientRect().right,
                    overflow: getComputedStyle(b).overflowX});
  });
  var pre = document.createElement('pre');
  pre.id = 'layout-probe';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>
"""


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail("no headless browser: install chromium (it is in deps/apt.txt)")


def measure(html_text, width, tmp_path, tag):
    page = tmp_path / ("probe_%s_%d.html" % (tag, width))
    page.write_text(html_text.replace("</body>", PROBE + "</body>"))
    args = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
            "--window-size=%d,2000" % width, "--virtual-time-budget=10000", "--dump-dom", page.as_uri()]
    p = subprocess.run(args, capture_output=True, text=True, timeout=180,
                       env=dict(os.environ, HOME=str(tmp_path)))
    m = re.search(r"<pre id=\"layout-probe\">(.*?)</pre>", p.stdout, re.S)
    assert m, "no measurement from %s (rc %d): %s" % (args[0], p.returncode, p.stderr[-2000:])
    import html
    return json.loads(html.unescape(m.group(1)))


def problems(m):
    out = []
    if m["scroll_width"] > m["width"]:
        out.append("the page scrolls sideways: scrollWidth %d > window %d" % (m["scroll_width"], m["width"]))
    for f in m["figures"]:
        if not (f["loaded"] and f["shown"]):
            out.append("figure not shown: %s" % f)
        elif f["left"] < -0.5 or f["right"] > m["column_right"]:
            out.append("figure %r sticks out of the column (%.0f..%.0f px, column ends at %.0f)"
                       % (f["alt"], f["left"], f["right"], m["column_right"]))
    out += ["outside the column: %s" % (e,) for e in m["outside"][:10]]
    out += ["header runs out of its cell: %s" % (h,) for h in m["headers"][:10]]
    return out


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from slung_analysis import synthetic
    root = tmp_path_factory.mktemp("layout")
    h5 = root / "random.h5"
    synthetic.write_results(str(h5), "random", seed=4)
    s = run_report(h5, root / "report")
    return (root / "report" / "report.html").read_text(), s


@pytest.mark.parametrize("width", WIDTHS)
def test_report_fits_the_window(report, width, tmp_path):
    page, summary = report
    m = measure(page, width, tmp_path, "report")
    assert len(m["figures"]) == len(summary["figures"]) >= 8, (len(m["figures"]), summary["figures"])
    assert m["n_tables"] >= 8
    # the figures are wider than the column at their natural size: they were scaled to it
    assert max(f["natural"] for f in m["figures"]) > 1200
    found = problems(m)
    assert not found, "\n".join(found)


@pytest.mark.parametrize("width", WIDTHS)
def test_a_table_wider_than_the_column_scrolls_in_its_own_box(width, tmp_path):
    """40 columns of numbers cannot fit 1200 px: the table scrolls inside its box, the page does not,
    and a 60-character column name wraps after its underscores."""
    from slung_analysis import text
    s = text.Section("wide", "A wide table")
    s.p("Forty columns.")
    header = ["run"] + ["metric_%02d" % k for k in range(38)] + ["_".join(["a_very_long_column_name"] * 3)]
    s.table(header, [[r] + ["%.6f" % (1234.5 + r + k) for k in range(39)] for r in range(5)])
    m = measure(text.html_page("wide", [s], str(tmp_path)), width, tmp_path, "wide")
    found = problems(m)
    assert not found, "\n".join(found)
    (box,) = m["boxes"]
    assert box["overflow"] == "auto" and box["scroll"] > box["client"] + 1000 and box["right"] <= m["column_right"]


def test_the_probe_sees_a_page_that_does_not_fit(report, tmp_path):
    """The same report without its style sheet (as with the old `img{max-width:100%%}`, which
    browsers drop): its 1500 px figures stick out of a 1280 px window, and the probe says so."""
    page, _ = report
    bare = re.sub(r"<style>.*?</style>", "<style>body{max-width:1200px;margin:auto}</style>", page, flags=re.S)
    found = problems(measure(bare, 1280, tmp_path, "bare"))
    assert any("scrolls sideways" in p for p in found), found
    assert any("sticks out of the column" in p for p in found), found
