#pragma once
/// \file stage_operations.hpp
/// Boost.Odeint operations for the steppers' StageState under its
/// vector_space_algebra: the stage sums x = Σ a_j x_j of the Runge–Kutta
/// steppers (MODEL.md §7) go to slung::linear_combination, which runs AVX2 or
/// AVX-512 where the CPU has it, with odeint's operations in odeint's order,
/// so the same results as its default_operations. WeightedErrorChecker, the
/// steppers' error checker, does odeint's rel_error, its weights and the norm
/// in one pass (slung::weighted_error_norm, the same bits). StageAlgebra is
/// odeint's vector_space_algebra with range_algebra's norm (NaN entries
/// skipped, as there), so step acceptance after a NaN stage is odeint's.
#include <slung/dynamics/vmath.hpp>
#include <slung/sim/bogacki_shampine3.hpp>

#include <boost/align/aligned_allocator.hpp>
#include <boost/numeric/odeint.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace slung {

/// The steppers' state and stage vectors (MODEL.md §7): 64-byte aligned, so
/// that no AVX-512 load or store of the stage sums and the error norm splits a
/// cache line (a 16-byte aligned one splits every one of them).
using StageState = std::vector<double, boost::alignment::aligned_allocator<double, 64>>;

struct StageAlgebra : boost::numeric::odeint::vector_space_algebra {
  /// max |s_i| from 0 with std::max, NaN entries skipped: range_algebra's norm_inf, bit for bit.
  static double norm_inf(const StageState& s) { return max_abs(s.data(), static_cast<long>(s.size())); }
};

struct StageOperations : boost::numeric::odeint::default_operations {
  template <int N>
  struct Sum {
    double a[N];
    template <class Out, class... In>
    void operator()(Out& out, const In&... in) const {
      static_assert(sizeof...(In) == N, "one coefficient per term");
      const double* x[N] = {in.data()...};
      linear_combination(out.data(), static_cast<long>(out.size()), N, x, a);
    }
    using result_type = void;
  };

  // odeint's names and constructor signatures (default_operations.hpp).
  template <class F1 = double, class F2 = F1>
  struct scale_sum2 : Sum<2> {
    scale_sum2(F1 a1, F2 a2) : Sum<2>{{a1, a2}} {}
  };
  template <class F1 = double, class F2 = F1, class F3 = F2>
  struct scale_sum3 : Sum<3> {
    scale_sum3(F1 a1, F2 a2, F3 a3) : Sum<3>{{a1, a2, a3}} {}
  };
  template <class F1 = double, class F2 = F1, class F3 = F2, class F4 = F3>
  struct scale_sum4 : Sum<4> {
    scale_sum4(F1 a1, F2 a2, F3 a3, F4 a4) : Sum<4>{{a1, a2, a3, a4}} {}
  };
  template <class F1 = double, class F2 = F1, class F3 = F2, class F4 = F3, class F5 = F4>
  struct scale_sum5 : Sum<5> {
    scale_sum5(F1 a1, F2 a2, F3 a3, F4 a4, F5 a5) : Sum<5>{{a1, a2, a3, a4, a5}} {}
  };
  template <class F1 = double, class F2 = F1, class F3 = F2, class F4 = F3, class F5 = F4, class F6 = F5>
  struct scale_sum6 : Sum<6> {
    scale_sum6(F1 a1, F2 a2, F3 a3, F4 a4, F5 a5, F6 a6) : Sum<6>{{a1, a2, a3, a4, a5, a6}} {}
  };
  template <class F1 = double, class F2 = F1, class F3 = F2, class F4 = F3, class F5 = F4, class F6 = F5,
            class F7 = F6>
  struct scale_sum7 : Sum<7> {
    scale_sum7(F1 a1, F2 a2, F3 a3, F4 a4, F5 a5, F6 a6, F7 a7) : Sum<7>{{a1, a2, a3, a4, a5, a6, a7}} {}
  };
};

/// The steppers of MODEL.md §7 as slung integrates them (src/sim/run.cpp).
using Rk4Stepper = boost::numeric::odeint::runge_kutta4<StageState, double, StageState, double, StageAlgebra,
                                                        StageOperations>;
using Dopri5Stepper = boost::numeric::odeint::runge_kutta_dopri5<StageState, double, StageState, double,
                                                                 StageAlgebra, StageOperations>;

/// odeint's step adjuster, counting the steps its error control rejects
/// (each rejection decreases the step once): the `steps_rejected` metric
/// (MODEL.md §8) from the controller itself, not inferred from evaluations.
class CountingStepAdjuster : public boost::numeric::odeint::default_step_adjuster<double, double> {
 public:
  explicit CountingStepAdjuster(long* rejections = nullptr) : rejections_(rejections) {}
  double decrease_step(double dt, double error, int error_order) const {
    if (rejections_) ++*rejections_;
    return default_step_adjuster::decrease_step(dt, error, error_order);
  }

 private:
  long* rejections_;
};

