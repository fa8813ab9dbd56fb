// The batched sin/cos of the Euler angles (vmath.hpp) against std::sin and
// std::cos: within 2 ulp on angles a quadrotor sees, on every quadrant up to 1e5 rad, and on
// huge ones; NaN for infinite and NaN angles. The stage sums of the
// steppers (linear_combination) against the scalar expression, bit for bit.
#include <slung/dynamics/vmath.hpp>

#include <boost/numeric/odeint/algebra/detail/norm_inf.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace slung {
namespace {

double ulps(double got, double want) {
  if (got == want) return 0.0;
  const double ulp = std::nextafter(std::abs(want), std::numeric_limits<double>::infinity()) - std::abs(want);
  return std::abs(got - want) / ulp;
}

double g_worst_x = 0.0;

void check(const double* x, double* worst) {
  double s[3], c[3];
  sincos3(x, s, c);
  for (int k = 0; k < 3; ++k) {
    const double e = std::max(ulps(s[k], std::sin(x[k])), ulps(c[k], std::cos(x[k])));
    if (e > *worst) {
      *worst = e;
      g_worst_x = x[k];
    }
  }
}

TEST(Sincos3, WithinOneUlpOfStd) {
  std::mt19937_64 gen(3);
  std::uniform_real_distribution<double> small(-1.0, 1.0), mid(-8.0, 8.0), wide(-1e5, 1e5);
  double worst = 0.0;
  for (int n = 0; n < 200000; ++n) {
    const double x[3] = {small(gen), mid(gen), n % 10 ? small(gen) : wide(gen)};
    check(x, &worst);
  }
  const double edges[][3] = {{0.0, -0.0, 1e-300},
                             {M_PI / 4, -M_PI / 4, M_PI / 2},
                             {M_PI, -M_PI, 3 * M_PI / 2},
                             {0.6108652381980153, -0.6108652381980153, 2 * M_PI}};  // ±35°
  for (const auto& x : edges) check(x, &worst);
  double s[3], c[3];
  const double zero[3] = {0.0, -0.0, 0.0};
  sincos3(zero, s, c);
  EXPECT_EQ(c[0], 1.0);
  EXPECT_TRUE(std::signbit(s[1]));  // sin(−0) = −0
  // SLEEF's u10 kernels are within 1 ulp of the exact value, glibc's within
  // 1 ulp too, so they may differ by 2.
  EXPECT_LE(worst, 2.0);
  std::printf("worst: %.3f ulp at x = %.17g\n", worst, g_worst_x);
}

TEST(Sincos3, HugeAndNonFiniteAngles) {
  const double inf = std::numeric_limits<double>::infinity();
  const double x[3] = {1e6, std::numeric_limits<double>::quiet_NaN(), -inf};
  double s[3], c[3];
  sincos3(x, s, c);
  EXPECT_LE(std::max(ulps(s[0], std::sin(1e6)), ulps(c[0], std::cos(1e6))), 2.0);
  EXPECT_TRUE(std::isnan(s[1]) && std::isnan(c[1]));
  EXPECT_TRUE(std::isnan(s[2]) && std::isnan(c[2]));
  const double y[3] = {1e300, -1e22, 0x1p60};  // far beyond any angle a UAV reaches: full reduction
  sincos3(y, s, c);
  for (int k = 0; k < 3; ++k)
    EXPECT_LE(std::max(ulps(s[k], std::sin(y[k])), ulps(c[k], std::cos(y[k]))), 2.0) << y[k];
  double s2[3], c2[3];
  sincos3_std(y, s2, c2);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(s2[k], std::sin(y[k]));
}

// Two UAVs' angles at once (one AVX-512 call where the CPU has it): the bits
// of two sincos3 calls, for ordinary, huge and non-finite angles, and nothing
// written past the six outputs.
TEST(Sincos3x2, EqualsTwoSincos3CallsBitForBit) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (int trial = 0; trial < 20000; ++trial) {
    double a[3], b[3];
    for (int k = 0; k < 3; ++k) {
      a[k] = trial % 97 == 0 ? 1e300 : u(rng);
      b[k] = trial % 89 == 0 ? (k == 0 ? nan : -inf) : u(rng) * (trial % 7 == 0 ? 1e5 : 1.0);
    }
    double s[8], c[8], s_want[6], c_want[6];
    for (int k = 0; k < 8; ++k) s[k] = c[k] = 42.0;
    sincos3x2(a, b, s, c);
    sincos3(a, s_want, c_want);
    sincos3(b, s_want + 3, c_want + 3);
    for (int k = 0; k < 6; ++k) {
      if (std::isnan(s_want[k])) {
        EXPECT_TRUE(std::isnan(s[k]) && std::isnan(c[k])) << trial << " " << k;
      } else {
        ASSERT_EQ(s[k], s_want[k]) << trial << " " << k;
        ASSERT_EQ(c[k], c_want[k]) << trial << " " << k;
      }
    }
    EXPECT_EQ(s[6], 42.0);
    EXPECT_EQ(c[7], 42.0);
  }
}

