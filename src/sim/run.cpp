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

#include <slung/number_text.hpp>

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
    case RunStatus::flipped: return "flipped";
    case RunStatus::not_delivered: return "not_delivered";
  }
  return "unknown";
}

const std::vector<RunStatus>& all_statuses() {
  static const std::vector<RunStatus> v = {RunStatus::ok,      RunStatus::diverged,
                                           RunStatus::collided, RunStatus::step_failed,
                                           RunStatus::timeout, RunStatus::cable_overstretched,
                                           RunStatus::invalid, RunStatus::not_run,
                                           RunStatus::flipped, RunStatus::not_delivered};
  return v;
}

namespace {

namespace odeint = boost::numeric::odeint;
using Clock = std::chrono::steady_clock;

/// Thrown by the observer (or the driver) to end a run with a status.
struct StopRun {
  RunStatus status;
  std::string message;
  double t = std::numeric_limits<double>::quiet_NaN();  ///< located time of a stop found at a point
};

// The steppers integrate a StageState (an aligned vector) under StageAlgebra
// and StageOperations (stage_operations.hpp): each stage sum is one call over
// the whole state, with odeint's operations in odeint's order.

/// The odeint system: the closed loop plus a count of the stepper's calls.
/// It remembers where its last derivative went: after a step of bs3 or
/// dopri5 (FSAL) that is ẋ at the step's end, the slopes of the metrics'
/// point there (MODEL.md §8).
struct CountingSystem {
  ClosedLoop* cl;
  long evals = 0;
  const double* last_dxdt = nullptr;
  void operator()(const StageState& x, StageState& dxdt, double t) {
    ++evals;
    (*cl)(x.data(), dxdt.data(), t);
    last_dxdt = dxdt.data();
  }
};

/// The split system of the ark4 stepper: the whole closed loop (counted) and
/// the plant's stiff part (cables, ground; MODEL.md §7). ark4 evaluates the
/// whole derivative at the new state last in an accepted step.
struct SplitSystem {
  ClosedLoop* cl;
  long evals = 0;
  const double* last_dxdt = nullptr;
  void full(const double* x, double* dxdt, double t) {
    ++evals;
    (*cl)(x, dxdt, t);
    last_dxdt = dxdt;
  }
  void stiff(const double* x, double* f) const { cl->plant().stiff_derivative(x, f); }
  const std::vector<int>& mechanical() const { return cl->plant().mechanical_indices(); }
  static int mechanical_dimension() { return 3; }  // p(3) v(3) per body (Plant::mechanical_indices)
};

/// The current step's dense output, for the metrics' events and interior extrema.
template <class Stepper>
struct StepperDense final : DenseOutput {
  const Stepper* stepper = nullptr;
  void state_at(double t, State& x) const override { stepper->calc_state(t, x); }
};

/// rk4's dense output: the cubic Hermite interpolant of its steps' ends and
/// derivatives (as ark4's), for samples between steps and the metrics' events.
struct HermiteDense final : DenseOutput {
  double ta = 0, tb = 0;
  State ya, fa, yb, fb;
  void state_at(double t, State& out) const override { cubic_hermite(t, ta, tb, ya, fa, yb, fb, out, ya.size()); }
};

const char* stepper_name(StepperKind k) {
  switch (k) {
    case StepperKind::rk4: return "rk4";
    case StepperKind::dopri5: return "dopri5";
    case StepperKind::ark4: return "ark4";
    case StepperKind::bs3: return "bs3";
  }
  return "stepper";
}


/// Feeds the metrics: points (every step's end, events, the settle window's
/// start, the horizon's end) and samples (t_k = k dt_out), and keeps the
/// trajectory. A reason to stop found at a point ends the run at its located
/// time, with a last sample there (kept in a thinned trajectory too).
class Observer {
 public:
  Observer(ClosedLoop& cl, const Scenario& s, const RunOptions& opt, Clock::time_point start,
           std::size_t expected)
      : cl_(cl), s_(s), start_(start), diag_(cl.make_diagnostics()), point_diag_(cl.make_diagnostics()),
        dxdt_(static_cast<std::size_t>(cl.layout().size()), 0.0),
        tension_rate_(static_cast<std::size_t>(cl.layout().n_uav), 0.0),
        tension_scratch_(static_cast<std::size_t>(cl.layout().n_uav), 0.0), metrics_(s, cl.layout(), &cl.plant()) {
    if (opt.keep_trajectory) traj_.emplace(cl.layout(), opt.trajectory_every, expected);
    metrics_.locate_clamps_with(cl.model());
  }

