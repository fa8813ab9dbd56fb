#pragma once
/// \file closed_loop.hpp
/// The closed-loop right-hand side ẋ = f(t, x) of MODEL.md §1–§6: plant
/// (quadrotors, cables/load, ground, air), NNGDAC + thrust/attitude mapping,
/// command filter + AFBL, APF, mixer with saturation.
///
/// Model and workspace apart, as Pinocchio's Model and Data: a
/// ClosedLoopModel holds the parameters, is immutable after construction and
/// may be shared by any number of threads; a ClosedLoopWorkspace is one
/// evaluation's scratch, one per thread. f is a pure function of (t, x):
/// every adaptive estimate lives in x and the workspace carries no value from
/// one evaluation to the next, except what last_outputs() reads back of the
/// last one. Evaluation allocates no memory. A ClosedLoop is the pair, the
/// odeint system of one run; copies share the model and get a workspace of
/// their own. Evaluations are counted by the caller (the stepper's system,
/// sim/run.cpp), not here.
#include <slung/dynamics/diagnostics.hpp>
#include <slung/dynamics/reference.hpp>
#include <slung/dynamics/state_layout.hpp>
#include <slung/scenario.hpp>

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace slung {

class Plant;
class ClosedLoopWorkspace;

/// The parameters of the closed loop of one scenario (MODEL.md §1–§6);
/// immutable, so one model serves every thread that evaluates it.
class ClosedLoopModel {
 public:
  explicit ClosedLoopModel(const Scenario& scenario);
  ~ClosedLoopModel();
  ClosedLoopModel(const ClosedLoopModel&) = delete;
  ClosedLoopModel& operator=(const ClosedLoopModel&) = delete;

  const StateLayout& layout() const;
  const Scenario& scenario() const;
  /// The plant alone (MODEL.md §1), e.g. to drive it with given rotor inputs.
  const Plant& plant() const;
  /// Initial state of MODEL.md §6.
  State initial_state() const;
  /// Diagnostics sized for this scenario (allocate once, reuse).
  Diagnostics make_diagnostics() const;

  /// dxdt = f(x, t) on raw arrays of layout().size() entries, in `ws`'s scratch. Allocates nothing.
  void derivative(const double* x, double* dxdt, double t, ClosedLoopWorkspace& ws) const;
  /// Same evaluation, also filling diagnostics (may be slower). dxdt null:
  /// the diagnostics alone (the same values), without the work only ẋ needs
  /// (weight rates, thrust direction, rotational and load accelerations).
  void evaluate(const State& x, double t, State* dxdt, Diagnostics& diag, ClosedLoopWorkspace& ws) const;
  /// The controller outputs of `ws`'s last evaluation: ref, u_cmd, a_obs,
  /// u_applied, rotor_saturated, clamp_excess, e1, r — what the metrics'
  /// points read (the other fields are left as they are). Called right after
  /// a stepper's step whose last evaluation is at its end (the FSAL stage of
  /// bs3 and dopri5, ark4's derivative at the new state), it gives that
  /// point's values without evaluating again (MODEL.md §8, extrema between
  /// samples).
  void last_outputs(const ClosedLoopWorkspace& ws, Diagnostics& d) const;

 private:
  friend class ClosedLoopWorkspace;
  struct Impl;
  std::unique_ptr<const Impl> impl_;
};

/// One evaluation's scratch for a model (Pinocchio's Data): per thread,
/// never shared while in use.
class ClosedLoopWorkspace {
 public:
  explicit ClosedLoopWorkspace(const ClosedLoopModel& model);
  ~ClosedLoopWorkspace();
  ClosedLoopWorkspace(const ClosedLoopWorkspace&);
  ClosedLoopWorkspace& operator=(const ClosedLoopWorkspace&);

 private:
  friend class ClosedLoopModel;
  struct Scratch;
  std::unique_ptr<Scratch> s_;
};

/// A model and a workspace of its own: the odeint system of one run.
class ClosedLoop {
 public:
  explicit ClosedLoop(const Scenario& scenario);
  explicit ClosedLoop(std::shared_ptr<const ClosedLoopModel> model);
  /// Shares the model, with a fresh workspace.
  ClosedLoop(const ClosedLoop& other);
  ClosedLoop& operator=(const ClosedLoop& other);

  const ClosedLoopModel& model() const { return *model_; }
  const StateLayout& layout() const { return model_->layout(); }
  const Scenario& scenario() const { return model_->scenario(); }
  const Plant& plant() const { return model_->plant(); }
  State initial_state() const { return model_->initial_state(); }
  Diagnostics make_diagnostics() const { return model_->make_diagnostics(); }

  /// odeint system: dxdt = f(x, t), in this object's workspace. Allocates nothing.
  void operator()(const State& x, State& dxdt, double t) { model_->derivative(x.data(), dxdt.data(), t, ws_); }
  /// The same on raw arrays of layout().size() entries (other state types).
  void operator()(const double* x, double* dxdt, double t) { model_->derivative(x, dxdt, t, ws_); }
  /// ClosedLoopModel::evaluate in this object's workspace.
  void evaluate(const State& x, double t, State* dxdt, Diagnostics& diag) { model_->evaluate(x, t, dxdt, diag, ws_); }
  /// ClosedLoopModel::last_outputs of this object's last evaluation.
  void last_outputs(Diagnostics& d) const { model_->last_outputs(ws_, d); }

 private:
  std::shared_ptr<const ClosedLoopModel> model_;
  ClosedLoopWorkspace ws_;
};

}  // namespace slung
