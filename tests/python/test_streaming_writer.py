"""The streaming writer and what it must survive, on the real binary:
kill -9 at several moments (also while the last rows are written) then
--resume; a full disk while the checkpoint grows and at the final write
(tmpfs, as root); a second writer of the same output; flipped bits in a
shard. Each case ends in the uninterrupted run's datasets, or in a clear
error that loses nothing -- never in a wrong file."""
import json
import os
import random
import shutil
import signal
import subprocess
import time

import h5py
import pytest

from test_resume_kill import contents, freeze, journal_rows, run, signal_frozen, start

SLUNG = os.environ.get("SLUNG_BINARY")


def short_spec(samples, name="py_stream", t_end=0.05):
    # Runs of a few ms: more than one 1024-row block, and kill points that land anywhere.
    return {
        "name": name,
        "base": {"integration": {"t_end": t_end, "dt_out": 0.01}},
        "grid": {"plant.load.mass": [0.1, 0.2, 0.3]},
        "random": {"samples": samples, "method": "lhs", "seed": 3,
                   "vary": {"control.nngdac.k": {"uniform": [5, 12]}}},
        "output": {"trajectories": {"runs": "first:2"}},
    }


def write_spec(tmp_path, spec, name="spec.json"):
    p = tmp_path / name
    p.write_text(json.dumps(spec))
    return p


def two_shards(tmp_path):
    spec = write_spec(tmp_path, short_spec(100))
    shards = []
    for k in (1, 2):
        s = tmp_path / f"s{k}.h5"
        assert run("run", spec, "-o", s, "--shard", f"{k}/2", "--quiet").returncode == 0
        shards.append(s)
    return shards


def test_killed_at_several_moments_resumes_identically(tmp_path):
    # 1500 runs: two row blocks; 0.2 s runs, so that the sweep outlasts the
    # polling below even when the writer keeps up at once.
    spec = write_spec(tmp_path, short_spec(500, t_end=0.2))
    ref = tmp_path / "ref.h5"
    p = run("run", spec, "-o", ref, "-j", 2, "--quiet")
    assert p.returncode == 0, p.stderr
    out = tmp_path / "out.h5"
    ckpt = str(out) + ".ckpt"
    kills = 0
    # Early, past the first block, and while the last rows and /params are written.
    for want in (50, 1100, 1495, 1500):
        proc = start(spec, out, "-j", 2, "--quiet", "--resume")
        t0 = time.time()
        while time.time() - t0 < 120 and proc.poll() is None and journal_rows(ckpt) < want:
            time.sleep(0.002)
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            kills += 1
        proc.wait()
        if out.exists():
            break
        assert os.path.exists(ckpt), "a killed sweep lost its checkpoint"
        assert not os.path.exists(str(out) + ".tmp") or proc.returncode == -signal.SIGKILL
    assert kills >= 2, "the sweep finished before it could be killed: the test proved nothing"
    if not out.exists():
        p = run("run", spec, "-o", out, "--resume", "-j", 2, "--quiet")
        assert p.returncode == 0, p.stderr
    assert not os.path.exists(ckpt)
    assert contents(out) == contents(ref)


def other_writers(tmp_path):
    """What `sim`, `merge`, `replay` and `tune` need to write a file: a
    scenario, two shards, a file with a run, a spec with a tune block."""
    scenario = tmp_path / "scenario.json"
    scenario.write_text(json.dumps({"integration": {"t_end": 0.05}}))
    one = tmp_path / "one.h5"
    assert run("sim", scenario, "-o", one).returncode == 0
    tiny = write_spec(tmp_path, {"name": "tiny", "base": {"integration": {"t_end": 0.05}},
                                 "grid": {"plant.load.mass": [0.1, 0.2]}}, "tiny.json")
    shards = [tmp_path / f"t{k}.h5" for k in (1, 2)]
    for k, s in enumerate(shards, 1):
        assert run("run", tiny, "-o", s, "--shard", f"{k}/2", "--quiet").returncode == 0
    tune = dict(json.loads(tiny.read_text()), name="tiny_tune",
                tune={"vary": {"control.nngdac.k": {"bounds": [4, 16]}},
                      "objective": {"metric": "tracking_rms", "statistic": "mean"}, "max_evaluations": 2})
    tune_spec = write_spec(tmp_path, tune, "tune.json")
    return {"sim": ["sim", scenario], "merge": ["merge", *shards], "replay": ["replay", one, "--run", 0],
            "tune": ["tune", tune_spec]}


