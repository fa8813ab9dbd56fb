#pragma once
/// \file run.hpp
/// One closed-loop run: integrate (MODEL.md §7), observe at dt_out, compute
/// the metrics (§8) and the UUB bound (§9). A failed run keeps what it
/// measured. Thread-safe: a run touches nothing shared.
#include <slung/scenario.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace slung {

/// MODEL.md §8. Stored in HDF5 as an enum with these names and codes; new
/// statuses go at the end so a code keeps its meaning. ok: the run ended and
/// delivered the load (flipped: a UAV's tilt passed 90°, located, the run
/// ends there; not_delivered: it ran to the end but the load never lifted
/// off or the settled tracking error passed metrics.delivery_error_max).
enum class RunStatus : std::int8_t {
  ok = 0, diverged, collided, step_failed, timeout, cable_overstretched, invalid, not_run, flipped, not_delivered
};
const char* to_string(RunStatus s);
/// All statuses in enum order (for the HDF5 enum type and reports).
const std::vector<RunStatus>& all_statuses();

/// A named scalar column with unit and description (HDF5 attributes).
struct ColumnInfo {
  std::string name;
  std::string unit;
  std::string description;
};

/// One time series of a trajectory: data is T × inner_shape, row major.
struct Series {
  std::string name;
  std::string unit;
  std::string description;
  std::vector<std::size_t> inner_shape;  ///< e.g. {N, 3}, {3}, {N}, {} for scalars
  std::vector<double> data;
};

/// Samples at dt_out (every `trajectory_every`-th kept), in the layout of
/// `/trajectories/<run>/` (docs/FILE_FORMAT.md): t (T), p_uav (T,N,3), v_uav,
/// euler, euler_cmd (T,N,3), p_load (T,3), tension (T,N), p_ref (T,3), and more.
struct Trajectory {
  std::vector<double> t;
  std::vector<Series> series;
  bool empty() const { return t.empty(); }
};

struct RunOptions {
  bool keep_trajectory = false;
  int trajectory_every = 1;  ///< keep every k-th observer sample (the last one always)
  /// Empty: start from MODEL.md §6's initial state. Else the state at t = 0
  /// (§6 layout, ClosedLoop::initial_state() to start from), e.g. a load
  /// dropped onto a taut cable; its size is checked (InputError).
  std::vector<double> initial_state;
};

struct RunResult {
  RunStatus status = RunStatus::not_run;
  std::string message;                 ///< why it failed, warnings ("" if none)
  double t_fail = -1.0;                ///< s; negative when it did not fail
  std::vector<double> metrics;         ///< aligned with metric_columns(n_uav)
  std::vector<double> uub;             ///< aligned with uub_columns()
  Trajectory trajectory;               ///< empty unless asked for
  /// State at the last observer sample (MODEL.md §6 layout; for replay and
  /// accuracy checks; non-finite when the run diverged on NaN/Inf) and its time (s).
  std::vector<double> final_state;
  double t_final = 0.0;
};

/// The metric columns for a team of n_uav (names depend only on n_uav).
/// Names are snake_case with 1-based UAV indices, e.g. `tracking_rms_uav1`,
/// `distance_min_12`; formation-wide ones have no suffix.
const std::vector<ColumnInfo>& metric_columns(int n_uav);

/// The UUB columns (MODEL.md §9): inputs, λ_min(C), conditions (0/1),
/// B_s, B_37, φ bound, measured settled maxima and ratios.
const std::vector<ColumnInfo>& uub_columns();

/// Integrate one scenario. Never throws for a physical failure (that is a
/// status); throws InputError only for a scenario that cannot be built.
RunResult simulate(const Scenario& scenario, const RunOptions& options = {});

}  // namespace slung
