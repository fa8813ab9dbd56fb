// Unit-cube designs and distributions (include/slung/sweep/design.hpp):
// moments against closed forms, LHS strata, discrepancy of QMC vs MC,
// Saltelli's A/B/AB_i structure against Boost's Sobol sequence directly.
#include <slung/scenario.hpp>
#include <slung/sweep/design.hpp>

#include <boost/random/sobol.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

using namespace slung::sweep;
using nlohmann::json;

namespace {

struct Moments {
  double mean = 0, var = 0, min = 1e300, max = -1e300;
};

// Draws n values of component 0 from d using the run stream (plain Monte Carlo).
Moments sample(const Distribution& d, std::size_t n, std::uint64_t seed = 42) {
  RunStream rng(seed);
  std::vector<double> x(n);
  for (auto& v : x) {
    double u = rng.uniform();
    v = d.value(&u).get<double>();
  }
  Moments m;
  m.mean = std::accumulate(x.begin(), x.end(), 0.0) / n;
  for (double v : x) {
    m.var += (v - m.mean) * (v - m.mean);
    m.min = std::min(m.min, v);
    m.max = std::max(m.max, v);
  }
  m.var /= (n - 1);
  return m;
}

// Mean within 5 standard errors, variance within 5% (n = 2e5 → σ(var)/var ≈ 0.3-1%).
void expect_moments(const Moments& m, double mean, double var, std::size_t n) {
  EXPECT_NEAR(m.mean, mean, 5.0 * std::sqrt(var / n)) << "mean";
  EXPECT_NEAR(m.var, var, 0.05 * var) << "variance";
}

Distribution parse(const json& j, std::size_t comps = 1, bool vec = false, bool integer = false) {
  return parse_distribution(j, "random.vary.x", comps, vec, integer);
}

constexpr std::size_t kN = 200000;
const double kPi = 3.14159265358979323846;

double phi(double x) { return std::exp(-0.5 * x * x) / std::sqrt(2 * kPi); }
double Phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

}  // namespace

