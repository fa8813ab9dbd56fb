// A tuning file's /params, built per candidate (tune.cpp FileParams), equal
// the file rewritten with every row's scenario resolved again (run_params of
// the file's stored spec and candidates), for decision keys that resolve
// independently and for one that does not (the fallback).
#include <slung/io/results.hpp>
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>
#include <slung/tune/tune.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <unistd.h>

namespace {

using namespace slung;

nlohmann::json spec(const nlohmann::json& vary) {
  return {{"name", "tune_file_params"},
          {"base",
           {{"reference", {{"kind", "min_jerk"}, {"start", {0, 0, 0}}, {"goal", {1, 1, 1}}, {"duration", 1}}},
            {"integration", {{"t_end", 0.5}, {"abs_tol", 1e-4}, {"rel_tol", 1e-4}, {"dt_out", 0.05}}}}},
          {"random",
           {{"samples", 3},
            {"method", "lhs"},
            {"seed", 5},
            {"vary", {{"plant.load.mass", {{"uniform", {0.1, 0.3}}}}}}}},
          {"tune",
           {{"vary", vary},
            {"objective", {{"metric", "tracking_rms"}, {"statistic", "mean"}}},
            {"max_evaluations", 8},
            {"seed", 1},
            {"out_of_sample", {{"samples", 2}, {"seed", 9}}}}}};
}

// One real run's result, its tracking error a bowl in the gain k.
sweep::RunFunction instant(const sweep::SweepPlan& plan) {
  const RunResult real = simulate(plan.scenario(0));
  std::size_t tracking = 0;
  const auto& cols = metric_columns(plan.scenario(0).n_uav);
  while (cols[tracking].name != "tracking_rms") ++tracking;
  return [real, tracking](const Scenario& sc, const RunOptions&) {
    RunResult r = real;
    r.metrics[tracking] = std::pow(std::log(sc.control.nngdac.k / 9), 2) + sc.control.nngdac.rho + sc.control.apf.rho_obs;
    return r;
  };
}

void expect_params_as_resolved(const nlohmann::json& vary, bool independent) {
  for (const auto& [path, v] : vary.items()) EXPECT_EQ(resolves_independently(path), independent) << path;
  const sweep::SweepPlan plan = sweep::SweepPlan::from_json(spec(vary), "test_tune_file.json");
  const std::string out = testing::TempDir() + "tune_params_" + std::to_string(::getpid()) + ".h5";
  const std::string again = out + ".again.h5";
  tune::TuneOptions opt;
  opt.output = out;
  opt.overwrite = true;
  opt.threads = 2;
  std::ostringstream log;
  opt.log = &log;
  opt.run = instant(plan);
  const tune::TuneSummary s = tune::run_tune(plan, opt);
  ASSERT_GE(s.candidates, 3u) << log.str();

  const io::ResultsReader reader(out);
  const sweep::SweepSource src = sweep::source_from_file(reader);
  const std::vector<io::ResultRow> rows = reader.rows();
  io::WriteInput w;
  w.info = reader.info();
  w.columns = reader.columns();
  w.rows = &rows;
  w.params = [&src](std::size_t i) { return sweep::run_params(src, i); };
  io::write_results_file(again, w);

  const auto a = io::dataset_contents(out), b = io::dataset_contents(again);
  std::size_t compared = 0;
  for (const auto& [name, bytes] : b) {
    if (name.rfind("/params/", 0) != 0) continue;
    ASSERT_TRUE(a.count(name)) << name;
    EXPECT_EQ(a.at(name), bytes) << name;
    ++compared;
  }
  for (const auto& [name, bytes] : a) EXPECT_TRUE(name.rfind("/params/", 0) != 0 || b.count(name)) << name;
  EXPECT_GT(compared, 50u);
  std::remove(out.c_str());
  std::remove(again.c_str());
}

TEST(TuneFile, ParamsOfIndependentDecisionKeysEqualResolvedScenarios) {
  expect_params_as_resolved({{"control.nngdac.k", {{"bounds", {4, 16}}, {"scale", "log"}}},
                             {"control.nngdac.rho", {{"bounds", {0.5, 2}}}}},
                            true);
}

TEST(TuneFile, ParamsOfACoupledDecisionKeyEqualResolvedScenarios) {
  // rho_obs is checked against the formation: resolved row by row
  expect_params_as_resolved({{"control.apf.rho_obs", {{"bounds", {2, 4}}}}}, false);
}

}  // namespace
