#pragma once
/// \file closed_loop.hpp
/// The closed-loop right-hand side ẋ = f(t, x) of MODEL.md §1–§6: plant
/// (quadrotors, cables/load, ground, air), NNGDAC + thrust/attitude mapping,
/// command filter + AFBL, APF, mixer with saturation.
///
/// It is a pure function of (t, x): every adaptive estimate lives in x, the
/// parameters are fixed at construction, and the scratch workspace holds no
/// value from one evaluation to the next. After construction, evaluation
/// allocates no memory. Copying is cheap enough for odeint but pass it with
/// std::ref in hot loops. The scratch workspace is per object and `mutable`
/// (the const call operator writes it): one ClosedLoop per thread, never one
/// shared (copies are independent).
#include <slung/dynamics/diagnostics.hpp>
#include <slung/dynamics/reference.hpp>
#include <slung/dynamics/state_layout.hpp>
#include <slung/scenario.hpp>

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace slung {

class Plant;

class ClosedLoop {
 public:
  explicit ClosedLoop(const Scenario& scenario);
  ~ClosedLoop();
  ClosedLoop(const ClosedLoop&);
  ClosedLoop& operator=(const ClosedLoop&);

  const StateLayout& layout() const;
  const Scenario& scenario() const;

  /// Initial state of MODEL.md §6.
  State initial_state() const;

  /// odeint system: dxdt = f(x, t). Allocates nothing.
  void operator()(const State& x, State& dxdt, double t) const;
  /// The same on raw arrays of layout().size() entries (other state types).
  void operator()(const double* x, double* dxdt, double t) const;

  /// Same evaluation, also filling diagnostics (may be slower). dxdt null:
  /// the diagnostics alone (the same values), without the work only ẋ needs
  /// (weight rates, thrust direction, rotational and load accelerations).
  void evaluate(const State& x, double t, State* dxdt, Diagnostics& diag) const;

  /// The controller outputs of the last evaluation (operator() or evaluate()),
  /// read from the workspace it left: ref, u_cmd, a_obs, u_applied,
  /// rotor_saturated, e1, r — what the metrics' points read (the other
  /// fields are left as they are). Called right after a stepper's step whose
  /// last evaluation is at its end (the FSAL stage of bs3 and dopri5, ark4's
  /// derivative at the new state), it gives that point's values without
  /// evaluating again (MODEL.md §8, extrema between samples).
  void last_outputs(Diagnostics& d) const;

  /// Diagnostics sized for this scenario (allocate once, reuse).
  Diagnostics make_diagnostics() const;

  /// Number of operator() calls since construction (this copy; evaluate()
  /// is not counted).
  long evaluations() const;

  /// The plant alone (MODEL.md §1), e.g. to drive it with given rotor inputs.
  const Plant& plant() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace slung
