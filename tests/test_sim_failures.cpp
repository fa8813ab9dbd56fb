// Failure statuses of MODEL.md §7–§8: each ends the run early (or flags it),
// never throws, and keeps the metrics gathered up to the failure.
#include "test_sim_common.hpp"

#include <slung/dynamics/closed_loop.hpp>
#include <slung/dynamics/reference.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace {

using slung::RunResult;
using slung::RunStatus;
using slung::Scenario;
using slung::test::metric;

Scenario paper() { return slung::test::scenario("{}"); }

// Partial metrics: every sample-based metric up to the failure is finite.
void expect_partial_metrics(const RunResult& r, const Scenario& s) {
  ASSERT_EQ(r.metrics.size(), slung::metric_columns(s.n_uav).size());
  ASSERT_EQ(r.uub.size(), slung::uub_columns().size());
  const double n = metric(r, s.n_uav, "samples");
  EXPECT_GE(n, 1.0);
  // The last sample is at the failure time (located, between two grid samples), or the last grid
  // sample before a NaN state.
  const double t_last = metric(r, s.n_uav, "t_last");
  EXPECT_LE(t_last, r.t_fail);
  EXPECT_GT(t_last, r.t_fail - s.integration.dt_out - 1e-9);
  EXPECT_GE(t_last, (n - 2) * s.integration.dt_out - 1e-9);
  EXPECT_LE(t_last, (n - 1) * s.integration.dt_out + 1e-9);
  for (const char* k : {"tracking_rms", "tracking_max", "tracking_final", "distance_min_12", "tension_max", "u1_max",
                        "wall_seconds", "rhs_evaluations"})
    EXPECT_TRUE(std::isfinite(metric(r, s.n_uav, k))) << k;
  EXPECT_GE(r.t_fail, 0.0);
  EXPECT_LT(r.t_fail, s.integration.t_end);
  EXPECT_FALSE(r.message.empty());
  std::printf("%s at t = %.3f s after %.0f samples: %s\n", slung::to_string(r.status), r.t_fail, n, r.message.c_str());
}

TEST(SimFailures, UnstableStepGivesDivergedOnNaN) {
  Scenario s = paper();
  s.integration.stepper = slung::StepperKind::rk4;
  // A cable of 1e8 N/m: ω·dt ≈ 220 once it is taut, far outside rk4's stability region; it blows
  // up within a step or two, before a UAV can flip (the ground contact's ω·dt ≈ 7 at dt 0.05 s
  // makes the UAVs tumble first: status flipped).
  s.plant.load.cable_stiffness = 1e8;
  s.integration.dt = 0.01;
  s.integration.dt_out = 0.01;
  s.integration.divergence_radius = 1e300;  // let it run into NaN/Inf
  s.metrics.stop_on_collision = false;       // (blown-up UAVs may also coincide)
  const RunResult r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::diverged);
  EXPECT_NE(r.message.find("NaN"), std::string::npos) << r.message;
  expect_partial_metrics(r, s);
  bool finite = true;  // final_state is the offending sample
  for (double v : r.final_state) finite = finite && std::isfinite(v);
  EXPECT_FALSE(finite);
  EXPECT_DOUBLE_EQ(r.t_final, r.t_fail);
}

TEST(SimFailures, AbsurdGainGivesDivergedByRadius) {
  Scenario s = paper();
  s.control.nngdac.k = -5.0;  // pushes away from the reference
  s.integration.divergence_radius = 5.0;
  const RunResult r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::diverged);
  EXPECT_NE(r.message.find("from the reference"), std::string::npos) << r.message;
  expect_partial_metrics(r, s);
  EXPECT_GT(metric(r, 2, "tracking_final"), 4.0);
}

Scenario obstacle_on_path() {
  Scenario s = paper();
  s.obstacles.push_back(slung::Obstacle{slung::Vec3(7.5, 7.5, 7.5), 0.3});  // p_r(10 s), on the leader's path
  return s;
}

