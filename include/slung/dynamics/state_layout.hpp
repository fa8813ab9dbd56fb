#pragma once
/// \file state_layout.hpp
/// The flat state vector and named views over it (MODEL.md §6).
///
/// Per UAV i (block of `per_uav` entries, UAV blocks first, in order):
///     p(3) v(3) ξ(3) ξ̇(3) x_c(3) ẋ_c(3) χ̂(3) M̂((m+bias)·3)
/// then, in the `dynamic` load model only, the load p_l(3) v_l(3).
/// M̂ is stored row by row: row 0 is the bias neuron (when present), then the
/// Halton-ordered Gaussians; each row holds the x, y, z weights.
/// Dimension: N·(21 + 3(m+bias)) + 6 (dynamic). N = 2, m = 25, bias: 204.
#include <Eigen/Core>

#include <vector>

namespace slung {

using State = std::vector<double>;  ///< what odeint integrates

struct StateLayout {
  int n_uav = 0;
  int n_basis = 0;        ///< m + bias (rows of M̂)
  bool load_states = false;  ///< true in the dynamic load model

  static constexpr int kPos = 0, kVel = 3, kEuler = 6, kEulerRate = 9,
                       kFilter = 12, kFilterRate = 15, kChiHat = 18, kWeights = 21;

  StateLayout() = default;
  StateLayout(int n, int basis, bool load) : n_uav(n), n_basis(basis), load_states(load) {}

  int per_uav() const { return kWeights + 3 * n_basis; }
  int uav_offset(int i) const { return i * per_uav(); }
  int load_offset() const { return n_uav * per_uav(); }
  int size() const { return n_uav * per_uav() + (load_states ? 6 : 0); }
};

/// Named, typed views over a raw state (or derivative) array.
template <class Scalar>
struct StateView {
  using V3 = Eigen::Map<std::conditional_t<std::is_const_v<Scalar>, const Eigen::Vector3d, Eigen::Vector3d>>;
  using W = Eigen::Map<std::conditional_t<std::is_const_v<Scalar>,
                                          const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>,
                                          Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>>;
  // A copy, not a reference: a store through data could alias a referenced
  // layout, and every field access would reload it and redo the offset.
  StateLayout layout;
  Scalar* data;

  V3 at(int i, int field) const { return V3(data + layout.uav_offset(i) + field); }
  V3 uav_position(int i) const { return at(i, StateLayout::kPos); }
  V3 uav_velocity(int i) const { return at(i, StateLayout::kVel); }
  V3 euler(int i) const { return at(i, StateLayout::kEuler); }           ///< (φ, θ, ψ) rad
  V3 euler_rate(int i) const { return at(i, StateLayout::kEulerRate); }  ///< rad/s
  V3 filter(int i) const { return at(i, StateLayout::kFilter); }         ///< x_c = ξ_c (rad)
  V3 filter_rate(int i) const { return at(i, StateLayout::kFilterRate); }
  V3 chi_hat(int i) const { return at(i, StateLayout::kChiHat); }        ///< rad/s^2
  W weights(int i) const { return W(data + layout.uav_offset(i) + StateLayout::kWeights, layout.n_basis, 3); }
  V3 load_position() const { return V3(data + layout.load_offset()); }
  V3 load_velocity() const { return V3(data + layout.load_offset() + 3); }
};

inline StateView<const double> view(const StateLayout& l, const State& x) { return {l, x.data()}; }
inline StateView<double> view(const StateLayout& l, State& x) { return {l, x.data()}; }
inline StateView<const double> view(const StateLayout& l, const double* x) { return {l, x}; }
inline StateView<double> view(const StateLayout& l, double* x) { return {l, x}; }

}  // namespace slung
