// Extrema and events of the continuous trajectory (MODEL.md §8): they do not
// depend on the output grid dt_out, they are never below what a fine grid
// samples, the lift-off snatch meets its closed form, a collision between two
// samples is found, and a thinned trajectory keeps the failure.
#include "test_sim_common.hpp"

#include <slung/dynamics/closed_loop.hpp>
#include <slung/dynamics/reference.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace {

using slung::RunResult;
using slung::RunStatus;
using slung::Scenario;
using slung::StepperKind;
using slung::Vec3;
using slung::test::metric;
using slung::test::series;
using slung::test::uub;

constexpr double kPi = 3.14159265358979323846;

// The paper's obstacle scenario over its first 4.5 s: the lift-off snatch and the start of the move.
Scenario obstacle_scenario(StepperKind stepper, double stiffness_scale, double dt_out) {
  Scenario s = slung::test::scenario(R"({
    "plant": {"load": {"model": "dynamic", "mass": 0.2, "cable_length": 1.0}},
    "reference": {"kind": "min_jerk", "start": [0, 0, 0], "goal": [15, 15, 15], "duration": 20},
    "obstacles": [{"center": [8.2, 7.4, 9], "radius": 0}],
    "integration": {"t_end": 4.5}
  })");
  s.integration.stepper = stepper;
  s.integration.dt_out = dt_out;
  auto& load = s.plant.load;
  load.cable_stiffness *= stiffness_scale;  // the damping ratio with the load mass stays 0.5
  load.cable_damping *= std::sqrt(stiffness_scale);
  if (stepper == StepperKind::rk4) s.integration.dt = 1e-4;  // at most the finer dt_out, as every scenario's
  s.integration.abs_tol = s.integration.rel_tol = std::numeric_limits<double>::quiet_NaN();  // the stepper's "auto"
  s.integration = slung::with_default_tolerances(s.integration);
  s.integration.max_wall_seconds = 0;  // no per-run budget: a 0.1 ms grid under the sanitizers takes minutes
  return s;
}

const char* const kExtrema[] = {
    "tracking_max", "tracking_settled_max", "consensus_settled_max", "distance_min_12", "distance_max_12",
    "distance_min", "swing_max", "swing_max_lifted", "swing_max_settled", "alpha_max_lifted", "tension_max_uav1",
    "tension_max_uav2", "tension_max", "clearance_min_uav1", "clearance_min_uav2", "clearance_min_uav",
    "clearance_min_load", "clearance_min_cable", "u1_max", "tilt_max", "apf_accel_max", "weights_max_uav1",
    "weights_max_uav2"};
const char* const kEvents[] = {"liftoff_time", "ground_last_time", "tension_max_time"};
// Integrals over the points (the steps' ends): the same steps at any dt_out, so equal to rounding.
const char* const kPointIntegrals[] = {"effort", "saturation_fraction_uav1", "saturation_fraction_uav2"};
const char* const kBoundInputs[] = {"Ds_Z", "M_Z", "H_Z", "e1_settled_max", "r_settled_max", "phi_settled_max"};

bool within(double a, double b, double rel, double abs) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b);
  return std::abs(a - b) <= std::max(abs, rel * std::abs(b));
}

struct Case {
  StepperKind stepper;
  double stiffness_scale;
};

class GridIndependence : public ::testing::TestWithParam<Case> {};