TEST(SimFailures, ObstacleOnThePathCollides) {
  const Scenario s = obstacle_on_path();
  const RunResult r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::collided);
  expect_partial_metrics(r, s);
  EXPECT_EQ(metric(r, 2, "collided"), 1.0);
  EXPECT_DOUBLE_EQ(metric(r, 2, "collision_time"), r.t_fail);
  // Located: the run ends where the least clearance reaches 0 (to the root finder's tolerance).
  const double least = std::min({metric(r, 2, "clearance_min_uav"), metric(r, 2, "clearance_min_load"),
                                 metric(r, 2, "clearance_min_cable")});
  EXPECT_LE(least, 1e-9);
  EXPECT_GT(least, -1e-6);
  EXPECT_DOUBLE_EQ(metric(r, 2, "t_last"), r.t_fail);
  EXPECT_GT(r.t_fail, 5.0);
  EXPECT_LT(r.t_fail, 15.0);
  EXPECT_NE(r.message.find("obstacle clearance"), std::string::npos) << r.message;
}

// H_Z "auto" (MODEL.md §9) is sup |a_r| over the whole horizon (in closed form), also
// for a run stopped early: here the UAVs collide at once, while the min-jerk
// reference starts at rest and accelerates over the whole 2 s horizon.
TEST(SimFailures, StoppedRunStillMeasuresHzOverTheWholeHorizon) {
  const Scenario s = slung::test::scenario(R"({"formation": {"offsets": [[0, 0, 0], [0.1, 0, 0]]},
                                               "plant": {"load": {"cable_length": 1.0}}, "integration": {"t_end": 2}})");
  const RunResult r = slung::simulate(s);
  ASSERT_EQ(r.status, RunStatus::collided) << r.message;
  double want = 0.0, before_stop = 0.0;
  const long n_out = static_cast<long>(std::floor(s.integration.t_end / s.integration.dt_out + 1e-9));
  for (long k = 0; k <= n_out; ++k) {
    const double t = static_cast<double>(k) * s.integration.dt_out;
    const double a = slung::evaluate_reference(s.reference, t).a.norm();
    want = std::max(want, a);
    if (t <= r.t_fail) before_stop = std::max(before_stop, a);
  }
  ASSERT_GT(want, 1.5 * before_stop) << r.t_fail << " " << r.message;  // the test needs the maximum after the stop
  const auto& cols = slung::uub_columns();
  int checked = 0;
  for (std::size_t k = 0; k < cols.size(); ++k) {
    if (cols[k].name != "H_Z") continue;
    EXPECT_EQ(r.uub[k], want);
    ++checked;
  }
  EXPECT_EQ(checked, 1);
}

// Two UAVs whose formation offsets nearly coincide touch each other at once.
TEST(SimFailures, UavsTooCloseCollideAndTheMessageSaysSo) {
  Scenario s = slung::test::scenario(R"({"formation": {"offsets": [[0, 0, 0], [0.1, 0, 0]]},
                                         "plant": {"load": {"cable_length": 1.0}}, "integration": {"t_end": 2}})");
  const RunResult r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::collided) << r.message;
  EXPECT_NE(r.message.find("UAVs"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("uav_radius"), std::string::npos) << r.message;
}

TEST(SimFailures, CollisionIsFlaggedWhenNotStopping) {
  Scenario s = obstacle_on_path();
  s.metrics.stop_on_collision = false;
  const RunResult r = slung::simulate(s);
  // The run goes on after the contact, until the UAV that hit the obstacle flips.
  EXPECT_EQ(r.status, RunStatus::flipped) << r.message;
  EXPECT_EQ(metric(r, 2, "collided"), 1.0);
  const double tc = metric(r, 2, "collision_time");
  EXPECT_TRUE(std::isfinite(tc));
  EXPECT_GT(r.t_fail, tc);
  EXPECT_DOUBLE_EQ(metric(r, 2, "t_last"), r.t_fail);
}

