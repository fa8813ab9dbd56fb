// Work against precision of the adaptive steppers (MODEL.md §7): for dopri5
// and ark4 at a range of tolerances, one run of the paper obstacle scenario
// (optionally with the cables k times stiffer, optionally a longer horizon)
// against dopri5 at 1e-10: RHS evaluations, CPU time per run (min of REPS),
// the largest final position error and the worst relative error over every
// metric column but the cost ones. Prints a Markdown table.
//
//   work_precision [--stiffness K] [--t-end T] [--reps R]
#include <slung/dynamics/state_layout.hpp>
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

namespace {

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

}  // namespace

int main(int argc, char** argv) {
  double stiffness = 1.0, t_end = 40.0;
  int reps = 3;
  for (int a = 1; a + 1 < argc; a += 2) {
    if (!std::strcmp(argv[a], "--stiffness")) stiffness = std::atof(argv[a + 1]);
    if (!std::strcmp(argv[a], "--t-end")) t_end = std::atof(argv[a + 1]);
    if (!std::strcmp(argv[a], "--reps")) reps = std::atoi(argv[a + 1]);
  }
  slung::Scenario base = slung::load_scenario_file(SLUNG_SOURCE_DIR "/sweeps/scenarios/paper_obstacle.json");
  base.integration.t_end = t_end;
  const double m = base.plant.load.mass, k_c = stiffness * m * 9.81 / 1e-3;  // MODEL.md §1.2 "auto" × stiffness
  base.plant.load.cable_stiffness = k_c;
  base.plant.load.cable_damping = 2.0 * 0.5 * std::sqrt(k_c * m);

  slung::Scenario tight = base;  // the reference
  tight.integration.stepper = slung::StepperKind::dopri5;
  tight.integration.abs_tol = tight.integration.rel_tol = 1e-10;
  const slung::RunResult ref = slung::simulate(tight);
  const int n = base.n_uav;
  const slung::StateLayout l(n, base.control.rbf.neurons + (base.control.rbf.bias ? 1 : 0), true);
  const std::vector<std::string> cost = {"wall_seconds", "rhs_evaluations", "steps_accepted", "steps_rejected",
                                         "stepper_restarts"};

  std::printf("paper obstacle, t_end %g s, cables %g x default; reference dopri5 1e-10 (%.0f evaluations)\n\n",
              t_end, stiffness, column(ref, n, "rhs_evaluations"));
  std::printf("| stepper | tol | evaluations | rejected | CPU per run (ms) | max position error (m) | worst metric | its rel. error |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const char* stepper : {"dopri5", "ark4"})
    for (double tol : {1e-4, 1e-5, 3e-6, 1e-6, 1e-7, 1e-8}) {
      slung::Scenario s = base;
      s.integration.stepper = std::string(stepper) == "ark4" ? slung::StepperKind::ark4 : slung::StepperKind::dopri5;
      s.integration.abs_tol = s.integration.rel_tol = tol;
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
      std::printf("| %s | %.0e | %.0f | %.0f | %.2f | %.1e | %s | %.1e |%s\n", stepper, tol,
                  column(run, n, "rhs_evaluations"), column(run, n, "steps_rejected"), 1e3 * best, pos,
                  worst_name.c_str(), worst, run.status == slung::RunStatus::ok ? "" : " (not ok)");
      std::fflush(stdout);
    }
  return 0;
}