  /// The end of a step whose last evaluation was at that end (bs3, dopri5, ark4).
  PointStop step_point(const double* x, double t, const double* dxdt, const DenseOutput* dense) {
    cl_.last_outputs(point_diag_);
    cl_.plant().cables(x, point_diag_.tension.data(), point_diag_.p_load, point_diag_.load_on_ground,
                       point_diag_.cable_overstretched, dxdt, tension_rate_.data());
    return metrics_.observe_point(t, x, point_diag_, tension_rate_.data(), dense, true);
  }
  /// A point evaluated here (t = 0, the settle start, the horizon's end, a located stop).
  PointStop full_point(const State& x, double t, const DenseOutput* dense, bool check_stop = true) {
    cl_.evaluate(x, t, &dxdt_, point_diag_);
    return metrics_.observe_point(t, x.data(), point_diag_, rates(x.data(), dxdt_.data()), dense, check_stop);
  }
  /// A point whose diagnostics and ẋ the caller evaluated (rk4's steps: ẋ is its dense output's too).
  PointStop given_point(const State& x, double t, const Diagnostics& d, const State& dxdt, const DenseOutput* dense) {
    return metrics_.observe_point(t, x.data(), d, rates(x.data(), dxdt.data()), dense, true);
  }
  const State& last_dxdt() const { return dxdt_; }
  void sample(const State& x, double t, bool last) {
    last_t_ = t;
    // The samples' metrics read the state, the reference and the load alone; the closed loop is
    // evaluated only for a kept trajectory sample (its series), ẋ not needed.
    metrics_.observe_sample(t, x, evaluate_reference(s_.reference, t), cl_.plant().load_position(x.data()));
    if (traj_ && traj_->keeps(index_, last)) {
      cl_.evaluate(x, t, nullptr, diag_);
      traj_->observe(index_, t, x, diag_, last);
    }
    ++index_;
  }

  void mark_last(double t) { last_t_ = t; }
  /// dT_i/dt at x (Plant::cables).
  const double* rates(const double* x, const double* dxdt) {
    Vec3 p_load;
    bool on_ground = false, over = false;
    cl_.plant().cables(x, tension_scratch_.data(), p_load, on_ground, over, dxdt, tension_rate_.data());
    return tension_rate_.data();
  }

  void check_wall(double t) const {
    const double budget = s_.integration.max_wall_seconds;
    if (budget > 0 && std::chrono::duration<double>(Clock::now() - start_).count() > budget)
      throw StopRun{RunStatus::timeout, "wall-time budget of " + format_number(budget, 4) + " s spent at t = " + format_number(t, 4) + " s"};
  }

  const MetricAccumulator& metrics() const { return metrics_; }
  /// The run is over: the final values from the last sample's state.
  void finish(const State& last_sample) {
    if (metrics_.samples() > 0) metrics_.final_sample_state(last_sample.data());
  }
  double last_t() const { return last_t_; }
  Trajectory take_trajectory() { return traj_ ? traj_->take() : Trajectory{}; }

 private:
  ClosedLoop& cl_;  // the stepper's: last_outputs reads its last evaluation
  const Scenario& s_;
  Clock::time_point start_;
  Diagnostics diag_, point_diag_;
  State dxdt_;
  std::vector<double> tension_rate_, tension_scratch_;  // per cable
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
  validate_scenario(s);  // one built in code has not been through scenario_from_json
  const IntegrationParams ip = with_default_tolerances(s.integration);
  ClosedLoop cl(s);
  const double dt_out = ip.dt_out;
  const long n_out = static_cast<long>(std::floor(ip.t_end / dt_out + 1e-9));