TEST(SplitMix, MatchesReferenceOutput) {
  // Reference: the first outputs of SplitMix64 seeded with 0 (Vigna's splitmix64.c).
  std::uint64_t s = 0;
  EXPECT_EQ(splitmix64(s), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(splitmix64(s), 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(run_seed(0, 0), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(run_seed(0, 1), 0x6E789E6AA1B965F4ULL);
}

TEST(SplitMix, RunSeedIsTheIthOutputAndDependsOnSeedAndIndexOnly) {
  std::uint64_t state = 12345;
  for (std::size_t i = 0; i < 1000; ++i) EXPECT_EQ(run_seed(12345, i), splitmix64(state)) << i;
  EXPECT_NE(run_seed(1, 5), run_seed(2, 5));
  EXPECT_NE(run_seed(1, 5), run_seed(1, 6));
  // Streams of neighbouring runs are uncorrelated.
  RunStream a(run_seed(3, 0)), b(run_seed(3, 1));
  double sab = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) sab += (a.uniform() - 0.5) * (b.uniform() - 0.5);
  EXPECT_NEAR(sab / n, 0.0, 5.0 / 12.0 / std::sqrt(double(n)));
}

TEST(Halton, RadicalInverseKnownValues) {
  EXPECT_DOUBLE_EQ(halton(1, 0), 0.5);
  EXPECT_DOUBLE_EQ(halton(2, 0), 0.25);
  EXPECT_DOUBLE_EQ(halton(3, 0), 0.75);
  EXPECT_DOUBLE_EQ(halton(1, 1), 1.0 / 3);
  EXPECT_DOUBLE_EQ(halton(2, 1), 2.0 / 3);
  EXPECT_DOUBLE_EQ(halton(3, 1), 1.0 / 9);
  EXPECT_DOUBLE_EQ(halton(4, 2), 4.0 / 5);
  EXPECT_DOUBLE_EQ(halton(5, 2), 1.0 / 25);
  UnitDesign h(Method::halton, 2, 10, 0);
  EXPECT_DOUBLE_EQ(h.point(0, 0)[0], 0.5);  // row 0 is index 1: the origin is skipped
  EXPECT_DOUBLE_EQ(h.point(0, 0)[1], 1.0 / 3);
}

TEST(Distribution, UniformMoments) {
  auto d = parse(json::parse(R"({"uniform": [2, 5]})"));
  auto m = sample(d, kN);
  expect_moments(m, 3.5, 0.75, kN);
  EXPECT_GE(m.min, 2.0);
  EXPECT_LT(m.max, 5.0);
}

TEST(Distribution, NormalMoments) {
  auto d = parse(json::parse(R"({"normal": {"mean": 1, "std": 2}})"));
  expect_moments(sample(d, kN), 1.0, 4.0, kN);
}

TEST(Distribution, TruncatedNormalStaysInBoundsWithTruncatedMoments) {
  const double a = -1, b = 2;
  auto d = parse(json::parse(R"({"normal": {"mean": 0, "std": 1, "truncate": [-1, 2]}})"));
  auto m = sample(d, kN);
  EXPECT_GE(m.min, a);
  EXPECT_LE(m.max, b);
  const double Z = Phi(b) - Phi(a);
  const double mean = (phi(a) - phi(b)) / Z;
  const double var = 1 + (a * phi(a) - b * phi(b)) / Z - mean * mean;
  expect_moments(m, mean, var, kN);
  // Far tail truncation (all mass in [3, 4] sigmas) still stays in bounds.
  auto tail = parse(json::parse(R"({"normal": {"mean": 0, "std": 1, "truncate": [3, 4]}})"));
  auto mt = sample(tail, 20000);
  EXPECT_GE(mt.min, 3.0);
  EXPECT_LE(mt.max, 4.0);
}

TEST(Distribution, LognormalMomentsByMuAndByMedian) {
  const double mu = 0.5, s = 0.4;
  auto d = parse(json::parse(R"({"lognormal": {"mu": 0.5, "sigma": 0.4}})"));
  const double mean = std::exp(mu + s * s / 2), var = (std::exp(s * s) - 1) * std::exp(2 * mu + s * s);
  expect_moments(sample(d, kN), mean, var, kN);
  auto dm = parse(json::parse(R"({"lognormal": {"median": 2.0, "sigma": 0.4}})"));
  EXPECT_NEAR(dm.quantile(0, 0.5), 2.0, 1e-12);
  EXPECT_NEAR(dm.a[0], std::log(2.0), 1e-15);
}

TEST(Distribution, LoguniformMoments) {
  auto d = parse(json::parse(R"({"loguniform": [1, 100]})"));
  const double L = std::log(100.0);
  const double mean = 99.0 / L, ex2 = (100.0 * 100.0 - 1.0) / (2 * L);
  auto m = sample(d, kN);
  expect_moments(m, mean, ex2 - mean * mean, kN);
  EXPECT_GE(m.min, 1.0);
  EXPECT_LE(m.max, 100.0);
}

TEST(Distribution, ChoiceFrequencies) {
  auto d = parse(json::parse(R"({"choice": [9, 25, 49, 81]})"), 1, false, true);
  RunStream rng(9);
  std::map<int, int> count;
  const int n = 40000;
  for (int i = 0; i < n; ++i) {
    double u = rng.uniform();
    count[d.value(&u).get<int>()]++;
  }
  ASSERT_EQ(count.size(), 4u);
  for (auto [v, c] : count) EXPECT_NEAR(c, n / 4.0, 5 * std::sqrt(n * 0.25 * 0.75)) << v;
}

TEST(Distribution, IntegerUniformIsDiscreteUniformInclusive) {
  auto d = parse(json::parse(R"({"uniform": [1, 6]})"), 1, false, true);
  RunStream rng(10);
  std::map<std::int64_t, int> count;
  const int n = 60000;
  for (int i = 0; i < n; ++i) {
    double u = rng.uniform();
    const json v = d.value(&u);
    ASSERT_TRUE(v.is_number_integer());
    count[v.get<std::int64_t>()]++;
  }
  ASSERT_EQ(count.size(), 6u);
  EXPECT_EQ(count.begin()->first, 1);
  EXPECT_EQ(count.rbegin()->first, 6);
  for (auto [v, c] : count) EXPECT_NEAR(c, n / 6.0, 5 * std::sqrt(n / 6.0)) << v;
  double u = 0.999999999;
  EXPECT_EQ(d.value(&u).get<int>(), 6);
}

TEST(Distribution, VectorBoundsScalarAndPerComponent) {
  auto d = parse(json::parse(R"({"uniform": [[0, 10, 100], [1, 20, 200]]})"), 3, true);
  double u[3] = {0.5, 0.5, 0.5};
  EXPECT_EQ(d.value(u), json::parse("[0.5, 15.0, 150.0]"));
  auto s = parse(json::parse(R"({"normal": {"mean": [8.2, 7.4, 9], "std": 0.5}})"), 3, true);
  EXPECT_EQ(s.dims(), 3u);
  EXPECT_NEAR(s.value(u)[1].get<double>(), 7.4, 1e-12);
  EXPECT_EQ(parse(json::parse(R"({"choice": [[1,2,3],[4,5,6]]})"), 3, true).dims(), 1u);
}

namespace {
void expect_bad(const json& j, const std::string& needle, std::size_t comps = 1, bool vec = false,
                bool integer = false) {
  try {
    parse(j, comps, vec, integer);
    ADD_FAILURE() << "accepted " << j.dump();
  } catch (const slung::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("random.vary.x"), 1u) << e.what();  // names the path
  }
}
}  // namespace

TEST(Distribution, BadInputNamesPathAndProblem) {
  expect_bad(json::parse(R"({"uniform": [2, 2]})"), "low must be < high");
  expect_bad(json::parse(R"({"uniform": [3, 1]})"), "low must be < high");
  expect_bad(json::parse(R"({"uniform": [1]})"), "expected [low, high]");
  expect_bad(json::parse(R"({"uniform": ["a", 1]})"), "expected a number");
  expect_bad(json::parse(R"({"normal": {"mean": 0, "std": -1}})"), "must be > 0");
  expect_bad(json::parse(R"({"normal": {"mean": 0, "std": 0}})"), "must be > 0");
  expect_bad(json::parse(R"({"normal": {"mean": 0}})"), "missing");
  expect_bad(json::parse(R"({"normal": {"mean": 0, "std": 1, "sd": 2}})"), "unknown key");
  expect_bad(json::parse(R"({"normal": {"mean": 0, "std": 1, "truncate": [1, 0]}})"), "low must be < high");
  expect_bad(json::parse(R"({"loguniform": [0, 1]})"), "positive");
  expect_bad(json::parse(R"({"loguniform": [-2, 1]})"), "positive");
  expect_bad(json::parse(R"({"lognormal": {"median": -1, "sigma": 1}})"), "positive");
  expect_bad(json::parse(R"({"lognormal": {"mu": 0, "sigma": -1}})"), "must be > 0");
  expect_bad(json::parse(R"({"lognormal": {"mu": 0, "median": 1, "sigma": 1}})"), "exactly one");
  expect_bad(json::parse(R"({"choice": []})"), "must not be empty");
  expect_bad(json::parse(R"({"gauss": [0, 1]})"), "unknown distribution");
  expect_bad(json::parse(R"({"uniform": [0, 1], "normal": {}})"), "exactly one");
  expect_bad(json::parse(R"({"uniform": [[0, 0], [1, 1]]})"), "list of 3", 3, true);
  expect_bad(json::parse(R"({"uniform": [[0, 0, 0], [1, 1, 1]]})"), "scalar");
  expect_bad(json::parse(R"({"uniform": [[0, 5, 0], [1, 1, 1]]})"), "component 1", 3, true);
  expect_bad(json::parse(R"({"normal": {"mean": 25, "std": 5}})"), "integer parameter", 1, false, true);
  expect_bad(json::parse(R"({"uniform": [1.5, 6]})"), "integer bounds", 1, false, true);
}

TEST(Lhs, OnePointPerStratumPerDimension) {
  const std::size_t n = 97, d = 5;
  UnitDesign lhs(Method::lhs, d, n, 2024);
  for (std::size_t k = 0; k < d; ++k) {
    std::vector<int> seen(n, 0);
    for (std::size_t r = 0; r < n; ++r) {
      const double u = lhs.point(r, run_seed(77, r))[k];
      ASSERT_GT(u, 0.0);
      ASSERT_LT(u, 1.0);
      seen[static_cast<std::size_t>(u * n)]++;
    }
    for (std::size_t s = 0; s < n; ++s) EXPECT_EQ(seen[s], 1) << "dim " << k << " stratum " << s;
  }
  // The jitter comes from the run stream, the strata from the design seed.
  EXPECT_NE(lhs.point(3, 1)[0], lhs.point(3, 2)[0]);
  EXPECT_EQ(std::floor(lhs.point(3, 1)[0] * n), std::floor(lhs.point(3, 2)[0] * n));
  UnitDesign other(Method::lhs, d, n, 2025);
  int same = 0;
  for (std::size_t r = 0; r < n; ++r)
    same += std::floor(other.point(r, 1)[0] * n) == std::floor(lhs.point(r, 1)[0] * n);
  EXPECT_LT(same, 10);  // a different seed permutes differently
}

TEST(Sobol, RandomAccessEqualsSequentialBoostSequence) {
  const std::size_t d = 4;
  boost::random::sobol seq(d);
  UnitDesign sob(Method::sobol, d, 300, 0);
  for (std::size_t r = 0; r < 300; ++r)
    for (std::size_t k = 0; k < d; ++k) ASSERT_EQ(sob.point(r, 99)[k], double(seq()) * 0x1p-64) << r;
  EXPECT_EQ(sob.point(0, 0)[0], 0.5);  // the zero point is skipped
}

namespace {
std::vector<double> points(const UnitDesign& des, std::uint64_t seed) {
  std::vector<double> x;
  for (std::size_t r = 0; r < des.rows(); ++r) {
    auto p = des.point(r, run_seed(seed, r));
    x.insert(x.end(), p.begin(), p.end());
  }
  return x;
}
}  // namespace

TEST(Discrepancy, SobolAndHaltonBeatMonteCarlo) {
  for (std::size_t d : {2u, 5u}) {
    const std::size_t n = 256;
    const double cd_sobol = centered_l2_discrepancy(points(UnitDesign(Method::sobol, d, n, 0), 0), d);
    const double cd_halton = centered_l2_discrepancy(points(UnitDesign(Method::halton, d, n, 0), 0), d);
    double cd_mc_min = 1e300;
    for (std::uint64_t seed = 1; seed <= 10; ++seed)
      cd_mc_min = std::min(cd_mc_min, centered_l2_discrepancy(points(UnitDesign(Method::monte_carlo, d, n, 0), seed), d));
    EXPECT_LT(cd_sobol, cd_mc_min) << "d = " << d;
    EXPECT_LT(cd_halton, cd_mc_min) << "d = " << d;
  }
}

TEST(Discrepancy, KnownValueOfTheCentredL2Discrepancy) {
  // One point at the centre in d = 1: CD^2 = 13/12 - 2 + 1 = 1/12.
  EXPECT_NEAR(centered_l2_discrepancy({0.5}, 1), std::sqrt(1.0 / 12), 1e-15);
  // A point in a corner is worse than the centre.
  EXPECT_GT(centered_l2_discrepancy({0.0, 0.0}, 2), centered_l2_discrepancy({0.5, 0.5}, 2));
}

TEST(Saltelli, CountAndABiStructure) {
  const std::size_t d = 3, n = 32;
  UnitDesign s(Method::saltelli, d, n, 0);
  ASSERT_EQ(s.rows(), n * (d + 2));
  boost::random::sobol seq(2 * d);
  seq.discard(2 * d);  // point 0 (all 1/2) is skipped: A_0 would equal B_0
  for (std::size_t j = 0; j < n; ++j) {
    std::vector<double> ab(2 * d);
    for (auto& x : ab) x = double(seq()) * 0x1p-64;
    const auto A = s.point(j * (d + 2), 0);
    const auto B = s.point(j * (d + 2) + 1, 0);
    EXPECT_EQ(s.saltelli_sample(j * (d + 2) + 1), j);
    EXPECT_EQ(s.saltelli_block(j * (d + 2) + 1), 1u);
    for (std::size_t k = 0; k < d; ++k) {
      EXPECT_EQ(A[k], ab[k]);
      EXPECT_EQ(B[k], ab[d + k]);
    }
    for (std::size_t i = 1; i <= d; ++i) {
      const auto ABi = s.point(j * (d + 2) + 1 + i, 0);
      EXPECT_EQ(s.saltelli_block(j * (d + 2) + 1 + i), 1 + i);
      for (std::size_t k = 0; k < d; ++k) EXPECT_EQ(ABi[k], k == i - 1 ? B[k] : A[k]) << j << " " << i << " " << k;
    }
  }
}

TEST(MonteCarlo, PointDependsOnTheRunSeedOnly) {
  UnitDesign mc(Method::monte_carlo, 3, 100, 0);
  EXPECT_EQ(mc.point(5, 1234), mc.point(70, 1234));
  EXPECT_NE(mc.point(5, 1234), mc.point(5, 1235));
  UnitDesign mc2(Method::monte_carlo, 3, 10, 99);
  EXPECT_EQ(mc.point(5, 1234), mc2.point(5, 1234));
}

TEST(Method, ParseNamesAndRejectsUnknown) {
  EXPECT_EQ(method_from_string("lhs", "random.method"), Method::lhs);
  EXPECT_EQ(method_from_string("saltelli", "random.method"), Method::saltelli);
  EXPECT_THROW(method_from_string("latin", "random.method"), slung::InputError);
}

// Morris (1991) trajectories: k+1 rows each, row m differs from row m−1 in
// the dimensions of one factor only, by exactly ±Δ = p/(2(p−1)), every factor
// moved once, every coordinate on the grid {0, 1/(p−1), ..., 1}.
void check_morris(const UnitDesign& m, const std::vector<std::size_t>& factor_of_dim) {
  const std::size_t d = m.dims(), k = m.morris_factors(), p = m.morris_levels();
  const double delta = double(p) / (2.0 * (p - 1.0));
  ASSERT_EQ(m.rows(), m.samples() * (k + 1));
  for (std::size_t t = 0; t < m.samples(); ++t) {
    std::vector<int> moved(k, 0);
    std::vector<double> prev;
    for (std::size_t s = 0; s <= k; ++s) {
      const std::size_t row = t * (k + 1) + s;
      EXPECT_EQ(m.morris_trajectory(row), t);
      EXPECT_EQ(m.morris_step(row), s);
      const auto u = m.point(row, 1234 + row);  // the stream seed is not used
      EXPECT_EQ(u, m.point(row, 99));
      for (double x : u) {
        EXPECT_GE(x, 0.0);
        EXPECT_LE(x, 1.0);
        const double l = x * (p - 1.0);
        EXPECT_NEAR(l, std::round(l), 1e-12) << "off the level grid: " << x;
      }
      if (s == 0) {
        EXPECT_EQ(m.morris_factor(row), -1);
        EXPECT_EQ(m.morris_direction(row), 0);
      } else {
        const auto f = m.morris_factor(row);
        ASSERT_GE(f, 0);
        ASSERT_LT(f, std::int64_t(k));
        ++moved[f];
        bool first = true;
        for (std::size_t j = 0; j < d; ++j) {
          if (factor_of_dim[j] == std::size_t(f)) {
            EXPECT_NEAR(std::abs(u[j] - prev[j]), delta, 1e-12) << "t " << t << " step " << s << " dim " << j;
            if (first) {
              EXPECT_EQ(u[j] > prev[j] ? 1 : -1, m.morris_direction(row));
            }
            first = false;
          } else {
            EXPECT_EQ(u[j], prev[j]) << "t " << t << " step " << s << " dim " << j;
          }
        }
      }
      prev = u;
    }
    for (std::size_t f = 0; f < k; ++f) EXPECT_EQ(moved[f], 1) << "trajectory " << t << " factor " << f;
  }
}

TEST(Morris, TrajectoriesMoveOneFactorAtATimeByDelta) {
  for (std::size_t p : {2u, 4u, 6u, 10u}) {
    MorrisOptions o;
    o.levels = p;
    UnitDesign m(Method::morris, 5, 40, 17, o);
    EXPECT_EQ(m.morris_factors(), 5u);
    EXPECT_DOUBLE_EQ(m.morris_delta(), double(p) / (2.0 * (p - 1.0)));
    check_morris(m, {0, 1, 2, 3, 4});
  }
}

TEST(Morris, GroupsMoveTogether) {
  // Campolongo et al. (2007): dims 0, 2 and 3 are group 0, dim 1 group 1, dim 4 group 2
  MorrisOptions o;
  o.factor_of_dim = {0, 1, 0, 0, 2};
  o.factors = 3;
  UnitDesign m(Method::morris, 5, 30, 3, o);
  EXPECT_EQ(m.rows(), 30u * 4);
  check_morris(m, o.factor_of_dim);
}

TEST(Morris, LevelsEquallyLikelyAndDeterministic) {
  // Morris (1991, section 3): with x* uniform on the lower p/2 levels and a random
  // direction, every one of the p levels is equally likely at every step.
  MorrisOptions o;
  o.levels = 4;
  const std::size_t r = 4000, d = 3;
  UnitDesign m(Method::morris, d, r, 5, o);
  std::vector<std::size_t> count(4, 0);
  for (std::size_t row = 0; row < m.rows(); ++row)
    for (double x : m.point(row, 0)) ++count[std::size_t(std::lround(x * 3))];
  const double n = double(m.rows() * d), e = n / 4;
  for (std::size_t l = 0; l < 4; ++l) EXPECT_NEAR(count[l], e, 5 * std::sqrt(e * 0.75)) << "level " << l;
  // the same design from the same seed; another seed gives another
  UnitDesign again(Method::morris, d, r, 5, o), other(Method::morris, d, r, 6, o);
  std::size_t differ = 0;
  for (std::size_t row = 0; row < 200; ++row) {
    EXPECT_EQ(m.point(row, 0), again.point(row, 0));
    EXPECT_EQ(m.morris_factor(row), again.morris_factor(row));
    differ += m.point(row, 0) != other.point(row, 0);
  }
  EXPECT_GT(differ, 100u);
}

TEST(Morris, OddLevelsRefused) {
  MorrisOptions o;
  o.levels = 5;
  EXPECT_THROW(UnitDesign(Method::morris, 2, 4, 0, o), slung::InputError);
  EXPECT_EQ(method_from_string("morris", "random.method"), Method::morris);
}
