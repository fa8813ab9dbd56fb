// The NLopt wrapper on functions with known optima; a candidate's figures.
#include <slung/tune/optimizer.hpp>
#include <slung/tune/tune.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <stdexcept>

using namespace slung::tune;

namespace {

Variable var(const std::string& name, double lo, double hi, double start, bool log = false, bool integer = false) {
  Variable v;
  v.path = name;
  v.lower = lo;
  v.upper = hi;
  v.start = start;
  v.log_scale = log;
  v.integer = integer;
  return v;
}

Options opts(Algorithm a, std::size_t evals, double xtol = 1e-7) {
  Options o;
  o.algorithm = a;
  o.max_evaluations = evals;
  o.xtol = xtol;
  o.seed = 3;
  return o;
}

// (x-0.3)^2 + (y+0.7)^2 on [-1, 1] x [0, 2]: the box cuts off y = -0.7, so
// the optimum is (0.3, 0) on the bound y = 0, f = 0.49.
Evaluation quadratic(const std::vector<double>& x) {
  return {std::pow(x[0] - 0.3, 2) + std::pow(x[1] + 0.7, 2), {}};
}

// Rosenbrock around (1, 1), with the variables in log scale on [0.1, 10].
Evaluation rosenbrock(const std::vector<double>& x) {
  return {100 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1 - x[0], 2), {}};
}

// min x + y subject to x² + y² ≤ 1 (as x² + y² − 1 ≤ 0) on [-2, 2]²: the
// optimum (−1/√2, −1/√2) sits on the constraint, f = −√2.
Evaluation disc(const std::vector<double>& x) { return {x[0] + x[1], {x[0] * x[0] + x[1] * x[1] - 1.0}}; }

}  // namespace

