// The batched exponential and Gaussian kernels of the RBF network (rbf.hpp,
// MODEL.md §4.1) against std::exp: every code path (SSE2, AVX2+FMA and
// AVX-512F where the CPU has them; AVX-512 bit for bit as AVX2) within 1 ulp on the exponential, and the Gaussians within a few
// ulp of the written-out formula, for every neuron count's tail handling.
#include <slung/dynamics/rbf.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace slung {
namespace {

double ulps(double got, double want) {
  if (got == want) return 0.0;
  const double ulp = std::nextafter(want, std::numeric_limits<double>::infinity()) - want;
  return std::abs(got - want) / ulp;
}

TEST(BatchedExp, WithinOneUlpOfStdExp) {
  std::mt19937_64 gen(7);
  std::uniform_real_distribution<double> wide(-700.0, 0.0), narrow(-6.0, 0.0);
  std::vector<double> x(100001);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = i % 2 ? wide(gen) : narrow(gen);
  x[0] = 0.0;
  x[1] = -0.0;
  x[2] = -700.0;
  x[3] = -0.5 * std::log(2.0);  // edge of the reduced interval
  x[4] = -1e-300;
  std::vector<double> y(x.size());
  exp_nonpositive(x.data(), y.data(), static_cast<int>(x.size()));
  double worst = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) worst = std::max(worst, ulps(y[i], std::exp(x[i])));
  EXPECT_LE(worst, 1.0);
  EXPECT_EQ(y[0], 1.0);
  EXPECT_EQ(y[1], 1.0);
}

TEST(BatchedExp, UnderflowToZeroAndNaN) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> x = {-700.5, -1e308, -std::numeric_limits<double>::infinity(), nan, -1.0};
  std::vector<double> y(x.size(), 42.0);
  exp_nonpositive(x.data(), y.data(), static_cast<int>(x.size()));
  EXPECT_EQ(y[0], 0.0);
  EXPECT_EQ(y[1], 0.0);
  EXPECT_EQ(y[2], 0.0);
  EXPECT_TRUE(std::isnan(y[3]));
  EXPECT_EQ(y[4], std::exp(-1.0));
}

// Each neuron count exercises a different tail (m mod 4 for AVX2, mod 2 for
// SSE2); the output past m must stay untouched.
TEST(GaussianKernels, MatchTheFormulaForEveryTail) {
  std::mt19937_64 gen(11);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  for (int m = 0; m <= 53; ++m) {
    const Eigen::Matrix<double, Eigen::Dynamic, 6> c = halton_centres(m);
    for (int trial = 0; trial < 20; ++trial) {
      double z[6];
      for (double& v : z) v = u(gen);
      const double scale = -2.0;  // σ = 0.5
      std::vector<double> want(m), tol(m), sse(m + 7, -1.0), avx(m + 7, -1.0), avx512(m + 7, -1.0);
      for (int k = 0; k < m; ++k) {
        double d2 = 0.0;
        for (int j = 0; j < 6; ++j) d2 += (c(k, j) - z[j]) * (c(k, j) - z[j]);
        want[k] = std::exp(scale * d2);
        // exp's condition number is |x|: the sum's rounding (a few ulp of d2,
        // FMA or not) is amplified by |scale d2|; plus 1 ulp of the exp.
        tol[k] = (2.0 + 4.0 * std::abs(scale * d2)) * 1.12e-16 * want[k];
      }
      gaussians_sse2(c.data(), m, z, scale, sse.data());
      const bool has_avx2 = gaussians_avx2(c.data(), m, z, scale, avx.data());
      const bool has_avx512 = gaussians_avx512(c.data(), m, z, scale, avx512.data());
      for (int k = 0; k < m; ++k) {
        EXPECT_NEAR(sse[k], want[k], tol[k]) << "m " << m << " k " << k;
        if (has_avx2) {
          EXPECT_NEAR(avx[k], want[k], tol[k]) << "m " << m << " k " << k;
        }
        if (has_avx512) {  // the same bits as AVX2, so a run does not depend on which of the two it ran on
          EXPECT_EQ(avx512[k], avx[k]) << "m " << m << " k " << k;
        }
      }
      for (int k = m; k < m + 7; ++k) {  // a tail of up to 7 lanes at AVX-512
        EXPECT_EQ(sse[k], -1.0);
        if (has_avx2) {
          EXPECT_EQ(avx[k], -1.0);
        }
        if (has_avx512) {
          EXPECT_EQ(avx512[k], -1.0);
        }
      }
    }
  }
}

// Far from every centre the Gaussians are 0 (argument below −700), and a NaN
// input gives NaN, on every path (the observer reports a NaN state).
TEST(GaussianKernels, UnderflowAndNaNOnEveryPath) {
  const int m = 25;
  const Eigen::Matrix<double, Eigen::Dynamic, 6> c = halton_centres(m);
  const double far[6] = {30, 0, 0, 0, 0, 0}, nan_z[6] = {std::numeric_limits<double>::quiet_NaN(), 0, 0, 0, 0, 0};
  using Kernel = bool (*)(const double*, int, const double*, double, double*);
  const Kernel sse2 = [](const double* centres, int n, const double* z, double s, double* phi) {
    gaussians_sse2(centres, n, z, s, phi);
    return true;
  };
  for (const Kernel kernel : {sse2, &gaussians_avx2, &gaussians_avx512}) {
    std::vector<double> phi(m, -1.0);
    if (!kernel(c.data(), m, far, -2.0, phi.data())) continue;  // not on this CPU
    for (double v : phi) EXPECT_EQ(v, 0.0);
    kernel(c.data(), m, nan_z, -2.0, phi.data());
    for (double v : phi) EXPECT_TRUE(std::isnan(v));
  }
}

// Several UAVs' bases at once (one exp pass at AVX-512): the bits of one
// evaluate() per UAV, with and without the bias neuron, for every tail;
// nothing written past the rows.
TEST(RbfBasis, EvaluateManyEqualsOneEvaluatePerInput) {
  std::mt19937_64 gen(23);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (bool bias : {true, false})
    for (int m : {0, 1, 7, 8, 9, 25, 31}) {
      RbfParams p;
      p.neurons = m;
      p.bias = bias;
      const RbfBasis basis(p);
      const int nb = basis.size();
      for (int n : {1, 2, 3, 4, 8, 9}) {
        std::vector<Vector6d> z(n);
        for (auto& zi : z)
          for (int j = 0; j < 6; ++j) zi[j] = u(gen);
        if (n == 3) z[1][2] = std::numeric_limits<double>::quiet_NaN();  // a NaN input stays NaN, alone
        if (n == 4) z[2][0] = 1e3;  // far: exponents below -700, so Gaussians of 0
        std::vector<double> many(static_cast<std::size_t>(n * nb) + 8, -1.0);
        basis.evaluate_many(z.data(), n, many.data());
        for (int i = 0; i < n; ++i) {
          Eigen::VectorXd one(nb);
          basis.evaluate(z[i], one);
          for (int k = 0; k < nb; ++k) {
            const double got = many[static_cast<std::size_t>(i * nb + k)];
            if (std::isnan(one[k])) {
              EXPECT_TRUE(std::isnan(got)) << "m " << m << " n " << n << " i " << i << " k " << k;
            } else {
              ASSERT_EQ(got, one[k]) << "m " << m << " n " << n << " i " << i << " k " << k;
            }
          }
        }
        for (std::size_t k = static_cast<std::size_t>(n * nb); k < many.size(); ++k) EXPECT_EQ(many[k], -1.0);
      }
    }
}

}  // namespace
}  // namespace slung
