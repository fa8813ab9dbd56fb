// What limits an MPI sweep: the rate at which rank 0 (dispatching, receiving,
// journaling, writing; computing nothing itself) takes in finished runs when
// runs cost nothing, and the bytes one run sends. Run by bench/mpi_writer.sh:
//   mpirun -n P mpi_writer [RUNS] [--trajectories]
// Every run returns at once a copy of one simulated run of the paper obstacle
// scenario (its row; with --trajectories, its trajectory at every = 10 too).
#include <slung/scenario.hpp>
#include <slung/sweep/mpi.hpp>
#include <slung/sweep/runner.hpp>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <sys/resource.h>
#include <unistd.h>

using namespace slung;

namespace {

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Rank 0's CPU time while runs come in (its dispatcher + the runner's journal writer).
class Timed final : public sweep::Executor {
 public:
  explicit Timed(sweep::Executor& inner) : inner_(inner) {}
  void execute(const std::vector<std::size_t>& todo, const sweep::ExecutionContext& ctx,
               const sweep::Deliver& deliver) override {
    const double c0 = cpu_seconds();
    inner_.execute(todo, ctx, deliver);
    cpu = cpu_seconds() - c0;
  }
  int ranks() const override { return inner_.ranks(); }
  double cpu = 0.0;

 private:
  sweep::Executor& inner_;
};

}  // namespace

int main(int argc, char** argv) {
  sweep::mpi::Session mpi;
  const std::size_t runs = argc > 1 && argv[1][0] != '-' ? std::strtoull(argv[1], nullptr, 10) : 50000;
  const bool traj = argc > 1 && std::strcmp(argv[argc - 1], "--trajectories") == 0;
  const int every = 10;

  const Scenario sc = load_scenario_file(SLUNG_SOURCE_DIR "/sweeps/scenarios/paper_obstacle.json");
  const RunResult result = simulate(sc, RunOptions{true, every});
  sweep::SweepSource src;
  src.size = runs;
  src.scenario = [sc](std::size_t) { return sc; };
  src.seed = [](std::size_t i) { return std::uint64_t{i}; };
  src.spec_text = "{}";
  src.spec_hash = "bench_mpi_writer";
  src.spec_name = "bench_mpi_writer";
  src.n_uav = sc.n_uav;
  src.trajectories.kind = traj ? sweep::TrajectorySelection::Kind::all : sweep::TrajectorySelection::Kind::none;
  src.trajectories.every = every;
  const sweep::RunFunction instant = [&result](const Scenario&, const RunOptions& o) {
    RunResult r = result;
    if (!o.keep_trajectory) r.trajectory = Trajectory{};
    return r;
  };

  if (mpi.rank() != 0) return sweep::mpi::serve(mpi, src, instant, 1);

  sweep::OneRun one;
  one.row = io::make_row(0, 0, result);
  const std::size_t row_bytes = sweep::encode_run(one).size();
  one.has_trajectory = true;
  one.trajectory = result.trajectory;
  const std::size_t traj_bytes = sweep::encode_run(one).size();

  sweep::mpi::MpiExecutor executor(mpi, sweep::mpi::MpiOptions{0});  // rank 0 only dispatches and writes
  const bool alone = mpi.size() == 1;  // the same intake without MPI: 2 local threads
  sweep::RunnerOptions opt;
  opt.output = "/tmp/slung_bench_mpi_writer_" + std::to_string(::getpid()) + ".h5";
  opt.overwrite = true;
  opt.threads = alone ? 2 : 1;
  opt.progress = sweep::ProgressMode::none;
  opt.run = instant;
  Timed timed(executor);
  opt.executor = alone ? nullptr : &timed;
  std::ostringstream log;
  opt.log = &log;
  const sweep::SweepSummary s = sweep::run_sweep(src, opt);
  executor.release(0);
  std::remove(opt.output.c_str());

  const double receive_s = s.wall_seconds - s.write_seconds;
  const double rate = double(s.done) / receive_s;
  std::printf("ranks %d (%d sending%s), runs %zu, trajectories %s\n", mpi.size(), mpi.size() - 1,
              alone ? "; no MPI: 2 threads of this process" : "", s.done,
              traj ? "all (every 10)" : "none");
  std::printf("message per run: %zu B row only, %zu B with the trajectory (every %d, %zu samples)\n", row_bytes,
              traj_bytes, every, result.trajectory.t.size());
  std::printf("received + journaled: %.3f s = %.0f rows/s; HDF5 file: %.3f s = %.1f us/row; whole: %.0f rows/s\n",
              receive_s, rate, s.write_seconds, 1e6 * s.write_seconds / double(s.done),
              double(s.done) / s.wall_seconds);
  if (!alone) {
    const double capacity = double(s.done) / timed.cpu;
    std::printf("rank 0 CPU while receiving: %.3f s = %.1f us/row -> one core of rank 0 takes %.0f rows/s\n",
                timed.cpu, 1e6 * timed.cpu / double(s.done), capacity);
    std::printf("writer saturates at %.0f cores of 16 ms runs (%.0f rows/s x 0.016 s)\n", capacity * 0.016,
                capacity);
  }
  return 0;
}
