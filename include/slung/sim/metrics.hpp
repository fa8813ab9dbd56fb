#pragma once
/// \file metrics.hpp
/// Online metric accumulators of MODEL.md §8, fed once per observer sample
/// (uniform dt_out); nothing of the trajectory is stored. The column order
/// is metric_columns(n_uav) of run.hpp.
#include <slung/dynamics/closed_loop.hpp>
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>

#include <Eigen/Core>

#include <cmath>
#include <vector>

namespace slung {

/// Exact distance from point p to the segment [a, b] (m).
double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b);

/// Load swing σ: angle between p_l − mean(p_i) and −e3 (rad); 0 when undefined.
double swing_angle(const Vec3& load_minus_mean);

/// For N = 2: α ∈ [0, π/2], the angle between the plane through both UAVs
/// and the load and the vertical plane through both UAVs (rad); 0 when
/// either plane is undefined (stacked UAVs, load on the UAV line).
double out_of_plane_angle(const Vec3& p1, const Vec3& p2, const Vec3& p_load);

/// Angle between the cable p_uav → p_load and −e3 (rad), 0 for a zero-length cable.
double cable_angle(const Vec3& p_uav, const Vec3& p_load);

/// What the driver needs from one sample to decide on `collided`.
struct SampleEvents {
  double min_clearance = 0;      ///< min over UAVs, load, cables (m); +inf without obstacles
  double min_pair_distance = 0;  ///< min UAV–UAV distance (m); +inf for N = 1
  bool collision = false;        ///< clearance < 0 or a pair closer than 2 uav_radius
};

/// Cost of the run (filled by the driver).
struct RunCost {
  double wall_seconds = 0;
  long rhs_evaluations = 0;  ///< by the stepper (observer evaluations not included)
  long steps_accepted = 0;
  long steps_rejected = 0;   ///< attempts not kept, steps discarded over a switch included
  long stepper_restarts = 0; ///< dopri5/ark4 restarts by switch location, one evaluation each
};

class MetricAccumulator {
 public:
  MetricAccumulator(const Scenario& s, const StateLayout& layout);

  /// One observer sample at time t (samples must be uniformly spaced).
  SampleEvents observe(double t, const State& x, const Diagnostics& d);

  /// Values aligned with metric_columns(n_uav).
  std::vector<double> values(const RunCost& cost) const;

  // Measured inputs of MODEL.md §9 (over the samples seen so far).
  // Maxima of norms are kept squared, one sqrt at the end: sqrt and x/m are monotone and
  // correctly rounded, so the max of the roots is the root of the max, bit for bit.
  double max_cable_accel() const { return std::sqrt(ds_z_sq_) / m_q_plant_; }  ///< max_t,i |F_cable,i|/m_q (m/s²)
  double max_weight_norm() const { return std::sqrt(m_z_sq_); }   ///< max_t,i |M̂_i|_F
  double max_reference_accel() const { return std::sqrt(h_z_sq_); }  ///< max over the samples seen of |a_r| (m/s²)
  double e1_settled_max() const { return e1_settled_max_; }   ///< stacked |e1| (m); NaN if none
  double r_settled_max() const { return r_settled_max_; }     ///< stacked |r| (m/s)
  double phi_settled_max() const { return consensus_settled_max_; }  ///< stacked |φ| (m)
  bool reference_moving_in_settled() const { return ref_moving_settled_; }
  long samples() const { return n_; }
  double settle_start() const { return t_settle_; }

 private:
  friend const std::vector<ColumnInfo>& metric_columns(int n_uav);
  explicit MetricAccumulator(int n_uav);  // empty, for the column catalogue
  void init(int n_uav);
  /// The single list of columns: f(name, unit, description, value).
  template <class F>
  void emit(F&& f, const RunCost& cost) const;

  struct Uav {
    double track_sq = 0, track_max = 0, track_settled_max, track_final;
    double clearance_min;
    long sat_count = 0;
    double att_sq = 0;
    double w_final_sq, w_max_sq = 0, chi_final_sq;  // squared (see max_weight_norm)
    double tension_max = 0;
    double beta_settled_sum = 0;
    bool taut_prev = false;
    double tension_prev = 0;
  };
  struct Pair {
    int i, j;
    double desired;
    double d_min, d_max, dev_sq = 0, settled_sum = 0;
  };

  const Scenario* s_;
  StateLayout layout_;
  double t_settle_;
  double m_q_plant_;
  std::vector<Vec3> offsets_;
  std::vector<Uav> uav_;
  std::vector<Pair> pair_;
  long n_ = 0, n_settled_ = 0, n_lifted_ = 0;
  double t_last_;
  double consensus_sq_ = 0, consensus_settled_max_;
  double dist_min_all_;
  double swing_max_ = 0, swing_sq_ = 0, swing_max_lifted_, swing_sq_lifted_ = 0,
         swing_max_settled_, swing_sq_settled_ = 0;
  double alpha_max_lifted_, alpha_settled_sum_ = 0;
  double liftoff_time_;
  double ground_last_time_;
  bool lifted_ = false;
  long slack_events_ = 0;
  double clear_uav_, clear_load_, clear_cable_;
  bool collided_ = false;
  double collision_time_;
  double effort_ = 0, u2_prev_ = 0, t_prev_ = 0;
  double u1_max_ = 0, min_cos_tilt_ = 1, apf_max_sq_ = 0;
  double ds_z_sq_ = 0, m_z_sq_ = 0, h_z_sq_ = 0;  // squared: |F_cable|², |M̂|_F², |a_r|²
  double e1_settled_max_, r_settled_max_;
  bool ref_moving_settled_ = false;
};

}  // namespace slung
