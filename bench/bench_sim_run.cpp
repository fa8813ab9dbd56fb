// One whole run of the paper's obstacle scenario (sweeps/scenarios/
// paper_obstacle.json): simulate() with the default (bs3, 4e-6), rk4 (1 ms)
// and dopri5 (1e-6, the default before bs3), and the breakdown of bench/README.md: the same run's RHS
// evaluations replayed through the RHS alone (so "run time / replay time" is
// the overhead of stepper, observer, metrics and UUB), and the observer's
// samples alone.
#include <slung/dynamics/closed_loop.hpp>
#include <slung/sim/run.hpp>

#include <benchmark/benchmark.h>
#include <boost/numeric/odeint.hpp>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace {

namespace odeint = boost::numeric::odeint;

// stepper: "default" (bs3 at its default tolerance), "rk4" or "dopri5" (at its default tolerance).
slung::Scenario paper_obstacle(const std::string& stepper = "default", double t_end = 40.0, int neurons = 25) {
  slung::Scenario s = slung::load_scenario_file(SLUNG_SOURCE_DIR "/sweeps/scenarios/paper_obstacle.json");
  if (stepper != "default") {
    s.integration.stepper = stepper == "rk4" ? slung::StepperKind::rk4 : slung::StepperKind::dopri5;
    s.integration.abs_tol = s.integration.rel_tol = slung::default_tolerance(s.integration.stepper);
  }
  s.integration.t_end = t_end;
  s.control.rbf.neurons = neurons;
  return slung::scenario_from_json(slung::scenario_to_json(s));  // re-validated
}

double metric(const slung::RunResult& r, int n, const std::string& name) {
  const auto& cols = slung::metric_columns(n);
  for (std::size_t i = 0; i < cols.size(); ++i)
    if (cols[i].name == name) return r.metrics[i];
  return -1.0;
}

