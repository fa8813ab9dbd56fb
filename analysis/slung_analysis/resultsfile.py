"""The one Python reader of a slung results file (docs/FILE_FORMAT.md).

Opens a file as src/io/results_reader.cpp does: the whole-file CRC-32 in
the user block and every string dataset's `checksum` attribute are verified
before anything is read (h5py checks the chunks' Fletcher-32 itself), and
run statuses are named by the file's own HDF5 enum. analysis/ (results.py)
and the Python module slung (slung.load, which installs a copy of this file
as slung/_resultsfile.py) both read through it. Standard library, numpy and
h5py only; no relative imports (it is copied).
"""
import json
import os
import zlib

import h5py
import numpy as np

USER_BLOCK = 512  # bytes before the HDF5 data (h5util.hpp kUserBlock)
_MAGIC = b"SLUNG-CHECKSUM 1\n"


class InputFileError(Exception):
    """Bad input (missing file, wrong layout, damaged, unknown run/metric): exit 2."""


def file_checksum_problem(path):
    """Why the file does not match its whole-file checksum ("" if it does,
    or if it has none: a version 1 file), in the C++ reader's words."""
    with open(path, "rb") as fh:
        block = fh.read(USER_BLOCK)
        if len(block) != USER_BLOCK or not block.startswith(_MAGIC):
            return ""
        fields = block[len(_MAGIC):].split(b"\0", 1)[0].split(b"\n")
        try:
            want = dict(line.split(b" ", 1) for line in fields if line)
            want_crc, want_bytes = int(want[b"crc32"], 16), int(want[b"bytes"])
        except (ValueError, KeyError):
            return "its checksum block is damaged"
        crc, n = 0, 0
        while True:
            chunk = fh.read(1 << 20)
            if not chunk:
                break
            crc = zlib.crc32(chunk, crc)
            n += len(chunk)
    if n != want_bytes:
        return ("it has %d bytes after its header, not %d (truncated or appended to)"
                % (n, want_bytes))
    if crc != want_crc:
        return ("its contents do not match the checksum written with it "
                "(damaged, or changed since slung wrote it)")
    return ""


def string_checksum(values):
    """`crc32:xxxxxxxx` of strings in row order, each with its NUL (h5util.cpp StringChecksum)."""
    crc = 0
    for v in values:
        b = v if isinstance(v, bytes) else str(v).encode("utf-8")
        crc = zlib.crc32(b + b"\0", crc)
    return "crc32:%08x" % crc


def _attr_text(v):
    return v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)


def check_strings(path, f):
    """Every variable-length string dataset with a `checksum` attribute
    (/status_message, string /params columns) against its text."""
    bad = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and "checksum" in obj.attrs \
                and h5py.check_string_dtype(obj.dtype) is not None:
            stored = _attr_text(obj.attrs["checksum"])
            if stored and string_checksum(np.asarray(obj[()], dtype=object).ravel().tolist()) != stored:
                bad.append("/%s: the text does not match its checksum (%s)" % (name, stored))
    f.visititems(visit)
    if bad:
        raise InputFileError("%s is damaged: %s" % (path, bad[0]))


def open_file(path):
    """The h5py.File of a slung results file, its checksums verified;
    InputFileError (naming the file) when it is missing, not HDF5, not a
    slung file or damaged."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise InputFileError("no such results file: %s" % path)
    problem = file_checksum_problem(path)  # before HDF5 parses damaged metadata
    if problem:
        raise InputFileError("%s is damaged: %s" % (path, problem))
    try:
        f = h5py.File(path, "r")
    except (OSError, IOError) as e:
        raise InputFileError("cannot open %s as HDF5: %s" % (path, e))
    try:
        if "status" not in f:
            raise InputFileError("%s: no /status dataset; not a slung results file" % path)
        status_names(f, path)
        check_strings(path, f)
    except (InputFileError, OSError) as e:
        f.close()
        if isinstance(e, InputFileError):
            raise
        raise InputFileError("%s: cannot read it (is the file damaged?): %s" % (path, e))
    return f


def status_names(f, path=""):
    """[name] of the /status enum in code order (RunStatus, run.hpp): the
    file's own enum, so a reader knows every status the writer did."""
    enum = h5py.check_enum_dtype(f["status"].dtype)
    if not enum:
        raise InputFileError("%s: /status is not an HDF5 enum; not a slung results file"
                             % (path or f.filename))
    names = [""] * (max(enum.values()) + 1)
    for k, v in enum.items():
        names[int(v)] = k
    return names


def statuses(f):
    """(n_runs,) object array of status names."""
    names = status_names(f)
    codes = np.asarray(f["status"][()], dtype=np.int64)
    return np.array([names[c] if 0 <= c < len(names) and names[c] else "code%d" % c
                     for c in codes], dtype=object)


def failed_mask(status):
    """(failed, done): done = not not_run; failed = done and not ok. The
    one definition of a failure (stats::failure_rate in C++)."""
    status = np.asarray(status, dtype=object)
    done = status != "not_run"
    return done & (status != "ok"), done


def failure_rate(status):
    failed, done = failed_mask(status)
    n = int(np.count_nonzero(done))
    return float(np.count_nonzero(failed)) / n if n else float("nan")


def strings(ds):
    return np.asarray(ds.asstr()[()], dtype=object)


def read_columns(f):
    """({column: (1-D array, units)}, status names): status, status_message,
    t_fail, seed, the params (vectors as path.0, path.1, ...), metrics, uub."""
    cols = {}

    def add(name, values, ds=None):
        if name in cols:
            raise InputFileError("%s: two columns are named %s" % (f.filename, name))
        units = ds.attrs.get("units", "") if ds is not None else ""
        cols[name] = (values, _attr_text(units))

    names = status_names(f)
    add("status", statuses(f).tolist())
    add("status_message", strings(f["status_message"]))
    add("t_fail", f["t_fail"][()], f["t_fail"])
    add("seed", f["seed"][()])
    for path, ds in f["params"].items():
        if h5py.check_string_dtype(ds.dtype):
            add(path, strings(ds))
        elif ds.ndim == 2:  # a vector: one column per element, named as a spec names it
            for k in range(ds.shape[1]):
                add("%s.%d" % (path, k), ds[:, k], ds)
        elif ds.dtype == np.uint8:  # booleans (FILE_FORMAT.md)
            add(path, ds[()].astype(bool), ds)
        else:
            add(path, ds[()], ds)
    for group in ("metrics", "uub"):
        for name in json.loads(_attr_text(f[group].attrs["columns"])):
            add(name, f[group][name][()], f[group][name])
    return cols, [n for n in names if n]
