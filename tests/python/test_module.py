"""The Python package slung (python/): simulate reproduces `slung sim` bit for
bit, a Python loop of simulate calls reproduces the C++ sweep, load returns
the rows of a sweep with their dtypes, and bad input raises ValueError with
the CLI's message. ctest sets SLUNG_PYTHON_MODULE=1 and PYTHONPATH when the
module is built; otherwise every test is skipped."""
import json
import os
import re
import subprocess
import threading
import time

import h5py
import numpy as np
import pytest

if not os.environ.get("SLUNG_PYTHON_MODULE"):
    pytest.skip("the Python module is not built (pybind11 not found or SLUNG_BUILD_PYTHON=OFF)",
                allow_module_level=True)
import slung  # noqa: E402  (after the skip: without the module there is nothing to import)

SLUNG = os.environ.get("SLUNG_BINARY")
SHORT = {"integration": {"t_end": 3}}
MASSES = [0.1, 0.25]


def cli(*args, cwd=None):
    assert SLUNG, "SLUNG_BINARY is not set (run through ctest)"
    return subprocess.run([SLUNG, *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd)


def same_bits(a, b):
    """Equal doubles, NaN where NaN (nothing tolerated)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def nondeterministic(group):
    return {k for k in group if group[k].attrs.get("nondeterministic", 0)}


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    """`slung sim {}` (the paper's scenario) and slung.simulate({})."""
    d = tmp_path_factory.mktemp("paper")
    (d / "paper.json").write_text("{}\n")
    p = cli("sim", d / "paper.json", "-o", d / "paper.h5")
    assert p.returncode == 0, p.stdout + p.stderr
    return h5py.File(d / "paper.h5", "r"), slung.simulate({})


def test_simulate_reproduces_the_cli_bit_for_bit(paper):
    f, r = paper
    assert r.status == "ok" and r.ok
    for group, values in (("metrics", r.metrics), ("uub", r.uub)):
        names = json.loads(f[group].attrs["columns"])
        assert list(values) == names
        for name in set(names) - nondeterministic(f[group]):
            assert same_bits(values[name], f[group][name][0]), (group, name, values[name], f[group][name][0])
        assert all(isinstance(v, float) for v in values.values())


def _documented_names(heading, next_heading):
    source = os.environ.get("SLUNG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
    with open(os.path.join(source, "docs", "MODEL.md"), encoding="utf-8") as f:
        text = f.read()
    section = text[text.index(heading):text.index(next_heading)]
    return set(re.findall(r"`([A-Za-z_0-9<>]+)`", section))


def test_every_metric_and_uub_column_is_documented(paper):
    """docs/MODEL.md §8 names every metric (per-UAV and per-pair ones by their
    pattern) and §9 every /uub column."""
    _, r = paper
    metrics = _documented_names("## 8. Metrics", "## 9. UUB bound")
    pattern = {re.sub(r"_uav\d+$", "_uav<i>", re.sub(r"_\d\d$", "_<ij>", name)) for name in r.metrics}
    assert sorted(pattern - metrics) == []
    assert sorted(set(r.uub) - _documented_names("## 9. UUB bound", "## 10.")) == []


def test_trajectory_has_the_file_names_shapes_and_values(paper):
    f, r = paper
    group = f["trajectories/0"]
    assert sorted(r.trajectory) == sorted(group)
    for name, array in r.trajectory.items():
        assert isinstance(array, np.ndarray) and array.dtype == np.float64, name
        assert same_bits(array, group[name][()]), name


def test_a_python_loop_of_simulate_matches_the_cpp_sweep(tmp_path):
    spec = {"name": "loop", "base": SHORT, "grid": {"plant.load.mass": MASSES}}
    (tmp_path / "loop.json").write_text(json.dumps(spec))
    p = cli("run", tmp_path / "loop.json", "-o", tmp_path / "loop.h5", "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    with h5py.File(tmp_path / "loop.h5", "r") as f:
        skip = nondeterministic(f["metrics"])
        for i, mass in enumerate(MASSES):
            r = slung.simulate({**SHORT, "plant": {"load": {"mass": mass}}}, trajectory=False)
            assert r.trajectory == {}
            for name in set(r.metrics) - skip:
                assert same_bits(r.metrics[name], f["metrics"][name][i]), (mass, name)
            for name in r.uub:
                assert same_bits(r.uub[name], f["uub"][name][i]), (mass, name)


def test_threads_running_simulate_get_the_serial_results():
    scenarios = [{**SHORT, "plant": {"load": {"mass": m}}} for m in MASSES]
    serial = [slung.simulate(s, trajectory=False).metrics for s in scenarios]
    threaded = [None] * len(scenarios)

    def work(k):
        threaded[k] = slung.simulate(scenarios[k], trajectory=False).metrics

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(scenarios))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(serial, threaded):
        assert [k for k in a if k != "wall_seconds" and not same_bits(a[k], b[k])] == []


def test_simulate_releases_the_gil():
    """While one thread integrates, another runs Python: in the middle half of
    a long simulate call (many of Python's 5 ms switch intervals) the main
    thread keeps counting. Held, it could not run there at all."""
    window = {}

    def work():
        window["t0"] = time.perf_counter()
        slung.simulate({"integration": {"t_end": 600}}, trajectory=False)  # ≈ 0.1 s: 120 s took < 20 ms
        window["t1"] = time.perf_counter()

    worker = threading.Thread(target=work)
    stamps = []
    worker.start()
    while worker.is_alive():
        stamps.append(time.perf_counter())
    worker.join()
    t0, t1 = window["t0"], window["t1"]
    assert t1 - t0 > 0.02, "the call is too short to tell"
    inside = sum(1 for t in stamps if t0 + 0.25 * (t1 - t0) < t < t1 - 0.25 * (t1 - t0))
    assert inside >= 10, (inside, t1 - t0)


def test_run_without_output_writes_the_specs_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = {"name": "default_out", "base": SHORT, "grid": {"plant.load.mass": MASSES[:1]},
            "output": {"file": "out/here.h5"}}
    path = slung.run(spec)
    assert os.path.samefile(path, tmp_path / "out" / "here.h5")
    assert len(slung.load(path)) == 1


def test_run_of_a_tuning_spec_runs_its_design_as_the_cli_does(tmp_path):
    # the tune layer is linked into the module: its block is known, and `run` runs the inner design
    spec = {"name": "with_tune", "base": SHORT, "grid": {"plant.load.mass": MASSES[:2]},
            "tune": {"vary": {"control.nngdac.k": {"bounds": [2, 16]}},
                     "objective": {"metric": "tracking_rms", "statistic": "mean"}, "max_evaluations": 2}}
    (tmp_path / "with_tune.json").write_text(json.dumps(spec))
    path = slung.run(spec, output=tmp_path / "module.h5")
    cli = subprocess.run([os.environ["SLUNG_BINARY"], "run", tmp_path / "with_tune.json", "-o", tmp_path / "cli.h5"],
                         capture_output=True, text=True, timeout=300)
    assert cli.returncode == 0, cli.stdout + cli.stderr
    with h5py.File(path, "r") as a, h5py.File(tmp_path / "cli.h5", "r") as b:
        assert a["status"].shape == b["status"].shape == (2,)
        np.testing.assert_array_equal(a["metrics/tracking_rms"][()], b["metrics/tracking_rms"][()])


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    spec = {"name": "small", "seed": 3,
            "base": {**SHORT, "obstacles": [{"center": [8.2, 7.4, 9], "radius": 0.5}]},
            "grid": {"plant.load.mass": MASSES, "control.nngdac.k": [4, 8]}}
    path = slung.run(spec, output=d / "small.h5", threads=2)
    assert path == str(d / "small.h5")
    return path


def test_load_returns_one_row_per_run_with_its_dtypes(sweep):
    runs = slung.load(sweep)
    with h5py.File(sweep, "r") as f:
        n = f["run"].shape[0]
        assert n == 4 and list(runs.index) == list(f["run"][()]) and runs.index.name == "run"
        assert str(runs["status"].dtype) == "category"
        assert list(runs["status"].cat.categories)[:2] == ["ok", "diverged"]
        assert list(runs["status"]) == ["ok"] * n
        assert runs["seed"].dtype == np.uint64 and list(runs["seed"]) == list(f["seed"][()])
        assert runs["status_message"].dtype == object
        for name in json.loads(f["metrics"].attrs["columns"]) + json.loads(f["uub"].attrs["columns"]):
            assert runs[name].dtype == np.float64, name
        assert same_bits(runs["tracking_rms"], f["metrics/tracking_rms"][()])
        assert sorted(set(runs["plant.load.mass"])) == MASSES
        assert runs["control.nngdac.k"].dtype == f["params/control.nngdac.k"].dtype
        center = f["params/obstacles.0.center"][()]
        assert center.shape == (n, 3)
        for k in range(3):
            assert same_bits(runs["obstacles.0.center.%d" % k], center[:, k])
        kinds = {f["params"][p].dtype.kind for p in f["params"]}
        assert "u" in kinds and any(runs[c].dtype == bool for c in runs.columns)  # uint8 -> bool
    assert runs.attrs["units"]["tracking_rms"] == "m"
    assert runs.attrs["spec_name"] == "small"


def test_load_xarray_is_a_dataset_over_run(sweep):
    ds = slung.load(sweep, xarray=True)
    assert dict(ds.sizes) == {"run": 4}
    assert ds["tracking_rms"].dims == ("run",)
    assert ds["tracking_rms"].attrs["units"] == "m"
    assert same_bits(ds["tracking_rms"].values, slung.load(sweep)["tracking_rms"].values)


def cli_error(*args):
    p = cli(*args)
    assert p.returncode == 2, p.stdout + p.stderr
    prefix = "slung: error: "
    assert p.stderr.startswith(prefix), p.stderr
    return p.stderr[len(prefix):].rstrip("\n")


@pytest.mark.parametrize("scenario", [
    {"plant": {"load": {"mas": 0.2}}},            # unknown key: the nearest known one is named
    {"plant": {"load": {"mass": -1}}},            # out of range
    {"integration": {"t_end": "long"}},           # wrong type
])
def test_bad_scenarios_raise_the_clis_message(tmp_path, scenario):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(scenario))
    message = cli_error("sim", path, "-o", tmp_path / "bad.h5")
    with pytest.raises(ValueError) as e:
        slung.simulate(str(path))
    assert str(e.value) == message
    with pytest.raises(ValueError) as e:  # a dict: the same words, no file name
        slung.simulate(scenario)
    assert str(e.value) in message


def test_a_bad_spec_raises_the_clis_message(tmp_path):
    path = tmp_path / "spec.json"
    path.write_text(json.dumps({"name": "bad", "base": SHORT, "grid": {"plant.load.mass": []}}))
    message = cli_error("run", path, "-o", tmp_path / "bad.h5")
    with pytest.raises(ValueError) as e:
        slung.run(str(path), output=tmp_path / "bad.h5")
    assert str(e.value) == message
    assert not (tmp_path / "bad.h5").exists()


def test_other_bad_input_raises_value_error(tmp_path):
    with pytest.raises(ValueError, match="no such results file"):
        slung.load(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("not HDF5")
    with pytest.raises(ValueError, match="cannot open"):
        slung.load(tmp_path / "text.h5")
    with pytest.raises(ValueError):
        slung.simulate({"integration": {"t_end": float("nan")}})
    with pytest.raises(TypeError):
        slung.simulate(42)
    with pytest.raises(ValueError, match="threads"):
        slung.run({"name": "x", "base": SHORT}, output=tmp_path / "x.h5", threads=0)
    assert not (tmp_path / "x.h5").exists()


PAPER_OBSTACLE = os.path.join(os.environ.get("SLUNG_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", "..")),
                              "sweeps", "scenarios", "paper_obstacle.json")
OVERRIDES = {"plant.load.mass": 0.3, "obstacles.0.center": [8.0, 7.0, 9.5], "plant.air.wind.1": 0.4,
             "control.nngdac.k": 10, "integration.t_end": 1}


def test_scenario_with_overrides_equals_the_clis_resolved_scenario(tmp_path):
    """slung.scenario(file, overrides) is the scenario `slung run` resolves for the spec that sets the
    same dotted paths on that file (its one-run file stores it as /params@scenario)."""
    spec = {"name": "one", "base_file": os.path.abspath(PAPER_OBSTACLE),
            "grid": {path: [value] for path, value in OVERRIDES.items()}}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    p = cli("run", tmp_path / "spec.json", "-o", tmp_path / "one.h5", "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    with h5py.File(tmp_path / "one.h5", "r") as f:
        from_cli = json.loads(f["params"].attrs["scenario"])
    sc = slung.scenario(PAPER_OBSTACLE, overrides=OVERRIDES)
    assert sc == from_cli
    assert sc["plant"]["load"]["mass"] == 0.3 and sc["obstacles"][0]["center"] == [8.0, 7.0, 9.5]
    assert sc["plant"]["air"]["wind"][1] == 0.4 and sc["n_uav"] == 2 and "formation" in sc
    with open(PAPER_OBSTACLE) as fh:  # a dict gives the same; a resolved scenario resolves to itself
        assert slung.scenario(json.load(fh), OVERRIDES) == sc
    assert slung.scenario(sc) == sc
    assert slung.scenario(PAPER_OBSTACLE) == slung.scenario(PAPER_OBSTACLE, {}) != sc
    # and it runs as the CLI ran it
    r = slung.simulate(sc, trajectory=False)
    with h5py.File(tmp_path / "one.h5", "r") as f:
        assert same_bits(r.metrics["tracking_rms"], f["metrics/tracking_rms"][0])


def test_scenario_errors_are_the_clis(tmp_path):
    spec = {"name": "bad", "base_file": os.path.abspath(PAPER_OBSTACLE), "grid": {"plant.load.mas": [0.3]}}
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    message = cli_error("run", tmp_path / "spec.json", "-o", tmp_path / "bad.h5")
    assert "`grid.plant.load.mas`" in message and "did you mean `plant.load.mass`" in message
    with pytest.raises(ValueError) as e:
        slung.scenario(PAPER_OBSTACLE, overrides={"plant.load.mas": 0.3})
    assert "`overrides.plant.load.mas`" in str(e.value)
    assert str(e.value).replace("`overrides.", "`grid.").split(": ", 1)[1] == message.split(": ", 1)[1]
    # a value out of range: the words `slung sim` uses for that scenario file
    bad = tmp_path / "heavy.json"
    bad.write_text(json.dumps({"plant": {"load": {"mass": -1}}}))
    message = cli_error("sim", bad, "-o", tmp_path / "heavy.h5")
    with pytest.raises(ValueError) as e:
        slung.scenario(str(bad))
    assert str(e.value) == message
    with pytest.raises(ValueError) as e:
        slung.scenario({}, overrides={"plant.load.mass": -1})
    assert "`plant.load.mass`: must be > 0 (got -1)" in str(e.value)
    with pytest.raises(ValueError, match="no such scenario file"):
        slung.scenario(tmp_path / "missing.json")
    with pytest.raises(TypeError):
        slung.scenario({}, overrides=[("plant.load.mass", 1)])
