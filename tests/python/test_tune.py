"""`slung tune` on the simulator (short horizon, few inner runs): the tuned
objective is no worse than any point of a grid over the same box on the same
inner runs; an infeasible start reaches a feasible point; -j 1 and -j 2 give
the same file; SIGKILL then --resume gives the same file without re-running
finished candidates; bad tune blocks exit 2 naming the JSON path."""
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

SPEC = {
    "name": "py_tune",
    "base": {
        "reference": {"kind": "min_jerk", "start": [0, 0, 0], "goal": [3, 3, 3], "duration": 3},
        "obstacles": [{"center": [1.8, 1.4, 1.9], "radius": 0}],
        "integration": {"t_end": 4, "abs_tol": 1e-4, "rel_tol": 1e-4, "dt_out": 0.05},
    },
    "random": {"samples": 4, "method": "lhs", "seed": 5,
               "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}}},
    "tune": {
        "vary": {"control.nngdac.k": {"bounds": [4, 16], "scale": "log"},
                 "control.nngdac.rho": {"bounds": [0.5, 2], "scale": "log"}},
        "objective": {"metric": "tracking_rms", "statistic": "mean"},
        "constraints": [{"metric": "failure_rate", "max": 0}],
        "max_evaluations": 30, "seed": 1,
        "out_of_sample": {"samples": 6, "seed": 9},
    },
}


def slung(*args):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    return subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=600)


def write(tmp_path, spec, name="spec.json"):
    p = tmp_path / name
    p.write_text(json.dumps(spec))
    return p


def tune_figures(path):
    with h5py.File(path, "r") as f:
        t = f["tune"]
        return {"objective": t["objective"][:], "feasible": t["feasible"][:],
                "best": int(t.attrs["best_candidate"]), "x": {k: t["x"][k][:] for k in t["x"]}}


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    d = tmp_path_factory.mktemp("tuned")
    out = d / "j2.h5"
    p = slung("tune", write(d, SPEC), "-o", out, "-j", 2)
    assert p.returncode == 0, p.stderr
    return d, out, p.stderr


def test_file_layout_and_objective_recomputed_from_rows(tuned):
    _, out, log = tuned
    assert log.count("tune: candidate ") >= 5 and "best" in log and "out of sample" in log
    with h5py.File(out, "r") as f:
        t = f["tune"]
        n = int(t.attrs["n_candidates"])
        inner = int(t.attrs["inner_runs"])
        assert inner == 4 and 5 <= n <= 30
        assert int(f.attrs["n_runs"]) == n * inner + 6
        cand, sample = t["candidate"][:], t["sample"][:]
        best = int(t.attrs["best_candidate"])
        assert list(cand[:n * inner]) == [c for c in range(n) for _ in range(inner)]
        assert list(cand[n * inner:]) == [best] * 6 and list(sample) == [0] * (n * inner) + [1] * 6
        # every row's scenario has its candidate's decision values
        for path in ("control.nngdac.k", "control.nngdac.rho"):
            assert np.array_equal(f["params"][path][:], t["x"][path][:][cand])
        # the objective is the mean of tracking_rms over each candidate's rows, as numpy has it
        rms = f["metrics"]["tracking_rms"][:]
        for c in range(n):
            assert t["objective"][c] == pytest.approx(np.mean(rms[c * inner:(c + 1) * inner]), rel=1e-12)
        assert t["constraints"]["0"].shape == (n,)
        # the same inner runs for every candidate: seeds and load masses repeat candidate by candidate
        seed, mass = f["seed"][:], f["params"]["plant.load.mass"][:]
        for c in range(1, n):
            assert np.array_equal(seed[c * inner:(c + 1) * inner], seed[:inner])
            assert np.array_equal(mass[c * inner:(c + 1) * inner], mass[:inner])
        assert not np.isin(mass[n * inner:], mass[:inner]).any()  # out of sample: fresh loads
        assert t["out_of_sample"].attrs["objective"] == pytest.approx(np.mean(rms[n * inner:]), rel=1e-12)
        assert t.attrs["best_objective"] == t["objective"][best]
    info = slung("info", out)
    assert info.returncode == 0 and "control.nngdac.k" in info.stdout, info.stdout + info.stderr
    with h5py.File(out, "r") as f:
        # /params and /tune/x carry the scenario registry's units and descriptions, as a sweep file's do
        k = f["params"]["control.nngdac.k"].attrs
        assert k["units"] == "1/s" and "resolved" not in k["description"], dict(k)
        assert f["tune"]["x"]["control.nngdac.k"].attrs["units"] == "1/s"
        assert f["params"]["plant.load.mass"].attrs["units"] == "kg"
    # replay finds any row's scenario: a later candidate's and an out-of-sample run
    for row in (n * inner - 1, n * inner + 2):
        p = slung("replay", out, "--run", row, "-o", out.parent / ("replay%d.h5" % row))
        assert p.returncode == 0 and "identical to the stored row: yes" in p.stdout, p.stdout + p.stderr


