#pragma once
/// \file switch_locator.hpp
/// Event location for the adaptive steppers of MODEL.md §7 at the plant's
/// switching surfaces (§1.2 taut/slack cables, §1.3 ground contact), where
/// the right-hand side is discontinuous. docs/DECISIONS.md "Speed" has the
/// measurements.
#include <boost/math/tools/toms748_solve.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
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
/// restarted from the step's start to land just before it (kLandMargin·
/// max(1, |t|)), crosses it in one short step (twice that: the jump then acts
/// for at most that long) and goes on with the step size it had. A step of
/// at most kCrossMax·max(1, |t|), or the step after kMaxAttempts discarded
/// ones, is kept across a switch.
/// Hairer, Nørsett & Wanner, Solving ODEs I, §II.6 (discontinuous systems).
///
/// Switches: `int switching_count() const`,
/// `void switching_functions(const double* x, double* g) const` (g_k > 0
/// exactly where the system's mode k is on) and `bool switch_jumps_off(int k)
/// const` (false where turning mode k off is continuous, as for a cable going
/// slack: only its switching on is located). Dense: odeint's dense-output
/// bs3 or dopri5 over a StageState (stage_operations.hpp) or ImexArk43
/// (imex_ark.hpp), which has the same interface.
/// Each restart makes the stepper evaluate the derivative once more at its
/// next do_step; those evaluations are counted in `restarts`.
template <class Switches>
class SwitchLocator {
 public:
  SwitchLocator(const Switches& switches, Eigen::Index state_size, long& restarts)
      : switches_(switches), n_(switches.switching_count()), g_old_(n_), g_new_(n_), g_probe_(n_),
        probe_(state_size), restarts_(restarts) {}

  /// Call after each accepted step of `stepper` (the first after initialize
  /// included). True when the step was discarded: the stepper then restarts
  /// at the step's start. A kept step may leave a restart at its end pending
  /// (the step's dense output stays valid until then): call finish() next.
  template <class Dense>
  bool after_step(Dense& stepper) {
    if (n_ == 0) return false;
    if (restart_pending_) {  // the do_step just taken evaluated the derivative again
      ++restarts_;
      restart_pending_ = false;
    }
    if (!started_) {
      switches_.switching_functions(stepper.previous_state().data(), g_old_.data());
      started_ = true;
    }
    const double ta = stepper.previous_time(), tb = stepper.current_time(), h = tb - ta;
    switches_.switching_functions(stepper.current_state().data(), g_new_.data());
    const bool crossed = located_crossing();
    const double t_switch = crossed && h > kCrossMax * scale(ta) && attempts_ < kMaxAttempts
                                ? earliest_switch(stepper, ta, tb)
                                : kNone;
    if (t_switch != kNone) {
      if (attempts_++ == 0) resume_dt_ = h;
      const double margin = kLandMargin * scale(t_switch), to_land = t_switch - margin - ta;
      phase_ = to_land > margin ? Phase::landing : Phase::crossing;
      land_at_ = ta + to_land;  // what the stepper's t becomes if it takes the whole step
      restart(stepper, stepper.previous_state(), ta, phase_ == Phase::landing ? to_land : 2.0 * margin);
      return true;
    }
    std::swap(g_old_, g_new_);
    if (crossed) attempts_ = 0;  // crossed in a step short enough (or after kMaxAttempts): done with it
    switch (phase_) {
      case Phase::free:
        if (!crossed) attempts_ = 0;  // a whole step without a switch: an earlier estimate was a false alarm
        return false;
      case Phase::landing:
        if (!crossed && tb < land_at_) return false;  // the controller shortened the step: keep landing
        if (!crossed && tb == land_at_) {             // just before the switch: cross it in one short step
          phase_ = Phase::crossing;
          defer(tb, 2.0 * kLandMargin * scale(tb));
          return false;
        }
        break;
      case Phase::crossing:
        break;
    }
    // Crossed, or the switch lies later than its estimate (attempts_ then still counts toward
    // kMaxAttempts): go on with the step size from before the switch.
    phase_ = Phase::free;
    defer(tb, resume_dt_);
    return false;
  }

  /// The restart a kept step left pending, from its end (after the caller used its dense output).
  template <class Dense>
  void finish(Dense& stepper) {
    if (!deferred_) return;
    deferred_ = false;
    restart(stepper, stepper.current_state(), deferred_t_, deferred_dt_);
  }

 private:
  enum class Phase { free, landing, crossing };
  static constexpr double kLandMargin = 1e-12;  // s per unit max(1, |t|): the crossing step is twice that
  static constexpr double kCrossMax = 8.0 * kLandMargin;  // a step this short may cross a switch
  static constexpr int kMaxAttempts = 8;  // discarded steps per switch, then the next step is kept as it is
  static constexpr double kNone = std::numeric_limits<double>::infinity();  // no root found
  static double scale(double t) { return std::max(1.0, std::abs(t)); }

  bool changed(int k) const {
    const bool on_old = g_old_[k] > 0.0, on_new = g_new_[k] > 0.0;
    return on_old != on_new && (on_new || switches_.switch_jumps_off(k));
  }

  // A NaN state is the observer's to report (diverged), not a switch to locate.
  bool located_crossing() const {
    bool any = false;
    for (int k = 0; k < n_; ++k) {
      if (!std::isfinite(g_old_[k]) || !std::isfinite(g_new_[k])) return false;
      any = any || changed(k);
    }
    return any;
  }

  template <class Dense>
  double earliest_switch(const Dense& stepper, double ta, double tb) {
    double first = kNone;
    for (int k = 0; k < n_; ++k) {
      if (!changed(k)) continue;
      auto g = [&](double t) {
        stepper.calc_state(t, probe_);
        switches_.switching_functions(probe_.data(), g_probe_.data());
        return g_probe_[k];
      };
      std::uintmax_t max_iter = 60;
      try {
        const double root = boost::math::tools::toms748_solve(g, ta, tb, g_old_[k], g_new_[k],
                                                              boost::math::tools::eps_tolerance<double>(), max_iter)
                                .first;
        if (std::isfinite(root) && ta <= root && root <= tb) first = std::min(first, root);
      } catch (const std::domain_error&) {  // Boost.Math's policy for a bracket it cannot use: keep the step
      } catch (const boost::math::evaluation_error&) {
      }
    }
    return first;
  }

  void defer(double t, double dt) {
    deferred_ = true;
    deferred_t_ = t;
    deferred_dt_ = dt;
  }

  template <class Dense, class X>
  void restart(Dense& stepper, const X& x, double t, double dt) {
    stepper.initialize(x, t, dt);
    restart_pending_ = true;
  }

  const Switches& switches_;
  int n_;
  std::vector<double> g_old_, g_new_, g_probe_;
  Eigen::VectorXd probe_;
  long& restarts_;
  bool started_ = false;
  bool restart_pending_ = false;
  Phase phase_ = Phase::free;
  int attempts_ = 0;
  double resume_dt_ = 0.0;
  double land_at_ = 0.0;  // the landing step's end
  bool deferred_ = false;  // a restart from the kept step's end, for finish()
  double deferred_t_ = 0.0, deferred_dt_ = 0.0;
};

}  // namespace slung