def test_a_second_writer_is_refused_with_the_first_ones_pid(tmp_path):
    # Every command that writes a results file takes the sweep's lock: run,
    # tune, and sim, merge and replay, with and without --overwrite.
    writers = other_writers(tmp_path)
    spec = write_spec(tmp_path, short_spec(400, t_end=1.0))
    out = tmp_path / "out.h5"
    ckpt = str(out) + ".ckpt"
    proc = start(spec, out, "-j", 1, "--quiet")
    t0 = time.time()
    while time.time() - t0 < 60 and journal_rows(ckpt) < 2 and proc.poll() is None:
        time.sleep(0.01)
    # Stopped, the first writer holds its lock for as long as the refusals take.
    assert freeze(proc), "the first sweep ended too early"
    try:
        for flags in (["--resume"], ["--overwrite"], []):
            p = run("run", spec, "-o", out, "--quiet", *flags)
            assert p.returncode == 2, (flags, p.stderr)
            if flags:
                assert f"pid {proc.pid}" in p.stderr, p.stderr
            assert "is writing" in p.stderr, p.stderr
        for name, args in writers.items():
            for flags in (["--overwrite"], []):
                p = run(*args, "-o", out, *flags)
                assert p.returncode == 2, (name, flags, p.returncode, p.stdout, p.stderr)
                assert f"another slung (pid {proc.pid}) is writing {out}" in p.stderr, (name, flags, p.stderr)
                assert not out.exists() and journal_rows(ckpt) >= 2, (name, flags)
    finally:
        signal_frozen(proc, signal.SIGINT)
        proc.wait(timeout=60)
    assert proc.returncode == 130
    # The refused writers touched nothing: the first one's sweep resumes and completes.
    p = run("run", spec, "-o", out, "--resume", "-j", 2, "--quiet")
    assert p.returncode == 0, p.stderr


def test_the_lock_file_of_sim_merge_replay_is_gone_after_and_an_empty_one_is_no_journal(tmp_path):
    writers = other_writers(tmp_path)
    for name in ("sim", "merge", "replay"):
        out = tmp_path / f"{name}.h5"
        p = run(*writers[name], "-o", out)
        assert p.returncode == 0, (name, p.stderr)
        assert out.exists() and not os.path.exists(str(out) + ".ckpt"), name
    # An empty journal (a writer killed before its header, or a lock file of
    # a killed sim) holds nothing to resume: run starts afresh beside it.
    spec = write_spec(tmp_path, short_spec(2))
    out = tmp_path / "run.h5"
    open(str(out) + ".ckpt", "wb").close()
    p = run("run", spec, "-o", out, "--dry-run")
    assert p.returncode == 0 and "checkpoint" not in p.stdout, p.stdout
    p = run("info", out)
    assert p.returncode == 2 and "not a slung checkpoint" not in p.stderr, p.stderr
    for flags in ([], ["--resume"]):
        p = run("run", spec, "-o", out, "--quiet", *flags)
        assert p.returncode == 0, (flags, p.stderr)
        assert not os.path.exists(str(out) + ".ckpt")
        out.unlink()
        open(str(out) + ".ckpt", "wb").close()


def non_regular_files(d):
    """A FIFO, a socket, a directory and symbolic links (to a FIFO, to a
    regular file) in d: never a real device."""
    import socket
    made = {}
    os.mkfifo(d / "fifo.h5")
    made["fifo"] = (d / "fifo.h5", "FIFO")
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(d / "sock.h5"))
    made["socket"] = (d / "sock.h5", "socket")
    (d / "dir.h5").mkdir()
    made["directory"] = (d / "dir.h5", "directory")
    target = d / "target.h5"
    target.write_bytes(b"not touched")
    os.symlink(target, d / "link.h5")
    made["link"] = (d / "link.h5", "symbolic link")
    os.symlink(d / "fifo.h5", d / "link_fifo.h5")
    made["link to a FIFO"] = (d / "link_fifo.h5", "symbolic link")
    return made, sock


def test_an_output_that_is_not_a_regular_file_is_refused_whatever_the_flags(tmp_path):
    import stat
    writers = other_writers(tmp_path)
    spec = write_spec(tmp_path, short_spec(2))
    made, sock = non_regular_files(tmp_path)
    commands = dict(writers, run=["run", spec, "--quiet"])
    flags_of = {"run": ([], ["--overwrite"], ["--resume"]), "tune": ([], ["--overwrite"], ["--resume"])}
    try:
        before = {k: os.lstat(p).st_mode for k, (p, _) in made.items()}
        for kind, (path, word) in made.items():
            for name, args in commands.items():
                for flags in flags_of.get(name, ([], ["--overwrite"])):
                    p = subprocess.run([SLUNG, *map(str, args), "-o", str(path), *flags],
                                       capture_output=True, text=True, timeout=120)
                    assert p.returncode == 2, (kind, name, flags, p.returncode, p.stderr)
                    assert word in p.stderr and str(path) in p.stderr, (kind, name, flags, p.stderr)
        after = {k: os.lstat(p).st_mode for k, (p, _) in made.items()}
        assert after == before and stat.S_ISFIFO(os.stat(tmp_path / "fifo.h5").st_mode)
        assert (tmp_path / "target.h5").read_bytes() == b"not touched"
        # The journal and the temporary beside an output are opened and truncated: a FIFO there too.
        for beside in (".ckpt", ".tmp"):
            out = tmp_path / f"beside{beside}.h5"
            os.mkfifo(str(out) + beside)
            for name, args in commands.items():
                p = subprocess.run([SLUNG, *map(str, args), "-o", str(out), "--overwrite"],
                                   capture_output=True, text=True, timeout=120)
                assert p.returncode == 2 and "FIFO" in p.stderr and beside in p.stderr, (beside, name, p.stderr)
            assert stat.S_ISFIFO(os.lstat(str(out) + beside).st_mode) and not out.exists()
    finally:
        sock.close()


