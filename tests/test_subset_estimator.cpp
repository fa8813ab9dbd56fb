// Subset simulation (include/slung/subset/estimator.hpp) on limit states
// whose failure probability is known: a closed form (a hyperplane in
// standard-normal space) and a published reference (the four-branch series
// system). Each check runs many independent seeds, so the estimator's own
// stated coefficient of variation is tested too, not only its mean.
#include <slung/subset/estimator.hpp>

#include <boost/math/distributions/normal.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

namespace {

using slung::subset::estimate;
using slung::subset::Estimator;
using slung::subset::Result;
using slung::subset::Settings;

double phi_cdf(double x) { return boost::math::cdf(boost::math::normal_distribution<double>(), x); }

// g(u) = β − Σu_i/√d: P_f = Φ(−β) exactly, in any dimension.
double linear(const std::vector<double>& u, double beta) {
  double s = 0.0;
  for (double x : u) s += x;
  return beta - s / std::sqrt(double(u.size()));
}

// The four-branch series system (Waarts 2000; Schueremans & Van Gemert
// 2005; Echard, Gayton & Lemaire 2011, Structural Safety 33:145-154, eq. 13).
double four_branch(const std::vector<double>& u, double k) {
  const double a = u[0], b = u[1], r2 = std::sqrt(2.0);
  return std::min({3.0 + 0.1 * (a - b) * (a - b) - (a + b) / r2, 3.0 + 0.1 * (a - b) * (a - b) + (a + b) / r2,
                   (a - b) + k / r2, (b - a) + k / r2});
}

struct Spread {
  double mean = 0, sd = 0, mean_cov = 0, within_3cov = 0;
  std::size_t max_runs = 0;
};

template <class F>
Spread over_seeds(std::size_t dims, std::size_t seeds, Settings s, double truth, F margin) {
  std::vector<double> p, cov;
  Spread out;
  std::size_t inside = 0;
  for (std::size_t k = 0; k < seeds; ++k) {
    s.seed = 1000 + k;
    const Result r = estimate(dims, s, margin);
    EXPECT_TRUE(r.converged) << "seed " << s.seed;
    EXPECT_LE(r.runs, slung::subset::max_runs(s));
    p.push_back(r.p_f);
    cov.push_back(r.cov);
    inside += std::fabs(r.p_f - truth) <= 3.0 * r.cov * r.p_f;
    out.max_runs = std::max(out.max_runs, r.runs);
  }
  const double n = double(seeds);
  out.mean = std::accumulate(p.begin(), p.end(), 0.0) / n;
  double ss = 0.0;
  for (double x : p) ss += (x - out.mean) * (x - out.mean);
  out.sd = std::sqrt(ss / (n - 1));
  out.mean_cov = std::accumulate(cov.begin(), cov.end(), 0.0) / n;
  out.within_3cov = double(inside) / n;
  return out;
}

// The estimate across 100 seeds: mean within 3 standard errors of Φ(−3.5)
// (the estimator's bias is O(1/N) (Au & Beck 2001), measured +3.5 ± 1% at
// N = 1000 over 2000 seeds and +0.7 ± 0.6% at N = 4000, is below that),
// the empirical CoV within a factor 1.5 of the stated one, and at least 90%
// of the single estimates within ±3 stated CoV of the truth.
void check_linear(std::size_t dims) {
  const double beta = 3.5, truth = phi_cdf(-beta);  // 2.326e-4
  Settings s;  // N = 1000, p0 = 0.1: four levels
  const std::size_t seeds = 100;
  const Spread r = over_seeds(dims, seeds, s, truth, [&](const std::vector<double>& u) { return linear(u, beta); });
  const double se = r.sd / std::sqrt(double(seeds));
  EXPECT_NEAR(r.mean, truth, 3.0 * se) << "d = " << dims << ", sd " << r.sd;
  const double empirical_cov = r.sd / r.mean;
  EXPECT_LT(empirical_cov, 1.5 * r.mean_cov) << "d = " << dims;
  EXPECT_GT(empirical_cov, r.mean_cov / 1.5) << "d = " << dims;
  EXPECT_GE(r.within_3cov, 0.9) << "d = " << dims;
  // Plain Monte Carlo with these runs (four or five levels, <= 4600) would see about one failure.
  EXPECT_LE(r.max_runs, 1000u + 4u * 900u);
  std::printf("d = %zu: mean %.4g (truth %.4g, se %.2g), empirical CoV %.3f, stated %.3f, within 3 CoV %.2f\n", dims,
              r.mean, truth, se, empirical_cov, r.mean_cov, r.within_3cov);
}

TEST(SubsetSimulation, LinearLimitStateTwoDimensions) { check_linear(2); }
TEST(SubsetSimulation, LinearLimitStateTenDimensions) { check_linear(10); }

// Reference: Echard, Gayton & Lemaire 2011 (AK-MCS), Table 3, k = 7: Monte
// Carlo with 10^6 samples, P_f = 2.233e-3 (CoV 2.1%), also tabulated by
// Schueremans & Van Gemert 2005 (2.22e-3). The reference's own uncertainty is
// added to the test's standard error.
TEST(SubsetSimulation, FourBranchSeriesSystem) {
  const double truth = 2.233e-3, truth_se = 0.021 * truth;
  Settings s;
  s.samples_per_level = 500;
  const std::size_t seeds = 100;
  const Spread r = over_seeds(2, seeds, s, truth, [](const std::vector<double>& u) { return four_branch(u, 7.0); });
  const double se = std::hypot(r.sd / std::sqrt(double(seeds)), truth_se);
  EXPECT_NEAR(r.mean, truth, 3.0 * se) << "sd " << r.sd;
  const double empirical_cov = r.sd / r.mean;
  EXPECT_LT(empirical_cov, 1.5 * r.mean_cov);
  EXPECT_GT(empirical_cov, r.mean_cov / 1.5);
  EXPECT_GE(r.within_3cov, 0.9);
  std::printf("four-branch: mean %.4g (reference %.4g, se %.2g), empirical CoV %.3f, stated %.3f, within 3 CoV %.2f\n",
              r.mean, truth, se, empirical_cov, r.mean_cov, r.within_3cov);
}

// A failure probability above p0 ends at level 0: plain Monte Carlo, whose
// count of g ≤ 0 among the N i.i.d. normals is the estimate.
TEST(SubsetSimulation, LevelZeroIsPlainMonteCarlo) {
  Settings s;
  s.samples_per_level = 2000;
  s.seed = 3;
  std::size_t fails = 0;
  Estimator e(1, s);
  ASSERT_EQ(e.batch().size(), 2000u);
  std::vector<double> g;
  for (const auto& p : e.batch()) {
    g.push_back(1.0 - p.u[0]);  // P_f = Φ(−1) = 0.1587 > p0
    fails += g.back() <= 0.0;
  }
  e.give(g);
  ASSERT_TRUE(e.done());
  EXPECT_EQ(e.result().levels.size(), 1u);
  EXPECT_EQ(e.result().p_f, double(fails) / 2000.0);
  const double p = double(fails) / 2000.0;
  EXPECT_DOUBLE_EQ(e.result().cov, std::sqrt((1 - p) / (p * 2000.0)));  // binomial, γ_0 = 0
  EXPECT_NEAR(e.result().p_f, phi_cdf(-1.0), 4.0 * std::sqrt(phi_cdf(-1.0) * (1 - phi_cdf(-1.0)) / 2000.0));
}

// Same seed, same bits; the margins of a batch evaluated in any order (as
// threads finish) and given back in batch order: same bits; another seed: not.
TEST(SubsetSimulation, DeterministicForAnyEvaluationOrder) {
  Settings s;
  s.samples_per_level = 400;
  s.seed = 42;
  const auto g = [](const std::vector<double>& u) { return linear(u, 3.0); };
  const Result a = estimate(5, s, g);
  std::mt19937 shuffle_rng(7);
  Estimator e(5, s);
  std::size_t batches = 0;
  while (!e.done()) {
    std::vector<std::size_t> order(e.batch().size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::shuffle(order.begin(), order.end(), shuffle_rng);
    std::vector<double> m(order.size());
    for (std::size_t k : order) m[k] = g(e.batch()[k].u);
    e.give(m);
    ++batches;
  }
  const Result& b = e.result();
  EXPECT_GT(batches, 10u);
  EXPECT_EQ(std::memcmp(&a.p_f, &b.p_f, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.cov, &b.cov, sizeof(double)), 0);
  EXPECT_EQ(a.runs, b.runs);
  ASSERT_EQ(a.levels.size(), b.levels.size());
  for (std::size_t j = 0; j < a.levels.size(); ++j) EXPECT_EQ(a.levels[j].next_threshold, b.levels[j].next_threshold);
  s.seed = 43;
  EXPECT_NE(estimate(5, s, g).p_f, a.p_f);
}

// A NaN margin counts as failed at every level (−∞): with every margin NaN,
// level 0 fails whole: P_f = 1.
TEST(SubsetSimulation, NaNMarginCountsAsFailed) {
  Settings s;
  s.samples_per_level = 100;
  const Result r = estimate(3, s, [](const std::vector<double>&) { return std::numeric_limits<double>::quiet_NaN(); });
  EXPECT_EQ(r.p_f, 1.0);
  EXPECT_EQ(r.levels.size(), 1u);
  // NaN on part of the space (u_0 > 3: P = Φ(−3) = 1.35e-3) is that part failing.
  const Result q = estimate(3, s, [](const std::vector<double>& u) {
    return u[0] > 3.0 ? std::numeric_limits<double>::quiet_NaN() : 10.0 - u[0];
  });
  EXPECT_TRUE(q.converged);
  EXPECT_GT(q.p_f, 0.0);
  EXPECT_LT(std::fabs(std::log(q.p_f / phi_cdf(-3.0))), 1.5);  // within a factor e^1.5 with N = 100
}

// max_levels stops a simulation that cannot reach g ≤ 0 (a margin never
// below 1): P_f = 0, not converged, CoV infinite, runs exactly max_runs
// less the candidates equal to their state (none here: d = 4).
TEST(SubsetSimulation, MaxLevelsStops) {
  Settings s;
  s.samples_per_level = 100;
  s.max_levels = 3;
  const Result r = estimate(4, s, [](const std::vector<double>& u) { return 1.0 + std::fabs(u[0]); });
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.levels.size(), 3u);
  EXPECT_EQ(r.p_f, 0.0);
  EXPECT_TRUE(std::isinf(r.cov));
  EXPECT_LE(r.runs, slung::subset::max_runs(s));
  EXPECT_EQ(slung::subset::max_runs(s), 100u + 2u * 90u);
}

TEST(SubsetSimulation, RefusesBadSettings) {
  Settings s;
  EXPECT_EQ(slung::subset::check(s, 2), "");
  s.p0 = 0.6;
  EXPECT_NE(slung::subset::check(s, 2), "");
  s.p0 = 0.1;
  s.samples_per_level = 105;  // 10.5 seeds
  EXPECT_NE(slung::subset::check(s, 2), "");
  EXPECT_THROW(Estimator(2, s), std::invalid_argument);
  s.samples_per_level = 100;
  EXPECT_THROW(Estimator(0, s), std::invalid_argument);
  Estimator e(2, s);
  EXPECT_THROW(e.give({1.0}), std::invalid_argument);
}

}  // namespace
