#pragma once
/// \file tune.hpp
/// `slung tune`: a spec's `tune` block searched with the NLopt wrapper
/// (optimizer.hpp; docs/DECISIONS.md "Tuning"). Each candidate runs the
/// spec's whole design, the inner runs, with the same seeds, through the
/// sweep's executor; the objective and constraints are statistics over those
/// runs (statistics.hpp). Every candidate's rows and a `/tune` group go into
/// one results file (docs/FILE_FORMAT.md "Tuning files").
///
/// Finished inner runs go to the checkpoint journal as they come; a resume
/// replays the search from the start with the journal's rows as the values
/// of the candidates it has (the search is deterministic given its seed and
/// the values), so it runs only what is missing and writes the same file.
#include <slung/io/results.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>
#include <slung/tune/source.hpp>
#include <slung/tune/spec.hpp>

#include <cstddef>
#include <iosfwd>
#include <memory>
#include <cstdint>
#include <string>
#include <vector>

namespace slung::sweep {
class Executor;
}

namespace slung::tune {

/// A tuning's checkpoint journal: its spec hash is the prefix + the spec's
/// hash (so a sweep's journal of the same spec is refused), inner run j of
/// candidate c is record c·R + j, out-of-sample run j is kOutOfSampleBase + j.
inline constexpr char kJournalHashPrefix[] = "tune:";
inline constexpr std::uint64_t kOutOfSampleBase = std::uint64_t(1) << 48;
inline bool is_tuning_journal(const std::string& spec_hash) { return spec_hash.rfind(kJournalHashPrefix, 0) == 0; }

struct TuneOptions {
  std::string output;  ///< the .h5 file; the journal is output + ".ckpt"
  int threads = 0;     ///< 0 = OpenMP's default
  bool resume = false;
  bool overwrite = false;
  std::ostream* log = nullptr;       ///< a line per candidate, then the summary; nullptr = std::cerr
  sweep::RunFunction run;            ///< empty = simulate (tests inject others)
  sweep::Executor* executor = nullptr;  ///< nullptr = this process's threads (LocalExecutor)
  std::string resume_hint;           ///< command printed when interrupted
};

/// A candidate's figures over its inner runs.
struct Figures {
  double objective = 0.0;           ///< the statistic (NaN when undefined)
  std::vector<double> constraints;  ///< each constraint's statistic
  bool feasible = false;            ///< every constraint's bound holds
  std::size_t runs = 0, not_ok = 0;
};

/// The objective and constraints of `tune` over `rows` (metric and uub
/// values aligned with `columns`).
Figures evaluate(const TuneSpec& tune, const std::vector<io::ResultRow>& rows, const io::Columns& columns);

/// What the optimiser minimises as constraint k (feasible ≤ 0): the bound's
/// excess over the statistic, scaled by max(1, |bound|).
double scaled_violation(const stats::Bound& bound, double value);

struct TuneSummary {
  std::size_t candidates = 0;          ///< distinct points evaluated
  std::size_t resumed_candidates = 0;  ///< taken whole from the journal
  std::size_t calls = 0;               ///< NLopt's calls (repeats included)
  std::size_t inner_runs = 0;          ///< per candidate
  std::size_t best = 0;
  bool best_feasible = false;
  std::vector<double> best_x;
  Figures in_sample;
  bool has_out_of_sample = false;
  Figures out_of_sample;
  /// A feasible best whose out-of-sample check breaks a constraint is not a
  /// feasible best (exit 4): the constraint held only on the runs searched.
  bool breaks_out_of_sample() const { return best_feasible && has_out_of_sample && !out_of_sample.feasible; }
  std::string stop_reason;
  bool interrupted = false;    ///< SIGINT/SIGTERM: journal kept, exit 130
  bool already_complete = false;
  double wall_seconds = 0.0;
  double run_seconds = 0.0;    ///< of wall_seconds: inside the executor
  double write_seconds = 0.0;  ///< of wall_seconds: writing the file
  std::size_t runs_done = 0;   ///< inner runs simulated by this process
  int threads = 1;
  std::string output;
};

/// The inner runs' SweepSources by key: a candidate's (its decision values)
/// or the out-of-sample check's (the best candidate's values). Rank 0 and
/// the MPI workers both build sources through it (ExecutionContext::
/// source_key, mpi.hpp serve()), so a worker's runs are rank 0's
/// (docs/DECISIONS.md "Tuning"). Expands the plans' runs once; keeps the
/// last source built.
class CandidateSources {
 public:
  explicit CandidateSources(const sweep::SweepPlan& plan);
  /// The key of `x` (the bits of each value), for its inner runs or the
  /// out-of-sample runs.
  static std::string key(const std::vector<double>& x, bool out_of_sample);
  /// Throws std::invalid_argument for a key that key() did not make.
  const sweep::SweepSource& operator()(const std::string& key);
  /// The expanded plans: the search's, and the out-of-sample check's once a
  /// key asked for it (else nullptr).
  std::shared_ptr<const ExpandedPlan> inner() const { return inner_; }
  std::shared_ptr<const ExpandedPlan> out_of_sample() const { return oos_; }

 private:
  std::shared_ptr<const ExpandedPlan> inner_, oos_;  // oos_: once needed
  std::string key_;
  sweep::SweepSource source_;
};

/// Runs the search of `tune_spec(plan)` and writes `options.output`. Throws
/// InputError (exit 2) before any run for a plan without a tune block, an
/// existing output without --overwrite/--resume, a journal without
/// --resume, or resuming another spec's journal.
TuneSummary run_tune(const sweep::SweepPlan& plan, const TuneOptions& options);

void print_summary(std::ostream& os, const sweep::SweepPlan& plan, const TuneSummary& s);

/// `slung info` of a tuning file: the best candidate (decision values), its
/// objective in and out of sample, which constraints hold where, the verdict.
/// False (nothing written) for a file without a /tune group.
bool print_tuning_file(std::ostream& os, const io::ResultsReader& reader);

}  // namespace slung::tune
