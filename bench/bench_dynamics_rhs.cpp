// One closed-loop right-hand-side evaluation (MODEL.md §1–§6), at a state the
// paper's obstacle scenario really visits: the closed loop is integrated with
// a hand-written RK4 (1 ms) to t0 and the RHS is then timed at that state.
// N = 2 with m = 9, 25, 49 neurons, N = 4 with m = 25; plus the observer's
// evaluate() (diagnostics) and the RBF basis alone, for the breakdown in
// bench/README.md.
#include <slung/dynamics/closed_loop.hpp>
#include <slung/dynamics/rbf.hpp>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <string>

namespace {

// Paper obstacle scenario (sweeps/scenarios/paper_obstacle.json) with n UAVs
// and m neurons. N = 4: a square of side 1 m, a chain graph 1←2←3←4 with UAV
// 1 pinned (the default graph generalised).
slung::Scenario scenario(int n, int m) {
  nlohmann::json j = {
      {"n_uav", n},
      {"plant", {{"load", {{"model", "dynamic"}, {"mass", 0.2}}}}},
      {"reference", {{"kind", "min_jerk"}, {"start", {0, 0, 0}}, {"goal", {15, 15, 15}}, {"duration", 20}}},
      {"obstacles", {{{"center", {8.2, 7.4, 9}}, {"radius", 0}}}},
      {"control", {{"rbf", {{"neurons", m}}}}},
      {"integration", {{"t_end", 40}}}};
  if (n == 4) {
    j["formation"]["offsets"] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    j["graph"]["adjacency"] = {{0, 0, 0, 0}, {1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
    j["graph"]["pinning"] = {1, 0, 0, 0};
  }
  return slung::scenario_from_json(j);
}

// Integrates the closed loop with RK4 at 1 ms from 0 to t0 (s).
slung::State state_at(slung::ClosedLoop& cl, double t0) {
  slung::State x = cl.initial_state();
  const std::size_t d = x.size();
  slung::State k1(d), k2(d), k3(d), k4(d), y(d);
  const double h = 1e-3;
  const long steps = static_cast<long>(t0 / h + 0.5);
  for (long s = 0; s < steps; ++s) {
    const double t = static_cast<double>(s) * h;
    cl(x, k1, t);
    for (std::size_t i = 0; i < d; ++i) y[i] = x[i] + 0.5 * h * k1[i];
    cl(y, k2, t + 0.5 * h);
    for (std::size_t i = 0; i < d; ++i) y[i] = x[i] + 0.5 * h * k2[i];
    cl(y, k3, t + 0.5 * h);
    for (std::size_t i = 0; i < d; ++i) y[i] = x[i] + h * k3[i];
    cl(y, k4, t + h);
    for (std::size_t i = 0; i < d; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
  return x;
}

// Args: n_uav, neurons, t0 (s).
void BM_Rhs(benchmark::State& st) {
  const int n = static_cast<int>(st.range(0)), m = static_cast<int>(st.range(1));
  const double t0 = static_cast<double>(st.range(2));
  slung::ClosedLoop cl(scenario(n, m));
  const slung::State x = state_at(cl, t0);
  slung::State dx(x.size());
  for (auto _ : st) {
    cl(x, dx, t0);
    benchmark::DoNotOptimize(dx.data());
    benchmark::ClobberMemory();
  }
  st.counters["states"] = static_cast<double>(x.size());
  st.SetItemsProcessed(st.iterations());
}
// t0 = 10 s: lifted, moving, near the obstacle (APF active); 35 s: hover.
BENCHMARK(BM_Rhs)->ArgNames({"N", "m", "t"})
    ->Args({2, 9, 10})->Args({2, 25, 10})->Args({2, 49, 10})->Args({4, 25, 10})
    ->Args({2, 25, 35})->Args({2, 25, 0});

// The observer's evaluation with diagnostics (one per dt_out sample), as
// the run's observer calls it: without ẋ.
void BM_RhsDiagnostics(benchmark::State& st) {
  slung::ClosedLoop cl(scenario(static_cast<int>(st.range(0)), static_cast<int>(st.range(1))));
  const slung::State x = state_at(cl, 10.0);
  slung::Diagnostics diag = cl.make_diagnostics();
  for (auto _ : st) {
    cl.evaluate(x, 10.0, nullptr, diag);
    benchmark::DoNotOptimize(diag.u_cmd.data());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations());
}
BENCHMARK(BM_RhsDiagnostics)->ArgNames({"N", "m"})->Args({2, 25});

// The RBF basis of one UAV alone (MODEL.md §4.1): m Gaussians + bias.
void BM_RbfBasis(benchmark::State& st) {
  slung::RbfParams p;
  p.neurons = static_cast<int>(st.range(0));
  p.bias = true;
  const slung::RbfBasis rbf(p);
  Eigen::VectorXd phi(rbf.size());
  slung::Vector6d z;
  z << 0.01, -0.02, 0.005, 0.3, 0.25, 0.1;
  for (auto _ : st) {
    benchmark::DoNotOptimize(z.data());
    rbf.evaluate(z, phi);
    benchmark::DoNotOptimize(phi.data());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations());
}
BENCHMARK(BM_RbfBasis)->ArgName("m")->Arg(9)->Arg(25)->Arg(49);

}  // namespace

BENCHMARK_MAIN();
