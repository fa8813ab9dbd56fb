// slung sim SCENARIO.json -o run.h5: one run, the sweep file layout with n_runs = 1.
#include "cli.hpp"
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>
#include <slung/sweep/checkpoint.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

namespace slung::cli {

namespace {

struct SimOptions {
  std::string scenario;
  std::string output = "run.h5";
  bool overwrite = false;
  bool no_trajectory = false;
  int every = 1;
};

// Prints `name = value unit` for the columns that exist (angles in degrees).
void print_columns(const std::vector<ColumnInfo>& cols, const std::vector<double>& v,
                   const std::vector<std::string>& wanted, const char* indent) {
  for (const std::string& w : wanted)
    for (std::size_t k = 0; k < cols.size() && k < v.size(); ++k) {
      if (cols[k].name != w) continue;
      double x = v[k];
      std::string unit = cols[k].unit;
      if (unit == "rad") {
        x *= 180.0 / M_PI;
        unit = "deg";
      }
      if (unit == "1") unit.clear();
      std::printf("%s%-24s %12.6g %s\n", indent, w.c_str(), x, unit.c_str());
    }
}

int run_sim(const SimOptions& opts) {
  SimOptions o = opts;
  if (o.every < 1) throw InputError("--every", "must be >= 1");
  const Scenario sc = load_scenario_file(o.scenario);
  o.output = sweep::output_file(o.output, std::filesystem::path(o.scenario).stem().string() + ".h5");
  const sweep::OutputLock lock = sweep::lock_and_prepare_output(o.output, o.overwrite);  // until the file is written
  nlohmann::json spec = {{"name", std::filesystem::path(o.scenario).stem().string()},
                         {"base", scenario_to_json(sc)},
                         {"output",
                          {{"trajectories", {{"runs", o.no_trajectory ? "none" : "all"}, {"every", o.every}}}}}};
  const sweep::SweepPlan plan = sweep::SweepPlan::from_json(spec, o.scenario);
  const sweep::SweepSource src = sweep::source_from_plan(plan);

  const bool keep = !o.no_trajectory;
  RunResult r;
  try {
    r = simulate(sc, RunOptions{keep, o.every, {}});
  } catch (const InputError& e) {  // cannot be built, or too large to keep: exit 2, naming the file
    throw InputError(e.path(), o.scenario + ": " + e.what(), InputError::Verbatim{});
  }
  sweep::OneRun one;
  one.row = io::make_row(0, src.seed ? src.seed(0) : 0, r);
  one.has_trajectory = keep;
  one.trajectory = std::move(r.trajectory);
  sweep::write_single_run(o.output, src, one);

  std::printf("status: %s", to_string(one.row.status));
  if (!std::isnan(one.row.t_fail)) std::printf(" at t = %.3f s", one.row.t_fail);
  std::printf("\n");
  if (!one.row.message.empty()) std::printf("message: %s\n", one.row.message.c_str());
  std::printf("metrics:\n");
  print_columns(metric_columns(sc.n_uav), one.row.metrics,
                {"tracking_settled_max", "tracking_rms", "tracking_final", "consensus_settled_max", "distance_min",
                 "distance_max", "liftoff_time", "swing_max_settled", "beta_settled_mean_uav1",
                 "beta_settled_mean_uav2", "tension_max", "clearance_min_uav", "clearance_min_load", "effort",
                 "tilt_max", "rhs_evaluations", "wall_seconds"},
                "  ");
  std::printf("UUB (MODEL.md §9):\n");
  print_columns(uub_columns(), one.row.uub,
                {"lambda_min_C", "cond_lambda_C", "cond_delta_gt_gamma", "cond_k_ge_k_min", "conditions_hold", "B_s",
                 "B_37", "phi_bound", "e1_settled_max", "ratio_e1_B_s", "phi_settled_max", "ratio_phi_bound"},
                "  ");
  std::printf("wrote %s%s\n", o.output.c_str(), keep ? " (trajectory under /trajectories/0)" : "");
  std::printf("look at it: slung info %s   |   slung plot %s -o figures/\n", o.output.c_str(), o.output.c_str());
  return 0;
}

}  // namespace

void register_sim(CLI::App& app, Action& action) {
  auto o = std::make_shared<SimOptions>();
  CLI::App* cmd = app.add_subcommand(
      "sim", "Run one scenario: print status, key metrics and the UUB bound, and write an HDF5 file\n"
             "(the sweep layout with n_runs = 1; the trajectory under /trajectories/0).");
  cmd->add_option("SCENARIO", o->scenario, "scenario JSON file; {} is the paper's first scenario, without the obstacle (MODEL.md §10)")
      ->required();
  cmd->add_option("-o,--output", o->output, "output HDF5 file")->capture_default_str();
  cmd->add_flag("--overwrite", o->overwrite, "replace an existing output file");
  cmd->add_flag("--no-trajectory", o->no_trajectory, "store only the metrics, not the time series");
  cmd->add_option("--every", o->every, "keep every K-th observer sample of the trajectory (K >= 1)")
      ->capture_default_str();
  cmd->callback([o, &action] { action = [o] { return run_sim(*o); }; });
}

}  // namespace slung::cli
