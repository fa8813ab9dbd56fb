#pragma once
/// \file metrics.hpp
/// Online metric accumulators of MODEL.md §8: extrema and events over the
/// continuous trajectory (every step, located events, the dense output in
/// between), averages over the observer samples; nothing of the trajectory
/// is stored. The column order is metric_columns(n_uav) of run.hpp.
#include <slung/dynamics/closed_loop.hpp>
#include <slung/dynamics/plant.hpp>
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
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

/// What one sample or point says about collisions (for tests and the driver).
struct SampleEvents {
  double min_clearance = 0;      ///< min over UAVs, load, cables (m); +inf without obstacles
  double min_pair_distance = 0;  ///< min UAV–UAV distance (m); +inf for N = 1
  bool collision = false;        ///< clearance < 0 or a pair closer than 2 uav_radius
};

/// The state on the current step's interval, from the stepper's dense output
/// (events and interior extrema between two points, MODEL.md §8).
class DenseOutput {
 public:
  virtual ~DenseOutput() = default;
  virtual void state_at(double t, State& x) const = 0;
};

/// A reason to end the run found on the segment up to a point, located.
struct PointStop {
  RunStatus status = RunStatus::ok;  ///< ok: none
  double t = 0;                      ///< located time (s)
  std::string what;                  ///< for the run's message
};

/// Cost of the run (filled by the driver).
struct RunCost {
  double wall_seconds = 0;
  long rhs_evaluations = 0;  ///< by the stepper (observer evaluations not included)
  long steps_accepted = 0;
  long steps_rejected = 0;   ///< attempts not kept, steps discarded over a switch included
  long stepper_restarts = 0; ///< dopri5/ark4 restarts by switch location, one evaluation each
};

/// Metrics of MODEL.md §8 in two streams. Points (observe_point): every
/// accepted step's end, located events, the settle window's start and the
/// horizon's end, in time order; extrema and events come from them and from
/// the dense output between them, so they do not depend on dt_out. Samples
/// (observe_sample, at dt_out): averages, RMS, final values. Effort and
/// the saturation fractions are trapezoids over the points.
class MetricAccumulator {
 public:
  /// `plant` (optional) computes tensions and the load from states on the
  /// dense output; without it no event is located and no interior extremum
  /// sought (synthetic tests).
  MetricAccumulator(const Scenario& s, const StateLayout& layout, const Plant* plant = nullptr);

  /// A point of the trajectory: the end of the segment from the previous
  /// point. tension_rate (optional, one per cable): dT_i/dt at the point
  /// (Plant::cables), the slopes that find interior tension peaks; dense
  /// (optional): the state over the segment.
  /// With `check_stop`, a reason to end the run on the segment (a collision
  /// when stop_on_collision, divergence, overstretched cables) is located
  /// and returned *without* taking the point: call again with the state at
  /// the returned time and check_stop = false, which takes it as the last.
  PointStop observe_point(double t, const double* x, const Diagnostics& d, const double* tension_rate,
                          const DenseOutput* dense, bool check_stop = true);
  /// With the closed loop, where a rotor clamp starts or ends inside a
  /// segment is located on the dense output (its clamp excess, evaluated
  /// there); without it, on the linear interpolant of the points' excesses.
  void locate_clamps_with(const ClosedLoopModel& model);
  /// One observer sample (uniform dt_out; the run's last one may be off the
  /// grid): the state, the reference and the load's position there.
  void observe_sample(double t, const State& x, const ReferenceSample& ref, const Vec3& p_load);
  /// The state of the last sample, once, for the final values (weights, χ̂).
  void final_sample_state(const double* x);
  /// A point and a sample at once (synthetic tests): the collision flags of the point.
  SampleEvents observe(double t, const State& x, const Diagnostics& d);

  /// Values aligned with metric_columns(n_uav).
  std::vector<double> values(const RunCost& cost) const;

