// One run: integration driver (MODEL.md §7), observer, statuses, metrics
// (§8) and UUB (§9).
#include <slung/sim/run.hpp>

#include <slung/dynamics/closed_loop.hpp>
#include <slung/dynamics/plant.hpp>
#include <slung/dynamics/vmath.hpp>
#include <slung/graph.hpp>
#include <slung/sim/metrics.hpp>
#include <slung/sim/trajectory.hpp>
#include <slung/sim/uub.hpp>

#include <slung/sim/imex_ark.hpp>
#include <slung/sim/stage_operations.hpp>
#include <slung/sim/switch_locator.hpp>

#include <boost/numeric/odeint.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>

namespace slung {

const char* to_string(RunStatus s) {
  switch (s) {
    case RunStatus::ok: return "ok";
    case RunStatus::diverged: return "diverged";
    case RunStatus::collided: return "collided";
    case RunStatus::step_failed: return "step_failed";
    case RunStatus::timeout: return "timeout";
    case RunStatus::cable_overstretched: return "cable_overstretched";
    case RunStatus::invalid: return "invalid";
    case RunStatus::not_run: return "not_run";
  }
  return "unknown";
}

const std::vector<RunStatus>& all_statuses() {
  static const std::vector<RunStatus> v = {RunStatus::ok,      RunStatus::diverged,
                                           RunStatus::collided, RunStatus::step_failed,
                                           RunStatus::timeout, RunStatus::cable_overstretched,
                                           RunStatus::invalid, RunStatus::not_run};
  return v;
}

namespace {

namespace odeint = boost::numeric::odeint;
using Clock = std::chrono::steady_clock;

/// Thrown by the observer (or the driver) to end a run with a status.
struct StopRun {
  RunStatus status;
  std::string message;
};

// The steppers integrate a StageState (an aligned vector) under StageAlgebra
// and StageOperations (stage_operations.hpp): each stage sum is one call over
// the whole state, with odeint's operations in odeint's order.

/// The odeint system: the closed loop plus a count of the stepper's calls.
struct CountingSystem {
  const ClosedLoop* cl;
  long evals = 0;
  void operator()(const StageState& x, StageState& dxdt, double t) {
    ++evals;
    (*cl)(x.data(), dxdt.data(), t);
  }
};

/// The split system of the ark4 stepper: the whole closed loop (counted) and
/// the plant's stiff part (cables, ground; MODEL.md §7).
struct SplitSystem {
  const ClosedLoop* cl;
  long evals = 0;
  void full(const double* x, double* dxdt, double t) {
    ++evals;
    (*cl)(x, dxdt, t);
  }
  void stiff(const double* x, double* f) const { cl->plant().stiff_derivative(x, f); }
  const std::vector<int>& mechanical() const { return cl->plant().mechanical_indices(); }
  static int mechanical_dimension() { return 3; }  // p(3) v(3) per body (Plant::mechanical_indices)
};

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(4);
  o << v;
  return o.str();
}

class Observer {
 public:
  Observer(const ClosedLoop& cl, const Scenario& s, const RunOptions& opt, Clock::time_point start,
           std::size_t expected)
      : cl_(cl), s_(s), start_(start), diag_(cl.make_diagnostics()),
        metrics_(s, cl.layout()) {
    if (opt.keep_trajectory) traj_.emplace(cl.layout(), opt.trajectory_every, expected);
  }

