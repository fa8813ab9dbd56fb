#pragma once
/// \file boundary.hpp
/// The failure-boundary search (a spec's `boundary` block; docs/DECISIONS.md
/// "Boundary search", docs/FILE_FORMAT.md "Boundary files"): for every point
/// of the spec's other designs (grid, zip, random: the outer points) it finds
/// where the runs start to fail along one scenario axis. A coarse scan of
/// `scan` evenly spaced axis values, then a bisection of every change between
/// neighbouring scan values (ok → failed and failed → ok) until the bracket is
/// at most `tolerance` wide. Along the axis a point keeps its seed (common
/// random numbers), so the axis alone moves the run.
///
/// The search goes in rounds: round 0 is every point's scan, each later round
/// one midpoint of every open bracket of every point. A round is one batch of
/// the journaled-run engine (journaled_run.hpp), so the points run in
/// parallel, the bisections' steps are sequential per bracket, and what a
/// round asks for depends only on the rows before it: the file is the same
/// for any -j, MPI rank count and after kill + --resume.
#include <slung/io/results.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace slung::sweep {
class Executor;
}

namespace slung::boundary {

/// When a run counts as failed: its status is not ok (always), or, with a
/// metric, that metric is above `above` / below `below` or not a number.
struct FailCondition {
  std::string metric;  ///< "" = the status alone; else a /metrics column or `uub.<column>`
  double above = 0.0, below = 0.0;
  bool has_above = false, has_below = false;
  std::string text() const;  ///< "status not ok", "status not ok or tension_max > 20"
  bool fails(const io::ResultRow& row, const io::Columns& columns) const;
};

/// A spec's `boundary` block.
struct BoundarySpec : sweep::SpecExtension {
  sweep::ScenarioKey axis;   ///< a numeric scenario key, not varied by the other designs
  double lo = 0.0, hi = 0.0;  ///< `range`
  double tolerance = 0.0;    ///< bisection stops at brackets at most this wide
  std::size_t scan = 0;      ///< scan values, lo and hi included (≥ 2)
  FailCondition fails;
  /// Bisection steps that bring a scan interval to the tolerance.
  std::size_t bisection_steps() const;
  double scan_value(std::size_t k) const;  ///< lo + k (hi − lo)/(scan − 1), exact at both ends
};

/// The spec's `boundary` block, or nullptr without one.
const BoundarySpec* boundary_spec(const sweep::SweepPlan& plan);
/// The most runs the search can take: points × (scan + (scan − 1) × bisection_steps()).
std::size_t max_runs(const sweep::SweepPlan& plan);

/// One run the search asks for: outer point `point` (a run index of the
/// plan) with the axis at `value`.
struct Probe {
  std::size_t point = 0;
  double value = 0.0;
  int stage = 0;  ///< 0 scan, 1 bisection
};

/// A bracket along the axis: `lo` and `hi` are run axis values, one ok and
/// one failed (`direction` +1: ok at lo, failed at hi; −1 the reverse).
struct Bracket {
  double lo = 0.0, hi = 0.0;
  int direction = 1;
};

/// What the search found at one outer point.
struct PointResult {
  std::vector<Bracket> brackets;  ///< every change of the scan, after bisection, in axis order
  std::size_t changes = 0;        ///< changes between neighbouring scan values
  std::size_t runs = 0;
  /// The lowest failure's bracket: the last ok axis value below the lowest
  /// failed one (NaN when the lowest scan value fails) and that failed value
  /// (NaN when nothing in range fails).
  double last_ok = 0.0, first_failed = 0.0;
  /// At most one change along the scan (either way: an axis can fail below a value as well as above it).
  bool monotone() const { return changes <= 1; }
};

/// The search itself, on failed/ok answers only (tested alone with known
/// edges): next() gives a round's probes, tell() their answers, in order.
class Search {
 public:
  Search(std::size_t points, double lo, double hi, std::size_t scan, double tolerance);
  /// The next round's probes (empty: done).
  std::vector<Probe> next();
  /// Whether each probe of the last next() failed.
  void tell(const std::vector<bool>& failed);
  bool done() const;
  std::vector<PointResult> results() const;

 private:
  struct Open {
    std::size_t point;
    double ok, failed;  // axis values of the bracket's ok and failed ends
  };
  std::size_t points_, scan_;
  double lo_, hi_, tolerance_;
  int round_ = 0;
  std::vector<Probe> asked_;
  std::vector<std::vector<std::pair<double, bool>>> scanned_;  // per point: (value, failed) of the scan
  std::vector<std::vector<Open>> open_;                        // per point, in axis order
  std::vector<std::size_t> runs_;
};

/// What a search takes of the runner's options: output (the journal is
/// output + ".ckpt"), threads, resume, overwrite, log (a line per round;
/// nullptr = std::cerr), run (tests inject others), executor, resume_hint.
/// The progress is a line per round, whatever `progress` says; `shard` must
/// be the whole (the CLI refuses --shard).
using BoundaryOptions = sweep::RunnerOptions;

struct BoundarySummary {
  std::vector<PointResult> points;
  std::size_t runs = 0, resumed = 0, rounds = 0, nonmonotone = 0;
  std::vector<std::size_t> by_status;
  double wall_seconds = 0.0;
  int threads = 1;
  bool interrupted = false, already_complete = false;
  std::string output;
};

/// The journal of a boundary search: this prefix + the spec's hash.
inline constexpr char kJournalHashPrefix[] = "boundary:";

/// Runs the search into `opt.output` (every run a row; the /boundary group).
/// Refusals as the engine's (JournaledRun), exit 2 before any run.
BoundarySummary run_boundary(const sweep::SweepPlan& plan, const BoundaryOptions& opt);

struct OuterPoints;  // the plan's runs, expanded once (boundary.cpp)

/// The sources of a search's rounds by key, for MPI workers (sweep::mpi::serve).
class RoundSources {
 public:
  explicit RoundSources(const sweep::SweepPlan& plan);
  static std::string key(const std::vector<Probe>& probes);
  const sweep::SweepSource& operator()(const std::string& key);

 private:
  sweep::SweepPlan plan_;
  std::shared_ptr<const OuterPoints> points_;
  std::string key_;
  sweep::SweepSource source_;
};

/// The rows of probes `probes` as a sweep source (row i: probes[i]).
sweep::SweepSource probe_source(const sweep::SweepPlan& plan, const std::vector<Probe>& probes);

void print_summary(std::ostream& os, const sweep::SweepPlan& plan, const BoundarySummary& s);
/// `slung info`'s lines for a file with a /boundary group; false without one.
bool print_boundary_file(std::ostream& os, const io::ResultsReader& reader);

}  // namespace slung::boundary
