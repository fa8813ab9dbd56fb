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
/// std::ref in hot loops. The scratch workspace is per object: one ClosedLoop
/// per thread (copies are independent).
#include <slung/dynamics/state_layout.hpp>
#include <slung/scenario.hpp>

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace slung {

class Plant;

/// Reference sample (MODEL.md §2): p_r, v_r, a_r at time t.
struct ReferenceSample {
  Vec3 p = Vec3::Zero(), v = Vec3::Zero(), a = Vec3::Zero();
};
ReferenceSample evaluate_reference(const ReferenceParams& ref, double t);

/// Everything the metrics and trajectories need that is not in x itself,
/// computed by the same code path as the derivative (per UAV unless noted).
struct Diagnostics {
  ReferenceSample ref;
  std::vector<Vec3> u_cmd;        ///< commanded acceleration u_i incl. APF (m/s^2)
  std::vector<Vec3> a_obs;        ///< APF term alone (m/s^2)
  std::vector<Vec3> euler_des;    ///< raw ξ_d from §4.2 before the filter (rad)
  std::vector<Eigen::Vector4d> u_applied;  ///< (u1 N, u2..u4) after the mixer
  std::vector<Eigen::Vector4d> rotor_w;    ///< w_k = ω_k^2 after clamping
  std::vector<bool> rotor_saturated;       ///< any rotor clamped
  std::vector<double> tension;    ///< T_i (N)
  std::vector<Vec3> cable_force;  ///< F_cable,i on UAV i (N)
  std::vector<Vec3> e1, e2, r;    ///< MODEL.md §3 errors
  Vec3 p_load = Vec3::Zero();     ///< load position (integrated or quasi-static)
  Vec3 v_load = Vec3::Zero();
  bool load_on_ground = false;
  bool cable_overstretched = false;  ///< quasi-static spheres do not meet
};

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

  /// Same evaluation, also filling diagnostics (may be slower).
  void evaluate(const State& x, double t, State* dxdt, Diagnostics& diag) const;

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