// Every extremum at dt_out 10 ms within 1% (or 1e-6) of its value at 0.1 ms,
// every event within 1 ms, every count equal; the bound's measured inputs too.
// Before the extrema were taken between samples, tension_max at 10x the
// stiffness was 43% low at 10 ms.
TEST_P(GridIndependence, ExtremaEventsAndCountsDoNotDependOnDtOut) {
  const Case c = GetParam();
  const RunResult coarse = slung::simulate(obstacle_scenario(c.stepper, c.stiffness_scale, 0.01));
  const RunResult fine = slung::simulate(obstacle_scenario(c.stepper, c.stiffness_scale, 1e-4));
  ASSERT_EQ(coarse.status, RunStatus::ok) << coarse.message;
  ASSERT_EQ(fine.status, RunStatus::ok) << fine.message;
  for (const char* name : kExtrema)
    EXPECT_TRUE(within(metric(coarse, 2, name), metric(fine, 2, name), 0.01, 1e-6))
        << name << ": " << metric(coarse, 2, name) << " at 10 ms, " << metric(fine, 2, name) << " at 0.1 ms";
  for (const char* name : kEvents)
    EXPECT_TRUE(within(metric(coarse, 2, name), metric(fine, 2, name), 0.0, 1e-3))
        << name << ": " << metric(coarse, 2, name) << " at 10 ms, " << metric(fine, 2, name) << " at 0.1 ms";
  EXPECT_EQ(metric(coarse, 2, "slack_events"), metric(fine, 2, "slack_events"));
  for (const char* name : kPointIntegrals)
    EXPECT_TRUE(within(metric(coarse, 2, name), metric(fine, 2, name), 1e-12, 1e-15))
        << name << ": " << metric(coarse, 2, name) << " at 10 ms, " << metric(fine, 2, name) << " at 0.1 ms";
  for (const char* name : kBoundInputs)
    EXPECT_TRUE(within(uub(coarse, name), uub(fine, name), 0.01, 1e-6))
        << name << ": " << uub(coarse, name) << " at 10 ms, " << uub(fine, name) << " at 0.1 ms";
  std::printf("tension_max %.6g N at t = %.6g s, liftoff %.6g s, slack_events %.0f, Ds_Z %.6g\n",
              metric(coarse, 2, "tension_max"), metric(coarse, 2, "tension_max_time"),
              metric(coarse, 2, "liftoff_time"), metric(coarse, 2, "slack_events"), uub(coarse, "Ds_Z"));
}

INSTANTIATE_TEST_SUITE_P(Steppers, GridIndependence,
                         ::testing::Values(Case{StepperKind::bs3, 1}, Case{StepperKind::bs3, 10},
                                           Case{StepperKind::bs3, 100}, Case{StepperKind::dopri5, 1},
                                           Case{StepperKind::dopri5, 10}, Case{StepperKind::dopri5, 100},
                                           Case{StepperKind::ark4, 1}, Case{StepperKind::ark4, 10},
                                           Case{StepperKind::ark4, 100}, Case{StepperKind::rk4, 1}));

// The extrema against a brute-force scan of the same run sampled every 20 µs:
// never below it (beyond 0.1%: quantities taken at the steps' ends only may
// peak a little inside a step) and within 1% above it.
TEST(Extrema, NeverBelowAFineSampledScan) {
  for (double scale : {1.0, 10.0, 100.0}) {
    const RunResult r = slung::simulate(obstacle_scenario(StepperKind::bs3, scale, 0.01));
    slung::RunOptions keep;
    keep.keep_trajectory = true;
    const RunResult fine = slung::simulate(obstacle_scenario(StepperKind::bs3, scale, 2e-5), keep);
    ASSERT_EQ(fine.status, RunStatus::ok);
    const auto& t = fine.trajectory.t;
    const auto& tension = series(fine, "tension").data;
    const auto& thrust = series(fine, "thrust").data;
    const auto& euler = series(fine, "euler").data;
    const auto& p = series(fine, "p_uav").data;
    const auto& swing = series(fine, "swing").data;
    const auto& p_ref = series(fine, "p_ref").data;
    const Scenario sc = obstacle_scenario(StepperKind::bs3, scale, 2e-5);
    double t_max[2] = {0, 0}, u1 = 0, min_cos = 1, d_min = 1e300, clear = 1e300, swing_max = 0, track = 0;
    const Vec3 centre(8.2, 7.4, 9);
    for (std::size_t k = 0; k < t.size(); ++k) {
      for (int i = 0; i < 2; ++i) {
        t_max[i] = std::max(t_max[i], tension[2 * k + i]);
        u1 = std::max(u1, thrust[2 * k + i]);
        min_cos = std::min(min_cos, std::cos(euler[6 * k + 3 * i]) * std::cos(euler[6 * k + 3 * i + 1]));
        const Vec3 pi(p[6 * k + 3 * i], p[6 * k + 3 * i + 1], p[6 * k + 3 * i + 2]);
        clear = std::min(clear, (pi - centre).norm() - 0.25);
        track = std::max(track, (pi - sc.formation.offsets[i] - Vec3(p_ref[3 * k], p_ref[3 * k + 1], p_ref[3 * k + 2])).norm());
      }
      swing_max = std::max(swing_max, swing[k]);
      d_min = std::min(d_min, (Vec3(p[6 * k], p[6 * k + 1], p[6 * k + 2]) - Vec3(p[6 * k + 3], p[6 * k + 4], p[6 * k + 5])).norm());
    }
    auto check_max = [&](const char* name, double scan) {
      const double m = metric(r, 2, name);
      EXPECT_GE(m, scan * (1 - 1e-3)) << name << " at " << scale << "x: " << m << " below the scan's " << scan;
      EXPECT_LE(m, scan * 1.01) << name << " at " << scale << "x: " << m << " above the scan's " << scan;
    };
    check_max("tension_max_uav1", t_max[0]);
    check_max("tension_max_uav2", t_max[1]);
    check_max("u1_max", u1);
    check_max("tilt_max", std::acos(min_cos));
    check_max("swing_max", swing_max);
    check_max("tracking_max", track);
    EXPECT_LE(metric(r, 2, "distance_min_12"), d_min + 1e-9);
    EXPECT_NEAR(metric(r, 2, "distance_min_12"), d_min, 1e-6);
    EXPECT_LE(metric(r, 2, "clearance_min_uav"), clear + 1e-9);
    EXPECT_NEAR(metric(r, 2, "clearance_min_uav"), clear, 1e-6);
  }
}

