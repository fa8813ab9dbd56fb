// The boundary search on ok/failed answers alone (include/slung/boundary/boundary.hpp
// Search): against edges known by construction and against a dense grid of
// the same resolution, a non-monotone axis, and the run budget.
#include <slung/boundary/boundary.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

namespace {

using slung::boundary::PointResult;
using slung::boundary::Probe;
using slung::boundary::Search;

using Fails = std::function<bool(std::size_t point, double x)>;

std::vector<PointResult> search(std::size_t points, double lo, double hi, std::size_t scan, double tol, const Fails& fails,
                                std::size_t* rounds = nullptr) {
  Search s(points, lo, hi, scan, tol);
  std::size_t n = 0;
  for (std::vector<Probe> probes = s.next(); !probes.empty(); probes = s.next(), ++n) {
    std::vector<bool> answers;
    for (const Probe& p : probes) {
      EXPECT_GE(p.value, lo);
      EXPECT_LE(p.value, hi);
      answers.push_back(fails(p.point, p.value));
    }
    s.tell(answers);
  }
  EXPECT_TRUE(s.done());
  if (rounds) *rounds = n;
  return s.results();
}

// The bracket of a dense grid lo + k·tol: its last ok and first failed values.
std::pair<double, double> dense_grid_edge(double lo, double hi, double tol, const std::function<bool(double)>& fails) {
  double last_ok = NAN;
  for (double x = lo; x <= hi + 1e-12; x += tol) {
    if (fails(x)) return {last_ok, x};
    last_ok = x;
  }
  return {last_ok, NAN};
}

TEST(BoundarySearch, BracketsAMonotoneEdgeAsADenseGridDoesWithATenthOfItsRuns) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> edge_at(0.11, 0.79);
  const double lo = 0.1, hi = 0.8, tol = 0.002;
  const std::size_t dense_runs = static_cast<std::size_t>(std::floor((hi - lo) / tol)) + 1;  // 351
  std::vector<double> edges(40);
  for (double& e : edges) e = edge_at(rng);
  const auto results = search(edges.size(), lo, hi, 21, tol, [&](std::size_t p, double x) { return x > edges[p]; });
  for (std::size_t p = 0; p < edges.size(); ++p) {
    const PointResult& r = results[p];
    SCOPED_TRACE("edge " + std::to_string(edges[p]));
    ASSERT_TRUE(r.monotone());
    ASSERT_EQ(r.changes, 1u);
    EXPECT_LE(r.last_ok, edges[p]);
    EXPECT_GT(r.first_failed, edges[p]);
    EXPECT_LE(r.first_failed - r.last_ok, tol);
    const auto [g_ok, g_failed] = dense_grid_edge(lo, hi, tol, [&](double x) { return x > edges[p]; });
    EXPECT_LT(r.last_ok, g_failed);  // the two brackets overlap: both hold the edge
    EXPECT_LT(g_ok, r.first_failed);
    EXPECT_LE(r.runs * 10, dense_runs) << r.runs << " runs";
  }
}

TEST(BoundarySearch, FlagsANonMonotoneAxisAndBisectsEveryChange) {
  // Fails in [0.30, 0.35] and from 0.6 up: three changes, the lowest failure at 0.30.
  const auto fails = [](std::size_t, double x) { return (x >= 0.30 && x <= 0.35) || x >= 0.6; };
  const auto results = search(1, 0.1, 0.8, 36, 0.001, fails);  // scan step 0.02 sees the island
  const PointResult& r = results[0];
  EXPECT_FALSE(r.monotone());
  ASSERT_EQ(r.changes, 3u);
  ASSERT_EQ(r.brackets.size(), 3u);
  const double truth[3] = {0.30, 0.35, 0.6};
  const int direction[3] = {1, -1, 1};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(r.brackets[k].direction, direction[k]);
    EXPECT_LE(r.brackets[k].lo, truth[k]);
    EXPECT_GE(r.brackets[k].hi, truth[k]);
    EXPECT_LE(r.brackets[k].hi - r.brackets[k].lo, 0.001);
  }
  EXPECT_LT(r.last_ok, 0.30);
  EXPECT_GE(r.first_failed, 0.30);
  EXPECT_LE(r.first_failed - r.last_ok, 0.001);
}

TEST(BoundarySearch, AnIslandNarrowerThanTheScanStepIsNotSeen) {
  // The scan's resolution is part of the answer: 0.05 apart, a failure in (0.31, 0.33) falls between.
  const auto fails = [](std::size_t, double x) { return (x > 0.31 && x < 0.33) || x > 0.7; };
  const PointResult r = search(1, 0.1, 0.8, 15, 0.001, fails)[0];
  EXPECT_EQ(r.changes, 1u);
  EXPECT_GT(r.first_failed, 0.7);
}

TEST(BoundarySearch, FailingBelowAValueAndNeverOrAlwaysFailing) {
  const auto results = search(3, 0.0, 1.0, 11, 0.01, [](std::size_t p, double x) {
    return p == 0 ? x < 0.437 : p == 1 ? false : true;
  });
  const PointResult& below = results[0];
  EXPECT_TRUE(below.monotone());
  ASSERT_EQ(below.brackets.size(), 1u);
  EXPECT_EQ(below.brackets[0].direction, -1);
  EXPECT_LE(below.brackets[0].lo, 0.437);
  EXPECT_GE(below.brackets[0].hi, 0.437);
  EXPECT_TRUE(std::isnan(below.last_ok));  // the range's low end fails
  EXPECT_EQ(below.first_failed, 0.0);
  EXPECT_TRUE(std::isnan(results[1].first_failed));
  EXPECT_EQ(results[1].last_ok, 1.0);
  EXPECT_EQ(results[1].runs, 11u);  // a scan and nothing to bisect
  EXPECT_TRUE(std::isnan(results[2].last_ok));
  EXPECT_EQ(results[2].changes, 0u);
}

TEST(BoundarySearch, StaysWithinTheRunsItAnnouncesEvenWhenEveryScanIntervalChanges) {
  // Alternating fails at every scan value: (scan − 1) changes, each bisected.
  const double lo = 0.0, hi = 1.0, tol = 1e-3;
  const std::size_t scan = 11;
  slung::boundary::BoundarySpec spec;
  spec.lo = lo;
  spec.hi = hi;
  spec.tolerance = tol;
  spec.scan = scan;
  const auto fails = [](std::size_t, double x) { return static_cast<long>(std::floor(x * 10 + 0.05)) % 2 == 1; };
  std::size_t rounds = 0;
  const PointResult r = search(1, lo, hi, scan, tol, fails, &rounds)[0];
  EXPECT_EQ(r.changes, scan - 1);
  EXPECT_EQ(r.runs, scan + (scan - 1) * spec.bisection_steps());  // the bound max_runs() announces, met
  EXPECT_EQ(rounds, 1 + spec.bisection_steps());
  EXPECT_EQ(spec.bisection_steps(), 7u);  // 0.1 / 2^7 = 0.00078 ≤ 0.001 < 0.1 / 2^6
}

TEST(BoundarySearch, AnswersOfTheWrongLengthAreRefused) {
  Search s(2, 0.0, 1.0, 5, 0.1);
  const auto probes = s.next();
  EXPECT_EQ(probes.size(), 10u);
  EXPECT_THROW(s.tell(std::vector<bool>(9, false)), std::invalid_argument);
}

}  // namespace