  void operator()(const State& x, double t) {
    last_t_ = t;
    if (!all_finite(x.data(), static_cast<long>(x.size())))
      throw StopRun{RunStatus::diverged, "state holds NaN/Inf at t = " + fmt(t) + " s"};
    cl_.evaluate(x, t, nullptr, diag_);  // the diagnostics alone: ẋ is not needed here
    const SampleEvents ev = metrics_.observe(t, x, diag_);
    if (traj_) traj_->observe(index_, t, x, diag_);
    ++index_;

    const auto xv = view(cl_.layout(), x);
    const double radius = s_.integration.divergence_radius;
    for (int i = 0; i < cl_.layout().n_uav; ++i) {
      const double dist = (xv.uav_position(i) - diag_.ref.p).norm();
      if (!(dist <= radius))
        throw StopRun{RunStatus::diverged, "UAV " + std::to_string(i + 1) + " is " + fmt(dist) +
                                               " m from the reference at t = " + fmt(t) + " s (divergence_radius " +
                                               fmt(radius) + " m)"};
    }
    if (diag_.cable_overstretched)
      throw StopRun{RunStatus::cable_overstretched,
                    "quasi-static cables cannot reach the load (UAVs farther apart than l_1 + l_2) at t = " + fmt(t) + " s"};
    if (ev.collision && s_.metrics.stop_on_collision) {
      // Say what touched: an obstacle clearance of 30 m next to a UAV pair 0.1 m apart misleads.
      const double two_r = 2.0 * s_.metrics.uav_radius;
      const std::string what =
          ev.min_clearance < 0.0 ? "obstacle clearance " + fmt(ev.min_clearance) + " m < 0"
                                 : "UAVs " + fmt(ev.min_pair_distance) + " m apart < 2 uav_radius = " + fmt(two_r) + " m";
      throw StopRun{RunStatus::collided, "collision at t = " + fmt(t) + " s (" + what + ")"};
    }
  }

  void check_wall(double t) const {
    const double budget = s_.integration.max_wall_seconds;
    if (budget > 0 && std::chrono::duration<double>(Clock::now() - start_).count() > budget)
      throw StopRun{RunStatus::timeout, "wall-time budget of " + fmt(budget) + " s spent at t = " + fmt(t) + " s"};
  }

  const MetricAccumulator& metrics() const { return metrics_; }
  double last_t() const { return last_t_; }
  Trajectory take_trajectory() { return traj_ ? traj_->take() : Trajectory{}; }

 private:
  const ClosedLoop& cl_;
  const Scenario& s_;
  Clock::time_point start_;
  Diagnostics diag_;
  MetricAccumulator metrics_;
  std::optional<TrajectoryRecorder> traj_;
  long index_ = 0;
  double last_t_ = 0;
};

/// Steps allowed between two observer samples before the run counts as
/// stuck (odeint's max_step_checker default, 500, per 10 ms of dt_out).
int max_steps_per_sample(double dt_out) {
  return static_cast<int>(std::max(500.0, 500.0 * std::ceil(dt_out / 0.01)));
}

void check_integration(const IntegrationParams& p) {
  auto positive = [](double v, const char* path) {
    if (!(v > 0) || !std::isfinite(v)) throw InputError(path, "must be a positive finite number");
  };
  positive(p.dt_out, "integration.dt_out");
  positive(p.t_end, "integration.t_end");
  if (p.stepper == StepperKind::rk4) positive(p.dt, "integration.dt");
  if (p.stepper != StepperKind::rk4) {
    positive(p.abs_tol, "integration.abs_tol");
    positive(p.rel_tol, "integration.rel_tol");
    positive(p.rate_tol_scale, "integration.rate_tol_scale");
  }
  check_integration_limits(p);
}

// dopri5's error weights (MODEL.md §7): 1 / rate_tol_scale on each UAV's
// Euler rates and command-filter rates, 1 elsewhere; none when the scale is 1.
std::optional<StageState> rate_weights(const StateLayout& l, double rate_tol_scale) {
  if (rate_tol_scale == 1.0) return std::nullopt;
  StageState w(static_cast<std::size_t>(l.size()), 1.0);
  for (int i = 0; i < l.n_uav; ++i)
    for (int field : {StateLayout::kEulerRate, StateLayout::kFilterRate})
      std::fill_n(w.begin() + l.uav_offset(i) + field, 3, 1.0 / rate_tol_scale);
  return w;
}

}  // namespace

