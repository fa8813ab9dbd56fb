#pragma once
/// \file mpi.hpp
/// One sweep over MPI ranks (built when MPI is found: SLUNG_HAVE_MPI;
/// docs/DECISIONS.md "MPI and Slurm"). Rank 0 calls run_sweep() with an
/// MpiExecutor: it owns the checkpoint, the progress and the file, hands
/// chunks of run indices to the ranks that ask for them and computes with its
/// own threads meanwhile. Every other rank calls serve() with the SweepSource
/// of the same spec: it runs the chunks it gets and sends each finished run
/// back as encode_run() bytes. No other rank touches the output.
///
/// All MPI calls are made by the thread that called MPI_Init
/// (MPI_THREAD_FUNNELED); the computing threads only exchange data with it.
#include <slung/sweep/executor.hpp>

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace slung::sweep::mpi {

/// True if an MPI launcher started this process (mpirun, srun --mpi=pmix or
/// pmi2). Throws InputError for `srun -n N` (N > 1) without an MPI plugin:
/// each task would run the whole sweep into the same file.
bool launched();

/// MPI_Init_thread (FUNNELED) in the constructor, MPI_Finalize in the
/// destructor. At most one per process.
class Session {
 public:
  Session();
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  /// Every rank's `value` in rank order; a collective (every rank calls it).
  std::vector<int> allgather(int value) const;

 private:
  int rank_ = 0, size_ = 1;
};

struct MpiOptions {
  int root_threads = -1;  ///< rank 0's computing threads; -1: as many as every rank (ctx.threads)
};

/// Rank 0's executor. Between sweeps the workers wait in serve(); release()
/// lets them go.
class MpiExecutor final : public Executor {
 public:
  explicit MpiExecutor(const Session& session, MpiOptions options = {});
  void execute(const std::vector<std::size_t>& todo, const ExecutionContext& ctx, const Deliver& deliver) override;
  int ranks() const override { return size_; }
  /// Makes every worker's serve() return `exit_code`. Call once, when rank 0
  /// is done (after run_sweep returned or threw), before the Session ends.
  void release(int exit_code);
  /// Runs each rank delivered in the last execute() (index 0: rank 0's threads).
  const std::vector<std::size_t>& runs_by_rank() const { return runs_by_rank_; }

 private:
  int size_;
  MpiOptions options_;
  bool released_ = false;
  std::vector<std::size_t> runs_by_rank_;
};

/// A worker's sweep source for each execute() of rank 0: `key` is that
/// call's ExecutionContext::source_key. The reference must stay valid until
/// the next call.
using SourceOf = std::function<const SweepSource&(const std::string& key)>;

/// A worker rank: runs the chunks rank 0 hands out (`threads` of them at a
/// time; 0 = OpenMP's default) until rank 0 calls release(); returns the code
/// given there. SIGINT and SIGTERM are ignored meanwhile: rank 0 decides when
/// to stop, and a launcher forwards them to every rank.
int serve(const Session& session, const SweepSource& source, const RunFunction& run, int threads);
/// The same for sweeps whose source changes between execute() calls
/// (`slung tune`: one per candidate; docs/DECISIONS.md "Tuning").
int serve(const Session& session, const SourceOf& source_of, const RunFunction& run, int threads);

}  // namespace slung::sweep::mpi
