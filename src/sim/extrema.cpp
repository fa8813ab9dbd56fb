// The metrics' points (MODEL.md §7–§8): extrema and events of the continuous trajectory, at every
// accepted step's end and inside steps on the dense output; stops located there.
#include <slung/sim/metrics.hpp>

#include <slung/number_text.hpp>

#include <slung/dynamics/vmath.hpp>

#include <Eigen/Geometry>

#include <boost/math/tools/minima.hpp>
#include <boost/math/tools/toms748_solve.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace slung {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();


double min_or_first(double least, double c) { return std::isnan(least) ? c : std::min(least, c); }

// Monotone stand-ins without roots for the points: cos σ |cos σ| and cos² α (α ∈ [0, π/2]).
double swing_signed_cos_sq(const Vec3& d) {
  const double n2 = d.squaredNorm();
  if (n2 < 1e-18) return 1.0;
  return std::clamp(-d.z() * std::abs(d.z()) / n2, -1.0, 1.0);
}

double out_of_plane_cos_sq(const Vec3& p1, const Vec3& p2, const Vec3& pl) {
  const Vec3 u = p2 - p1;
  const Vec3 n_load = u.cross(pl - p1);
  const Vec3 n_vert = u.cross(Vec3::UnitZ());
  const double a2 = n_load.squaredNorm(), b2 = n_vert.squaredNorm(), u2 = u.squaredNorm();
  if (a2 < 1e-18 * std::max(1.0, u2) * std::max(1.0, u2) || b2 < 1e-18 * std::max(1.0, u2)) return 1.0;
  const double dot = n_load.dot(n_vert);
  return std::clamp(dot * dot / (a2 * b2), 0.0, 1.0);
}


// The largest value inside (0, h) of the cubic Hermite through (0, q0) and
// (h, q1) with slopes m0, m1 (−inf if it has no interior maximum). The
// trigger for a search on the dense output, never a value itself.
inline double hermite_interior_max(double q0, double m0, double q1, double m1, double h) {
  if (!(h > 0.0) || !std::isfinite(m0) || !std::isfinite(m1)) return -kInf;
  const double a = 6 * q0 + 3 * h * m0 - 6 * q1 + 3 * h * m1;  // q'(s) = a s² + b s + c on s ∈ (0, 1)
  const double b = -6 * q0 - 4 * h * m0 + 6 * q1 - 2 * h * m1;
  const double c = h * m0;
  auto value = [&](double s) {
    const double s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * q1 + (s3 - s2) * h * m1;
  };
  double best = -kInf;
  auto consider = [&](double s) {
    if (s > 0.0 && s < 1.0 && 2 * a * s + b < 0.0) best = std::max(best, value(s));
  };
  if (std::abs(a) < 1e-300) {
    if (b != 0.0) consider(-c / b);
  } else {
    const double disc = b * b - 4 * a * c;
    if (disc >= 0.0) {
      const double r = std::sqrt(disc);
      consider((-b + r) / (2 * a));
      consider((-b - r) / (2 * a));
    }
  }
  return best;
}

// Whether that cubic rises above `best` inside the step. Its Bernstein control points q0 + h m0/3 and
// q1 − h m1/3 bound it (convex hull): most steps are ruled out by two products, the exact test runs
// for the rest.
[[gnu::always_inline]] inline bool hermite_exceeds(double q0, double m0, double q1, double m1, double h, double best) {
  if (!(q0 + h * m0 / 3.0 > best || q1 - h * m1 / 3.0 > best)) return false;
  return hermite_interior_max(q0, m0, q1, m1, h) > best;
}

[[gnu::always_inline]] inline bool hermite_falls_below(double q0, double m0, double q1, double m1, double h, double best) {
  return hermite_exceeds(-q0, -m0, -q1, -m1, h, -best);
}

// The maximum of f on [a, b] (Brent), with its argument.
template <class F>
std::pair<double, double> maximise(F&& f, double a, double b) {
  std::uintmax_t iters = 60;
  const auto r = boost::math::tools::brent_find_minima([&](double t) { return -f(t); }, a, b,
                                                       std::numeric_limits<double>::digits / 2, iters);
  return {r.first, -r.second};
}

