"""The boundary search (`slung run` of a spec with a `boundary` block) on the
simulator: the real load-mass cliff of the paper's obstacle scenario and a
fail condition on a metric are bracketed where a dense grid of the same
resolution puts them, with at most a tenth of its runs; -j 1 = -j 2 = killed
+ resumed; every row replays; bad blocks exit 2 naming the JSON path."""
import copy
import json
import math
import os
import signal
import subprocess

import h5py
import numpy as np
import pytest

from test_resume_kill import contents, freeze, journal_rows, signal_frozen, wait_rows

SLUNG = os.environ.get("SLUNG_BINARY")
SOURCE = os.environ.get("SLUNG_SOURCE_DIR", "")
# A sanitized build runs several times slower: ctest passes the scale of its time limits.
SCALE = int(os.environ.get("SLUNG_TEST_TIME_SCALE", "1"))
# The dense grids (850 runs) check numbers, not memory: under the sanitizers they would take an hour.
dense = pytest.mark.skipif(SCALE > 1, reason="dense-grid comparisons run in the release suite only")

LO, HI, TOL = 0.35, 0.65, 0.001
SPEC = {
    "name": "py_boundary",
    "base_file": os.path.join(SOURCE, "sweeps", "scenarios", "paper_obstacle.json"),
    "grid": {"plant.load.cable_angle_deg": [30, 52]},
    "boundary": {"axis": "plant.load.mass", "range": [LO, HI], "tolerance": TOL, "scan": 16},
}


def slung(*args):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    return subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=900 * SCALE)


def write(tmp_path, spec, name="spec.json"):
    p = tmp_path / name
    p.write_text(json.dumps(spec))
    return p


def dense_grid(tmp_path, spec, name):
    """The same points on a plain grid of the axis at the tolerance: status and metrics per (angle, mass)."""
    b = spec["boundary"]
    grid = dict(spec["grid"])
    n = int(round((b["range"][1] - b["range"][0]) / b["tolerance"])) + 1
    masses = [round(b["range"][0] + k * b["tolerance"], 10) for k in range(n)]
    grid[b["axis"]] = masses
    plain = {k: v for k, v in spec.items() if k != "boundary"}
    plain.update({"name": name, "grid": grid})
    out = tmp_path / f"{name}.h5"
    p = slung("run", write(tmp_path, plain, f"{name}.json"), "-o", out, "-q")
    assert p.returncode == 0, p.stderr
    with h5py.File(out, "r") as f:
        status = f["status"][:]
        ok = h5py.check_enum_dtype(f["status"].dtype)["ok"]
        angle = f["params/plant.load.cable_angle_deg"][:]
        metrics = {k: f["metrics"][k][:] for k in f["metrics"]}
    return masses, angle, status == ok, metrics


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    d = tmp_path_factory.mktemp("boundary")
    out = d / "j2.h5"
    p = slung("run", write(d, SPEC), "-o", out, "-j", 2)
    assert p.returncode == 0, p.stderr
    return d, out, p.stderr


def boundary(path):
    with h5py.File(path, "r") as f:
        b = f["boundary"]
        return {k: b[k][:] for k in ("last_ok", "first_failed", "monotone", "changes", "runs")} | {
            "attrs": dict(b.attrs), "angle": b["outer"]["plant.load.cable_angle_deg"][:],
            "n_runs": int(f.attrs["n_runs"]), "stage": b["rows/stage"][:], "point": b["rows/point"][:],
            "mass": f["params/plant.load.mass"][:], "row_mass": b["rows/value"][:]}


