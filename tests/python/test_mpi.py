"""`mpirun -n 3 slung run` (label mpi): the file equals `slung run -j 2` on
ci_smoke.json and on a sweep whose runs differ strongly in cost; SIGKILL of
the whole MPI job mid-sweep, then --resume with 2 ranks or without MPI, gives
the same file; bad input and a refusal on rank 0 exit 2 on every rank
without hanging. Skipped only when slung was built without MPI."""
import json
import os
import signal
import subprocess
import time

import h5py
import pytest

from test_resume_kill import contents, journal_rows, proc_stat, spec_json

SLUNG = os.environ.get("SLUNG_BINARY")
MPIEXEC = os.environ.get("SLUNG_MPIEXEC")
SOURCE = os.environ.get("SLUNG_SOURCE_DIR", "")
if not MPIEXEC:
    pytest.skip("slung was built without MPI (SLUNG_WITH_MPI=OFF or MPI not found)", allow_module_level=True)

# A sanitized build runs several times slower: ctest passes the scale of its time limits.
SCALE = int(os.environ.get("SLUNG_TEST_TIME_SCALE", "1"))
TIMEOUT = 300 * SCALE  # a hang fails the test instead of stalling the suite


def mpi_cmd(ranks, *args):
    # --bind-to none: OpenMPI binds each rank to one core by default, which
    # would pin all of a rank's OpenMP threads to it.
    return [MPIEXEC, "--oversubscribe", "--bind-to", "none", "-n", str(ranks), *map(str, args)]


def run(cmd, timeout=TIMEOUT):
    return subprocess.run(list(map(str, cmd)), capture_output=True, text=True, timeout=timeout)


def slung(*args):
    return run([SLUNG, *args])


def mpi_slung(ranks, *args):
    return run(mpi_cmd(ranks, SLUNG, *args))


def assert_same_as_j2(spec, tmp_path, ranks=3):
    ref, out = tmp_path / "ref.h5", tmp_path / "mpi.h5"
    p = slung("run", spec, "-o", ref, "-j", 2, "--quiet")
    assert p.returncode == 0, p.stderr
    p = mpi_slung(ranks, "run", spec, "-o", out, "-j", 1)
    assert p.returncode == 0, p.stderr
    assert p.stderr.count("runs in") == 1, "one summary, from rank 0: " + p.stderr
    assert contents(out) == contents(ref)
    with h5py.File(out, "r") as f:
        assert int(f.attrs["ranks"]) == ranks and int(f.attrs["threads"]) == 1


def test_ci_smoke_equals_one_machine(tmp_path):
    assert_same_as_j2(os.path.join(SOURCE, "sweeps", "ci_smoke.json"), tmp_path)


def test_runs_of_very_different_cost_equal_one_machine(tmp_path):
    # radius 0.5 puts the obstacle on the start: those runs collide at once,
    # the others fly the whole 8 s
    spec = tmp_path / "spread.json"
    spec.write_text(json.dumps({
        "name": "mpi_cost_spread",
        "base": {"reference": {"kind": "min_jerk", "start": [0, 0, 0], "goal": [3, 3, 3], "duration": 5},
                 "obstacles": [{"center": [0.2, 0.2, 0.1], "radius": 0}],
                 "integration": {"t_end": 8, "abs_tol": 1e-4, "rel_tol": 1e-4, "dt_out": 0.02}},
        "grid": {"obstacles.0.radius": [0, 0.5], "plant.load.mass": [0.1, 0.2, 0.3]},
        "random": {"samples": 16, "method": "lhs", "seed": 4,
                   "vary": {"control.nngdac.k": {"uniform": [6, 12]}}},
        "output": {"trajectories": {"runs": "failed", "every": 20}}}))
    assert_same_as_j2(spec, tmp_path)
    with h5py.File(tmp_path / "mpi.h5", "r") as f:
        status = list(f["status"][:])
    assert 0 < status.count(status[-1]) < len(status), "the sweep must mix early collisions and full runs"


def process_tree(root):
    """root and its descendants (OpenMPI puts its ranks in process groups of their own)."""
    children = {}
    for d in os.listdir("/proc"):
        fields = proc_stat(d) if d.isdigit() else None
        if fields is not None:
            children.setdefault(int(fields[1]), []).append(int(d))
    tree, todo = [], [root]
    while todo:
        pid = todo.pop()
        tree.append(pid)
        todo.extend(children.get(pid, []))
    return tree


