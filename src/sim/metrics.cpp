// Online metrics of MODEL.md §8 and the metric column catalogue.
#include <slung/sim/metrics.hpp>

#include <slung/dynamics/vmath.hpp>

#include <Eigen/Geometry>

#include <boost/math/tools/minima.hpp>
#include <boost/math/tools/toms748_solve.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <string>

namespace slung {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string uav_suffix(int i) { return "_uav" + std::to_string(i + 1); }

// 1-based pair name: "12" for N < 10, "1_12" otherwise (unambiguous).
std::string pair_suffix(int i, int j, int n) {
  if (n < 10) return "_" + std::to_string(i + 1) + std::to_string(j + 1);
  return "_" + std::to_string(i + 1) + "_" + std::to_string(j + 1);
}

double nan_if(bool undefined, double v) { return undefined ? kNaN : v; }

std::string fmt_number(double v) {
  std::ostringstream o;
  o.precision(4);
  o << v;
  return o.str();
}

}  // namespace

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0) return (p - a).norm();
  const double s = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return (p - (a + s * ab)).norm();
}

double swing_angle(const Vec3& d) {
  const double n = d.norm();
  if (n < 1e-9) return 0.0;
  return std::acos(std::clamp(-d.z() / n, -1.0, 1.0));
}

double out_of_plane_angle(const Vec3& p1, const Vec3& p2, const Vec3& pl) {
  const Vec3 u = p2 - p1;
  const Vec3 n_load = u.cross(pl - p1);
  const Vec3 n_vert = u.cross(Vec3::UnitZ());
  const double a = n_load.norm(), b = n_vert.norm();
  if (a < 1e-9 * std::max(1.0, u.squaredNorm()) || b < 1e-9 * std::max(1.0, u.norm())) return 0.0;
  return std::acos(std::clamp(std::abs(n_load.dot(n_vert)) / (a * b), 0.0, 1.0));
}

double cable_angle(const Vec3& p_uav, const Vec3& p_load) { return swing_angle(p_load - p_uav); }

void MetricAccumulator::init(int n) {
  uav_.assign(n, Uav{});
  for (auto& u : uav_) {
    u.track_settled_max = kNaN;
    u.track_final = kNaN;
    u.clearance_min = kInf;
    u.w_final_sq = kNaN;
    u.chi_final_sq = kNaN;
    u.tension_max_time = kNaN;
  }
  pair_.clear();
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) pair_.push_back(Pair{i, j, 0.0, kInf, -kInf});
  t_last_ = kNaN;
  t_point_ = kNaN;
  tension_max_time_ = kNaN;
  consensus_settled_max_ = kNaN;
  dist_min_all_ = kInf;
  swing_max_lifted_ = kNaN;
  swing_max_settled_ = kNaN;
  alpha_max_lifted_ = kNaN;
  liftoff_time_ = kNaN;
  ground_last_time_ = kNaN;
  clear_uav_ = clear_load_ = clear_cable_ = kInf;
  collision_time_ = kNaN;
  pending_collision_ = kNaN;
  e1_settled_max_ = r_settled_max_ = kNaN;
}

MetricAccumulator::MetricAccumulator(int n) : s_(nullptr), layout_(n, 0, false), t_settle_(0), m_q_plant_(1) {
  init(n);
}

MetricAccumulator::MetricAccumulator(const Scenario& s, const StateLayout& layout, const Plant* plant)
    : s_(&s), plant_(plant), layout_(layout) {
  const double t_end = s.integration.t_end;
  t_settle_ = t_end - s.metrics.settle_fraction * t_end;
  m_q_plant_ = s.plant.uav.mass * s.plant.mass_scale;
  offsets_ = s.formation.offsets;
  init(layout.n_uav);
  for (auto& p : pair_) p.desired = (offsets_[p.i] - offsets_[p.j]).norm();
  const std::size_t n = static_cast<std::size_t>(layout.n_uav), no = s.obstacles.size();
  for (PointGeometry* g : {&geo_, &geo_prev_, &geo_probe_}) {
    g->clearance.assign((n + 1) * no, kInf);
    g->clearance_rate.assign((n + 1) * no, kNaN);
    g->cable_clearance.assign(n * no, kInf);
    g->pair.assign(pair_.size(), kInf);
    g->pair_rate.assign(pair_.size(), kNaN);
  }
  probe_.assign(static_cast<std::size_t>(layout.size()), 0.0);
  probe_tension_.assign(n, 0.0);
}

