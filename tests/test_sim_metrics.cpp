// Metric accumulators (MODEL.md §8) on synthetic samples with hand-computed
// answers, the geometry helpers against brute force, the column catalogue.
#include "test_sim_common.hpp"

#include <slung/sim/metrics.hpp>

#include <gtest/gtest.h>

#include <array>

#include <cmath>
#include <map>
#include <random>
#include <set>

namespace {

using slung::Vec3;
constexpr double kPi = 3.14159265358979323846;

TEST(SimMetrics, PointSegmentDistanceMatchesBruteForce) {
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3 p(u(gen), u(gen), u(gen)), a(u(gen), u(gen), u(gen)), b(u(gen), u(gen), u(gen));
    double best = 1e9;
    for (int k = 0; k <= 20000; ++k) best = std::min(best, (p - (a + (b - a) * (k / 20000.0))).norm());
    const double d = slung::point_segment_distance(p, a, b);
    EXPECT_LE(d, best + 1e-12);
    EXPECT_NEAR(d, best, 1e-3 * (b - a).norm() + 1e-12);
  }
  EXPECT_DOUBLE_EQ(slung::point_segment_distance(Vec3(1, 1, 1), Vec3(0, 0, 0), Vec3(0, 0, 0)), std::sqrt(3.0));
}

TEST(SimMetrics, Angles) {
  EXPECT_NEAR(slung::swing_angle(Vec3(0, 0, -1)), 0.0, 1e-15);
  EXPECT_NEAR(slung::swing_angle(Vec3(1, 0, -1)), kPi / 4, 1e-15);
  EXPECT_NEAR(slung::swing_angle(Vec3(0, 1, 0)), kPi / 2, 1e-15);
  EXPECT_EQ(slung::swing_angle(Vec3::Zero()), 0.0);  // undefined → 0
  const Vec3 p1(0, 0, 0), p2(1, 0, 0);
  EXPECT_NEAR(slung::out_of_plane_angle(p1, p2, Vec3(0.5, 0, -1)), 0.0, 1e-12);
  EXPECT_NEAR(slung::out_of_plane_angle(p1, p2, Vec3(0.5, -1, -1)), kPi / 4, 1e-12);
  EXPECT_NEAR(slung::out_of_plane_angle(p1, p2, Vec3(0.5, 1, -1)), kPi / 4, 1e-12);  // in [0, 90°]
  EXPECT_NEAR(slung::out_of_plane_angle(p1, p2, Vec3(0.5, -1, 0)), kPi / 2, 1e-12);
  EXPECT_EQ(slung::out_of_plane_angle(p1, Vec3(0, 0, 1), Vec3(0.5, 0, -1)), 0.0);  // stacked UAVs
  EXPECT_NEAR(slung::cable_angle(Vec3(0, 0, 2), Vec3(0.5, 0, 1.2)), std::atan(0.5 / 0.8), 1e-14);
}

// Two UAVs' diagnostics: reference at (0,0,2), u = (1,0,0), u1 = 5 N, load at (0.5, 0, 1.2).
slung::Diagnostics synthetic_diagnostics() {
  slung::Diagnostics d;
  d.ref.p = Vec3(0, 0, 2);
  d.u_cmd.assign(2, Vec3(1, 0, 0));
  d.a_obs.assign(2, Vec3::Zero());
  d.euler_des.assign(2, Vec3::Zero());
  d.u_applied.assign(2, Eigen::Vector4d(5, 0, 0, 0));
  d.rotor_w.assign(2, Eigen::Vector4d::Zero());
  d.rotor_saturated.assign(2, false);
  d.clamp_excess.assign(2, -1.0);
  d.tension.assign(2, 0.0);
  d.cable_force.assign(2, Vec3::Zero());
  d.e1.assign(2, Vec3::Zero());
  d.e2.assign(2, Vec3::Zero());
  d.r.assign(2, Vec3::Zero());
  d.p_load = Vec3(0.5, 0, 1.2);
  return d;
}

