// Trajectory recording (MODEL.md §8 samples; HDF5 layout in docs/FILE_FORMAT.md).
#include <slung/sim/metrics.hpp>
#include <slung/sim/trajectory.hpp>

#include <algorithm>

namespace slung {
namespace {

enum Sid {
  kPUav, kVUav, kEuler, kEulerRate, kEulerCmd, kEulerDes, kUCmd, kAObs, kChiHat,
  kTension, kThrust, kSaturated, kWeightsNorm, kBeta,
  kPLoad, kVLoad, kPRef, kVRef, kARef, kSwing, kOnGround, kAlpha, kCount
};

}  // namespace

TrajectoryRecorder::TrajectoryRecorder(const StateLayout& layout, int every, std::size_t expected)
    : layout_(layout), every_(std::max(1, every)) {
  const std::size_t n = static_cast<std::size_t>(layout.n_uav);
  auto add = [&](const char* name, const char* unit, const char* desc, std::vector<std::size_t> shape) {
    traj_.series.push_back(Series{name, unit, desc, std::move(shape), {}});
  };
  add("p_uav", "m", "UAV positions", {n, 3});
  add("v_uav", "m/s", "UAV velocities", {n, 3});
  add("euler", "rad", "UAV Euler angles (roll, pitch, yaw; ZYX)", {n, 3});
  add("euler_rate", "rad/s", "UAV Euler angle rates", {n, 3});
  add("euler_cmd", "rad", "filtered attitude command xi_c (command filter state)", {n, 3});
  add("euler_des", "rad", "raw attitude command xi_d before the filter", {n, 3});
  add("u_cmd", "m/s^2", "commanded acceleration u_i incl. the APF term", {n, 3});
  add("a_obs", "m/s^2", "APF term of u_i", {n, 3});
  add("chi_hat", "rad/s^2", "AFBL uncertainty estimate chi_hat", {n, 3});
  add("tension", "N", "cable tensions T_i", {n});
  add("thrust", "N", "applied collective thrust u1", {n});
  add("rotor_saturated", "1", "1 if a rotor of the UAV is clamped", {n});
  add("weights_norm", "1", "|M_hat_i|_F", {n});
  add("beta", "rad", "angle between cable i and the downward vertical", {n});
  add("p_load", "m", "load position", {3});
  add("v_load", "m/s", "load velocity", {3});
  add("p_ref", "m", "reference position p_r", {3});
  add("v_ref", "m/s", "reference velocity v_r", {3});
  add("a_ref", "m/s^2", "reference acceleration a_r", {3});
  add("swing", "rad", "load swing angle sigma", {});
  add("load_on_ground", "1", "1 while the load rests on the ground", {});
  if (layout.n_uav == 2) add("alpha", "rad", "out-of-plane angle alpha of the load (N = 2)", {});
  // Bounded before allocating: the scenario limits samples, not their width (N UAVs).
  const std::size_t kept = expected / every_ + 2;  // and the last sample, kept whatever every_ is
  auto inner = [](const Series& s) {
    std::size_t w = 1;
    for (auto k : s.inner_shape) w *= k;
    return w;
  };
  std::size_t width = 1;  // t
  for (const Series& s : traj_.series) width += inner(s);
  if (static_cast<double>(kept) * static_cast<double>(width) > kMaxTrajectoryValues)
    throw InputError("integration.dt_out", "a kept trajectory of " + std::to_string(kept) + " samples x " +
                                               std::to_string(width) + " values is more than the limit of 1e8 values "
                                               "(800 MB); raise dt_out, lower t_end or keep every K-th sample");
  traj_.t.reserve(kept);
  for (Series& s : traj_.series) s.data.reserve(inner(s) * kept);
}

void TrajectoryRecorder::observe(long index, double t, const State& x, const Diagnostics& d, bool last) {
  if (!keeps(index, last)) return;
  const auto xv = view(layout_, x);
  const int n = layout_.n_uav;
  auto& S = traj_.series;
  auto push3 = [&](Sid id, const Vec3& v) { S[id].data.insert(S[id].data.end(), {v.x(), v.y(), v.z()}); };
  auto push1 = [&](Sid id, double v) { S[id].data.push_back(v); };
  traj_.t.push_back(t);
  Vec3 mean = Vec3::Zero();
  for (int i = 0; i < n; ++i) {
    push3(kPUav, xv.uav_position(i));
    push3(kVUav, xv.uav_velocity(i));
    push3(kEuler, xv.euler(i));
    push3(kEulerRate, xv.euler_rate(i));
    push3(kEulerCmd, xv.filter(i));
    push3(kEulerDes, d.euler_des[i]);
    push3(kUCmd, d.u_cmd[i]);
    push3(kAObs, d.a_obs[i]);
    push3(kChiHat, xv.chi_hat(i));
    push1(kTension, d.tension[i]);
    push1(kThrust, d.u_applied[i](0));
    push1(kSaturated, d.rotor_saturated[i] ? 1.0 : 0.0);
    push1(kWeightsNorm, xv.weights(i).norm());
    push1(kBeta, cable_angle(xv.uav_position(i), d.p_load));
    mean += xv.uav_position(i);
  }
  push3(kPLoad, d.p_load);
  push3(kVLoad, d.v_load);
  push3(kPRef, d.ref.p);
  push3(kVRef, d.ref.v);
  push3(kARef, d.ref.a);
  push1(kSwing, swing_angle(d.p_load - mean / n));
  push1(kOnGround, d.load_on_ground ? 1.0 : 0.0);
  if (n == 2) push1(kAlpha, out_of_plane_angle(xv.uav_position(0), xv.uav_position(1), d.p_load));
}

}  // namespace slung