namespace {

// The largest value inside (0, h) of the cubic Hermite through (0, q0) and
// (h, q1) with slopes m0, m1 (−inf if it has no interior maximum). The
// trigger for a search on the dense output, never a value itself.
double hermite_interior_max(double q0, double m0, double q1, double m1, double h) {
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

double hermite_interior_min(double q0, double m0, double q1, double m1, double h) {
  return -hermite_interior_max(-q0, -m0, -q1, -m1, h);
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

}  // namespace

void MetricAccumulator::geometry(const double* x, const Vec3& p_load, const Vec3& v_load, bool v_load_known,
                                 const Vec3& p_ref, PointGeometry& g) const {
  const auto xv = view(layout_, x);
  const int n = layout_.n_uav;
  const auto& obstacles = s_->obstacles;
  const std::size_t no = obstacles.size();
  const double r_uav = s_->metrics.uav_radius, r_cable = s_->metrics.cable_radius, r_load = s_->metrics.load_radius;
  g.margin = kInf;
  g.ref_distance = 0.0;
  for (int i = 0; i < n; ++i) {
    const Vec3 p = xv.uav_position(i), v = xv.uav_velocity(i);
    const double dr = (p - p_ref).norm();
    g.ref_distance = dr > g.ref_distance || std::isnan(dr) ? dr : g.ref_distance;
    for (std::size_t o = 0; o < no; ++o) {
      const Vec3 dv = p - obstacles[o].center;
      const double dn = dv.norm();
      const std::size_t k = static_cast<std::size_t>(i) * no + o;
      const double c = dn - obstacles[o].radius - r_uav;
      g.clearance[k] = c;
      g.clearance_rate[k] = dn > 0.0 ? dv.dot(v) / dn : 0.0;
      const double cc = point_segment_distance(obstacles[o].center, p, p_load) - obstacles[o].radius - r_cable;
      g.cable_clearance[k] = cc;
      g.margin = std::min({g.margin, c, cc});
    }
  }
  for (std::size_t o = 0; o < no; ++o) {
    const Vec3 dv = p_load - obstacles[o].center;
    const double dn = dv.norm();
    const std::size_t k = static_cast<std::size_t>(n) * no + o;
    g.clearance[k] = dn - obstacles[o].radius - r_load;
    g.clearance_rate[k] = !v_load_known ? kNaN : dn > 0.0 ? dv.dot(v_load) / dn : 0.0;
    g.margin = std::min(g.margin, g.clearance[k]);
  }
  for (std::size_t k = 0; k < pair_.size(); ++k) {
    const Vec3 dp = xv.uav_position(pair_[k].i) - xv.uav_position(pair_[k].j);
    const double dist = dp.norm();
    g.pair[k] = dist;
    g.pair_rate[k] = dist > 0.0 ? dp.dot(xv.uav_velocity(pair_[k].i) - xv.uav_velocity(pair_[k].j)) / dist : 0.0;
    g.margin = std::min(g.margin, dist - 2.0 * r_uav);
  }
}

const MetricAccumulator::PointGeometry& MetricAccumulator::dense_geometry(double t, const DenseOutput& dense) const {
  dense.state_at(t, probe_);
  Vec3 p_load;
  bool on_ground = false, over = false;
  plant_->cables(probe_.data(), probe_tension_.data(), p_load, on_ground, over);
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
  // Both ends clear: a dip between them, from the clearances' and distances' slopes at the ends.
  double t_dip = kNaN, deepest = 0.0;
  auto dip = [&](double q0, double m0, double q1, double m1, double limit) {
    if (hermite_interior_min(q0, m0, q1, m1, h) < limit + 1e-3 * std::abs(q1 - q0) + 1e-12) {
      const auto r = maximise([&](double tt) { return -margin(tt); }, tp, t);
      if (-r.second < deepest) {
        deepest = -r.second;
        t_dip = r.first;
      }
    }
  };
  for (std::size_t k = 0; k < g.clearance.size(); ++k)
    dip(geo_prev_.clearance[k], geo_prev_.clearance_rate[k], g.clearance[k], g.clearance_rate[k], 0.0);
  const double two_r = 2.0 * s_->metrics.uav_radius;
  for (std::size_t k = 0; k < g.pair.size(); ++k)
    dip(geo_prev_.pair[k], geo_prev_.pair_rate[k], g.pair[k], g.pair_rate[k], two_r);
  if (std::isnan(t_dip)) return kNaN;
  return first_nonpositive(margin, tp, t_dip, geo_prev_.margin, deepest);
}

PointStop MetricAccumulator::locate_stop(double t, const PointGeometry& g, const DenseOutput* dense) const {
  const bool have = points_ > 0 && dense != nullptr && plant_ != nullptr;
  const double radius = s_->integration.divergence_radius;
  if (!g.finite) return {RunStatus::diverged, t, "state holds NaN/Inf"};
  if (!(g.ref_distance <= radius)) {
    double te = t;
    if (have && geo_prev_.ref_distance <= radius)
      te = first_nonpositive([&](double tt) { return radius - dense_geometry(tt, *dense).ref_distance; }, t_point_, t,
                             radius - geo_prev_.ref_distance, radius - g.ref_distance);
    return {RunStatus::diverged, te, "a UAV is farther than divergence_radius " + fmt_number(radius) + " m from the reference"};
  }
  if (g.overstretched)
    return {RunStatus::cable_overstretched, t, "quasi-static cables cannot reach the load (UAVs farther apart than l_1 + l_2)"};
  if (s_->metrics.stop_on_collision && !collided_) {
    const double tc = first_collision(t, g, dense);
    if (!std::isnan(tc)) {
      pending_collision_ = tc;
      const PointGeometry& gc = have && tc != t ? dense_geometry(tc, *dense) : g;
      double pair_min = kInf;
      for (double d : gc.pair) pair_min = std::min(pair_min, d);
      const double two_r = 2.0 * s_->metrics.uav_radius;
      // Say what touched: an obstacle clearance of 30 m next to a UAV pair 0.1 m apart misleads.
      const std::string what = pair_min - two_r <= gc.margin ? "UAVs " + fmt_number(pair_min) + " m apart, 2 uav_radius = " +
                                                                   fmt_number(two_r) + " m"
                                                             : "obstacle clearance reached 0";
      return {RunStatus::collided, tc, what};
    }
  }
  return {};
}

PointStop MetricAccumulator::observe_point(double t, const double* x, const Diagnostics& d, const double* dxdt,
                                           const DenseOutput* dense, bool check_stop) {
  const Vec3 v_load = layout_.load_states ? Vec3(view(layout_, x).load_velocity()) : Vec3::Zero();
  geometry(x, d.p_load, v_load, layout_.load_states, d.ref.p, geo_);
  geo_.finite = all_finite(x, layout_.size());
  geo_.overstretched = d.cable_overstretched;
  if (check_stop) {
    PointStop stop = locate_stop(t, geo_, dense);
    // A stop inside the segment: the caller takes the point at stop.t; a NaN state is no point.
    if (stop.status != RunStatus::ok && (stop.t < t || !geo_.finite)) return stop;
    if (stop.status != RunStatus::ok) {
      take_point(t, x, d, dxdt, dense);
      return stop;
    }
  }
  take_point(t, x, d, dxdt, dense);
  return {};
}

void MetricAccumulator::take_point(double t, const double* x, const Diagnostics& d, const double* dxdt,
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
        dense->state_at(mid, probe_);
        Vec3 pl;
        bool og = false, over = false;
        plant_->cables(probe_.data(), probe_tension_.data(), pl, og, over);
        (lifted_at(probe_tension_.data(), pl, og) ? hi : lo) = mid;
      }
      liftoff_time_ = hi;
    }
  }
  if (d.load_on_ground) ground_last_time_ = t;

  // Collisions (the run may go on after one: stop_on_collision false).
  if (!collided_) {
    const double tc = !std::isnan(pending_collision_) ? pending_collision_ : first_collision(t, geo_, dense);
    if (!std::isnan(tc)) {
      collided_ = true;
      collision_time_ = tc;
    }
  }

  double cons_sq = 0, e1_sq = 0, r_sq = 0;
  Vec3 mean = Vec3::Zero();
  const std::size_t no = s_->obstacles.size();
  for (int i = 0; i < n; ++i) {
    Uav& u = uav_[i];
    const Vec3 p = xv.uav_position(i);
    mean += p;
    const double e = (p - offsets_[i] - pr).norm();
    cons_sq += e * e;
    u.track_max = std::max(u.track_max, e);
    if (settled) u.track_settled_max = std::isnan(u.track_settled_max) ? e : std::max(u.track_settled_max, e);

    const double w_sq = xv.weights(i).squaredNorm();
    u.w_max_sq = std::max(u.w_max_sq, w_sq);
    m_z_sq_ = std::max(m_z_sq_, w_sq);

    // Tension: at the point, and inside the segment where its end values and slopes put a maximum
    // above the largest so far (then located on the dense output).
    const double tension = d.tension[i];
    const double rate = dxdt != nullptr && plant_ != nullptr ? plant_->tension_rate(x, dxdt, i) : kNaN;
    if (tension > u.tension_max) {
      u.tension_max = tension;
      u.tension_max_time = t;
    }
    if (have && hermite_interior_max(u.tension_prev, u.tension_rate_prev, tension, rate, h) > u.tension_max) {
      const auto r = maximise(
          [&](double tt) {
            dense->state_at(tt, probe_);
            Vec3 pl;
            bool og = false, over = false;
            plant_->cables(probe_.data(), probe_tension_.data(), pl, og, over);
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

    e1_sq += d.e1[i].squaredNorm();
    r_sq += d.r[i].squaredNorm();
    u1_max_ = std::max(u1_max_, d.u_applied[i](0));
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
      double c = geo_.clearance[k];
      if (have && hermite_interior_min(geo_prev_.clearance[k], geo_prev_.clearance_rate[k], c, geo_.clearance_rate[k], h) <
                      u.clearance_min) {
        const Vec3 centre = s_->obstacles[o].center;
        const double off = s_->obstacles[o].radius + s_->metrics.uav_radius;
        const auto r = maximise(
            [&](double tt) {
              dense->state_at(tt, probe_);
              return off - (Vec3(view(layout_, probe_).uav_position(i)) - centre).norm();
            },
            tp, t);
        c = std::min(c, -r.second);
      }
      u.clearance_min = std::min(u.clearance_min, c);
      clear_uav_ = std::min(clear_uav_, c);
      clear_cable_ = std::min(clear_cable_, geo_.cable_clearance[k]);
    }
  }
  for (std::size_t o = 0; o < no; ++o) {
    const std::size_t k = static_cast<std::size_t>(n) * no + o;
    double c = geo_.clearance[k];
    if (have && hermite_interior_min(geo_prev_.clearance[k], geo_prev_.clearance_rate[k], c, geo_.clearance_rate[k], h) <
                    clear_load_) {
      const Vec3 centre = s_->obstacles[o].center;
      const double off = s_->obstacles[o].radius + s_->metrics.load_radius;
      const auto r = maximise(
          [&](double tt) {
            dense->state_at(tt, probe_);
            return off - (Vec3(view(layout_, probe_).load_position()) - centre).norm();
          },
          tp, t);
      c = std::min(c, -r.second);
    }
    clear_load_ = std::min(clear_load_, c);
  }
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
    double lo = geo_.pair[k], hi = geo_.pair[k];
    if (have) {
      auto dist = [&](double tt) {
        dense->state_at(tt, probe_);
        const auto pv = view(layout_, probe_);
        return (Vec3(pv.uav_position(pp.i)) - Vec3(pv.uav_position(pp.j))).norm();
      };
      const double q0 = geo_prev_.pair[k], m0 = geo_prev_.pair_rate[k], m1 = geo_.pair_rate[k];
      if (hermite_interior_min(q0, m0, lo, m1, h) < pp.d_min) lo = std::min(lo, -maximise([&](double tt) { return -dist(tt); }, tp, t).second);
      if (hermite_interior_max(q0, m0, hi, m1, h) > pp.d_max) hi = std::max(hi, maximise(dist, tp, t).second);
    }
    pp.d_min = std::min(pp.d_min, lo);
    pp.d_max = std::max(pp.d_max, hi);
    dist_min_all_ = std::min(dist_min_all_, lo);
  }

  mean /= n;
  const double sigma = swing_angle(d.p_load - mean);
  swing_max_ = std::max(swing_max_, sigma);
  if (lifted_) swing_max_lifted_ = std::isnan(swing_max_lifted_) ? sigma : std::max(swing_max_lifted_, sigma);
  if (settled) swing_max_settled_ = std::isnan(swing_max_settled_) ? sigma : std::max(swing_max_settled_, sigma);
  if (n == 2 && lifted_) {
    const double alpha = out_of_plane_angle(xv.uav_position(0), xv.uav_position(1), d.p_load);
    alpha_max_lifted_ = std::isnan(alpha_max_lifted_) ? alpha : std::max(alpha_max_lifted_, alpha);
  }

  std::swap(geo_, geo_prev_);
  pending_collision_ = kNaN;
  t_point_ = t;
  ++points_;
}