def test_tuned_objective_no_worse_than_a_grid_over_the_box(tuned, tmp_path):
    _, out, _ = tuned
    best = tune_figures(out)
    tuned_value = best["objective"][best["best"]]
    # each grid point on the same inner runs: a one-candidate search started there
    for k in np.geomspace(4, 16, 3):
        for rho in np.geomspace(0.5, 2, 3):
            spec = copy.deepcopy(SPEC)
            spec["tune"]["max_evaluations"] = 1
            del spec["tune"]["out_of_sample"]
            spec["tune"]["vary"]["control.nngdac.k"]["start"] = float(k)
            spec["tune"]["vary"]["control.nngdac.rho"]["start"] = float(rho)
            g = tmp_path / "grid.h5"
            p = slung("tune", write(tmp_path, spec), "-o", g, "-j", 2, "--overwrite", "-q")
            assert p.returncode in (0, 3), p.stderr
            grid_value = tune_figures(g)["objective"][0]
            assert tuned_value <= grid_value, (k, rho, grid_value, tuned_value)


def test_threads_do_not_change_the_file(tuned):
    d, out, _ = tuned
    j1 = d / "j1.h5"
    p = slung("tune", d / "spec.json", "-o", j1, "-j", 1, "-q")
    assert p.returncode == 0, p.stderr
    assert contents(j1) == contents(out)


def test_infeasible_start_reaches_a_feasible_point(tmp_path):
    spec = copy.deepcopy(SPEC)
    # k = 4 tracks worst in this box; ask for better than it can
    spec["tune"]["vary"]["control.nngdac.k"]["start"] = 4
    spec["tune"]["vary"]["control.nngdac.rho"]["start"] = 0.5
    first = tmp_path / "first.h5"
    one = copy.deepcopy(spec)
    one["tune"]["max_evaluations"] = 1
    del one["tune"]["out_of_sample"]
    assert slung("tune", write(tmp_path, one, "one.json"), "-o", first, "-q").returncode in (0, 3)
    start_value = tune_figures(first)["objective"][0]
    spec["tune"]["constraints"].append({"metric": "tracking_rms", "statistic": "max", "max": 0.9 * start_value})
    out = tmp_path / "out.h5"
    p = slung("tune", write(tmp_path, spec), "-o", out, "-j", 2)
    assert p.returncode == 0, p.stderr
    fig = tune_figures(out)
    assert fig["feasible"][0] == 0 and fig["feasible"][fig["best"]] == 1


