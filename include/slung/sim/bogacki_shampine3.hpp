#pragma once
/// \file bogacki_shampine3.hpp
/// The Bogacki–Shampine 3(2) pair (Bogacki & Shampine 1989, the method of
/// MATLAB's ode23) as a Boost.Odeint FSAL error stepper, written the way
/// odeint writes runge_kutta_dopri5: odeint's controlled_runge_kutta and
/// dense_output_runge_kutta take it unchanged (MODEL.md §7). Its dense output
/// is the cubic Hermite interpolant of the step's ends, of the method's order.
///
/// Why a third-order pair: where the closed loop's steps are bounded by the
/// stiff cable mode (MODEL.md §1.2), what counts is the stability region per
/// evaluation. Three evaluations a step reach |hλ| ≈ 2.5 along the mode's
/// direction (ζ = 0.5), dopri5's six ≈ 3.4: 0.84 against 0.57 per evaluation.
#include <boost/numeric/odeint/algebra/algebra_dispatcher.hpp>
#include <boost/numeric/odeint/algebra/operations_dispatcher.hpp>
#include <boost/numeric/odeint/stepper/base/explicit_error_stepper_fsal_base.hpp>
#include <boost/numeric/odeint/util/bind.hpp>
#include <boost/numeric/odeint/util/resizer.hpp>
#include <boost/numeric/odeint/util/same_instance.hpp>
#include <boost/numeric/odeint/util/state_wrapper.hpp>

