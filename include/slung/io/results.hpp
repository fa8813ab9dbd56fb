#pragma once
/// \file results.hpp
/// The HDF5 results file (docs/FILE_FORMAT.md). The writer takes result
/// rows in run order as they come (ResultsFileWriter) or all at once
/// (write_results_file), then the resolved scenarios (for /params), so equal
/// inputs give equal datasets whatever produced them (thread count, shards +
/// merge, kill + resume, MPI). The reader gives back what replay, info,
/// merge and the tests need, and verifies the file's checksums first.
///
/// Not thread-safe (Debian's HDF5 is built without thread safety): only one
/// thread may call into this module at a time.
#include <slung/sim/run.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace slung::io {

inline constexpr int kFormatVersion = 2;  ///< 2: HDF5 1.10 format, checksums (FILE_FORMAT.md)

/// One run's outcome, as one row of the per-run datasets.
struct ResultRow {
  std::uint64_t run = 0;   ///< global run index in the sweep
  std::uint64_t seed = 0;  ///< the run's stream seed
  RunStatus status = RunStatus::not_run;
  std::string message;
  double t_fail = 0.0;          ///< s; NaN when the run did not fail
  std::vector<double> metrics;  ///< aligned with the file's metric columns
  std::vector<double> uub;      ///< aligned with the file's uub columns
};

/// Row from a simulate() result (t_fail < 0 becomes NaN).
ResultRow make_row(std::uint64_t run, std::uint64_t seed, const RunResult& result);

/// Root attributes. `shard` is "K/N" (1-based K) for a shard file and "1/1"
/// for a whole sweep; n_runs counts the rows of this file, n_runs_total the
/// runs of the whole sweep.
struct FileInfo {
  std::string tool_version;
  std::string git_sha;
  std::string spec;       ///< canonical spec JSON text (base inlined)
  std::string spec_hash;
  std::string spec_name;
  std::string created;    ///< ISO 8601 UTC; nondeterministic
  std::int64_t threads = 1;  ///< per process; nondeterministic
  std::int64_t ranks = 1;    ///< processes (MPI ranks); nondeterministic
  std::uint64_t n_runs = 0;
  std::uint64_t n_runs_total = 0;
  std::uint64_t n_ok = 0;
  std::uint64_t n_failed = 0;
  std::int64_t n_uav = 0;
  std::vector<std::string> varied_params;
  std::string shard = "1/1";
  /// A `slung replay` file: the results file its run was replayed from (as given), else "".
  std::string replay_of;
  std::uint64_t replay_run = 0;  ///< and that run's index there (= /run[0]), when replay_of is set
};

/// The columns of /metrics and /uub, in order (metric_columns(n_uav),
/// uub_columns()). Columns whose values record wall time get the attribute
/// nondeterministic=1 (see is_nondeterministic_column).
struct Columns {
  std::vector<ColumnInfo> metrics;
  std::vector<ColumnInfo> uub;
};
/// True for columns that measure wall time (name contains "wall").
bool is_nondeterministic_column(const std::string& name);
/// True for a /params path that is a design's bookkeeping, not a scenario key
/// (a leading `_`, e.g. `_saltelli.block`; docs/FILE_FORMAT.md).
bool is_design_bookkeeping(const std::string& path);

/// Unit and description of a /params dataset, by its dotted path.
using ParamDocs = std::function<std::pair<std::string, std::string>(const std::string& path)>;

/// A flattened leaf of a resolved scenario: dotted path and JSON value (a
/// scalar, or an array of numbers). Objects recurse by key, arrays of
/// objects or arrays by index (`obstacles.0.center`, `formation.offsets.1`);
/// empty arrays give no leaf.
std::vector<std::pair<std::string, nlohmann::json>> flatten_params(const nlohmann::json& resolved);

/// A 1-D dataset of a group beside the sweep layout (ExtraGroup).
struct ExtraDataset {
  std::string name;
  std::vector<double> values;
  bool integer = false;  ///< stored as int64 (values are whole numbers)
  std::string units, description;
};
/// A group beside the sweep layout, e.g. `slung tune`'s /tune and /tune/x
/// (docs/FILE_FORMAT.md): datasets and attributes (text or numbers).
struct ExtraGroup {
  std::string path;  ///< "tune", "tune/x": a parent before its children
  std::vector<ExtraDataset> datasets;
  std::vector<std::pair<std::string, std::string>> text;
  std::vector<std::pair<std::string, double>> numbers;
};

/// Writes a results file row by row, in ascending run order: rows wait in
/// one block of kRowBlock, then go to extendible chunked datasets, so memory
/// does not grow with the file. The file is `path + ".tmp"` until finish()
/// has closed it, synced it and renamed it over `path`; a writer destroyed
/// before that removes the temporary. Every HDF5 call is checked: a failure
/// throws std::runtime_error naming the file and the cause (e.g. "No space
/// left on device"). Every chunk carries a Fletcher-32 checksum, every
/// string dataset a CRC-32 attribute; the reader verifies both.
class ResultsFileWriter {
 public:
  static constexpr std::size_t kRowBlock = 1024;  ///< rows per chunk and per write

  ResultsFileWriter(const std::string& path, Columns columns);
  ~ResultsFileWriter();
  ResultsFileWriter(const ResultsFileWriter&) = delete;
  ResultsFileWriter& operator=(const ResultsFileWriter&) = delete;

  /// The next row; its run must exceed every earlier row's. Rows and
  /// trajectories are written by a thread of the writer's own, in the order
  /// given; a failure is thrown by the next call (append, append_trajectory
  /// or finish).
  void append(const ResultRow& row);
  /// A kept trajectory (any order of runs).
  void append_trajectory(std::uint64_t run, RunStatus status, Trajectory trajectory);
  std::uint64_t rows() const;
  /// CPU time of the writer's HDF5 thread so far (a benchmark's figure).
  double hdf5_cpu_seconds() const;