@dense
def test_the_load_mass_cliff_is_where_a_dense_grid_puts_it_with_a_tenth_of_the_runs(searched, tmp_path):
    _, out, log = searched
    assert "boundary: round 0 (scan)" in log and "ok at" in log
    got = boundary(out)
    assert list(got["angle"]) == [30, 52]
    assert np.array_equal(got["mass"], got["row_mass"])  # /params holds the axis value each row ran
    masses, angle, ok, _ = dense_grid(tmp_path, SPEC, "dense")
    for p, a in enumerate([30, 52]):
        row = angle == a
        ok_a = ok[row]
        first_failed = masses[int(np.argmin(ok_a))] if not ok_a.all() else math.nan
        below = [m for m, o in zip(masses, ok_a) if o and m < first_failed]
        last_ok = max(below) if below else math.nan
        assert not math.isnan(first_failed), "the cliff must lie in the range for this test to mean anything"
        # the two brackets overlap: both hold the edge
        assert got["last_ok"][p] < first_failed and last_ok < got["first_failed"][p], (p, got, last_ok, first_failed)
        assert got["first_failed"][p] - got["last_ok"][p] <= TOL + 1e-12
        assert got["runs"][p] * 10 <= len(masses), got["runs"]
        # a dense grid with more than one change is what the flag must say
        changes = int(np.count_nonzero(ok_a[1:] != ok_a[:-1]))
        if changes <= 1:
            assert got["monotone"][p] == 1
    assert got["n_runs"] == int(got["runs"].sum())
    assert got["attrs"]["fails"] == "status not ok" and got["attrs"]["axis"] == "plant.load.mass"


@dense
def test_a_fail_condition_on_a_metric_that_rises_with_the_axis(tmp_path):
    spec = copy.deepcopy(SPEC)
    spec["name"] = "py_boundary_tension"
    spec["grid"] = {"plant.load.cable_angle_deg": [30]}
    spec["boundary"].update({"range": [0.1, 0.35], "tolerance": 0.001, "scan": 11,
                             "fails": {"metric": "tension_max", "above": 12.0}})
    out = tmp_path / "t.h5"
    p = slung("run", write(tmp_path, spec), "-o", out, "-q")
    assert p.returncode == 0, p.stderr
    got = boundary(out)
    masses, _, ok, metrics = dense_grid(tmp_path, spec, "dense_t")
    tension = metrics["tension_max"]
    assert np.all(np.diff(tension) > 0), "tension_max must rise with the mass for this test to mean anything"
    fails = ~ok | (tension > 12.0)
    assert fails.any() and not fails.all()
    k = int(np.argmax(fails))
    assert got["last_ok"][0] < masses[k] and masses[k - 1] < got["first_failed"][0]
    assert got["first_failed"][0] - got["last_ok"][0] <= 0.001 + 1e-12
    assert got["runs"][0] * 10 <= len(masses)
    assert "tension_max > 12" in got["attrs"]["fails"]


def test_threads_do_not_change_the_file_and_rows_replay(searched):
    d, out, _ = searched
    j1 = d / "j1.h5"
    p = slung("run", d / "spec.json", "-o", j1, "-j", 1, "-q")
    assert p.returncode == 0, p.stderr
    assert contents(j1) == contents(out)
    got = boundary(out)
    last = got["n_runs"] - 1  # a bisection row of the last point
    assert got["stage"][last] == 1
    p = slung("replay", out, "--run", last, "-o", d / "replay.h5", "--overwrite")
    assert p.returncode == 0 and "identical to the stored row: yes" in p.stdout, p.stdout + p.stderr
    info = slung("info", out).stdout
    assert "boundary: plant.load.mass" in info and "first failed" in info