/// odeint's default error checker (the max over states of the error over
/// its tolerance) with each state's error weighted (bs3 and dopri5): a weight 1/s is a
/// tolerance s times looser for that state alone (MODEL.md §7). Weights of
/// 1 give odeint's checker bit for bit.
class WeightedErrorChecker {
 public:
  using value_type = double;
  using algebra_type = StageAlgebra;
  using operations_type = StageOperations;
  WeightedErrorChecker(double eps_abs, double eps_rel, const StageState* weights)
      : eps_abs_(eps_abs), eps_rel_(eps_rel), weights_(weights) {}
  // odeint's three passes (rel_error, the weights, norm_inf) in one, the same bits.
  template <class State, class Deriv, class Err, class Time>
  double error(algebra_type&, const State& x_old, const Deriv& dxdt_old, Err& x_err, Time dt) const {
    return weighted_error_norm(x_err.data(), static_cast<long>(x_err.size()), x_old.data(), dxdt_old.data(),
                               weights_ ? weights_->data() : nullptr, eps_abs_, eps_rel_, 1.0, std::abs(dt));
  }

 private:
  double eps_abs_, eps_rel_;
  const StageState* weights_;
};

/// A dense-output stepper as make_dense_output(abs, rel, Stepper()) builds
/// it, with the state weights of WeightedErrorChecker (nullptr: none) and the
/// adjuster counting the rejections into `*rejections`.
template <class Stepper, class Adjuster>
using DenseStepper = boost::numeric::odeint::dense_output_runge_kutta<
    boost::numeric::odeint::controlled_runge_kutta<Stepper, WeightedErrorChecker, Adjuster>>;
template <class Stepper, class Adjuster>
DenseStepper<Stepper, Adjuster> make_dense(double abs_tol, double rel_tol, const StageState* weights,
                                           long* rejections) {
  using Controller = boost::numeric::odeint::controlled_runge_kutta<Stepper, WeightedErrorChecker, Adjuster>;
  return DenseStepper<Stepper, Adjuster>(Controller(WeightedErrorChecker(abs_tol, rel_tol, weights), Adjuster(rejections)));
}

/// dopri5 with odeint's step control (MODEL.md §7).
inline auto make_dopri5_dense(double abs_tol, double rel_tol, const StageState* weights, long* rejections) {
  return make_dense<Dopri5Stepper, CountingStepAdjuster>(abs_tol, rel_tol, weights, rejections);
}

/// A PI step-size controller (Gustafsson 1991; Hairer & Wanner II, §IV.2) in
/// the form of odeint's step adjuster, for bs3 (MODEL.md §7). With k the
/// order of the local error estimate plus one, an accepted step's next size
/// is h · 0.9 err^(−0.7/k) err_prev^(0.4/k), within [0.2, 5] × h and not
/// above h right after a rejection; a rejected step is retried at
/// h · max(0.9 err^(−1/k), 0.2). Why not odeint's default_step_adjuster:
/// it shrinks by err^(−1/(k−2)), err^(−1) for a 3(2) pair, and grows only
/// when err < 0.5. Where the stiff cable mode bounds the step, that sawtooth
/// rejected one bs3 attempt in four (bench/README.md "bs3").
class PiStepAdjuster {
 public:
  explicit PiStepAdjuster(long* rejections = nullptr) : rejections_(rejections) {}
  double decrease_step(double dt, double error, int error_order) {
    if (rejections_) ++*rejections_;
    rejected_last_ = true;
    return dt * std::max(0.9 * std::pow(error, -1.0 / (error_order + 1)), 0.2);
  }
  double increase_step(double dt, double error, int stepper_order) {
    // err^(−0.7/k) err_prev^(0.4/k) as one exp, with log err_prev kept: a pow costs a log and an exp.
    const double k = stepper_order, log_error = std::log(std::max(error, 1e-10));
    double factor = std::clamp(0.9 * std::exp((0.4 * log_error_prev_ - 0.7 * log_error) / k), 0.2, 5.0);
    if (rejected_last_) factor = std::min(factor, 1.0);
    rejected_last_ = false;
    log_error_prev_ = log_error;
    return dt * factor;
  }
  // odeint's interface for a maximal step: none.
  bool check_step_size_limit(double) const { return true; }
  double get_max_dt() const { return 0.0; }

 private:
  long* rejections_;
  double log_error_prev_ = 0.0;  // log err of the last accepted step (err_prev = 1 before the first)
  bool rejected_last_ = false;
};

/// Bogacki–Shampine 3(2) with PiStepAdjuster (MODEL.md §7).
using Bs3Stepper = RungeKuttaBs3<StageState, double, StageState, double, StageAlgebra, StageOperations>;
inline auto make_bs3_dense(double abs_tol, double rel_tol, const StageState* weights, long* rejections) {
  return make_dense<Bs3Stepper, PiStepAdjuster>(abs_tol, rel_tol, weights, rejections);
}

}  // namespace slung
