#pragma once
/// \file reference.hpp
/// The reference trajectory of MODEL.md §2 (waypoints, smoothed), sampled.
#include <slung/scenario.hpp>

namespace slung {

/// Reference sample (MODEL.md §2): p_r, v_r, a_r at time t.
struct ReferenceSample {
  Vec3 p = Vec3::Zero(), v = Vec3::Zero(), a = Vec3::Zero();
};
ReferenceSample evaluate_reference(const ReferenceParams& ref, double t);

/// sup over 0 < t ≤ t_end of |a_r(t)| (m/s²), in closed form for every kind
/// of MODEL.md §2: the UUB input H_Z (§9), a property of the reference, not of
/// any output grid. A min-jerk move of Δ over T peaks at τ = (3 ± √3)/6 with
/// (10/√3)|Δ|/T²; the filtered step at t → 0⁺ with ω²|Δ|; the circle has R ω².
double reference_accel_max(const ReferenceParams& ref, double t_end);

}  // namespace slung
