// Plant of MODEL.md §1: quadrotors, cables and load, ground, air.
#include <slung/dynamics/plant.hpp>
#include <slung/dynamics/rotation.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace slung {
namespace {

constexpr double kPi = 3.14159265358979323846;

Vec3 unit_or_down(const Vec3& d) {
  const double n = d.norm();
  return n > 0.0 ? Vec3(d / n) : Vec3(-Vec3::UnitZ());
}

}  // namespace

QuasiStaticLoad solve_quasi_static(int n, const Vec3* p, const double* l, double m_load,
                                   bool ground) {
  QuasiStaticLoad q;
  const double w = m_load * kGravity;
  // The load hangs below UAV k on cable k alone (the other, if any, slack).
  auto single = [&](int k) {
    q.p_load = p[k] - l[k] * Vec3::UnitZ();
    q.tension[k] = w;
    q.n[k] = -Vec3::UnitZ();
    if (n == 2) {
      q.tension[1 - k] = 0.0;
      q.n[1 - k] = unit_or_down(q.p_load - p[1 - k]);
    }
  };
  auto rest_if_below_ground = [&]() {
    if (!(ground && q.p_load[2] < 0.0)) return;
    q.on_ground = true;
    q.p_load[2] = 0.0;
    for (int i = 0; i < n; ++i) {
      q.tension[i] = 0.0;
      q.n[i] = unit_or_down(q.p_load - p[i]);
    }
  };

  if (n == 1) {
    single(0);
    rest_if_below_ground();
    return q;
  }
  const Vec3 D = p[1] - p[0];
  const double dist = D.norm();
  if (dist > l[0] + l[1]) {  // spheres do not meet: the run fails
    q.overstretched = true;
    q.p_load = p[0] + D * (l[0] / (l[0] + l[1]));
    for (int i = 0; i < 2; ++i) q.n[i] = unit_or_down(q.p_load - p[i]);
    return q;
  }
  const int shorter = l[1] < l[0] ? 1 : 0;
  if (dist < std::abs(l[0] - l[1])) {  // one sphere inside the other
    single(shorter);
    rest_if_below_ground();
    return q;
  }
  if (dist < 1e-12) {  // coincident UAVs, equal cables: they share the load
    q.p_load = p[0] - l[0] * Vec3::UnitZ();
    q.tension[0] = q.tension[1] = 0.5 * w;
    rest_if_below_ground();
    return q;
  }
  // Lowest point of the circle where the spheres meet.
  const Vec3 u = D / dist;
  const double a = (l[0] * l[0] - l[1] * l[1] + dist * dist) / (2.0 * dist);
  const double h = std::sqrt(std::max(l[0] * l[0] - a * a, 0.0));
  Vec3 down = -Vec3::UnitZ() + u[2] * u;  // −e3 projected on the circle's plane
  Vec3 horiz(D[0], D[1], 0.0);            // in-plane direction from UAV 1 to UAV 2
  if (down.norm() < 1e-9) {               // stacked: the +x side
    down = Vec3::UnitX() - u[0] * u;
    horiz = Vec3::UnitX();
  }
  down.normalize();
  horiz.normalize();
  q.p_load = p[0] + a * u + h * down;
  for (int i = 0; i < 2; ++i) q.n[i] = unit_or_down(q.p_load - p[i]);
  // Signed angles to the downward vertical, positive toward the other UAV.
  const double sb0 = q.n[0].dot(horiz), cb0 = -q.n[0][2];
  const double sb1 = -q.n[1].dot(horiz), cb1 = -q.n[1][2];
  const double den = sb0 * cb1 + cb0 * sb1;  // sin(β1 + β2)
  if (std::abs(den) < 1e-12) {
    single(shorter);
  } else {
    q.tension[0] = w * sb1 / den;  // Lami (MODEL.md §11.4)
    q.tension[1] = w * sb0 / den;
    if (q.tension[0] < 0.0) single(1);
    else if (q.tension[1] < 0.0) single(0);
  }
  rest_if_below_ground();
  return q;
}

