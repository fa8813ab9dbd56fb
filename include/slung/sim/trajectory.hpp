#pragma once
/// \file trajectory.hpp
/// Records observer samples into Trajectory series (run.hpp), every k-th
/// sample. Series (T = kept samples, N = UAVs), units in Series::unit:
///   p_uav, v_uav, euler, euler_rate, euler_cmd (filtered ξ_c), euler_des
///   (raw ξ_d), u_cmd, a_obs, chi_hat (T,N,3); tension, thrust,
///   rotor_saturated, weights_norm, beta (T,N); p_load, v_load, p_ref, v_ref,
///   a_ref (T,3); swing, load_on_ground (T) and, for N = 2, alpha (T).
#include <slung/dynamics/closed_loop.hpp>
#include <slung/sim/run.hpp>

namespace slung {

/// Values (samples x series widths) a kept trajectory may hold: 800 MB.
constexpr double kMaxTrajectoryValues = 1e8;

class TrajectoryRecorder {
 public:
  /// Throws InputError past kMaxTrajectoryValues.
  TrajectoryRecorder(const StateLayout& layout, int every, std::size_t expected_samples);
  /// Sample number `index` (0-based, at dt_out); kept when index % every == 0
  /// or when it is the run's last (`last`: the horizon's end or the failure).
  void observe(long index, double t, const State& x, const Diagnostics& d, bool last = false);
  /// Whether observe() keeps sample `index` (the caller evaluates its diagnostics only then).
  bool keeps(long index, bool last) const { return last || index % every_ == 0; }
  Trajectory take() { return std::move(traj_); }

 private:
  StateLayout layout_;
  int every_;
  Trajectory traj_;
};

}  // namespace slung