def test_kill9_then_resume_is_identical(searched, tmp_path):
    d, ref, _ = searched
    out = tmp_path / "out.h5"
    ckpt = str(out) + ".ckpt"
    proc = subprocess.Popen([SLUNG, "run", str(d / "spec.json"), "-o", str(out), "-j", "1", "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_rows(ckpt, proc, 10)
    still_running = freeze(proc)
    signal_frozen(proc, signal.SIGKILL)
    proc.wait()
    assert still_running, "the search ended before it could be killed: the test proved nothing"
    assert journal_rows(ckpt) >= 10 and not out.exists()
    assert "unfinished boundary search" in slung("info", ckpt).stdout
    p = slung("run", d / "spec.json", "-o", out, "--resume", "-j", 2)
    assert p.returncode == 0, p.stderr
    assert "from the checkpoint" in p.stderr
    assert contents(out) == contents(ref)
    p = slung("run", d / "spec.json", "-o", out, "--resume")
    assert p.returncode == 0 and "already complete" in p.stderr


def test_dry_run_and_validate_say_the_most_runs(tmp_path):
    spec = write(tmp_path, SPEC)
    p = slung("run", spec, "--dry-run")
    # 2 points x (16 + 15 x 5): 0.02 / 2^5 = 0.000625 <= 0.001 < 0.02 / 2^4
    assert p.returncode == 0 and "at most 182 runs" in p.stdout, p.stdout
    p = slung("validate", spec)
    assert p.returncode == 0 and "at most 182 runs" in p.stdout, p.stdout


def with_boundary(**patch):
    spec = copy.deepcopy(SPEC)
    spec["boundary"].update(patch)
    return spec


@pytest.mark.parametrize("spec, path, hint", [
    (with_boundary(axis="plant.load.cable_angle_deg"), "boundary.axis", "also varied"),
    (with_boundary(range=[0.6, 0.4]), "boundary.range", "low must be below high"),
    (with_boundary(tolerance=0.5), "boundary.tolerance", "below the range's width"),
    (with_boundary(tolerance=0), "boundary.tolerance", "must be > 0"),
    (with_boundary(fails={"metric": "tension_maxx", "above": 3}), "boundary.fails.metric", "unknown metric"),
    (with_boundary(fails={"metric": "tension_max"}), "boundary.fails", "give `above`"),
    (with_boundary(fails={"metric": "failure_rate", "above": 0.1}), "boundary.fails.metric", "a share of runs"),
    (with_boundary(fails="collided"), "boundary.fails", "expected \"status\""),
    (with_boundary(scan=1), "boundary.scan", ""),
    (with_boundary(range=[-0.5, 0.6]), "boundary.range", "invalid"),
    (with_boundary(axis="n_uav"), "boundary.axis", "real number"),
    (with_boundary(scen=3), "boundary.scen", "scan"),
    (dict(with_boundary(), expect=[{"metric": "failure_rate", "max": 0.1}]), "expect.0", "means nothing"),
])
def test_bad_boundary_blocks_exit_2_naming_the_path(tmp_path, spec, path, hint):
    p = slung("validate", write(tmp_path, spec))
    assert p.returncode == 2, p.stdout + p.stderr
    assert f"`{path}`" in p.stderr and hint in p.stderr and "spec.json" in p.stderr, p.stderr


def test_shards_and_a_tune_block_are_refused(tmp_path):
    spec = write(tmp_path, SPEC)
    p = slung("run", spec, "--shard", "1/2", "-o", tmp_path / "s.h5")
    assert p.returncode == 2 and "cannot be split into shards" in p.stderr, p.stderr
    tuned = dict(copy.deepcopy(SPEC), tune={"vary": {"control.nngdac.k": {"bounds": [4, 16]}},
                                              "objective": {"metric": "tracking_rms", "statistic": "mean"}})
    p = slung("run", write(tmp_path, tuned, "t.json"), "-o", tmp_path / "t.h5")
    assert p.returncode == 2 and "`boundary` and `tune`" in p.stderr, p.stderr
    subset = dict(copy.deepcopy(SPEC), grid={}, subset={"fails": {"metric": "tension_max", "above": 20}},
                  random={"samples": 10, "vary": {"plant.load.cable_angle_deg": {"uniform": [20, 40]}}})
    p = slung("run", write(tmp_path, subset, "s.json"), "-o", tmp_path / "s.h5")
    assert p.returncode == 2 and "`boundary` block, not both" in p.stderr, p.stderr
