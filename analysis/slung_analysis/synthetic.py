"""A synthetic results file that follows the HDF5 layout contract exactly
(docs/FILE_FORMAT.md), for tests and demos while no real sweep is at hand.
The numbers are made up (smooth functions of the parameters plus noise), not
physics; the layout, types, enum and attributes are the real ones.
"""
import json

import h5py
import numpy as np

STATUSES = ["ok", "diverged", "collided", "step_failed", "timeout",  # RunStatus (run.hpp), code order
            "cable_overstretched", "invalid", "not_run", "flipped", "not_delivered"]

METRICS = [  # name, units
    ("tracking_rms_uav1", "m"), ("tracking_rms_uav2", "m"),
    ("tracking_settled_max_uav1", "m"), ("tracking_settled_max_uav2", "m"),
    ("tracking_settled_max", "m"), ("swing_max", "rad"), ("swing_max_lifted", "rad"),
    ("swing_max_settled", "rad"), ("tilt_max", "rad"), ("distance_min_12", "m"),
    ("distance_min", "m"), ("clearance_min_uav", "m"), ("clearance_min_load", "m"),
    ("tension_max_uav1", "N"), ("tension_max_uav2", "N"), ("tension_max", "N"), ("effort", "m^2/s^3"),
]
UUB = [("lambda_min_C", "1"), ("cond_lambda_C", "1"), ("cond_delta_gt_gamma", "1"),
       ("cond_k_ge_k_min", "1"), ("conditions_hold", "1"), ("B_s", ""), ("B_37", ""), ("phi_bound", "m"),
       ("e1_settled_max", "m"), ("r_settled_max", "m/s"), ("phi_settled_max", "m")]

# the registry's units (src/scenario/registry.cpp) of the parameters written here; others have none
PARAM_UNITS = {"control.nngdac.k": "1/s", "control.nngdac.rho": "1/s", "plant.load.mass": "kg",
               "obstacles.0.center": "m", "obstacles.0.radius": "m", "metrics.uav_radius": "m",
               "reference.start": "m", "reference.goal": "m", "formation.offsets": "m"}


def _per_run(f, name, data, units="", description=""):
    ds = f.create_dataset(name, data=data, chunks=True, compression="gzip")
    ds.attrs["units"] = units
    ds.attrs["description"] = description
    ds.dims[0].attach_scale(f["run"])
    return ds


def trajectory(t_end=40.0, dt=0.1, offsets=((0, 0, 0), (1, 0, 0)), cable=1.0,
               obstacle=None):
    """A plausible trajectory: min-jerk reference, UAVs lagging it, the load
    hanging with 30° cables after a lift-off at 3 s."""
    t = np.arange(0.0, t_end + 1e-9, dt)
    tau = np.clip(t / 20.0, 0, 1)
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    p_ref = np.outer(s, [15.0, 15.0, 15.0])
    off = np.asarray(offsets, float)
    n = len(off)
    lag = 0.05 * np.sin(np.pi * tau)[:, None]
    p_uav = p_ref[:, None, :] + off[None] - lag[:, :, None] * np.array([1, 1, 0.5])
    if obstacle is not None:  # swerve near the obstacle
        d = np.linalg.norm(p_ref - obstacle, axis=1)
        p_uav[:, :, 2] += 0.3 * np.exp(-(d / 1.5) ** 2)[:, None]
    mid = p_uav.mean(axis=1)
    half = np.linalg.norm(off[-1] - off[0]) / 2 if n > 1 else 0.0
    drop = np.sqrt(max(cable ** 2 - half ** 2, 0.0))
    p_load = mid - np.array([0, 0, drop]) + 0.05 * np.sin(t)[:, None] * np.array([0, 1, 0])
    p_load[:, 2] = np.maximum(p_load[:, 2], 0.0)
    lifted = t > 3.0
    tension = np.where(lifted[:, None], 1.13 + 0.2 * np.sin(3 * t)[:, None], 0.0) * np.ones(n)
    euler = np.zeros((len(t), n, 3))
    euler[:, :, 0] = 0.1 * np.sin(0.5 * t)[:, None]
    euler[:, :, 1] = -0.1 * np.sin(0.5 * t)[:, None]
    euler_cmd = euler * 1.05
    v_uav = np.gradient(p_uav, dt, axis=0)
    return {"t": t, "p_uav": p_uav, "v_uav": v_uav, "euler": euler, "euler_cmd": euler_cmd,
            "p_load": p_load, "tension": tension, "p_ref": p_ref}


