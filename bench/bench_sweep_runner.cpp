// The sweep runner's throughput (runs/s) at 1 and 2 threads: run_sweep over a
// small sweep of the paper obstacle scenario (N = 2, m = 25, 40 s, default
// dopri5), load mass varied, journal + HDF5 file written to /tmp; and the same
// for the shipped CI smoke sweep (sweeps/ci_smoke.json: 8 s runs, 1e-4).
#include <slung/sweep/executor.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <sstream>
#include <string>
#include <unistd.h>

namespace {

slung::sweep::SweepPlan paper_plan(int runs) {
  nlohmann::json spec = {{"name", "bench_runner"},
                         {"base_file", "scenarios/paper_obstacle.json"},
                         {"seed", 3},
                         {"random",
                          {{"samples", runs},
                           {"method", "lhs"},
                           {"vary", {{"plant.load.mass", {{"uniform", {0.1, 0.3}}}}}}}}};
  return slung::sweep::SweepPlan::from_json(spec, "bench_runner", SLUNG_SOURCE_DIR "/sweeps");
}

void run(benchmark::State& st, const slung::sweep::SweepPlan& plan, int threads) {
  const slung::sweep::SweepSource src = slung::sweep::source_from_plan(plan);
  const std::string out = "/tmp/slung_bench_runner_" + std::to_string(::getpid()) + ".h5";
  std::ostringstream log;
  slung::sweep::RunnerOptions opt;
  opt.output = out;
  opt.threads = threads;
  opt.overwrite = true;
  opt.progress = slung::sweep::ProgressMode::none;
  opt.log = &log;
  double write_s = 0.0;
  for (auto _ : st) {
    const slung::sweep::SweepSummary s = slung::sweep::run_sweep(src, opt);
    write_s += s.write_seconds;
  }
  std::remove(out.c_str());
  const double runs = static_cast<double>(src.size * st.iterations());
  st.SetItemsProcessed(static_cast<std::int64_t>(runs));  // items/s = runs/s
  st.counters["runs"] = static_cast<double>(src.size);
  st.counters["threads"] = threads;
  st.counters["write_ms_per_run"] = 1e3 * write_s / runs;
}

// Args: threads, runs per sweep.
void BM_RunnerPaperObstacle(benchmark::State& st) {
  run(st, paper_plan(static_cast<int>(st.range(1))), static_cast<int>(st.range(0)));
}
BENCHMARK(BM_RunnerPaperObstacle)->ArgNames({"threads", "runs"})->Args({1, 40})->Args({2, 40})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()->Iterations(2);

void BM_RunnerCiSmoke(benchmark::State& st) {
  run(st, slung::sweep::SweepPlan::from_file(SLUNG_SOURCE_DIR "/sweeps/ci_smoke.json"), static_cast<int>(st.range(0)));
}
BENCHMARK(BM_RunnerCiSmoke)->ArgName("threads")->Arg(1)->Arg(2)
    ->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()->Iterations(1);

// The writing process's ceiling: an executor that hands the runner finished
// runs as fast as it can take them (copies of one real paper-obstacle row, no
// simulation), so what is timed is the writer thread alone -- checkpoint
// record, reorder window, HDF5 rows -- as on the writing rank of an MPI job.
// rows/s counts the streaming phase; finish_s (the /params pass, resolved
// per row, then close and rename) is reported apart; the CPU time per row of
// the runner's journal thread and of the file's HDF5 thread, each of which
// one core carries, bound the rate on an unloaded writing node.
class FloodExecutor final : public slung::sweep::Executor {
 public:
  explicit FloodExecutor(slung::sweep::OneRun row) : row_(std::move(row)) {}
  void execute(const std::vector<std::size_t>& todo, const slung::sweep::ExecutionContext&,
               const slung::sweep::Deliver& deliver) override {
    for (std::size_t run : todo) {
      slung::sweep::OneRun r = row_;
      r.row.run = run;
      deliver(std::move(r));
    }
  }

 private:
  slung::sweep::OneRun row_;
};

void BM_WriterRowsPerSecond(benchmark::State& st) {
  const int runs = static_cast<int>(st.range(0));
  const slung::sweep::SweepSource src = slung::sweep::source_from_plan(paper_plan(runs));
  slung::sweep::SweepSource one = src;
  slung::Scenario sc = src.scenario(0);
  sc.integration.t_end = 1.0;
  one.scenario = [sc](std::size_t) { return sc; };
  FloodExecutor flood(slung::sweep::run_one(one, 0, {}));
  const std::string out = "/tmp/slung_bench_writer_" + std::to_string(::getpid()) + ".h5";
  std::ostringstream log;
  slung::sweep::RunnerOptions opt;
  opt.output = out;
  opt.overwrite = true;
  opt.progress = slung::sweep::ProgressMode::none;
  opt.log = &log;
  opt.executor = &flood;
  double stream_s = 0.0, finish_s = 0.0, journal_cpu = 0.0, hdf5_cpu = 0.0;
  for (auto _ : st) {
    const auto s = slung::sweep::run_sweep(src, opt);
    stream_s += s.wall_seconds - s.write_seconds;
    finish_s += s.write_seconds;
    journal_cpu += s.journal_cpu_seconds;
    hdf5_cpu += s.hdf5_cpu_seconds;
  }
  std::remove(out.c_str());
  const double n = static_cast<double>(st.iterations());
  st.counters["rows_per_s"] = runs * n / stream_s;
  st.counters["finish_s"] = finish_s / n;
  // CPU per row of each writing thread: what one core per thread sustains,
  // whatever else loads this machine.
  st.counters["journal_us_per_row"] = 1e6 * journal_cpu / (runs * n);
  st.counters["hdf5_us_per_row"] = 1e6 * hdf5_cpu / (runs * n);
}
BENCHMARK(BM_WriterRowsPerSecond)->ArgName("runs")->Arg(20000)->Arg(100000)->Iterations(1)
    ->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