// A root of g on [a, b] with g(a) > 0 ≥ g(b): the earliest time with g ≤ 0 to rounding (TOMS 748).
template <class G>
double first_nonpositive(G&& g, double a, double b, double ga, double gb) {
  if (!(ga > 0.0)) return a;
  if (!(gb <= 0.0)) return b;
  std::uintmax_t iters = 60;
  try {
    const auto r = boost::math::tools::toms748_solve(g, a, b, ga, gb, boost::math::tools::eps_tolerance<double>(), iters);
    return r.second;
  } catch (const std::exception&) {  // a bracket TOMS 748 cannot use: the end of the segment
    return b;
  }
}

// min over UAVs of cos φ cos θ (the cosine of the tilt, MODEL.md §8): < 0 is a flip. `uav` gets the UAV.
double least_cos_tilt(const StateLayout& l, const double* x, int* uav = nullptr) {
  const auto xv = view(l, x);
  double least = kInf;
  for (int i = 0; i < l.n_uav; ++i) {
    const double c = std::cos(xv.euler(i).x()) * std::cos(xv.euler(i).y());
    if (!(c >= least)) {
      least = c;
      if (uav != nullptr) *uav = i;
    }
  }
  return least;
}

// Whether a UAV may have tilted past 90°: cos x ≥ 1 − x²/2, so both bounds positive rule it out
// without a cos (most points).
bool may_be_flipped(const StateLayout& l, const double* x) {
  const auto xv = view(l, x);
  for (int i = 0; i < l.n_uav; ++i) {
    const double phi = xv.euler(i).x(), theta = xv.euler(i).y();
    if (!(1.0 - 0.5 * phi * phi > 0.0 && 1.0 - 0.5 * theta * theta > 0.0)) return true;
  }
  return false;
}

}  // namespace

// Squared distance from p to the segment [a, b] (no root: the points compare squares).
double point_segment_distance_sq(const Vec3& p, const Vec3& a, const Vec3& b, double inv_len2) {
  const Vec3 ab = b - a;
  if (!(inv_len2 > 0.0)) return (p - a).squaredNorm();
  const double s = std::clamp((p - a).dot(ab) * inv_len2, 0.0, 1.0);
  return (p - (a + s * ab)).squaredNorm();
}

void MetricAccumulator::geometry(const double* x, const Vec3& p_load, const Vec3& v_load, bool v_load_known,
                                 const Vec3& p_ref, PointGeometry& g) const {
  const auto xv = view(layout_, x);
  const int n = layout_.n_uav;
  const auto& obstacles = s_->obstacles;
  const std::size_t no = obstacles.size();
  g.margin = kInf;
  g.ref_distance_sq = 0.0;
  for (int i = 0; i < n; ++i) {
    const Vec3 p = xv.uav_position(i), v = xv.uav_velocity(i);
    const double dr = (p - p_ref).squaredNorm();
    g.ref_distance_sq = dr > g.ref_distance_sq || std::isnan(dr) ? dr : g.ref_distance_sq;
    if (no == 0) continue;
    const double len2 = (p_load - p).squaredNorm(), inv_len2 = len2 > 0.0 ? 1.0 / len2 : 0.0;
    for (std::size_t o = 0; o < no; ++o) {
      const Vec3 dv = p - obstacles[o].center;
      const std::size_t k = static_cast<std::size_t>(i) * no + o;
      g.dist_sq[k] = dv.squaredNorm();
      g.dist_sq_rate[k] = 2.0 * dv.dot(v);
      g.cable_dist_sq[k] = point_segment_distance_sq(obstacles[o].center, p, p_load, inv_len2);
      g.margin = std::min({g.margin, g.dist_sq[k] - reach_uav_sq_[o], g.cable_dist_sq[k] - reach_cable_sq_[o]});
    }
  }
  for (std::size_t o = 0; o < no; ++o) {
    const Vec3 dv = p_load - obstacles[o].center;
    const std::size_t k = static_cast<std::size_t>(n) * no + o;
    g.dist_sq[k] = dv.squaredNorm();
    g.dist_sq_rate[k] = v_load_known ? 2.0 * dv.dot(v_load) : kNaN;
    g.margin = std::min(g.margin, g.dist_sq[k] - reach_load_sq_[o]);
  }
  for (std::size_t k = 0; k < pair_.size(); ++k) {
    const Vec3 dp = xv.uav_position(pair_[k].i) - xv.uav_position(pair_[k].j);
    g.pair_sq[k] = dp.squaredNorm();
    g.pair_sq_rate[k] = 2.0 * dp.dot(xv.uav_velocity(pair_[k].i) - xv.uav_velocity(pair_[k].j));
    g.margin = std::min(g.margin, g.pair_sq[k] - pair_reach_sq_);
  }
}

