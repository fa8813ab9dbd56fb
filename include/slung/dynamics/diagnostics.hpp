#pragma once
/// \file diagnostics.hpp
/// What one evaluation of the closed loop reports besides ẋ: the inputs of
/// the metrics (MODEL.md §8) and of the trajectories.
#include <slung/dynamics/reference.hpp>
#include <slung/scenario.hpp>

#include <Eigen/Core>

#include <vector>

namespace slung {

/// Everything the metrics and trajectories need that is not in x itself,
/// computed by the same code path as the derivative (per UAV unless noted).
struct Diagnostics {
  ReferenceSample ref;
  std::vector<Vec3> u_cmd;        ///< commanded acceleration u_i incl. APF (m/s^2)
  std::vector<Vec3> a_obs;        ///< APF term alone (m/s^2)
  std::vector<Vec3> euler_des;    ///< raw ξ_d from §4.2 before the filter (rad)
  std::vector<Eigen::Vector4d> u_applied;  ///< (u1 N, u2..u4) after the mixer
  std::vector<Eigen::Vector4d> rotor_w;    ///< w_k = ω_k^2 after clamping
  std::vector<bool> rotor_saturated;       ///< any rotor clamped
  std::vector<double> clamp_excess;        ///< Mixer::clamp_excess (rad²/s²)
  std::vector<double> tension;    ///< T_i (N)
  std::vector<Vec3> cable_force;  ///< F_cable,i on UAV i (N)
  std::vector<Vec3> e1, e2, r;    ///< MODEL.md §3 errors
  Vec3 p_load = Vec3::Zero();     ///< load position (integrated or quasi-static)
  Vec3 v_load = Vec3::Zero();
  bool load_on_ground = false;
  bool cable_overstretched = false;  ///< quasi-static spheres do not meet
};

}  // namespace slung
