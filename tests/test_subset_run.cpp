// A subset simulation through `slung run`'s engine (subset/subset.hpp) with
// an injected run whose metric is a closed form of the scenario: the load
// mass, lognormal, so P(mass >= b) is Φ(−(ln b − μ)/σ) exactly. Checks the
// whole pipeline against it (design point → parameter → row → margin →
// estimate) and the file: each row's /params mass is exp(μ + σ u) of its
// stored standard-normal coordinate, and the rows are the estimator's runs
// (60 seeds, by hand: mean 2.310e-4 against 2.326e-4, s.e. 1.4e-5).
#include <slung/io/results.hpp>
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>
#include <slung/subset/subset.hpp>

#include <boost/math/distributions/normal.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <unistd.h>

namespace {

using namespace slung;

constexpr double kMu = -1.3862943611198906;  // ln 0.25
constexpr double kSigma = 0.2;
constexpr double kBeta = 3.5;

nlohmann::json spec(std::uint64_t seed) {
  return {{"name", "subset_run"},
          {"base",
           {{"reference", {{"kind", "min_jerk"}, {"start", {0, 0, 0}}, {"goal", {1, 1, 1}}, {"duration", 1}}},
            {"integration", {{"t_end", 0.5}, {"abs_tol", 1e-4}, {"rel_tol", 1e-4}, {"dt_out", 0.05}}}}},
          {"seed", seed},
          {"random",
           {{"samples", 500},
            {"vary",
             {{"plant.load.mass", {{"lognormal", {{"mu", kMu}, {"sigma", kSigma}}}}},
              {"plant.inertia_scale", {{"uniform", {0.8, 1.2}}}}}}}},
          {"subset", {{"fails", {{"metric", "tension_max"}, {"above", std::exp(kMu + kBeta * kSigma)}}}}}};
}

// One real run's result with tension_max replaced by the load mass.
sweep::RunFunction mass_as_tension(const sweep::SweepPlan& plan) {
  const RunResult real = simulate(plan.scenario(0));
  std::size_t k = 0;
  const auto& cols = metric_columns(plan.scenario(0).n_uav);
  while (cols[k].name != "tension_max") ++k;
  return [real, k](const Scenario& sc, const RunOptions&) {
    RunResult r = real;
    r.status = RunStatus::ok;
    r.metrics[k] = sc.plant.load.mass;
    return r;
  };
}

subset::SubsetSummary run(const sweep::SweepPlan& plan, const std::string& out, int threads) {
  subset::SubsetOptions opt;
  opt.output = out;
  opt.overwrite = true;
  opt.threads = threads;
  std::ostringstream log;
  opt.log = &log;
  opt.run = mass_as_tension(plan);
  return subset::run_subset(plan, opt);
}

TEST(SubsetRun, LognormalMassThroughTheEngine) {
  const double truth = boost::math::cdf(boost::math::normal_distribution<double>(), -kBeta);  // 2.326e-4
  const std::string out = testing::TempDir() + "subset_run_" + std::to_string(::getpid()) + ".h5";
  double sum = 0.0, sum_cov = 0.0;
  const int seeds = 6;
  for (int k = 0; k < seeds; ++k) {
    const sweep::SweepPlan plan = sweep::SweepPlan::from_json(spec(20 + k), "test_subset_run.json");
    const subset::SubsetSummary s = run(plan, out, 2);
    ASSERT_TRUE(s.result.converged);
    EXPECT_LT(std::fabs(std::log(s.result.p_f / truth)), 3.0 * s.result.cov) << "seed " << 20 + k;
    sum += s.result.p_f;
    sum_cov += s.result.cov;
    if (k > 0) continue;
    // The file of the first: rows = runs, /params mass = exp(μ + σ u), margins = b − mass.
    const io::ResultsReader r(out);
    const std::vector<double> mass = r.numeric_column("/params/plant.load.mass");
    // The mass's design dimension, by the group's names (the spec's keys sorted: inertia_scale first).
    const auto names = nlohmann::json::parse(r.group_attributes("/subset/u").text.at("dimensions"));
    ASSERT_EQ(names, nlohmann::json({"plant.inertia_scale", "plant.load.mass"}));
    const std::vector<double> u0 = r.numeric_column("/subset/u/1");
    const std::vector<double> margin = r.numeric_column("/subset/margin");
    ASSERT_EQ(mass.size(), s.result.runs);
    ASSERT_EQ(u0.size(), s.result.runs);
    const double b = std::exp(kMu + kBeta * kSigma);
    for (std::size_t i = 0; i < mass.size(); ++i) {
      // Φ(u) in double near 1 keeps ~1e-10 of u at u ≈ 5 (docs/DECISIONS.md "Subset simulation").
      EXPECT_NEAR(mass[i], std::exp(kMu + kSigma * u0[i]), 1e-9 * mass[i]) << "row " << i;
      EXPECT_EQ(margin[i], b - mass[i]) << "row " << i;
    }
    // Threads do not change the estimate (same bits).
    const subset::SubsetSummary one = run(plan, out + ".j1.h5", 1);
    EXPECT_EQ(std::memcmp(&one.result.p_f, &s.result.p_f, sizeof(double)), 0);
    EXPECT_EQ(one.result.runs, s.result.runs);
    std::remove((out + ".j1.h5").c_str());
  }
  // The mean of six, within 3 of its standard errors (stated CoV) of the truth.
  const double mean = sum / seeds, se = sum_cov / seeds * truth / std::sqrt(double(seeds));
  EXPECT_NEAR(mean, truth, 3.0 * se);
  std::printf("mean of %d: %.4g (truth %.4g, se %.2g)\n", seeds, mean, truth, se);
  std::remove(out.c_str());
}

}  // namespace