Vec3 MetricAccumulator::probe(double t, const DenseOutput& dense, bool* on_ground) const {
  dense.state_at(t, probe_);
  Vec3 p_load;
  bool ground = false, over = false;
  plant_->cables(probe_.data(), probe_tension_.data(), p_load, ground, over);
  if (on_ground != nullptr) *on_ground = ground;
  return p_load;
}

const MetricAccumulator::PointGeometry& MetricAccumulator::dense_geometry(double t, const DenseOutput& dense) const {
  const Vec3 p_load = probe(t, dense);
  const Vec3 v_load = layout_.load_states ? Vec3(view(layout_, probe_).load_velocity()) : Vec3::Zero();
  geometry(probe_.data(), p_load, v_load, layout_.load_states, evaluate_reference(s_->reference, t).p, geo_probe_);
  return geo_probe_;
}

double MetricAccumulator::first_collision(double t, const PointGeometry& g, const DenseOutput* dense) const {
  const bool have = points_ > 0 && dense != nullptr && plant_ != nullptr;
  if (!have) return g.margin < 0.0 ? t : kNaN;
  const double tp = t_point_, h = t - tp;
  if (!(geo_prev_.margin >= 0.0)) return kNaN;  // ongoing (or undefined) since an earlier point
  auto margin = [&](double tt) { return dense_geometry(tt, *dense).margin; };
  if (g.margin < 0.0) return first_nonpositive(margin, tp, t, geo_prev_.margin, g.margin);
  // Both ends clear: a dip between them, from the squared distances' slopes at the ends.
  double t_dip = kNaN, deepest = 0.0;
  auto dip = [&](double q0, double m0, double q1, double m1, double limit) {
    if (hermite_falls_below(q0, m0, q1, m1, h, limit + 1e-3 * std::abs(q1 - q0) + 1e-12)) {
      const auto r = maximise([&](double tt) { return -margin(tt); }, tp, t);
      if (-r.second < deepest) {
        deepest = -r.second;
        t_dip = r.first;
      }
    }
  };
  const std::size_t no = s_->obstacles.size();
  for (std::size_t body = 0, k = 0; body <= static_cast<std::size_t>(layout_.n_uav); ++body)  // the UAVs, then the load
    for (std::size_t o = 0; o < no; ++o, ++k)
      dip(geo_prev_.dist_sq[k], geo_prev_.dist_sq_rate[k], g.dist_sq[k], g.dist_sq_rate[k],
          body < static_cast<std::size_t>(layout_.n_uav) ? reach_uav_sq_[o] : reach_load_sq_[o]);
  for (std::size_t k = 0; k < g.pair_sq.size(); ++k)
    dip(geo_prev_.pair_sq[k], geo_prev_.pair_sq_rate[k], g.pair_sq[k], g.pair_sq_rate[k], pair_reach_sq_);
  if (std::isnan(t_dip)) return kNaN;
  return first_nonpositive(margin, tp, t_dip, geo_prev_.margin, deepest);
}

PointStop MetricAccumulator::locate_flip(double t, const double* x, const DenseOutput* dense) const {
  const bool have = points_ > 0 && dense != nullptr && plant_ != nullptr && !geo_prev_.flipped;
  int uav = 0;
  const double c = least_cos_tilt(layout_, x, &uav);
  double tf = t;
  if (have) {
    dense->state_at(t_point_, probe_);
    const double c0 = least_cos_tilt(layout_, probe_.data());
    tf = first_nonpositive(
        [&](double tt) {
          dense->state_at(tt, probe_);
          return least_cos_tilt(layout_, probe_.data());
        },
        t_point_, t, c0, c);
    dense->state_at(tf, probe_);
    least_cos_tilt(layout_, probe_.data(), &uav);
  }
  return {RunStatus::flipped, tf, "UAV " + std::to_string(uav + 1) + " flipped: its tilt passed 90°"};
}

