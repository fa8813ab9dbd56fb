"""`mpirun -n 3 slung run` of a boundary search (label mpi): rank 0 searches
and writes, every rank runs each round's runs; the file equals `slung run -j 2`
in one process. Skipped only when slung was built without MPI."""
import h5py

from test_boundary import SPEC, write
from test_mpi import mpi_slung, slung
from test_resume_kill import contents


def test_three_ranks_equal_one_process(tmp_path):
    spec = write(tmp_path, SPEC)
    ref, out = tmp_path / "ref.h5", tmp_path / "mpi.h5"
    p = slung("run", spec, "-o", ref, "-j", 2, "-q")
    assert p.returncode == 0, p.stderr
    p = mpi_slung(3, "run", spec, "-o", out, "-j", 1)
    assert p.returncode == 0, p.stderr
    assert p.stderr.count("slung: boundary of") == 1, "one summary, from rank 0: " + p.stderr
    assert contents(out) == contents(ref)
    with h5py.File(out, "r") as f:
        assert int(f.attrs["ranks"]) == 3 and int(f.attrs["threads"]) == 1