// H_Z is the supremum of |a_r| in closed form: a dense scan of every kind of
// reference never exceeds it and comes within 1e-6 of it.
TEST(Extrema, ReferenceAccelerationMaximumInClosedForm) {
  const char* const refs[] = {
      R"({"kind": "min_jerk", "start": [0, 0, 0], "goal": [15, 15, 15], "duration": 20})",
      R"({"kind": "step_filtered", "start": [0, 0, 0], "goal": [3, -1, 2], "omega": 1.5})",
      R"({"kind": "circle", "circle": {"center": [0, 0], "radius": 2, "height": 3, "period": 7}})",
      R"({"kind": "waypoints", "waypoints": [[0, 0, 0], [4, 0, 2], [4, 5, 2], [0, 0, 1]],
          "segment_durations": [5, 3, 8]})"};
  for (const char* ref : refs) {
    const Scenario s = slung::test::scenario(("{\"reference\": " + std::string(ref) + "}").c_str());
    for (double t_end : {40.0, 6.5, 0.7}) {
      const double sup = slung::reference_accel_max(s.reference, t_end);
      double scan = 0.0;  // a uniform grid, and times approaching 0 geometrically (the filtered step peaks there)
      for (long k = 1; k <= 400000; ++k)
        scan = std::max(scan, slung::evaluate_reference(s.reference, t_end * static_cast<double>(k) / 4e5).a.norm());
      for (double t = 1e-3 * t_end; t > 1e-12; t *= 0.5)
        scan = std::max(scan, slung::evaluate_reference(s.reference, t).a.norm());
      EXPECT_LE(scan, sup * (1 + 1e-12)) << ref << " t_end " << t_end;
      EXPECT_NEAR(scan, sup, 1e-6 + 1e-4 * sup) << ref << " t_end " << t_end;
    }
  }
}

// ---------------------------------------------------------------- the snatch

// One UAV hovering 50 m up (no ground), its load 1 µm short of the cable's
// length below it and falling at v0 relative to it: the cable goes taut at
// once. In the frame falling with both bodies, the stretch s obeys the damped
// oscillator of the reduced mass μ = m_q m_l / (m_q + m_l) while T = k s + c ṡ
// > 0 (MODEL.md §8 "The snatch"); thrust and gravity act over the snatch's
// duration only, so they fade as the cable stiffens.
struct Snatch {
  double k, c, v0, m_q, m_l;
  double mu() const { return m_q * m_l / (m_q + m_l); }
  double omega() const { return std::sqrt(k / mu()); }
  double zeta() const { return c / (2.0 * std::sqrt(k * mu())); }
  double alpha() const { return zeta() * omega(); }
  double omega_d() const { return omega() * std::sqrt(1 - zeta() * zeta()); }
  double s(double t) const { return v0 / omega_d() * std::exp(-alpha() * t) * std::sin(omega_d() * t); }
  double s_dot(double t) const {
    return v0 * std::exp(-alpha() * t) * (std::cos(omega_d() * t) - alpha() / omega_d() * std::sin(omega_d() * t));
  }
  double tension(double t) const { return k * s(t) + c * s_dot(t); }
  // Peak: dT/dt = k ṡ − (c/μ) T = 0 ⇔ ṡ/s = ck/(μk − c²) =: β, and ṡ/s = ω_d cot(ω_d t) − α.
  // For μk ≤ c² (ζ ≥ 1/2) T falls from the start: the peak is the jump c v0 as it goes taut.
  double peak_time() const {
    if (mu() * k <= c * c) return 0.0;
    const double beta = c * k / (mu() * k - c * c);
    return std::atan2(omega_d(), beta + alpha()) / omega_d();
  }
  double peak_tension() const { return tension(peak_time()); }
  // The cable cannot push: it lets go when k s + c ṡ = 0, i.e. ṡ/s = −k/c, before s returns to 0.
  double release_time() const { return std::atan2(omega_d(), alpha() - k / c) / omega_d(); }
  double restitution() const { return -s_dot(release_time()) / v0; }
  // Momentum: the impulse μ (1 + e') v0 moves the UAV down by m_l/(m_l + m_q) (1 + e') v0.
  double uav_velocity_jump() const { return m_l / (m_l + m_q) * (1 + restitution()) * v0; }
};