TEST(SimMetrics, AccumulatorOnSyntheticSamples) {
  // Reference fixed at (0,0,2); UAV 1 on its slot; UAV 2 drifts along x by
  // 0.1 m per sample; load fixed at (0.5, 0, 1.2); 11 samples, dt_out 0.1.
  slung::Scenario s = slung::test::scenario(R"({
    "obstacles": [{"center": [0, 3, 2], "radius": 0.5}],
    "integration": {"t_end": 1.0, "dt_out": 0.1}
  })");
  const slung::StateLayout layout(2, 26, true);
  slung::State x(layout.size(), 0.0);
  slung::Diagnostics d = synthetic_diagnostics();

  slung::MetricAccumulator acc(s, layout);
  auto xv = slung::view(layout, x);
  for (int k = 0; k <= 10; ++k) {
    const double t = 0.1 * k;
    xv.uav_position(0) = Vec3(0, 0, 2);
    xv.uav_position(1) = Vec3(1 + 0.1 * k, 0, 2);
    d.tension = {k % 2 == 0 ? 1.0 : 0.0, 2.0};
    d.cable_force = {Vec3(0, 0, -d.tension[0]), Vec3(0, 0, -2.0)};
    d.rotor_saturated = {k <= 2, false};
    d.clamp_excess = {k <= 2 ? 1.0 : -1.0, -1.0};  // UAV 1 leaves the clamp halfway from 0.2 to 0.3 s
    const auto ev = acc.observe(t, x, d);
    EXPECT_FALSE(ev.collision);
  }
  const auto v = acc.values(slung::RunCost{});
  const auto& cols = slung::metric_columns(2);
  ASSERT_EQ(v.size(), cols.size());
  auto m = [&](const char* name) {
    for (std::size_t i = 0; i < cols.size(); ++i)
      if (cols[i].name == name) return v[i];
    ADD_FAILURE() << name;
    return 0.0;
  };
  const double rms2 = std::sqrt(0.35);  // sqrt(Σ (0.1k)² / 11)
  EXPECT_DOUBLE_EQ(m("samples"), 11);
  EXPECT_NEAR(m("t_last"), 1.0, 1e-12);
  EXPECT_NEAR(m("tracking_rms_uav1"), 0.0, 1e-15);
  EXPECT_NEAR(m("tracking_rms_uav2"), rms2, 1e-12);
  EXPECT_NEAR(m("tracking_rms"), rms2, 1e-12);
  EXPECT_NEAR(m("tracking_max_uav2"), 1.0, 1e-12);
  EXPECT_NEAR(m("tracking_settled_max_uav2"), 1.0, 1e-12);
  EXPECT_NEAR(m("tracking_final"), 1.0, 1e-12);
  EXPECT_NEAR(m("consensus_rms"), rms2, 1e-12);
  EXPECT_NEAR(m("distance_min_12"), 1.0, 1e-12);
  EXPECT_NEAR(m("distance_max_12"), 2.0, 1e-12);
  EXPECT_NEAR(m("distance_rms_dev_12"), rms2, 1e-12);
  EXPECT_NEAR(m("distance_settled_mean_12"), 1.9, 1e-12);  // samples 8, 9, 10
  EXPECT_NEAR(m("effort"), 2.0, 1e-12);  // Σ|u|² = 2 for 1 s
  EXPECT_NEAR(m("saturation_fraction_uav1"), 0.25, 1e-15);  // clamped until 0.25 s of 1 s
  EXPECT_DOUBLE_EQ(m("liftoff_time"), 0.0);
  EXPECT_DOUBLE_EQ(m("slack_events"), 5.0);  // cable 1 slackens at k = 1, 3, 5, 7, 9
  EXPECT_DOUBLE_EQ(m("tension_max_uav1"), 1.0);
  EXPECT_DOUBLE_EQ(m("tension_max"), 2.0);
  EXPECT_NEAR(m("beta_settled_mean_uav1"), std::atan(0.5 / 0.8), 1e-12);
  EXPECT_NEAR(m("alpha_settled_mean"), 0.0, 1e-12);
  EXPECT_NEAR(m("swing_max"), std::atan(0.5 / 0.8), 1e-12);  // k = 10: mean UAV at x = 1
  EXPECT_NEAR(m("clearance_min_uav1"), 3 - 0.5 - 0.25, 1e-12);
  EXPECT_NEAR(m("clearance_min_uav2"), std::sqrt(10.0) - 0.75, 1e-12);
  EXPECT_NEAR(m("clearance_min_load"), std::sqrt(9.89) - 0.5 - 0.1, 1e-12);
  EXPECT_NEAR(m("clearance_min_cable"), 2.5, 1e-12);
  EXPECT_DOUBLE_EQ(m("collided"), 0.0);
  EXPECT_TRUE(std::isnan(m("collision_time")));
  EXPECT_NEAR(acc.max_cable_accel(), 2.0 / 0.429, 1e-12);
  EXPECT_DOUBLE_EQ(m("reference_moving_settled"), 0.0);
}

