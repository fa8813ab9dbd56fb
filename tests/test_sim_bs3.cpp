// The default stepper, Bogacki–Shampine 3(2) (MODEL.md §7), against laws it
// must obey: third order at fixed steps and a second-order error estimate
// (on the harmonic oscillator, whose solution is known); exact on a cubic
// (quadrature of order 3 and a cubic Hermite dense output); and, where the
// step is bounded by stability, the PI step control keeps rejections rare.
#include <slung/sim/stage_operations.hpp>

#include <boost/numeric/odeint.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace {

using slung::StageState;
namespace odeint = boost::numeric::odeint;

StageState vec(std::initializer_list<double> v) { return StageState(v); }

// x'' = -x: x = cos t, v = -sin t.
void oscillator(const StageState& x, StageState& dxdt, double) { dxdt = vec({x[1], -x[0]}); }

// Global error at t = 2 with n equal steps, and the largest error estimate of a step.
std::pair<double, double> fixed_steps(int n) {
  slung::Bs3Stepper st;
  StageState x = vec({1.0, 0.0}), err(2);
  const double h = 2.0 / n;
  double est = 0.0;
  for (int k = 0; k < n; ++k) {
    st.do_step(oscillator, x, k * h, h, err);
    for (double e : err) est = std::max(est, std::abs(e));
  }
  return {std::max(std::abs(x[0] - std::cos(2.0)), std::abs(x[1] + std::sin(2.0))), est};
}

TEST(Bs3, ThirdOrderWithASecondOrderEstimate) {
  std::vector<double> e, est;
  for (int n : {20, 40, 80, 160}) {
    const auto [global, estimate] = fixed_steps(n);
    std::printf("n = %d: global error %.3e, largest step estimate %.3e\n", n, global, estimate);
    e.push_back(global);
    est.push_back(estimate);
  }
  for (std::size_t k = 1; k < e.size(); ++k) {
    EXPECT_NEAR(std::log2(e[k - 1] / e[k]), 3.0, 0.15) << k;     // global error O(h^3)
    EXPECT_NEAR(std::log2(est[k - 1] / est[k]), 3.0, 0.15) << k;  // local estimate O(h^3) (embedded order 2)
  }
}

// x' = 3 t^2 from x(0) = 0: x = t^3, which an order-3 quadrature and a cubic
// interpolant both represent exactly, so steps and dense output carry
// rounding only.
TEST(Bs3, ExactOnACubicAtEveryStepAndBetween) {
  auto cubic = [](const StageState&, StageState& dxdt, double t) { dxdt = vec({3.0 * t * t}); };
  auto dense = slung::make_bs3_dense(1e-8, 1e-8, nullptr, nullptr);
  dense.initialize(vec({0.0}), 0.0, 0.3);
  StageState x(1);
  int steps = 0;
  while (dense.current_time() < 3.0) {
    dense.do_step(cubic);
    ++steps;
    const double t0 = dense.previous_time(), t1 = dense.current_time();
    for (double th : {0.0, 0.25, 0.5, 0.9, 1.0}) {
      const double t = t0 + th * (t1 - t0);
      dense.calc_state(t, x);
      EXPECT_NEAR(x[0], t * t * t, 1e-12 * std::max(1.0, t * t * t)) << t;
    }
  }
  EXPECT_GT(steps, 1);
}

// x' = -500 (x - cos t): the step is held at bs3's stability limit
// (|h λ| ≈ 2.5, h ≈ 5 ms) long after the transient. odeint's own
// controller, which shrinks a 3(2) step by err^-1 and grows it only below
// err = 0.5, rejects in a sawtooth there; the PI controller must not.
TEST(Bs3, PiControlKeepsRejectionsRareAtTheStabilityLimit) {
  auto stiff = [](const StageState& x, StageState& dxdt, double t) { dxdt = vec({-500.0 * (x[0] - std::cos(t))}); };
  auto count = [&](auto dense, long& rejected) {
    dense.initialize(vec({0.0}), 0.0, 1e-3);
    long accepted = 0;
    while (dense.current_time() < 10.0) {
      dense.do_step(stiff);  // one accepted step after any rejected attempts
      ++accepted;
    }
    StageState x(1);
    dense.calc_state(10.0, x);
    // Quasi-static solution x ≈ cos t + sin t / 500, within the tolerance.
    EXPECT_NEAR(x[0], std::cos(10.0) + std::sin(10.0) / 500.0, 1e-4);
    return accepted + rejected;
  };
  long pi_rejected = 0, odeint_rejected = 0;
  const long pi_attempts = count(slung::make_bs3_dense(1e-6, 1e-6, nullptr, &pi_rejected), pi_rejected);
  const long odeint_attempts = count(
      slung::make_dense<slung::Bs3Stepper, slung::CountingStepAdjuster>(1e-6, 1e-6, nullptr, &odeint_rejected),
      odeint_rejected);
  std::printf("PI: %ld of %ld attempts rejected; odeint's controller: %ld of %ld\n", pi_rejected, pi_attempts,
              odeint_rejected, odeint_attempts);
  EXPECT_LT(static_cast<double>(pi_rejected), 0.08 * static_cast<double>(pi_attempts));
  EXPECT_GT(static_cast<double>(odeint_rejected), 0.3 * static_cast<double>(odeint_attempts));
  EXPECT_LT(pi_attempts, odeint_attempts);
}

}  // namespace
