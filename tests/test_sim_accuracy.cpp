// Accuracy of the default integration settings (MODEL.md §7; accuracy
// is not traded for speed): on the paper obstacle scenario
// (sweeps/scenarios/paper_obstacle.json) the default stepper's final UAV and
// load positions lie within 1e-5 m of a dopri5 run at abs/rel tolerance
// 1e-10 and every metric within 1e-3 relative, the near-zero residual ones
// (attitude RMS, settled errors) included. Over the e2e design's corners the
// main metrics hold 1e-3 relative and the residual ones 1e-5 absolute. A
// loose tolerance must fail the same check, so the check can fail.
#include "test_sim_common.hpp"

#include <slung/dynamics/state_layout.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace {

using slung::RunResult;
using slung::Scenario;

constexpr double kPosTol = 1e-5;     // m
constexpr double kMetricTol = 1e-3;  // relative

Scenario paper_obstacle() { return slung::load_scenario_file(SLUNG_SOURCE_DIR "/sweeps/scenarios/paper_obstacle.json"); }

// The reference: dopri5 at 1e-10 with the unweighted norm, whatever the default stepper.
Scenario tight(Scenario s) {
  s.integration.stepper = slung::StepperKind::dopri5;
  s.integration.abs_tol = s.integration.rel_tol = 1e-10;
  s.integration.rate_tol_scale = 1.0;
  return s;
}

// The default stepper at another tolerance.
RunResult run_with(double tol) {
  Scenario s = paper_obstacle();
  s.integration.abs_tol = s.integration.rel_tol = tol;
  return slung::simulate(s);
}

// The metrics a study reads (MODEL.md §8; the report's main metrics and the
// formation, load and effort figures), all of order one here: they
// must agree within 1e-3 relative.
const std::vector<std::string> kMainMetrics = {
    "tracking_rms",        "tracking_max",          "tracking_settled_max",   "consensus_rms",
    "consensus_settled_max", "distance_min_12",     "distance_max_12",        "distance_rms_dev_12",
    "distance_settled_mean_12", "swing_max_lifted", "swing_rms_lifted",       "beta_settled_mean_uav1",
    "beta_settled_mean_uav2", "liftoff_time",       "tension_max",            "clearance_min_uav",
    "clearance_min_load",  "clearance_min_cable",   "effort",                 "u1_max",
    "tilt_max",            "apf_accel_max",         "weights_max_uav1",       "weights_max_uav2"};

// Residual sizes, near zero here (the leader's attitude RMS is 2e-5 rad, the
// final tracking error 1e-5 m). On the paper scenario they too hold 1e-3
// relative (switch location, docs/DECISIONS.md "Speed"); over the e2e
// design a relative error means little for them (the follower's attitude
// RMS is 1e-4–3e-3 rad there, most of it from the lift-off snatch), so they must
// agree within 1e-5 (m or rad), ten times the absolute tolerance.
const std::vector<std::string> kResidualMetrics = {
    "attitude_rms_uav1", "attitude_rms_uav2", "tracking_final",    "tracking_settled_max_uav2",
    "swing_max_settled", "swing_rms_settled", "alpha_settled_mean"};
constexpr double kResidualTol = 1e-5;

struct Errors {
  double position = 0.0;    // max over UAVs and load of |p - p_ref| (m)
  double every = 0.0;       // max relative error over every metric column but the cost ones
  std::string worst_every;
  double metric = 0.0;      // max relative error of the main metrics
  std::string worst_metric;
  double residual = 0.0;    // max absolute error of the residual metrics
  std::string worst_residual;
};

Errors compare(const RunResult& run, const RunResult& ref, const Scenario& s = paper_obstacle()) {
  const slung::StateLayout layout(s.n_uav, s.control.rbf.neurons + (s.control.rbf.bias ? 1 : 0), true);
  Errors e;
  EXPECT_EQ(run.t_final, ref.t_final);
  const auto xv = slung::view(layout, run.final_state), rv = slung::view(layout, ref.final_state);
  for (int i = 0; i < s.n_uav; ++i)
    e.position = std::max(e.position, (xv.uav_position(i) - rv.uav_position(i)).norm());
  e.position = std::max(e.position, (xv.load_position() - rv.load_position()).norm());
  for (const std::string& name : kMainMetrics) {
    const double a = slung::test::metric(run, s.n_uav, name), b = slung::test::metric(ref, s.n_uav, name);
    EXPECT_TRUE(std::isfinite(a) && std::isfinite(b) && b != 0.0) << name << ": " << a << " vs " << b;
    const double rel = std::abs(a - b) / std::abs(b);
    if (rel > e.metric) {
      e.metric = rel;
      e.worst_metric = name;
    }
  }
  for (const slung::ColumnInfo& col : slung::metric_columns(s.n_uav)) {
    static const std::vector<std::string> cost = {"wall_seconds", "rhs_evaluations", "steps_accepted",
                                                  "steps_rejected", "stepper_restarts"};
    if (std::find(cost.begin(), cost.end(), col.name) != cost.end()) continue;
    const double a = slung::test::metric(run, s.n_uav, col.name), b = slung::test::metric(ref, s.n_uav, col.name);
    // A reference of NaN (no collision time) or 0 (a count of zero) must be matched exactly; any
    // mismatch, NaN or Inf counts as an infinite error, so the loose-tolerance test sees it too.
    double rel;
    if (a == b || (std::isnan(a) && std::isnan(b)))
      rel = 0.0;
    else if (std::isnan(b) || b == 0.0 || !std::isfinite(a) || !std::isfinite(b))
      rel = std::numeric_limits<double>::infinity();
    else
      rel = std::abs(a - b) / std::abs(b);
    if (rel > e.every || e.worst_every.empty()) {
      e.every = rel;
      e.worst_every = col.name;
    }
  }
  for (const std::string& name : kResidualMetrics) {
    const double a = slung::test::metric(run, s.n_uav, name), b = slung::test::metric(ref, s.n_uav, name);
    EXPECT_TRUE(std::isfinite(a) && std::isfinite(b)) << name;
    if (std::abs(a - b) > e.residual) {
      e.residual = std::abs(a - b);
      e.worst_residual = name;
    }
  }
  return e;
}