struct SnatchRun {
  RunResult r;
  double t_contact;
};

SnatchRun snatch_run(const Snatch& sn, double t_end, bool keep) {
  Scenario s = slung::test::scenario(R"({
    "n_uav": 1, "plant": {"ground": {"enabled": false}, "load": {"model": "dynamic", "mass": 0.2, "cable_length": 1.0}},
    "obstacles": [],
    "reference": {"kind": "min_jerk", "start": [0, 0, 50], "goal": [0, 0, 50], "duration": 1}
  })");
  s.plant.load.cable_stiffness = sn.k;
  s.plant.load.cable_damping = sn.c;
  s.integration.t_end = t_end;
  s.integration.dt_out = t_end / 2000;
  s.integration.abs_tol = s.integration.rel_tol = 1e-9;
  slung::ClosedLoop cl(s);
  slung::State x = cl.initial_state();
  auto xv = slung::view(cl.layout(), x);
  const double gap = 1e-6;
  xv.load_position() = Vec3(xv.uav_position(0)) - Vec3(0, 0, 1.0 - gap);
  xv.load_velocity() = Vec3(0, 0, -sn.v0);
  slung::RunOptions opt;
  opt.initial_state = x;
  opt.keep_trajectory = keep;
  return {slung::simulate(s, opt), gap / sn.v0};
}

Snatch snatch(double k, double zeta_mu, double v0) {
  Snatch sn{k, 0.0, v0, 0.429, 0.2};
  sn.c = 2.0 * zeta_mu * std::sqrt(k * sn.mu());
  return sn;
}

// The peak tension within 1% of the closed form, at its time, for a light
// damping (the peak inside the first half-cycle, found on the dense output)
// and a heavy one (the peak is the jump c v0 as the cable goes taut).
TEST(Snatch, PeakTensionMatchesTheDampedOscillator) {
  for (double zeta : {0.1, 0.7}) {
    for (double k : {2e4, 2e5}) {
      const Snatch sn = snatch(k, zeta, 5.0);
      const SnatchRun run = snatch_run(sn, 4.0 * kPi / sn.omega_d(), false);
      ASSERT_EQ(run.r.status, RunStatus::ok) << run.r.message;
      const double want = sn.peak_tension(), got = metric(run.r, 1, "tension_max");
      std::printf("zeta %.1f k %.0e: T_max %.6g N (closed form %.6g N) at %.4g ms (%.4g ms)\n", zeta, k, got, want,
                  1e3 * metric(run.r, 1, "tension_max_time"), 1e3 * (run.t_contact + sn.peak_time()));
      EXPECT_NEAR(got, want, 0.01 * want) << "zeta " << zeta << " k " << k;
      EXPECT_NEAR(metric(run.r, 1, "tension_max_time"), run.t_contact + sn.peak_time(), 0.02 / sn.omega_d() + 1e-6);
      if (zeta > 0.5) {
        EXPECT_NEAR(got, sn.c * sn.v0, 0.01 * sn.c * sn.v0);  // the jump
      } else {
        EXPECT_GT(want, 1.2 * sn.c * sn.v0);  // an interior peak, well above the jump
      }
    }
  }
}

// The momentum exchange: as the cable stiffens at a fixed damping ratio, the
// UAV's velocity jump over the snatch tends to that of a rigid cable with
// restitution e' (the tension-only cable's, released when it would push): the
// error falls with every tenfold stiffness and is below 0.5% at the stiffest.
TEST(Snatch, VelocityJumpTendsToTheRigidCableExchange) {
  double previous = 1e300;
  for (double k : {2e4, 2e5, 2e6}) {
    const Snatch sn = snatch(k, 0.1, 5.0);
    const double t_end = 1.5 * sn.release_time();
    const SnatchRun run = snatch_run(sn, t_end, false);
    ASSERT_EQ(run.r.status, RunStatus::ok) << run.r.message;
    const double jump = -run.r.final_state[3 + 2];  // v_z of the UAV, from rest: the jump (downward)
    const double want = sn.uav_velocity_jump();
    const double err = std::abs(jump - want) / want;
    std::printf("k %.0e: UAV velocity jump %.6g m/s, rigid cable (e' = %.4f, e = %.4f) %.6g m/s, error %.3g\n", k, jump,
                sn.restitution(), std::exp(-sn.zeta() * kPi / std::sqrt(1 - sn.zeta() * sn.zeta())), want, err);
    EXPECT_LT(err, previous);
    previous = err;
  }
  EXPECT_LT(previous, 5e-3);
}