  /// Writes /params (`params(i)` is the resolved scenario JSON of row i,
  /// called twice per row: once for the union of leaves, once to write; from
  /// several OpenMP threads at once, so it must be thread-safe), the
  /// root attributes (n_runs, n_ok, n_failed counted here), then closes,
  /// syncs and renames. `params` may be empty (an empty /params group).
  void finish(const FileInfo& info, const std::function<nlohmann::json(std::size_t row)>& params,
              const ParamDocs& param_docs = {}, const std::vector<ExtraGroup>& extra = {});
  /// Row `row`'s /params already flattened (what flatten_params gives).
  using LeavesOf = std::function<std::vector<std::pair<std::string, nlohmann::json>>(std::size_t row)>;
  /// finish() for a writer that has each row's /params flattened already
  /// (`slung tune`, docs/DECISIONS.md "Tuning"): `leaves` writes /params;
  /// `params` (the same values as JSON) only the one-run file's scenario.
  void finish(const FileInfo& info, const std::function<nlohmann::json(std::size_t row)>& params,
              const LeavesOf& leaves, const ParamDocs& param_docs = {}, const std::vector<ExtraGroup>& extra = {});

 private:
  void create();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Everything write_results_file needs (a whole file from rows in memory:
/// sim, replay, merge, tests).
struct WriteInput {
  FileInfo info;  ///< n_runs, n_ok, n_failed are recomputed from rows
  Columns columns;
  const std::vector<ResultRow>* rows = nullptr;  ///< sorted by run, no duplicates
  std::function<nlohmann::json(std::size_t row)> params;
  ParamDocs param_docs;  ///< optional
  /// Runs that have a trajectory (ascending), and how to get each one.
  std::vector<std::uint64_t> trajectory_runs;
  std::function<Trajectory(std::uint64_t run)> load_trajectory;
  std::vector<ExtraGroup> extra;  ///< optional groups beside the layout
};

/// ResultsFileWriter over `input`: `path` is either absent, the old file, or
/// complete. Throws std::runtime_error on failure.
void write_results_file(const std::string& path, const WriteInput& input);

/// Reads a results file. Throws InputError when `path` is not a readable
/// slung results file.
class ResultsReader {
 public:
  explicit ResultsReader(const std::string& path);
  ~ResultsReader();
  ResultsReader(ResultsReader&&) noexcept;
  ResultsReader& operator=(ResultsReader&&) noexcept;

  const std::string& path() const;
  const FileInfo& info() const;
  const Columns& columns() const;  ///< names, units, descriptions in file order
  std::vector<ResultRow> rows() const;
  std::vector<std::uint64_t> runs() const;  ///< the /run column, in file order

  /// The rows in file order, `block_rows` at a time, so memory is bounded by
  /// the block, not the file (merge). The status texts' checksum is checked
  /// when the last row has been read. Throws InputError on a damaged file.
  class RowStream {
   public:
    explicit RowStream(const ResultsReader& reader, std::size_t block_rows = 1024);
    /// The next row into `row`; false after the last one.
    bool next(ResultRow& row);

   private:
    void read_block();
    const ResultsReader* reader_;
    std::size_t block_rows_, n_rows_, next_row_ = 0, in_block_ = 0;
    std::vector<ResultRow> block_;
    std::uint32_t message_crc_ = 0;
  };
  /// Dataset paths under /params (e.g. "plant.load.mass"), sorted.
  std::vector<std::string> param_names() const;
  /// A 1-D numeric dataset (any integer, float or enum type) as doubles;
  /// `dataset` is a full path, e.g. "/params/plant.load.mass".
  std::vector<double> numeric_column(const std::string& dataset) const;
  /// The attributes of a group (e.g. "/tune"): numbers (any numeric scalar)
  /// and texts; `exists` false (and both empty) when the file has no such group.
  struct GroupAttributes {
    bool exists = false;
    std::map<std::string, double> numbers;
    std::map<std::string, std::string> text;
  };
  GroupAttributes group_attributes(const std::string& group) const;
  /// Shape of a dataset (e.g. {n_runs, 3}).
  std::vector<std::size_t> shape(const std::string& dataset) const;
  std::vector<std::uint64_t> trajectory_runs() const;  ///< ascending
  Trajectory trajectory(std::uint64_t run) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Every dataset of a file (full path → its values as bytes, vlen strings as
/// their text), for comparing files. Datasets whose attribute
/// nondeterministic=1 are skipped when `skip_nondeterministic`. Attributes are
/// compared by attribute_contents.
std::map<std::string, std::string> dataset_contents(const std::string& path,
                                                    bool skip_nondeterministic = true);
/// Every attribute of every group and dataset ("/metrics/x@units" → its value
/// as bytes, strings as text), for comparing files; the root attributes the
/// file lists in `nondeterministic_attributes` and the dimension scales'
/// lists of object references (file addresses) are left out.
std::map<std::string, std::string> attribute_contents(const std::string& path);

/// True once a ResultsFileWriter had to leave a file open: HDF5 met a write
/// error it cannot recover from (on a filesystem without fallocate, where
/// space cannot be reserved ahead). HDF5 would crash closing it at exit, so
/// the process should end with std::_Exit once its messages are out.
bool hdf5_file_abandoned();

/// CPU time of the calling thread so far (s): the writing threads' cost in
/// benchmarks.
double thread_cpu_seconds();

/// ISO 8601 UTC of now, e.g. "2026-12-13T13:45:00Z".
std::string utc_now_iso8601();

}  // namespace slung::io
