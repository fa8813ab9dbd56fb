#pragma once
/// \file runner.hpp
/// The sweep runner (docs/DECISIONS.md "Runner and HDF5"), a design of the
/// journaled-run engine (journaled_run.hpp) that asks for its shard's runs in
/// one batch. An executor
/// (executor.hpp: OpenMP threads, or MPI ranks) runs the runs of this shard,
/// each with its own scenario and workspace (in simulate()); one writer
/// thread appends finished runs to the checkpoint journal (checkpoint.hpp),
/// puts them in run order through a bounded reorder window, streams them to
/// the HDF5 file and draws the progress. So a run's row depends only on
/// (spec, run index), memory does not grow with the sweep, and the file's
/// datasets are the same for any thread or rank count, for shards + merge,
/// and for kill + resume (docs/FILE_FORMAT.md lists the nondeterministic
/// exceptions).
#include <slung/io/results.hpp>
#include <slung/sim/run.hpp>
#include <slung/sweep/spec.hpp>

#include <csignal>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace slung::sweep {

/// `--shard K/N`: this process runs the runs with index % N == K − 1
/// (K is 1-based on the command line, `index` here is 0-based).
struct Shard {
  std::size_t index = 0;
  std::size_t count = 1;
  bool contains(std::size_t run) const { return run % count == index; }
  std::string text() const;  ///< "K/N", 1-based
};
/// Parses "K/N" (1 ≤ K ≤ N). Throws InputError at `--shard`.
Shard parse_shard(const std::string& text);

/// How to run one scenario; simulate() unless a test injects another.
using RunFunction = std::function<RunResult(const Scenario&, const RunOptions&)>;

/// What the runner needs of a sweep (from a SweepPlan, or built by a test).
struct SweepSource {
  std::size_t size = 0;
  std::function<Scenario(std::size_t)> scenario;  ///< resolved; may throw InputError
  std::function<std::uint64_t(std::size_t)> seed;
  std::string spec_text, spec_hash, spec_name;
  std::vector<std::string> varied;
  TrajectorySelection trajectories;
  /// Values stored as /params columns besides the resolved scenario's, an
  /// object {dotted path: value}; optional. Design bookkeeping (paths
  /// starting with `_`, e.g. `_saltelli.sample`) is always stored; any other
  /// path only where the resolved scenario has no value there — a derived
  /// input that resolution replaces (plant.load.cable_angle_deg → lengths).
  std::function<nlohmann::json(std::size_t)> extra_params;
  int n_uav = 0;  ///< of every run (metric columns depend on it)
};

/// The /params object of one run: its resolved scenario as JSON (empty when
/// the scenario cannot be built) with `extra_params` merged in as described
/// there. What every writer of a results file stores (run, merge, replay).
nlohmann::json run_params(const SweepSource& source, std::size_t run);
/// The same from the run's scenario, already resolved.
nlohmann::json run_params(const SweepSource& source, std::size_t run, const Scenario& scenario);

/// The SweepSource of a plan (n_uav from run 0). Throws InputError if the
/// plan varies n_uav (one file holds one team size).
SweepSource source_from_plan(const SweepPlan& plan);

enum class ProgressMode { automatic, bar, plain, none };

/// While one lives, SIGINT, SIGTERM and SIGHUP (a closed terminal or ssh
/// session) ask the work to stop (requested() turns true; runs in flight
/// finish, the journal is kept, the command says how to resume and exits
/// 130 whichever of the three it was); a second signal kills at once (the
/// journal survives that too).
class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;
  static bool requested();

 private:
  struct sigaction old_int_ {}, old_term_ {}, old_hup_ {};
};

class Executor;  // executor.hpp

struct RunnerOptions {
  std::string output;        ///< the .h5 file; the journal is output + ".ckpt"
  int threads = 0;           ///< 0 = OpenMP's default
  bool resume = false;
  bool overwrite = false;
  Shard shard;
  ProgressMode progress = ProgressMode::automatic;  ///< automatic: bar on a TTY
  double sync_seconds = 2.0;  ///< fdatasync the journal at least this often
  RunFunction run;           ///< empty = simulate
  std::ostream* log = nullptr;  ///< progress + summary; nullptr = std::cerr
  std::string resume_hint;   ///< command printed after Ctrl-C ("slung run SPEC --resume")
  /// Unit and description of each /params path (optional).
  io::ParamDocs param_docs;
  /// Who runs the runs (executor.hpp); nullptr = this process's threads.
  Executor* executor = nullptr;
};

struct SweepSummary {
  std::size_t total = 0;      ///< runs of this shard
  std::size_t done = 0;       ///< finished (including resumed)
  std::size_t resumed = 0;    ///< taken from the journal
  std::vector<std::size_t> by_status;  ///< indexed by RunStatus
  double wall_seconds = 0.0;
  double write_seconds = 0.0;  ///< of wall_seconds: finishing the HDF5 file (/params, close)
  std::size_t peak_window_rows = 0;  ///< most rows held waiting for an earlier run
  /// CPU time of the two writing threads while runs came in: the runner's
  /// (journal, reorder window) and the file's (HDF5); a benchmark's figures.
  double journal_cpu_seconds = 0.0;
  double hdf5_cpu_seconds = 0.0;
  int threads = 1;           ///< per process
  int ranks = 1;             ///< processes (MPI ranks) that ran it
  bool interrupted = false;   ///< SIGINT/SIGTERM: journal kept, exit 130
  bool already_complete = false;  ///< --resume found the finished file
  std::string output;
};

