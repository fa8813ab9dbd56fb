#pragma once
/// \file spec.hpp
/// Sweep specification and its expansion
/// into runs. Expansion is pure and random-access: run i's scenario and
/// seed depend only on (spec, i), never on the thread, shard or resume.
#include <slung/scenario.hpp>
#include <slung/scenario_schema.hpp>
#include <slung/sweep/design.hpp>
#include <slung/sweep/statistics.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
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

/// One planned run: the user-level scenario JSON (base with this run's
/// overrides applied; not yet resolved) and the values of the varied paths.
/// `varied` lists varied_paths() in order; for a saltelli design it ends with
/// two design-metadata entries whose names start with `_` (not scenario
/// keys): `_saltelli.sample` (base sample j, int) and `_saltelli.block`
/// (int: 0 = A_j, 1 = B_j, 1+i = AB_j^(i), i = 1..d, d = design_dims());
/// for a morris design four: `_morris.trajectory`, `_morris.step` (0..k),
/// `_morris.factor` (the factor or group this step moved, −1 at step 0) and
/// `_morris.direction` (±1; 0 at step 0), all int (design.hpp).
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

/// More runs than this need `--force` (SweepPlan::validate_all).
inline constexpr std::size_t kMaxRunsWithoutForce = 1000000;

/// What a block's parser makes of a spec block another layer owns (see
/// register_spec_block); the plan keeps it (SweepPlan::extension).
class SpecExtension {
 public:
  virtual ~SpecExtension() = default;
};

/// A scenario key a plan can set in a run's scenario (SpecContext::key).
struct ScenarioKey {
  std::string path;
  const ParamInfo* info = nullptr;  ///< its scenario registry entry
};

class SpecContext;
/// Reads a block (`block`, the spec's JSON under the block's key) of a spec
/// whose other blocks are parsed; bad input fails through `plan`.
using SpecBlockParser =
    std::function<std::shared_ptr<const SpecExtension>(const nlohmann::json& block, const SpecContext& plan)>;
/// Registers the parser of the top-level spec key `key` (`tune`: tune/spec.hpp),
/// before any spec is read. A spec with a registered block keeps it in its
/// canonical text (so in its hash) and calls its parser after every other
/// block; one with a key nobody registered is refused naming it.
void register_spec_block(const std::string& key, SpecBlockParser parser);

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
  /// What the parser of block `key` made of it (register_spec_block), or
  /// nullptr when the spec has no such block.
  const SpecExtension* extension(const std::string& key) const;
  /// The normalised spec (canonical_text() as JSON).
  const nlohmann::json& canonical_json() const;
  /// `r`, a run of this plan, with each key set to its value as the design
  /// sets a varied path.
  PlannedRun with_values(PlannedRun r, const std::vector<std::pair<ScenarioKey, nlohmann::json>>& values) const;
  /// Run `index` with its `random.vary` values taken from `unit` (design_dims()
  /// coordinates in (0, 1), mapped by each distribution's quantile as the
  /// design's own points are) instead of the design's row: the points of an
  /// adaptive design (a subset simulation's Markov chains, subset/).
  PlannedRun run_at(std::size_t index, const std::vector<double>& unit) const;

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

/// What a block's parser (SpecBlockParser) may use of the plan around it:
/// failures in the spec's words (file, JSON path), the key table, scenario
/// keys, and the other blocks as parsed.
class SpecContext {
 public:
  explicit SpecContext(const SweepPlan::Impl& plan) : m_(plan) {}
  const std::string& source() const;
  /// Throws InputError "FILE: `spec_path`: message".
  [[noreturn]] void fail(const std::string& spec_path, const std::string& message) const;
  /// Refuses a key of `object` (at `spec_path`) that the key table's block `table` lacks (spec_keys.hpp).
  void check_keys(const nlohmann::json& object, const std::string& spec_path, const std::string& table) const;
  /// A whole number in [min, max] (max 0: no limit).
  std::uint64_t whole_number(const nlohmann::json& j, const std::string& spec_path, std::uint64_t min,
                             std::uint64_t max = 0) const;
  /// The scenario key `path` (refused at `spec_path` as a grid path would be).
  ScenarioKey key(const std::string& path, const std::string& spec_path) const;
  /// Sets `key` in a user-level scenario as the design does.
  void set(nlohmann::json& scenario, const ScenarioKey& key, const nlohmann::json& value) const;
  const nlohmann::json& base() const;           ///< user-level base scenario
  const nlohmann::json& resolved_base() const;  ///< scenario_to_json of the resolved base
  /// The paths of grid, zip and random.vary.
  std::vector<std::string> varied() const;
  /// The first of varied() that is `path` or inside it, or holds it (`a` and
  /// `a.b`), or "": a layer's key that the design also sets.
  std::string varied_overlapping(const std::string& path) const;
  /// An expectation (as an `expect` entry), a metric and a statistic (as
  /// in one), and the default name of a metric's statistic.
  Expectation expectation(const nlohmann::json& e, const std::string& spec_path) const;
  std::string metric(const nlohmann::json& e, const std::string& spec_path) const;
  stats::Statistic statistic(const nlohmann::json& e, const std::string& spec_path, bool failure_rate) const;
  static std::string label(const std::string& metric, const stats::Statistic& statistic, bool failure_rate,
                           bool ok_runs_only);
  std::size_t size() const;            ///< runs
  std::uint64_t seed() const;          ///< the spec's
  std::size_t design_samples() const;  ///< `random.samples`; 0 without a random design
  const std::vector<Expectation>& expectations() const;  ///< the spec's `expect`, parsed
  std::string design_method() const;   ///< `random.method` ("" without a random design)
  /// `random.vary` in design order: each path and its distribution.
  std::vector<std::pair<std::string, const Distribution*>> random_vary() const;
  bool has_expectations() const;       ///< the spec has `expect` entries
  bool fail_on_failed_runs() const;    ///< spec `fail_on_failed_runs`

 private:
  const SweepPlan::Impl& m_;
};

}  // namespace slung::sweep
