#pragma once
/// \file spec.hpp
/// Sweep specification and its expansion
/// into runs. Expansion is pure and random-access: run i's scenario and
/// seed depend only on (spec, i), never on the thread, shard or resume.
#include <slung/scenario.hpp>
#include <slung/sweep/statistics.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace slung::sweep {

/// Which runs keep their trajectory (spec `output.trajectories.runs`):
/// "none" (default), "failed", "all", "first:K", or a list of run indices.
struct TrajectorySelection {
  enum class Kind { none, failed, all, first, list } kind = Kind::none;
  std::size_t first = 0;
  std::vector<std::size_t> list;
  int every = 1;  ///< decimation of observer samples (`output.trajectories.every`)
  /// Whether run i keeps its trajectory, given whether it failed.
  bool keeps(std::size_t run, bool failed) const;
};

struct OutputOptions {
  std::string file = "results/sweep.h5";  ///< relative to the working directory
  TrajectorySelection trajectories;
};

/// A range of one numeric scenario parameter (spec `expect.i.where`):
/// runs whose /params value at `path` is within `range` (inclusive).
struct ParamRange {
  std::string path;  ///< dotted scenario path, an element by index (`plant.air.wind.0`)
  stats::Bound range;
};

/// One entry of the spec's `expect` list: a statistic of a metric over the
/// runs (or the failure rate), and the bound it must meet. Checked on the
/// finished file (sweep/gate.hpp), so `slung run` and `slung check` agree.
struct Expectation {
  std::string spec_path;  ///< "expect.2", for messages
  std::string name;       ///< label in tables and JUnit (default: from metric, statistic, where)
  std::string note;       ///< free text: why this bound
  /// A /metrics column, `uub.<column>` for a /uub column, or `failure_rate`
  /// (the share of the selected runs whose status is not ok).
  std::string metric;
  stats::Statistic statistic;  ///< unused for failure_rate
  stats::Bound bound;
  std::vector<ParamRange> where;  ///< all must hold; empty = every run
  bool ok_runs_only = false;      ///< `"runs": "ok"`: only runs with status ok
  /// `confidence` (failure_rate only, with `max` only), 0 < c < 1: the bound
  /// is on the one-sided Clopper–Pearson upper limit at c, not on the
  /// observed rate (stats::upper_limit). 0: the observed rate.
  double confidence = 0.0;
  bool is_failure_rate() const { return metric == "failure_rate"; }
};

/// One decision variable of a spec's `tune.vary`: a numeric scenario path
/// that takes one value per candidate (docs/DECISIONS.md "Tuning").
struct TuneVariable {
  std::string path;                 ///< dotted scenario path (the variable's name)
  double lower = 0.0, upper = 0.0;  ///< `bounds`, lower < upper
  bool log_scale = false;           ///< `scale`: "linear" (default) or "log"
  bool integer = false;             ///< `integer`, or an integer scenario key
  double start = 0.0;               ///< `start`; default: the base scenario's value
};

/// The search's budget and knobs (`tune.max_evaluations`, ...); what the
/// NLopt wrapper takes (tune/optimizer.hpp), in unit-cube coordinates.
struct TuneSettings {
  std::size_t max_evaluations = 100;  ///< NLopt's calls (≥ 1), repeated points included
  double max_seconds = 0.0;           ///< wall-time budget; 0 = none (a budget in time is nondeterministic)
  std::uint64_t seed = 1;             ///< NLopt's random seed (the optimiser's, not the inner runs')
  double xtol = 1e-4;                 ///< stop when a step moves every unit coordinate less than this
  double initial_step = 0.2;          ///< local methods' first step
  double penalty = 1e3;               ///< weight of the violation for methods without constraints
  bool refine = true;                 ///< global methods: COBYLA from the best point after
  double global_share = 0.6;          ///< global methods with refine: their share of the calls
  std::size_t population = 0;         ///< global methods; 0 = NLopt's default
};

/// The objective of `tune.objective`: a statistic of a metric column over the
/// inner runs, minimised or maximised.
struct TuneObjective {
  std::string metric;  ///< as Expectation::metric
  stats::Statistic statistic;
  bool maximize = false;
  bool ok_runs_only = false;  ///< `"runs": "ok"`
  std::string name;           ///< "quantile(q=0.9) of tracking_settled_max"
  bool is_failure_rate() const { return metric == "failure_rate"; }
};

/// A spec's `tune` block: the search over decision variables whose every
/// candidate runs the spec's whole design (the inner runs, same seeds).
struct TuneSpec {
  std::vector<TuneVariable> vary;  ///< in the spec's (sorted) key order
  TuneObjective objective;
  /// `tune.constraints`: each as an expectation (metric, statistic, bound,
  /// `runs`), spec_path `tune.constraints.K`; no `where`.
  std::vector<Expectation> constraints;
  std::string algorithm = "cobyla";  ///< one of tune_algorithm_names()
  TuneSettings settings;
  /// `out_of_sample`: the best candidate re-run on `samples` fresh design
  /// rows drawn with `seed` (0 samples: no check). Needs a `random` design.
  std::size_t out_of_sample_samples = 0;
  std::uint64_t out_of_sample_seed = 0;
};

