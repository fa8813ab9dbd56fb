"""The HTML report printed to PDF by headless Chromium (deps/apt.txt), measured with poppler's
pdfinfo and pdftohtml -xml (poppler-utils): every figure is on a page, inside the margins and
printed at its own width (the PNG's pixels over its dpi, at most 7 in: its fonts print at
>= 8 pt, test_figures_print), no text below 8 pt, no word outside the page's text box (a
table wraps, or prints as several, rather than being cut) and no page dark. On Letter (Chromium's default) and A4."""
import json
import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_report import ANALYSIS, run_report  # noqa: E402
from test_report_layout import chromium  # noqa: E402

sys.path.insert(0, ANALYSIS)

MARGIN = 36.0  # pt: the report's @page margin, 0.5 in
PAPERS = {"letter": (612.0, 792.0), "A4": (595.3, 841.9)}


def poppler(name):
    path = shutil.which(name)
    if not path:
        pytest.fail("no %s: install poppler-utils (it is in deps/apt.txt)" % name)
    return path


def print_pdf(html_text, paper, tmp_path, tag):
    """The page printed to PDF; A4 through an @page rule (Chromium's command line has no paper size)."""
    if paper != "letter":
        html_text = html_text.replace("</head>", "<style>@page{size:%s}</style></head>" % paper, 1)
    page = tmp_path / ("%s_%s.html" % (tag, paper))
    page.write_text(html_text)
    pdf = tmp_path / ("%s_%s.pdf" % (tag, paper))
    args = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--no-pdf-header-footer",
            "--print-to-pdf-no-header", "--print-to-pdf=%s" % pdf, page.as_uri()]
    p = subprocess.run(args, capture_output=True, text=True, timeout=300, env=dict(os.environ, HOME=str(tmp_path)))
    assert pdf.exists() and pdf.stat().st_size > 0, "no PDF from %s (rc %d): %s" % (args[0], p.returncode,
                                                                                 p.stderr[-2000:])
    return pdf


def measure(pdf, tmp_path):
    """Pages (size in pt), and per page its images and words (boxes in pt) and font sizes."""
    info = subprocess.run([poppler("pdfinfo"), str(pdf)], capture_output=True, text=True, check=True).stdout
    n_pages = int(re.search(r"^Pages:\s+(\d+)", info, re.M).group(1))
    w, h = map(float, re.search(r"^Page size:\s+([\d.]+) x ([\d.]+) pts", info, re.M).groups())
    out = tmp_path / (pdf.stem + "_xml")
    out.mkdir()
    subprocess.run([poppler("pdftohtml"), "-xml", "-q", "-zoom", "1", str(pdf), str(out / "p")], check=True,
                   capture_output=True)
    root = ET.parse(out / "p.xml").getroot()
    sizes = {f.get("id"): float(f.get("size")) for f in root.iter("fontspec")}
    box = lambda e: tuple(float(e.get(k)) for k in ("left", "top", "width", "height"))
    pages = [{"images": [box(i) for i in pg.iter("image")],
              "words": [(box(t), "".join(t.itertext())) for t in pg.iter("text")],
              "fonts": [sizes[t.get("font")] for t in pg.iter("text") if "".join(t.itertext()).strip()]}
             for pg in root.iter("page")]
    assert len(pages) == n_pages
    return {"size": (w, h), "pages": pages, "dir": out}


def dark_pages(pdf, tmp_path):
    """Pages whose mean grey level (0 black, 255 white) is below 200, at 20 dpi."""
    from PIL import Image
    subprocess.run([poppler("pdftoppm"), "-r", "20", "-gray", "-png", str(pdf), str(tmp_path / "dark")], check=True)
    out = []
    for f in sorted(tmp_path.glob("dark*.png")):
        with Image.open(f) as im:
            px = list(im.convert("L").getdata())
            if sum(px) / len(px) < 200:
                out.append((f.name, sum(px) / len(px)))
    return out


def problems(m, paper):
    """What does not print readably: the page box, words and images outside it, small fonts."""
    W, H = m["size"]
    out = []
    if abs(W - PAPERS[paper][0]) > 1 or abs(H - PAPERS[paper][1]) > 1:
        out.append("page %.0f x %.0f pt is not %s" % (W, H, paper))
    lo_x, hi_x, hi_y = MARGIN - 1, W - MARGIN + 1, H - MARGIN + 1
    for k, pg in enumerate(m["pages"], 1):
        for (x, y, w, h), word in pg["words"]:
            if x < lo_x or x + w > hi_x or y + h > hi_y:
                out.append("page %d: %r at %.0f..%.0f pt, %.0f pt down: outside the margins" % (k, word, x, x + w, y + h))
        for x, y, w, h in pg["images"]:
            if x < lo_x or x + w > hi_x or y < MARGIN - 1 or y + h > hi_y:
                out.append("page %d: image at (%.0f, %.0f) %.0f x %.0f pt: outside the margins" % (k, x, y, w, h))
        small = sorted(set(s for s in pg["fonts"] if s < 8))
        if small:
            out.append("page %d: text at %s pt" % (k, small))
    return out[:20]