// tilt_max is acos of the least cos φ cos θ over UAVs and samples, exactly,
// whichever samples the accumulator's bound lets it skip: tilts that rise,
// fall, tie the maximum on the other axis and change sign; angles beyond √2
// rad, where the bound 1 − x²/2 turns negative (both negative: a positive
// product that must not rule the sample out).
TEST(SimMetrics, TiltMaxIsTheLeastCosineProductExactly) {
  const slung::Scenario s = slung::test::scenario(R"({"integration": {"t_end": 1.0, "dt_out": 0.1}})");
  const slung::StateLayout layout(2, 26, true);
  const slung::Diagnostics d = synthetic_diagnostics();
  using Sample = std::array<double, 4>;  // φ1 θ1 φ2 θ2
  auto check = [&](const std::vector<Sample>& samples) {
    slung::State x(layout.size(), 0.0);
    auto xv = slung::view(layout, x);
    xv.uav_position(0) = Vec3(0, 0, 2);
    xv.uav_position(1) = Vec3(1, 0, 2);
    slung::MetricAccumulator acc(s, layout);
    double least = 1.0;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const Sample& a = samples[k];
      xv.euler(0) = Vec3(a[0], a[1], 0.0);
      xv.euler(1) = Vec3(a[2], a[3], 0.0);
      acc.observe(0.1 * static_cast<double>(k), x, d);
      least = std::min({least, std::cos(a[0]) * std::cos(a[1]), std::cos(a[2]) * std::cos(a[3])});
    }
    const auto v = acc.values(slung::RunCost{});
    const auto& cols = slung::metric_columns(2);
    for (std::size_t i = 0; i < cols.size(); ++i) {
      if (cols[i].name == "tilt_max") {
        EXPECT_EQ(v[i], std::acos(least));
      }
    }
  };
  check({{0.0, 0.0, 0.0, 0.0}, {0.1, -0.05, 0.0, 0.02}, {0.3, 0.2, -0.1, 0.0}, {0.01, 0.0, 0.0, 0.01},
         {0.0, 0.3, 0.2, 0.0}, {-0.3, -0.2, 0.0, 0.0}, {0.2, 0.3, 0.3, 0.2}, {0.0, 0.0, 1.5, 0.1},
         {0.05, 0.05, 0.4, 0.0}, {1.0, 0.5, 0.0, 0.0}, {0.0, 0.0, 0.0, 0.0}});
  check({{0.1, 0.1, 0.0, 0.0}, {0.0, 0.0, 2.5, 2.5}, {0.2, 0.0, 0.0, 0.0}});
}

