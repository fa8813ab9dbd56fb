#pragma once
/// \file journaled_run.hpp
/// The one engine under every command that writes a results file through a
/// checkpoint journal (`slung run`, `slung tune`, any later adaptive design;
/// docs/DECISIONS.md "Runner and HDF5", "Tuning"). It owns preparing the
/// output (checks, the one-writer lock, every refusal's wording), the resume
/// decision, the journal, the reorder window and the finished file. A design
/// drives it one Batch at a time: a sweep asks for its shard's runs in one
/// batch; a tuning asks for a candidate's inner runs, reads their rows, and
/// from them chooses the next candidate (a bisection its next point, a
/// Markov chain its next state). Runs already in the journal are not run
/// again, so a resume that replays the design from the start with the same
/// rows asks for the same batches and writes the same file.
#include <slung/io/results.hpp>
#include <slung/sweep/runner.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace slung::sweep {

/// What a journal and its finished file belong to: a resume refuses a
/// journal or a file of anything else.
struct JournalIdentity {
  std::string journal_hash;        ///< the journal header's spec_hash
  std::string file_hash;           ///< the finished file's spec_hash attribute
  std::uint64_t n_runs_total = 0;  ///< the journal header's
  int n_uav = 0;                   ///< of every run (the columns depend on it)
};

/// Runs `runs` (indices of `source`, each once) and puts them in the file in
/// this order. Run i is journaled as record journal_base + i and is row
/// file_base + i of the file (docs/FILE_FORMAT.md "Checkpoint").
struct Batch {
  const SweepSource* source = nullptr;
  std::string key;  ///< ExecutionContext::source_key (MPI workers rebuild `source` from it)
  std::vector<std::size_t> runs;
  std::uint64_t journal_base = 0, file_base = 0;
  bool trajectories = true;  ///< false: kept trajectories are dropped (a tuning file holds none)
  bool progress = false;     ///< draw the progress (RunnerOptions::progress) over this batch
};

/// What one Batch did.
struct BatchResult {
  std::size_t resumed = 0;  ///< taken from the journal
  std::size_t ran = 0;      ///< finished here
  bool complete = false;    ///< every run of the batch is in the file (else: interrupted or failed)
};

/// Each row of a batch, in batch order, as it goes to the file.
using RowSink = std::function<void(const io::ResultRow&)>;

class JournaledRun {
 public:
  /// Every refusal happens here, before any run (InputError, exit 2): a
  /// thread count check_threads refuses, an output of the wrong kind
  /// (check_output_kind), a locked output (second_writer), an existing
  /// output or journal without --overwrite or --resume, a journal or file of
  /// another spec or shard with --resume, an unwritable output path.
  JournaledRun(const JournalIdentity& identity, const RunnerOptions& options);
  ~JournaledRun();
  JournaledRun(const JournaledRun&) = delete;
  JournaledRun& operator=(const JournaledRun&) = delete;

  /// --resume found the finished file: nothing to do (the constructor said so).
  bool already_complete() const;
  /// Finished runs the journal held when it was opened.
  std::size_t journaled_runs() const;

  /// Runs what of `batch` is not journaled yet through the executor, one
  /// writer thread journaling each finished run and putting them in order
  /// into the file and `sink`. Stops early after a signal
  /// (InterruptGuard::requested()); throws when a write fails.
  BatchResult run(const Batch& batch, const RowSink& sink = {});

  /// Writes /params (row i's scenario, params(i); with `leaves`, flattened)
  /// and the attributes (`info` with threads, ranks and shard set here) and
  /// the extra groups, renames the file into place and removes the journal.
  void finish(io::FileInfo info, const std::function<nlohmann::json(std::size_t)>& params,
              const io::ResultsFileWriter::LeavesOf& leaves, const io::ParamDocs& docs,
              const std::vector<io::ExtraGroup>& extra = {});
  /// Interrupted or ended short: syncs and closes the journal, which is kept.
  void keep_journal();
  /// Nothing ran (the design refused to start): closes the journal and
  /// removes it unless it was resumed.
  void abandon();
  /// "; the finished runs are kept in OUT.ckpt; when the cause is fixed,
  /// finish it with: RESUME_HINT", for an error's message.
  std::string kept_hint() const;

  const std::string& checkpoint() const;
  std::size_t failed_runs() const;               ///< rows in the file so far whose status is a failure
  const std::vector<std::size_t>& by_status() const;  ///< rows in the file so far, by RunStatus
  int threads() const;
  int ranks() const;
  std::size_t peak_window_rows() const;
  double journal_cpu_seconds() const;  ///< of the writer threads, summed over batches
  double hdf5_cpu_seconds() const;     ///< after finish()
  double write_seconds() const;        ///< appending rows and finish()

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace slung::sweep
