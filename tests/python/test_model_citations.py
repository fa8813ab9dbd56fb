"""Every "MODEL.md §N" / "MODEL.md §N.M" cited in the repository (code, schema,
specs, analysis scripts, tests, README, docs) is a numbered heading of
docs/MODEL.md, and no tracked text file points outside the repository to a
sibling `shared` directory, to the tracker or to a brief (the clone must
stand on its own)."""
import os
import re
import subprocess

SOURCE = os.path.abspath(os.environ.get("SLUNG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", "..")))
MODEL = os.path.join(SOURCE, "docs", "MODEL.md")
SCANNED = ["src", "include", "sweeps", "analysis", "python", "examples", "cmake", "bench", "tests", "README.md", "docs"]
# In code MODEL.md is the only document numbered with §, so a bare "§4.2"
# there is a citation of it too.
CODE = ["src", "include", "python", "analysis", "examples", "bench", "tests"]
SKIP_DIRS = {".git", "build", "__pycache__", "node_modules"}

# "MODEL.md §4.1", and every number of a list or range after it:
# "MODEL.md §1–§6", "MODEL.md §4, §10", "MODEL.md §1.2/§1.3", "MODEL.md §8 and §9".
CITATION = re.compile(r"MODEL\.md\s*((?:§\s*\d+(?:\.\d+)*\s*(?:[-–,/]|and|or)?\s*)+)")
SECTION = re.compile(r"§\s*(\d+(?:\.\d+)*)")
# "## 1. Plant", "### 1.1 Quadrotor i", "### 11.4 Cable tensions (Lami)"
HEADING = re.compile(r"^#{1,6}\s+(\d+(?:\.\d+)*)\.?(?:\s|$)")
# Written in pieces so that this file does not match itself.
OUTSIDE = ["../" + "shared", "shared" + "/docs"]
# Words that mean nothing to a reader of a clone: the tracker's entries,
# a brief, design notes kept outside the repository.
OUTSIDE_WORDS = re.compile(r"\b[Ii]ssue(?:s|'s)?" + r"\b|\bthe " + r"brief\b|\bteam " + r"brief\b|\bDESIGN" + r"\.md\b")


def _read_text(path):
    """The file's text, or None when it is binary (NUL bytes) or unreadable."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return None
    if b"\0" in data:
        return None
    return data.decode("utf-8", errors="replace")


def _walk(root):
    if os.path.isfile(root):
        yield root
        return
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d not in SKIP_DIRS and not d.startswith("build"))
        for name in sorted(filenames):
            yield os.path.join(dirpath, name)


def model_headings(text):
    return {m.group(1) for line in text.splitlines() for m in [HEADING.match(line)] if m}


def citations(paths, bare=()):
    """{section: [(relative path, line number), ...]} over the given files and
    directories; under `bare`, every "§N" counts, "MODEL.md" before it or not."""
    found = {}
    for top in paths:
        for path in _walk(os.path.join(SOURCE, top)):
            text = _read_text(path)
            if text is None:
                continue
            for lineno, line in enumerate(text.splitlines(), 1):
                if top in bare:
                    secs = SECTION.findall(line)
                else:
                    secs = [sec for m in CITATION.finditer(line) for sec in SECTION.findall(m.group(1))]
                for sec in secs:
                    found.setdefault(sec, []).append((os.path.relpath(path, SOURCE), lineno))
    return found


def tracked_files():
    """Files git tracks in the source tree (a walk of it when it is not a git checkout)."""
    try:
        cmd = ["git", "-C", SOURCE, "ls-files", "-z", "--cached", "--others", "--exclude-standard"]
        out = subprocess.run(cmd, capture_output=True, check=True, timeout=60).stdout
        return [os.path.join(SOURCE, p) for p in out.decode().split("\0") if p]
    except (OSError, subprocess.CalledProcessError, subprocess.TimeoutExpired):
        return list(_walk(SOURCE))


def test_model_md_has_numbered_headings():
    assert os.path.isfile(MODEL), "docs/MODEL.md is missing"
    with open(MODEL, encoding="utf-8") as f:
        heads = model_headings(f.read())
    # The sections the rest of the repository is built around.
    for sec in ["1", "1.1", "1.2", "1.3", "1.4", "2", "3", "4", "4.1", "4.2", "4.3", "4.4", "5", "6", "7", "8", "9", "10", "11"]:
        assert sec in heads, f"docs/MODEL.md has no heading numbered {sec}"


def test_every_cited_section_is_a_heading():
    with open(MODEL, encoding="utf-8") as f:
        heads = model_headings(f.read())
    cited = citations(SCANNED, bare=CODE)
    assert cited, "found no MODEL.md citations at all: the scan is broken"
    missing = {sec: where for sec, where in cited.items() if sec not in heads}
    lines = []
    for sec in sorted(missing, key=lambda s: [int(x) for x in s.split(".")]):
        where = missing[sec]
        shown = ", ".join(f"{p}:{n}" for p, n in where[:5])
        more = f" (+{len(where) - 5} more)" if len(where) > 5 else ""
        lines.append(f"MODEL.md §{sec} cited at {shown}{more}")
    assert not missing, "citations without a heading in docs/MODEL.md:\n" + "\n".join(lines)


def test_no_tracked_file_points_outside_the_repository():
    bad = []
    for path in tracked_files():
        text = _read_text(path)
        if text is None:
            continue
        for lineno, line in enumerate(text.splitlines(), 1):
            if any(s in line for s in OUTSIDE) or OUTSIDE_WORDS.search(line):
                bad.append(f"{os.path.relpath(path, SOURCE)}:{lineno}: {line.strip()[:120]}")
    assert not bad, "text that points outside the repository:\n" + "\n".join(bad)


def test_citation_parser_reads_every_number_of_a_list_or_range():
    def secs(line):
        return [sec for m in CITATION.finditer(line) for sec in SECTION.findall(m.group(1))]
    assert secs("see MODEL.md §1–§6 and more") == ["1", "6"]
    assert secs("(MODEL.md §4, §10)") == ["4", "10"]
    assert secs("MODEL.md §1.2/§1.3; MODEL.md §8 and §9.") == ["1.2", "1.3", "8", "9"]
    assert secs("MODEL.md §11.4 Lami, §3 of another paper") == ["11.4"]
    assert secs("no citation § 4 here") == []


def test_outside_words():
    for bad in ["as iss" + "ue 4 asks", "the iss" + "ue's layout", "Iss" + "ue: x", "from the " + "brief"]:
        assert OUTSIDE_WORDS.search(bad), bad
    assert not OUTSIDE_WORDS.search("tissue, issuer, reissued")


def test_heading_parser():
    heads = model_headings("# Title\n## 1. Plant\n### 1.1 Quadrotor i\n## 10. Scenarios\n### 11.4 Lami\n#### not 2 numbered\n")
    assert heads == {"1", "1.1", "10", "11.4"}
    assert "2" not in model_headings("Text that mentions\n2. a list item\n")