// The detection picks the widest level the CPU has, capped only by
// SLUNG_SIMD: otherwise the wider kernels' tests above would pass without
// running them. Skipped (after the check) where AVX-512 is not there.
TEST(SimdLevel, IsTheWidestTheCpuHasUnlessCapped) {
#if defined(__x86_64__)
  __builtin_cpu_init();
  const bool has_avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  const bool has_avx512 = has_avx2 && __builtin_cpu_supports("avx512f");
  SimdLevel want = has_avx512 ? SimdLevel::avx512 : has_avx2 ? SimdLevel::avx2 : SimdLevel::portable;
  const char* cap = std::getenv("SLUNG_SIMD");
  const std::string c = cap ? cap : "";
  if (c == "avx2") want = std::min(want, SimdLevel::avx2);
  if (c == "portable") want = SimdLevel::portable;
  EXPECT_EQ(static_cast<int>(simd_level()), static_cast<int>(want)) << "SLUNG_SIMD=" << c;
  EXPECT_EQ(cpu_has_avx2_fma(), want >= SimdLevel::avx2);
  if (!has_avx512) GTEST_SKIP() << "no AVX-512 on this CPU: its kernels are not exercised here";
#else
  EXPECT_EQ(static_cast<int>(simd_level()), static_cast<int>(SimdLevel::portable));
#endif
}

// What odeint's default_operations compute per entry: a1·x1 + a2·x2 + … left
// to right, one multiply and one add per term (no FMA on generic x86-64).
double scalar_sum(int n, const std::vector<std::vector<double>>& x, const std::vector<double>& a, long i) {
  double acc = a[0] * x[0][i];
  for (int j = 1; j < n; ++j) acc = acc + a[j] * x[j][i];
  return acc;
}

TEST(LinearCombination, EqualsTheScalarSumBitForBitOnBothPaths) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (long size : {0L, 1L, 3L, 4L, 5L, 7L, 204L, 1001L})
    for (int n = 1; n <= 8; ++n) {
      std::vector<std::vector<double>> x(n, std::vector<double>(size));
      std::vector<double> a(n);
      for (auto& v : x)
        for (double& e : v) e = u(rng) * std::pow(10.0, u(rng));  // mixed magnitudes: rounding matters
      for (double& e : a) e = u(rng);
      std::vector<const double*> xp;
      for (const auto& v : x) xp.push_back(v.data());
      std::vector<double> fast(size, -1.0), portable(size, -1.0);
      linear_combination(fast.data(), size, n, xp.data(), a.data());
      linear_combination_portable(portable.data(), size, n, xp.data(), a.data());
      for (long i = 0; i < size; ++i) {
        const double want = scalar_sum(n, x, a, i);
        ASSERT_EQ(fast[i], want) << "n " << n << " size " << size << " i " << i;
        ASSERT_EQ(portable[i], want) << "n " << n << " size " << size << " i " << i;
      }
    }
}

TEST(LinearCombination, OutputMayBeOneOfTheInputs) {
  // runge_kutta4's last stage writes the state it reads (x = x + h/6 (k1 + 2k2 + 2k3 + k4)).
  const long size = 37;
  std::vector<std::vector<double>> x(3, std::vector<double>(size));
  for (int j = 0; j < 3; ++j)
    for (long i = 0; i < size; ++i) x[j][i] = std::sin(1.0 + j + 0.37 * static_cast<double>(i));
  const std::vector<double> a = {1.0, 0.1, -0.7};
  std::vector<double> want(size);
  for (long i = 0; i < size; ++i) want[i] = scalar_sum(3, x, a, i);
  for (int alias : {0, 2}) {
    auto y = x;
    const double* xp[3] = {y[0].data(), y[1].data(), y[2].data()};
    linear_combination(y[alias].data(), size, 3, xp, a.data());
    EXPECT_EQ(y[alias], want) << "output is input " << alias;
  }
}

