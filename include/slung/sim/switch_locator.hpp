#pragma once
/// \file switch_locator.hpp
/// Event location for the dense-output dopri5 of MODEL.md §7 at the plant's
/// switching surfaces (§1.2 taut/slack cables, §1.3 ground contact), where
/// the right-hand side is discontinuous. docs/DECISIONS.md "Speed" has the
/// measurements.
#include <boost/math/tools/toms748_solve.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace slung {

/// Locates the switches of a piecewise-smooth system: the surfaces g_k(x) = 0
/// where its right-hand side jumps (for slung, Plant::switching_functions: a
/// cable going taut, a body touching the ground; MODEL.md §1.2, §1.3). An
/// explicit Runge–Kutta step over a jump commits an error of the order of
/// the jump times the step (its error estimate is then O(h), not O(h⁵)), and
/// the step control shrinks the step until that error is the tolerance.
/// Instead, a step that changes a switch's sign is discarded; the earliest
/// sign change is found on its dense output (TOMS 748), the integration is
/// restarted from the step's start to land just before it (kLandMargin),
/// crosses it in one tiny step (2 kLandMargin: the jump then acts for at
/// most that long) and goes on with the step size it had.
/// Hairer, Nørsett & Wanner, Solving ODEs I, §II.6 (discontinuous systems).
///
/// Switches: `int switching_count() const` and
/// `void switching_functions(const double* x, double* g) const`, g_k > 0
/// exactly where the system's mode k is on. Dense: odeint's dense-output
/// dopri5 over an Eigen::VectorXd state (Dopri5Stepper in stage_operations.hpp).
/// Each restart makes the stepper evaluate the derivative once more; they
/// are counted in `restarts`.
template <class Switches>
class SwitchLocator {
 public:
  SwitchLocator(const Switches& switches, Eigen::Index state_size, long& restarts)
      : switches_(switches), n_(switches.switching_count()), g_old_(n_), g_new_(n_), g_probe_(n_),
        probe_(state_size), restarts_(restarts) {}

  /// Call after each accepted step of `stepper` (the first after initialize
  /// included). True when the step was discarded: the stepper then restarts
  /// at the step's start.
  template <class Dense>
  bool after_step(Dense& stepper) {
    if (n_ == 0) return false;
    if (!started_) {
      switches_.switching_functions(stepper.previous_state().data(), g_old_.data());
      started_ = true;
    }
    const double ta = stepper.previous_time(), tb = stepper.current_time(), h = tb - ta;
    switches_.switching_functions(stepper.current_state().data(), g_new_.data());
    const bool crossed = any_crossed();
    const double t_switch = crossed && h > kHopMax * scale(ta) && iterations_ < kMaxIterations
                                ? earliest_switch(stepper, ta, tb)
                                : kNone;
    if (t_switch != kNone) {
      const double margin = kLandMargin * scale(t_switch);
      if (iterations_++ == 0) resume_dt_ = h;
      const double to_land = t_switch - margin - ta;
      landing_ = to_land > margin;
      restart(stepper, stepper.previous_state(), ta, landing_ ? to_land : 2.0 * margin);
      land_at_ = ta + to_land;  // what the stepper's t becomes if it takes the whole step
      return true;
    }
    std::swap(g_old_, g_new_);
    if (iterations_ == 0) return false;
    if (landing_) {
      if (tb < land_at_) return false;  // the controller shortened the step: keep landing
      landing_ = false;
      if (tb == land_at_) {  // landed just before the switch: cross it in one tiny step
        restart(stepper, stepper.current_state(), tb, 2.0 * kLandMargin * scale(tb));
        return false;
      }
    }
    // The tiny step is taken (crossed or not): go on with the step size from before the switch.
    iterations_ = 0;
    restart(stepper, stepper.current_state(), tb, resume_dt_);
    return false;
  }

 private:
  static constexpr double kLandMargin = 1e-12;  // s per unit |t|: the jump acts for ≤ 2e-12 s
  static constexpr double kHopMax = 8.0 * kLandMargin;
  static constexpr int kMaxIterations = 8;      // per switch, then the step is kept as it is
  static constexpr double kNone = std::numeric_limits<double>::infinity();  // no root found
  static double scale(double t) { return std::max(1.0, std::abs(t)); }

  // A NaN state is the observer's to report (diverged), not a switch to locate.
  bool any_crossed() const {
    bool crossed = false;
    for (int k = 0; k < n_; ++k) {
      if (!std::isfinite(g_new_[k])) return false;
      crossed = crossed || (g_old_[k] > 0.0) != (g_new_[k] > 0.0);
    }
    return crossed;
  }

  template <class Dense>
  double earliest_switch(const Dense& stepper, double ta, double tb) {
    double first = kNone;
    for (int k = 0; k < n_; ++k) {
      if ((g_old_[k] > 0.0) == (g_new_[k] > 0.0)) continue;
      auto g = [&](double t) {
        stepper.calc_state(t, probe_);
        switches_.switching_functions(probe_.data(), g_probe_.data());
        return g_probe_[k];
      };
      std::uintmax_t max_iter = 60;
      try {
        const auto bracket = boost::math::tools::toms748_solve(g, ta, tb, g_old_[k], g_new_[k],
                                                               boost::math::tools::eps_tolerance<double>(), max_iter);
        first = std::min(first, bracket.first);
      } catch (const boost::math::evaluation_error&) {
        // The dense output went non-finite inside the step: no root to take; the step is kept.
      }
    }
    return first;
  }

  template <class Dense, class X>
  void restart(Dense& stepper, const X& x, double t, double dt) {
    stepper.initialize(x, t, dt);
    ++restarts_;  // initialize() makes the next do_step evaluate the derivative again
  }

  const Switches& switches_;
  int n_;
  std::vector<double> g_old_, g_new_, g_probe_;
  Eigen::VectorXd probe_;
  long& restarts_;
  bool started_ = false;
  int iterations_ = 0;
  double resume_dt_ = 0.0;
  bool landing_ = false;  // restarted to land just before a switch, at land_at_
  double land_at_ = 0.0;
};

}  // namespace slung