Vec3 elastic_equilibrium(const std::vector<Vec3>& p_uav, const std::vector<double>& l,
                         double k_c, double m_load) {
  const int n = static_cast<int>(p_uav.size());
  const double w = m_load * kGravity;
  Vec3 p = Vec3::Zero();
  double z_min = p_uav[0][2], l_max = 0.0;
  for (int i = 0; i < n; ++i) {
    p += p_uav[i] / n;
    z_min = std::min(z_min, p_uav[i][2]);
    l_max = std::max(l_max, l[i]);
  }
  p[2] = z_min - l_max - 1e-3;  // every cable taut: the Hessian is positive definite
  auto energy = [&](const Vec3& q) {
    double e = w * q[2];
    for (int i = 0; i < n; ++i) {
      const double s = (q - p_uav[i]).norm() - l[i];
      if (s > 0.0) e += 0.5 * k_c * s * s;
    }
    return e;
  };
  for (int it = 0; it < 200; ++it) {
    Vec3 grad = w * Vec3::UnitZ();
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (int i = 0; i < n; ++i) {
      const Vec3 d = p - p_uav[i];
      const double ell = d.norm(), s = ell - l[i];
      if (s <= 0.0 || ell <= 0.0) continue;
      const Vec3 nn = d / ell;
      grad += k_c * s * nn;
      H += k_c * (nn * nn.transpose() + (s / ell) * (Eigen::Matrix3d::Identity() - nn * nn.transpose()));
    }
    if (grad.norm() <= 1e-12 * std::max(w, 1e-300)) break;
    H += 1e-12 * k_c * Eigen::Matrix3d::Identity();  // all slack: a short step down
    const Vec3 step = -H.ldlt().solve(grad);
    const double e0 = energy(p), slope = grad.dot(step);
    double t = 1.0;
    while (t > 1e-12 && energy(p + t * step) > e0 + 1e-4 * t * slope) t *= 0.5;
    const Vec3 next = p + t * step;
    if (next == p) break;
    p = next;
  }
  return p;
}

Plant::Plant(const Scenario& s)
    : layout_(s.n_uav, s.control.rbf.neurons + (s.control.rbf.bias ? 1 : 0),
              s.plant.load.model == LoadModel::dynamic),
      n_(s.n_uav),
      quasi_static_(s.plant.load.model == LoadModel::quasi_static),
      ground_(s.plant.ground.enabled),
      m_q_(s.plant.uav.mass * s.plant.mass_scale),
      m_l_(s.plant.load.mass),
      rot_(s.plant.uav.inertia * s.plant.inertia_scale, s.plant.uav.arm_length,
           s.plant.uav.rotor_inertia),
      inertia_(s.plant.uav.inertia * s.plant.inertia_scale),
      l_(s.plant.load.cable_length),
      k_c_(s.plant.load.cable_stiffness),
      c_c_(s.plant.load.cable_damping),
      air_(s.plant.air) {
  auto contact = [&](double m) {
    Contact c;
    c.k = s.plant.ground.stiffness_per_kg * m;
    c.c = 2.0 * std::sqrt(c.k * m);
    c.ct = s.plant.ground.friction_per_kg * m;
    return c;
  };
  contact_uav_ = contact(m_q_);
  contact_load_ = contact(m_l_);
  air_on_ = air_.drag_uav != 0.0 || air_.drag_load != 0.0;
  for (int i = 0; i < n_; ++i)
    for (int k = 0; k < 6; ++k) mech_.push_back(layout_.uav_offset(i) + k);
  if (!quasi_static_)
    for (int k = 0; k < 6; ++k) mech_.push_back(layout_.load_offset() + k);
}

Vec3 Plant::wind(double t) const {
  return air_.wind + std::sin(2.0 * kPi * air_.gust_frequency * t) * air_.gust_amplitude;
}

void Plant::derivative(const double* x, double t, const UavInput* in, double* dxdt,
                       Diagnostics* diag) const {
  if (dxdt)
    derivative<true>(x, t, in, dxdt, diag);
  else
    derivative<false>(x, t, in, nullptr, diag);
}

