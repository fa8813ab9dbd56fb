"""`mpirun -n 2 slung tune -j 1` (label mpi): the file equals `slung tune -j 2`
in one process; SIGTERM to mpirun mid-search, then --resume over MPI, gives
the same file; a bad tune block exits 2 on every rank; a subset simulation
(`slung run` of a subset block) over 2 ranks equals one process. Skipped only when
slung was built without MPI."""
import copy
import os
import signal
import subprocess
import time

import h5py
import pytest

from test_mpi import SCALE, every_rank_exit_code, mpi_cmd, mpi_slung, slung
from test_resume_kill import contents, journal_rows
from test_tune import SPEC, write

# test_tune's search with 8 inner runs of 30 s at tolerance 1e-6, at most 40
# candidates, 6 out of sample: about 4 s on 2 ranks. mpirun passes SIGTERM on
# about 1 s late (measured: rows kept coming for 1 s), so the search must
# outlast that for the signal to land mid-search (8 s runs took 1.2 s in all)
MPI_SPEC = copy.deepcopy(SPEC)
MPI_SPEC["name"] = "py_mpi_tune"
MPI_SPEC["base"]["integration"].update({"t_end": 30, "abs_tol": 1e-6, "rel_tol": 1e-6})
MPI_SPEC["random"]["samples"] = 8
MPI_SPEC["tune"]["max_evaluations"] = 40


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("mpi_tune")
    spec = write(d, MPI_SPEC)
    ref = d / "ref.h5"
    p = slung("tune", spec, "-o", ref, "-j", 2, "-q")
    assert p.returncode == 0, p.stderr
    return spec, ref


def test_two_ranks_equal_one_process(reference, tmp_path):
    spec, ref = reference
    out = tmp_path / "mpi.h5"
    p = mpi_slung(2, "tune", spec, "-o", out, "-j", 1)
    assert p.returncode == 0, p.stderr
    assert p.stderr.count("slung: tuned ") == 1, "one summary, from rank 0: " + p.stderr
    assert contents(out) == contents(ref)
    with h5py.File(out, "r") as f, h5py.File(ref, "r") as g:
        assert int(f.attrs["ranks"]) == 2 and int(f.attrs["threads"]) == 1
        assert dict(f["tune"].attrs) == dict(g["tune"].attrs)


def test_sigterm_to_mpirun_then_resume_over_mpi(reference, tmp_path):
    spec, ref = reference
    out = tmp_path / "out.h5"
    ckpt = str(out) + ".ckpt"
    proc = subprocess.Popen(mpi_cmd(2, os.environ["SLUNG_BINARY"], "tune", spec, "-o", out, "-j", 1, "-q"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    # past one candidate's 8 inner runs, so the resume takes a whole candidate from the journal
    while time.time() - t0 < 120 and journal_rows(ckpt) < 9 and proc.poll() is None:
        time.sleep(0.01)
    still_running = proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120 * SCALE)
    assert still_running, "the tuning ended before the signal: the test proved nothing"
    assert proc.returncode != 0 and not out.exists(), err
    assert journal_rows(ckpt) >= 9
    p = mpi_slung(2, "tune", spec, "-o", out, "--resume", "-j", 1)
    assert p.returncode == 0, p.stderr
    assert "resuming" in p.stderr and "| from the checkpoint" in p.stderr, p.stderr
    assert not os.path.exists(ckpt)
    assert contents(out) == contents(ref)


def test_a_bad_tune_block_exits_2_on_every_rank(tmp_path):
    spec = copy.deepcopy(MPI_SPEC)
    spec["tune"]["vary"]["control.nngdac.k"]["bounds"] = [16, 4]
    got, p = every_rank_exit_code(tmp_path, "tune", write(tmp_path, spec), "-o", tmp_path / "o.h5")
    assert got == {"rank.0": 2, "rank.1": 2, "rank.2": 2}, p.stderr
    assert "tune.vary.control.nngdac.k.bounds" in p.stderr and p.stderr.count("slung: error") == 1, p.stderr
    assert not (tmp_path / "o.h5.ckpt").exists()


def test_subset_simulation_over_two_ranks_equals_one_process(tmp_path):
    # `slung run` of a subset block over MPI (keyed batch sources, as tune's candidates): the same file.
    from test_subset import with_samples
    spec = write(tmp_path, with_samples(100))
    ref, out = tmp_path / "ref.h5", tmp_path / "mpi.h5"
    assert slung("run", spec, "-o", ref, "-j", 2, "-q").returncode == 0
    p = mpi_slung(2, "run", spec, "-o", out, "-j", 1)
    assert p.returncode == 0, p.stderr
    assert p.stderr.count("slung: subset simulation of") == 1, "one summary, from rank 0: " + p.stderr
    assert contents(out) == contents(ref)
    with h5py.File(out, "r") as f:
        assert int(f.attrs["ranks"]) == 2 and int(f["subset"].attrs["levels"]) >= 2
