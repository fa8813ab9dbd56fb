// slung's stepper configuration (StageState, StageAlgebra, StageOperations,
// WeightedErrorChecker without weights; include/slung/sim/stage_operations.hpp) against Boost.Odeint's default one
// (std::vector, range_algebra, default_operations) on a nonlinear system: the
// same dense-output dopri5 and rk4 trajectories, bit for bit, also once a
// stage turns NaN.
#include <slung/sim/stage_operations.hpp>

#include <boost/numeric/odeint.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace {

namespace odeint = boost::numeric::odeint;
using Vec = slung::StageState;
using Std = std::vector<double>;

// A chain of 13 coupled pendulums (26 states: not a multiple of the vector
// width, so the kernels' tails run too), driven, with some damping.
constexpr int kN = 13;
template <class X>
void chain(const X& x, X& dxdt, double t) {
  for (int i = 0; i < kN; ++i) {
    const double left = i > 0 ? x[2 * (i - 1)] : 0.0, right = i + 1 < kN ? x[2 * (i + 1)] : 0.0;
    dxdt[2 * i] = x[2 * i + 1];
    dxdt[2 * i + 1] = -std::sin(x[2 * i]) + 0.5 * (left + right - 2.0 * x[2 * i]) - 0.05 * x[2 * i + 1] +
                      (i == 0 ? 0.3 * std::cos(1.3 * t) : 0.0);
  }
}

template <class X>
X start() {
  X x(2 * kN);
  for (int i = 0; i < 2 * kN; ++i) x[i] = 0.1 * std::sin(1.0 + i);
  return x;
}

using SlungRk4 = slung::Rk4Stepper;

TEST(StageOperations, DenseOutputDopri5MatchesOdeintDefaultBitForBit) {
  auto ours = slung::make_dopri5_dense(1e-8, 1e-8, nullptr, nullptr);
  auto theirs = odeint::make_dense_output(1e-8, 1e-8, odeint::runge_kutta_dopri5<Std>());
  ours.initialize(start<Vec>(), 0.0, 0.01);
  theirs.initialize(start<Std>(), 0.0, 0.01);
  Vec a(2 * kN);
  Std b(2 * kN);
  int steps = 0;
  for (int k = 1; k <= 200; ++k) {
    const double t = 0.1 * k;
    while (ours.current_time() < t) {
      ours.do_step(chain<Vec>);
      theirs.do_step(chain<Std>);
      ++steps;
      ASSERT_EQ(ours.current_time(), theirs.current_time()) << "step " << steps;
      ASSERT_EQ(ours.current_time_step(), theirs.current_time_step()) << "step " << steps;
    }
    ours.calc_state(t, a);
    theirs.calc_state(t, b);
    for (int i = 0; i < 2 * kN; ++i) ASSERT_EQ(a[i], b[i]) << "t " << t << " entry " << i;
  }
  EXPECT_GT(steps, 100);  // the step control had something to do
}

TEST(StageOperations, InPlaceRk4MatchesOdeintDefaultBitForBit) {
  SlungRk4 ours;
  odeint::runge_kutta4<Std> theirs;
  Vec a = start<Vec>();
  Std b = start<Std>();
  for (int k = 0; k < 2000; ++k) {
    ours.do_step(chain<Vec>, a, 0.01 * k, 0.01);
    theirs.do_step(chain<Std>, b, 0.01 * k, 0.01);
  }
  for (int i = 0; i < 2 * kN; ++i) ASSERT_EQ(a[i], b[i]) << "entry " << i;
  EXPECT_GT(std::abs(a[0] - start<Vec>()[0]), 1e-3);  // it moved
}

// The error norm: range_algebra skips NaN entries (std::max from 0); Eigen's
// lpNorm<Infinity> would return NaN (NaN first) or hide the maximum (NaN second).
TEST(StageAlgebra, NormSkipsNanLikeRangeAlgebra) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int at : {0, 1, 2, 7, 25}) {
    Vec e(26, 0.25);
    Std s(26, 0.25);
    e[7] = s[7] = -2.0;
    e[at] = s[at] = nan;
    const double ours = slung::StageAlgebra::norm_inf(e), theirs = odeint::range_algebra::norm_inf(s);
    EXPECT_EQ(ours, theirs) << "NaN at " << at;
    EXPECT_EQ(ours, at == 7 ? 0.25 : 2.0) << "NaN at " << at;
  }
}

// Past t = 1 one entry's derivative is NaN (sqrt(1 − t)): the first stage
// beyond it puts NaN into the error estimate of that entry, and the steppers'
// NaN handling (error norm, step acceptance) must still be odeint's default.
template <class X>
void runs_into_nan(const X& x, X& dxdt, double t) {
  chain(x, dxdt, t);
  dxdt[1] += std::sqrt(1.0 - t);
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST(StageOperations, DenseOutputDopri5MatchesOdeintDefaultAfterANanStage) {
  auto ours = slung::make_dopri5_dense(1e-8, 1e-8, nullptr, nullptr);
  auto theirs = odeint::make_dense_output(1e-8, 1e-8, odeint::runge_kutta_dopri5<Std>());
  ours.initialize(start<Vec>(), 0.0, 0.01);
  theirs.initialize(start<Std>(), 0.0, 0.01);
  bool saw_nan = false;
  for (int step = 0; step < 200 && ours.current_time() < 2.0; ++step) {
    ours.do_step(runs_into_nan<Vec>);
    theirs.do_step(runs_into_nan<Std>);
    ASSERT_TRUE(same_bits(ours.current_time(), theirs.current_time())) << "step " << step;
    ASSERT_TRUE(same_bits(ours.current_time_step(), theirs.current_time_step())) << "step " << step;
    for (int i = 0; i < 2 * kN; ++i) {
      ASSERT_TRUE(same_bits(ours.current_state()[i], theirs.current_state()[i])) << "step " << step << " entry " << i;
      saw_nan = saw_nan || std::isnan(ours.current_state()[i]);
    }
  }
  EXPECT_TRUE(saw_nan) << "t = " << ours.current_time() << " x1 = " << ours.current_state()[1];  // it reached the NaN region
}

}  // namespace
