#pragma once
/// \file rotation.hpp
/// Body → world rotation, ZYX Euler angles (MODEL.md §1.1; paper's matrix
/// corrected, §11.1): R = Rz(ψ) Ry(θ) Rx(φ).
#include <slung/dynamics/vmath.hpp>

#include <Eigen/Core>

#include <cmath>

namespace slung {

/// R_world_body for ξ = (φ, θ, ψ) (rad).
inline Eigen::Matrix3d rotation_zyx(const Eigen::Vector3d& euler) {
  const double cf = std::cos(euler[0]), sf = std::sin(euler[0]);
  const double ct = std::cos(euler[1]), st = std::sin(euler[1]);
  const double cp = std::cos(euler[2]), sp = std::sin(euler[2]);
  Eigen::Matrix3d R;
  R << cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
       sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
       -st,     ct * sf,                ct * cf;
  return R;
}

/// Third column of R from the sines s and cosines c of (φ, θ, ψ).
inline Eigen::Vector3d body_z_from_trig(const double* s, const double* c) {
  const double cf = c[0], sf = s[0], ct = c[1], st = s[1], cp = c[2], sp = s[2];
  return {cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf};
}

/// Third column of R: the thrust direction R e3 in the world frame. The
/// three sines and cosines in one batched call (vmath.hpp).
inline Eigen::Vector3d body_z_world(const Eigen::Vector3d& euler) {
  double s[3], c[3];
  sincos3(euler.data(), s, c);
  return body_z_from_trig(s, c);
}

}  // namespace slung
