"""Load a slung results file (sweep or single run) into plain numpy arrays.

Layout: the HDF5 contract in docs/FILE_FORMAT.md (n_runs rows; /params,
/metrics, /uub, /status enum, /status_message, /seed, /trajectories/<run>).
"""
import json

import h5py
import numpy as np

from . import columns
from .resultsfile import InputFileError, failed_mask, open_file, status_names, statuses  # noqa: F401


def _text(v):
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray) and v.shape == ():
        return _text(v[()])
    return str(v)


def _json_attr(attrs, key, default):
    if key not in attrs:
        return default
    try:
        return json.loads(_text(attrs[key]))
    except (ValueError, TypeError):
        return default


def _num_attr(attrs, key):
    try:
        return float(attrs[key])
    except (KeyError, TypeError, ValueError):
        return float("nan")


def read_boundary(f):
    """The `/boundary` group of a boundary scan (docs/FILE_FORMAT.md), or None.
    The one place that knows its layout: a dict of plain values,
        axis, axis_units, fails (text); tolerance, range_lo, range_hi,
        scan_points, scan_step, n_points, n_nonmonotone, rounds, max_runs,
        dense_grid_runs (float, NaN if absent);
        last_ok, first_failed, edge, monotone (bool), changes, runs (n_points);
        outer: [(path, values, units)]; brackets: {point, lo, hi, direction}
        (arrays, empty when absent); rows: {point, stage, value} or None.
    """
    if "boundary" not in f or not isinstance(f["boundary"], h5py.Group):
        return None
    g = f["boundary"]
    a = g.attrs
    out = {k: _text(a[k]) if k in a else "" for k in ("axis", "axis_units", "fails")}
    for k in ("tolerance", "range_lo", "range_hi", "scan_points", "scan_step", "n_points", "n_nonmonotone",
              "rounds", "max_runs", "dense_grid_runs"):
        out[k] = _num_attr(a, k)
    if "edge" not in g and "first_failed" not in g:
        raise InputFileError("%s: /boundary has neither `edge` nor `first_failed`" % f.filename)
    n = int(g["edge" if "edge" in g else "first_failed"].shape[0])
    nan = np.full(n, np.nan)

    def col(name, default):
        return np.asarray(g[name][()], float) if name in g else default

    out["last_ok"] = col("last_ok", nan.copy())
    out["first_failed"] = col("first_failed", nan.copy())
    out["edge"] = col("edge", 0.5 * (out["last_ok"] + out["first_failed"]))
    out["monotone"] = col("monotone", np.ones(n)) > 0.5
    out["changes"] = col("changes", nan.copy())
    out["runs"] = col("runs", nan.copy())
    for k in ("last_ok", "first_failed", "edge", "changes", "runs"):
        if out[k].shape != (n,):
            raise InputFileError("%s: /boundary/%s has %s entries, expected n_points = %d"
                                 % (f.filename, k, out[k].shape, n))
    out["outer"] = []
    if "outer" in g:
        for path in sorted(g["outer"].keys()):
            ds = g["outer"][path]
            out["outer"].append((path, np.asarray(ds[()]), _text(ds.attrs.get("units", ""))))
    br = g["brackets"] if "brackets" in g else {}
    out["brackets"] = {k: np.asarray(br[k][()], float) if k in br else np.zeros(0)
                       for k in ("point", "lo", "hi", "direction")}
    rows = g["rows"] if "rows" in g else None
    out["rows"] = ({k: np.asarray(rows[k][()]) for k in ("point", "stage", "value") if k in rows}
                   if rows is not None else None)
    return out


def read_subset(f):
    """The `/subset` group's attributes P_f, cov, runs (float), or None."""
    if "subset" not in f:
        return None
    a = f["subset"].attrs
    return {k: _num_attr(a, k) for k in ("P_f", "cov", "runs")}