struct Accuracy : ::testing::Test {
  static void SetUpTestSuite() {
    ref_ = new RunResult(slung::simulate(tight(paper_obstacle())));
    ASSERT_EQ(ref_->status, slung::RunStatus::ok) << ref_->message;
  }
  static void TearDownTestSuite() { delete ref_; }
  static RunResult* ref_;
};
RunResult* Accuracy::ref_ = nullptr;

TEST_F(Accuracy, DefaultStepperMatchesTightReference) {
  const RunResult run = slung::simulate(paper_obstacle());  // the shipped defaults
  ASSERT_EQ(run.status, slung::RunStatus::ok) << run.message;
  const Errors e = compare(run, *ref_);
  std::printf("default integration: final position error %.3g m, worst main metric %s rel. error %.3g, "
              "worst of every metric %s rel. error %.3g (%g RHS evaluations; reference %g)\n",
              e.position, e.worst_metric.c_str(), e.metric, e.worst_every.c_str(), e.every,
              slung::test::metric(run, 2, "rhs_evaluations"), slung::test::metric(*ref_, 2, "rhs_evaluations"));
  EXPECT_LT(e.position, kPosTol);
  EXPECT_LT(e.metric, kMetricTol) << e.worst_metric;
  EXPECT_LT(e.every, kMetricTol) << e.worst_every;
}

// The corners of the e2e design (bench/e2e_10k.json: load mass 0.15–0.25 kg
// × k 7–9), each against its own 1e-10 run: the defaults hold there too.
TEST(AccuracyRange, DefaultHoldsAtTheCornersOfTheE2eDesign) {
  for (double mass : {0.15, 0.25})
    for (double k : {7.0, 9.0}) {
      nlohmann::json j = slung::scenario_to_json(paper_obstacle());
      j["plant"]["load"]["mass"] = mass;
      j["plant"]["load"]["cable_stiffness"] = "auto";  // follow the mass, as a sweep does
      j["plant"]["load"]["cable_damping"] = "auto";
      j["control"]["nngdac"]["k"] = k;
      const Scenario s = slung::scenario_from_json(j);
      const RunResult run = slung::simulate(s), ref = slung::simulate(tight(s));
      ASSERT_EQ(run.status, slung::RunStatus::ok) << run.message;
      ASSERT_EQ(ref.status, slung::RunStatus::ok) << ref.message;
      const Errors e = compare(run, ref, s);
      std::printf("m_l %.2f kg, k %.0f: position %.3g m, %s %.3g rel., %s %.3g abs.\n", mass, k, e.position,
                  e.worst_metric.c_str(), e.metric, e.worst_residual.c_str(), e.residual);
      EXPECT_LT(e.position, kPosTol) << mass << " " << k;
      EXPECT_LT(e.metric, kMetricTol) << mass << " " << k << " " << e.worst_metric;
      EXPECT_LT(e.residual, kResidualTol) << mass << " " << k << " " << e.worst_residual;
    }
}

// The same check rejects an integration ten times looser (so it is not vacuous).
TEST_F(Accuracy, LooseToleranceFailsTheCheck) {
  const double loose = 10.0 * slung::default_tolerance(paper_obstacle().integration.stepper);
  const RunResult run = run_with(loose);
  ASSERT_EQ(run.status, slung::RunStatus::ok) << run.message;
  const Errors e = compare(run, *ref_);
  std::printf("default stepper at %g: final position error %.3g m, worst main metric %s rel. error %.3g, worst of every metric "
              "%s %.3g\n",
              loose, e.position, e.worst_metric.c_str(), e.metric, e.worst_every.c_str(), e.every);
  EXPECT_TRUE(e.position > kPosTol || e.metric > kMetricTol || e.every > kMetricTol);
}

}  // namespace