TEST(TuneOptimizer, UnitMapRoundTrips) {
  const Variable lin = var("a", -2, 6, 0);
  const Variable lg = var("b", 0.01, 100, 1, true);
  EXPECT_DOUBLE_EQ(to_value(lin, 0.25), 0.0);
  EXPECT_DOUBLE_EQ(to_value(lg, 0.5), 1.0);  // geometric middle
  EXPECT_NEAR(to_unit(lg, 10.0), 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(to_unit(lin, 100.0), 1.0);  // clamped
}

TEST(TuneOptimizer, BoundConstrainedQuadraticEveryLocalMethod) {
  for (Algorithm a : {Algorithm::cobyla, Algorithm::bobyqa, Algorithm::sbplx}) {
    const Result r = minimize({var("x", -1, 1, -0.9), var("y", 0, 2, 1.5)}, 0, quadratic, opts(a, 400));
    SCOPED_TRACE(to_string(a));
    const auto& b = r.points[r.best];
    EXPECT_NEAR(b[0], 0.3, 1e-3);
    EXPECT_NEAR(b[1], 0.0, 1e-3);
    EXPECT_NEAR(r.values[r.best].objective, 0.49, 1e-5);
    EXPECT_TRUE(r.best_feasible);
    EXPECT_LE(r.calls, 400u);
    for (const auto& p : r.points) {  // never outside the box
      EXPECT_GE(p[0], -1.0);
      EXPECT_LE(p[0], 1.0);
      EXPECT_GE(p[1], 0.0);
      EXPECT_LE(p[1], 2.0);
    }
  }
}

TEST(TuneOptimizer, RosenbrockInLogScaledVariables) {
  const Result r = minimize({var("x", 0.1, 10, 3, true), var("y", 0.1, 10, 0.2, true)}, 0, rosenbrock,
                            opts(Algorithm::sbplx, 4000, 1e-9));
  EXPECT_NEAR(r.points[r.best][0], 1.0, 1e-2);
  EXPECT_NEAR(r.points[r.best][1], 1.0, 2e-2);
  EXPECT_LT(r.values[r.best].objective, 1e-4);
}

TEST(TuneOptimizer, ConstrainedOptimumOnTheConstraintCobyla) {
  const Result r = minimize({var("x", -2, 2, 1.5), var("y", -2, 2, 1.5)}, 1, disc, opts(Algorithm::cobyla, 500));
  ASSERT_TRUE(r.best_feasible);
  EXPECT_NEAR(r.points[r.best][0], -1 / std::sqrt(2.0), 1e-3);
  EXPECT_NEAR(r.points[r.best][1], -1 / std::sqrt(2.0), 1e-3);
  EXPECT_NEAR(r.values[r.best].objective, -std::sqrt(2.0), 1e-4);
  EXPECT_NEAR(r.values[r.best].constraints[0], 0.0, 1e-3);  // active
}

TEST(TuneOptimizer, ConstrainedWithPenaltyAndGlobalMethods) {
  for (Algorithm a : {Algorithm::sbplx, Algorithm::isres, Algorithm::crs2}) {
    SCOPED_TRACE(to_string(a));
    Options o = opts(a, 3000, 1e-6);
    o.penalty = 100;
    const Result r = minimize({var("x", -2, 2, 1.5), var("y", -2, 2, 1.5)}, 1, disc, o);
    ASSERT_TRUE(r.best_feasible);
    EXPECT_NEAR(r.values[r.best].objective, -std::sqrt(2.0), 1e-2);
  }
}

TEST(TuneOptimizer, InfeasibleStartReachesFeasiblePoint) {
  // Feasible only for x ≥ 1.5 (of [0, 2]); the start 0.1 is not.
  const auto p = [](const std::vector<double>& x) { return Evaluation{x[0] * x[0] + x[1] * x[1], {1.5 - x[0]}}; };
  const Result r = minimize({var("x", 0, 2, 0.1), var("y", -1, 1, 0.5)}, 1, p, opts(Algorithm::cobyla, 300));
  EXPECT_FALSE(feasible(r.values[0]));
  ASSERT_TRUE(r.best_feasible);
  EXPECT_NEAR(r.points[r.best][0], 1.5, 1e-3);
}

TEST(TuneOptimizer, IntegerVariablesTakeWholeValuesAndEachOnce) {
  // (n − 7.4)² + (x − 0.5)² with n an integer in [1, 20]: the optimum n = 7.
  std::size_t calls = 0;
  const auto p = [&](const std::vector<double>& x) {
    ++calls;
    return Evaluation{std::pow(x[0] - 7.4, 2) + std::pow(x[1] - 0.5, 2), {}};
  };
  Options o = opts(Algorithm::isres, 1500, 1e-6);
  const Result r = minimize({var("n", 1, 20, 15, false, true), var("x", 0, 1, 0.9)}, 0, p, o);
  EXPECT_EQ(r.points[r.best][0], 7.0);
  EXPECT_NEAR(r.points[r.best][1], 0.5, 1e-2);
  std::set<std::vector<double>> distinct;
  for (const auto& pt : r.points) {
    EXPECT_EQ(pt[0], std::round(pt[0]));
    distinct.insert(pt);
  }
  EXPECT_EQ(distinct.size(), r.points.size());  // the problem saw every point once
  EXPECT_EQ(calls, r.points.size());
  EXPECT_LT(r.points.size(), r.calls);  // NLopt asked for repeated points too
  EXPECT_EQ(r.phase.front(), 0);
  EXPECT_EQ(r.phase.back(), 1);  // refined by COBYLA after the global phase
}

TEST(TuneOptimizer, SameSeedSameSequenceAndStartIsExact) {
  Options o = opts(Algorithm::isres, 200);
  const Result a = minimize({var("x", 0.1, 10, 0.3, true), var("y", 0.1, 10, 7, true)}, 0, rosenbrock, o);
  const Result b = minimize({var("x", 0.1, 10, 0.3, true), var("y", 0.1, 10, 7, true)}, 0, rosenbrock, o);
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.points[0], (std::vector<double>{0.3, 7.0}));  // the start itself, bit for bit
  o.seed = 4;
  const Result c = minimize({var("x", 0.1, 10, 0.3, true), var("y", 0.1, 10, 7, true)}, 0, rosenbrock, o);
  EXPECT_NE(a.points, c.points);
}

