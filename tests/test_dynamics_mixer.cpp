// Mixer (MODEL.md §1.1) and RBF network (§4.1).
#include <slung/dynamics/mixer.hpp>
#include <slung/dynamics/rbf.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace slung {
namespace {

/// u from w written out as in MODEL.md §1.1 (independent of Mixer::allocation).
Eigen::Vector4d u_of_w(const Eigen::Vector4d& w, double b, double d) {
  return {b * (w[0] + w[1] + w[2] + w[3]), b * (w[1] - w[3]), b * (w[0] - w[2]),
          d * (w[0] + w[2] - w[1] - w[3])};
}

TEST(Mixer, ExactInverseInsideLimits) {
  const QuadrotorParams q;
  const Mixer mixer(q, q, true);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> w_dist(1.0, 500.0 * 500.0 - 1.0);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector4d w(w_dist(rng), w_dist(rng), w_dist(rng), w_dist(rng));
    const Eigen::Vector4d u = u_of_w(w, q.thrust_factor, q.drag_factor);
    const MixerOutput out = mixer.apply(u);
    EXPECT_FALSE(out.saturated);
    EXPECT_LT((out.w - w).norm(), 1e-9 * w.norm());
    EXPECT_LT((out.u - u).cwiseAbs().maxCoeff(), 1e-12 * u[0]);
    const Eigen::Vector4d om = w.cwiseSqrt();
    EXPECT_NEAR(out.omega_residual, om[0] - om[1] + om[2] - om[3], 1e-9);
  }
}

TEST(Mixer, EachRotorClampedOnItsOwn) {
  QuadrotorParams q;
  q.omega_min = 50.0;
  const Mixer mixer(q, q, true);
  const double wmax = 500.0 * 500.0, wmin = 50.0 * 50.0;
  const Eigen::Vector4d w(1.3 * wmax, 1.0e5, 4.0e4, -1.0e3);
  const MixerOutput out = mixer.apply(u_of_w(w, q.thrust_factor, q.drag_factor));
  EXPECT_TRUE(out.saturated);
  EXPECT_NEAR(out.w[0], wmax, 1e-6);
  EXPECT_NEAR(out.w[1], 1.0e5, 1e-6);  // untouched: no torque priority
  EXPECT_NEAR(out.w[2], 4.0e4, 1e-6);
  EXPECT_NEAR(out.w[3], wmin, 1e-9);
  EXPECT_LT((out.u - u_of_w(out.w, q.thrust_factor, q.drag_factor)).norm(), 1e-12);
  // Everything above the ceiling: full thrust, no torque.
  const MixerOutput full = mixer.apply(Eigen::Vector4d(100.0, 0, 0, 0));
  EXPECT_EQ(full.w, Eigen::Vector4d::Constant(wmax));
  EXPECT_NEAR(full.u[0], 4 * q.thrust_factor * wmax, 1e-12);
  EXPECT_NEAR(full.u.tail<3>().norm(), 0.0, 1e-12);
}

TEST(Mixer, NominalInvertsPlantApplies) {
  QuadrotorParams nominal, plant;
  plant.thrust_factor *= 1.1;
  plant.drag_factor *= 0.9;
  const Mixer mixer(nominal, plant, true);
  const Eigen::Vector4d w(1e5, 1.2e5, 0.9e5, 1.1e5);
  const MixerOutput out = mixer.apply(u_of_w(w, nominal.thrust_factor, nominal.drag_factor));
  EXPECT_LT((out.w - w).norm(), 1e-6);
  EXPECT_LT((out.u - u_of_w(w, plant.thrust_factor, plant.drag_factor)).norm(), 1e-10);
}

TEST(Mixer, SaturationOffIsIdeal) {
  const QuadrotorParams q;
  const Mixer mixer(q, q, false);
  const Eigen::Vector4d w(1.3 * 500 * 500, 1.0e5, 4.0e4, -1.0e4);
  const Eigen::Vector4d u = u_of_w(w, q.thrust_factor, q.drag_factor);
  const MixerOutput out = mixer.apply(u);
  EXPECT_FALSE(out.saturated);
  EXPECT_EQ(out.u, u);
  EXPECT_LT((out.w - w).norm(), 1e-6);  // may be negative
  EXPECT_NEAR(out.omega_residual, std::sqrt(w[0]) - std::sqrt(w[1]) + std::sqrt(w[2]) - 0.0, 1e-6);
}

// Without the rotor speed (the diagnostics' evaluation) everything else is the same bits.
TEST(Mixer, WithoutRotorSpeedOnlyOmegaIsLeftOut) {
  QuadrotorParams q;
  q.omega_min = 50.0;
  const Mixer mixer(q, q, true);
  for (const Eigen::Vector4d& w : {Eigen::Vector4d(1e5, 1.2e5, 0.9e5, 1.1e5),
                                   Eigen::Vector4d(1.3 * 500 * 500, 1.0e5, 4.0e4, -1.0e3)}) {
    const Eigen::Vector4d u = u_of_w(w, q.thrust_factor, q.drag_factor);
    const MixerOutput with = mixer.apply(u), without = mixer.apply(u, false);
    EXPECT_EQ(with.u, without.u);
    EXPECT_EQ(with.w, without.w);
    EXPECT_EQ(with.saturated, without.saturated);
    EXPECT_NE(with.omega_residual, 0.0);
    EXPECT_EQ(without.omega_residual, 0.0);
  }
}

TEST(Rbf, HaltonCentres) {
  EXPECT_DOUBLE_EQ(radical_inverse(2, 1), 0.5);
  EXPECT_DOUBLE_EQ(radical_inverse(2, 3), 0.75);
  EXPECT_DOUBLE_EQ(radical_inverse(3, 5), 2.0 / 3 + 1.0 / 9);  // 5 = 12 in base 3
  const auto c = halton_centres(25);
  const double first[6] = {0.0, -1.0 / 3, -0.6, -5.0 / 7, -9.0 / 11, -11.0 / 13};
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(c(0, j), first[j], 1e-15) << j;
  EXPECT_NEAR(c(1, 0), -0.5, 1e-15);  // index 2 in base 2: 0.25 → −0.5
  EXPECT_NEAR(c(1, 1), 1.0 / 3, 1e-15);
  EXPECT_LE(c.cwiseAbs().maxCoeff(), 1.0);
}

TEST(Rbf, BasisValues) {
  RbfParams p;
  const RbfBasis basis(p);
  ASSERT_EQ(basis.size(), 26);
  Eigen::VectorXd phi(basis.size());
  Vector6d z = basis.centres().row(3).transpose();
  basis.evaluate(z, phi);
  EXPECT_EQ(phi[0], 1.0);           // bias neuron first
  EXPECT_NEAR(phi[4], 1.0, 1e-15);  // at centre 3
  for (int k = 0; k < 25; ++k) {
    const double d2 = (basis.centres().row(k).transpose() - z).squaredNorm();
    EXPECT_NEAR(phi[1 + k], std::exp(-d2 / (2 * 0.25)), 1e-14) << k;
  }
  p.bias = false;
  p.neurons = 0;
  EXPECT_EQ(RbfBasis(p).size(), 0);
}

}  // namespace
}  // namespace slung