PointStop MetricAccumulator::locate_stop(double t, const PointGeometry& g, const double* x,
                                         const DenseOutput* dense) const {
  const bool have = points_ > 0 && dense != nullptr && plant_ != nullptr;
  const double radius = s_->integration.divergence_radius, radius_sq = radius * radius;
  if (!g.finite) return {RunStatus::diverged, t, "state holds NaN/Inf"};
  if (!(g.ref_distance_sq <= radius_sq)) {
    double te = t;
    if (have && geo_prev_.ref_distance_sq <= radius_sq)
      te = first_nonpositive([&](double tt) { return radius_sq - dense_geometry(tt, *dense).ref_distance_sq; }, t_point_,
                             t, radius_sq - geo_prev_.ref_distance_sq, radius_sq - g.ref_distance_sq);
    return {RunStatus::diverged, te, "a UAV is farther than divergence_radius " + format_number(radius, 4) + " m from the reference"};
  }
  if (g.overstretched)
    return {RunStatus::cable_overstretched, t, "quasi-static cables cannot reach the load (UAVs farther apart than l_1 + l_2)"};
  const PointStop flip = g.flipped ? locate_flip(t, x, dense) : PointStop{};
  if (s_->metrics.stop_on_collision && !collided_) {
    const double tc = first_collision(t, g, dense);
    collision_checked_ = true;  // the point's own check is this one
    pending_collision_ = tc;
    if (flip.status != RunStatus::ok && !(tc <= flip.t)) {  // the flip first: its point looks for collisions again
      collision_checked_ = false;
      pending_collision_ = kNaN;
      return flip;
    }
    if (!std::isnan(tc)) {
      const PointGeometry& gc = have && tc != t ? dense_geometry(tc, *dense) : g;
      double pair_min_sq = kInf;
      for (double d : gc.pair_sq) pair_min_sq = std::min(pair_min_sq, d);
      const double two_r = 2.0 * s_->metrics.uav_radius;
      // Say what touched: an obstacle clearance of 30 m next to a UAV pair 0.1 m apart misleads.
      const std::string what = pair_min_sq - pair_reach_sq_ <= gc.margin
                                   ? "UAVs " + format_number(std::sqrt(pair_min_sq), 4) + " m apart, 2 uav_radius = " +
                                         format_number(two_r, 4) + " m"
                                   : "obstacle clearance reached 0";
      return {RunStatus::collided, tc, what};
    }
  }
  return flip;
}

void MetricAccumulator::locate_clamps_with(const ClosedLoopModel& model) {
  loop_ = &model;
  probe_ws_ = std::make_shared<ClosedLoopWorkspace>(model);
  probe_diag_ = model.make_diagnostics();
}

double MetricAccumulator::clamped_time(int i, double e0, double e1, double t, const DenseOutput* dense) const {
  const double tp = t_point_, h = t - tp;
  const bool c0 = !(e0 <= 0.0), c1 = !(e1 <= 0.0);  // a NaN excess counts as clamped, as the mixer's flag
  if (c0 == c1) return c0 ? h : 0.0;
  if (std::isnan(e0) || std::isnan(e1)) return 0.5 * h;
  double tc = tp + h * (e0 / (e0 - e1));  // the linear interpolant's crossing
  if (loop_ != nullptr && dense != nullptr) {
    // Where the clamp starts (g = −excess falls to 0) or ends (g = excess), to 1e-3 of the segment:
    // a handful of evaluations of the closed loop, at the few segments where the flag changes.
    const double sign = c0 ? 1.0 : -1.0;
    auto g = [&](double tt) {
      dense->state_at(tt, probe_);
      loop_->evaluate(probe_, tt, nullptr, probe_diag_, *probe_ws_);
      return sign * probe_diag_.clamp_excess[static_cast<std::size_t>(i)];
    };
    std::uintmax_t iters = 20;
    try {
      const auto r = boost::math::tools::toms748_solve(
          g, tp, t, sign * e0, sign * e1,
          [h](double a, double b) { return std::abs(b - a) <= 1e-3 * h; }, iters);
      tc = 0.5 * (r.first + r.second);
    } catch (const std::exception&) {  // no bracket TOMS 748 can use: the interpolant's crossing
    }
  }
  return c0 ? tc - tp : t - tc;
}

