"""The real process: `slung run` killed with SIGKILL mid-sweep (after its
checkpoint holds rows), then `--resume`, gives the datasets of an
uninterrupted run bit for bit; Ctrl-C (SIGINT) exits 130 and resumes; a
changed spec, an existing output and an unwritable path are refused (exit 2)."""
import json
import os
import signal
import struct
import subprocess
import time

import h5py
import numpy as np
import pytest

SLUNG = os.environ.get("SLUNG_BINARY")


def spec_json(samples, name="py_resume"):
    return {
        "name": name,
        "base": {"integration": {"t_end": 3.0}},
        "grid": {"plant.load.mass": [0.1, 0.2, 0.3, 0.4]},
        "random": {"samples": samples, "method": "lhs", "seed": 11,
                   "vary": {"control.nngdac.k": {"uniform": [5, 12]},
                            "control.nngdac.rho": {"uniform": [0.5, 2.0]}}},
        "output": {"trajectories": {"runs": "first:3", "every": 10}},
    }


def journal_rows(path):
    """Counts intact row records of a checkpoint (format: docs/FILE_FORMAT.md)."""
    try:
        data = open(path, "rb").read()
    except FileNotFoundError:
        return 0
    if data[:8] != b"SLUNGCK1":
        return 0
    pos, rows = 8, 0
    while pos + 8 <= len(data):
        n, _crc = struct.unpack_from("<II", data, pos)
        if pos + 8 + n > len(data):
            break
        if data[pos + 8:pos + 9] == b"R":
            rows += 1
        pos += 8 + n
    return rows


# Attributes that hold file addresses (dimension scales), not content.
ADDRESS_ATTRIBUTES = {"DIMENSION_LIST", "REFERENCE_LIST"}


def contents(path):
    """Every dataset's bytes (vlen strings as text), skipping nondeterministic=1,
    and every attribute ("name@attr"), skipping the root's listed
    nondeterministic_attributes and the dimension scales' reference lists."""
    out = {}

    def attributes(name, obj, skip=()):
        for key, value in obj.attrs.items():
            if key in ADDRESS_ATTRIBUTES or key in skip:
                continue
            if isinstance(value, bytes):
                value = value.decode()
            out[f"{name}@{key}"] = value if isinstance(value, str) else np.asarray(value).tobytes()

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            if obj.attrs.get("nondeterministic", 0) == 1:
                return
            v = obj[()]
            if obj.dtype.kind == "O":
                out[name] = [x.decode() if isinstance(x, bytes) else x for x in np.ravel(v)]
            else:
                out[name] = (np.asarray(v).dtype.str, np.asarray(v).shape, np.asarray(v).tobytes())
        attributes(name, obj)

    with h5py.File(path, "r") as f:
        f.visititems(visit)
        listed = f.attrs.get("nondeterministic_attributes", "[]")
        attributes("/", f, skip=set(json.loads(listed.decode() if isinstance(listed, bytes) else listed)))
    return out