RunResult simulate(const Scenario& s, const RunOptions& opt) {
  const Clock::time_point start = Clock::now();
  // "auto" tolerances of a scenario built in C++, resolved as scenario_from_json does.
  const IntegrationParams ip = with_default_tolerances(s.integration);
  check_integration(ip);
  const ClosedLoop cl(s);  // InputError propagates: the scenario cannot be built
  const double dt_out = ip.dt_out;
  const long n_out = static_cast<long>(std::floor(ip.t_end / dt_out + 1e-9));

  RunResult res;
  State x_obs = cl.initial_state();  // the state handed to the observer
  StageState x(x_obs.begin(), x_obs.end());
  CountingSystem sys{&cl};
  SplitSystem split{&cl};
  long step_calls = 0;          // steps taken (for the adaptive steppers: accepted by their error control)
  long control_rejections = 0;  // adaptive steppers: attempts their error control rejected
  Observer obs(cl, s, opt, start, static_cast<std::size_t>(n_out + 1));
  RunCost cost;

  const int max_steps = max_steps_per_sample(dt_out);
  double t_stepper = 0.0;
  try {
    obs(x_obs, 0.0);
    if (ip.stepper == StepperKind::rk4) {
      // Equal sub-steps h ≤ dt that land exactly on every sample time.
      const long n_sub = std::max(1L, static_cast<long>(std::ceil(dt_out / ip.dt - 1e-9)));
      const double h = dt_out / static_cast<double>(n_sub);
      Rk4Stepper rk;
      for (long k = 1; k <= n_out; ++k) {
        const double t0 = static_cast<double>(k - 1) * dt_out;
        for (long j = 0; j < n_sub; ++j) {
          t_stepper = t0 + static_cast<double>(j) * h;
          rk.do_step(std::ref(sys), x, t_stepper, h);
          ++step_calls;
          ++cost.steps_accepted;
          // The wall clock every 256 steps (at every sample it cost ≈ 1% of a run), and once at the end.
          if ((step_calls & 255) == 0) obs.check_wall(t_stepper);
        }
        t_stepper = static_cast<double>(k) * dt_out;
        std::copy(x.data(), x.data() + x.size(), x_obs.begin());
        obs(x_obs, t_stepper);
      }
    } else {
      // Both adaptive steppers: step, locate switches, sample the dense output at every t_k.
      SwitchLocator<Plant> sw(cl.plant(), x.size(), cost.stepper_restarts);
      auto integrate = [&](auto& stepper, auto&& step) {
        stepper.initialize(x, 0.0, std::min(ip.dt, dt_out));
        odeint::max_step_checker checker(max_steps);
        for (long k = 1; k <= n_out; ++k) {
          const double t_obs = static_cast<double>(k) * dt_out;
          while (stepper.current_time() < t_obs) {
            step();
            ++step_calls;
            if (!sw.after_step(stepper)) ++cost.steps_accepted;  // else discarded: it stepped over a switch
            // Where the stepper is after the locator, which may have restarted it and set its next step.
            t_stepper = stepper.current_time();
            checker();
            if ((step_calls & 255) == 0) obs.check_wall(t_stepper);
            const double next = stepper.current_time_step();
            if (!(next > 1e-12 * std::max(1.0, std::abs(t_stepper))))
              throw StopRun{RunStatus::step_failed, "step size underflow (dt = " + fmt(next) + " s) at t = " +
                                                        fmt(t_stepper) + " s"};
          }
          checker.reset();
          stepper.calc_state(t_obs, x_obs);
          obs(x_obs, t_obs);
        }
      };
      if (ip.stepper == StepperKind::dopri5 || ip.stepper == StepperKind::bs3) {
        const std::optional<StageState> weights = rate_weights(cl.layout(), ip.rate_tol_scale);
        const StageState* w = weights ? &*weights : nullptr;
        auto run_explicit = [&](auto stepper) { integrate(stepper, [&] { stepper.do_step(std::ref(sys)); }); };
        if (ip.stepper == StepperKind::dopri5)
          run_explicit(make_dopri5_dense(ip.abs_tol, ip.rel_tol, w, &control_rejections));
        else
          run_explicit(make_bs3_dense(ip.abs_tol, ip.rel_tol, w, &control_rejections));
      } else {
        ImexArk43<SplitSystem> stepper(split, ip.abs_tol, ip.rel_tol);
        try {
          integrate(stepper, [&] { stepper.do_step(); });
        } catch (...) {
          control_rejections = stepper.rejected();
          throw;
        }
        control_rejections = stepper.rejected();
      }
    }
    obs.check_wall(t_stepper);  // a run that overran its budget in its last steps
    res.status = RunStatus::ok;
  } catch (const StopRun& stop) {
    res.status = stop.status;
    res.message = stop.message;
    res.t_fail = stop.status == RunStatus::step_failed || stop.status == RunStatus::timeout ? t_stepper
                                                                                            : obs.last_t();
    if (stop.status == RunStatus::timeout) res.t_fail = std::max(t_stepper, obs.last_t());
  } catch (const odeint::odeint_error& e) {
    // max_step_checker (no_progress_error) or failed_step_checker (step_adjustment_error).
    res.status = RunStatus::step_failed;
    res.message = std::string("integrator: ") + e.what() + " at t = " + fmt(t_stepper) + " s";
    res.t_fail = t_stepper;
  }

  const MetricAccumulator& m = obs.metrics();
  if (m.reference_moving_in_settled()) {
    if (!res.message.empty()) res.message += "; ";
    res.message += "warning: the reference still moves in the settled window (t >= " + fmt(m.settle_start()) +
                   " s); settled metrics include the transient";
  }

  // MODEL.md §9. H_Z auto: max |a_r| over the whole horizon at dt_out.
  uub::Inputs in;
  in.eps_z = s.uub.eps_z;
  in.ds_z_measured = !s.uub.ds_z.has_value();
  in.ds_z = s.uub.ds_z.value_or(m.max_cable_accel());
  in.m_z_measured = !s.uub.m_z.has_value();
  in.m_z = s.uub.m_z.value_or(m.max_weight_norm());
  in.h_z_measured = !s.uub.h_z.has_value();
  if (s.uub.h_z) {
    in.h_z = *s.uub.h_z;
  } else {
    // The samples the observer saw (t_k = k dt_out, as here) and those a stopped run did not reach.
    double h = m.max_reference_accel();
    for (long k = m.samples(); k <= n_out; ++k)
      h = std::max(h, evaluate_reference(s.reference, static_cast<double>(k) * dt_out).a.norm());
    in.h_z = h;
  }
  const NngdacParams& g = s.control.nngdac;
  const uub::Measured meas{m.e1_settled_max(), m.r_settled_max(), m.phi_settled_max()};
  try {
    const uub::Bound b = uub::compute_bound(graph_matrices(s.graph), g.k, g.rho, g.delta,
                                            s.control.rbf.neurons + (s.control.rbf.bias ? 1 : 0), in);
    res.uub = uub::uub_values(b, in, g.k, g.rho, g.delta, meas);
  } catch (const std::invalid_argument&) {
    res.uub.assign(uub_columns().size(), std::numeric_limits<double>::quiet_NaN());
  }

  res.final_state = x_obs;
  res.t_final = obs.last_t();
  res.trajectory = obs.take_trajectory();
  cost.rhs_evaluations = sys.evals + split.evals;
  // A step kept by error control but discarded by the switch locator counts as rejected.
  cost.steps_rejected = control_rejections + step_calls - cost.steps_accepted;
  cost.wall_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  res.metrics = m.values(cost);
  return res;
}

}  // namespace slung