class Results:
    """Everything a report needs, read once. `f` stays open until close()."""

    def __init__(self, path):
        # resultsfile: checksums verified, statuses named by the file's enum
        self.f = f = open_file(path)
        self.path = path
        self.attrs = dict(f.attrs)
        st = f["status"]
        self.n_runs = int(st.shape[0])
        self.status_code = np.asarray(st[()], dtype=np.int64)
        self.status_names = {k: n for k, n in enumerate(status_names(f)) if n}
        self.status = statuses(f)
        # The simulator decides: ok is delivered, every other status of a run done
        # failed (flipped and not_delivered included); not_run: rows of an
        # unfinished sweep (checkpoint), neither ok nor failed.
        self.failed, self.done = failed_mask(self.status)
        self.ok = self.status == "ok"
        self.messages = ([_text(m) for m in f["status_message"][()]]
                         if "status_message" in f else [""] * self.n_runs)
        self.seed = f["seed"][()] if "seed" in f else None
        self.spec = _json_attr(f.attrs, "spec", {})
        if not isinstance(self.spec, dict):
            self.spec = {}
        self.spec_name = _text(f.attrs.get("spec_name", self.spec.get("name", "")))
        self.varied = _json_attr(f.attrs, "varied_params", [])
        self.n_uav = int(f.attrs.get("n_uav", 0)) or self._guess_n_uav()
        # The global run index of each row (a shard or replay file holds some runs only).
        self.runs = (np.asarray(f["run"][()], dtype=np.int64) if "run" in f
                     else np.arange(self.n_runs, dtype=np.int64))
        # A `slung replay` file: the file and run it re-ran ("" / None otherwise).
        self.replay_of = _text(f.attrs["replay_of"]) if "replay_of" in f.attrs else ""
        self.replay_run = int(f.attrs["replay_run"]) if "replay_of" in f.attrs else None

    def close(self):
        self.f.close()

    # ---------------------------------------------------------------- params
    def _guess_n_uav(self):
        if "params/n_uav" in self.f:
            return int(self.f["params/n_uav"][0])
        return 2

    def param_names(self):
        out = []
        if "params" in self.f:
            self.f["params"].visititems(
                lambda n, o: out.append(n) if isinstance(o, h5py.Dataset) else None)
        return sorted(out)

    def param_raw(self, path):
        """The stored /params column, or None."""
        key = "params/" + path
        return self.f[key][()] if key in self.f else None

    def param_unit(self, label):
        """The units attribute of a swept column label (`a.b`, `a.b[1]`, `a.b.1`)."""
        path = label.split("[")[0]
        for cand in (path, path.rpartition(".")[0]):
            key = "params/" + cand
            if cand and key in self.f:
                u = self.f[key].attrs.get("units", "")
                u = u.decode() if isinstance(u, bytes) else str(u)
                return "" if u in ("1", "-") else u
        return ""

    def param(self, path):
        """A scalar column (n_runs,) for a dotted path; a vector element
        `a.b.2` is taken from the (n_runs, k) column `a.b`. None if absent."""
        v = self.param_raw(path)
        if v is not None:
            if v.ndim == 1:
                return v
            return None
        head, _, tail = path.rpartition(".")
        if head and tail.isdigit():
            v = self.param_raw(head)
            if v is not None and v.ndim == 2 and int(tail) < v.shape[1]:
                return v[:, int(tail)]
        return None

    def swept_columns(self):
        """[(label, values)] for each varied parameter, vectors split into the
        components that actually vary; constant ones and the Saltelli
        bookkeeping columns (`_saltelli.*`) are left out."""
        out = []
        for path in self.varied:
            if path.startswith("_"):
                continue
            v = self.param_raw(path)
            if v is None:
                v1 = self.param(path)
                if v1 is None:
                    continue
                v = v1
            if v.ndim == 2:
                for k in range(v.shape[1]):
                    col = v[:, k]
                    if _n_unique(col) > 1:
                        out.append(("%s[%d]" % (path, k), col))
            elif _n_unique(v) > 1 or self.n_runs == 1:
                out.append((path, v))
        return out

    def grid_paths(self):
        grid = self.spec.get("grid") or {}
        return [p for p in grid.keys()] if isinstance(grid, dict) else []

    def design_kinds(self):
        kinds = set()
        for k in ("grid", "zip", "random", "saltelli"):
            if self.spec.get(k):
                kinds.add(k)
        try:
            if int(self.spec.get("replicates") or 1) > 1:
                kinds.add("replicates")
        except (TypeError, ValueError):
            pass
        rnd = self.spec.get("random") or {}
        if isinstance(rnd, dict) and rnd.get("method") == "saltelli":
            kinds.discard("random")
            kinds.add("saltelli")
        if self.param_raw("_saltelli.block") is not None:
            kinds.add("saltelli")
        if (isinstance(rnd, dict) and rnd.get("method") == "morris") or self.param_raw("_morris.step") is not None:
            kinds.discard("random")  # one factor at a time, not a random sample: no Spearman
            kinds.add("morris")
        return kinds

    def boundary(self):
        return read_boundary(self.f)

    def subset(self):
        return read_subset(self.f)

    def morris_columns(self):
        """(trajectory, step, factor, direction) per run of a Morris design
        (include/slung/sweep/spec.hpp); None when the file has none."""
        cols = [self.param("_morris." + k) for k in ("trajectory", "step", "factor", "direction")]
        if any(c is None for c in cols):
            return None
        return tuple(np.asarray(c, np.int64) for c in cols)

    def saltelli_columns(self):
        """(sample j, block) per run: block 0 = A_j, 1 = B_j, 1 + i = AB_j^(i)
        (include/slung/sweep/spec.hpp); None when the file has none."""
        sample = self.param("_saltelli.sample")
        block = self.param("_saltelli.block")
        if block is None:
            block = self.param("_saltelli.matrix")  # name used before spec.hpp fixed it
        if sample is None or block is None:
            return None
        return np.asarray(sample, np.int64), np.asarray(block, np.int64)

    def obstacle_path_distance(self, k=0):
        """(n_runs,) distance from obstacle k's centre to the nearest UAV's
        reference path p_r + Δ_i (MODEL.md §2: the straight segment start →
        goal of `min_jerk` and `step_filtered`), or None for other references
        or when a column is missing. The obstacle's radius is not subtracted."""
        from .geometry import segment_distance
        kind = self.param_raw("reference.kind")
        c = self.param_raw("obstacles.%d.center" % k)
        a, b = self.param_raw("reference.start"), self.param_raw("reference.goal")
        if kind is None or c is None or a is None or b is None or c.ndim != 2:
            return None
        kinds = {x.decode() if isinstance(x, bytes) else str(x) for x in np.asarray(kind).tolist()}
        if not kinds <= {"min_jerk", "step_filtered"}:
            return None
        offs = []
        i = 0
        while self.param_raw("formation.offsets.%d" % i) is not None:
            offs.append(np.asarray(self.param_raw("formation.offsets.%d" % i), float))
            i += 1
        if not offs:
            v = self.param_raw("formation.offsets")
            if v is not None and v.ndim == 2 and v.shape[1] % 3 == 0:
                offs = [v[:, 3 * j:3 * j + 3] for j in range(v.shape[1] // 3)]
        if not offs:
            offs = [np.zeros_like(np.asarray(a, float))]
        return np.min([segment_distance(c, a + d, b + d) for d in offs], axis=0)

    def run_params(self, run):
        """{dotted path: value} of one run (vectors as lists)."""
        out = {}
        for name in self.param_names():
            v = self.f["params/" + name][run]
            if isinstance(v, bytes):
                v = v.decode()
            elif isinstance(v, np.ndarray):
                v = v.tolist()
            elif isinstance(v, np.generic):
                v = v.item()
            out[name] = v
        return out

    def failure_causes(self):
        """Per run: "" for ok/not_run, else the failure kind. `collided` is
        split by what the metrics say touched (MODEL.md §8): "collided:
        obstacle" (a UAV, the load or a cable reached clearance < 0),
        "collided: UAVs" (inter-agent distance below 2·metrics.uav_radius),
        "collided: UAVs, flipped" (the same, after a UAV's tilt passed 90°:
        it had lost its attitude, the contact only ended the run);
        other statuses are their own kind."""
        cause = np.where(self.failed, self.status, "").astype(object)
        coll = np.flatnonzero(self.status == "collided")
        if coll.size == 0:
            return cause
        m = self.f["metrics"] if "metrics" in self.f else {}

        def col(name):
            return (np.asarray(m[name][()], np.float64) if name in m
                    else np.full(self.n_runs, np.nan))
        with np.errstate(invalid="ignore"):
            clear = np.fmin.reduce([col(n) for n in
                                    ("clearance_min_uav", "clearance_min_load", "clearance_min_cable")])
            r_uav = self.param("metrics.uav_radius")
            r_uav = np.full(self.n_runs, np.nan) if r_uav is None else np.asarray(r_uav, float)
            uavs = col("distance_min") < 2 * r_uav
            flipped = col("tilt_max") > np.pi / 2  # files written before the status `flipped`
        for i in coll:
            if clear[i] < 0:
                cause[i] = "collided: obstacle"
            elif uavs[i]:
                cause[i] = "collided: UAVs, flipped" if flipped[i] else "collided: UAVs"
        return cause

    # --------------------------------------------------------------- columns
    def metric_names(self):
        return sorted(self.f["metrics"].keys()) if "metrics" in self.f else []

    def uub_names(self):
        return sorted(self.f["uub"].keys()) if "uub" in self.f else []

    def column(self, name):
        """A metric or uub column by name (float64, radians shown as degrees)."""
        for g in ("metrics", "uub"):
            if g in self.f and name in self.f[g]:
                return columns._read(self.f[g][name]), columns.column_unit(self.f[g][name])
        raise InputFileError("no column %r; metrics are: %s" % (name, ", ".join(self.metric_names())))

    def role(self, role):
        spec = columns.MAIN_METRICS.get(role) or columns.UUB[role]
        return columns.resolve(self.f, spec)

    def row_of(self, run):
        """The row holding global run index `run`, or None."""
        hit = np.flatnonzero(self.runs == run)
        return int(hit[0]) if hit.size else None

    # ---------------------------------------------------------- trajectories
    def trajectory_runs(self):
        if "trajectories" not in self.f:
            return []
        return sorted(int(k) for k in self.f["trajectories"].keys() if k.isdigit())

    def trajectory(self, run):
        runs = self.trajectory_runs()
        if run not in runs:
            shown = ", ".join(str(r) for r in runs[:50]) + (" …" if len(runs) > 50 else "")
            raise InputFileError(
                "run %d has no trajectory in %s; runs with trajectories: %s"
                % (run, self.path, shown or "none (the sweep kept no trajectories; "
                   "`slung replay FILE --run I -o run.h5` re-runs one with its trajectory)"))
        g = self.f["trajectories/%d" % run]
        return {k: g[k][()] for k in g.keys() if isinstance(g[k], h5py.Dataset)}


def _n_unique(v):
    try:
        return len(np.unique(v[np.isfinite(v)])) if v.dtype.kind == "f" else len(np.unique(v))
    except TypeError:
        return len(set(v.tolist()))
