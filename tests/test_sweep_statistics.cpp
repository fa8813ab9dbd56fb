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

TEST(Statistics, FailureRateCountsEveryStatusButOk) {
  using S = slung::RunStatus;
  EXPECT_EQ(stats::failure_rate({S::ok, S::ok, S::collided, S::ok}), 0.25);
  EXPECT_EQ(stats::failure_rate({S::ok, S::not_run, S::diverged, S::timeout}), 0.75);
  EXPECT_EQ(stats::failure_rate({S::ok}), 0.0);
  EXPECT_TRUE(std::isnan(stats::failure_rate({})));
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
