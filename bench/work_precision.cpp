// Work against precision of every stepper of MODEL.md §7 on the paper
// obstacle scenario (optionally with the cables K times stiffer, optionally a
// longer horizon): rk4 at a range of steps, dopri5 at a range of tolerances
// with the attitude rates' tolerance as given (rate_tol_scale 1) and 10x
// looser, ark4 at a range of tolerances, and bs3 (the default stepper) both
// ways (the default is "bs3 rates x10" at 4e-6). Each setting runs
// against dopri5 at 1e-10 (rate_tol_scale 1): RHS evaluations, CPU time per
// run (min of REPS), the largest final position error, the worst relative
// error over every metric column but the cost ones, and whether the setting
// meets the accuracy bar of tests/test_sim_accuracy.cpp (positions within
// 1e-5 m, every metric within 1e-3 relative). Prints a Markdown table; with
// --csv FILE also writes the rows for bench/work_precision_plot.py;
// --series NAME runs that series alone.
//
//   work_precision [--stiffness K] [--t-end T] [--reps R] [--csv FILE]
#include <slung/dynamics/state_layout.hpp>
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

namespace {

constexpr double kPositionBar = 1e-5;  // m, as tests/test_sim_accuracy.cpp
constexpr double kMetricBar = 1e-3;    // relative, as tests/test_sim_accuracy.cpp

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double column(const slung::RunResult& r, int n_uav, const std::string& name) {
  const auto& cols = slung::metric_columns(n_uav);
  for (std::size_t k = 0; k < cols.size(); ++k)
    if (cols[k].name == name) return r.metrics[k];
  return NAN;
}

struct Setting {
  std::string label;  // the series: "rk4", "dopri5", "dopri5 rates x10", "ark4", "bs3", "bs3 rates x10"
  slung::StepperKind stepper;
  double value;       // rk4: dt (s); the adaptive steppers: abs = rel tolerance
  double rate_tol_scale;
};

std::vector<Setting> settings() {
  using K = slung::StepperKind;
  std::vector<Setting> v;
  for (double dt : {5e-3, 2.5e-3, 1e-3, 5e-4}) v.push_back({"rk4", K::rk4, dt, 1.0});
  for (double scale : {1.0, 10.0})
    for (double tol : {1e-4, 1e-5, 3e-6, 2e-6, 1e-6, 1e-7, 1e-8})
      v.push_back({scale == 1.0 ? "dopri5" : "dopri5 rates x10", K::dopri5, tol, scale});
  for (double tol : {1e-4, 1e-5, 3e-6, 1e-6, 1e-7, 1e-8}) v.push_back({"ark4", K::ark4, tol, 1.0});
  for (double scale : {1.0, 10.0})
    for (double tol : {1e-5, 5e-6, 4e-6, 3e-6, 2e-6, 1e-6, 1e-7, 1e-8})
      v.push_back({scale == 1.0 ? "bs3" : "bs3 rates x10", K::bs3, tol, scale});
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  double stiffness = 1.0, t_end = 40.0;
  int reps = 3;
  const char* csv_path = nullptr;
  std::string series;  // empty: every series
  for (int a = 1; a + 1 < argc; a += 2) {
    if (!std::strcmp(argv[a], "--stiffness")) stiffness = std::atof(argv[a + 1]);
    if (!std::strcmp(argv[a], "--t-end")) t_end = std::atof(argv[a + 1]);
    if (!std::strcmp(argv[a], "--reps")) reps = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--csv")) csv_path = argv[a + 1];
    if (!std::strcmp(argv[a], "--series")) series = argv[a + 1];
  }
  slung::Scenario base = slung::load_scenario_file(SLUNG_SOURCE_DIR "/sweeps/scenarios/paper_obstacle.json");
  base.integration.t_end = t_end;
  const double m = base.plant.load.mass, k_c = stiffness * m * 9.81 / 1e-3;  // MODEL.md §1.2 "auto" × stiffness
  base.plant.load.cable_stiffness = k_c;
  base.plant.load.cable_damping = 2.0 * 0.5 * std::sqrt(k_c * m);

  slung::Scenario tight = base;  // the reference
  tight.integration.stepper = slung::StepperKind::dopri5;
  tight.integration.abs_tol = tight.integration.rel_tol = 1e-10;
  tight.integration.rate_tol_scale = 1.0;
  const slung::RunResult ref = slung::simulate(tight);
  const int n = base.n_uav;
  const slung::StateLayout l(n, base.control.rbf.neurons + (base.control.rbf.bias ? 1 : 0), true);
  const std::vector<std::string> cost = {"wall_seconds", "rhs_evaluations", "steps_accepted", "steps_rejected",
                                         "stepper_restarts"};

  FILE* csv = csv_path ? std::fopen(csv_path, "w") : nullptr;
  if (csv_path && !csv) {
    std::fprintf(stderr, "work_precision: cannot write %s\n", csv_path);
    return 2;
  }
  if (csv)
    std::fprintf(csv, "t_end,stiffness,series,setting,evaluations,rejected,cpu_ms,position_error,worst_metric,"
                      "worst_rel_error,meets\n");
  std::printf("paper obstacle, t_end %g s, cables %g x default; reference dopri5 1e-10 (%.0f evaluations); CPU "
              "min of %d\n\n",
              t_end, stiffness, column(ref, n, "rhs_evaluations"), reps);
  std::printf("| stepper | dt or tol | evaluations | rejected | CPU per run (ms) | max position error (m) | worst "
              "metric | its rel. error | meets |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const Setting& set : settings()) {
    if (!series.empty() && set.label != series) continue;
    slung::Scenario s = base;
    s.integration.stepper = set.stepper;
    s.integration.rate_tol_scale = set.rate_tol_scale;
    if (set.stepper == slung::StepperKind::rk4)
      s.integration.dt = set.value;
    else
      s.integration.abs_tol = s.integration.rel_tol = set.value;
    slung::RunResult run;
    double best = INFINITY;
    for (int r = 0; r < reps; ++r) {
      const double t0 = cpu_seconds();
      run = slung::simulate(s);
      best = std::min(best, cpu_seconds() - t0);
    }
    double pos = 0.0;
    const auto xa = slung::view(l, run.final_state.data());
    const auto xb = slung::view(l, ref.final_state.data());
    for (int i = 0; i < n; ++i) pos = std::max(pos, (xa.uav_position(i) - xb.uav_position(i)).norm());
    pos = std::max(pos, (xa.load_position() - xb.load_position()).norm());
    double worst = 0.0;
    std::string worst_name;
    const auto& cols = slung::metric_columns(n);
    for (std::size_t k = 0; k < cols.size(); ++k) {
      if (std::find(cost.begin(), cost.end(), cols[k].name) != cost.end()) continue;
      const double x = run.metrics[k], y = ref.metrics[k];
      double rel = 0.0;
      if (!(x == y || (std::isnan(x) && std::isnan(y))))
        rel = (std::isnan(y) || y == 0.0 || !std::isfinite(x)) ? INFINITY : std::abs(x - y) / std::abs(y);
      if (rel > worst || worst_name.empty()) {
        worst = rel;
        worst_name = cols[k].name;
      }
    }
    const bool ok = run.status == slung::RunStatus::ok;
    const bool meets = ok && pos < kPositionBar && worst < kMetricBar;
    std::printf("| %s | %.1e | %.0f | %.0f | %.2f | %.1e | %s | %.1e | %s |%s\n", set.label.c_str(), set.value,
                column(run, n, "rhs_evaluations"), column(run, n, "steps_rejected"), 1e3 * best, pos,
                worst_name.c_str(), worst, meets ? "yes" : "no", ok ? "" : " (not ok)");
    std::fflush(stdout);
    if (csv)
      std::fprintf(csv, "%g,%g,%s,%.3g,%.0f,%.0f,%.4f,%.4g,%s,%.4g,%d\n", t_end, stiffness, set.label.c_str(),
                   set.value, column(run, n, "rhs_evaluations"), column(run, n, "steps_rejected"), 1e3 * best, pos,
                   worst_name.c_str(), worst, meets ? 1 : 0);
  }
  if (csv && std::fclose(csv) != 0) {
    std::fprintf(stderr, "work_precision: writing %s failed\n", csv_path);
    return 1;
  }
  return 0;
}
