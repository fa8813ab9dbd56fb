// Reference trajectories of MODEL.md §2 with analytic v and a.
#include <slung/dynamics/reference.hpp>

#include <algorithm>
#include <cmath>

namespace slung {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// Rest-to-rest min-jerk move a → b over T, evaluated at local time t.
ReferenceSample min_jerk(const Vec3& a, const Vec3& b, double T, double t) {
  ReferenceSample r;
  if (!(T > 0.0) || t >= T) {  // done (a zero-length move jumps at once)
    r.p = b;
    return r;
  }
  if (t <= 0.0) {
    r.p = a;
    return r;
  }
  const double tau = t / T, t2 = tau * tau, t3 = t2 * tau;
  const double s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
  const double ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / T;
  const double dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (T * T);
  const Vec3 delta = b - a;
  r.p = a + s * delta;
  r.v = ds * delta;
  r.a = dds * delta;
  return r;
}

}  // namespace

ReferenceSample evaluate_reference(const ReferenceParams& ref, double t) {
  switch (ref.kind) {
    case ReferenceKind::min_jerk:
      return min_jerk(ref.start, ref.goal, ref.duration, t);
    case ReferenceKind::step_filtered: {
      ReferenceSample r;
      if (t <= 0.0) {
        r.p = ref.start;
        return r;
      }
      const double w = ref.omega, e = std::exp(-w * t);
      const Vec3 d = ref.start - ref.goal;
      r.p = ref.goal + d * ((1.0 + w * t) * e);
      r.v = d * (-w * w * t * e);
      r.a = d * (-w * w * (1.0 - w * t) * e);
      return r;
    }
    case ReferenceKind::waypoints: {
      const auto& w = ref.waypoints;
      if (w.empty()) return min_jerk(ref.start, ref.start, 0.0, t);
      const std::size_t segs = std::min(w.size() - 1, ref.segment_durations.size());
      double t0 = 0.0;
      for (std::size_t k = 0; k < segs; ++k) {
        const double T = ref.segment_durations[k];
        if (t < t0 + T || k + 1 == segs) return min_jerk(w[k], w[k + 1], T, t - t0);
        t0 += T;
      }
      ReferenceSample r;
      r.p = w.front();
      return r;
    }
    case ReferenceKind::circle: {
      ReferenceSample r;
      const double w = 2.0 * kPi / ref.circle_period, th = w * t;
      const double c = std::cos(th), s = std::sin(th), R = ref.circle_radius;
      r.p = {ref.circle_center[0] + R * c, ref.circle_center[1] + R * s, ref.circle_height};
      r.v = {-R * w * s, R * w * c, 0.0};
      r.a = {-R * w * w * c, -R * w * w * s, 0.0};
      return r;
    }
  }
  return {};
}

namespace {

// max |a| of the min-jerk move (a → b over T) on local times [0, t_hi].
double min_jerk_accel_max(const Vec3& a, const Vec3& b, double T, double t_hi) {
  if (!(T > 0.0) || !(t_hi > 0.0)) return 0.0;
  const double hi = std::min(t_hi, T);
  const double r3 = std::sqrt(3.0);
  double best = min_jerk(a, b, T, hi).a.norm();  // the clipped end
  for (double tau : {(3.0 - r3) / 6.0, (3.0 + r3) / 6.0})
    if (tau * T <= hi) best = std::max(best, min_jerk(a, b, T, tau * T).a.norm());
  return best;
}

}  // namespace

double reference_accel_max(const ReferenceParams& ref, double t_end) {
  if (!(t_end > 0.0)) return 0.0;
  switch (ref.kind) {
    case ReferenceKind::min_jerk:
      return min_jerk_accel_max(ref.start, ref.goal, ref.duration, t_end);
    case ReferenceKind::step_filtered:
      // |a| = ω²|Δ| |1 − ωt| e^{−ωt}: largest as t → 0⁺ (the local extremum at ωt = 2 is e^{−2} of it).
      return ref.omega * ref.omega * (ref.start - ref.goal).norm();
    case ReferenceKind::waypoints: {
      const auto& w = ref.waypoints;
      if (w.empty()) return 0.0;
      const std::size_t segs = std::min(w.size() - 1, ref.segment_durations.size());
      double t0 = 0.0, best = 0.0;
      for (std::size_t k = 0; k < segs && t0 < t_end; ++k) {
        const double T = ref.segment_durations[k];
        best = std::max(best, min_jerk_accel_max(w[k], w[k + 1], T, t_end - t0));
        t0 += T;
      }
      return best;
    }
    case ReferenceKind::circle: {
      const double om = 2.0 * kPi / ref.circle_period;
      return ref.circle_radius * om * om;
    }
  }
  return 0.0;
}

}  // namespace slung
