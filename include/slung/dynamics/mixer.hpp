#pragma once
/// \file mixer.hpp
/// Rotor mixing with saturation (MODEL.md §1.1):
///     u1 = b Σ w_k,  u2 = b (w2 − w4),  u3 = b (w1 − w3),  u4 = d (w1 + w3 − w2 − w4),
///     Ω = ω1 − ω2 + ω3 − ω4,  w_k = ω_k².
/// The wanted u is inverted with the *nominal* (b, d), each w_k is clamped on
/// its own to the *plant's* [ω_min², ω_max²], and the applied u is recomputed
/// with the *plant's* (b, d). Saturation off: u applied as wanted.
#include <slung/scenario.hpp>

#include <Eigen/Core>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>

namespace slung {

struct MixerOutput {
  Eigen::Vector4d u;        ///< applied (u1 N, u2 N, u3 N, u4 N m)
  Eigen::Vector4d w;        ///< rotor speeds squared (rad²/s²), after clamping
  double omega_residual;    ///< Ω (rad/s), from sqrt(max(w_k, 0))
  bool saturated;           ///< any rotor clamped
  Eigen::Vector4d w_wanted; ///< w before clamping (Mixer::clamp_excess)
};

class Mixer {
 public:
  Mixer() = default;
  Mixer(const QuadrotorParams& nominal, const QuadrotorParams& plant, bool saturation)
      : inv_nominal_(allocation(nominal.thrust_factor, nominal.drag_factor).inverse()),
        alloc_plant_(allocation(plant.thrust_factor, plant.drag_factor)),
        w_min_(plant.omega_min * plant.omega_min),
        w_max_(plant.omega_max * plant.omega_max),
        saturation_(saturation) {}  // ω bounds checked by validate_scenario

  /// max_k of how far w_k lay outside [ω_min², ω_max²] before clamping (rad²/s²;
  /// > 0 when clamped, −∞ without saturation): continuous in the state, so the
  /// metrics locate where clamping starts and ends inside a step (MODEL.md §8).
  double clamp_excess(const Eigen::Vector4d& w_wanted) const {
    if (!saturation_) return -std::numeric_limits<double>::infinity();
    double e = -std::numeric_limits<double>::infinity();
    for (int k = 0; k < 4; ++k) e = std::max(e, std::max(w_min_ - w_wanted[k], w_wanted[k] - w_max_));
    return e;
  }

  /// u = A(b, d) w.
  static Eigen::Matrix4d allocation(double b, double d) {
    Eigen::Matrix4d A;
    A << b, b, b, b,
         0, b, 0, -b,
         b, 0, -b, 0,
         d, -d, d, -d;
    return A;
  }

  // Always inlined: it is on the RHS path (bench/README.md "The right-hand side, third pass").
  // rotor_speed = false leaves Ω at 0: the diagnostics need no Ω, and its square roots end
  // the evaluation's longest latency chain (thrust mapping, AFBL, mixer).
  [[gnu::always_inline]] MixerOutput apply(const Eigen::Vector4d& u_wanted, bool rotor_speed = true) const {
    MixerOutput out;
    out.w.noalias() = inv_nominal_ * u_wanted;
    out.saturated = false;
    out.w_wanted = out.w;
    if (saturation_) {
      for (int k = 0; k < 4; ++k) {
        const double c = std::clamp(out.w[k], w_min_, w_max_);
        out.saturated |= (c != out.w[k]);
        out.w[k] = c;
      }
      out.u.noalias() = alloc_plant_ * out.w;
    } else {
      out.u = u_wanted;
    }
    out.omega_residual = 0.0;
    if (!rotor_speed) return out;
    // One packed square root for the four rotors (IEEE sqrt: the same bits as four std::sqrt).
    const Eigen::Vector4d omega = out.w.cwiseMax(0.0).cwiseSqrt();
    out.omega_residual = omega[0] - omega[1] + omega[2] - omega[3];
    return out;
  }

 private:
  Eigen::Matrix4d inv_nominal_ = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d alloc_plant_ = Eigen::Matrix4d::Identity();
  double w_min_ = 0.0, w_max_ = 0.0;
  bool saturation_ = false;
};

}  // namespace slung
