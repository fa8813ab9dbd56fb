"""The one place that maps report roles to column names of a results file.

metric_columns()/uub_columns() in include/slung/sim/run.hpp define the names.
Each role lists exact names tried in order, then regular expressions whose
matching columns are aggregated (e.g. the max over per-cable tensions), so a
renamed or per-UAV column needs an edit here only.
"""
import contextlib
import re
import warnings

import numpy as np

# role -> (group, label, unit, exact names, [(regex, aggregate)], better)
# better: "low" or "high" (which end is better, for the best-runs table).
MAIN_METRICS = {
    "tracking_settled": ("metrics", "settled tracking error (max)", "m",
                         ["tracking_settled_max"],
                         [(r"^tracking_settled_max_uav\d+$", "max")], "low"),
    # The settled window, not "after lift-off": the lift-off sample (MODEL.md
    # §8, first sample with z_l >= 0 and a cable taut) comes while the load is
    # still dragged over the ground at ~50° (paper scenario: lift-off metric
    # 2.88 s, load leaves the ground at 3.9 s), so swing_max_lifted reads the
    # drag angle, identical for every load up to 0.3 kg.
    "swing_max": ("metrics", "max load swing σ, settled window", "deg",
                  ["swing_max_settled"], [], "low"),
    "distance_min": ("metrics", "min inter-agent distance", "m",
                     ["distance_min"],
                     [(r"^distance_min_\d+$", "min")], "high"),
    "clearance_min": ("metrics", "min obstacle clearance", "m",
                      ["clearance_min"],
                      [(r"^clearance_min_(uav|load|cable)$", "min"),
                       (r"^clearance_min_.*$", "min")], "high"),
    "tension_max": ("metrics", "max cable tension", "N",
                    ["tension_max"],
                    [(r"^tension_max_.*$", "max")], "low"),
    "effort": ("metrics", "control effort ∫Σ|u|²dt", "m²/s³",
               ["effort"], [], "low"),
}

# UUB roles (MODEL.md §9).
UUB = {
    "B_s": ("uub", "bound B_s", "", ["B_s"], []),
    "B_37": ("uub", "paper's bound B_37", "", ["B_37"], []),
    "phi_bound": ("uub", "bound on |φ|, B_s/σ_min(L̃)", "m", ["phi_bound"], []),
    "e1": ("uub", "measured settled max |e1|", "m", ["e1_settled_max"], []),
    "r": ("uub", "measured settled max |r|", "m/s", ["r_settled_max"], []),
    "phi": ("uub", "measured settled max |φ|", "m", ["phi_settled_max"], []),
    "conditions": ("uub", "all three conditions hold", "", ["conditions_hold"],
                   [(r"^cond(ition)?_.*$", "min")]),
}

# Units of metrics whose values are stored in radians but shown in degrees.
_RAD_UNITS = ("rad",)



@contextlib.contextmanager
def nan_expected():
    """Silences numpy where an all-NaN or empty column is expected (a run
    without obstacles has no clearance): its floating-point warnings and
    its "All-NaN slice" / "Mean of empty slice" RuntimeWarnings, here only."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def _group_names(f, group):
    return list(f[group].keys()) if group in f else []


def resolve(f, spec):
    """(values float64 array or None, source text) for one role spec."""
    group, _label, _unit, exact, patterns = spec[:5]
    names = _group_names(f, group)
    for name in exact:
        if name in names:
            return _read(f[group][name]), "%s/%s" % (group, name)
    for regex, agg in patterns:
        hit = sorted(n for n in names if re.match(regex, n))
        if hit:
            stack = np.vstack([_read(f[group][n]) for n in hit])
            with nan_expected():
                fn = {"max": np.nanmax, "min": np.nanmin}[agg]
                allnan = np.all(~np.isfinite(stack), axis=0)
                val = fn(np.where(np.isfinite(stack), stack, np.nan), axis=0) \
                    if stack.size else stack
                val = np.where(allnan, np.nan, val)
            return val, "%s of %s/{%s}" % (agg, group, ",".join(hit))
    return None, None


def _read(ds):
    """A column as float64; radians become degrees (reports show degrees)."""
    v = np.asarray(ds[()], dtype=np.float64)
    unit = ds.attrs.get("units", ds.attrs.get("unit", ""))
    if isinstance(unit, bytes):
        unit = unit.decode()
    if unit in _RAD_UNITS:
        v = np.degrees(v)
    return v


def column_unit(ds):
    unit = ds.attrs.get("units", ds.attrs.get("unit", ""))
    if isinstance(unit, bytes):
        unit = unit.decode()
    return "deg" if unit in _RAD_UNITS else str(unit)