PointStop MetricAccumulator::observe_point(double t, const double* x, const Diagnostics& d, const double* tension_rate,
                                           const DenseOutput* dense, bool check_stop) {
  const Vec3 v_load = layout_.load_states ? Vec3(view(layout_, x).load_velocity()) : Vec3::Zero();
  geometry(x, d.p_load, v_load, layout_.load_states, d.ref.p, geo_);
  geo_.finite = all_finite(x, layout_.size());
  geo_.overstretched = d.cable_overstretched;
  geo_.flipped = may_be_flipped(layout_, x) && least_cos_tilt(layout_, x) < 0.0;
  if (check_stop) {
    PointStop stop = locate_stop(t, geo_, x, dense);
    // A stop inside the segment: the caller takes the point at stop.t; a NaN state is no point.
    if (stop.status != RunStatus::ok && (stop.t < t || !geo_.finite)) return stop;
    if (stop.status != RunStatus::ok) {
      take_point(t, x, d, tension_rate, dense);
      return stop;
    }
  }
  take_point(t, x, d, tension_rate, dense);
  return {};
}

void MetricAccumulator::take_point(double t, const double* x, const Diagnostics& d, const double* tension_rate,
                                   const DenseOutput* dense) {
  const auto xv = view(layout_, x);
  const int n = layout_.n_uav;
  const bool settled = t >= t_settle_ - 1e-9;
  const bool have = points_ > 0 && dense != nullptr && plant_ != nullptr;
  const double tp = t_point_, h = t - tp;
  const Vec3& pr = d.ref.p;
  const bool dynamic = s_->plant.load.model == LoadModel::dynamic;

  auto lifted_at = [&](const double* tension, const Vec3& p_load, bool on_ground) {
    bool taut = false;
    for (int i = 0; i < n; ++i) taut = taut || tension[i] > 0.0;
    return dynamic ? (p_load.z() >= 0.0 && taut) : !on_ground;
  };
  if (!lifted_ && lifted_at(d.tension.data(), d.p_load, d.load_on_ground)) {
    lifted_ = true;
    liftoff_time_ = t;
    if (have) {  // the condition is a conjunction: bisect it on the dense output to 1e-9 s
      double lo = tp, hi = t;
      while (hi - lo > 1e-9 * std::max(1.0, std::abs(t))) {
        const double mid = 0.5 * (lo + hi);
        bool og = false;
        const Vec3 pl = probe(mid, *dense, &og);
        (lifted_at(probe_tension_.data(), pl, og) ? hi : lo) = mid;
      }
      liftoff_time_ = hi;
    }
  }
  if (d.load_on_ground) ground_last_time_ = t;

  // Collisions (the run may go on after one: stop_on_collision false).
  if (!collided_) {
    const double tc = collision_checked_ || !std::isnan(pending_collision_) ? pending_collision_ : first_collision(t, geo_, dense);
    if (!std::isnan(tc)) {
      collided_ = true;
      collision_time_ = tc;
    }
  }

  double cons_sq = 0, e1_sq = 0, r_sq = 0, u2 = 0;
  Vec3 mean = Vec3::Zero();
  const std::size_t no = s_->obstacles.size();
  // A body's clearance to obstacle k % no, in squared distances (a root only for a new minimum): at
  // the point, then inside the segment when the Hermite of |p − c|² dips below the least so far.
  auto lower_clearance = [&](double& least, std::size_t k, double reach, auto&& body) {
    const double q = geo_.dist_sq[k], below = least + reach;  // a new minimum: |p − c| < below
    if (below > 0.0 && q < below * below) least = std::sqrt(q) - reach;
    const double below_now = least + reach;
    if (have && below_now > 0.0 &&
        hermite_falls_below(geo_prev_.dist_sq[k], geo_prev_.dist_sq_rate[k], q, geo_.dist_sq_rate[k], h,
                            below_now * below_now)) {
      const Vec3 centre = s_->obstacles[k % no].center;
      const auto r = maximise(
          [&](double tt) {
            dense->state_at(tt, probe_);
            return -(body(view(layout_, probe_)) - centre).squaredNorm();
          },
          tp, t);
      least = std::min(least, std::sqrt(-r.second) - reach);
    }
  };
  for (int i = 0; i < n; ++i) {
    Uav& u = uav_[i];
    const Vec3 p = xv.uav_position(i);
    mean += p;
    const double e_sq = (p - offsets_[i] - pr).squaredNorm();  // the maxima squared, rooted at the end
    cons_sq += e_sq;
    u.track_max_sq = std::max(u.track_max_sq, e_sq);
    if (settled) u.track_settled_max_sq = std::isnan(u.track_settled_max_sq) ? e_sq : std::max(u.track_settled_max_sq, e_sq);

    const double w_sq = xv.weights(i).squaredNorm();
    u.w_max_sq = std::max(u.w_max_sq, w_sq);
    m_z_sq_ = std::max(m_z_sq_, w_sq);

    // Tension: at the point, and inside the segment where its end values and slopes put a maximum
    // above the largest so far (then located on the dense output).
    const double tension = d.tension[i];
    const double rate = tension_rate != nullptr ? tension_rate[i] : kNaN;
    if (tension > u.tension_max) {
      u.tension_max = tension;
      u.tension_max_time = t;
    }
    if (have && hermite_exceeds(u.tension_prev, u.tension_rate_prev, tension, rate, h, u.tension_max)) {
      const auto r = maximise(
          [&](double tt) {
            probe(tt, *dense);
            return probe_tension_[i];
          },
          tp, t);
      if (r.second > u.tension_max) {
        u.tension_max = r.second;
        u.tension_max_time = r.first;
      }
    }
    u.tension_prev = tension;
    u.tension_rate_prev = rate;
    if (lifted_) {
      const bool taut = tension > 0.0;
      if (u.taut_prev && !taut) ++slack_events_;
      u.taut_prev = taut;
    }

    if (settled) {
      e1_sq += d.e1[i].squaredNorm();
      r_sq += d.r[i].squaredNorm();
    }
    u1_max_ = std::max(u1_max_, d.u_applied[i](0));
    // Effort and the time clamped, over the points, so that they are properties of the trajectory
    // as the extrema are (no dt_out in them): the clamp's start or end inside a segment where the
    // linear interpolant of the clamp excess crosses 0.
    u2 += d.u_cmd[i].squaredNorm();
    const double excess = d.clamp_excess[i];
    if (points_ > 0) u.sat_time += clamped_time(i, u.excess_prev, excess, t, have ? dense : nullptr);
    u.excess_prev = excess;
    // acos once, at the end. cos x ≥ 1 − x²/2, so a point whose lower bound of cos φ cos θ is above
    // the least so far (by far more than rounding) cannot lower it: no cos calls for most points.
    const double phi = xv.euler(i).x(), theta = xv.euler(i).y();
    const double a = 1.0 - 0.5 * phi * phi, b = 1.0 - 0.5 * theta * theta;
    if (!(a > 0.0 && b > 0.0 && a * b > min_cos_tilt_ + 1e-12))
      min_cos_tilt_ = std::min(min_cos_tilt_, std::cos(phi) * std::cos(theta));
    apf_max_sq_ = std::max(apf_max_sq_, d.a_obs[i].squaredNorm());

    // Clearances at the point, and their minima inside the segment (slopes from the velocities).
    for (std::size_t o = 0; o < no; ++o) {
      const std::size_t k = static_cast<std::size_t>(i) * no + o;
      lower_clearance(u.clearance_min, k, s_->obstacles[o].radius + s_->metrics.uav_radius,
                      [i](const auto& v) { return Vec3(v.uav_position(i)); });
      clear_uav_ = std::min(clear_uav_, u.clearance_min);
      const double reach_c = s_->obstacles[o].radius + s_->metrics.cable_radius, below_c = clear_cable_ + reach_c;
      if (below_c > 0.0 && geo_.cable_dist_sq[k] < below_c * below_c) clear_cable_ = std::sqrt(geo_.cable_dist_sq[k]) - reach_c;
    }
  }
  for (std::size_t o = 0; o < no; ++o)
    lower_clearance(clear_load_, static_cast<std::size_t>(n) * no + o, s_->obstacles[o].radius + s_->metrics.load_radius,
                    [](const auto& v) { return Vec3(v.load_position()); });
  const double t_max = tension_max_overall();
  for (const Uav& u : uav_)
    if (u.tension_max == t_max) {
      tension_max_time_ = u.tension_max_time;
      break;
    }

  if (settled) {
    const double cons = std::sqrt(cons_sq);
    consensus_settled_max_ = std::isnan(consensus_settled_max_) ? cons : std::max(consensus_settled_max_, cons);
    e1_settled_max_ = std::isnan(e1_settled_max_) ? std::sqrt(e1_sq) : std::max(e1_settled_max_, std::sqrt(e1_sq));
    r_settled_max_ = std::isnan(r_settled_max_) ? std::sqrt(r_sq) : std::max(r_settled_max_, std::sqrt(r_sq));
  }

  for (std::size_t k = 0; k < pair_.size(); ++k) {
    Pair& pp = pair_[k];
    double lo = geo_.pair_sq[k], hi = geo_.pair_sq[k];
    if (have) {
      auto dist_sq = [&](double tt) {
        dense->state_at(tt, probe_);
        const auto pv = view(layout_, probe_);
        return (Vec3(pv.uav_position(pp.i)) - Vec3(pv.uav_position(pp.j))).squaredNorm();
      };
      const double q0 = geo_prev_.pair_sq[k], m0 = geo_prev_.pair_sq_rate[k], m1 = geo_.pair_sq_rate[k];
      if (hermite_falls_below(q0, m0, lo, m1, h, pp.d_min_sq))
        lo = std::min(lo, -maximise([&](double tt) { return -dist_sq(tt); }, tp, t).second);
      if (hermite_exceeds(q0, m0, hi, m1, h, pp.d_max_sq)) hi = std::max(hi, maximise(dist_sq, tp, t).second);
    }
    pp.d_min_sq = std::min(pp.d_min_sq, lo);
    pp.d_max_sq = std::max(pp.d_max_sq, hi);
    dist_min_all_sq_ = std::min(dist_min_all_sq_, lo);
  }

  mean /= n;
  const double cos_sigma = swing_signed_cos_sq(d.p_load - mean);
  swing_cos_min_ = std::min(swing_cos_min_, cos_sigma);
  if (lifted_) swing_cos_min_lifted_ = min_or_first(swing_cos_min_lifted_, cos_sigma);
  if (settled) swing_cos_min_settled_ = min_or_first(swing_cos_min_settled_, cos_sigma);
  if (n == 2 && lifted_)
    alpha_cos_min_lifted_ =
        min_or_first(alpha_cos_min_lifted_, out_of_plane_cos_sq(xv.uav_position(0), xv.uav_position(1), d.p_load));

  if (points_ > 0) effort_ += 0.5 * h * (u2 + u2_prev_);
  else t_point_first_ = t;
  u2_prev_ = u2;

  std::swap(geo_, geo_prev_);
  pending_collision_ = kNaN;
  collision_checked_ = false;
  t_point_ = t;
  ++points_;
}


