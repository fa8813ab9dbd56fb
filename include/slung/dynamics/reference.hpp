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

}  // namespace slung