  RunResult res;
  State x_obs = cl.initial_state();  // the state handed to the observer
  if (!opt.initial_state.empty()) {
    if (opt.initial_state.size() != x_obs.size())
      throw InputError("initial_state", "has " + std::to_string(opt.initial_state.size()) + " entries; this scenario's state has " +
                                            std::to_string(x_obs.size()) + " (MODEL.md §6)");
    x_obs = opt.initial_state;
  }
  StageState x(x_obs.begin(), x_obs.end());
  CountingSystem sys{&cl};
  SplitSystem split{&cl};
  long step_calls = 0;          // steps taken (for the adaptive steppers: accepted by their error control)
  long control_rejections = 0;  // adaptive steppers: attempts their error control rejected
  Observer obs(cl, s, opt, start, static_cast<std::size_t>(n_out + 1));
  RunCost cost;

  const int max_steps = max_steps_per_sample(dt_out);
  const double t_horizon = static_cast<double>(n_out) * dt_out;  // the last sample's time
  const double t_settle = ip.t_end - s.metrics.settle_fraction * ip.t_end;
  double t_stepper = 0.0, dt_stepper = ip.dt;  // where the stepper is, and its next step (s)
  long k = 1;  // the next sample
  auto t_sample = [&](long j) { return static_cast<double>(j) * dt_out; };
  // A stop found at a point: the point at its time, the samples before it, a last sample at it.
  State x_point = x_obs;
  std::optional<State> nan_state;
  auto stop_run = [&](const PointStop& stop, double t_point, const DenseOutput* dense, auto&& state_at) {
    if (stop.t < t_point) {
      state_at(stop.t, x_point);
      obs.full_point(x_point, stop.t, dense, false);
    }
    for (; k <= n_out && t_sample(k) < stop.t; ++k) {
      state_at(t_sample(k), x_obs);
      obs.sample(x_obs, t_sample(k), false);
    }
    state_at(stop.t, x_point);
    if (all_finite(x_point.data(), static_cast<long>(x_point.size()))) {
      x_obs = x_point;
      obs.sample(x_obs, stop.t, true);
    } else {
      nan_state = x_point;  // a NaN state has no sample; it is the run's final state
      obs.mark_last(stop.t);
    }
    throw StopRun{stop.status, stop.what + " at t = " + format_number(stop.t, 4) + " s", stop.t};
  };
  // The points a step ending at tb brings, in time order: the settle window's start, then the
  // step's end (end_point()) or, past the horizon, the horizon's end.
  bool settle_pending = t_settle > 0.0 && t_settle < t_horizon;
  auto step_points = [&](double tb, const DenseOutput& dense, auto&& state_at, auto&& end_point) {
    auto point = [&](double t) {
      state_at(t, x_point);
      const PointStop stop = obs.full_point(x_point, t, &dense);
      if (stop.status != RunStatus::ok) stop_run(stop, t, &dense, state_at);
    };
    if (settle_pending && t_settle <= tb) {
      settle_pending = false;
      point(t_settle);
    }
    if (tb >= t_horizon) return point(t_horizon);
    const PointStop stop = end_point();
    if (stop.status != RunStatus::ok) stop_run(stop, tb, &dense, state_at);
  };
  try {
    {
      const PointStop stop = obs.full_point(x_obs, 0.0, nullptr);
      if (stop.status != RunStatus::ok) {
        obs.sample(x_obs, 0.0, true);
        throw StopRun{stop.status, stop.what + " at t = 0 s", 0.0};
      }
      obs.sample(x_obs, 0.0, n_out == 0);
    }
    if (ip.stepper == StepperKind::rk4) {
      // Fixed steps t_j = j dt, whatever dt_out; samples between them on the cubic Hermite of the
      // steps' ends and derivatives (one evaluation more per step), a point at every step.
      Rk4Stepper rk;
      HermiteDense dense;
      dense.yb = x_obs;
      dense.fb = obs.last_dxdt();  // ẋ(0) of the first point
      dense.ya = dense.fa = dense.yb;
      Diagnostics diag_b = cl.make_diagnostics();
      auto state_at = [&](double t, State& out) { dense.state_at(t, out); };
      for (long j = 0; k <= n_out; ++j) {
        const double ta = static_cast<double>(j) * ip.dt, tb = static_cast<double>(j + 1) * ip.dt;
        t_stepper = ta;
        rk.do_step(std::ref(sys), x, ta, ip.dt);
        ++step_calls;
        ++cost.steps_accepted;
        t_stepper = tb;
        // The wall clock every 256 steps (at every sample it was dearer: bench/README.md
        // "AVX-512 and the observer"), and once at the end.
        if ((step_calls & 255) == 0) obs.check_wall(t_stepper);
        std::swap(dense.ya, dense.yb);
        std::swap(dense.fa, dense.fb);
        dense.ta = ta;
        dense.tb = tb;
        std::copy(x.data(), x.data() + x.size(), dense.yb.begin());
        cl.evaluate(dense.yb, tb, &dense.fb, diag_b);
        step_points(tb, dense, state_at, [&] { return obs.given_point(dense.yb, tb, diag_b, dense.fb, &dense); });
        for (; k <= n_out && t_sample(k) <= tb + 1e-12 * std::max(1.0, tb); ++k) {
          // A sample on a step (to rounding: k dt_out = j dt) is the step's state.
          if (std::abs(t_sample(k) - tb) <= 1e-12 * std::max(1.0, tb))
            x_obs = dense.yb;
          else
            state_at(t_sample(k), x_obs);
          obs.sample(x_obs, t_sample(k), k == n_out);
        }
      }
    } else {
      // The adaptive steppers: step, locate switches, take the step's end as a point (and the
      // settle window's start and the horizon's end on the dense output), sample every t_k.
      SwitchLocator<Plant> sw(cl.plant(), x.size(), cost.stepper_restarts);
      auto integrate = [&](auto& stepper, auto&& step, const double* const& last_dxdt) {
        using Stepper = std::decay_t<decltype(stepper)>;
        StepperDense<Stepper> dense;
        dense.stepper = &stepper;
        auto state_at = [&](double t, State& out) { stepper.calc_state(t, out); };
        stepper.initialize(x, 0.0, ip.dt);
        odeint::max_step_checker checker(max_steps);
        while (k <= n_out) {
          step();
          ++step_calls;
          if (!sw.after_step(stepper)) {  // else discarded: it stepped over a switch
            ++cost.steps_accepted;
            const double tb = stepper.current_time();
            step_points(tb, dense, state_at,
                        [&] { return obs.step_point(stepper.current_state().data(), tb, last_dxdt, &dense); });
            bool sampled = false;
            for (; k <= n_out && t_sample(k) <= tb; ++k, sampled = true) {
              stepper.calc_state(t_sample(k), x_obs);
              obs.sample(x_obs, t_sample(k), k == n_out);
            }
            if (sampled) checker.reset();
          }
          sw.finish(stepper);  // a restart the locator asked for, after the step's dense output was used
          // Where the stepper is after the locator, which may have restarted it and set its next step.
          t_stepper = stepper.current_time();
          checker();
          if ((step_calls & 255) == 0) obs.check_wall(t_stepper);
          const double next = stepper.current_time_step();
          dt_stepper = next;
          if (k <= n_out && !(next > 1e-12 * std::max(1.0, std::abs(t_stepper))))
            throw StopRun{RunStatus::step_failed, "step size underflow (dt = " + format_number(next, 4) + " s) at t = " +
                                                      format_number(t_stepper, 4) + " s"};
        }
      };
      if (ip.stepper == StepperKind::dopri5 || ip.stepper == StepperKind::bs3) {
        const std::optional<StageState> weights = rate_weights(cl.layout(), ip.rate_tol_scale);
        const StageState* w = weights ? &*weights : nullptr;
        auto run_explicit = [&](auto stepper) {
          integrate(stepper, [&] { stepper.do_step(std::ref(sys)); }, sys.last_dxdt);
        };
        if (ip.stepper == StepperKind::dopri5)
          run_explicit(make_dopri5_dense(ip.abs_tol, ip.rel_tol, w, &control_rejections));
        else
          run_explicit(make_bs3_dense(ip.abs_tol, ip.rel_tol, w, &control_rejections));
      } else {
        ImexArk43<SplitSystem> stepper(split, ip.abs_tol, ip.rel_tol);
        try {
          integrate(stepper, [&] { stepper.do_step(); }, split.last_dxdt);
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
    res.t_fail = !std::isnan(stop.t) ? stop.t : t_stepper;
    if (stop.status == RunStatus::timeout) res.t_fail = std::max(t_stepper, obs.last_t());
  } catch (const odeint::odeint_error& e) {
    // max_step_checker (no_progress_error) or the steppers' failed-step checks (step_adjustment_error),
    // said in slung's words: which stepper, where, how small its steps were, what to try.
    res.status = RunStatus::step_failed;
    const bool stuck = dynamic_cast<const odeint::no_progress_error*>(&e) != nullptr;
    res.message = std::string(stepper_name(ip.stepper)) + " could not advance at t = " + format_number(t_stepper, 4) +
                  " s (step size " + format_number(dt_stepper, 4) + " s): " +
                  (stuck ? "more than " + std::to_string(max_steps) + " steps between two samples"
                         : "500 attempts in a row rejected by its error control") +
                  "; the motion is too fast or too stiff for it here (a cable or ground contact much stiffer than the "
                  "default, or a team far larger): try integration.stepper \"ark4\" for stiff cables, looser "
                  "abs_tol/rel_tol, or a larger dt_out (Boost.Odeint: " + e.what() + ")";
    res.t_fail = t_stepper;
  }

  const MetricAccumulator& m = obs.metrics();
  // MODEL.md §8: a run that ended without a failure but did not do its job.
  if (res.status == RunStatus::ok) {
    const double err = m.tracking_settled_max(), limit = s.metrics.delivery_error_max;
    if (!m.lifted())
      res.message = "the load never lifted off the ground";
    else if (err > limit)
      res.message = "settled tracking error " + format_number(err, 4) + " m > metrics.delivery_error_max " +
                    format_number(limit, 4) + " m: the load was not delivered";
    if (!res.message.empty()) {
      res.status = RunStatus::not_delivered;
      res.t_fail = obs.last_t();  // decided at the end of the horizon
    }
  }
  if (m.reference_moving_in_settled()) {
    if (!res.message.empty()) res.message += "; ";
    res.message += "warning: the reference still moves in the settled window (t >= " + format_number(m.settle_start(), 4) +
                   " s); settled metrics include the transient";
  }

  // MODEL.md §9: the measured inputs are extrema of the continuous trajectory (§8).
  uub::Inputs in;
  in.eps_z = s.uub.eps_z;
  in.ds_z_measured = !s.uub.ds_z.has_value();
  in.ds_z = s.uub.ds_z.value_or(m.max_cable_accel());
  in.m_z_measured = !s.uub.m_z.has_value();
  in.m_z = s.uub.m_z.value_or(m.max_weight_norm());
  in.h_z_measured = !s.uub.h_z.has_value();
  // H_Z auto: sup |a_r| over the whole horizon, in closed form (a stopped run's included).
  in.h_z = s.uub.h_z.value_or(reference_accel_max(s.reference, ip.t_end));
  const NngdacParams& g = s.control.nngdac;
  const uub::Measured meas{m.e1_settled_max(), m.r_settled_max(), m.phi_settled_max()};
  try {
    const uub::Bound b = uub::compute_bound(graph_matrices(s.graph), g.k, g.rho, g.delta,
                                            s.control.rbf.neurons + (s.control.rbf.bias ? 1 : 0), in);
    res.uub = uub::uub_values(b, in, g.k, g.rho, g.delta, meas);
  } catch (const std::invalid_argument&) {
    res.uub.assign(uub_columns().size(), std::numeric_limits<double>::quiet_NaN());
  }

  obs.finish(x_obs);  // x_obs: the last sample's state
  res.final_state = nan_state ? *nan_state : x_obs;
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
