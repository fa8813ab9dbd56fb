"""The results file of `slung run` / `slung sim` read with h5py and pandas
(docs/FILE_FORMAT.md): layout, dimension scale, enum, units, DataFrames;
`slung info` and `slung replay` on it."""
import json
import os
import subprocess

import h5py
import numpy as np
import pandas as pd
import pytest

SLUNG = os.environ.get("SLUNG_BINARY")


def slung(*args, check=True):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    p = subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=300)
    if check and p.returncode != 0:
        raise AssertionError("slung %s: exit %d\n%s\n%s" % (" ".join(map(str, args)), p.returncode, p.stdout, p.stderr))
    return p


SPEC = {
    "name": "py_sweep_file",
    "base": {"integration": {"t_end": 2.0}, "obstacles": [{"center": [8.2, 7.4, 9.0]}]},
    "grid": {"plant.load.mass": [0.1, 0.3]},
    "random": {"samples": 3, "method": "sobol", "seed": 1,
               "vary": {"control.nngdac.k": {"uniform": [6, 10]},
                        "obstacles.0.center": {"normal": {"mean": [8.2, 7.4, 9.0], "std": 0.3}}}},
    "output": {"trajectories": {"runs": "first:2", "every": 5}},
}


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    spec = d / "spec.json"
    spec.write_text(json.dumps(SPEC))
    out = d / "out.h5"
    p = slung("run", spec, "-o", out, "-j", 2)
    assert "slung info" in p.stderr, p.stderr  # the summary says how to look at it
    return out, spec


def test_pandas_dataframe_of_metrics_and_params(sweep_file):
    out, _ = sweep_file
    with h5py.File(out, "r") as f:
        n = int(f.attrs["n_runs"])
        assert n == 6
        df = pd.DataFrame({k: f["metrics"][k][:] for k in f["metrics"]})
        assert df.shape[0] == n and df.shape[1] > 30
        assert df["tracking_rms"].notna().all()
        params = {k: f["params"][k][:] for k in f["params"] if f["params"][k].ndim == 1}
        pdf = pd.DataFrame(params)
        assert sorted(set(pdf["plant.load.mass"])) == [0.1, 0.3]
        assert f["params/obstacles.0.center"].shape == (n, 3)
        # 3 design rows, repeated for each grid point (runs = grid x samples)
        assert len(set(map(tuple, f["params/obstacles.0.center"][:]))) == 3
        uub = pd.DataFrame({k: f["uub"][k][:] for k in f["uub"]})
        assert "B_s" in uub and uub.shape[0] == n


def test_layout_contract(sweep_file):
    out, _ = sweep_file
    with h5py.File(out, "r") as f:
        a = f.attrs
        assert int(a["format_version"]) == 2
        assert open(out, "rb").read(16) == b"SLUNG-CHECKSUM 1"  # the user block h5py skips
        for key in ("tool_version", "git_sha", "spec", "spec_hash", "spec_name", "created", "threads", "ranks",
                    "n_runs", "n_ok", "n_failed", "n_uav", "varied_params"):
            assert key in a, key
        spec = json.loads(a["spec"])
        assert spec["name"] == "py_sweep_file"
        assert set(json.loads(a["varied_params"])) == {"control.nngdac.k", "obstacles.0.center", "plant.load.mass"}
        assert int(a["n_ok"]) + int(a["n_failed"]) == int(a["n_runs"])
        assert list(f["run"][:]) == list(range(6))
        # dimension scale `run` on every per-run dataset
        for name in ("status", "seed", "t_fail", "status_message", "metrics/tracking_rms", "uub/B_s",
                     "params/plant.load.mass", "params/obstacles.0.center"):
            ds = f[name]
            assert ds.dims[0].keys() == ["run"], name
            assert ds.chunks is not None and ds.compression == "gzip", name
            assert "units" in ds.attrs and "description" in ds.attrs, name
        assert f["params/plant.load.mass"].attrs["units"] in ("kg", b"kg")
        mapping = h5py.check_enum_dtype(f["status"].dtype)
        assert mapping == {"ok": 0, "diverged": 1, "collided": 2, "step_failed": 3, "timeout": 4,
                           "cable_overstretched": 5, "invalid": 6, "not_run": 7, "flipped": 8,
                           "not_delivered": 9}  # codes fixed: new statuses go at the end
        assert f["seed"].dtype == np.uint64
        assert f["metrics/wall_seconds"].attrs["nondeterministic"] == 1
        assert sorted(f["trajectories"].keys(), key=int) == ["0", "1"]
        g = f["trajectories/1"]
        T = g["t"].shape[0]
        assert g["p_uav"].shape == (T, 2, 3) and g["p_load"].shape == (T, 3) and g["tension"].shape == (T, 2)
        assert np.allclose(np.diff(g["t"][:]), 0.05)  # dt_out 0.01, every 5
        assert int(g.attrs["run"]) == 1