namespace slung {

namespace odeint = boost::numeric::odeint;

template <class State, class Value = double, class Deriv = State, class Time = Value,
          class Algebra = typename odeint::algebra_dispatcher<State>::algebra_type,
          class Operations = typename odeint::operations_dispatcher<State>::operations_type,
          class Resizer = odeint::initially_resizer>
class RungeKuttaBs3
    : public odeint::explicit_error_stepper_fsal_base<
          RungeKuttaBs3<State, Value, Deriv, Time, Algebra, Operations, Resizer>, 3, 3, 2, State, Value, Deriv,
          Time, Algebra, Operations, Resizer> {
 public:
  using stepper_base_type =
      odeint::explicit_error_stepper_fsal_base<RungeKuttaBs3, 3, 3, 2, State, Value, Deriv, Time, Algebra,
                                                Operations, Resizer>;
  using typename stepper_base_type::algebra_type;
  using typename stepper_base_type::deriv_type;
  using typename stepper_base_type::operations_type;
  using typename stepper_base_type::resizer_type;
  using typename stepper_base_type::state_type;
  using typename stepper_base_type::stepper_type;
  using typename stepper_base_type::time_type;
  using typename stepper_base_type::value_type;
  using typename stepper_base_type::wrapped_deriv_type;
  using typename stepper_base_type::wrapped_state_type;

  explicit RungeKuttaBs3(const algebra_type& algebra = algebra_type()) : stepper_base_type(algebra) {}

  /// One step: k1 = dxdt_in, k2 at t + h/2, k3 at t + 3h/4, out = x + h (2/9 k1
  /// + 1/3 k2 + 4/9 k3), dxdt_out = f(out, t + h), the next step's k1.
  template <class System, class StateIn, class DerivIn, class StateOut, class DerivOut>
  void do_step_impl(System system, const StateIn& in, const DerivIn& dxdt_in, time_type t, StateOut& out,
                    DerivOut& dxdt_out, time_type dt) {
    typename odeint::unwrap_reference<System>::type& sys = system;
    resizer_.adjust_size(in, odeint::detail::bind(&stepper_type::template resize_impl<StateIn>,
                                                  odeint::detail::ref(*this), odeint::detail::_1));
    auto& algebra = stepper_base_type::m_algebra;
    using scale_sum2 = typename operations_type::template scale_sum2<value_type, time_type>;
    using scale_sum4 = typename operations_type::template scale_sum4<value_type, time_type, time_type, time_type>;
    algebra.for_each3(x_tmp_.m_v, in, dxdt_in, scale_sum2(1.0, dt * (1.0 / 2.0)));
    sys(x_tmp_.m_v, k2_.m_v, t + dt * (1.0 / 2.0));
    algebra.for_each3(x_tmp_.m_v, in, k2_.m_v, scale_sum2(1.0, dt * (3.0 / 4.0)));
    sys(x_tmp_.m_v, k3_.m_v, t + dt * (3.0 / 4.0));
    algebra.for_each5(out, in, dxdt_in, k2_.m_v, k3_.m_v,
                      scale_sum4(1.0, dt * (2.0 / 9.0), dt * (1.0 / 3.0), dt * (4.0 / 9.0)));
    sys(out, dxdt_out, t + dt);
  }

  /// The step with its error: the third-order solution minus the embedded
  /// second-order one, h (−5/72 k1 + 1/12 k2 + 1/9 k3 − 1/8 k4).
  template <class System, class StateIn, class DerivIn, class StateOut, class DerivOut, class Err>
  void do_step_impl(System system, const StateIn& in, const DerivIn& dxdt_in, time_type t, StateOut& out,
                    DerivOut& dxdt_out, time_type dt, Err& xerr) {
    using scale_sum4 = typename operations_type::template scale_sum4<time_type, time_type, time_type, time_type>;
    const scale_sum4 error(dt * (-5.0 / 72.0), dt * (1.0 / 12.0), dt * (1.0 / 9.0), dt * (-1.0 / 8.0));
    if (odeint::same_instance(dxdt_in, dxdt_out)) {  // k1 is overwritten by k4: keep a copy
      dxdt_tmp_resizer_.adjust_size(in, odeint::detail::bind(&stepper_type::template resize_dxdt_tmp_impl<StateIn>,
                                                             odeint::detail::ref(*this), odeint::detail::_1));
      odeint::copy(dxdt_in, dxdt_tmp_.m_v);
      do_step_impl(system, in, dxdt_in, t, out, dxdt_out, dt);
      stepper_base_type::m_algebra.for_each5(xerr, dxdt_tmp_.m_v, k2_.m_v, k3_.m_v, dxdt_out, error);
    } else {
      do_step_impl(system, in, dxdt_in, t, out, dxdt_out, dt);
      stepper_base_type::m_algebra.for_each5(xerr, dxdt_in, k2_.m_v, k3_.m_v, dxdt_out, error);
    }
  }

  /// Dense output: the cubic Hermite interpolant through both ends' states
  /// and derivatives (third order, as the method).
  template <class StateOut, class StateIn1, class DerivIn1, class StateIn2, class DerivIn2>
  void calc_state(time_type t, StateOut& x, const StateIn1& x_old, const DerivIn1& deriv_old, time_type t_old,
                  const StateIn2& x_new, const DerivIn2& deriv_new, time_type t_new) const {
    const time_type dt = t_new - t_old;
    const value_type th = (t - t_old) / dt, th2 = th * th, th3 = th2 * th;
    using scale_sum4 = typename operations_type::template scale_sum4<value_type, time_type, value_type, time_type>;
    stepper_base_type::m_algebra.for_each5(
        x, x_old, deriv_old, x_new, deriv_new,
        scale_sum4(2.0 * th3 - 3.0 * th2 + 1.0, dt * (th3 - 2.0 * th2 + th), 3.0 * th2 - 2.0 * th3,
                   dt * (th3 - th2)));
  }

  template <class StateIn>
  void adjust_size(const StateIn& x) {
    resize_impl(x);
    resize_dxdt_tmp_impl(x);
    stepper_base_type::adjust_size(x);
  }

 private:
  template <class StateIn>
  bool resize_impl(const StateIn& x) {
    bool resized = false;
    resized |= odeint::adjust_size_by_resizeability(x_tmp_, x, typename odeint::is_resizeable<state_type>::type());
    resized |= odeint::adjust_size_by_resizeability(k2_, x, typename odeint::is_resizeable<deriv_type>::type());
    resized |= odeint::adjust_size_by_resizeability(k3_, x, typename odeint::is_resizeable<deriv_type>::type());
    return resized;
  }
  template <class StateIn>
  bool resize_dxdt_tmp_impl(const StateIn& x) {
    return odeint::adjust_size_by_resizeability(dxdt_tmp_, x, typename odeint::is_resizeable<deriv_type>::type());
  }

  wrapped_state_type x_tmp_;
  wrapped_deriv_type k2_, k3_, dxdt_tmp_;
  resizer_type resizer_, dxdt_tmp_resizer_;
};

}  // namespace slung