void set_run_counters(benchmark::State& st, const slung::RunResult& r) {
  const double evals = metric(r, 2, "rhs_evaluations");
  st.counters["rhs_evals"] = evals;
  st.counters["steps"] = metric(r, 2, "steps_accepted");
  st.counters["rejected"] = metric(r, 2, "steps_rejected");
  st.counters["samples"] = metric(r, 2, "samples");
  // Time per stepper evaluation with every overhead included.
  st.counters["per_eval"] = benchmark::Counter(evals * static_cast<double>(st.iterations()),
                                               benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  st.SetItemsProcessed(st.iterations());  // runs/s
}

// Arg: 0 = the default (bs3 4e-6), 1 = rk4 at 1 ms, 2 = dopri5 1e-6.
void BM_SimulatePaperObstacle(benchmark::State& st) {
  static const char* const names[] = {"default", "rk4", "dopri5"};
  const slung::Scenario s = paper_obstacle(names[st.range(0)]);
  slung::RunResult r;
  for (auto _ : st) {
    r = slung::simulate(s);
    benchmark::DoNotOptimize(r.metrics.data());
  }
  static const char* const labels[] = {"bs3 4e-6 (default)", "rk4 dt=1ms", "dopri5 1e-6"};
  st.SetLabel(labels[st.range(0)]);
  set_run_counters(st, r);
}
BENCHMARK(BM_SimulatePaperObstacle)->ArgName("stepper")->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// Exactly one default run: the target of bench/callgrind.sh (instruction
// counts are repeatable on a shared machine; times are not).
void BM_OneRunForProfiling(benchmark::State& st) {
  const slung::Scenario s = paper_obstacle();
  for (auto _ : st) {
    slung::RunResult r = slung::simulate(s);
    benchmark::DoNotOptimize(r.metrics.data());
  }
}
BENCHMARK(BM_OneRunForProfiling)->Iterations(1)->Unit(benchmark::kMillisecond);

// Cost against horizon (Arg: t_end in s) and neurons (second arg).
void BM_SimulateHorizon(benchmark::State& st) {
  const slung::Scenario s = paper_obstacle("default", static_cast<double>(st.range(0)), static_cast<int>(st.range(1)));
  slung::RunResult r;
  for (auto _ : st) {
    r = slung::simulate(s);
    benchmark::DoNotOptimize(r.metrics.data());
  }
  set_run_counters(st, r);
}
BENCHMARK(BM_SimulateHorizon)->ArgNames({"t_end", "m"})
    ->Args({10, 25})->Args({20, 25})->Args({40, 25})->Args({80, 25})
    ->Args({40, 9})->Args({40, 49})->Unit(benchmark::kMillisecond);

// Team size: N = 4 on a 1 m square (chain graph 1 <- 2 <- 3 <- 4, UAV 1
// pinned; cables 1 m, so 45 degrees), otherwise the paper obstacle scenario.
void BM_SimulateFourUavs(benchmark::State& st) {
  nlohmann::json j = slung::scenario_to_json(paper_obstacle());
  j["n_uav"] = 4;
  j["formation"]["offsets"] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  j["graph"]["adjacency"] = {{0, 0, 0, 0}, {1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
  j["graph"]["pinning"] = {1, 0, 0, 0};
  j["plant"]["load"]["cable_length"] = {1, 1, 1, 1};
  j["plant"]["load"]["cable_stiffness"] = "auto";
  j["plant"]["load"]["cable_damping"] = "auto";
  const slung::Scenario s = slung::scenario_from_json(j);
  slung::RunResult r;
  for (auto _ : st) {
    r = slung::simulate(s);
    benchmark::DoNotOptimize(r.metrics.data());
  }
  const auto& cols = slung::metric_columns(4);
  for (std::size_t i = 0; i < cols.size(); ++i)
    if (cols[i].name == "rhs_evaluations") st.counters["rhs_evals"] = r.metrics[i];
  st.SetLabel(slung::to_string(r.status));
}
BENCHMARK(BM_SimulateFourUavs)->Unit(benchmark::kMillisecond);

// The states at which a dopri5 run (1e-6, unweighted) evaluates its RHS, recorded once
// by integrating as simulate() does (dense output, sample at dt_out), without
// its switch location (a few evaluations fewer: 26,329 against 26,339).
struct Recorded {
  std::vector<slung::State> xs;
  std::vector<double> ts;
  std::vector<slung::State> samples;  // observer states
  std::vector<double> sample_t;
};

const Recorded& recorded() {
  static const Recorded rec = [] {
    Recorded r;
    const slung::Scenario s = paper_obstacle("dopri5");
    slung::ClosedLoop cl(s);
    auto sys = [&](const slung::State& x, slung::State& dx, double t) {
      r.xs.push_back(x);
      r.ts.push_back(t);
      cl(x, dx, t);
    };
    slung::State x = cl.initial_state(), xo(x.size());
    const auto& ip = s.integration;
    auto stepper = odeint::make_dense_output(ip.abs_tol, ip.rel_tol, odeint::runge_kutta_dopri5<slung::State>());
    stepper.initialize(x, 0.0, std::min(ip.dt, ip.dt_out));
    r.samples.push_back(x);
    r.sample_t.push_back(0.0);
    const long n_out = static_cast<long>(ip.t_end / ip.dt_out + 1e-9);
    for (long k = 1; k <= n_out; ++k) {
      const double t = static_cast<double>(k) * ip.dt_out;
      while (stepper.current_time() < t) stepper.do_step(std::ref(sys));
      stepper.calc_state(t, xo);
      r.samples.push_back(xo);
      r.sample_t.push_back(t);
    }
    return r;
  }();
  return rec;
}

// Every RHS evaluation of one default run, replayed through the RHS alone.
void BM_ReplayRunRhs(benchmark::State& st) {
  const Recorded& rec = recorded();
  slung::ClosedLoop cl(paper_obstacle());
  slung::State dx(rec.xs[0].size());
  for (auto _ : st) {
    for (std::size_t k = 0; k < rec.xs.size(); ++k) {
      cl(rec.xs[k], dx, rec.ts[k]);
      benchmark::DoNotOptimize(dx.data());
    }
  }
  st.counters["rhs_evals"] = static_cast<double>(rec.xs.size());
  st.counters["per_eval"] = benchmark::Counter(static_cast<double>(rec.xs.size() * st.iterations()),
                                               benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ReplayRunRhs)->Unit(benchmark::kMillisecond);

// The observer's diagnostics evaluations of one run (one per sample), alone,
// as the run's observer calls them: without ẋ.
void BM_ReplayRunObserverEvals(benchmark::State& st) {
  const Recorded& rec = recorded();
  slung::ClosedLoop cl(paper_obstacle());
  slung::Diagnostics diag = cl.make_diagnostics();
  for (auto _ : st) {
    for (std::size_t k = 0; k < rec.samples.size(); ++k) {
      cl.evaluate(rec.samples[k], rec.sample_t[k], nullptr, diag);
      benchmark::DoNotOptimize(diag.u_cmd.data());
    }
  }
  st.counters["samples"] = static_cast<double>(rec.samples.size());
}
BENCHMARK(BM_ReplayRunObserverEvals)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
