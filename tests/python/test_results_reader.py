"""One meaning of failure and one Python reader of a results file: on a file
holding every status (not_run included) `slung check`, `slung info`, the
report and analysis' reader give the same failure rate (status not ok among
the runs done); the Python reader refuses a flipped bit wherever the C++
reader does (the whole-file checksum, a string column's checksum)."""
import json
import os
import re
import struct
import subprocess
import sys
import zlib

import h5py
import numpy as np
import pytest

SLUNG = os.environ.get("SLUNG_BINARY")
SOURCE = os.environ.get("SLUNG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(SOURCE, "analysis"))

from slung_analysis import resultsfile  # noqa: E402

# Short runs (3 s, the load still on the ground for some) with a string column (reference.kind).
SPEC = {
    "name": "py_reader",
    "base": {"reference": {"kind": "min_jerk", "start": [0, 0, 0], "goal": [2, 2, 2], "duration": 2},
             "integration": {"t_end": 3, "dt_out": 0.05}},
    "grid": {"plant.load.mass": [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65]},
    "expect": [{"metric": "failure_rate", "max": 1}],
}


def slung(*args):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    return subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=600)


def stamp(path):
    """Re-write the whole-file checksum after an edit, as the writer does (h5util.cpp)."""
    data = bytearray(open(path, "rb").read())
    body = bytes(data[resultsfile.USER_BLOCK:])
    block = b"SLUNG-CHECKSUM 1\ncrc32 %08x\nbytes %d\n" % (zlib.crc32(body), len(body))
    data[:resultsfile.USER_BLOCK] = block.ljust(resultsfile.USER_BLOCK, b"\0")
    open(path, "wb").write(bytes(data))


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("reader")
    spec = d / "spec.json"
    spec.write_text(json.dumps(SPEC))
    out = d / "real.h5"
    p = slung("run", spec, "-o", out, "-j", 2, "--quiet")
    assert p.returncode in (0, 3), p.stdout + p.stderr
    return d, spec, out


@pytest.fixture(scope="module")
def every_status(sweep):
    """The real file with its statuses rewritten: each of the file's enum's
    statuses once (not_run too), the rest ok; checksum stamped again."""
    d, spec, real = sweep
    out = d / "every.h5"
    out.write_bytes(real.read_bytes())
    with h5py.File(out, "r+") as f:
        enum = h5py.check_enum_dtype(f["status"].dtype)
        assert {"flipped", "not_delivered", "not_run"} <= set(enum), enum
        codes = np.zeros(f["status"].shape[0], dtype=np.int8)
        codes[:len(enum)] = sorted(enum.values())
        assert len(enum) < len(codes)  # some runs stay ok
        f["status"][...] = codes
    stamp(out)
    names = {v: k for k, v in enum.items()}
    status = np.array([names[c] for c in codes], dtype=object)
    done = status != "not_run"
    return out, spec, int(np.count_nonzero(done & (status != "ok"))), int(np.count_nonzero(done))


def test_check_info_report_and_reader_give_one_failure_rate(every_status, tmp_path):
    h5, spec, k, n = every_status
    p = slung("check", h5, "--spec", spec)
    assert p.returncode == 0, p.stdout + p.stderr
    row = re.search(r"^  pass +(\S+) .*failure_rate", p.stdout, re.M)
    assert row, p.stdout
    check = float(row.group(1))
    i = slung("info", h5)
    assert i.returncode == 0, i.stderr
    assert "failure rate (status not ok): %d of %d" % (k, n) in i.stdout, i.stdout
    r = subprocess.run([sys.executable, os.path.join(SOURCE, "analysis", "report.py"), str(h5), "-o",
                        str(tmp_path / "rep")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    fr = summary["failed_runs"]
    with resultsfile.open_file(h5) as f:
        reader = resultsfile.failure_rate(resultsfile.statuses(f))
    assert (fr["failed"], fr["runs"]) == (k, n)
    assert check == pytest.approx(k / n, rel=1e-5) and fr["rate"] == reader == k / n


def flip(src, dst, at, restamp):
    data = bytearray(src.read_bytes())
    data[at] ^= 0x10
    dst.write_bytes(bytes(data))
    if restamp:
        stamp(dst)


def refused_by_both(path):
    """slung info's (exit code, stderr) and the Python reader's message; slung.load
    (when the module is built) reads through the same reader and says the same."""
    c = slung("info", path)
    with pytest.raises(resultsfile.InputFileError) as e:
        resultsfile.open_file(path).close()
    if os.environ.get("SLUNG_PYTHON_MODULE"):
        import slung as module
        with pytest.raises(module.InputError) as m:
            module.load(path)
        assert str(m.value) == str(e.value)
    return c.returncode, c.stderr, str(e.value)


def test_a_flipped_bit_anywhere_is_refused_by_the_whole_file_checksum(sweep, tmp_path):
    _, _, real = sweep
    size = real.stat().st_size
    for at in (resultsfile.USER_BLOCK + 64, size // 2, size - 3):  # past the HDF5 signature
        bad = tmp_path / ("bad%d.h5" % at)
        flip(real, bad, at, restamp=False)
        rc, err, py = refused_by_both(bad)
        assert rc == 2 and "damaged" in err, err
        assert "damaged" in py and "checksum" in py and str(bad) in py, py


def string_offset(path, text):
    """Where a row's copy of text is: an object of HDF5's global heap, its
    size (8 bytes, little endian) before it; not a description or the spec."""
    data = path.read_bytes()
    at = data.find(struct.pack("<Q", len(text.encode())) + text.encode())
    assert at > 0, "%r is not in a global heap" % text
    return at + 8


@pytest.mark.parametrize("column,text", [("status_message", None), ("params/reference.kind", "min_jerk")])
def test_a_flipped_bit_in_a_string_column_is_refused_by_its_checksum(sweep, tmp_path, column, text):
    """The whole-file checksum stamped again: only the column's own checksum sees it."""
    _, _, real = sweep
    with h5py.File(real, "r") as f:
        ds = f[column]
        assert "checksum" in ds.attrs
        if text is None:  # a run's message
            msgs = [m for m in ds.asstr()[()] if m]
            assert msgs, "no run has a message"
            text = msgs[0]
    bad = tmp_path / "bad.h5"
    flip(real, bad, string_offset(real, text) + 2, restamp=True)
    rc, err, py = refused_by_both(bad)
    if column == "status_message":  # the CLI reads /params strings only through the spec
        assert rc == 2 and "does not match its checksum" in err, err
    assert "/%s: the text does not match its checksum" % column in py, py
    assert resultsfile.file_checksum_problem(bad) == ""  # the whole file's holds: the column's found it
