// The MPI executor (mpi.hpp; docs/DECISIONS.md "MPI and Slurm").
//
// Messages, all MPI_BYTE on MPI_COMM_WORLD:
//   rank 0 -> worker, tag kDown: one kind byte, then
//     kBegin: a sweep begins; the rest is ctx.source_key, which the worker's
//            SourceOf turns into the sweep's SweepSource (a tuning's candidate),
//     kWork: the run indices (u64 each) to add to the worker's queue,
//     kEnd:  no more runs: finish the queue, then report done,
//     kStop: stop: drop the runs not started, finish those running, report done,
//     kExit: leave serve() with the i32 exit code that follows.
//   worker -> rank 0, tag kUp: u8 done, u32 runs wanted, then finished runs,
//     each a u64 length and encode_run() bytes. After `done` the worker sends
//     nothing until the next sweep begins.
// Rank 0 polls with MPI_Iprobe and short sleeps rather than blocking in
// MPI_Recv: OpenMPI's blocking receive spins a core, and rank 0's core is
// shared with its computing threads and the writer.
#include <slung/scenario.hpp>
#include <slung/sweep/mpi.hpp>

#include <mpi.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

namespace slung::sweep::mpi {

namespace {

constexpr int kDown = 1, kUp = 2;
enum Kind : std::uint8_t { kWork = 0, kEnd = 1, kStop = 2, kExit = 3, kBegin = 4 };
constexpr std::size_t kMaxMessage = std::size_t{64} << 20;  // split bigger batches (MPI counts are int)
constexpr double kChunkSeconds = 0.02;
constexpr double kMaxChunk = 4096;
using Clock = std::chrono::steady_clock;

bool env_set(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0';
}

template <class T>
void put(std::string& b, T v) {
  b.append(reinterpret_cast<const char*>(&v), sizeof v);
}
template <class T>
T get(const std::string& b, std::size_t& pos) {
  if (pos + sizeof(T) > b.size()) throw std::runtime_error("MPI message truncated");
  T v;
  std::memcpy(&v, b.data() + pos, sizeof v);
  pos += sizeof v;
  return v;
}

// Blocking: used by workers (rank 0 always receives) and for kExit.
void send(const std::string& b, int dest, int tag) {
  MPI_Send(b.data(), static_cast<int>(b.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD);
}

// Rank 0's sends, non-blocking: a blocking send of a big chunk could wait
// for a worker that is itself blocked sending its results to rank 0.
class Outgoing {
 public:
  void send(std::string b, int dest, int tag) {
    Item& it = items_.emplace_back();
    it.bytes = std::move(b);
    MPI_Isend(it.bytes.data(), static_cast<int>(it.bytes.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD, &it.req);
  }
  void progress() {
    int done = 1;
    while (!items_.empty() && done) {
      MPI_Test(&items_.front().req, &done, MPI_STATUS_IGNORE);
      if (done) items_.pop_front();
    }
  }
  ~Outgoing() {
    for (Item& it : items_) MPI_Wait(&it.req, MPI_STATUS_IGNORE);
  }

 private:
  struct Item {
    std::string bytes;
    MPI_Request req = MPI_REQUEST_NULL;
  };
  std::deque<Item> items_;  // a deque: the buffers of pending sends never move
};

// A pending message from `source` (MPI_ANY_SOURCE allowed) into `out`; false if none.
bool try_receive(int source, int tag, std::string& out, int& from) {
  int flag = 0;
  MPI_Status st;
  MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st);
  if (!flag) return false;
  int n = 0;
  MPI_Get_count(&st, MPI_BYTE, &n);
  out.resize(static_cast<std::size_t>(n));
  MPI_Recv(out.data(), n, MPI_BYTE, st.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  from = st.MPI_SOURCE;
  return true;
}

// Sleeps longer the longer nothing happens (20 us .. `max_us`): quick
// replies while busy, few wake-ups while idle.
class Backoff {
 public:
  explicit Backoff(int max_us) : max_us_(max_us) {}
  void idle() {
    us_ = std::min(max_us_, std::max(20, us_ * 2));
    std::this_thread::sleep_for(std::chrono::microseconds(us_));
  }
  void busy() { us_ = 0; }

 private:
  int max_us_, us_ = 0;
};
constexpr int kSweepPollUs = 250;   // during a sweep: a refill or a batch waits at most this
constexpr int kIdlePollUs = 2000;   // a worker between sweeps

std::string down(Kind k) { return std::string(1, static_cast<char>(k)); }

// ---- worker side

// One sweep on a worker: threads 1..T run the queue, thread 0 talks to rank 0.
class WorkerSweep {
 public:
  WorkerSweep(const SweepSource& src, const RunFunction& fn, int threads)
      : src_(src), fn_(fn), threads_(threads) {}

  void run() {
#pragma omp parallel num_threads(threads_ + 1)
    {
      if (omp_get_thread_num() == 0)
        communicate(omp_get_num_threads() - 1);
      else
        compute();
    }
  }

 private:
  void compute() {
    for (;;) {
      std::size_t run = 0;
      {
        std::unique_lock<std::mutex> lk(m_);
        cv_.wait(lk, [&] { return !queue_.empty() || end_; });
        if (queue_.empty()) return;
        run = queue_.front();
        queue_.pop_front();
        ++running_;
      }
      std::string bytes = encode_run(run_one(src_, run, fn_));  // invalid, not thrown, if the run throws
      std::lock_guard<std::mutex> lk(m_);
      outbox_.push_back(std::move(bytes));
      --running_;
      ++completed_;
    }
  }

  void communicate(int computing) {
    // Keep between `chunk` and 2 * `chunk` runs queued, a chunk being one
    // run per thread or what this rank finishes in kChunkSeconds, if more
    // (short runs): a thread never waits for a round trip, rank 0 gets a
    // request per ~20 ms of work, and at the end no rank holds more than
    // ~2 chunks of work, so a 10x cost spread still balances.
    const std::uint32_t threads = static_cast<std::uint32_t>(std::max(1, computing));
    std::uint32_t chunk = threads;
    bool asked = false;
    Backoff backoff(kSweepPollUs);
    std::string msg;
    Clock::time_point window = Clock::now();
    std::size_t done_at_window = 0;
    for (;;) {
      bool finished = false;
      std::uint32_t want = 0;
      std::string up(5, '\0');
      std::size_t n_runs = 0;
      {
        std::lock_guard<std::mutex> lk(m_);
        while (!outbox_.empty() && (n_runs == 0 || up.size() + outbox_.front().size() < kMaxMessage)) {
          put<std::uint64_t>(up, outbox_.front().size());
          up += outbox_.front();
          outbox_.pop_front();
          ++n_runs;
        }
        const Clock::time_point now = Clock::now();
        const double dt = std::chrono::duration<double>(now - window).count();
        if (dt >= kChunkSeconds) {
          const double per_chunk = double(completed_ - done_at_window) * kChunkSeconds / dt;
          chunk = static_cast<std::uint32_t>(std::clamp(per_chunk, double(threads), double(kMaxChunk)));
          window = now;
          done_at_window = completed_;
        }
        if (!end_ && !asked && queue_.size() < chunk) want = chunk;
        finished = end_ && queue_.empty() && running_ == 0 && outbox_.empty();
      }
      if (n_runs > 0 || want > 0 || finished) {
        up[0] = finished ? 1 : 0;
        std::memcpy(&up[1], &want, sizeof want);
        send(up, 0, kUp);
        asked = asked || want > 0;
        if (finished) return;
        backoff.busy();
      }
      int from = 0;
      if (try_receive(0, kDown, msg, from)) {
        backoff.busy();
        std::lock_guard<std::mutex> lk(m_);
        const Kind kind = static_cast<Kind>(msg.at(0));
        if (kind == kWork) {
          for (std::size_t pos = 1; pos < msg.size();) queue_.push_back(get<std::uint64_t>(msg, pos));
          asked = false;
        } else if (kind == kStop) {
          queue_.clear();
          end_ = true;
        } else {
          end_ = true;
        }
        cv_.notify_all();
      } else if (n_runs == 0 && want == 0) {
        backoff.idle();
      }
      if (computing == 0) run_one_inline();  // OpenMP gave this team no second thread
    }
  }

  void run_one_inline() {
    std::size_t run = 0;
    {
      std::lock_guard<std::mutex> lk(m_);
      if (queue_.empty()) return;
      run = queue_.front();
      queue_.pop_front();
    }
    std::string bytes = encode_run(run_one(src_, run, fn_));
    std::lock_guard<std::mutex> lk(m_);
    outbox_.push_back(std::move(bytes));
    ++completed_;
  }

  const SweepSource& src_;
  const RunFunction& fn_;
  int threads_;
  std::mutex m_;
  std::condition_variable cv_;
  std::deque<std::size_t> queue_;
  std::deque<std::string> outbox_;
  int running_ = 0;
  std::size_t completed_ = 0;
  bool end_ = false;
};

class IgnoreStopSignals {
 public:
  IgnoreStopSignals() {
    struct sigaction sa {};
    sa.sa_handler = SIG_IGN;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~IgnoreStopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

}  // namespace

bool launched() {
  if (env_set("OMPI_COMM_WORLD_SIZE") || env_set("PMIX_RANK") || env_set("PMI_RANK") || env_set("PMI_SIZE"))
    return true;
  const char* tasks = std::getenv("SLURM_STEP_NUM_TASKS");
  if (tasks != nullptr && std::atoi(tasks) > 1)
    throw InputError("srun", std::string("srun started ") + tasks +
                                 " tasks without MPI: each would do all the work into the same file; use "
                                 "`srun --mpi=pmix slung ...` (or mpirun inside the allocation)");
  return false;
}

Session::Session() {
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

Session::~Session() { MPI_Finalize(); }

std::vector<int> Session::allgather(int value) const {
  std::vector<int> all(static_cast<std::size_t>(size_));
  MPI_Request req;
  MPI_Iallgather(&value, 1, MPI_INT, all.data(), 1, MPI_INT, MPI_COMM_WORLD, &req);
  Backoff backoff(kSweepPollUs);  // the ranks wait for the slowest to read the spec: sleep, do not spin
  for (int done = 0; MPI_Test(&req, &done, MPI_STATUS_IGNORE), !done;) backoff.idle();
  return all;
}

MpiExecutor::MpiExecutor(const Session& session, MpiOptions options)
    : size_(session.size()), options_(options) {}

void MpiExecutor::execute(const std::vector<std::size_t>& todo, const ExecutionContext& ctx,
                          const Deliver& deliver) {
  const int workers = size_ - 1;
  runs_by_rank_.assign(static_cast<std::size_t>(size_), 0);
  std::mutex m;
  std::size_t next = 0;  // into todo; runs before it are handed out
  auto stopped = [&] { return ctx.stop_requested && ctx.stop_requested(); };
  auto take = [&](std::size_t n) {
    std::lock_guard<std::mutex> lk(m);
    const std::size_t k = std::min(n, todo.size() - next);
    std::vector<std::size_t> out(todo.begin() + static_cast<long>(next), todo.begin() + static_cast<long>(next + k));
    next += k;
    return out;
  };
  std::exception_ptr error;
  std::size_t local_runs = 0;
  const int local = options_.root_threads < 0 ? ctx.threads : options_.root_threads;

#pragma omp parallel num_threads(local + 1) reduction(+ : local_runs)
  if (omp_get_thread_num() != 0) {
    while (!stopped()) {
      const std::vector<std::size_t> one = take(1);
      if (one.empty()) break;
      deliver(run_one(*ctx.source, one[0], *ctx.run));
      ++local_runs;
    }
  } else {
    std::vector<char> ended(static_cast<std::size_t>(size_), 0);
    Outgoing out;
    for (int w = 1; w <= workers; ++w) out.send(down(kBegin) + ctx.source_key, w, kDown);
    int active = workers;
    bool stop_sent = false;
    Backoff backoff(kSweepPollUs);
    std::string msg;
    while (active > 0) {
      if (!stop_sent && (stopped() || error)) {
        for (int w = 1; w <= workers; ++w)
          if (!ended[static_cast<std::size_t>(w)]) out.send(down(kStop), w, kDown);
        std::fill(ended.begin(), ended.end(), 1);
        stop_sent = true;
      }
      out.progress();
      int w = 0;
      if (!try_receive(MPI_ANY_SOURCE, kUp, msg, w)) {
        backoff.idle();
        continue;
      }
      backoff.busy();
      std::size_t pos = 0;
      const auto done = get<std::uint8_t>(msg, pos);
      const auto want = get<std::uint32_t>(msg, pos);
      try {
        while (pos < msg.size()) {
          const auto len = get<std::uint64_t>(msg, pos);
          if (len > msg.size() - pos) throw std::runtime_error("MPI message truncated");
          deliver(decode_run(msg.substr(pos, len)));
          pos += len;
          ++runs_by_rank_[static_cast<std::size_t>(w)];
        }
      } catch (...) {
        if (!error) error = std::current_exception();
      }
      if (done) {
        --active;
      } else if (want > 0 && !ended[static_cast<std::size_t>(w)]) {
        const std::vector<std::size_t> chunk = take(want);
        if (chunk.empty()) {
          out.send(down(kEnd), w, kDown);
          ended[static_cast<std::size_t>(w)] = 1;
        } else {
          std::string b = down(kWork);
          for (std::size_t i : chunk) put<std::uint64_t>(b, i);
          out.send(std::move(b), w, kDown);
        }
      }
    }
  }
  runs_by_rank_[0] = local_runs;
  if (error) std::rethrow_exception(error);
}

void MpiExecutor::release(int exit_code) {
  if (released_) return;
  released_ = true;
  std::string b = down(kExit);
  put<std::int32_t>(b, exit_code);
  for (int w = 1; w < size_; ++w) send(b, w, kDown);
}

int serve(const Session& session, const SweepSource& source, const RunFunction& run, int threads) {
  return serve(session, [&source](const std::string&) -> const SweepSource& { return source; }, run, threads);
}

int serve(const Session& session, const SourceOf& source_of, const RunFunction& run, int threads) {
  IgnoreStopSignals quiet;
  const int t = threads > 0 ? threads : omp_get_max_threads();
  Backoff backoff(kIdlePollUs);
  std::string msg;
  int from = 0;
  for (;;) {
    if (!try_receive(0, kDown, msg, from)) {
      backoff.idle();
      continue;
    }
    backoff.busy();
    const Kind kind = static_cast<Kind>(msg.at(0));
    if (kind == kExit) {
      std::size_t pos = 1;
      return get<std::int32_t>(msg, pos);
    }
    if (kind != kBegin) continue;  // End/Stop here: stale, ignored
    // A run's own failure is its row's; one here (the sweep's source, its
    // threads) would leave rank 0 waiting for this rank forever.
    try {
      WorkerSweep(source_of(msg.substr(1)), run, t).run();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "slung: error on MPI rank %d: %s; aborting the job\n", session.rank(), e.what());
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
  }
}

}  // namespace slung::sweep::mpi