TEST(SimFailures, FlipIsLocatedAndTheRunEndsThere) {
  Scenario s = paper();
  s.plant.load.mass = 1.0;  // far beyond the rotors: a UAV tips over
  const RunResult r = slung::simulate(s);
  ASSERT_EQ(r.status, RunStatus::flipped) << r.message;
  EXPECT_NE(r.message.find("tilt passed 90°"), std::string::npos) << r.message;
  EXPECT_NEAR(metric(r, 2, "tilt_max"), M_PI / 2, 1e-7);  // located to rounding, not at a step's end
  EXPECT_DOUBLE_EQ(metric(r, 2, "t_last"), r.t_fail);
}

TEST(SimFailures, AHoverFarFromTheReferenceIsNotDelivered) {
  Scenario s = paper();
  s.metrics.delivery_error_max = 1e-3;  // below the paper run's 9 mm
  RunResult r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::not_delivered) << r.message;
  EXPECT_NE(r.message.find("metrics.delivery_error_max 0.001 m"), std::string::npos) << r.message;
  EXPECT_DOUBLE_EQ(r.t_fail, 40.0);
  s.metrics.delivery_error_max = 1.0;
  EXPECT_EQ(slung::simulate(s).status, RunStatus::ok);
  s.integration.t_end = 2.0;  // the load still on the ground
  r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::not_delivered);
  EXPECT_EQ(r.message.rfind("the load never lifted off the ground", 0), 0u) << r.message;
}

TEST(SimFailures, TinyWallBudgetTimesOut) {
  Scenario s = paper();
  s.integration.max_wall_seconds = 1e-3;  // a paper run needs ≈ 10 ms or more
  const RunResult r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::timeout);
  expect_partial_metrics(r, s);
}

// The clock is read every 256 steps and at the end: a run shorter than that
// must still time out.
TEST(SimFailures, ShortRunStillTimesOut) {
  Scenario s = paper();
  s.integration.t_end = 0.1;  // 11 samples
  s.integration.max_wall_seconds = 1e-9;
  const RunResult r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::timeout);
}

TEST(SimFailures, ImpossibleToleranceGivesStepFailed) {
  Scenario s = paper();
  s.integration.abs_tol = 1e-300;  // no step size satisfies it: the controller shrinks dt until it gives up
  s.integration.rel_tol = 1e-300;
  const RunResult r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::step_failed);
  ASSERT_EQ(r.metrics.size(), slung::metric_columns(2).size());
  EXPECT_GE(metric(r, 2, "samples"), 1.0);  // the t = 0 sample
  EXPECT_TRUE(std::isfinite(metric(r, 2, "tracking_final")));
  EXPECT_FALSE(r.message.empty());
  std::printf("step_failed at t = %.3g s: %s\n", r.t_fail, r.message.c_str());
}

// Too many steps between two samples: the message says it in slung's words (which stepper,
// where, its step size, what to try), not odeint's "Max number of iterations exceeded".
TEST(SimFailures, TooManyStepsSaysWhichStepperWhereAndWhatToTry) {
  const Scenario s = slung::test::scenario(R"({"integration": {"t_end": 4, "abs_tol": 1e-12, "rel_tol": 1e-12}})");
  const RunResult r = slung::simulate(s);
  ASSERT_EQ(r.status, RunStatus::step_failed) << r.message;
  EXPECT_EQ(r.message.rfind("bs3 could not advance at t = ", 0), 0u) << r.message;
  for (const char* part : {"step size", "more than 500 steps between two samples", "try integration.stepper"})
    EXPECT_NE(r.message.find(part), std::string::npos) << part << " in: " << r.message;
}

