"""slung from Python: one closed-loop run, sweeps, and their results files.

    import slung
    r = slung.simulate({})                    # the paper's first scenario (no obstacle); or a file
    sc = slung.scenario("sweeps/scenarios/paper_obstacle.json", overrides={"plant.load.mass": 0.3})
    r.status, r.metrics["tracking_settled_max"], r.trajectory["p_load"].shape
    path = slung.run("sweeps/ci_smoke.json", output="ci.h5", threads=2)
    runs = slung.load(path)                   # pandas: one row per run
    ds = slung.load(path, xarray=True)        # xarray: the same over `run`

Bad input raises ValueError (slung.InputError) with the message `slung`
prints. Runs integrate with the GIL released, so threads can run them side
by side. The file layout is docs/FILE_FORMAT.md.
"""
import json
import os
from dataclasses import dataclass

from . import _slung

__version__ = _slung.__version__
InputError = _slung.InputError  # a ValueError


@dataclass(frozen=True)
class Result:
    """One run. metrics and uub: {column: float} (MODEL.md §8, §9);
    trajectory: {name: numpy array} as /trajectories/<run>/ (t is (T,)),
    empty when not asked for; t_fail is NaN unless the run failed."""
    status: str
    message: str
    t_fail: float
    metrics: dict
    uub: dict
    trajectory: dict

    @property
    def ok(self):
        return self.status == "ok"


def _json_default(x):
    """numpy scalars and arrays in a scenario or spec dict."""
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError("%r is not JSON: use numbers, strings, lists and dicts" % (x,))


def _to_json(obj, what):
    try:
        return json.dumps(obj, allow_nan=False, default=_json_default)
    except (TypeError, ValueError) as e:  # NaN, Inf, objects JSON has no word for
        raise InputError("%s is not JSON: %s" % (what, e)) from None


def scenario(scenario, overrides=None):
    """The resolved scenario, every default filled in, as a dict: of a
    scenario file (a path) or dict, with `overrides` {"dotted.path": value}
    set as a sweep spec's `grid` sets them ("plant.load.mass",
    "obstacles.0.center", "plant.air.wind.0"). It is the dict `slung run`
    runs for that spec (a one-run file stores it as /params@scenario), and
    simulate() takes it. Bad input (unknown key, wrong type, a file that is
    not there) raises InputError with the CLI's message; an override's is
    named `overrides.<path>`."""
    overrides = {} if overrides is None else overrides
    if not isinstance(overrides, dict):
        raise TypeError("overrides: a dict {\"dotted.path\": value}, not %s" % type(overrides).__name__)
    text = _to_json(overrides, "overrides")
    if isinstance(scenario, (str, os.PathLike)):
        path = os.fspath(scenario)
        if not os.path.isfile(path):
            raise InputError("no such scenario file: %s" % path)
        out = _slung.resolve_scenario(path, True, text, os.getcwd())
    elif isinstance(scenario, dict):
        out = _slung.resolve_scenario(_to_json(scenario, "the scenario"), False, text, os.getcwd())
    else:
        raise TypeError("scenario: a dict or the path of a scenario file, not %s" % type(scenario).__name__)
    return json.loads(out)


def simulate(scenario, trajectory=True, every=1):
    """Run one scenario: a dict (any subset of keys; {} is the paper's
    first scenario, Figs. 5-9, without the obstacle: MODEL.md §10) or the
    path of a scenario file (sweeps/scenarios/paper_obstacle.json is the
    second, Figs. 10-14). scenario() adds overrides. Keeps every `every`-th
    sample of the trajectory unless trajectory=False."""
    if isinstance(scenario, (str, os.PathLike)):
        fields = _slung.simulate_file(os.fspath(scenario), trajectory, every)
    elif isinstance(scenario, dict):
        fields = _slung.simulate_json(_to_json(scenario, "the scenario"), trajectory, every)
    else:
        raise TypeError("scenario: a dict or the path of a scenario file, not %s" % type(scenario).__name__)
    return Result(**fields)


def run(spec, output=None, threads=None, overwrite=False, resume=False):
    """Run a sweep spec (a dict, or the path of a spec file) as `slung run`
    does, and return the path of the results file: `output`, else the
    spec's output.file, else <name>.h5. threads: None for OpenMP's default.
    A dict's base_file is relative to the current directory."""
    output = os.fspath(output) if output is not None else ""
    if threads is not None and int(threads) < 1:
        raise InputError("`threads`: must be >= 1")
    threads = 0 if threads is None else int(threads)  # 0: OpenMP's default (RunnerOptions)
    if isinstance(spec, (str, os.PathLike)):
        return _slung.run_file(os.fspath(spec), output, threads, overwrite, resume)
    if isinstance(spec, dict):
        return _slung.run_json(_to_json(spec, "the spec"), os.getcwd(), output, threads, overwrite, resume)
    raise TypeError("spec: a dict or the path of a spec file, not %s" % type(spec).__name__)


def load(path, xarray=False):
    """The runs of a results file: a pandas DataFrame indexed by `run`, one
    row per run, with status (categorical), status_message, t_fail, seed,
    every /params column (dotted path; vectors as path.0, path.1, ...),
    then the metric and UUB columns. attrs: units, the file's attributes.
    xarray=True: an xarray Dataset over `run` with the same variables."""
    import pandas as pd

    from . import _resultsfile  # analysis/slung_analysis/resultsfile.py: the one reader

    try:
        with _resultsfile.open_file(path) as f:  # its checksums verified, as `slung` does
            if "metrics" not in f:
                raise InputError("%s: not a slung results file (no /status or /metrics)" % path)
            run_index = pd.Index(f["run"][()], name="run")
            cols, status_names = _resultsfile.read_columns(f)
            file_attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    except _resultsfile.InputFileError as e:
        raise InputError(str(e)) from None
    data = {k: v for k, (v, _) in cols.items()}
    data["status"] = pd.Categorical(data["status"], categories=status_names)
    frame = pd.DataFrame(data, index=run_index)
    units = {k: u for k, (_, u) in cols.items() if u}
    if not xarray:
        frame.attrs.update(file_attrs)
        frame.attrs["units"] = units
        return frame
    ds = frame.to_xarray()
    ds.attrs.update({k: v for k, v in file_attrs.items() if not isinstance(v, dict)})
    for name, u in units.items():
        ds[name].attrs["units"] = u
    return ds
