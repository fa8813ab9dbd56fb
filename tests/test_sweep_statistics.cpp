// Statistics over runs (include/slung/sweep/statistics.hpp) against values
// worked out by hand from their definitions, and their parsing.
#include <slung/scenario.hpp>
#include <slung/sweep/statistics.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace stats = slung::stats;
using nlohmann::json;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const std::vector<double> kOneToTen = {7, 3, 10, 1, 9, 2, 8, 5, 4, 6};  // 1..10, shuffled

std::string parse_error(const json& j) {
  try {
    stats::parse_statistic(j, "expect.3", "spec.json");
    stats::parse_bound(j, "expect.3", "spec.json");
  } catch (const slung::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Statistics, MeanMaxMin) {
  EXPECT_DOUBLE_EQ(stats::mean(kOneToTen), 5.5);
  EXPECT_EQ(stats::max(kOneToTen), 10.0);
  EXPECT_EQ(stats::min(kOneToTen), 1.0);
  EXPECT_EQ(stats::mean({-2.5}), -2.5);
}

TEST(Statistics, QuantileIsType7LinearInterpolation) {
  // h = q (n - 1) on 1..10: q = 0.95 → h = 8.55 → 9 + 0.55 · 1 (numpy.quantile gives 9.55).
  EXPECT_DOUBLE_EQ(stats::quantile(kOneToTen, 0.95), 9.55);
  EXPECT_DOUBLE_EQ(stats::quantile(kOneToTen, 0.5), 5.5);
  EXPECT_DOUBLE_EQ(stats::quantile(kOneToTen, 0.1), 1.9);
  EXPECT_EQ(stats::quantile(kOneToTen, 0.0), 1.0);
  EXPECT_EQ(stats::quantile(kOneToTen, 1.0), 10.0);
  // Uneven gaps: {0, 1, 10, 100}, q = 0.5 → h = 1.5 → 1 + 0.5 · 9; q = 0.9 → h = 2.7 → 10 + 0.7 · 90.
  EXPECT_DOUBLE_EQ(stats::quantile({100, 0, 10, 1}, 0.5), 5.5);
  EXPECT_DOUBLE_EQ(stats::quantile({100, 0, 10, 1}, 0.9), 73.0);
  EXPECT_EQ(stats::quantile({4.0}, 0.3), 4.0);
  // Ties: the next order statistic is a copy of the same value.
  EXPECT_EQ(stats::quantile({2, 2, 2, 5}, 0.5), 2.0);
}

TEST(Statistics, CvarIsTheMeanOfTheWorstTail) {
  // alpha = 0.8: the worst 2 of 10 → (10 + 9) / 2.
  EXPECT_DOUBLE_EQ(stats::cvar(kOneToTen, 0.8), 9.5);
  // alpha = 0.75: 2.5 values → (10 + 9 + 0.5 · 8) / 2.5.
  EXPECT_DOUBLE_EQ(stats::cvar(kOneToTen, 0.75), 9.2);
  EXPECT_DOUBLE_EQ(stats::cvar(kOneToTen, 0.0), 5.5);   // the mean
  EXPECT_DOUBLE_EQ(stats::cvar(kOneToTen, 0.95), 10.0);  // half a value: the max
  EXPECT_DOUBLE_EQ(stats::cvar(kOneToTen, 0.99), 10.0);
  EXPECT_GE(stats::cvar(kOneToTen, 0.9), stats::quantile(kOneToTen, 0.9));
  EXPECT_TRUE(std::isnan(stats::cvar(kOneToTen, 1.0)));
}

TEST(Statistics, FailureRateCountsEveryStatusButOkAmongTheRunsDone) {
  using S = slung::RunStatus;
  EXPECT_EQ(stats::failure_rate({S::ok, S::ok, S::collided, S::ok}), 0.25);
  // not_run is neither (an unfinished sweep's rows), as the report counts
  EXPECT_DOUBLE_EQ(stats::failure_rate({S::ok, S::not_run, S::diverged, S::timeout}), 2.0 / 3.0);
  EXPECT_EQ(stats::failures({S::ok, S::not_run, S::diverged, S::timeout}), 2u);
  EXPECT_EQ(stats::runs_done({S::ok, S::not_run, S::diverged, S::timeout}), 3u);
  EXPECT_EQ(stats::failure_rate({S::ok, S::flipped, S::not_delivered, S::ok}), 0.5);
  EXPECT_EQ(stats::failure_rate({S::ok}), 0.0);
  EXPECT_TRUE(std::isnan(stats::failure_rate({})));
  EXPECT_TRUE(std::isnan(stats::failure_rate({S::not_run})));
}

TEST(Statistics, NanOrEmptyGivesNanAndNanNeverHolds) {
  const std::vector<double> with_nan = {1, kNaN, 3};
  EXPECT_TRUE(std::isnan(stats::mean(with_nan)));
  EXPECT_TRUE(std::isnan(stats::max(with_nan)));
  EXPECT_TRUE(std::isnan(stats::min(with_nan)));
  EXPECT_TRUE(std::isnan(stats::quantile(with_nan, 0.5)));
  EXPECT_TRUE(std::isnan(stats::cvar(with_nan, 0.5)));
  EXPECT_TRUE(std::isnan(stats::mean({})));
  EXPECT_TRUE(std::isnan(stats::quantile({}, 0.5)));
  stats::Bound any;
  EXPECT_TRUE(any.holds(1e300));
  EXPECT_FALSE(any.holds(kNaN));
  stats::Bound b{0.0, 1.0};
  EXPECT_TRUE(b.holds(0.0) && b.holds(1.0));  // inclusive
  EXPECT_FALSE(b.holds(std::nextafter(1.0, 2.0)));
}

TEST(Statistics, ParsedStatisticEvaluates) {
  const stats::Statistic q = stats::parse_statistic(json{{"statistic", "quantile"}, {"q", 0.95}}, "e", "s.json");
  EXPECT_DOUBLE_EQ(q(kOneToTen), 9.55);
  EXPECT_EQ(q.text(), "quantile(q=0.95)");
  const stats::Statistic c = stats::parse_statistic(json{{"statistic", "cvar"}, {"alpha", 0.75}}, "e", "s.json");
  EXPECT_DOUBLE_EQ(c(kOneToTen), 9.2);
  EXPECT_EQ(stats::parse_statistic(json{{"statistic", "max"}}, "e", "s.json")(kOneToTen), 10.0);
  const stats::Bound b = stats::parse_bound(json{{"max", 2}}, "e", "s.json");
  EXPECT_EQ(b.text(), "<= 2");
  EXPECT_FALSE(std::isfinite(b.min));
}

TEST(Statistics, BadStatisticsNameFileAndPath) {
  EXPECT_NE(parse_error({{"statistic", "quantile"}, {"max", 1}}).find("spec.json: `expect.3.q`: missing"),
            std::string::npos);
  EXPECT_NE(parse_error({{"statistic", "quantile"}, {"q", 1.5}, {"max", 1}}).find("`expect.3.q`: must be in [0, 1]"),
            std::string::npos);
  EXPECT_NE(parse_error({{"statistic", "mean"}, {"q", 0.5}, {"max", 1}}).find("`expect.3.q`: only `quantile`"),
            std::string::npos);
  EXPECT_NE(parse_error({{"statistic", "cvar"}, {"max", 1}}).find("`expect.3.alpha`: missing"), std::string::npos);
  EXPECT_NE(parse_error({{"statistic", "maxx"}, {"max", 1}}).find("did you mean `max`"), std::string::npos);
  EXPECT_NE(parse_error({{"statistic", "mean"}, {"min", 3}, {"max", 1}}).find("`expect.3.min`: min 3 is greater"),
            std::string::npos);
  EXPECT_NE(parse_error({{"statistic", "mean"}}).find("`expect.3`: missing a bound"), std::string::npos);
  EXPECT_NE(parse_error({{"statistic", "mean"}, {"max", "1"}}).find("`expect.3.max`: expected a finite number"),
            std::string::npos);
}

namespace {

// P(X ≤ k) for X ~ Binomial(n, p), summed term by term in logs: independent
// of the beta-quantile route the code takes.
double binomial_cdf(int k, int n, double p) {
  double sum = 0.0;
  for (int i = 0; i <= k; ++i)
    sum += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) + i * std::log(p) +
                    (n - i) * std::log1p(-p));
  return sum;
}

