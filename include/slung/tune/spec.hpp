#pragma once
/// \file spec.hpp
/// The `tune` block of a sweep spec (docs/DECISIONS.md "Tuning"): its types,
/// its parser (a block of the sweep spec that this layer owns, through
/// sweep::register_spec_block) and what a tuning asks of the spec's runs.
#include <slung/sweep/spec.hpp>
#include <slung/sweep/statistics.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace slung::tune {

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
/// NLopt wrapper takes (optimizer.hpp), in unit-cube coordinates.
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
struct TuneSpec : sweep::SpecExtension {
  std::vector<TuneVariable> vary;  ///< in the spec's (sorted) key order
  TuneObjective objective;
  /// `tune.constraints`: each as an expectation (metric, statistic, bound,
  /// `runs`), spec_path `tune.constraints.K`; no `where`.
  std::vector<sweep::Expectation> constraints;
  std::string algorithm = "cobyla";  ///< one of tune_algorithm_names()
  TuneSettings settings;
  /// `out_of_sample`: the best candidate re-run on `samples` fresh design
  /// rows drawn with `seed` (0 samples: no check). Needs a `random` design.
  std::size_t out_of_sample_samples = 0;
  std::uint64_t out_of_sample_seed = 0;
  std::vector<sweep::ScenarioKey> keys;  ///< the scenario key of each of `vary`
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
/// validate`) and again before the search starts (optimizer.hpp):
/// - bobyqa needs at least 2 variables, and its first step (the trust
///   region's radius, in unit coordinates) at most 0.5: a step each way
///   must fit between the bounds;
/// - crs2's `population` is at least n_variables + 1 (a simplex).
std::optional<TuneLimit> nlopt_limit_broken(const std::string& algorithm, std::size_t n_variables,
                                            const TuneSettings& settings);


/// The spec's `tune` block, or nullptr without one.
const TuneSpec* tune_spec(const sweep::SweepPlan& plan);

/// `r`, a run of `plan` (whose tune block is `t`), with `values` (one per
/// decision variable, rounded for an integer one) set at the block's paths:
/// a tuning expands its inner runs once, not once per candidate.
sweep::PlannedRun with_values(const sweep::SweepPlan& plan, const TuneSpec& t, sweep::PlannedRun r,
                              const std::vector<double>& values);
/// Run `index` of `plan` with `values` set (with_values).
sweep::PlannedRun run_with(const sweep::SweepPlan& plan, std::size_t index, const std::vector<double>& values);

/// The spec of the out-of-sample check: `plan`'s with the samples and seed
/// of `tune.out_of_sample` (and without it, or `expect`). Throws
/// std::logic_error without a tune block or out_of_sample.
nlohmann::json out_of_sample_spec(const sweep::SweepPlan& plan);

}  // namespace slung::tune