def kill_mpi_job_mid_sweep(spec, out, total, want_rows=6):
    """Starts `mpirun -n 3 slung run`, SIGKILLs its whole process group once the journal holds rows."""
    ckpt = str(out) + ".ckpt"
    proc = subprocess.Popen(mpi_cmd(3, SLUNG, "run", spec, "-o", out, "-j", 1, "--quiet"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while time.time() - t0 < 120 and journal_rows(ckpt) < want_rows and proc.poll() is None:
        time.sleep(0.01)
    still_running = proc.poll() is None
    tree = process_tree(proc.pid)
    assert len(tree) >= 4, "mpirun and 3 ranks"
    for pid in tree:  # the whole job at once, as a node failure or scancel -s KILL would
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait()
    time.sleep(0.5)
    assert still_running, "the sweep ended before it could be killed: the test proved nothing"
    done = journal_rows(ckpt)
    assert want_rows <= done < total and not out.exists()


def test_kill9_of_the_mpi_job_then_resume_with_2_ranks_or_without_mpi(tmp_path):
    spec = tmp_path / "spec.json"
    # 400 runs of a few ms: rows reach the checkpoint in batches, so the kill must land well before the end
    spec.write_text(json.dumps(spec_json(100, name="py_mpi_resume")))
    ref = tmp_path / "ref.h5"
    p = slung("run", spec, "-o", ref, "-j", 2, "--quiet")
    assert p.returncode == 0, p.stderr

    a = tmp_path / "a.h5"
    kill_mpi_job_mid_sweep(spec, a, 400)
    p = mpi_slung(2, "run", spec, "-o", a, "--resume", "-j", 1)
    assert p.returncode == 0, p.stderr
    assert "resuming" in p.stderr
    assert contents(a) == contents(ref)

    b = tmp_path / "b.h5"
    kill_mpi_job_mid_sweep(spec, b, 400)
    p = slung("run", spec, "-o", b, "--resume", "-j", 2, "--quiet")
    assert p.returncode == 0, p.stderr
    assert contents(b) == contents(ref)
    assert not os.path.exists(str(b) + ".ckpt")


def every_rank_exit_code(tmp_path, *args):
    """Runs `slung ARGS` on 3 ranks, each in a shell that records its exit code
    (so mpirun does not kill the others when the first fails)."""
    codes = tmp_path / "codes"
    codes.mkdir(exist_ok=True)
    wrapper = '"$0" "$@"; echo $? > "%s/rank.$OMPI_COMM_WORLD_RANK"' % codes
    p = run(mpi_cmd(3, "sh", "-c", wrapper, SLUNG, *args), timeout=60 * SCALE)  # a worker left waiting: TimeoutExpired
    got = {f: int((codes / f).read_text()) for f in sorted(os.listdir(codes))}
    for f in os.listdir(codes):
        os.remove(codes / f)
    return got, p


def test_bad_input_and_refusals_exit_2_on_every_rank(tmp_path):
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(spec_json(2, name="py_mpi_refuse")))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "bad", "grid": {"plant.load.mas": [0.1, 0.2]}}))
    all_2 = {"rank.0": 2, "rank.1": 2, "rank.2": 2}

    got, p = every_rank_exit_code(tmp_path, "run", bad, "-o", tmp_path / "bad.h5")
    assert got == all_2, p.stderr
    assert "plant.load.mas" in p.stderr and p.stderr.count("slung: error") == 1, p.stderr

    out = tmp_path / "out.h5"
    p = slung("run", spec, "-o", out, "--quiet")
    assert p.returncode == 0, p.stderr
    # only rank 0 looks at the output: the workers must be released
    got, p = every_rank_exit_code(tmp_path, "run", spec, "-o", out)
    assert got == all_2, p.stderr
    assert "exists" in p.stderr and p.stderr.count("slung: error") == 1, p.stderr
    got, p = every_rank_exit_code(tmp_path, "run", spec, "-o", tmp_path / "x.h5", "--resume", "--shard", "3/2")
    assert got == all_2 and "--shard" in p.stderr, p.stderr


def test_sigterm_to_every_rank_stops_cleanly_and_resumes(tmp_path):
    # what `sbatch --signal=TERM@120` does before the time limit: every task gets SIGTERM
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(spec_json(100, name="py_mpi_term")))  # 400 runs: the signal lands mid-sweep
    ref = tmp_path / "ref.h5"
    p = slung("run", spec, "-o", ref, "-j", 2, "--quiet")
    assert p.returncode == 0, p.stderr
    out = tmp_path / "out.h5"
    ckpt = str(out) + ".ckpt"
    proc = subprocess.Popen(mpi_cmd(3, SLUNG, "run", spec, "-o", out, "-j", 1),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while time.time() - t0 < 120 and journal_rows(ckpt) < 4 and proc.poll() is None:
        time.sleep(0.01)
    assert proc.poll() is None, "the sweep ended before the signal: the test proved nothing"
    for pid in process_tree(proc.pid)[1:]:  # the ranks, not mpirun
        os.kill(pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=120 * SCALE)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err, err
    assert 4 <= journal_rows(ckpt) < 400
    p = mpi_slung(3, "run", spec, "-o", out, "--resume", "-j", 1, "--quiet")
    assert p.returncode == 0, p.stderr
    assert contents(out) == contents(ref)