// The p in (0, 1) where the decreasing function f crosses `target`, by bisection.
template <class F>
double bisect(F f, double target) {
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) > target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

TEST(Statistics, ClopperPearsonLimitsMatchTheBinomialTail) {
  // 0 of 300: the upper limit solves (1 − p)^300 = 1 − c.
  EXPECT_NEAR(stats::upper_limit(0, 300, 0.95), 1.0 - std::pow(0.05, 1.0 / 300.0), 1e-14);
  EXPECT_NEAR(stats::upper_limit(0, 300, 0.95), 0.009936, 1e-6);
  EXPECT_EQ(stats::lower_limit(0, 300, 0.95), 0.0);
  // Two-sided 95%: each side at 97.5%.
  const stats::Interval none = stats::failure_interval(0, 300);
  EXPECT_EQ(none.lower, 0.0);
  EXPECT_NEAR(none.upper, 1.0 - std::pow(0.025, 1.0 / 300.0), 1e-14);  // 0.012222
  // 300 of 300: the mirror image.
  EXPECT_EQ(stats::upper_limit(300, 300, 0.95), 1.0);
  EXPECT_NEAR(stats::lower_limit(300, 300, 0.95), std::pow(0.05, 1.0 / 300.0), 1e-14);
  const stats::Interval all = stats::failure_interval(300, 300);
  EXPECT_NEAR(all.lower, std::pow(0.025, 1.0 / 300.0), 1e-14);
  EXPECT_EQ(all.upper, 1.0);
  // 3 of 300: P(X ≤ 3 | p_U) = 1 − c and P(X ≥ 3 | p_L) = 1 − c, p by bisection on the sums.
  for (double c : {0.9, 0.95, 0.99}) {
    const double up = bisect([](double p) { return binomial_cdf(3, 300, p); }, 1.0 - c);
    const double low = bisect([](double p) { return binomial_cdf(2, 300, p); }, c);  // P(X ≥ 3) = 1 − P(X ≤ 2)
    EXPECT_NEAR(stats::upper_limit(3, 300, c), up, 1e-12) << c;
    EXPECT_NEAR(stats::lower_limit(3, 300, c), low, 1e-12) << c;
  }
  const stats::Interval three = stats::failure_interval(3, 300);
  EXPECT_NEAR(three.upper, bisect([](double p) { return binomial_cdf(3, 300, p); }, 0.025), 1e-12);
  EXPECT_NEAR(three.lower, bisect([](double p) { return binomial_cdf(2, 300, p); }, 0.975), 1e-12);
  EXPECT_LT(three.lower, 0.01);
  EXPECT_GT(three.upper, 0.01);
  EXPECT_TRUE(std::isnan(stats::upper_limit(0, 0, 0.95)));  // no runs: no limit
  EXPECT_TRUE(std::isnan(stats::upper_limit(1, 10, 1.0)));
  EXPECT_EQ(stats::rate_text(0, 300), "0 [0, 0.012221]");
}