  // Measured inputs of MODEL.md §9 (over the trajectory so far, as every extremum).
  // Maxima of norms are kept squared, one sqrt at the end: sqrt and x/m are monotone and
  // correctly rounded, so the max of the roots is the root of the max, bit for bit.
  double max_cable_accel() const { return tension_max_overall() / m_q_plant_; }  ///< max_t,i |F_cable,i|/m_q = max T/m_q (m/s²)
  double max_weight_norm() const { return std::sqrt(m_z_sq_); }   ///< max_t,i |M̂_i|_F
  double e1_settled_max() const { return e1_settled_max_; }   ///< stacked |e1| (m); NaN if none
  double r_settled_max() const { return r_settled_max_; }     ///< stacked |r| (m/s)
  double phi_settled_max() const { return consensus_settled_max_; }  ///< stacked |φ| (m)
  bool reference_moving_in_settled() const { return ref_moving_settled_; }
  bool lifted() const { return lifted_; }  ///< the load has lifted off (liftoff_time)
  /// The column tracking_settled_max (m): max over UAVs and the settled window; NaN if none.
  double tracking_settled_max() const {
    double m = kNaN_;
    for (const Uav& u : uav_) m = std::isnan(m) ? u.track_settled_max_sq : std::max(m, u.track_settled_max_sq);
    return std::sqrt(m);
  }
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
    double track_sq = 0, track_max_sq = 0, track_settled_max_sq, track_final;
    double clearance_min;
    double sat_time = 0;  // time with a rotor clamped (over the points)
    double excess_prev = -std::numeric_limits<double>::infinity();  // clamp excess at the previous point
    double att_sq = 0;
    double w_final_sq, w_max_sq = 0, chi_final_sq;  // squared (see max_weight_norm)
    double tension_max = 0, tension_max_time;
    double beta_settled_sum = 0;
    bool taut_prev = false;
    double tension_prev = 0, tension_rate_prev = 0;  // at the previous point
  };
  /// Quantities of one point that decide on stopping and on interior minima.
  /// In squared distances (no roots at a point; a root only for a new extremum).
  struct PointGeometry {
    std::vector<double> dist_sq, dist_sq_rate;  // |p − c|² per UAV × obstacle, then load × obstacle; d/dt
    std::vector<double> cable_dist_sq;          // per UAV × obstacle: squared distance cable segment–centre
    std::vector<double> pair_sq, pair_sq_rate;  // per UAV pair
    double margin = 0;                          // min over those of (squared distance − reach²): < 0 is a collision
    double ref_distance_sq = 0;                 // max_i |p_i − p_r|²
    bool finite = true, overstretched = false;
    bool flipped = false;                       // a UAV's tilt past 90° (cos φ cos θ < 0)
  };
  void geometry(const double* x, const Vec3& p_load, const Vec3& v_load, bool v_load_known, const Vec3& p_ref,
                PointGeometry& g) const;
  /// The state at t on the dense output into probe_, its tensions into probe_tension_; the load's position.
  Vec3 probe(double t, const DenseOutput& dense, bool* on_ground = nullptr) const;
  /// The geometry of the state at t on the dense output (into a scratch).
  const PointGeometry& dense_geometry(double t, const DenseOutput& dense) const;
  void take_point(double t, const double* x, const Diagnostics& d, const double* tension_rate, const DenseOutput* dense);
  double tension_max_overall() const {  // every point asks for it: inline
    double m = -std::numeric_limits<double>::infinity();
    for (const Uav& u : uav_) m = std::max(m, u.tension_max);
    return m;
  }
  double saturation_fraction(const Uav& u) const {  // of the points' time span; a lone point's own flag
    if (points_ == 0) return std::numeric_limits<double>::quiet_NaN();
    const double span = t_point_ - t_point_first_;
    return span > 0.0 ? u.sat_time / span : double(!(u.excess_prev <= 0.0));
  }
  PointStop locate_stop(double t, const PointGeometry& g, const double* x, const DenseOutput* dense) const;
  /// The first time in [t_point_, t] a UAV's tilt reaches 90°, with the UAV (g.flipped at t).
  PointStop locate_flip(double t, const double* x, const DenseOutput* dense) const;
  /// First time in [t_point_, t] where the margin drops below 0 (or NaN).
  double first_collision(double t, const PointGeometry& g, const DenseOutput* dense) const;
  struct Pair {
    int i, j;
    double desired;
    double d_min_sq, d_max_sq, dev_sq = 0, settled_sum = 0;
  };

  static constexpr double kNaN_ = std::numeric_limits<double>::quiet_NaN();
  const Scenario* s_;
  const Plant* plant_ = nullptr;
  StateLayout layout_;
  PointGeometry geo_, geo_prev_;  // this point's and the previous point's
  mutable PointGeometry geo_probe_;
  mutable double pending_collision_;  // located by locate_stop, taken by the next point
  mutable bool collision_checked_ = false;  // locate_stop searched this segment (pending_collision_ is its answer)
  mutable State probe_;           // a state on the dense output
  mutable std::vector<double> probe_tension_;
  const ClosedLoopModel* loop_ = nullptr;  // locate_clamps_with, evaluated in probe_ws_
  // shared_ptr, not optional: its deleter is made where it is filled (extrema.cpp), so a build of
  // metrics.cpp without the dynamics (tests/fuzz) needs no ClosedLoopWorkspace destructor.
  std::shared_ptr<ClosedLoopWorkspace> probe_ws_;
  mutable Diagnostics probe_diag_;
  /// The time with UAV i's rotors clamped in the segment (t_point_, t] (e0, e1: the clamp excess at its ends).
  double clamped_time(int i, double e0, double e1, double t, const DenseOutput* dense) const;
  double t_point_;                // time of the previous point (NaN: none yet)
  long points_ = 0;
  double tension_max_time_;
  double t_settle_;
  double m_q_plant_;
  std::vector<Vec3> offsets_;
  std::vector<Uav> uav_;
  std::vector<Pair> pair_;
  long n_ = 0, n_settled_ = 0, n_lifted_ = 0;
  double t_last_;
  double consensus_sq_ = 0, consensus_settled_max_;
  double dist_min_all_sq_;
  std::vector<double> reach_uav_sq_, reach_load_sq_, reach_cable_sq_;  // per obstacle: (radius + body radius)²
  double pair_reach_sq_ = 0;                                          // (2 uav_radius)²
  // The swing and out-of-plane maxima as their least cosines (NaN: an empty window).
  double swing_cos_min_ = 1, swing_sq_ = 0, swing_cos_min_lifted_, swing_sq_lifted_ = 0, swing_cos_min_settled_,
         swing_sq_settled_ = 0;
  double alpha_cos_min_lifted_, alpha_settled_sum_ = 0;
  double liftoff_time_;
  double ground_last_time_;
  bool lifted_ = false;
  long slack_events_ = 0;
  double clear_uav_, clear_load_, clear_cable_;
  bool collided_ = false;
  double collision_time_;
  double effort_ = 0, u2_prev_ = 0;  // over the points
  double t_point_first_;
  double u1_max_ = 0, min_cos_tilt_ = 1, apf_max_sq_ = 0;
  double m_z_sq_ = 0;  // squared: |M̂|_F²
  double e1_settled_max_, r_settled_max_;
  bool ref_moving_settled_ = false;
};

}  // namespace slung
