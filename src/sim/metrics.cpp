// Online metrics of MODEL.md §8: the samples' averages, the column catalogue (the points and
// the dense output between them: extrema.cpp).
#include <slung/sim/metrics.hpp>

#include <Eigen/Geometry>


#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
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

}  // namespace

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0) return (p - a).norm();
  const double s = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return (p - (a + s * ab)).norm();
}

namespace {

// The cosines of the angles below: acos is decreasing, so a maximum angle is the acos of the least
// cosine, taken once at the end (the points need no acos).
double swing_cosine(const Vec3& d) {
  const double n = d.norm();
  if (n < 1e-9) return 1.0;
  return std::clamp(-d.z() / n, -1.0, 1.0);
}

double out_of_plane_cosine(const Vec3& p1, const Vec3& p2, const Vec3& pl) {
  const Vec3 u = p2 - p1;
  const Vec3 n_load = u.cross(pl - p1);
  const Vec3 n_vert = u.cross(Vec3::UnitZ());
  const double a = n_load.norm(), b = n_vert.norm();
  if (a < 1e-9 * std::max(1.0, u.squaredNorm()) || b < 1e-9 * std::max(1.0, u.norm())) return 1.0;
  return std::clamp(std::abs(n_load.dot(n_vert)) / (a * b), 0.0, 1.0);
}

// cos σ from the least cos σ |cos σ| the points keep (extrema.cpp).
double signed_root(double c_abs_c) { return std::copysign(std::sqrt(std::abs(c_abs_c)), c_abs_c); }

}  // namespace

double swing_angle(const Vec3& d) { return std::acos(swing_cosine(d)); }

double out_of_plane_angle(const Vec3& p1, const Vec3& p2, const Vec3& pl) {
  return std::acos(out_of_plane_cosine(p1, p2, pl));
}

double cable_angle(const Vec3& p_uav, const Vec3& p_load) { return swing_angle(p_load - p_uav); }

void MetricAccumulator::init(int n) {
  uav_.assign(n, Uav{});
  for (auto& u : uav_) {
    u.track_settled_max_sq = kNaN;
    u.track_final = kNaN;
    u.clearance_min = kInf;
    u.w_final_sq = kNaN;
    u.chi_final_sq = kNaN;
    u.tension_max_time = kNaN;
  }
  pair_.clear();
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) pair_.push_back(Pair{i, j, 0.0, kInf, 0.0});
  t_last_ = kNaN;
  t_point_ = t_point_first_ = kNaN;
  tension_max_time_ = kNaN;
  consensus_settled_max_ = kNaN;
  dist_min_all_sq_ = kInf;
  swing_cos_min_ = 1.0;
  swing_cos_min_lifted_ = swing_cos_min_settled_ = alpha_cos_min_lifted_ = kNaN;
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
    g->dist_sq.assign((n + 1) * no, kInf);
    g->dist_sq_rate.assign((n + 1) * no, kNaN);
    g->cable_dist_sq.assign(n * no, kInf);
    g->pair_sq.assign(pair_.size(), kInf);
    g->pair_sq_rate.assign(pair_.size(), kNaN);
  }
  auto sq = [](double v) { return v * v; };
  for (const Obstacle& o : s.obstacles) {
    reach_uav_sq_.push_back(sq(o.radius + s.metrics.uav_radius));
    reach_load_sq_.push_back(sq(o.radius + s.metrics.load_radius));
    reach_cable_sq_.push_back(sq(o.radius + s.metrics.cable_radius));
  }
  pair_reach_sq_ = sq(2.0 * s.metrics.uav_radius);
  probe_.assign(static_cast<std::size_t>(layout.size()), 0.0);
  probe_tension_.assign(n, 0.0);
}


void MetricAccumulator::observe_sample(double t, const State& x, const ReferenceSample& ref, const Vec3& p_load) {
  const auto xv = view(layout_, x);
  const int n = layout_.n_uav;
  const bool settled = t >= t_settle_ - 1e-9;
  const bool lifted = lifted_ && t >= liftoff_time_;
  const Vec3& pr = ref.p;
  ++n_;
  if (settled) ++n_settled_;
  if (lifted) ++n_lifted_;

  double cons_sq = 0;
  Vec3 mean = Vec3::Zero();
  for (int i = 0; i < n; ++i) {
    Uav& u = uav_[i];
    const Vec3 p = xv.uav_position(i);
    mean += p;
    const double e = (p - offsets_[i] - pr).norm();
    cons_sq += e * e;
    u.track_sq += e * e;
    u.track_final = e;
    u.att_sq += (xv.filter(i) - xv.euler(i)).squaredNorm();
    if (settled) u.beta_settled_sum += cable_angle(p, p_load);
  }
  consensus_sq_ += cons_sq;
  if (settled && !ref_moving_settled_ && (ref.v.norm() > 1e-6 || ref.a.norm() > 1e-6)) ref_moving_settled_ = true;

  for (auto& pp : pair_) {
    const double dist = (xv.uav_position(pp.i) - xv.uav_position(pp.j)).norm();
    pp.dev_sq += (dist - pp.desired) * (dist - pp.desired);
    if (settled) pp.settled_sum += dist;
  }

  mean /= n;
  const double sigma = swing_angle(p_load - mean);
  swing_sq_ += sigma * sigma;
  if (lifted) swing_sq_lifted_ += sigma * sigma;
  if (settled) swing_sq_settled_ += sigma * sigma;
  if (n == 2 && settled) alpha_settled_sum_ += out_of_plane_angle(xv.uav_position(0), xv.uav_position(1), p_load);

  t_last_ = t;
}

