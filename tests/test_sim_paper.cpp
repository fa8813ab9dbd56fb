// The paper's scenarios (MODEL.md §10) reproduce its qualitative results.
#include "test_sim_common.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace {

using slung::RunResult;
using slung::test::metric;
using slung::test::series;

constexpr double kDeg = 180.0 / 3.14159265358979323846;

RunResult run_paper(bool obstacle) {
  const slung::Scenario s =
      slung::test::scenario(obstacle ? R"({"obstacles": [{"center": [8.2, 7.4, 9.0], "radius": 0.0}]})" : "{}");
  slung::RunOptions opt;
  opt.keep_trajectory = true;
  RunResult r = slung::simulate(s, opt);
  EXPECT_EQ(r.status, slung::RunStatus::ok) << r.message;
  EXPECT_TRUE(r.message.empty()) << r.message;  // the reference stops at 20 s < 30 s
  return r;
}

struct Paper : ::testing::Test {
  static void SetUpTestSuite() {
    free_ = new RunResult(run_paper(false));
    obst_ = new RunResult(run_paper(true));
  }
  static void TearDownTestSuite() {
    delete free_;
    delete obst_;
  }
  static RunResult* free_;
  static RunResult* obst_;
};
RunResult* Paper::free_ = nullptr;
RunResult* Paper::obst_ = nullptr;

void print_key(const char* name, const RunResult& r) {
  auto m = [&](const char* k) { return metric(r, 2, k); };
  std::printf(
      "%s: lift-off %.2f s, max tension %.2f N, distance [%.3f, %.3f] m (RMS dev %.3f, settled %.3f), settled beta %.2f / %.2f deg,\n"
      "  settled tracking max %.4f m (final %.4f), settled swing max %.3f deg, max swing after lift-off %.1f deg,\n"
      "  min UAV clearance %.3f m, max APF %.3f m/s^2, effort %.1f, RHS evals %.0f, wall %.1f ms\n",
      name, m("liftoff_time"), m("tension_max"), m("distance_min_12"), m("distance_max_12"), m("distance_rms_dev_12"),
      m("distance_settled_mean_12"), m("beta_settled_mean_uav1") * kDeg, m("beta_settled_mean_uav2") * kDeg, m("tracking_settled_max"),
      m("tracking_final"), m("swing_max_settled") * kDeg, m("swing_max_lifted") * kDeg, m("clearance_min_uav"),
      m("apf_accel_max"), m("effort"), m("rhs_evaluations"), m("wall_seconds") * 1e3);
}