template <bool rates>
void Plant::derivative(const double* x, double t, const UavInput* in, double* dxdt,
                       Diagnostics* diag) const {
  const auto xv = view(layout_, x);
  const auto dv = view(layout_, dxdt);
  const Vec3 w = rates && air_on_ ? wind(t) : Vec3::Zero();  // only the drag needs it
  QuasiStaticLoad qs;
  Vec3 p_l = Vec3::Zero(), v_l = Vec3::Zero(), f_load = Vec3::Zero();
  if (quasi_static_) {
    Vec3 p[2];
    for (int i = 0; i < n_; ++i) p[i] = xv.uav_position(i);
    qs = solve_quasi_static(n_, p, l_.data(), m_l_, ground_);
    p_l = qs.p_load;
    if (diag) {  // velocity of the hanging point along the UAVs' motion (central difference)
      constexpr double h = 1e-6;
      Vec3 pp[2] = {Vec3::Zero(), Vec3::Zero()}, pm[2] = {Vec3::Zero(), Vec3::Zero()};  // n ≤ 2 entries used
      for (int i = 0; i < n_; ++i) {
        pp[i] = p[i] + h * xv.uav_velocity(i);
        pm[i] = p[i] - h * xv.uav_velocity(i);
      }
      v_l = (solve_quasi_static(n_, pp, l_.data(), m_l_, ground_).p_load -
             solve_quasi_static(n_, pm, l_.data(), m_l_, ground_).p_load) / (2.0 * h);
    }
  } else {
    p_l = xv.load_position();
    v_l = xv.load_velocity();
  }

  const double inv_m = 1.0 / m_q_;
  double s_xi[6], c_xi[6];  // sin, cos of (φ, θ, ψ) of UAVs i and i + 1: one batched call at each even i
  for (int i = 0; i < n_; ++i) {
    const Vec3 p = xv.uav_position(i), v = xv.uav_velocity(i);
    const Vec3 xi_rate = xv.euler_rate(i);
    double T;
    Vec3 n;
    if (quasi_static_) {
      T = qs.tension[i];
      n = qs.n[i];
    } else {
      const Vec3 d = p_l - p;
      const double ell = d.norm();
      n = ell > 0.0 ? Vec3(d / ell) : Vec3(-Vec3::UnitZ());
      const double s = ell - l_[i];
      T = s > 0.0 ? std::max(0.0, k_c_ * s + c_c_ * n.dot(v_l - v)) : 0.0;
      f_load -= T * n;
    }
    Vec3 F = T * n;
    if (diag) {
      diag->tension[i] = T;
      diag->cable_force[i] = F;
    }
    if constexpr (!rates) continue;  // diagnostics only
    if (ground_) F += ground_force(contact_uav_, p, v);
    if (air_on_) F -= air_.drag_uav * (v - w);
    if (i % 2 == 0) {
      if (i + 1 < n_)
        sincos3x2(xv.euler(i).data(), xv.euler(i + 1).data(), s_xi, c_xi);
      else
        sincos3(xv.euler(i).data(), s_xi, c_xi);
    }
    const Vec3 thrust_dir = body_z_from_trig(s_xi + 3 * (i % 2), c_xi + 3 * (i % 2));  // R e3
    dv.uav_position(i) = v;
    dv.uav_velocity(i) = (in[i].u[0] * inv_m) * thrust_dir + inv_m * F - kGravity * Vec3::UnitZ();
    dv.euler(i) = xi_rate;
    dv.euler_rate(i) = rot_.acceleration(xi_rate, in[i].u.tail<3>(), in[i].omega_residual);
  }
  if (rates && !quasi_static_) {
    f_load[2] -= m_l_ * kGravity;
    if (ground_) f_load += ground_force(contact_load_, p_l, v_l);
    if (air_on_) f_load -= air_.drag_load * (v_l - w);
    dv.load_position() = v_l;
    dv.load_velocity() = f_load / m_l_;
  }
  if (diag) {
    diag->p_load = p_l;
    diag->v_load = v_l;
    diag->load_on_ground = quasi_static_ ? qs.on_ground : (ground_ && p_l[2] < 0.0);
    diag->cable_overstretched = qs.overstretched;
  }
}

Vec3 Plant::load_position(const double* x) const {
  if (!quasi_static_) return view(layout_, x).load_position();
  Vec3 p[2] = {Vec3::Zero(), Vec3::Zero()};  // n ≤ 2 entries used
  for (int i = 0; i < n_; ++i) p[i] = view(layout_, x).uav_position(i);
  return solve_quasi_static(n_, p, l_.data(), m_l_, ground_).p_load;
}

void Plant::cables(const double* x, double* tension, Vec3& p_load, bool& on_ground, bool& overstretched,
                   const double* dxdt, double* rate) const {
  const auto xv = view(layout_, x);
  overstretched = false;
  if (quasi_static_) {
    Vec3 p[2] = {Vec3::Zero(), Vec3::Zero()};  // n ≤ 2 entries used
    for (int i = 0; i < n_; ++i) p[i] = xv.uav_position(i);
    const QuasiStaticLoad qs = solve_quasi_static(n_, p, l_.data(), m_l_, ground_);
    for (int i = 0; i < n_; ++i) tension[i] = qs.tension[i];
    if (rate != nullptr) std::fill_n(rate, n_, std::numeric_limits<double>::quiet_NaN());
    p_load = qs.p_load;
    on_ground = qs.on_ground;
    overstretched = qs.overstretched;
    return;
  }
  p_load = xv.load_position();
  const Vec3 v_l = xv.load_velocity();
  const auto dv = view(layout_, dxdt);
  for (int i = 0; i < n_; ++i) {  // the same expressions as derivative()
    const Vec3 d = p_load - xv.uav_position(i);
    const double ell = d.norm();
    const Vec3 n = ell > 0.0 ? Vec3(d / ell) : Vec3(-Vec3::UnitZ());
    const double s = ell - l_[i];
    const Vec3 dv_rel = v_l - xv.uav_velocity(i);
    const double s_dot = n.dot(dv_rel), pull = k_c_ * s + c_c_ * s_dot;
    tension[i] = s > 0.0 ? std::max(0.0, pull) : 0.0;
    if (rate == nullptr) continue;
    if (!(tension[i] > 0.0) || !(ell > 0.0)) {
      rate[i] = 0.0;
      continue;
    }
    // ṅ = (Δv − n (n·Δv)) / ℓ, so s̈ = ṅ·Δv + n·Δa = (|Δv|² − ṡ²) / ℓ + n·Δa.
    const Vec3 da_rel = dv.load_velocity() - dv.uav_velocity(i);
    rate[i] = k_c_ * s_dot + c_c_ * ((dv_rel.squaredNorm() - s_dot * s_dot) / ell + n.dot(da_rel));
  }
  on_ground = ground_ && p_load[2] < 0.0;
}