def start(spec, out, *extra):
    return subprocess.Popen([SLUNG, "run", str(spec), "-o", str(out), *map(str, extra)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def run(*args):
    return subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=600)


def proc_stat(pid):
    """The fields of /proc/PID/stat after the command name (state, ppid, ...), or None once it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None


def freeze(proc, timeout=30):
    """SIGSTOPs a sweep and returns whether it was still running, so that what
    a test does next cannot race the sweep's end (a stopped process keeps its
    lock and cannot finish)."""
    if proc.poll() is not None:
        return False
    proc.send_signal(signal.SIGSTOP)
    t0 = time.time()
    while time.time() - t0 < timeout:
        fields = proc_stat(proc.pid)
        if fields is None:
            return False
        state = fields[0]
        if state in ("T", "t"):
            return True
        if state in ("Z", "X"):
            return False
        time.sleep(0.001)
    raise AssertionError(f"pid {proc.pid} did not stop within {timeout} s")


def signal_frozen(proc, sig):
    """Delivers sig to a frozen sweep: pending while it is stopped, handled first when it continues."""
    proc.send_signal(sig)
    proc.send_signal(signal.SIGCONT)


def wait_rows(ckpt, proc, want, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if journal_rows(ckpt) >= want or proc.poll() is not None:
            return
        time.sleep(0.01)


def test_kill9_then_resume_is_identical(tmp_path):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    spec = tmp_path / "spec.json"
    # 400 runs of a few ms: finished runs reach the checkpoint in batches, so the kill must land well before the end
    spec.write_text(json.dumps(spec_json(100)))
    ref = tmp_path / "ref.h5"
    p = run("run", spec, "-o", ref, "-j", 1, "--quiet")
    assert p.returncode == 0, p.stderr

    out = tmp_path / "out.h5"
    ckpt = str(out) + ".ckpt"
    proc = start(spec, out, "-j", 2, "--quiet")
    wait_rows(ckpt, proc, 6)
    still_running = freeze(proc)
    signal_frozen(proc, signal.SIGKILL)
    proc.wait()
    assert still_running, "the sweep ended before it could be killed: the test proved nothing"
    assert proc.returncode == -signal.SIGKILL
    done = journal_rows(ckpt)
    assert 6 <= done < 400
    assert not out.exists()
    info = run("info", out)  # the checkpoint is readable
    assert info.returncode == 0 and "runs done" in info.stdout, info.stdout + info.stderr

    # a different spec may not resume it
    other = tmp_path / "other.json"
    other.write_text(json.dumps(spec_json(100, name="py_resume_other")))
    p = run("run", other, "-o", out, "--resume", "--quiet")
    assert p.returncode == 2 and "different spec" in p.stderr, p.stderr
    # nor may a plain run clobber the checkpoint
    p = run("run", spec, "-o", out, "--quiet")
    assert p.returncode == 2 and "--resume" in p.stderr

    p = run("run", spec, "-o", out, "--resume", "-j", 2)
    assert p.returncode == 0, p.stderr
    assert "resum" in p.stderr
    assert not os.path.exists(ckpt)
    assert contents(out) == contents(ref)
    with h5py.File(out, "r") as f:
        assert int(f.attrs["n_runs"]) == 400 and sorted(f["trajectories"].keys()) == ["0", "1", "2"]

    # the finished file is never overwritten without --overwrite
    p = run("run", spec, "-o", out, "--quiet")
    assert p.returncode == 2 and str(out) in p.stderr and "--overwrite" in p.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_sigint_stops_cleanly_and_resumes(tmp_path, sig):
    # SIGHUP (a closed terminal or ssh session) as SIGTERM and SIGINT: exit 130, resumable.
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(spec_json(100)))  # 400 runs of a few ms: the signal lands mid-sweep
    out = tmp_path / "out.h5"
    ckpt = str(out) + ".ckpt"
    proc = start(spec, out, "-j", 2)
    wait_rows(ckpt, proc, 3)
    was_running = freeze(proc)
    signal_frozen(proc, sig)
    _, err = proc.communicate(timeout=120)
    assert was_running
    assert proc.returncode == 130, (sig, proc.returncode, err)
    assert "--resume" in err and "interrupted" in err
    assert journal_rows(ckpt) >= 3
    p = run("run", spec, "-o", out, "--resume", "--quiet")
    assert p.returncode == 0, p.stderr
    with h5py.File(out, "r") as f:
        assert int(f.attrs["n_runs"]) == 400


def test_unwritable_output_exits_2_before_any_run(tmp_path):
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(spec_json(2)))
    p = run("run", spec, "-o", "/proc/slung_nope/out.h5", "--quiet")
    assert p.returncode == 2 and "cannot write output" in p.stderr, p.stderr
    p = run("run", spec, "-o", tmp_path, "--quiet")  # a directory
    assert p.returncode == 2