// Inter-agent distance over the samples from lift-off on.
std::pair<double, double> distance_after_liftoff(const RunResult& r) {
  const double t_lift = metric(r, 2, "liftoff_time");
  const auto& p = series(r, "p_uav").data;  // (T, 2, 3)
  double lo = 1e9, hi = -1e9;
  for (std::size_t k = 0; k < r.trajectory.t.size(); ++k) {
    if (r.trajectory.t[k] < t_lift) continue;
    const double* a = &p[6 * k];
    const double d = std::sqrt((a[3] - a[0]) * (a[3] - a[0]) + (a[4] - a[1]) * (a[4] - a[1]) + (a[5] - a[2]) * (a[5] - a[2]));
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  return {lo, hi};
}

TEST_F(Paper, KeyFigures) {
  print_key("paper (Figs. 5-9)", *free_);
  print_key("paper + obstacle (Figs. 10-14)", *obst_);
}

TEST_F(Paper, FormationHoldsAfterLiftOff) {
  for (const RunResult* r : {free_, obst_}) {
    const double t_lift = metric(*r, 2, "liftoff_time");
    EXPECT_GT(t_lift, 1.0);  // the load starts on the ground
    EXPECT_LT(t_lift, 6.0);
    const auto [lo, hi] = distance_after_liftoff(*r);
    std::printf("distance after lift-off: [%.3f, %.3f] m\n", lo, hi);
    EXPECT_GE(lo, 0.8);
    EXPECT_LE(hi, 1.2);
    EXPECT_EQ(metric(*r, 2, "collided"), 0.0);
    EXPECT_LT(metric(*r, 2, "distance_rms_dev_12"), 0.05);
    EXPECT_NEAR(metric(*r, 2, "distance_settled_mean_12"), 1.0, 0.03);  // MODEL.md §10: 0.99 m
  }
}

// The dragged load hops before it leaves the ground: MODEL.md §8's lift-off is
// the first hop; ground_last_time is when it leaves for good.
TEST_F(Paper, LoadLeavesTheGroundForGoodAfterTheLastContact) {
  const RunResult& r = *free_;
  const double t_lift = metric(r, 2, "liftoff_time"), t_last = metric(r, 2, "ground_last_time");
  std::printf("lift-off %.2f s, last ground contact %.2f s\n", t_lift, t_last);
  EXPECT_GE(t_last, t_lift - 0.011);  // touches until about the first hop at least
  EXPECT_LT(t_last, 6.0);
  const auto& on_ground = series(r, "load_on_ground").data;
  const auto& p_load = series(r, "p_load").data;
  bool touched_after_lift = false;
  for (std::size_t k = 0; k < r.trajectory.t.size(); ++k) {
    const double t = r.trajectory.t[k];
    if (t > t_last + 1e-9) {
      EXPECT_EQ(on_ground[k], 0.0) << "t = " << t;
      EXPECT_GE(p_load[3 * k + 2], 0.0) << "t = " << t;
    }
    if (t == t_last) {
      EXPECT_NE(on_ground[k], 0.0);
    }
    if (t > t_lift && t <= t_last && on_ground[k] != 0.0) touched_after_lift = true;
  }
  if (t_last > t_lift) {
    EXPECT_TRUE(touched_after_lift);
  }
}

TEST_F(Paper, CableAnglesSettleNearThirtyDegrees) {
  for (const RunResult* r : {free_, obst_})
    for (const char* k : {"beta_settled_mean_uav1", "beta_settled_mean_uav2"}) {
      EXPECT_NEAR(metric(*r, 2, k) * kDeg, 30.0, 5.0) << k;
      EXPECT_LT(metric(*r, 2, "alpha_settled_mean") * kDeg, 2.0);  // the load hangs in the UAVs' vertical plane
      EXPECT_LT(metric(*r, 2, "swing_max_settled") * kDeg, 2.0);   // and the swing has died out
    }
}

TEST_F(Paper, SmallSettledTrackingError) {
  for (const RunResult* r : {free_, obst_}) {
    EXPECT_LT(metric(*r, 2, "tracking_settled_max"), 0.03);
    EXPECT_LT(metric(*r, 2, "consensus_settled_max"), 0.03);
    EXPECT_LT(metric(*r, 2, "tracking_max"), 0.5);
  }
}

TEST_F(Paper, ObstacleIsAvoidedWithPositiveClearance) {
  EXPECT_GT(metric(*obst_, 2, "clearance_min_uav1"), 0.0);
  EXPECT_GT(metric(*obst_, 2, "clearance_min_uav2"), 0.0);
  EXPECT_GT(metric(*obst_, 2, "clearance_min_load"), 0.0);
  EXPECT_GT(metric(*obst_, 2, "clearance_min_cable"), 0.0);
  EXPECT_GT(metric(*obst_, 2, "apf_accel_max"), 0.1);  // the field acted
  EXPECT_EQ(metric(*free_, 2, "apf_accel_max"), 0.0);
  EXPECT_TRUE(std::isnan(metric(*free_, 2, "clearance_min_uav")));
}

TEST_F(Paper, LeaderSwervesAroundTheObstacleAndReturns) {
  const auto& a = series(*free_, "p_uav").data;
  const auto& b = series(*obst_, "p_uav").data;
  const auto& t = obst_->trajectory.t;
  ASSERT_EQ(a.size(), b.size());
  double dev_max = 0, t_max = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double d = std::sqrt(std::pow(b[6 * k] - a[6 * k], 2) + std::pow(b[6 * k + 1] - a[6 * k + 1], 2) +
                               std::pow(b[6 * k + 2] - a[6 * k + 2], 2));
    if (d > dev_max) dev_max = d, t_max = t[k];
  }
  const std::size_t last = t.size() - 1;
  const double dev_end = std::sqrt(std::pow(b[6 * last] - a[6 * last], 2) + std::pow(b[6 * last + 1] - a[6 * last + 1], 2) +
                                   std::pow(b[6 * last + 2] - a[6 * last + 2], 2));
  std::printf("leader deviation due to the obstacle: max %.3f m at t = %.2f s, at the end %.2e m\n", dev_max, t_max, dev_end);
  EXPECT_GT(dev_max, 0.01);  // it swerves (a few cm: the paper's obstacle is 1.13 m off the path)
  EXPECT_LT(dev_max, 0.5);   // ... without leaving the formation's corridor
  EXPECT_GT(t_max, 5.0);
  EXPECT_LT(t_max, 20.0);    // while passing the obstacle
  EXPECT_LT(dev_end, 0.1 * dev_max);  // and returns
  // The load angles recover after the avoidance.
  EXPECT_LT(metric(*obst_, 2, "swing_max_settled") * kDeg, 2.0);
}