void Plant::stiff_derivative(const double* x, double* f) const {
  const auto xv = view(layout_, x);
  const double inv_m = 1.0 / m_q_;
  Vec3 p_l = Vec3::Zero(), v_l = Vec3::Zero(), f_load = Vec3::Zero();
  QuasiStaticLoad qs;
  if (quasi_static_) {
    Vec3 p[2];
    for (int i = 0; i < n_; ++i) p[i] = xv.uav_position(i);
    qs = solve_quasi_static(n_, p, l_.data(), m_l_, ground_);
  } else {
    p_l = xv.load_position();
    v_l = xv.load_velocity();
  }
  for (int i = 0; i < n_; ++i, f += 6) {
    const Vec3 p = xv.uav_position(i), v = xv.uav_velocity(i);
    Vec3 F;
    if (quasi_static_) {
      F = qs.tension[i] * qs.n[i];
    } else {  // the same expressions as derivative()
      const Vec3 d = p_l - p;
      const double ell = d.norm();
      const Vec3 n = ell > 0.0 ? Vec3(d / ell) : Vec3(-Vec3::UnitZ());
      const double s = ell - l_[i];
      const double T = s > 0.0 ? std::max(0.0, k_c_ * s + c_c_ * n.dot(v_l - v)) : 0.0;
      f_load -= T * n;
      F = T * n;
    }
    if (ground_) F += ground_force(contact_uav_, p, v);
    Vec3::Map(f) = v;
    Vec3::Map(f + 3) = inv_m * F;
  }
  if (!quasi_static_) {
    if (ground_) f_load += ground_force(contact_load_, p_l, v_l);
    Vec3::Map(f) = v_l;
    Vec3::Map(f + 3) = f_load / m_l_;
  }
}

int Plant::switching_count() const { return (quasi_static_ ? 0 : n_) + (ground_ ? n_ + 1 : 0); }

void Plant::switching_functions(const double* x, double* g) const {
  const auto xv = view(layout_, x);
  if (!quasi_static_)
    for (int i = 0; i < n_; ++i) *g++ = (xv.load_position() - xv.uav_position(i)).norm() - l_[i];
  if (!ground_) return;
  for (int i = 0; i < n_; ++i) *g++ = -xv.uav_position(i)[2];
  if (!quasi_static_) {
    *g = -xv.load_position()[2];
    return;
  }
  // Quasi-static: the load rests on the ground iff its hanging point is below it (solve_quasi_static).
  // Overstretched cables give a point between the UAVs instead; the run ends there (cable_overstretched).
  Vec3 p[2];
  for (int i = 0; i < n_; ++i) p[i] = xv.uav_position(i);
  *g = -solve_quasi_static(n_, p, l_.data(), m_l_, false).p_load[2];
}

double Plant::energy(const double* x) const {
  const auto xv = view(layout_, x);
  double e = 0.0;
  for (int i = 0; i < n_; ++i) {
    const Vec3 v = xv.uav_velocity(i), r = xv.euler_rate(i);
    e += 0.5 * m_q_ * v.squaredNorm() + m_q_ * kGravity * xv.uav_position(i)[2];
    e += 0.5 * (inertia_[0] * r[0] * r[0] + inertia_[1] * r[1] * r[1] + inertia_[2] * r[2] * r[2]);
  }
  if (!quasi_static_) {
    const Vec3 p_l = xv.load_position(), v_l = xv.load_velocity();
    e += 0.5 * m_l_ * v_l.squaredNorm() + m_l_ * kGravity * p_l[2];
    for (int i = 0; i < n_; ++i) {
      const double s = (p_l - xv.uav_position(i)).norm() - l_[i];
      if (s > 0.0) e += 0.5 * k_c_ * s * s;
    }
  }
  return e;
}

}  // namespace slung
