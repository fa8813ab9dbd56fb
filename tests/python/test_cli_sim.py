"""`slung sim` from the command line (the closed-loop simulator): `{}` runs
and writes the one-run layout h5py reads; every bad-input class exits 2 before
anything runs, with a message naming the problem; the embedded default sweep
is sweeps/default.json."""
import json
import os
import re
import subprocess

import h5py
import numpy as np
import pytest

SLUNG = os.environ.get("SLUNG_BINARY")
SOURCE = os.environ.get("SLUNG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))


def slung(*args, cwd=None):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    return subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd)


@pytest.fixture(scope="module")
def empty_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    (d / "empty.json").write_text("{}\n")
    p = slung("sim", d / "empty.json", "-o", d / "run.h5")
    assert p.returncode == 0, p.stdout + p.stderr
    return d, p


def test_empty_scenario_runs_and_prints_the_summary(empty_run):
    _, p = empty_run
    assert re.search(r"status: ok", p.stdout), p.stdout
    for key in ("tracking_settled_max", "distance_min", "liftoff_time", "B_s", "conditions_hold", "wrote"):
        assert key in p.stdout, key


def test_one_run_file_has_the_contract_layout(empty_run):
    d, _ = empty_run
    with h5py.File(d / "run.h5", "r") as f:
        for a in ("tool_version", "git_sha", "spec", "spec_hash"):
            assert a in f.attrs, a
        assert f["status"].shape == (1,)
        assert h5py.check_enum_dtype(f["status"].dtype)["ok"] == f["status"][0]
        assert f["params/plant.load.mass"][0] == 0.2  # the paper's default, filled in
        assert f["params/plant.load.mass"].attrs["units"] == "kg"
        scenario = json.loads(f["params"].attrs["scenario"])
        assert scenario["plant"]["load"]["mass"] == 0.2
        assert "units" in f["metrics/tracking_settled_max"].attrs
        assert "B_s" in f["uub"] and "conditions_hold" in f["uub"]
        tr = f["trajectories/0"]
        t = tr["t"][:]
        T = t.size
        n = 2
        shapes = {"p_uav": (T, n, 3), "v_uav": (T, n, 3), "euler": (T, n, 3), "euler_cmd": (T, n, 3),
                  "p_load": (T, 3), "tension": (T, n), "p_ref": (T, 3)}
        for name, shape in shapes.items():
            assert tr[name].shape == shape, name
            assert "units" in tr[name].attrs, name
        dt = np.diff(t)
        assert np.allclose(dt, scenario["integration"]["dt_out"])  # observer at dt_out
        assert t[-1] == pytest.approx(scenario["integration"]["t_end"])
        # Starts on the ground, ends near the paper's goal.
        assert tr["p_load"][0, 2] <= 0.0 + 1e-9
        assert np.linalg.norm(tr["p_uav"][-1, 0] - np.array([15, 15, 15])) < 0.05


def test_stored_scenario_runs_again_with_the_same_metrics(empty_run, tmp_path):
    d, _ = empty_run
    with h5py.File(d / "run.h5", "r") as f:
        (tmp_path / "again.json").write_text(f["params"].attrs["scenario"])
        before = f["metrics/tracking_settled_max"][0]
    p = slung("sim", tmp_path / "again.json", "-o", tmp_path / "again.h5")
    assert p.returncode == 0, p.stderr
    with h5py.File(tmp_path / "again.h5", "r") as f:
        assert f["metrics/tracking_settled_max"][0] == before


BAD = [
    ("unknown_key", {"plant": {"load": {"mas": 0.2}}}, r"unknown key `plant\.load\.mas`.*did you mean `mass`"),
    ("wrong_type", {"plant": {"load": {"mass": "heavy"}}}, r"`plant\.load\.mass`: expected a number"),
    ("negative_mass", {"plant": {"load": {"mass": -0.2}}}, r"`plant\.load\.mass`: must be > 0"),
    ("zero_cable", {"plant": {"load": {"cable_length": 0}}}, r"`plant\.load\.cable_length`: must be > 0"),
    ("rho_obs_small", {"control": {"apf": {"rho_obs": 0.5}}}, r"`control\.apf\.rho_obs`: must exceed .*distance"),
    ("unreachable", {"n_uav": 3, "graph": {"adjacency": [[0, 1, 0], [1, 0, 0], [0, 0, 0]], "pinning": [1, 0, 0]}},
     r"UAV 3 cannot be reached from a pinned UAV"),
]


