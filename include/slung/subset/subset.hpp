#pragma once
/// \file subset.hpp
/// `slung run` of a spec with a `subset` block (spec.hpp): the subset
/// simulation (estimator.hpp) driven through the journaled-run engine
/// (sweep/journaled_run.hpp), one batch per estimator batch (level 0's N
/// i.i.d. points, then one Metropolis step of every chain). Every run is an
/// ordinary row of the results file (its `random.vary` values in /params);
/// the estimate, the levels and each row's level, chain and step go to a
/// `/subset` group (docs/FILE_FORMAT.md "Subset simulation files").
///
/// Finished runs go to the checkpoint journal as they come (row i is record
/// i); a resume replays the simulation from the start with the journal's
/// rows as the margins it has (the estimator is deterministic given its seed
/// and the margins), so it runs only what is missing and writes the same file.
#include <slung/io/results.hpp>
#include <slung/subset/estimator.hpp>
#include <slung/subset/spec.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>

#include <cstdint>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace slung::sweep {
class Executor;
}

namespace slung::subset {

/// A subset simulation's journal: its spec hash is this prefix + the spec's
/// hash, so a plain sweep's journal of the same spec is refused.
inline constexpr char kJournalHashPrefix[] = "subset:";

/// What a simulation takes of the runner's options: output (the journal is
/// output + ".ckpt"), threads, resume, overwrite, log (a line per level;
/// nullptr = std::cerr), run (tests inject others), executor, resume_hint.
/// The progress is a line per level, whatever `progress` says; `shard` must
/// be the whole (the CLI refuses --shard).
using SubsetOptions = sweep::RunnerOptions;

struct SubsetSummary {
  Result result;
  std::size_t resumed = 0;  ///< runs taken from the journal
  std::size_t ran = 0;      ///< runs simulated by this process
  bool interrupted = false;
  bool already_complete = false;
  double wall_seconds = 0.0;
  int threads = 1;
  std::string output;
};

/// The rows of `points` (of `plan`'s subset simulation) as a sweep source:
/// row i is plan.run_at(0, unit_point(points[i].u)), its seed the draw
/// site's stream_seed (the simulation itself is deterministic).
sweep::SweepSource points_source(const sweep::SweepPlan& plan, std::vector<Point> points);

/// The key of a batch's points (ExecutionContext::source_key): their
/// level, chain, step and coordinates, bit for bit, so an MPI worker
/// rebuilds the batch's source from it (BatchSources).
std::string batch_key(const std::vector<Point>& points);

/// A batch's SweepSource from its key, as rank 0 built it: what an MPI
/// worker serves (sweep::mpi::serve with keyed sources, as `slung tune`'s
/// CandidateSources). Keeps the last source built.
class BatchSources {
 public:
  explicit BatchSources(const sweep::SweepPlan& plan);
  /// Throws std::invalid_argument for a key batch_key() did not make.
  const sweep::SweepSource& operator()(const std::string& key);

 private:
  sweep::SweepPlan plan_;
  std::size_t dims_;
  std::string key_;
  sweep::SweepSource source_;
};

/// Runs the simulation of `subset_spec(plan)` and writes `options.output`.
/// Throws InputError (exit 2) before any run for a plan without a subset
/// block and for every refusal of the engine's.
SubsetSummary run_subset(const sweep::SweepPlan& plan, const SubsetOptions& options);

void print_summary(std::ostream& os, const sweep::SweepPlan& plan, const SubsetSummary& s);

/// The rows of a subset simulation's file (its points from /subset/u), or
/// nothing for a plan without a subset block (sweep::register_file_source).
std::optional<sweep::SweepSource> subset_file_source(const sweep::SweepPlan& plan, const io::ResultsReader& reader);

/// `slung info` of a subset file: P_f, its CoV, the levels. False (nothing
/// written) for a file without a /subset group.
bool print_subset_file(std::ostream& os, const io::ResultsReader& reader);

/// What `slung validate`, `expand` and `run --dry-run` say of a plan with a
/// subset block: the failure, the settings and the most runs; "" without one.
std::string describe(const sweep::SweepPlan& plan);

}  // namespace slung::subset