def test_kill9_then_resume_is_identical_and_reruns_nothing_finished(tuned, tmp_path):
    d, ref, _ = tuned
    out = tmp_path / "out.h5"
    ckpt = str(out) + ".ckpt"
    proc = subprocess.Popen([SLUNG, "tune", str(d / "spec.json"), "-o", str(out), "-j", "2", "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_rows(ckpt, proc, 13)
    still_running = freeze(proc)
    signal_frozen(proc, signal.SIGKILL)
    proc.wait()
    assert still_running, "the tuning ended before it could be killed: the test proved nothing"
    done = journal_rows(ckpt)
    assert done >= 13 and not out.exists()
    assert "unfinished tuning" in slung("info", ckpt).stdout
    p = slung("tune", d / "spec.json", "-o", out, "-q")
    assert p.returncode == 2 and "--resume" in p.stderr
    p = slung("tune", d / "spec.json", "-o", out, "--resume", "-j", 2)
    assert p.returncode == 0, p.stderr
    # the candidates whose 4 runs were all journaled are not run again
    assert p.stderr.count("| from the checkpoint") == done // 4, p.stderr
    assert f"({done // 4} from the checkpoint)" in p.stderr, p.stderr
    assert not os.path.exists(ckpt)
    assert contents(out) == contents(ref)
    with h5py.File(out) as a, h5py.File(ref) as b:
        assert dict(a["tune"].attrs) == dict(b["tune"].attrs)
    p = slung("tune", d / "spec.json", "-o", out, "--resume")
    assert p.returncode == 0 and "already complete" in p.stderr


def bad(tune_patch):
    spec = copy.deepcopy(SPEC)
    spec["tune"].update(tune_patch)
    return spec


@pytest.mark.parametrize("patch, path, hint", [
    ({"vary": {"control.nngdac.k": {"bounds": [16, 4]}}}, "tune.vary.control.nngdac.k.bounds", "reversed"),
    ({"objective": {"metric": "tracking_rmss", "statistic": "mean"}}, "tune.objective.metric", "unknown metric"),
    ({"vary": {"plant.load.mass": {"bounds": [0.1, 0.3]}}}, "tune.vary.plant.load.mass", "also varied by the inner design"),
    ({"objective": {"metric": "tracking_rms", "statistic": "quantile"}}, "tune.objective.q", "missing"),
    ({"constraints": [{"metric": "tension_max", "statistic": "cvar", "max": 9}]}, "tune.constraints.0.alpha", "missing"),
    ({"vary": {"n_uav": {"bounds": [2, 4]}}}, "tune.vary.n_uav", "metric columns depend on it"),
    ({"population": 10 ** 9}, "tune.population", "at most 100000"),
    ({"max_evaluations": 1e30}, "tune.max_evaluations", "at most 1000000"),
])
def test_bad_tune_blocks_exit_2_naming_the_path(tmp_path, patch, path, hint):
    out = tmp_path / "out.h5"
    spec = write(tmp_path, bad(patch))
    p = slung("tune", spec, "-o", out)
    assert p.returncode == 2, p.stderr
    assert str(spec) in p.stderr and f"`{path}`" in p.stderr and hint in p.stderr, p.stderr
    assert not out.exists() and not os.path.exists(str(out) + ".ckpt")
    p = slung("validate", spec)
    assert p.returncode == 2 and f"`{path}`" in p.stderr


# The reproduction: settings `validate` took, NLopt refuses, and the
# tool said "interrupted after 0 candidates" (exit 130, again on --resume).
NLOPT_REFUSES = {"name": "is", "base": {"integration": {"t_end": 2}}, "grid": {"plant.inertia_scale": [0.9, 1.1]},
                 "tune": {"vary": {"control.nngdac.k": {"bounds": [2, 32]}, "control.nngdac.rho": {"bounds": [0.25, 4]}},
                          "objective": {"metric": "tracking_rms", "statistic": "mean"},
                          "algorithm": "bobyqa", "max_evaluations": 2, "initial_step": 1}}


@pytest.mark.parametrize("patch, path, limit", [
    ({}, "tune.initial_step", "at most 0.5"),
    ({"algorithm": "bobyqa", "initial_step": 0.51}, "tune.initial_step", "at most 0.5"),
    ({"algorithm": "crs2", "population": 1}, "tune.population", "at least the number of decision variables + 1 = 3"),
    ({"algorithm": "crs2", "population": 2}, "tune.population", "at least the number of decision variables + 1 = 3"),
])
def test_settings_nlopt_refuses_exit_2_at_validate_and_never_say_interrupted(tmp_path, patch, path, limit):
    spec = copy.deepcopy(NLOPT_REFUSES)
    spec["tune"].update(patch)
    f = write(tmp_path, spec)
    p = slung("validate", f)
    assert p.returncode == 2, p.stderr
    assert str(f) in p.stderr and f"`{path}`" in p.stderr and limit in p.stderr, p.stderr
    out = tmp_path / "is.h5"
    for extra in ([], ["--resume"], ["--overwrite"]):
        p = slung("tune", f, "-o", out, "-j", 1, *extra)
        assert p.returncode == 2, (extra, p.returncode, p.stderr)
        assert "interrupted" not in p.stderr and f"`{path}`" in p.stderr, p.stderr
        assert not out.exists() and not os.path.exists(str(out) + ".ckpt")


@pytest.mark.parametrize("patch", [{"initial_step": 0.5}, {"algorithm": "crs2", "population": 3, "initial_step": 0.2}])
def test_settings_at_nlopts_edge_run_to_the_end(tmp_path, patch):
    # The limits are NLopt's, not stricter: at the edge the search runs and ends normally.
    spec = copy.deepcopy(NLOPT_REFUSES)
    spec["tune"].update(patch)
    f = write(tmp_path, spec)
    assert slung("validate", f).returncode == 0
    p = slung("tune", f, "-o", tmp_path / "is.h5", "-j", 2)
    assert p.returncode in (0, 3) and "interrupted" not in p.stderr, p.stderr
    with h5py.File(tmp_path / "is.h5", "r") as h:
        assert int(h["tune"].attrs["n_candidates"]) >= 1
        reason = h["tune"].attrs["stop_reason"]
        assert "invalid" not in (reason.decode() if isinstance(reason, bytes) else reason)


def test_too_many_threads_exit_2_and_an_undefined_objective_exits_3(tmp_path):
    p = slung("tune", write(tmp_path, SPEC), "-o", tmp_path / "o.h5", "-j", 100000)
    assert p.returncode == 2 and "`-j`" in p.stderr and "1024" in p.stderr, p.stderr
    assert not (tmp_path / "o.h5").exists() and not (tmp_path / "o.h5.ckpt").exists()
    spec = copy.deepcopy(SPEC)
    # no obstacle's clearance exists when there are no obstacles: NaN for every run
    spec["base"]["obstacles"] = []
    spec["tune"].update({"objective": {"metric": "clearance_min_load", "statistic": "mean"}, "max_evaluations": 3})
    del spec["tune"]["out_of_sample"]
    p = slung("tune", write(tmp_path, spec, "nan.json"), "-o", tmp_path / "nan.h5")
    assert p.returncode == 3 and "not a number" in p.stderr, p.stderr
    assert (tmp_path / "nan.h5").exists()


def test_an_out_of_sample_check_too_large_with_the_grid_exits_2(tmp_path):
    spec = copy.deepcopy(SPEC)
    spec["grid"] = {"plant.inertia_scale": [0.9, 1.1]}  # doubles the check: 2 x 600,000 runs
    spec["tune"]["out_of_sample"] = {"samples": 600000, "seed": 9}
    p = slung("validate", write(tmp_path, spec))
    assert p.returncode == 2 and "`tune.out_of_sample.samples`" in p.stderr and "more than 1000000" in p.stderr, p.stderr


def test_a_spec_without_tune_is_refused(tmp_path):
    spec = copy.deepcopy(SPEC)
    del spec["tune"]
    p = slung("tune", write(tmp_path, spec), "-o", tmp_path / "o.h5")
    assert p.returncode == 2 and "no `tune` block" in p.stderr, p.stderr


def test_report_on_a_tune_file(tuned):
    d, out, _ = tuned
    p = slung("report", out, "-o", d / "report")
    assert p.returncode == 0, p.stderr
    summary = json.loads((d / "report" / "summary.json").read_text())
    with h5py.File(out, "r") as f:
        t = f["tune"]
        assert summary["tuning"]["best"] == int(t.attrs["best_candidate"])
        assert summary["tuning"]["objective"] == pytest.approx(t["objective"][int(t.attrs["best_candidate"])])
        assert summary["tuning"]["objective_out_of_sample"] == pytest.approx(t["out_of_sample"].attrs["objective"])
    assert {"tune_progress.png", "tune_candidates.png"} <= set(summary["figures"])
    assert "tuning" in summary["sections"]


@pytest.mark.skipif(bool(os.environ.get("SLUNG_MPIEXEC")), reason="built with MPI: test_mpi_tune.py runs it")
def test_several_tasks_without_mpi_are_refused(tmp_path):
    env = dict(os.environ, OMPI_COMM_WORLD_SIZE="2")
    p = subprocess.run([SLUNG, "tune", str(write(tmp_path, SPEC)), "-o", str(tmp_path / "o.h5")],
                       capture_output=True, text=True, timeout=60, env=env)
    assert p.returncode == 2 and "without MPI" in p.stderr, p.stderr
    assert not (tmp_path / "o.h5.ckpt").exists()


def test_validate_lists_the_search(tmp_path):
    p = slung("validate", write(tmp_path, SPEC))
    assert p.returncode == 0, p.stderr
    assert "minimize mean of tracking_rms by cobyla, at most 30 evaluations x 4 inner runs" in p.stdout, p.stdout
    assert "vary       control.nngdac.k in [4, 16] log, from 8" in p.stdout, p.stdout


def test_a_best_that_breaks_a_constraint_out_of_sample_exits_4_and_info_says_so(tmp_path):
    """The best candidate meets its constraint on the inner runs but not on
    the out-of-sample check: not a feasible best (exit 4), in the summary and
    in `slung info`; the same candidate with a bound both sides meet exits 0."""
    spec = copy.deepcopy(SPEC)
    spec["tune"]["vary"] = {"control.nngdac.k": {"bounds": [4, 16], "scale": "log"}}
    spec["tune"]["max_evaluations"] = 1  # the start point only: the bound cannot steer the search
    spec["tune"]["constraints"] = [{"metric": "tension_max", "statistic": "max", "max": 1e6}]
    loose = tmp_path / "loose.h5"
    p = slung("tune", write(tmp_path, spec, "loose.json"), "-o", loose, "-j", 2)
    assert p.returncode == 0, p.stderr
    with h5py.File(loose, "r") as f:
        inside = float(f["tune"].attrs["best_constraint.0"])
        outside = float(f["tune/out_of_sample"].attrs["constraint.0"])
    assert inside != outside
    # A bound between the two, on the side the inner runs meet.
    bound = {"min" if inside > outside else "max": 0.5 * (inside + outside)}
    spec["tune"]["constraints"] = [dict({"metric": "tension_max", "statistic": "max"}, **bound)]
    out = tmp_path / "breaks.h5"
    p = slung("tune", write(tmp_path, spec, "breaks.json"), "-o", out, "-j", 2)
    assert p.returncode == 4, p.stderr
    assert "NOT A FEASIBLE BEST" in p.stderr and "exit 4" in p.stderr, p.stderr
    with h5py.File(out, "r") as f:
        assert f["tune"].attrs["best_feasible"] == 1 and f["tune"].attrs["best_feasible_out_of_sample"] == 0
        assert f["tune"].attrs["best_holds.0"] == 1 and f["tune/out_of_sample"].attrs["holds.0"] == 0
    info = slung("info", out)
    assert info.returncode == 0, info.stderr
    assert "best: candidate 0 [control.nngdac.k = 8]" in info.stdout, info.stdout
    assert "(holds)" in info.stdout and "out of sample (BROKEN)" in info.stdout, info.stdout
    assert "NOT a feasible best: it breaks a constraint out of sample (exit 4)" in info.stdout, info.stdout
    info = slung("info", loose)
    assert "verdict: a feasible best (exit 0)" in info.stdout, info.stdout


def test_a_failure_rate_constraint_with_confidence_is_on_the_upper_limit(tmp_path):
    """Over 4 inner runs, 0 failures have the one-sided 95% upper limit 1 - 0.05^(1/4) = 0.527: a
    constraint of max 0.5 on it no candidate meets (the observed rate, 0, would), max 0.6 every one."""
    upper = 1 - 0.05 ** 0.25
    for bound, rc in ((0.5, 3), (0.6, 0)):
        spec = copy.deepcopy(SPEC)
        spec["tune"].update({"constraints": [{"metric": "failure_rate", "max": bound, "confidence": 0.95}],
                             "max_evaluations": 3})
        del spec["tune"]["out_of_sample"]
        out = tmp_path / ("c%g.h5" % bound)
        p = slung("tune", write(tmp_path, spec, "c%g.json" % bound), "-o", out)
        assert p.returncode == rc, p.stderr
        assert "failure_rate (upper 95% limit) = 0.527129 (0 of 4 failed: 0 [0, 0.602365], 95% interval)" in p.stderr, \
            p.stderr
        with h5py.File(out, "r") as f:
            assert f["status"][:].max() == 0, "a run failed: the limit is not the one of 0 of 4"
            c = f["tune"]["constraints"]["0"]
            assert np.allclose(c[:], upper, rtol=1e-12, atol=0)
            assert "failure_rate (upper 95% limit)" in c.attrs["description"]
            assert list(f["tune"]["feasible"][:]) == [int(rc == 0)] * len(c)