double MetricAccumulator::tension_max_overall() const {
  double m = -kInf;
  for (const Uav& u : uav_) m = std::max(m, u.tension_max);
  return m;
}

void MetricAccumulator::observe_sample(double t, const State& x, const Diagnostics& d) {
  const auto xv = view(layout_, x);
  const int n = layout_.n_uav;
  const bool settled = t >= t_settle_ - 1e-9;
  const bool lifted = lifted_ && t >= liftoff_time_;
  const Vec3& pr = d.ref.p;
  ++n_;
  if (settled) ++n_settled_;
  if (lifted) ++n_lifted_;

  double cons_sq = 0, u2 = 0;
  Vec3 mean = Vec3::Zero();
  for (int i = 0; i < n; ++i) {
    Uav& u = uav_[i];
    const Vec3 p = xv.uav_position(i);
    mean += p;
    const double e = (p - offsets_[i] - pr).norm();
    cons_sq += e * e;
    u.track_sq += e * e;
    u.track_final = e;
    if (d.rotor_saturated[i]) ++u.sat_count;
    u.att_sq += (xv.filter(i) - xv.euler(i)).squaredNorm();
    u.w_final_sq = xv.weights(i).squaredNorm();
    u.chi_final_sq = xv.chi_hat(i).squaredNorm();
    if (settled) u.beta_settled_sum += cable_angle(p, d.p_load);
    u2 += d.u_cmd[i].squaredNorm();
  }
  consensus_sq_ += cons_sq;
  if (settled && !ref_moving_settled_ && (d.ref.v.norm() > 1e-6 || d.ref.a.norm() > 1e-6)) ref_moving_settled_ = true;

  for (auto& pp : pair_) {
    const double dist = (xv.uav_position(pp.i) - xv.uav_position(pp.j)).norm();
    pp.dev_sq += (dist - pp.desired) * (dist - pp.desired);
    if (settled) pp.settled_sum += dist;
  }

  mean /= n;
  const double sigma = swing_angle(d.p_load - mean);
  swing_sq_ += sigma * sigma;
  if (lifted) swing_sq_lifted_ += sigma * sigma;
  if (settled) swing_sq_settled_ += sigma * sigma;
  if (n == 2 && settled) alpha_settled_sum_ += out_of_plane_angle(xv.uav_position(0), xv.uav_position(1), d.p_load);

  if (n_ > 1) effort_ += 0.5 * (u2 + u2_prev_) * (t - t_prev_);
  u2_prev_ = u2;
  t_prev_ = t;
  t_last_ = t;
}

