#pragma once
/// \file controllers.hpp
/// Per-UAV control laws that need no graph: acceleration → thrust/attitude
/// (MODEL.md §4.2, paper eqs. 6, 12), the command filter and the AFBL
/// attitude law with projected χ̂ (§4.3, paper eqs. 40–45), and the APF with
/// the tangential virtual force (§5, paper eq. 46).
#include <slung/dynamics/plant.hpp>  // RotationalModel, kGravity
#include <slung/scenario.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace slung {

/// MODEL.md §4.2. Nominal mass m_ff = m_q + m_l/N (load feedforward) or m_q;
/// yaw ψ_d = ψ_r (constant).
class ThrustMapping {
 public:
  ThrustMapping() = default;
  ThrustMapping(const ThrustParams& p, double m_ff, double yaw)
      : m_ff_(m_ff), tilt_max_(p.tilt_max), cos_tilt_max_(std::cos(p.tilt_max)),
        min_az_(p.min_vertical_fraction * kGravity), yaw_(yaw), cy_(std::cos(yaw)),
        sy_(std::sin(yaw)) {}

  /// Commanded acceleration u (m/s²) → raw ξ_d (rad); returns u1 (N).
  double map(const Vec3& u, Vec3& euler_des) const {
    const double az = std::max(u[2] + kGravity, min_az_);  // no commanded free fall
    const double along = u[0] * cy_ + u[1] * sy_;
    const double norm = std::sqrt(u[0] * u[0] + u[1] * u[1] + az * az);
    const double s_phi = std::clamp((u[0] * sy_ - u[1] * cy_) / norm, -1.0, 1.0);
    // atan2(along, a_z) of MODEL.md §4.2 as atan(along / a_z): the same angle,
    // a_z ≥ f_min g > 0; glibc's atan costs less than half its atan2.
    double theta = std::atan(along / az), phi = std::asin(s_phi);
    // cos of the unclamped angles in closed form (saves two cos calls).
    double c_theta = az / std::sqrt(along * along + az * az);
    double c_phi = std::sqrt(1.0 - s_phi * s_phi);
    if (std::abs(theta) > tilt_max_) {
      theta = std::clamp(theta, -tilt_max_, tilt_max_);
      c_theta = cos_tilt_max_;
    }
    if (std::abs(phi) > tilt_max_) {
      phi = std::clamp(phi, -tilt_max_, tilt_max_);
      c_phi = cos_tilt_max_;
    }
    euler_des = {phi, theta, yaw_};
    return m_ff_ * az / (c_phi * c_theta);  // keeps the commanded vertical acceleration
  }

 private:
  double m_ff_ = 0.0, tilt_max_ = 0.0, cos_tilt_max_ = 1.0, min_az_ = 0.0;
  double yaw_ = 0.0, cy_ = 1.0, sy_ = 0.0;
};

/// Critically damped (ζ_f = 1 by default) second-order command filter per
/// axis: ẍ_c = ω_f² (ξ_d − x_c) − 2 ζ_f ω_f ẋ_c.
struct CommandFilter {
  double w2 = 0.0, two_zeta_w = 0.0;
  CommandFilter() = default;
  explicit CommandFilter(const AfblParams& p)
      : w2(p.filter_omega * p.filter_omega), two_zeta_w(2.0 * p.filter_zeta * p.filter_omega) {}
  Vec3 acceleration(const Vec3& xi_des, const Vec3& xc, const Vec3& xc_rate) const {
    return w2 * (xi_des - xc) - two_zeta_w * xc_rate;
  }
};

/// AFBL (MODEL.md §4.3): s = ė + λ_a e, e = ξ_c − ξ,
///     u_τ = G⁻¹ (−f(ξ̇) + ξ̈_c + λ_a ė + k_a s − χ̂),   dχ̂/dt = −s/ν (projected).
/// f and G are nominal, without the gyroscopic term (it is part of χ).
class Afbl {
 public:
  Afbl() = default;
  Afbl(const AfblParams& p, const RotationalModel& nominal)
      : model_(nominal), lambda_(p.lambda), k_(p.k), inv_nu_(1.0 / p.nu), chi_max_(p.chi_max) {
    inv_gain_ = nominal.gain.cwiseInverse();
  }

  /// Returns u_τ = (u2, u3, u4); writes dχ̂/dt.
  Vec3 torque(const Vec3& xi, const Vec3& xi_rate, const Vec3& xc, const Vec3& xc_rate,
              const Vec3& xc_acc, const Vec3& chi_hat, Vec3& chi_hat_rate) const {
    const Vec3 e = xc - xi;
    const Vec3 ed = xc_rate - xi_rate;
    const Vec3 s = ed + lambda_ * e;
    const Vec3 chi = chi_hat.cwiseMax(-chi_max_).cwiseMin(chi_max_);
    chi_hat_rate = -inv_nu_ * s;
    for (int a = 0; a < 3; ++a) {  // projection onto |χ̂| ≤ χ_max
      if ((chi_hat[a] >= chi_max_ && chi_hat_rate[a] > 0.0) ||
          (chi_hat[a] <= -chi_max_ && chi_hat_rate[a] < 0.0))
        chi_hat_rate[a] = 0.0;
    }
    const Vec3 rhs = -model_.coupling_terms(xi_rate) + xc_acc + lambda_ * ed + k_ * s - chi;
    return inv_gain_.cwiseProduct(rhs);
  }

 private:
  RotationalModel model_;
  Vec3 inv_gain_ = Vec3::Zero();
  double lambda_ = 0.0, k_ = 0.0, inv_nu_ = 0.0, chi_max_ = 0.0;
};

/// One obstacle's APF term E = E_rep + E_vir for a UAV at p whose formation
/// goal is p_goal = p_r + Δ_i (MODEL.md §5). Zero outside ρ_obs.
/// Always inlined, like Mixer::apply (RHS path).
[[gnu::always_inline]] inline Vec3 apf_field(const ApfParams& a, const Vec3& p, const Vec3& p_goal,
                                             const Obstacle& o) {
  const Vec3 d = p - o.center;
  const double dist = d.norm();
  const double rho_raw = dist - o.radius;
  if (rho_raw > a.rho_obs) return Vec3::Zero();
  const Vec3 n = dist > 0.0 ? Vec3(d / dist) : Vec3::UnitZ();  // at the centre: push up
  const double rho = std::max(rho_raw, a.rho_min);
  const Vec3 e_rep = a.k_rep * (1.0 - rho / a.rho_obs) / (rho * rho) * n;
  const Vec3 to_goal = p_goal - p;
  const double goal_dist = to_goal.norm();
  const Vec3 g_dir = goal_dist < 1e-12 ? Vec3::Zero() : Vec3(to_goal / goal_dist);
  Vec3 t = g_dir - g_dir.dot(n) * n;
  if (t.norm() < 1e-6) {
    t = Vec3::UnitZ().cross(n);
    if (t.norm() < 1e-6) t = Vec3::UnitX().cross(n);
  }
  t.normalize();
  return e_rep + (a.k_vir / rho) * t;
}

}  // namespace slung