def test_info_and_replay(sweep_file, tmp_path):
    out, _ = sweep_file
    p = slung("info", out)
    assert "status:" in p.stdout and "plant.load.mass" in p.stdout and "tracking_settled_max" in p.stdout
    rep = tmp_path / "rep.h5"
    p = slung("replay", out, "--run", 4, "-o", rep)
    assert "identical to the stored row: yes" in p.stdout, p.stdout
    with h5py.File(rep, "r") as r, h5py.File(out, "r") as f:
        assert int(r.attrs["n_runs"]) == 1 and list(r["run"][:]) == [4]
        assert "4" in r["trajectories"]
        for k in f["metrics"]:
            if f["metrics"][k].attrs.get("nondeterministic", 0) == 1:
                continue
            assert r["metrics"][k][0].tobytes() == f["metrics"][k][4].tobytes(), k
    p = slung("replay", out, "--run", 99, "-o", tmp_path / "x.h5", check=False)
    assert p.returncode == 2 and "out of range" in p.stderr


def test_sim_writes_the_same_layout_with_one_run(tmp_path):
    sc = tmp_path / "sc.json"
    sc.write_text(json.dumps({"integration": {"t_end": 2.0}}))
    out = tmp_path / "run.h5"
    p = slung("sim", sc, "-o", out)
    assert "status:" in p.stdout and "B_s" in p.stdout
    with h5py.File(out, "r") as f:
        assert int(f.attrs["n_runs"]) == 1
        spec = json.loads(f.attrs["spec"])
        assert "base" in spec and spec["base"]["integration"]["t_end"] == 2.0
        g = f["trajectories/0"]
        T = g["t"].shape[0]
        assert T == 201
        for name, shape in (("p_uav", (T, 2, 3)), ("v_uav", (T, 2, 3)), ("euler", (T, 2, 3)),
                            ("euler_cmd", (T, 2, 3)), ("p_load", (T, 3)), ("tension", (T, 2)), ("p_ref", (T, 3))):
            assert g[name].shape == shape, name
            assert "units" in g[name].attrs
        assert f["params/integration.t_end"][0] == 2.0
    # an existing output is never overwritten without --overwrite
    p = slung("sim", sc, "-o", out, check=False)
    assert p.returncode == 2 and "--overwrite" in p.stderr
    # the sim file replays too
    p = slung("replay", out, "--run", 0, "-o", tmp_path / "again.h5")
    assert "yes" in p.stdout


def test_a_derived_input_keeps_its_params_column(tmp_path):
    # plant.load.cable_angle_deg is replaced by the cable lengths when a run's
    # scenario is resolved; every file that holds the run (run, shards + merge,
    # replay) must still hold the angle the user varied, integer or not.
    spec = tmp_path / "angle.json"
    angles = [20, 30.5, 45]
    spec.write_text(json.dumps({
        "name": "py_cable_angle",
        "base": {"integration": {"t_end": 1.0}},
        "grid": {"plant.load.cable_angle_deg": angles, "control.rbf.neurons": [9, 16]},
    }))
    out = tmp_path / "angle.h5"
    slung("run", spec, "-o", out, "-j", 2)
    for k in (1, 2):
        slung("run", spec, "-o", tmp_path / ("s%d.h5" % k), "--shard", "%d/2" % k, "-j", 1)
    merged = tmp_path / "merged.h5"
    slung("merge", tmp_path / "s1.h5", tmp_path / "s2.h5", "-o", merged)
    replayed = tmp_path / "replayed.h5"
    slung("replay", out, "--run", 1, "-o", replayed)
    with h5py.File(out, "r") as f, h5py.File(merged, "r") as g, h5py.File(replayed, "r") as h:
        angle = f["params/plant.load.cable_angle_deg"]
        assert sorted(set(angle[:])) == angles
        assert angle.attrs["units"] in ("deg", b"deg")
        length = f["params/plant.load.cable_length"][:]  # (n, 2): separation 1 m
        np.testing.assert_allclose(length[:, 0], 0.5 / np.sin(np.radians(angle[:])), rtol=1e-12)
        for name in f["params"]:
            np.testing.assert_array_equal(g["params"][name][()], f["params"][name][()], err_msg=name)
        assert h["params/plant.load.cable_angle_deg"][0] == angle[1]
        assert h["params/control.rbf.neurons"][0] == f["params/control.rbf.neurons"][1]


def test_a_replayed_saltelli_run_runs_again_from_its_stored_scenario(tmp_path):
    # A Saltelli run's /params hold the design's bookkeeping (_saltelli.sample,
    # _saltelli.block); the one-run file's scenario text must still be a
    # scenario `slung sim` takes, giving the same metrics.
    spec = tmp_path / "saltelli.json"
    spec.write_text(json.dumps({
        "name": "py_saltelli_replay",
        "base": {"integration": {"t_end": 1.0}},
        "random": {"samples": 2, "method": "saltelli", "seed": 3,
                   "vary": {"plant.load.mass": {"uniform": [0.15, 0.25]},
                            "control.nngdac.k": {"uniform": [7, 9]}}},
    }))
    out = tmp_path / "saltelli.h5"
    slung("run", spec, "-o", out, "-j", 2)
    replayed = tmp_path / "replayed.h5"
    slung("replay", out, "--run", 3, "-o", replayed)
    with h5py.File(replayed, "r") as h:
        assert "_saltelli.block" in h["params"]
        text = h["params"].attrs["scenario"]
        assert "_saltelli" not in text
        (tmp_path / "again.json").write_text(text)
        before = h["metrics/tracking_rms"][0]
    slung("sim", tmp_path / "again.json", "-o", tmp_path / "again.h5")
    with h5py.File(tmp_path / "again.h5", "r") as g:
        assert g["metrics/tracking_rms"][0] == before