@pytest.mark.parametrize("name,scenario,message", BAD, ids=[b[0] for b in BAD])
def test_bad_scenario_exits_2_naming_the_problem_and_writes_nothing(tmp_path, name, scenario, message):
    (tmp_path / "bad.json").write_text(json.dumps(scenario))
    p = slung("sim", tmp_path / "bad.json", "-o", tmp_path / "bad.h5")
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert re.search(message, p.stderr), p.stderr
    assert "bad.json" in p.stderr  # names the file
    assert not (tmp_path / "bad.h5").exists()


def test_malformed_json_exits_2_with_line_and_column(tmp_path):
    (tmp_path / "bad.json").write_text('{"n_uav": 2,\n')
    p = slung("sim", tmp_path / "bad.json", "-o", tmp_path / "bad.h5")
    assert p.returncode == 2
    assert re.search(r"bad\.json:\d+:\d+: malformed JSON", p.stderr), p.stderr


def test_embedded_default_sweep_is_sweeps_default_json(tmp_path):
    dry = slung("run", "--dry-run", cwd=tmp_path)
    assert dry.returncode == 0, dry.stderr
    shipped = slung("validate", os.path.join(SOURCE, "sweeps", "default.json"))
    assert shipped.returncode == 0, shipped.stderr
    hash_embedded = re.search(r"hash ([0-9a-f]+)", dry.stdout).group(1)
    hash_shipped = re.search(r"spec hash:\s+([0-9a-f]+)", shipped.stdout).group(1)
    assert hash_embedded == hash_shipped
    assert "results/default.h5" in dry.stdout


@pytest.mark.parametrize("args", [
    lambda long: ["sim", long],                       # CLI11's own check (the file does not exist)
    lambda long: ["run", long],                       # the spec cannot be read
    lambda long: ["sim", "{SCENARIO}", "-o", long],   # the output's parent cannot be made
])
def test_a_5000_character_path_is_shortened_in_the_message(tmp_path, args):
    (tmp_path / "empty.json").write_text("{}")
    long = str(tmp_path / ("d" * 200)) + "/" + "/".join(["x" * 240] * 20) + "/f.json"
    assert len(long) > 5000
    argv = [str(tmp_path / "empty.json") if a == "{SCENARIO}" else a for a in args(long)]
    p = slung(*argv)
    assert p.returncode == 2, p.stderr
    assert len(p.stderr) < 1500 and "characters)" in p.stderr and long not in p.stderr, p.stderr[:2000]


@pytest.mark.parametrize("load,status,words", [
    # 0.68 kg at 46.5°: the rotors clamped 90% of the time, the load dragged 59 m from the goal
    ({"mass": 0.68, "cable_angle_deg": 46.5}, "not_delivered",
     r"settled tracking error 59\.\d+ m > metrics\.delivery_error_max 1 m"),
    ({"mass": 1.0}, "flipped", r"UAV \d flipped: its tilt passed 90° at t = [\d.]+ s"),
])
def test_a_load_too_heavy_to_deliver_is_not_ok(tmp_path, load, status, words):
    """The simulator decides: a run that does not deliver the load fails, in slung's words."""
    with open(os.path.join(SOURCE, "sweeps", "scenarios", "paper_obstacle.json")) as fh:
        sc = json.load(fh)
    sc.setdefault("plant", {}).setdefault("load", {}).update(load)
    (tmp_path / "heavy.json").write_text(json.dumps(sc))
    p = slung("sim", tmp_path / "heavy.json", "-o", tmp_path / "heavy.h5", "--no-trajectory")
    assert p.returncode == 0, p.stdout + p.stderr
    assert re.search(r"^status: %s\b" % status, p.stdout, re.M), p.stdout
    assert re.search(words, p.stdout), p.stdout
    with h5py.File(tmp_path / "heavy.h5", "r") as f:
        names = {v: k for k, v in h5py.check_enum_dtype(f["status"].dtype).items()}
        assert names[int(f["status"][0])] == status
        assert f.attrs["n_ok"] == 0 and f.attrs["n_failed"] == 1
        if status == "flipped":  # ended at the located flip: the tilt is 90° there
            assert f["metrics/tilt_max"][0] == pytest.approx(np.pi / 2, abs=1e-6)