SampleEvents MetricAccumulator::observe(double t, const State& x, const Diagnostics& d) {
  observe_point(t, x.data(), d, nullptr, nullptr, false);
  observe_sample(t, x, d);
  SampleEvents ev;
  ev.min_clearance = kInf;
  ev.min_pair_distance = kInf;
  const PointGeometry& g = geo_prev_;  // the point just taken
  for (double c : g.clearance) ev.min_clearance = std::min(ev.min_clearance, c);
  for (double c : g.cable_clearance) ev.min_clearance = std::min(ev.min_clearance, c);
  for (double p : g.pair) ev.min_pair_distance = std::min(ev.min_pair_distance, p);
  ev.collision = g.margin < 0.0;
  return ev;
}

template <class F>
void MetricAccumulator::emit(F&& f, const RunCost& cost) const {
  const int n = static_cast<int>(uav_.size());
  const bool none = n_ == 0, no_settled = n_settled_ == 0, no_lift = n_lifted_ == 0;
  const bool no_obst = s_ == nullptr || s_->obstacles.empty();
  auto fmax = [&](auto get) {
    double m = -kInf;
    for (const auto& u : uav_) m = std::max(m, get(u));
    return m;
  };
  auto rms = [](double sq, long k) { return k > 0 ? std::sqrt(sq / k) : kNaN; };

  f("t_last", "s", "time of the last observer sample (t_end unless the run failed; then its failure time)", t_last_);
  f("samples", "1", "number of observer samples (dt_out apart; a failed run's last one at its failure time)", double(n_));
  f("reference_moving_settled", "1", "1 if the reference still moves in the settled window (settled metrics then include transients)",
    ref_moving_settled_ ? 1.0 : 0.0);

  // Tracking |p_i − p_r − Δ_i|.
  f("tracking_rms", "m", "max over UAVs of the RMS tracking error |p_i - p_r - Delta_i| (all samples)",
    nan_if(none, fmax([&](const Uav& u) { return rms(u.track_sq, n_); })));
  f("tracking_max", "m", "max over UAVs and samples of the tracking error", nan_if(none, fmax([](const Uav& u) { return u.track_max; })));
  f("tracking_settled_max", "m", "max over UAVs of the tracking error in the settled window",
    nan_if(no_settled, fmax([](const Uav& u) { return u.track_settled_max; })));
  f("tracking_final", "m", "max over UAVs of the tracking error at the last sample",
    nan_if(none, fmax([](const Uav& u) { return u.track_final; })));
  for (int i = 0; i < n; ++i) {
    const auto& u = uav_[i];
    const std::string sfx = uav_suffix(i), who = " of UAV " + std::to_string(i + 1);
    f("tracking_rms" + sfx, "m", "RMS tracking error" + who + " (all samples)", rms(u.track_sq, n_));
    f("tracking_max" + sfx, "m", "max tracking error" + who, nan_if(none, u.track_max));
    f("tracking_settled_max" + sfx, "m", "max tracking error" + who + " in the settled window", u.track_settled_max);
    f("tracking_final" + sfx, "m", "tracking error" + who + " at the last sample", u.track_final);
  }
  f("consensus_rms", "m", "RMS of the stacked consensus disagreement |phi| (3N vector, all samples)", rms(consensus_sq_, n_));
  f("consensus_settled_max", "m", "max of |phi| in the settled window", consensus_settled_max_);

  // Formation.
  for (const auto& p : pair_) {
    const std::string sfx = pair_suffix(p.i, p.j, n);
    const std::string who = " between UAVs " + std::to_string(p.i + 1) + " and " + std::to_string(p.j + 1);
    f("distance_min" + sfx, "m", "min inter-agent distance" + who, nan_if(none, p.d_min));
    f("distance_max" + sfx, "m", "max inter-agent distance" + who, nan_if(none, p.d_max));
    f("distance_rms_dev" + sfx, "m", "RMS deviation of the inter-agent distance" + who + " from the desired |Delta_i - Delta_j|",
      rms(p.dev_sq, n_));
    f("distance_settled_mean" + sfx, "m", "mean inter-agent distance" + who + " in the settled window",
      nan_if(no_settled, p.settled_sum / std::max(1L, n_settled_)));
  }
  f("distance_min", "m", "min distance over all UAV pairs and samples (NaN for N = 1)",
    nan_if(none || pair_.empty(), dist_min_all_));

  // Load.
  f("swing_max", "rad", "max load swing angle sigma between p_l - mean(p_i) and -e3 (all samples)", nan_if(none, swing_max_));
  f("swing_rms", "rad", "RMS load swing angle (all samples)", rms(swing_sq_, n_));
  f("swing_max_lifted", "rad", "max load swing angle after lift-off", swing_max_lifted_);
  f("swing_rms_lifted", "rad", "RMS load swing angle after lift-off", rms(swing_sq_lifted_, n_lifted_));
  f("swing_max_settled", "rad", "max load swing angle in the settled window", swing_max_settled_);
  f("swing_rms_settled", "rad", "RMS load swing angle in the settled window", rms(swing_sq_settled_, n_settled_));
  if (n == 2) {
    f("alpha_max_lifted", "rad", "max out-of-plane angle alpha (load plane vs vertical plane through both UAVs) after lift-off",
      alpha_max_lifted_);
    f("alpha_settled_mean", "rad", "mean out-of-plane angle alpha in the settled window",
      nan_if(no_settled, alpha_settled_sum_ / std::max(1L, n_settled_)));
  }
  for (int i = 0; i < n; ++i)
    f("beta_settled_mean" + uav_suffix(i), "rad",
      "mean angle between cable " + std::to_string(i + 1) + " and the downward vertical in the settled window",
      nan_if(no_settled, uav_[i].beta_settled_sum / std::max(1L, n_settled_)));
  f("liftoff_time", "s", "first instant with the load off the ground and a cable taut, located on the dense output (NaN: never)",
    liftoff_time_);
  // A load dragged over the ground hops: MODEL.md §8's lift-off fires at the first hop, ~1 s before it leaves.
  f("ground_last_time", "s", "last instant with the load on the ground (it has left for good after it; NaN: never on it)",
    ground_last_time_);
  for (int i = 0; i < n; ++i)
    f("tension_max" + uav_suffix(i), "N", "max tension of cable " + std::to_string(i + 1) + " over the continuous trajectory",
      nan_if(none, uav_[i].tension_max));
  f("tension_max", "N", "max tension over all cables (continuous trajectory)", nan_if(none, fmax([](const Uav& u) { return u.tension_max; })));
  f("tension_max_time", "s", "time of tension_max (the lift-off snatch, or a swing later)", nan_if(none, tension_max_time_));
  f("slack_events", "1", "taut-to-slack transitions after lift-off (all cables, at every step)", double(slack_events_));
  (void)no_lift;

  // Obstacles.
  for (int i = 0; i < n; ++i)
    f("clearance_min" + uav_suffix(i), "m",
      "min clearance of UAV " + std::to_string(i + 1) + " (sphere of uav_radius) to any obstacle (NaN: no obstacle)",
      nan_if(no_obst || none, uav_[i].clearance_min));
  f("clearance_min_uav", "m", "min clearance of any UAV to any obstacle", nan_if(no_obst || none, clear_uav_));
  f("clearance_min_load", "m", "min clearance of the load (sphere of load_radius) to any obstacle", nan_if(no_obst || none, clear_load_));
  f("clearance_min_cable", "m", "min clearance of any cable (segment thickened by cable_radius) to any obstacle",
    nan_if(no_obst || none, clear_cable_));
  f("collided", "1", "1 if a clearance went below 0 or two UAVs came closer than 2 uav_radius", collided_ ? 1.0 : 0.0);
  f("collision_time", "s", "first instant of a collision, located on the dense output (NaN: none)", collision_time_);

  // Effort.
  f("effort", "m^2/s^3", "integral of sum_i |u_i|^2 dt (commanded accelerations incl. APF; trapezoid over samples)", effort_);
  f("u1_max", "N", "max applied collective thrust u1 over UAVs", nan_if(none, u1_max_));
  f("tilt_max", "rad", "max tilt acos(cos(phi) cos(theta)) over UAVs",
    nan_if(none, std::acos(std::clamp(min_cos_tilt_, -1.0, 1.0))));
  f("apf_accel_max", "m/s^2", "max |a_obs| of the APF term over UAVs", nan_if(none, std::sqrt(apf_max_sq_)));
  for (int i = 0; i < n; ++i)
    f("saturation_fraction" + uav_suffix(i), "1", "fraction of samples with a rotor of UAV " + std::to_string(i + 1) + " clamped",
      n_ > 0 ? double(uav_[i].sat_count) / n_ : kNaN);

  // Attitude and adaptation.
  for (int i = 0; i < n; ++i)
    f("attitude_rms" + uav_suffix(i), "rad", "RMS of |xi_c - xi| (filtered command minus attitude) of UAV " + std::to_string(i + 1),
      rms(uav_[i].att_sq, n_));
  for (int i = 0; i < n; ++i) {
    const std::string sfx = uav_suffix(i), who = " of UAV " + std::to_string(i + 1);
    f("weights_final" + sfx, "1", "|M_hat|_F at the last sample" + who, std::sqrt(uav_[i].w_final_sq));
    f("weights_max" + sfx, "1", "max |M_hat|_F" + who, nan_if(none, std::sqrt(uav_[i].w_max_sq)));
    f("chi_final" + sfx, "rad/s^2", "|chi_hat| at the last sample" + who, std::sqrt(uav_[i].chi_final_sq));
  }

  // Cost.
  f("wall_seconds", "s", "wall time of the run (construction, integration, metrics)", cost.wall_seconds);
  f("rhs_evaluations", "1", "right-hand-side evaluations by the stepper (observer diagnostics not included)",
    double(cost.rhs_evaluations));
  f("steps_accepted", "1", "accepted integration steps", double(cost.steps_accepted));
  f("steps_rejected", "1",
    "rejected integration steps (dopri5, ark4: attempts - accepted, steps discarded over a switch included; rk4: 0)",
    double(cost.steps_rejected));
  f("stepper_restarts", "1",
    "dopri5/ark4 restarts at a switch (cable going taut, ground contact or lift-off), one extra evaluation each; rk4: 0",
    double(cost.stepper_restarts));
}

std::vector<double> MetricAccumulator::values(const RunCost& cost) const {
  std::vector<double> v;
  v.reserve(160);
  emit([&](const std::string&, const char*, const std::string&, double x) { v.push_back(x); }, cost);
  return v;
}

const std::vector<ColumnInfo>& metric_columns(int n_uav) {
  static std::mutex mu;
  static std::map<int, std::vector<ColumnInfo>> cache;
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find(n_uav);
  if (it != cache.end()) return it->second;
  std::vector<ColumnInfo> cols;
  MetricAccumulator empty(n_uav);
  empty.emit([&](const std::string& name, const char* unit, const std::string& desc, double) {
    cols.push_back(ColumnInfo{name, unit, desc});
  }, RunCost{});
  return cache.emplace(n_uav, std::move(cols)).first->second;
}

}  // namespace slung
