// The cost of `slung tune` besides the simulations: the optimiser (NLopt),
// resolving each inner run's scenario, journaling every row, the statistics
// and writing the file, for sweeps/tune_robust.json's 150 candidates x 24
// inner runs (+ 96 out of sample), against the simulations it wraps.
#include <slung/sim/run.hpp>
#include <slung/tune/tune.hpp>

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <unistd.h>

namespace {

const std::string kSpec = std::string(SLUNG_SOURCE_DIR) + "/sweeps/tune_robust.json";

// One real run's result, returned at once with a tracking error that is a
// bowl in the gains (so COBYLA spends its whole budget, as on the simulator).
slung::sweep::RunFunction instant_runs() {
  const slung::sweep::SweepPlan plan = slung::sweep::SweepPlan::from_file(kSpec);
  const slung::RunResult real = slung::simulate(plan.scenario(0));
  std::size_t tracking = 0;
  const auto& cols = slung::metric_columns(plan.scenario(0).n_uav);
  while (cols[tracking].name != "tracking_settled_max") ++tracking;
  return [real, tracking](const slung::Scenario& sc, const slung::RunOptions&) {
    slung::RunResult r = real;
    const auto& g = sc.control.nngdac;
    r.metrics[tracking] = std::pow(std::log(g.k / 11), 2) + std::pow(std::log(g.rho / 1.5), 2) +
                          0.1 * std::pow(std::log(g.delta / 0.05), 2) + 0.01 * sc.plant.load.mass;
    return r;
  };
}

void BM_TuneOverhead(benchmark::State& st) {
  const slung::sweep::SweepPlan plan = slung::sweep::SweepPlan::from_file(kSpec);
  slung::tune::TuneOptions opt;
  opt.output = "/tmp/slung_bench_tune_" + std::to_string(::getpid()) + ".h5";
  opt.overwrite = true;
  opt.threads = 2;
  std::ostringstream log;
  opt.log = &log;
  opt.run = instant_runs();
  double wall = 0.0, write = 0.0, in_executor = 0.0;
  std::size_t runs = 0, candidates = 0;
  for (auto _ : st) {
    const auto s = slung::tune::run_tune(plan, opt);
    wall += s.wall_seconds;
    write += s.write_seconds;
    in_executor += s.run_seconds;
    runs += s.runs_done;
    candidates += s.candidates;
  }
  std::remove(opt.output.c_str());
  // What the runs themselves cost: the simulator on the study's first inner runs, 2 threads' worth.
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t sample = 6;
  for (std::size_t j = 0; j < sample; ++j) benchmark::DoNotOptimize(slung::simulate(plan.scenario(j)));
  const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / sample;
  const double n = static_cast<double>(st.iterations());
  st.counters["candidates"] = static_cast<double>(candidates) / n;
  st.counters["overhead_s"] = wall / n;
  st.counters["of_it_writing_s"] = write / n;
  st.counters["of_it_in_executor_s"] = in_executor / n;  // resolving scenarios, journaling rows
  st.counters["overhead_us_per_run"] = 1e6 * wall / static_cast<double>(runs);
  st.counters["sim_ms_per_run"] = 1e3 * run_s;
  st.counters["overhead_pct_of_runs_2_threads"] = 100.0 * (wall / n) / (static_cast<double>(runs) / n * run_s / 2);
}
BENCHMARK(BM_TuneOverhead)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