/// The names `tune.algorithm` takes.
const std::vector<std::string>& tune_algorithm_names();

/// A limit of NLopt's on a tuning's settings (NLopt would refuse to start):
/// `key` is the setting's key under `tune` ("algorithm", "initial_step",
/// "population"), `message` what the limit is and what was given.
struct TuneLimit {
  std::string key, message;
};
/// The first of NLopt's limits that `algorithm` (a name of
/// tune_algorithm_names()) with `n_variables` decision variables and
/// `settings` breaks, or nothing. Checked when a spec is read (`slung
/// validate`) and again before the search starts (tune/optimizer.hpp):
/// - bobyqa needs at least 2 variables, and its first step (the trust
///   region's radius, in unit coordinates) at most 0.5: a step each way
///   must fit between the bounds;
/// - crs2's `population` is at least n_variables + 1 (a simplex).
std::optional<TuneLimit> nlopt_limit_broken(const std::string& algorithm, std::size_t n_variables,
                                            const TuneSettings& settings);

/// One planned run: the user-level scenario JSON (base with this run's
/// overrides applied; not yet resolved) and the values of the varied paths.
/// `varied` lists varied_paths() in order; for a saltelli design it ends with
/// two design-metadata entries whose names start with `_` (not scenario
/// keys): `_saltelli.sample` (base sample j, int) and `_saltelli.block`
/// (int: 0 = A_j, 1 = B_j, 1+i = AB_j^(i), i = 1..d, d = design_dims()).
struct PlannedRun {
  std::size_t index = 0;
  std::uint64_t seed = 0;  ///< this run's stream seed, from (spec seed, index)
  nlohmann::json scenario;
  std::vector<std::pair<std::string, nlohmann::json>> varied;  ///< path → value
  /// `varied` as one JSON object (path → value): a file's /params extras.
  nlohmann::json varied_object() const {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [path, value] : varied) out[path] = value;
    return out;
  }
};

class SweepPlan {
 public:
  /// Parse and validate a spec (file or JSON). Bad input throws InputError
  /// whose message names the file and JSON path. base_file is resolved
  /// relative to the spec file and inlined, so `canonical_text()` alone
  /// reproduces the sweep (stored in the HDF5 file; replay uses it).
  static SweepPlan from_file(const std::string& path);
  static SweepPlan from_json(const nlohmann::json& spec, const std::string& source_name,
                             const std::string& base_dir = ".");

  std::size_t size() const;               ///< grid × zip × samples × replicates
  PlannedRun run(std::size_t index) const;
  Scenario scenario(std::size_t index) const;  ///< resolved; InputError names the run
  std::vector<std::string> varied_paths() const;  ///< in a fixed order

  /// Expand and resolve every run (before any runs start). Throws InputError
  /// for the first invalid run; for > 1,000,000 runs unless `force`.
  void validate_all(bool force) const;

  const std::string& name() const;
  const std::string& canonical_text() const;  ///< normalised spec JSON, base inlined
  const std::string& hash() const;            ///< hex digest of canonical_text()
  std::uint64_t seed() const;
  const OutputOptions& output() const;
  const std::string& source() const;           ///< file name, for messages
  const std::string& description() const;
  bool fail_on_failed_runs() const;            ///< spec `fail_on_failed_runs` (default false)
  /// Spec `expect` (empty without one); metric names and parameter paths
  /// were checked against the columns and scenario keys when parsing.
  const std::vector<Expectation>& expectations() const;
  /// Spec `tune`, or nullptr without one.
  const TuneSpec* tune() const;
  /// Run `index` with `values` set at the tune block's paths (one a variable).
  PlannedRun run_with(std::size_t index, const std::vector<double>& values) const;
  /// `r`, a run of this plan, with `values` set as run_with sets them (a
  /// tuning expands its inner runs once, not once per candidate).
  PlannedRun with_values(PlannedRun r, const std::vector<double>& values) const;
  /// The spec text of the out-of-sample check: this spec with the samples and
  /// seed of `tune.out_of_sample` (and without it, or `expect`).
  /// Throws std::logic_error without a tune block or out_of_sample.
  nlohmann::json out_of_sample_spec() const;

  /// Run index order (outermost first): grid point g (row-major over the
  /// grid's paths in sorted order, first path slowest), zip row z, design
  /// row s, replicate r:  i = ((g·Z + z)·S + s)·R + r.
  std::size_t grid_size() const;       ///< G (1 without grid)
  std::size_t zip_size() const;        ///< Z (1 without zip)
  std::size_t design_rows() const;     ///< S: samples, N(d+2) for saltelli, 1 without random
  std::size_t replicates() const;      ///< R
  std::size_t design_dims() const;     ///< d: unit-cube dimensions of `random.vary`
  /// Random design method ("" without random): monte_carlo|lhs|sobol|halton|saltelli.
  std::string design_method() const;

  struct Impl;
 private:
  std::shared_ptr<const Impl> impl_;
};

/// JSON Schema (draft 2020-12) of a sweep spec, with the scenario schema
/// (scenario_json_schema()) under `$defs.scenario` for `base`. `slung schema`
/// writes it; sweeps/schema.json is its committed output.
nlohmann::json sweep_spec_json_schema();

}  // namespace slung::sweep