/// The most threads one process starts (-j). Far beyond the cores nothing is
/// gained, and at about 10^5 OpenMP's thread creation fails by crashing.
inline constexpr int kMaxThreads = 1024;
/// Throws InputError (exit 2, named "-j") unless 0 ≤ threads ≤ kMaxThreads
/// (0: OpenMP's default).
void check_threads(int threads);

/// Runs a sweep to `options.output`. Throws InputError (exit 2) before any
/// run for: a thread count check_threads refuses, an existing output without --overwrite/--resume, a journal
/// without --resume, resuming a different spec (hash or shard differs), an
/// output path that cannot be written.
SweepSummary run_sweep(const SweepSource& source, const RunnerOptions& options);

/// Units and description of a /params column: the scenario registry's, or
/// the design's bookkeeping (`_saltelli.*`). Run, merge and replay all use it.
std::pair<std::string, std::string> param_doc(const std::string& path);

/// The file-level metadata common to sweep, sim, replay and merge.
io::FileInfo base_file_info(const SweepSource& source);
io::Columns columns_for(int n_uav);

/// Runs one run as the runner does (with a rerun for trajectory "failed"
/// selections); never throws: a scenario that cannot be built is `invalid`.
struct OneRun {
  io::ResultRow row;
  Trajectory trajectory;
  bool has_trajectory = false;
};
OneRun run_one(const SweepSource& source, std::size_t run, const RunFunction& fn, bool force_trajectory = false,
               int every_override = 0);

/// Prints the final summary (counts by status, wall time, runs/s, how to look
/// at the file; with `python`, an interpreter that has h5py and pandas, also
/// a one-line recipe that reads the metrics).
void print_summary(std::ostream& os, const SweepSummary& s, const std::string& python = "");

}  // namespace slung::sweep

namespace slung::sweep {

/// `slung merge`: joins shard files of one spec into the file a single
/// machine would have written (params re-expanded from the spec text).
/// Throws InputError for shards of different specs, overlapping or missing
/// runs, or an existing output without `overwrite`.
struct MergeSummary {
  std::size_t runs = 0;
  std::size_t trajectories = 0;
};
MergeSummary merge_files(const std::vector<std::string>& shards, const std::string& output, bool overwrite);

/// `slung replay`: re-runs run `run` of a results file alone (spec from the
/// file's `spec` attribute), with its trajectory, and compares its row bit
/// for bit with the stored one (nondeterministic columns excluded).
struct ReplayResult {
  SweepSource source;
  OneRun run;
  io::ResultRow stored;
  bool identical = false;
  std::vector<std::string> differences;  ///< names of differing columns
  std::size_t compared = 0;              ///< columns compared
};
ReplayResult replay_run(const std::string& file, std::size_t run, int every = 1, const RunFunction& fn = {});

/// The SweepSource of a file's stored spec: its plan's rows, unless a layer
/// that owns a block of the spec (register_spec_block) rebuilds the rows of
/// its files (register_file_source; a tuning file's rows: tune/source.hpp).
SweepSource source_from_file(const io::ResultsReader& reader);

/// The rows of a file whose spec has a block of another layer: the
/// SweepSource of every row, or nothing when the plan is not its.
using FileSourceReader = std::function<std::optional<SweepSource>(const SweepPlan&, const io::ResultsReader&)>;
/// Registers a reader (before any file is read); source_from_file asks each in turn.
void register_file_source(FileSourceReader reader);

/// Writes the single-row file of one run (`slung sim`, `slung replay`). `replay_of`: the results file
/// the run was replayed from (attributes replay_of and replay_run; docs/FILE_FORMAT.md), "" for sim.
void write_single_run(const std::string& output, const SweepSource& source, const OneRun& run,
                      const std::string& replay_of = "");

}  // namespace slung::sweep

// Preparing an output: the journaled-run engine's (journaled_run.cpp), so
// every command refuses an output in the same words.
namespace slung::sweep {
class OutputLock;  // checkpoint.hpp

/// Refuses (InputError → exit 2, whatever the flags) an output `path` that
/// exists as anything but a regular file: a directory, a device, a FIFO, a
/// socket, or a symbolic link (the file is renamed over its path, which
/// would replace the link, not write where it points; docs/DECISIONS.md);
/// the same for the journal and the temporary beside it (path + ".ckpt",
/// path + ".tmp"), which slung opens and truncates.
void check_output_kind(const std::string& path);

/// Before any run: check_output_kind, then refuses an existing `path`
/// without `overwrite` or a place that cannot be written (InputError → exit
/// 2); creates missing parent directories.
void prepare_output(const std::string& path, bool overwrite);

/// prepare_output under the one-writer lock of `path` (checkpoint.hpp
/// OutputLock), taken first: for the commands that write a results file
/// without a journal (`sim`, `replay`, `merge`). Keep the lock until the
/// file is written.
[[nodiscard]] OutputLock lock_and_prepare_output(const std::string& path, bool overwrite);

/// The output file that `-o given` names: `given` ending in '/' is a
/// directory (made if missing) to write `default_name` in; any other
/// `given` is the file itself and must not be an existing directory
/// (InputError at --output, with the hint).
std::string output_file(const std::string& given, const std::string& default_name);
}  // namespace slung::sweep