needs_tmpfs = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("mount") is None,
                                 reason="mounting a small tmpfs needs root")


class Tmpfs:
    def __init__(self, path, size):
        self.path = path
        path.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")

    def resize(self, size):
        subprocess.run(["mount", "-o", f"remount,size={size}", str(self.path)], check=True)

    def close(self):
        subprocess.run(["umount", str(self.path)], check=False)


@needs_tmpfs
def test_full_disk_keeps_the_checkpoint_and_resume_completes(tmp_path):
    spec = write_spec(tmp_path, short_spec(100))  # 300 runs
    ref = tmp_path / "ref.h5"
    assert run("run", spec, "-o", ref, "--quiet").returncode == 0
    size = os.path.getsize(ref)
    where = {"checkpoint": 0, "file": 0}
    # From too small for the checkpoint to too small only for the final file.
    for k, kib in enumerate((200, 600, 900, 1000, 1100, 1200, 1400, 1700)):
        disk = Tmpfs(tmp_path / f"d{k}", f"{kib}k")
        try:
            out = disk.path / "y.h5"
            p = run("run", spec, "-o", out, "--quiet")
            left = sorted(os.listdir(disk.path))
            if p.returncode == 0:
                assert contents(out) == contents(ref)
                continue
            assert p.returncode == 1, p.stderr
            assert "No space left on device" in p.stderr and "--resume" in p.stderr, p.stderr
            assert left == ["y.h5.ckpt"], left  # no partial file under any name, the checkpoint kept
            where["checkpoint" if "checkpoint" in p.stderr.split("No space")[0] else "file"] += 1
            disk.resize(f"{kib + 4 * size // 1024 + 8192}k")
            p = run("run", spec, "-o", out, "--resume", "--quiet")
            assert p.returncode == 0, p.stderr
            assert sorted(os.listdir(disk.path)) == ["y.h5"]
            assert contents(out) == contents(ref)
        finally:
            disk.close()
    assert where["checkpoint"] >= 1 and where["file"] >= 1, where


@needs_tmpfs
def test_full_disk_for_sim_and_merge_fails_cleanly(tmp_path):
    shards = two_shards(tmp_path)
    scen = tmp_path / "scen.json"
    scen.write_text(json.dumps({"integration": {"t_end": 2.0}}))
    disk = Tmpfs(tmp_path / "d", "64k")
    try:
        p = run("merge", *shards, "-o", disk.path / "m.h5")
        assert p.returncode == 1 and "No space left on device" in p.stderr, p.stderr
        p = run("sim", scen, "-o", disk.path / "r.h5")
        assert p.returncode == 1 and "No space left on device" in p.stderr, p.stderr
        assert os.listdir(disk.path) == []
    finally:
        disk.close()
    for s in shards:  # the inputs are untouched
        assert run("info", s).returncode == 0


def test_flipped_bits_in_a_shard_are_reported_not_merged(tmp_path):
    shards = two_shards(tmp_path)
    clean = tmp_path / "clean.h5"
    assert run("merge", *shards, "-o", clean).returncode == 0
    want = contents(clean)
    data = shards[0].read_bytes()
    rng = random.Random(7)
    merged_ok = reported = 0
    for trial in range(24):
        bad = bytearray(data)
        for _ in range(3):
            i = rng.randrange(len(bad))
            bad[i] ^= 1 << rng.randrange(8)
        damaged = tmp_path / "damaged.h5"
        damaged.write_bytes(bytes(bad))
        out = tmp_path / f"m{trial}.h5"
        p = run("merge", damaged, shards[1], "-o", out)
        assert p.returncode in (0, 2), f"trial {trial}: exit {p.returncode}: {p.stderr}"
        assert "terminate called" not in p.stderr and "HDF5-DIAG" not in p.stderr, p.stderr
        if p.returncode == 0:
            # Bits that hit nothing read (free space, padding) may merge; the result must be the clean one.
            assert contents(out) == want, f"trial {trial}: a damaged shard merged into a different file"
            merged_ok += 1
        else:
            assert str(damaged) in p.stderr, p.stderr
            assert not out.exists()
            reported += 1
        i = run("info", damaged)
        assert i.returncode in (0, 2) and "terminate called" not in i.stderr, i.stderr
    assert reported >= 5, (reported, merged_ok)


def test_string_checksum_catches_edited_text(tmp_path):
    spec = write_spec(tmp_path, short_spec(4))
    out = tmp_path / "out.h5"
    assert run("run", spec, "-o", out, "--quiet").returncode == 0
    with h5py.File(out, "r+") as f:  # a change h5py makes consistently: only the checksum can tell
        msgs = f["status_message"][()]
        msgs[0] = b"edited"
        f["status_message"][0] = msgs[0]
    p = run("replay", out, "--run", 0, "-o", tmp_path / "r.h5")
    assert p.returncode == 2 and "checksum" in p.stderr, p.stderr