SampleEvents MetricAccumulator::observe(double t, const State& x, const Diagnostics& d) {
  observe_point(t, x.data(), d, nullptr, nullptr, false);
  observe_sample(t, x, d.ref, d.p_load);
  final_sample_state(x.data());
  SampleEvents ev;
  ev.min_clearance = kInf;
  ev.min_pair_distance = kInf;
  const PointGeometry& g = geo_prev_;  // the point just taken
  const std::size_t no = s_->obstacles.size(), n = static_cast<std::size_t>(layout_.n_uav);
  for (std::size_t k = 0; k < g.dist_sq.size(); ++k) {
    const Obstacle& o = s_->obstacles[k % no];
    const double r = k < n * no ? s_->metrics.uav_radius : s_->metrics.load_radius;
    ev.min_clearance = std::min(ev.min_clearance, std::sqrt(g.dist_sq[k]) - o.radius - r);
  }
  for (std::size_t k = 0; k < g.cable_dist_sq.size(); ++k)
    ev.min_clearance = std::min(ev.min_clearance, std::sqrt(g.cable_dist_sq[k]) - s_->obstacles[k % no].radius -
                                                      s_->metrics.cable_radius);
  for (double p : g.pair_sq) ev.min_pair_distance = std::min(ev.min_pair_distance, std::sqrt(p));
  ev.collision = g.margin < 0.0;
  return ev;
}

}  // namespace slung