// The maxima of norms (weights, APF term, cable acceleration) and the final
// norms are those of the norms themselves, bit for bit, though the
// accumulator keeps them squared; Ds_Z is the largest tension over m_q.
TEST(SimMetrics, NormMaximaAreExactlyTheLargestNorms) {
  const slung::Scenario s = slung::test::scenario(R"({"integration": {"t_end": 1.0, "dt_out": 0.1}})");
  const slung::StateLayout layout(2, 26, true);
  slung::Diagnostics d = synthetic_diagnostics();
  slung::State x(layout.size(), 0.0);
  auto xv = slung::view(layout, x);
  xv.uav_position(0) = Vec3(0, 0, 2);
  xv.uav_position(1) = Vec3(1, 0, 2);
  slung::MetricAccumulator acc(s, layout);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  double w_max[2] = {0, 0}, w_last[2] = {0, 0}, chi_last[2] = {0, 0}, apf = 0, cable = 0;
  const double m_q = s.plant.uav.mass * s.plant.mass_scale;
  for (int k = 0; k <= 10; ++k) {
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 3 * 26; ++j) xv.weights(i).data()[j] = u(rng) / (1 + k);
      xv.chi_hat(i) = Vec3(u(rng), u(rng), u(rng));
      d.a_obs[i] = Vec3(u(rng), u(rng), u(rng));
      d.cable_force[i] = Vec3(u(rng), u(rng), 10 * u(rng));
      d.tension[i] = d.cable_force[i].norm();
      w_last[i] = xv.weights(i).norm();
      w_max[i] = std::max(w_max[i], w_last[i]);
      chi_last[i] = xv.chi_hat(i).norm();
      apf = std::max(apf, d.a_obs[i].norm());
      cable = std::max(cable, d.cable_force[i].norm() / m_q);
    }
    acc.observe(0.1 * k, x, d);
  }
  EXPECT_EQ(acc.max_cable_accel(), cable);
  EXPECT_EQ(acc.max_weight_norm(), std::max(w_max[0], w_max[1]));
  const auto v = acc.values(slung::RunCost{});
  const auto& cols = slung::metric_columns(2);
  std::map<std::string, double> want = {{"weights_max_uav1", w_max[0]},    {"weights_max_uav2", w_max[1]},
                                        {"weights_final_uav1", w_last[0]}, {"weights_final_uav2", w_last[1]},
                                        {"chi_final_uav1", chi_last[0]},   {"chi_final_uav2", chi_last[1]},
                                        {"apf_accel_max", apf}};
  std::size_t found = 0;
  for (std::size_t i = 0; i < cols.size(); ++i) {
    const auto it = want.find(cols[i].name);
    if (it == want.end()) continue;
    EXPECT_EQ(v[i], it->second) << it->first;
    ++found;
  }
  EXPECT_EQ(found, want.size());
}

TEST(SimMetrics, ColumnCatalogue) {
  for (int n : {1, 2, 3, 12}) {
    const auto& cols = slung::metric_columns(n);
    std::set<std::string> names;
    for (const auto& c : cols) {
      EXPECT_TRUE(names.insert(c.name).second) << c.name;
      EXPECT_FALSE(c.unit.empty()) << c.name;
      EXPECT_FALSE(c.description.empty()) << c.name;
    }
    EXPECT_EQ(&cols, &slung::metric_columns(n));  // cached, stable reference
    EXPECT_EQ(names.count("tracking_rms_uav" + std::to_string(n)), 1u);
    EXPECT_EQ(names.count("alpha_settled_mean"), n == 2 ? 1u : 0u);
    EXPECT_EQ(names.count("distance_min_12"), n >= 2 && n < 10 ? 1u : 0u);
  }
  EXPECT_EQ(slung::metric_columns(12).size() > slung::metric_columns(2).size(), true);
  const auto& c12 = slung::metric_columns(12);
  bool found = false;
  for (const auto& c : c12) found = found || c.name == "distance_min_1_12";
  EXPECT_TRUE(found);
}

}  // namespace