TEST(Statistics, RunsNeededIsTheFewestThatPassAtTheObservedRate) {
  // No failure: n ≥ ln(1 − c)/ln(1 − max) = 298.07 → 299.
  EXPECT_EQ(stats::runs_needed(0, 100, 0.01, 0.95), 299.0);
  EXPECT_LE(stats::upper_limit(0, 299, 0.95), 0.01);
  EXPECT_GT(stats::upper_limit(0, 298, 0.95), 0.01);
  EXPECT_EQ(stats::runs_needed(0, 4, 0.3, 0.95), 9.0);  // ln 0.05 / ln 0.7 = 8.4
  // 1 failure in 100: the fewest N whose limit at N/100 failures is ≤ 0.03.
  const double n = stats::runs_needed(1, 100, 0.03, 0.95);  // 1 of 100: the limit is 0.0466
  EXPECT_EQ(n, 216.0);  // scipy: the least N with beta.ppf(0.95, N/100 + 1, N − N/100) ≤ 0.03
  EXPECT_LE(stats::upper_limit(n / 100.0, n, 0.95), 0.03);
  EXPECT_GT(stats::upper_limit((n - 1.0) / 100.0, n - 1.0, 0.95), 0.03);
  EXPECT_EQ(stats::runs_needed(0, 300, 0.01, 0.95), 300.0);          // met already
  EXPECT_TRUE(std::isinf(stats::runs_needed(5, 100, 0.05, 0.95)));   // the rate itself is at the bound
  EXPECT_TRUE(std::isinf(stats::runs_needed(10, 100, 0.05, 0.95)));  // and above it
}