def png_inches(path):
    from PIL import Image
    with Image.open(path) as im:
        return im.size[0] / im.info["dpi"][0], im.size[1] / im.info["dpi"][1]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The report of a synthetic random design that was tuned: the tuning figures print too,
    and its best-runs table needs its headers wrapped anywhere on A4."""
    from slung_analysis import synthetic
    root = tmp_path_factory.mktemp("print")
    synthetic.write_results(str(root / "tuned.h5"), "random", seed=4)
    synthetic.add_tune(str(root / "tuned.h5"))
    return root / "report", run_report(root / "tuned.h5", root / "report")


@pytest.mark.parametrize("paper", sorted(PAPERS))
def test_report_prints_every_figure_at_its_own_size_inside_the_page(report, paper, tmp_path):
    out, summary = report
    pdf = print_pdf((out / "report.html").read_text(), paper, tmp_path, "report")
    m = measure(pdf, tmp_path)
    found = problems(m, paper) + ["dark page: %s" % (d,) for d in dark_pages(pdf, tmp_path)]
    assert not found, "\n".join(found)
    # every figure, in the report's order, printed at its own width (7 in = 504 pt), so its fonts
    # keep their points; none split or scaled to fit
    images = [im for pg in m["pages"] for im in pg["images"]]
    own = [png_inches(out / f) for f in summary["figures"]]
    assert len(images) == len(own) >= 12 and "tune_candidates.png" in summary["figures"], summary["figures"]
    for name, (x, y, w, h), (wi, hi) in zip(summary["figures"], images, own):
        assert abs(w - 72 * wi) < 2 and abs(h - 72 * hi) < 2, (name, w, h, wi, hi)
    # no fewer pages than the figures' heights need, no more than a page each beside the text's
    content = m["size"][1] - 2 * MARGIN
    assert math.ceil(sum(h for *_, h in images) / content) <= len(m["pages"]) <= len(images) + len(summary["sections"])
    # the tables' numbers print whole: each main metric's median, as the overview table shows it
    from slung_analysis.stats import fmt
    words = " ".join(word for pg in m["pages"] for _, word in pg["words"]).split()
    for role, q in summary["quantiles"].items():
        assert fmt(q["median"]) in words, (role, fmt(q["median"]))


def missing(m, values):
    """The values not printed whole (as a word of their own) on any page."""
    words = set(" ".join(w for pg in m["pages"] for _, w in pg["words"]).split())
    return [v for v in values if v not in words]


def wide_table(n_cols, n_rows):
    """A Section with a table of n_cols columns of numbers, and its numbers."""
    from slung_analysis import text
    s = text.Section("wide", "A wide table")
    header = ["run"] + ["metric_%02d" % k for k in range(n_cols - 2)] + ["_".join(["a_very_long_column_name"] * 3)]
    rows = [[r] + ["%.6f" % (1234.5 + r + k) for k in range(n_cols - 1)] for r in range(n_rows)]
    s.table(header, rows)
    return s, [v for row in rows for v in row[1:]]


def test_a_table_wider_than_the_page_prints_as_several(tmp_path):
    """40 columns of numbers cannot print side by side on 7.5 in: in print they are several
    tables of a few columns each, led by the run column, every number whole, no word off the
    page (on screen the table scrolls in its box: test_report_layout)."""
    from slung_analysis import text
    s, values = wide_table(40, 5)
    page = text.html_page("wide", [s], str(tmp_path))
    assert "print-only" in page
    m = measure(print_pdf(page, "letter", tmp_path, "wide"), tmp_path)
    found = problems(m, "letter")
    assert not found, "\n".join(found)
    assert missing(m, values) == []
    words = " ".join(w for pg in m["pages"] for _, w in pg["words"]).split()
    assert words.count("run") >= 4  # a table per few columns, each with its run column


def without_print_rules(page):
    bare = re.sub(r"@page\{[^}]*\}|@media print\{.*\}(?=</style>)", "", page, flags=re.S)
    assert bare != page
    return bare


def test_the_check_sees_a_report_printed_without_its_print_rules(report, tmp_path):
    """Without @media print and @page (the screen style only) figures print at the page's width,
    not their own, and a wide table is cut at the page's edge: the checks above say so."""
    out, summary = report
    from slung_analysis import text
    s, values = wide_table(40, 5)
    m = measure(print_pdf(without_print_rules(text.html_page("w", [s], str(tmp_path))), "letter", tmp_path,
                          "bare_wide"), tmp_path)
    assert missing(m, values)
    m = measure(print_pdf(without_print_rules((out / "report.html").read_text()), "letter", tmp_path, "bare"),
                tmp_path)
    images = [im for pg in m["pages"] for im in pg["images"]]
    assert any(abs(w - 72 * png_inches(out / f)[0]) >= 2 for f, (_, _, w, _) in zip(summary["figures"], images))