// Cables that cannot both reach the load in the formation are bad input, in
// code as in JSON (validate_scenario); UAVs farther apart than the cables'
// reach in flight (here from the start) overstretch them.
TEST(SimFailures, QuasiStaticCablesTooShortAreOverstretched) {
  Scenario s = paper();
  s.plant.load.model = slung::LoadModel::quasi_static;
  s.formation.offsets[1] = slung::Vec3(2.5, 0, 0);  // 2.5 m apart, two 1 m cables
  EXPECT_THROW(slung::simulate(s), slung::InputError);
  s = paper();
  s.plant.load.model = slung::LoadModel::quasi_static;
  // UAV 2 starts 2.2 m from UAV 1, past the two 1 m cables' reach.
  slung::ClosedLoop cl(s);
  slung::State x0 = cl.initial_state();
  slung::view(cl.layout(), x0).uav_position(1)[0] += 1.2;
  const RunResult r = slung::simulate(s, slung::RunOptions{false, 1, x0});
  EXPECT_EQ(r.status, RunStatus::cable_overstretched) << r.message;
  ASSERT_EQ(r.metrics.size(), slung::metric_columns(2).size());
  EXPECT_GE(metric(r, 2, "samples"), 1.0);
  EXPECT_GE(r.t_fail, 0.0);
}

TEST(SimFailures, SettledWindowWarnsWhileTheReferenceMoves) {
  Scenario s = paper();
  s.reference.duration = 35.0;  // still moving in [30, 40] s
  const RunResult r = slung::simulate(s);
  EXPECT_EQ(r.status, RunStatus::ok);
  EXPECT_NE(r.message.find("warning"), std::string::npos) << r.message;
  EXPECT_EQ(metric(r, 2, "reference_moving_settled"), 1.0);
}

TEST(SimFailures, StepCountsAreConsistent) {
  const Scenario s = paper();
  const RunResult r = slung::simulate(s);
  const double evals = metric(r, 2, "rhs_evaluations"), acc = metric(r, 2, "steps_accepted"),
               rej = metric(r, 2, "steps_rejected"), restarts = metric(r, 2, "stepper_restarts");
  // bs3 (FSAL, the default): 1 initial evaluation + 3 per attempted step + 1 per restart at a switch (the
  // lift-off has some); dopri5 the same with 6 per attempt.
  EXPECT_EQ(s.integration.stepper, slung::StepperKind::bs3);
  EXPECT_DOUBLE_EQ(evals, 1 + restarts + 3 * (acc + rej));
  EXPECT_GT(restarts, 0.0);
  EXPECT_GT(acc, 100.0);
  EXPECT_GE(rej, 0.0);
  Scenario d = s;
  d.integration.stepper = slung::StepperKind::dopri5;
  const RunResult dr = slung::simulate(d);
  EXPECT_DOUBLE_EQ(metric(dr, 2, "rhs_evaluations"), 1 + metric(dr, 2, "stepper_restarts") +
                                                         6 * (metric(dr, 2, "steps_accepted") +
                                                              metric(dr, 2, "steps_rejected")));
  Scenario k = s;
  k.integration.stepper = slung::StepperKind::rk4;
  k.integration.t_end = 1.0;
  const RunResult q = slung::simulate(k);
  EXPECT_DOUBLE_EQ(metric(q, 2, "steps_accepted"), 1000.0);
  EXPECT_DOUBLE_EQ(metric(q, 2, "rhs_evaluations"), 4000.0);
  EXPECT_DOUBLE_EQ(metric(q, 2, "steps_rejected"), 0.0);
}

}  // namespace

// Sizes past the limits are bad input, refused before anything is allocated
// or integrated (scenarios built in code skip the parser's check).
TEST(SimFailures, RunAndTrajectorySizesAreBoundedBeforeAllocating) {
  Scenario s = paper();
  s.integration.dt_out = 1e-9;  // 4e10 samples
  EXPECT_THROW(slung::simulate(s, slung::RunOptions{false, 1, {}}), slung::InputError);
  s = paper();
  s.integration.t_end = 1e5;  // 1e7 samples: allowed, but as a trajectory 8e8 values
  try {
    slung::simulate(s, slung::RunOptions{true, 1, {}});
    ADD_FAILURE() << "no InputError";
  } catch (const slung::InputError& e) {
    EXPECT_EQ(e.path(), "integration.dt_out");
    EXPECT_NE(std::string(e.what()).find("more than the limit of 1e8 values"), std::string::npos) << e.what();
  }
}