// ------------------------------------------------------ collisions, thinning

// A UAV that grazes an obstacle and clears it again within one 10 ms sample
// interval (no sample inside) collides, at the located time between samples.
TEST(Collision, BetweenTwoSamplesIsFoundAndLocated) {
  auto make = [](double radius, bool stop) {
    Scenario s = slung::test::scenario(R"({
      "n_uav": 1, "plant": {"load": {"model": "dynamic", "mass": 0.2, "cable_length": 1.0}},
      "reference": {"kind": "min_jerk", "start": [0, 0, 10], "goal": [20, 0, 10], "duration": 4},
      "control": {"apf": {"K_e": 0, "K_vir": 0}},
      "integration": {"t_end": 3}
    })");
    s.obstacles = {slung::Obstacle{Vec3(10, 1.0, 10), radius}};
    s.metrics.stop_on_collision = stop;
    return s;
  };
  // The closest approach of the UAV (the APF is off: the obstacle does not change the flight).
  const RunResult free_run = slung::simulate(make(0.0, false));
  ASSERT_EQ(free_run.status, RunStatus::ok) << free_run.message;
  const double closest = metric(free_run, 1, "clearance_min_uav") + 0.0;  // radius 0: |p − c| − uav_radius
  const double depth = 1e-4;
  slung::RunOptions keep;
  keep.keep_trajectory = true;
  const Scenario grazing = make(closest + depth, true);
  // No 10 ms sample lies inside the obstacle's margin: a sample-based check misses it.
  const RunResult sampled = slung::simulate(make(closest + depth, false), keep);
  const auto& p = series(sampled, "p_uav").data;
  for (std::size_t k = 0; k < sampled.trajectory.t.size(); ++k)
    ASSERT_GE((Vec3(p[3 * k], p[3 * k + 1], p[3 * k + 2]) - Vec3(10, 1.0, 10)).norm() - (closest + depth) - 0.25, 0.0)
        << "sample " << k << " is inside: the test needs the dip between samples";
  EXPECT_EQ(metric(sampled, 1, "collided"), 1.0);  // flagged though the run goes on
  const RunResult r = slung::simulate(grazing);
  ASSERT_EQ(r.status, RunStatus::collided) << r.message;
  const double t_c = metric(r, 1, "collision_time");
  EXPECT_DOUBLE_EQ(r.t_fail, t_c);
  EXPECT_DOUBLE_EQ(metric(sampled, 1, "collision_time"), t_c);
  const double k_before = std::floor(t_c / 0.01);
  EXPECT_GT(t_c - 0.01 * k_before, 1e-6) << "located between samples, not at one";
  EXPECT_NEAR(metric(r, 1, "clearance_min_uav"), 0.0, 1e-7);  // the run ends where the margin reaches 0
}

// A thinned trajectory (every 10th sample) of a failed run ends at its failure time.
TEST(Collision, ThinnedTrajectoryEndsAtTheFailure) {
  Scenario s = slung::test::scenario("{}");
  s.obstacles.push_back(slung::Obstacle{Vec3(7.5, 7.5, 7.5), 0.3});  // on the leader's path
  slung::RunOptions opt;
  opt.keep_trajectory = true;
  opt.trajectory_every = 10;
  const RunResult r = slung::simulate(s, opt);
  ASSERT_EQ(r.status, RunStatus::collided) << r.message;
  ASSERT_FALSE(r.trajectory.t.empty());
  EXPECT_DOUBLE_EQ(r.trajectory.t.back(), r.t_fail);
  EXPECT_NEAR(r.trajectory.t[r.trajectory.t.size() - 2], 0.1 * std::floor(r.t_fail / 0.1), 1e-9);  // every 10th before it
  const auto& p = series(r, "p_uav").data;
  EXPECT_DOUBLE_EQ(p[p.size() - 6], r.final_state[0]);  // the failure's state
}

}  // namespace
