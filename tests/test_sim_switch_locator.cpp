// SwitchLocator (include/slung/sim/switch_locator.hpp) against a law with a
// closed form: a mass dropped onto the penalty ground of MODEL.md §1.3,
// F = max(0, −k z − c ż) for z < 0. Free fall to the contact (t₁ = √(2h/g),
// v₁ = −√(2gh)), where the force jumps by c|v₁|, then a damped oscillator
// about z = −mg/k while it compresses. dopri5 over the jump, with and
// without location, against that solution.
#include <slung/sim/stage_operations.hpp>
#include <slung/sim/switch_locator.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace {

using slung::StageState;

constexpr double kG = 9.81, kMass = 1.0, kStiffness = 1e4, kDamping = 20.0;  // ζ = 0.1
constexpr double kDropHeight = 0.05;                                          // m

struct DroppedMass {
  long evals = 0;
  void operator()(const StageState& x, StageState& dxdt, double /*t*/) {
    ++evals;
    const double z = x[0], v = x[1];
    const double contact = z < 0.0 ? std::max(0.0, -kStiffness * z - kDamping * v) : 0.0;
    dxdt[0] = v;
    dxdt[1] = -kG + contact / kMass;
  }
  // The contact starts where −z changes sign (g > 0 exactly where the force is on).
  int switching_count() const { return 1; }
  void switching_functions(const double* x, double* g) const { g[0] = -x[0]; }
  bool switch_jumps_off(int) const { return true; }
};

struct Exact {
  double z, v;
};

// A drop from rest at kDropHeight: free fall until t1, then contact from speed v1 < 0.
struct Drop {
  double z0, v0, t1, v1;
};
Drop from_height() {
  const double t1 = std::sqrt(2.0 * kDropHeight / kG);
  return {kDropHeight, 0.0, t1, -kG * t1};
}
Drop from_ground(double v0) { return {0.0, v0, 0.0, v0}; }  // touching down at t = 0

double contact_time() { return from_height().t1; }

Exact exact(double t, const Drop& d = from_height()) {
  if (t <= d.t1) return {d.z0 + d.v0 * t - 0.5 * kG * t * t, d.v0 - kG * t};
  const double omega = std::sqrt(kStiffness / kMass), zeta = kDamping / (2.0 * std::sqrt(kStiffness * kMass));
  const double wd = omega * std::sqrt(1.0 - zeta * zeta), z_eq = -kMass * kG / kStiffness, tau = t - d.t1;
  const double a = -z_eq, b = (d.v1 + zeta * omega * a) / wd, decay = std::exp(-zeta * omega * tau);
  const double c = std::cos(wd * tau), s = std::sin(wd * tau);
  return {z_eq + decay * (a * c + b * s), decay * ((-zeta * omega * a + wd * b) * c + (-zeta * omega * b - wd * a) * s)};
}

struct Outcome {
  double error = 0.0;  // max(|z − z_exact| , |v − v_exact|) at the end
  long evals = 0, discarded = 0, restarts = 0;
  StageState x;
};

// run.cpp's loop: dense-output dopri5 up to t_end, optionally with the locator.
Outcome drop(double tol, bool locate, double t_end, const Drop& d = from_height()) {
  DroppedMass sys;
  StageState x{d.z0, d.v0};
  auto stepper = slung::make_dopri5_dense(tol, tol, nullptr, nullptr);
  stepper.initialize(x, 0.0, 1e-3);
  Outcome out;
  slung::SwitchLocator<DroppedMass> locator(sys, x.size(), out.restarts);
  while (stepper.current_time() < t_end) {
    stepper.do_step(std::ref(sys));
    if (locate && locator.after_step(stepper)) ++out.discarded;
    if (locate) locator.finish(stepper);
  }
  out.x = StageState(2);
  stepper.calc_state(t_end, out.x);
  const Exact e = exact(t_end, d);
  out.error = std::max(std::abs(out.x[0] - e.z), std::abs(out.x[1] - e.v));
  out.evals = sys.evals;
  return out;
}

const double kEnd = contact_time() + 0.01;  // still compressing: the force has not returned to 0

TEST(SwitchLocator, ExactSolutionHasTheJump) {
  // The closed form itself: continuous at the contact, and the jump in the acceleration is c|v₁|/m.
  const double t1 = contact_time();
  const Exact before = exact(t1), after = exact(t1 + 1e-9);
  EXPECT_NEAR(exact(t1 - 1e-9).v, before.v, 1e-7);
  EXPECT_NEAR(before.z, 0.0, 1e-15);
  EXPECT_NEAR(after.v, before.v, 1e-7);
  EXPECT_NEAR((after.v - before.v) / 1e-9, -kG + kDamping * std::abs(before.v) / kMass, 1e-2);
}

TEST(SwitchLocator, ErrorFollowsTheToleranceOverTheJump) {
  for (double tol : {1e-6, 1e-8, 1e-10}) {
    const Outcome with = drop(tol, true, kEnd);
    std::printf("tol %.0e: located error %.3g (%ld evaluations, %ld discarded steps)\n", tol, with.error, with.evals,
                with.discarded);
    EXPECT_LT(with.error, 10.0 * tol) << "tol " << tol;
    EXPECT_GE(with.discarded, 1) << "the step over the contact must be discarded";
  }
}

TEST(SwitchLocator, LocationBeatsSteppingOverTheJump) {
  for (double tol : {1e-6, 1e-8}) {
    const Outcome with = drop(tol, true, kEnd), without = drop(tol, false, kEnd);
    std::printf("tol %.0e: error %.3g located vs %.3g stepped over (%ld vs %ld evaluations)\n", tol, with.error,
                without.error, with.evals, without.evals);
    EXPECT_LT(with.error * 10.0, without.error) << "tol " << tol;
  }
}

TEST(SwitchLocator, TouchingDownAtTheStart) {
  // The switch at the first step's start (z = 0, falling): crossed at once, no landing step.
  const Drop d = from_ground(-1.0);
  const Outcome with = drop(1e-8, true, 0.01, d), without = drop(1e-8, false, 0.01, d);
  EXPECT_LT(with.error, 10.0 * 1e-8);
  EXPECT_EQ(with.discarded, 1);
  EXPECT_LT(with.error * 10.0, without.error);
}

TEST(SwitchLocator, EvaluationsAddUp) {
  // 1 initial evaluation + 6 per attempted step + 1 per restart counted, also when the run ends right
  // after a switch (a restart then has no next step and must not be counted).
  for (double after : {5e-13, 1e-9, 1e-6, 1e-4, 0.01}) {  // 5e-13: inside the crossing step
    const Outcome with = drop(1e-8, true, contact_time() + after);
    EXPECT_GE(with.restarts, 1) << after;
    EXPECT_EQ((with.evals - 1 - with.restarts) % 6, 0) << "t_end = t1 + " << after;
    EXPECT_LT(with.error, 1e-7) << after;
  }
}

TEST(SwitchLocator, NoSwitchNoChange) {
  // Before the contact the switching function keeps its sign: the locator changes nothing, bit for bit.
  const double t_end = 0.9 * contact_time();
  const Outcome with = drop(1e-8, true, t_end), without = drop(1e-8, false, t_end);
  EXPECT_EQ(with.discarded, 0);
  EXPECT_EQ(with.restarts, 0);
  EXPECT_EQ(with.evals, without.evals);
  EXPECT_EQ(with.x[0], without.x[0]);
  EXPECT_EQ(with.x[1], without.x[1]);
}

}  // namespace