TEST(TuneOptimizer, NaNObjectiveAndConstraintsAreWorseThanAnyNumber) {
  // Undefined (NaN) left of 0.25, where the search starts: it must move
  // right (a first step of 0.2 reaches numbers), to the optimum at 0.8.
  const auto p = [](const std::vector<double>& x) {
    const double f = x[0] < 0.25 ? std::nan("") : std::pow(x[0] - 0.8, 2);
    return Evaluation{f, {x[0] < 0.2 ? std::nan("") : -1.0}};
  };
  const Result r = minimize({var("x", 0, 1, 0.1), var("y", 0, 1, 0.5)}, 1, p, opts(Algorithm::cobyla, 300));
  EXPECT_TRUE(std::isnan(r.values[0].objective));
  EXPECT_FALSE(feasible(r.values[0]));  // a NaN constraint is violated
  ASSERT_TRUE(r.best_feasible);
  EXPECT_NEAR(r.points[r.best][0], 0.8, 1e-3);
}

TEST(TuneOptimizer, BudgetStopAndErrors) {
  std::size_t n = 0;
  const Result r = minimize({var("x", -1, 1, -0.9), var("y", 0, 2, 1.5)}, 0, quadratic, opts(Algorithm::cobyla, 7));
  EXPECT_EQ(r.calls, 7u);
  EXPECT_EQ(r.stop_reason, "evaluations");
  const Result s = minimize({var("x", -1, 1, -0.9), var("y", 0, 2, 1.5)}, 0, quadratic, opts(Algorithm::cobyla, 100),
                            [&] { return ++n > 3; });
  EXPECT_EQ(s.points.size(), 3u);
  EXPECT_EQ(s.stop_reason, "stopped");
  const auto throwing = [](const std::vector<double>&) -> Evaluation { throw std::domain_error("boom"); };
  EXPECT_THROW(minimize({var("x", 0, 1, 0.5)}, 0, throwing, opts(Algorithm::cobyla, 10)), std::domain_error);
  EXPECT_THROW(minimize({var("x", 1, 0, 0.5)}, 0, quadratic, opts(Algorithm::cobyla, 10)), std::invalid_argument);
  EXPECT_THROW(minimize({var("x", 0, 1, 0.5)}, 0, quadratic, opts(Algorithm::bobyqa, 10)), std::invalid_argument);
  EXPECT_THROW(minimize({var("x", 0, 1, 2)}, 0, quadratic, opts(Algorithm::cobyla, 10)), std::invalid_argument);
  const auto wrong = [](const std::vector<double>&) { return Evaluation{0.0, {1.0, 2.0}}; };
  EXPECT_THROW(minimize({var("x", 0, 1, 0.5)}, 1, wrong, opts(Algorithm::cobyla, 10)), std::logic_error);
}

