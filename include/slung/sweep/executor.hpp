#pragma once
/// \file executor.hpp
/// Who runs a sweep's runs: the journaled-run engine (journaled_run.hpp) owns
/// the checkpoint, the reorder window and the HDF5 file; an Executor only runs run indices and
/// hands back each finished run, in any order, from any thread. The local
/// executor runs them over this process's threads, one at a time each; an
/// MPI executor hands chunks of indices to other ranks. A run's row depends
/// only on (spec, run index), so the file does not depend on which executor,
/// how many ranks or threads, or the order runs finish in.
#include <slung/sweep/runner.hpp>

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace slung::sweep {

/// Thread-safe sink of finished runs (the runner's queue to its writer).
using Deliver = std::function<void(OneRun&&)>;

struct ExecutionContext {
  const SweepSource* source = nullptr;
  const RunFunction* run = nullptr;  ///< empty function = simulate
  int threads = 1;                   ///< per process
  /// Names `source` to processes that cannot be handed a pointer (an MPI
  /// worker turns it back into the SweepSource; mpi.hpp serve()): empty for
  /// a sweep's one source, a candidate's decision values for a tuning.
  std::string source_key;
  /// True once the runner wants no more runs started (Ctrl-C, a write
  /// error). Runs in flight may still be delivered; the executor returns
  /// once it has started no new ones and its in-flight runs are delivered
  /// or dropped.
  std::function<bool()> stop_requested;
};

class Executor {
 public:
  virtual ~Executor() = default;
  /// Runs every index of `todo` (ascending) unless stopped; returns when done.
  virtual void execute(const std::vector<std::size_t>& todo, const ExecutionContext& ctx, const Deliver& deliver) = 0;
  /// Processes that run the sweep (1 unless MPI); stored as the file's `ranks`.
  virtual int ranks() const { return 1; }
};

/// OpenMP over this process's threads, `schedule(dynamic, 1)`: runs differ
/// in cost by 10x (docs/DECISIONS.md "Tuning" on its cost between candidates).
class LocalExecutor final : public Executor {
 public:
  void execute(const std::vector<std::size_t>& todo, const ExecutionContext& ctx, const Deliver& deliver) override;
};

/// A finished run as bytes (the checkpoint's record payloads: an optional
/// trajectory record then the row record, each length-prefixed), for sending
/// between processes. decode_run(encode_run(r)) == r bit for bit.
std::string encode_run(const OneRun& run);
/// Throws std::runtime_error on a malformed buffer.
OneRun decode_run(const std::string& bytes);

}  // namespace slung::sweep
