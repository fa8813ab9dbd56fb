// The paper's scenario (MODEL.md §10) closed loop, integrated with odeint rk4:
// the qualitative results an implementation of MODEL.md must reproduce.
#include "test_dynamics_common.hpp"

#include <boost/numeric/odeint.hpp>
#include <nlohmann/json.hpp>
#include <gtest/gtest.h>

#include <cmath>

namespace slung {
namespace {

namespace odeint = boost::numeric::odeint;

struct PaperRun {
  double d_min = 1e9, d_max = 0, d_settled = 0, beta_settled = 0, lift_off = -1, t_max = 0,
         track_settled = 0, track_max = 0;
  int settled_samples = 0;
  std::vector<Vec3> leader;  // p_1 at every 10 ms
};

PaperRun run_paper(const Scenario& s) {
  ClosedLoop cl(s);
  State x = cl.initial_state();
  Diagnostics d = cl.make_diagnostics();
  odeint::runge_kutta4<State> stepper;
  const double dt = 1e-3;
  PaperRun r;
  const int steps = static_cast<int>(std::lround(s.integration.t_end / dt));
  for (int k = 0; k <= steps; ++k) {
    const double t = k * dt;
    if (k % 10 == 0) {
      cl.evaluate(x, t, nullptr, d);
      const auto xv = view(cl.layout(), x);
      const Vec3 p1 = xv.uav_position(0), p2 = xv.uav_position(1), pl = xv.load_position();
      const double dist = (p2 - p1).norm();
      r.d_min = std::min(r.d_min, dist);
      r.d_max = std::max(r.d_max, dist);
      r.t_max = std::max(r.t_max, std::max(d.tension[0], d.tension[1]));
      r.track_max = std::max(r.track_max, (p1 - d.ref.p).norm());
      r.leader.push_back(p1);
      if (r.lift_off < 0 && pl[2] >= 0 && (d.tension[0] > 0 || d.tension[1] > 0) && t > 0.1)
        r.lift_off = t;
      if (t >= 30.0) {
        r.d_settled += dist;
        r.beta_settled += std::acos(-(pl - p1).normalized()[2]);
        r.track_settled = std::max(r.track_settled, (p1 - d.ref.p).norm());
        ++r.settled_samples;
      }
    }
    if (k < steps) stepper.do_step(std::ref(cl), x, t, dt);
  }
  r.d_settled /= r.settled_samples;
  r.beta_settled /= r.settled_samples;
  return r;
}

TEST(PaperScenario, FormationHoldsAndCablesSettleNear30Degrees) {
  Scenario s;
  test::resolve(s);
  const PaperRun r = run_paper(s);
  std::printf("[ paper    ] distance %.3f..%.3f settled %.3f m, beta %.2f deg, lift-off %.2f s, "
              "T_max %.2f N, tracking %.4f m\n",
              r.d_min, r.d_max, r.d_settled, r.beta_settled * 180 / M_PI, r.lift_off, r.t_max,
              r.track_settled);
  // MODEL.md §10: 0.92–1.01 m, settled 0.99 m, 29.7°, lift-off ≈ 2.9 s, snatch ≈ 9.5 N, ≈ 0.01 m.
  EXPECT_GT(r.d_min, 0.85);
  EXPECT_LT(r.d_max, 1.05);
  EXPECT_NEAR(r.d_settled, 0.99, 0.02);
  EXPECT_NEAR(r.beta_settled * 180 / M_PI, 29.7, 1.0);
  EXPECT_NEAR(r.lift_off, 2.9, 0.5);
  EXPECT_GT(r.t_max, 3.0);
  EXPECT_LT(r.track_settled, 0.05);
}

}  // namespace
}  // namespace slung