// NLopt's own limits (tune::nlopt_limit_broken) refuse before any point, at
// the edge where NLopt itself starts refusing: bobyqa's first step 0.5 runs,
// just above it is refused; crs2 with n + 1 points runs, with n is refused.
TEST(TuneOptimizer, NLoptLimitsRefuseBeforeAnyPointAndOnlyBeyondTheEdge) {
  const std::vector<Variable> two{var("x", -1, 1, -0.9), var("y", 0, 2, 1.5)};
  std::size_t calls = 0;
  const auto counted = [&](const std::vector<double>& x) {
    ++calls;
    return quadratic(x);
  };
  const auto runs = [&](const Options& o) {
    const Result r = minimize(two, 0, counted, o);
    EXPECT_GT(r.points.size(), 1u);
    EXPECT_EQ(r.stop_reason.find("invalid"), std::string::npos) << r.stop_reason;
  };
  const auto refused = [&](const Options& o, const std::string& key, const std::string& limit) {
    calls = 0;
    try {
      (void)minimize(two, 0, counted, o);
      ADD_FAILURE() << key << " was not refused";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(limit), std::string::npos) << e.what();
    }
    EXPECT_EQ(calls, 0u);
  };
  Options b = opts(Algorithm::bobyqa, 12);
  b.initial_step = 0.5;
  runs(b);
  for (const double step : {0.5000001, 1.0}) {
    b.initial_step = step;
    refused(b, "initial_step", "0.5");
  }
  Options c = opts(Algorithm::crs2, 12);
  c.population = 3;
  runs(c);
  for (const std::size_t pop : {1u, 2u}) {
    c.population = pop;
    refused(c, "population", "= 3");
  }
  c.population = 0;  // NLopt's default, 10 (n + 1)
  runs(c);
}

// ---- the figures of a candidate (tune.hpp), on rows made by hand

namespace {
slung::io::ResultRow row(slung::RunStatus st, double tracking, double tension) {
  slung::io::ResultRow r;
  r.status = st;
  r.metrics = {tracking, tension};
  r.uub = {st == slung::RunStatus::ok ? 1.0 : 0.0};
  return r;
}
}  // namespace

TEST(TuneFigures, StatisticsOverTheInnerRunsAndTheScaledViolation) {
  slung::io::Columns cols;
  cols.metrics = {{"tracking_settled_max", "m", ""}, {"tension_max", "N", ""}};
  cols.uub = {{"conditions_hold", "1", ""}};
  slung::tune::TuneSpec t;
  t.objective.metric = "tracking_settled_max";
  t.objective.statistic.kind = slung::stats::Statistic::Kind::max;
  t.objective.ok_runs_only = true;
  slung::sweep::Expectation fr, tension, cond;
  fr.metric = "failure_rate";
  fr.bound.max = 0.3;
  tension.metric = "tension_max";
  tension.statistic.kind = slung::stats::Statistic::Kind::quantile;
  tension.statistic.param = 0.5;
  tension.bound.max = 20;
  cond.metric = "uub.conditions_hold";
  cond.statistic.kind = slung::stats::Statistic::Kind::min;
  cond.bound.min = 1;
  t.constraints = {fr, tension, cond};
  const std::vector<slung::io::ResultRow> rows = {row(slung::RunStatus::ok, 0.1, 10), row(slung::RunStatus::ok, 0.3, 30),
                                                  row(slung::RunStatus::collided, 9.0, 18),
                                                  row(slung::RunStatus::ok, 0.2, 12)};
  const slung::tune::Figures f = slung::tune::evaluate(t, rows, cols);
  EXPECT_EQ(f.objective, 0.3);  // ok runs only: the collided run's 9 is left out
  EXPECT_EQ(f.constraints[0], 0.25);
  EXPECT_EQ(f.constraints[1], 15.0);  // median of 10, 12, 18, 30
  EXPECT_EQ(f.constraints[2], 0.0);
  EXPECT_FALSE(f.feasible);  // the conditions fail in the collided run
  EXPECT_EQ(f.not_ok, 1u);
  using slung::tune::scaled_violation;
  EXPECT_DOUBLE_EQ(scaled_violation(tension.bound, 25.0), 0.25);  // (25 − 20) / 20
  EXPECT_DOUBLE_EQ(scaled_violation(tension.bound, 15.0), -0.25);
  EXPECT_DOUBLE_EQ(scaled_violation(fr.bound, 0.5), 0.2);  // |bound| < 1: not scaled
  EXPECT_DOUBLE_EQ(scaled_violation(cond.bound, 0.0), 1.0);
  EXPECT_TRUE(std::isnan(scaled_violation(cond.bound, std::nan(""))));
}