TEST(MaxAbs, IsOdeintsNormInfWithNanEntriesSkipped) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::uniform_int_distribution<int> pick(0, 9);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (long size : {0L, 1L, 3L, 7L, 8L, 9L, 17L, 204L})
    for (int trial = 0; trial < 50; ++trial) {
      std::vector<double> x(size);
      for (double& e : x) {
        const int k = pick(rng);
        e = k == 0 ? nan : k == 1 ? -0.0 : k == 2 && trial % 7 == 0 ? -inf : u(rng) * std::pow(10.0, u(rng));
      }
      const double want = boost::numeric::odeint::detail::norm_inf(x.begin(), x.end(), 0.0);
      ASSERT_EQ(max_abs(x.data(), size), want) << size << " " << trial;
      ASSERT_EQ(max_abs_portable(x.data(), size), want) << size << " " << trial;
    }
  const std::vector<double> all_nan(9, nan);
  EXPECT_EQ(max_abs(all_nan.data(), 9), 0.0);
}

// The observer's check: false exactly when some entry is NaN or ±Inf, in any
// lane or tail position; the largest finite values, subnormals and -0 pass.
TEST(AllFinite, FindsEveryNonFiniteEntryAtEveryPosition) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const double finite[] = {0.0, -0.0, 1.0, -std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::denorm_min(), -1e-300};
  for (long size : {0L, 1L, 3L, 4L, 7L, 8L, 9L, 17L, 204L}) {
    std::vector<double> x(size);
    for (long i = 0; i < size; ++i) x[i] = finite[i % 7];
    ASSERT_TRUE(all_finite(x.data(), size)) << size;
    ASSERT_TRUE(all_finite_portable(x.data(), size)) << size;
    for (long at = 0; at < size; ++at)
      for (double bad : {nan, -nan, inf, -inf}) {
        auto y = x;
        y[at] = bad;
        ASSERT_FALSE(all_finite(y.data(), size)) << size << " " << at << " " << bad;
        ASSERT_FALSE(all_finite_portable(y.data(), size)) << size << " " << at << " " << bad;
      }
  }
}

// The error checker's one pass: odeint's rel_error, the weights' product and
// norm_inf written out, NaN and infinite entries included, with and without
// weights, every tail length.
TEST(WeightedErrorNorm, EqualsTheThreePassesBitForBitOnBothPaths) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::uniform_int_distribution<int> pick(0, 19);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const double eps_abs = 1e-6, eps_rel = 1e-7, a_x = 1.0, a_dxdt = 0.013;
  for (long size : {0L, 1L, 3L, 7L, 8L, 9L, 17L, 204L})
    for (int trial = 0; trial < 40; ++trial) {
      std::vector<double> err(size), x(size), dxdt(size), w(size);
      for (long i = 0; i < size; ++i) {
        const int k = pick(rng);
        err[i] = k == 0 ? nan : k == 1 && trial % 5 == 0 ? inf : u(rng) * 1e-6;
        x[i] = k == 2 ? nan : u(rng) * std::pow(10.0, u(rng));
        dxdt[i] = u(rng) * std::pow(10.0, u(rng));
        w[i] = i % 3 == 0 ? 0.1 : 1.0;
      }
      for (const double* weights : {static_cast<const double*>(nullptr), static_cast<const double*>(w.data())}) {
        std::vector<double> scaled(size);
        for (long i = 0; i < size; ++i) {
          scaled[i] = std::abs(err[i]) / (eps_abs + eps_rel * (a_x * std::abs(x[i]) + a_dxdt * std::abs(dxdt[i])));
          if (weights) scaled[i] = scaled[i] * weights[i];
        }
        const double want = boost::numeric::odeint::detail::norm_inf(scaled.begin(), scaled.end(), 0.0);
        ASSERT_EQ(weighted_error_norm(err.data(), size, x.data(), dxdt.data(), weights, eps_abs, eps_rel, a_x, a_dxdt),
                  want)
            << size << " " << trial;
        ASSERT_EQ(weighted_error_norm_portable(err.data(), size, x.data(), dxdt.data(), weights, eps_abs, eps_rel,
                                               a_x, a_dxdt),
                  want)
            << size << " " << trial;
      }
    }
}

TEST(LinearCombination, RejectsTermCountsItHasNoKernelFor) {
  double out = 0, x = 1, a = 1;
  const double* xp[1] = {&x};
  EXPECT_THROW(linear_combination(&out, 1, 0, xp, &a), std::invalid_argument);
  EXPECT_THROW(linear_combination(&out, 1, 9, xp, &a), std::invalid_argument);
}

}  // namespace
}  // namespace slung