namespace slung {
namespace {

TEST(PaperScenario, ScenarioFromJsonResolvesLikeTheTestHelper) {
  // The tests build scenarios in C++; scenario_from_json({}) must resolve the
  // same values (MODEL.md §1.2, §3), so the tests exercise what runs use.
  const Scenario j = scenario_from_json(nlohmann::json::object());
  Scenario c;
  test::resolve(c);
  EXPECT_EQ(j.plant.load.cable_length, c.plant.load.cable_length);
  EXPECT_DOUBLE_EQ(j.plant.load.cable_stiffness, c.plant.load.cable_stiffness);
  EXPECT_DOUBLE_EQ(j.plant.load.cable_damping, c.plant.load.cable_damping);
  EXPECT_EQ(j.graph.adjacency, c.graph.adjacency);
  EXPECT_EQ(j.graph.pinning, c.graph.pinning);
  EXPECT_EQ(j.formation.offsets, c.formation.offsets);
  ClosedLoop a(j), b(c);
  const State x = a.initial_state();
  EXPECT_EQ(x, b.initial_state());
  State da(x.size()), db(x.size());
  a(x, da, 0.5);
  b(x, db, 0.5);
  EXPECT_EQ(da, db);
}

TEST(PaperScenario, ObstacleFigures10To14) {
  Scenario s;
  test::resolve(s);
  s.obstacles.push_back(Obstacle{});  // the paper's point at (8.2, 7.4, 9)
  s.integration.t_end = 40.0;
  const PaperRun r = run_paper(s);
  std::printf("[ obstacle ] distance %.3f..%.3f settled %.3f m, beta %.2f deg, tracking %.4f m\n",
              r.d_min, r.d_max, r.d_settled, r.beta_settled * 180 / M_PI, r.track_settled);
  Scenario free;
  test::resolve(free);
  const PaperRun f = run_paper(free);
  double swerve = 0.0;
  for (std::size_t k = 0; k < r.leader.size(); ++k)
    swerve = std::max(swerve, (r.leader[k] - f.leader[k]).norm());
  std::printf("[ obstacle ] leader swerve %.4f m\n", swerve);
  EXPECT_GT(swerve, 0.01);  // the leader deviates slightly around the obstacle
  EXPECT_LT(swerve, 0.5);
  EXPECT_GT(r.d_min, 0.85);  // the formation keeps its distance
  EXPECT_LT(r.d_max, 1.1);
  EXPECT_NEAR(r.beta_settled * 180 / M_PI, 29.7, 1.0);  // angles recover after avoidance
}

}  // namespace
}  // namespace slung

namespace slung {
namespace {

TEST(PaperScenario, QuasiStaticLoadModelFlies) {
  Scenario s;
  test::resolve(s);
  s.plant.load.model = LoadModel::quasi_static;
  ClosedLoop cl(s);
  State x = cl.initial_state();
  Diagnostics d = cl.make_diagnostics();
  boost::numeric::odeint::runge_kutta4<State> stepper;
  double lift = -1.0, d_min = 1e9;
  for (int k = 0; k < 40000; ++k) {
    const double t = k * 1e-3;
    if (k % 10 == 0) {
      cl.evaluate(x, t, nullptr, d);
      if (lift < 0 && !d.load_on_ground) lift = t;
      const auto xv = view(cl.layout(), x);
      d_min = std::min(d_min, (xv.uav_position(1) - xv.uav_position(0)).norm());
      ASSERT_FALSE(d.cable_overstretched) << t;
    }
    stepper.do_step(std::ref(cl), x, t, 1e-3);
  }
  cl.evaluate(x, 40.0, nullptr, d);
  const auto xv = view(cl.layout(), x);
  std::printf("[ quasi    ] lift-off %.2f s, min distance %.3f m, final tension %.3f %.3f N\n", lift,
              d_min, d.tension[0], d.tension[1]);
  EXPECT_GT(lift, 1.0);  // lifted once the UAVs climbed ~0.87 m
  EXPECT_LT(lift, 6.0);
  EXPECT_GT(d_min, 0.85);
  EXPECT_LT((xv.uav_position(0) - Vec3(15, 15, 15)).norm(), 0.05);
  EXPECT_NEAR(d.tension[0] + d.tension[1], 2 * 0.2 * kGravity * 0.5 / std::sin(M_PI / 3), 0.05);
}

}  // namespace
}  // namespace slung