void MetricAccumulator::final_sample_state(const double* x) {
  const auto xv = view(layout_, x);
  for (int i = 0; i < layout_.n_uav; ++i) {
    uav_[i].w_final_sq = xv.weights(i).squaredNorm();
    uav_[i].chi_final_sq = xv.chi_hat(i).squaredNorm();
  }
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
  f("tracking_max", "m", "max over UAVs and the whole run of the tracking error", nan_if(none, fmax([](const Uav& u) { return std::sqrt(u.track_max_sq); })));
  f("tracking_settled_max", "m", "max over UAVs of the tracking error in the settled window",
    nan_if(no_settled, fmax([](const Uav& u) { return std::sqrt(u.track_settled_max_sq); })));
  f("tracking_final", "m", "max over UAVs of the tracking error at the last sample",
    nan_if(none, fmax([](const Uav& u) { return u.track_final; })));
  for (int i = 0; i < n; ++i) {
    const auto& u = uav_[i];
    const std::string sfx = uav_suffix(i), who = " of UAV " + std::to_string(i + 1);
    f("tracking_rms" + sfx, "m", "RMS tracking error" + who + " (all samples)", rms(u.track_sq, n_));
    f("tracking_max" + sfx, "m", "max tracking error" + who, nan_if(none, std::sqrt(u.track_max_sq)));
    f("tracking_settled_max" + sfx, "m", "max tracking error" + who + " in the settled window", std::sqrt(u.track_settled_max_sq));
    f("tracking_final" + sfx, "m", "tracking error" + who + " at the last sample", u.track_final);
  }
  f("consensus_rms", "m", "RMS of the stacked consensus disagreement |phi| (3N vector, all samples)", rms(consensus_sq_, n_));
  f("consensus_settled_max", "m", "max of |phi| in the settled window", consensus_settled_max_);

  // Formation.
  for (const auto& p : pair_) {
    const std::string sfx = pair_suffix(p.i, p.j, n);
    const std::string who = " between UAVs " + std::to_string(p.i + 1) + " and " + std::to_string(p.j + 1);
    f("distance_min" + sfx, "m", "min inter-agent distance" + who, nan_if(none, std::sqrt(p.d_min_sq)));
    f("distance_max" + sfx, "m", "max inter-agent distance" + who, nan_if(none, std::sqrt(p.d_max_sq)));
    f("distance_rms_dev" + sfx, "m", "RMS deviation of the inter-agent distance" + who + " from the desired |Delta_i - Delta_j|",
      rms(p.dev_sq, n_));
    f("distance_settled_mean" + sfx, "m", "mean inter-agent distance" + who + " in the settled window",
      nan_if(no_settled, p.settled_sum / std::max(1L, n_settled_)));
  }
  f("distance_min", "m", "min distance over all UAV pairs and the whole run (NaN for N = 1)",
    nan_if(none || pair_.empty(), std::sqrt(dist_min_all_sq_)));

  // Load.
  f("swing_max", "rad", "max load swing angle sigma between p_l - mean(p_i) and -e3 (whole run)", nan_if(none, std::acos(signed_root(swing_cos_min_))));
  f("swing_rms", "rad", "RMS load swing angle (all samples)", rms(swing_sq_, n_));
  f("swing_max_lifted", "rad", "max load swing angle after lift-off", std::acos(signed_root(swing_cos_min_lifted_)));
  f("swing_rms_lifted", "rad", "RMS load swing angle after lift-off", rms(swing_sq_lifted_, n_lifted_));
  f("swing_max_settled", "rad", "max load swing angle in the settled window", std::acos(signed_root(swing_cos_min_settled_)));
  f("swing_rms_settled", "rad", "RMS load swing angle in the settled window", rms(swing_sq_settled_, n_settled_));
  if (n == 2) {
    f("alpha_max_lifted", "rad", "max out-of-plane angle alpha (load plane vs vertical plane through both UAVs) after lift-off",
      std::acos(std::sqrt(alpha_cos_min_lifted_)));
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
  f("effort", "m^2/s^3", "integral of sum_i |u_i|^2 dt (commanded accelerations incl. APF; trapezoid over the steps)", effort_);
  f("u1_max", "N", "max applied collective thrust u1 over UAVs", nan_if(none, u1_max_));
  f("tilt_max", "rad", "max tilt acos(cos(phi) cos(theta)) over UAVs",
    nan_if(none, std::acos(std::clamp(min_cos_tilt_, -1.0, 1.0))));
  f("apf_accel_max", "m/s^2", "max |a_obs| of the APF term over UAVs", nan_if(none, std::sqrt(apf_max_sq_)));
  for (int i = 0; i < n; ++i)
    f("saturation_fraction" + uav_suffix(i), "1", "fraction of the time with a rotor of UAV " + std::to_string(i + 1) + " clamped",
      saturation_fraction(uav_[i]));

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