TEST_F(Paper, TrajectoryHasTheContractSeries) {
  const RunResult& r = *obst_;
  const std::size_t T = r.trajectory.t.size();
  EXPECT_EQ(T, 4001u);
  EXPECT_DOUBLE_EQ(r.trajectory.t.back(), 40.0);
  auto check = [&](const char* name, std::vector<std::size_t> shape, const char* unit) {
    const auto& s = series(r, name);
    EXPECT_EQ(s.inner_shape, shape) << name;
    std::size_t inner = 1;
    for (auto k : shape) inner *= k;
    EXPECT_EQ(s.data.size(), T * inner) << name;
    EXPECT_EQ(s.unit, unit) << name;
  };
  check("p_uav", {2, 3}, "m");
  check("v_uav", {2, 3}, "m/s");
  check("euler", {2, 3}, "rad");
  check("euler_cmd", {2, 3}, "rad");
  check("euler_des", {2, 3}, "rad");
  check("p_load", {3}, "m");
  check("v_load", {3}, "m/s");
  check("tension", {2}, "N");
  check("p_ref", {3}, "m");
  check("u_cmd", {2, 3}, "m/s^2");
  // The last sample agrees with the final state and the final metrics.
  const auto& p = series(r, "p_uav").data;
  EXPECT_DOUBLE_EQ(p[6 * (T - 1)], r.final_state[0]);
  const auto& pr = series(r, "p_ref").data;
  EXPECT_NEAR(pr[3 * (T - 1)], 15.0, 1e-12);
}

TEST_F(Paper, UubRowIsFilledAndMeasured) {
  const RunResult& r = *free_;
  using slung::test::uub;
  EXPECT_EQ(uub(r, "Ds_Z_measured"), 1.0);
  EXPECT_EQ(uub(r, "H_Z_measured"), 1.0);
  EXPECT_EQ(uub(r, "M_Z_measured"), 1.0);
  // Ds_Z: the lift-off snatch (≈ 26 m/s², MODEL.md §9) = max tension / m_q.
  EXPECT_NEAR(uub(r, "Ds_Z"), metric(r, 2, "tension_max") / 0.429, 1e-9);
  EXPECT_NEAR(uub(r, "Ds_Z"), 26.0, 3.0);
  // H_Z: min-jerk max acceleration 10/√3 |Δ|/T² with |Δ| = 15√3, T = 20 s, exactly (closed form).
  EXPECT_NEAR(uub(r, "H_Z"), 10.0 / std::sqrt(3.0) * 15.0 * std::sqrt(3.0) / 400.0, 1e-12);
  EXPECT_EQ(uub(r, "conditions_hold"), 0.0);  // default gains do not satisfy §9
  EXPECT_NEAR(uub(r, "phi_settled_max"), metric(r, 2, "consensus_settled_max"), 1e-15);
  EXPECT_GT(uub(r, "e1_settled_max"), 0.0);
}

}  // namespace

namespace {

// MODEL.md §4.1: gains that satisfy §9 (k = 12, ρ = 1, δ = 3) make the NN
// nearly inert: the formation shrinks to ≈ 0.92 m (β ≈ 27°), and the
// measured errors sit far inside the bound.
TEST(PaperUubGains, ConditionsHoldAndFormationShrinks) {
  const slung::Scenario s = slung::test::scenario(R"({"control": {"nngdac": {"k": 12, "rho": 1, "delta": 3}}})");
  const RunResult r = slung::simulate(s);
  ASSERT_EQ(r.status, slung::RunStatus::ok) << r.message;
  using slung::test::uub;
  EXPECT_EQ(uub(r, "conditions_hold"), 1.0);
  EXPECT_NEAR(uub(r, "lambda_min_C"), 0.196, 1e-3);
  const double beta = metric(r, 2, "beta_settled_mean_uav1") * kDeg;
  const double dist = metric(r, 2, "distance_settled_mean_12");
  std::printf("k=12 rho=1 delta=3: settled distance %.3f m, beta %.2f deg, B_s %.1f, B_37 %.1f, |e1| %.3f, |phi| %.3f (ratio %.2e)\n",
              dist, beta, uub(r, "B_s"), uub(r, "B_37"), uub(r, "e1_settled_max"), uub(r, "phi_settled_max"),
              uub(r, "ratio_phi_bound"));
  EXPECT_NEAR(dist, 0.92, 0.02);
  EXPECT_NEAR(beta, 27.0, 1.0);
  // Geometry: two 1 m cables at β from the vertical span 2 sin β.
  EXPECT_NEAR(dist, 2 * std::sin(beta / kDeg), 0.01);
  EXPECT_LT(uub(r, "ratio_e1_B_s"), 1.0);
  EXPECT_LT(uub(r, "ratio_phi_bound"), 1.0);
}

}  // namespace