TRAJ_UNITS = {"t": "s", "p_uav": "m", "v_uav": "m/s", "euler": "rad", "euler_cmd": "rad",
              "p_load": "m", "tension": "N", "p_ref": "m"}


def write_results(path, design="grid", seed=0, trajectory_runs=(0,), n_base=16, fails=None, groups=None):
    """Write a synthetic results file. design: "sim" (1 run with obstacle),
    "grid" (k × rho × replicates 2), "grid3" (k × rho × delta), "random" (LHS-like over inertia scale,
    load mass and the obstacle centre), "saltelli" (n_base·(d+2) runs), "morris" (n_base
    trajectories of k + 1 runs over k, rho and the mass, p = 4 levels; Morris 1991).
    fails: None, or a function of the params dict giving the runs that fail (status
    `diverged`; every other run ok) in place of the built-in rules, for a failure
    set whose sensitivity indices are known. groups: morris only, {name: [paths]}
    moved together (Campolongo et al. 2007), the spec's `random.groups`.
    Returns a dict with what was written (for tests)."""
    rng = np.random.default_rng(seed)
    spec = {"name": "synthetic_" + design, "base": {}}
    params = {}
    varied = []
    if design == "sim":
        n = 1
        params["control.nngdac.k"] = np.array([8.0])
        params["control.nngdac.rho"] = np.array([1.0])
        params["plant.load.mass"] = np.array([0.2])
        params["obstacles.0.center"] = np.array([[8.2, 7.4, 9.0]])
    elif design == "grid":
        ks, rhos, reps = [4.0, 8.0, 12.0], [0.5, 1.0, 2.0], 2
        spec["grid"] = {"control.nngdac.k": ks, "control.nngdac.rho": rhos}
        spec["replicates"] = reps
        kk, rr, _ = np.meshgrid(ks, rhos, range(reps), indexing="ij")
        params["control.nngdac.k"] = kk.ravel()
        params["control.nngdac.rho"] = rr.ravel()
        n = kk.size
        params["plant.load.mass"] = np.full(n, 0.2)
        params["obstacles.0.center"] = np.tile([8.2, 7.4, 9.0], (n, 1))
        varied = ["control.nngdac.k", "control.nngdac.rho"]
    elif design == "grid3":
        ks, rhos, deltas = [4.0, 8.0, 12.0], [0.5, 1.0, 2.0], [0.01, 3.0]
        spec["grid"] = {"control.nngdac.delta": deltas, "control.nngdac.k": ks,
                        "control.nngdac.rho": rhos}
        kk, rr, dd = np.meshgrid(ks, rhos, deltas, indexing="ij")
        params["control.nngdac.k"] = kk.ravel()
        params["control.nngdac.rho"] = rr.ravel()
        params["control.nngdac.delta"] = dd.ravel()
        n = kk.size
        params["plant.load.mass"] = np.full(n, 0.2)
        params["obstacles.0.center"] = np.tile([8.2, 7.4, 9.0], (n, 1))
        varied = ["control.nngdac.delta", "control.nngdac.k", "control.nngdac.rho"]
    elif design == "random":
        n = 40
        spec["random"] = {"samples": n, "method": "lhs", "seed": 7, "vary": {
            "plant.inertia_scale": {"uniform": [0.8, 1.2]},
            "plant.load.mass": {"uniform": [0.05, 0.4]},
            "obstacles.0.center": {"normal": {"mean": [8.2, 7.4, 9], "std": 0.5}}}}
        params["plant.inertia_scale"] = rng.uniform(0.8, 1.2, n)
        params["plant.load.mass"] = rng.uniform(0.05, 0.4, n)
        params["obstacles.0.center"] = np.array([8.2, 7.4, 9.0]) + 0.5 * rng.standard_normal((n, 3))
        params["control.nngdac.k"] = np.full(n, 8.0)
        params["control.nngdac.rho"] = np.full(n, 1.0)
        varied = ["plant.inertia_scale", "plant.load.mass", "obstacles.0.center"]
    elif design == "saltelli":
        d = 3
        names = ["control.nngdac.k", "control.nngdac.rho", "plant.load.mass"]
        lo, hi = np.array([4.0, 0.5, 0.05]), np.array([12.0, 2.0, 0.4])
        spec["random"] = {"samples": n_base, "method": "saltelli", "seed": 3, "vary": {
            p: {"uniform": [float(a), float(b)]} for p, a, b in zip(names, lo, hi)}}
        A = lo + (hi - lo) * rng.random((n_base, d))
        B = lo + (hi - lo) * rng.random((n_base, d))
        rows, sample, matrix = [], [], []
        for j in range(n_base):
            rows += [A[j], B[j]]
            sample += [j, j]
            matrix += [0, 1]
            for i in range(d):
                ab = A[j].copy()
                ab[i] = B[j, i]
                rows.append(ab)
                sample.append(j)
                matrix.append(2 + i)
        X = np.array(rows)
        n = len(X)
        for i, p in enumerate(names):
            params[p] = X[:, i]
        params["_saltelli.sample"] = np.array(sample, dtype=np.int64)
        params["_saltelli.block"] = np.array(matrix, dtype=np.int64)
        params["obstacles.0.center"] = np.tile([8.2, 7.4, 9.0], (n, 1))
        varied = list(names) + ["_saltelli.sample", "_saltelli.block"]
    elif design == "morris":
        d, p = 3, 4
        names = ["control.nngdac.k", "control.nngdac.rho", "plant.load.mass"]
        lo, hi = np.array([4.0, 0.5, 0.05]), np.array([12.0, 2.0, 0.4])
        spec["random"] = {"trajectories": n_base, "levels": p, "method": "morris", "seed": 3, "vary": {
            q: {"uniform": [float(a), float(b)]} for q, a, b in zip(names, lo, hi)}}
        delta = p / (2.0 * (p - 1))
        # factor of each dimension: its group, else its own; in order of first dimension
        fname = [next((g for g, ps in (groups or {}).items() if q in ps), q) for q in names]
        order = list(dict.fromkeys(fname))
        fac = np.array([order.index(g) for g in fname])
        if groups:
            spec["random"]["groups"] = groups
        rows, book = [], []
        for t in range(n_base):  # Morris (1991): base on the lower levels, a random order and directions
            x = rng.integers(0, p // 2, d) / (p - 1.0)
            sign = rng.choice([-1.0, 1.0], d)
            x = np.where(sign > 0, x, x + delta)
            rows.append(x.copy())
            book.append((t, 0, -1, 0))
            for m, f in enumerate(rng.permutation(len(order))):
                dims = np.flatnonzero(fac == f)
                x[dims] += sign[dims] * delta
                rows.append(x.copy())
                book.append((t, m + 1, int(f), int(sign[dims[0]])))
        X = lo + (hi - lo) * np.array(rows)
        n = len(X)
        for i, q in enumerate(names):
            params[q] = X[:, i]
        for i, key in enumerate(("trajectory", "step", "factor", "direction")):
            params["_morris." + key] = np.array([b[i] for b in book], dtype=np.int64)
        params["obstacles.0.center"] = np.tile([8.2, 7.4, 9.0], (n, 1))
        varied = list(names) + ["_morris.trajectory", "_morris.step", "_morris.factor", "_morris.direction"]
    else:
        raise ValueError(design)
    params.setdefault("plant.inertia_scale", np.ones(n))
    params["n_uav"] = np.full(n, 2, dtype=np.int64)
    params["plant.saturation"] = np.ones(n, dtype=np.uint8)
    params["integration.stepper"] = np.array(["dopri5"] * n, dtype=object)
    params["formation.offsets"] = np.tile([0.0, 0, 0, 1, 0, 0], (n, 1))
    params["obstacles.0.radius"] = np.zeros(n)
    params["metrics.uav_radius"] = np.full(n, 0.25)
    params["reference.kind"] = np.array(["min_jerk"] * n, dtype=object)
    params["reference.start"] = np.zeros((n, 3))
    params["reference.goal"] = np.full((n, 3), 15.0)

    k = params["control.nngdac.k"]
    rho = params["control.nngdac.rho"]
    m = params["plant.load.mass"]
    inert = params["plant.inertia_scale"]
    obs = params["obstacles.0.center"]
    # status: weak gains with a stiff rho diverge; a heavy load breaks some
    status = np.zeros(n, dtype=np.int8)
    status[(k < 5) & (rho > 1.5)] = 1
    status[(m > 0.37)] = 5
    if design == "random":
        status[np.linalg.norm(obs - [8.2, 7.4, 9.0], axis=1) < 0.35] = 2
    if design == "grid":
        status[n - 1] = 2  # one collided replicate in the (12, 2) cell
    if design == "grid3":
        status[(k < 5) & (rho < 0.75) & (params["control.nngdac.delta"] > 1)] = 2
    if fails is not None:
        status = np.where(fails(params), 1, 0).astype(np.int8)
    noise = lambda s: 1 + s * rng.standard_normal(n)
    track = 0.08 / (k * rho) * (1 + m) * inert * noise(0.1)
    ab_obs = np.linalg.norm(obs - [8.2, 7.4, 9.0], axis=1)
    met = {
        "tracking_rms_uav1": 2 * track, "tracking_rms_uav2": 2.2 * track,
        "tracking_settled_max_uav1": track, "tracking_settled_max_uav2": 1.1 * track,
        "tracking_settled_max": 1.1 * track,
        "swing_max": np.radians(20 + 30 * m + 2 * k / rho) * noise(0.05),
        "swing_max_lifted": np.radians(18 + 30 * m + 2 * k / rho) * noise(0.05),
        "distance_min_12": 0.9 - 0.1 * m * noise(0.1), "distance_min": 0.9 - 0.1 * m * noise(0.1),
        "clearance_min_uav": 0.8 + ab_obs - 0.2 * m, "clearance_min_load": 0.6 + ab_obs,
        "tension_max_uav1": 9.5 * m / 0.2 * noise(0.05),
        "tension_max_uav2": 9.0 * m / 0.2 * noise(0.05),
        "effort": 50 * k * (1 + m) * noise(0.05),
    }
    met["swing_max_settled"] = np.radians(0.5 + 3 * m + 0.1 * k * rho) * noise(0.05)
    met["tilt_max"] = np.radians(15 + 10 * m) * noise(0.02)
    # collided runs touch what their kind says (Results.failure_causes):
    # the obstacle in the random design, each other after a flip in the grids
    coll = status == 2
    if design == "random":
        met["clearance_min_uav"] = np.where(coll, -0.01, met["clearance_min_uav"])
    else:
        met["distance_min_12"] = np.where(coll, 0.45, met["distance_min_12"])
        met["tilt_max"] = np.where(coll, np.radians(120.0), met["tilt_max"])
    met["distance_min"] = met["distance_min_12"]
    met["tension_max"] = np.maximum(met["tension_max_uav1"], met["tension_max_uav2"])
    lam = 0.2 * (k - 6) / 6
    cond = np.vstack([lam > 0, np.full(n, True), k >= 5])
    B_s = np.where(cond.all(axis=0), 2.0 / np.maximum(lam, 1e-3), np.nan)
    e1 = track * 3
    if design == "grid":  # deliberate violations in runs whose conditions hold (k = 8)
        e1[6:8] = B_s[6:8] * 1.5
    uub = {"lambda_min_C": lam, "cond_lambda_C": cond[0].astype(float),
           "cond_delta_gt_gamma": cond[1].astype(float), "cond_k_ge_k_min": cond[2].astype(float),
           "conditions_hold": cond.all(axis=0).astype(float),
           "B_s": B_s, "B_37": 0.5 * B_s, "phi_bound": B_s / 0.618,
           "e1_settled_max": e1, "r_settled_max": 2 * track * rho,
           "phi_settled_max": 1.5 * track}
    failed = status != 0
    for key in ("tracking_settled_max", "tracking_rms_uav1", "tracking_rms_uav2"):
        met[key] = np.where(failed & (status == 1), met[key] * 100, met[key])

    with h5py.File(path, "w") as f:
        f.attrs["format_version"] = 1
        f.attrs["tool_version"] = "0.0.0-synthetic"
        f.attrs["git_sha"] = "synthetic"
        f.attrs["spec"] = json.dumps(spec)
        f.attrs["spec_hash"] = "0" * 16
        f.attrs["spec_name"] = spec["name"]
        f.attrs["created"] = "2026-01-01T00:00:00Z"
        f.attrs["threads"] = 1
        f.attrs["n_runs"] = n
        f.attrs["n_ok"] = int(np.count_nonzero(status == 0))
        f.attrs["n_failed"] = int(np.count_nonzero(status != 0))
        f.attrs["n_uav"] = 2
        f.attrs["varied_params"] = json.dumps(varied)
        r = f.create_dataset("run", data=np.arange(n, dtype=np.int64))
        r.make_scale("run")
        for p, v in params.items():
            if v.dtype == object:
                ds = f.create_dataset("params/" + p, data=v.astype(object),
                                      dtype=h5py.string_dtype())
                ds.dims[0].attach_scale(f["run"])
            else:
                _per_run(f, "params/" + p, v, PARAM_UNITS.get(p, ""), "synthetic " + p)
        for name, unit in METRICS:
            _per_run(f, "metrics/" + name, np.asarray(met[name], float), unit, name)
        for name, unit in UUB:
            _per_run(f, "uub/" + name, np.asarray(uub[name], float), unit, name)
        et = h5py.enum_dtype({s: i for i, s in enumerate(STATUSES)}, basetype="i1")
        ds = f.create_dataset("status", data=status, dtype=et)
        ds.dims[0].attach_scale(f["run"])
        msgs = np.array(["" if s == 0 else "synthetic " + STATUSES[s] for s in status], dtype=object)
        ds = f.create_dataset("status_message", data=msgs, dtype=h5py.string_dtype())
        ds.dims[0].attach_scale(f["run"])
        _per_run(f, "t_fail", np.where(failed, 12.5, np.nan), "s")
        _per_run(f, "seed", np.arange(n, dtype=np.uint64) * 7919 + 1, "")
        for run in trajectory_runs:
            if run >= n:
                continue
            tr = trajectory(obstacle=obs[run])
            g = f.create_group("trajectories/%d" % run)
            g.attrs["run"] = run
            g.attrs["status"] = STATUSES[status[run]]
            for key, val in tr.items():
                d = g.create_dataset(key, data=val, compression="gzip")
                d.attrs["units"] = TRAJ_UNITS[key]
    return {"n": n, "status": status, "params": params, "metrics": met, "uub": uub,
            "varied": varied, "spec": spec}


def add_tune(path, variables=("control.nngdac.k", "control.nngdac.rho", "control.nngdac.delta"), n=24, seed=0):
    """Adds a /tune group (docs/FILE_FORMAT.md, tuning files) to a synthetic file: n candidates
    over `variables`, the objective a quantile of tracking_settled_max, one constraint."""
    rng = np.random.default_rng(seed)
    with h5py.File(path, "a") as f:
        spec = json.loads(f.attrs["spec"])
        spec["tune"] = {"vary": {v: {"min": 1.0, "max": 10.0} for v in variables},
                        "objective": {"metric": "tracking_settled_max", "statistic": "quantile", "q": 0.9},
                        "constraints": [{"metric": "failure_rate", "max": 0.1}]}
        f.attrs["spec"] = json.dumps(spec)
        for v in variables:
            if "params/" + v not in f:
                _per_run(f, "params/" + v, np.full(f.attrs["n_runs"], 5.0), PARAM_UNITS.get(v, ""), "synthetic " + v)
        x = {v: rng.uniform(1.0, 10.0, n) for v in variables}
        obj = 0.05 / x[variables[0]] + 0.01 * rng.random(n)
        fr = rng.uniform(0, 0.2, n)
        feas = fr <= 0.1
        best = int(np.argmin(np.where(feas, obj, np.inf)))
        t = f.create_group("tune")
        attrs = {"algorithm": "cobyla", "objective": "quantile(q=0.9) of tracking_settled_max (ok runs)",
                 "sense": "minimize", "constraints": json.dumps(["failure_rate <= 0.1"]),
                 "variables": json.dumps(list(variables)), "stop_reason": "evaluations",
                 "n_candidates": float(n), "inner_runs": 4.0, "calls": float(n), "best_candidate": float(best),
                 "best_feasible": 1.0, "best_objective": float(obj[best])}
        for k, v in attrs.items():
            t.attrs[k] = v
        t["objective"] = obj
        t["feasible"] = feas.astype(np.int64)
        t["phase"] = np.zeros(n, np.int64)
        for v in variables:
            t["x/" + v] = x[v]
        t["constraints/0"] = fr


def boundary_edge(k, rho=None):
    """The synthetic boundary: the load mass (kg) at which runs start to fail."""
    return 0.2 + 0.02 * (np.asarray(k, float) - 4.0) + (0.0 if rho is None else 0.05 * (np.asarray(rho, float) - 0.5))


def add_boundary(path, n_outer=1, tolerance=0.005, subset=None):
    """Adds a `/boundary` group (a boundary scan along plant.load.mass over the
    outer parameters k, or k × rho) to a synthetic file, in the format the C++
    tool writes (docs/FILE_FORMAT.md). Point 0 fails at the first scan point
    (last_ok NaN), the last point never fails (first_failed NaN), point 2 is
    non-monotone (ok → failed → ok → failed). subset: (P_f, cov, runs) for a
    `/subset` group. Returns what was written."""
    ks = np.array([4.0, 6.0, 8.0, 10.0, 12.0])
    if n_outer == 1:
        outer = {"control.nngdac.k": ks}
        edge = boundary_edge(ks)
    else:
        kk, rr = np.meshgrid(ks, [0.5, 1.0, 2.0], indexing="ij")
        outer = {"control.nngdac.k": kk.ravel(), "control.nngdac.rho": rr.ravel()}
        edge = boundary_edge(kk.ravel(), rr.ravel())
    n = edge.size
    lo_r, hi_r = 0.05, 0.6
    last_ok = edge - 0.4 * tolerance
    first = edge + 0.6 * tolerance
    last_ok[0], first[0] = np.nan, lo_r
    last_ok[-1], first[-1] = hi_r, np.nan
    mono = np.ones(n, np.int64)
    changes = np.ones(n, np.int64)
    changes[0] = 0  # failed from the first scan point on: no change, no bracket
    changes[-1] = 0
    mono[2], changes[2] = 0, 3
    br = {"point": [], "lo": [], "hi": [], "direction": []}
    for i in range(n):
        if i in (0, n - 1):
            continue
        br["point"].append(i), br["lo"].append(last_ok[i]), br["hi"].append(first[i]), br["direction"].append(1)
        if i == 2:  # back to ok 0.05 kg later, failing again 0.05 kg after that
            for step, dr in ((0.05, -1), (0.10, 1)):
                br["point"].append(i), br["lo"].append(last_ok[i] + step)
                br["hi"].append(first[i] + step), br["direction"].append(dr)
    runs = np.full(n, 12 + 7, np.int64)
    edge_w = np.where(np.isfinite(last_ok) & np.isfinite(first), 0.5 * (last_ok + first), np.nan)
    with h5py.File(path, "a") as f:
        g = f.create_group("boundary")
        for k, v in {"axis": "plant.load.mass", "axis_units": "kg", "fails": "status not ok"}.items():
            g.attrs[k] = v
        for k, v in {"tolerance": tolerance, "range_lo": lo_r, "range_hi": hi_r, "scan_points": 12.0,
                     "scan_step": (hi_r - lo_r) / 11, "n_points": float(n),
                     "n_nonmonotone": float(np.count_nonzero(mono == 0)), "rounds": 5.0,
                     "max_runs": float(n * 40), "dense_grid_runs": float(n * 111)}.items():
            g.attrs[k] = v

        def put(grp, name, data, units, desc):
            ds = grp.create_dataset(name, data=data)
            ds.attrs["units"] = units
            ds.attrs["description"] = desc

        put(g, "last_ok", last_ok, "kg", "axis value of the last ok run before the first failure")
        put(g, "first_failed", first, "kg", "axis value of the first failed run")
        put(g, "edge", edge_w, "kg", "(last_ok + first_failed)/2")
        put(g, "monotone", mono, "1", "1: at most one change ok -> failed and none back")
        put(g, "changes", changes, "1", "status changes along the scan")
        put(g, "runs", runs, "1", "runs this point took")
        go = g.create_group("outer")
        for p, v in outer.items():
            put(go, p, v, PARAM_UNITS.get(p, ""), "the point's value of " + p)
        gb = g.create_group("brackets")
        put(gb, "point", np.array(br["point"], np.int64), "1", "outer point")
        put(gb, "lo", np.array(br["lo"]), "kg", "axis value below the change")
        put(gb, "hi", np.array(br["hi"]), "kg", "axis value above the change")
        put(gb, "direction", np.array(br["direction"], np.int64), "1", "+1 ok -> failed, -1 failed -> ok")
        nr = int(f.attrs["n_runs"])
        gr = g.create_group("rows")
        put(gr, "point", np.arange(nr, dtype=np.int64) % n, "1", "outer point of the row")
        put(gr, "stage", (np.arange(nr) % 3 == 2).astype(np.int64), "1", "0 scan, 1 bisection")
        put(gr, "value", np.linspace(lo_r, hi_r, nr), "kg", "the row's axis value")
        if subset is not None:
            gs = f.create_group("subset")
            gs.attrs["P_f"], gs.attrs["cov"], gs.attrs["runs"] = (float(x) for x in subset)
    return {"outer": outer, "last_ok": last_ok, "first_failed": first, "edge": edge_w, "monotone": mono,
            "changes": changes, "brackets": br, "n": n}


def add_boundary_over_rows(path, edge_fn, tolerance=0.005):
    """A `/boundary` group with one outer point per row of a synthetic file (a
    Saltelli or Morris design of points, each row standing for its point's
    scan), the edge edge_fn(params) of the row's parameters (kg)."""
    with h5py.File(path, "a") as f:
        varied = [p for p in json.loads(f.attrs["varied_params"]) if not p.startswith("_")]
        params = {p: f["params/" + p][()] for p in varied}
        edge = np.asarray(edge_fn(params), float)
        n = edge.size
        g = f.create_group("boundary")
        g.attrs["axis"], g.attrs["axis_units"], g.attrs["fails"] = "plant.load.height", "m", "status not ok"
        for k, v in {"tolerance": tolerance, "range_lo": 0.0, "range_hi": 1.0, "scan_points": 11.0,
                     "n_points": float(n), "n_nonmonotone": 0.0}.items():
            g.attrs[k] = v
        cols = {"last_ok": edge - tolerance / 2, "first_failed": edge + tolerance / 2, "edge": edge,
                "monotone": np.ones(n, np.int64), "changes": np.ones(n, np.int64), "runs": np.full(n, 1)}
        for k, v in cols.items():
            ds = g.create_dataset(k, data=v)
            ds.attrs["units"], ds.attrs["description"] = "", k
        for p in varied:
            g.create_dataset("outer/" + p, data=params[p]).attrs["units"] = PARAM_UNITS.get(p, "")
        for k in ("point", "lo", "hi", "direction"):
            g.create_dataset("brackets/" + k, data=np.zeros(0))
        g.create_dataset("rows/point", data=np.arange(n, dtype=np.int64))
        g.create_dataset("rows/stage", data=np.zeros(n, np.int64))
    return edge
