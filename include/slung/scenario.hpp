#pragma once
/// \file scenario.hpp
/// One fully specified closed-loop run (MODEL.md §1–§9).
///
/// A scenario is immutable once a run starts (Pinocchio's Model/Data split):
/// it is parsed and validated once from JSON, then read by the dynamics, the
/// integrator, the metrics and the UUB computation. All members carry SI
/// units (angles in radians) unless the name says otherwise.
///
/// JSON layout (every key optional; `{}` is the paper's scenario, MODEL.md §10).
/// The member names below are the JSON keys, nested as the structs nest:
///
///     { "n_uav": 2,
///       "plant":   { "uav": {...QuadrotorParams}, "inertia_scale", "mass_scale",
///                    "saturation", "load": {...}, "ground": {...}, "air": {...} },
///       "nominal": { "uav": {...QuadrotorParams}, "load_mass" },
///       "reference": {...}, "graph": {...}, "formation": {...},
///       "control": { "nngdac": {...}, "rbf": {...}, "thrust": {...},
///                    "afbl": {...}, "apf": {...} },
///       "obstacles": [ {"center": [x,y,z], "radius": R}, ... ],
///       "integration": {...}, "metrics": {...}, "uub": {...} }
///
/// Vectors are JSON arrays; 3-vectors are `[x, y, z]`.
#include <slung/input_error.hpp>

#include <Eigen/Core>

#include <nlohmann/json_fwd.hpp>

#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace slung {

using Vec3 = Eigen::Vector3d;

/// One quadrotor's physical parameters (MODEL.md §1.1, defaults §1.4: Parrot
/// AR.Drone 2.0 indoor hull).
struct QuadrotorParams {
  double mass = 0.429;                                  ///< m_q (kg)
  double arm_length = 0.1785;                           ///< L (m)
  Vec3 inertia = Vec3(2.237568e-3, 2.985236e-3, 4.80374e-3);  ///< Ix, Iy, Iz (kg m^2)
  double rotor_inertia = 2.0e-5;                        ///< J_R (kg m^2)
  double thrust_factor = 8.048e-6;                      ///< b (N s^2)
  double drag_factor = 2.423e-7;                        ///< d (N m s^2)
  double omega_min = 0.0;                               ///< rotor speed floor (rad/s)
  double omega_max = 500.0;                             ///< rotor speed ceiling (rad/s)
};

enum class LoadModel { dynamic, quasi_static };  ///< MODEL.md §1.2

/// Load and cables (MODEL.md §1.2). JSON key `plant.load`.
struct LoadParams {
  LoadModel model = LoadModel::dynamic;   ///< JSON "dynamic" | "quasi_static"
  double mass = 0.2;                      ///< m_l (kg)
  /// Rest lengths l_i (m), one per UAV. JSON: a number (all cables) or a list.
  std::vector<double> cable_length;       ///< resolved to n_uav entries
  /// Derived input (JSON `cable_angle_deg`, default null): when given, every
  /// cable length is set to `sep / (2 sin β)` with sep the formation's
  /// largest desired inter-agent distance (it overrides cable_length).
  /// Users think in angles. Once applied it is reset to null: the lengths
  /// carry it, so a resolved scenario always has nullopt here.
  std::optional<double> cable_angle_deg;
  /// k_c (N/m); JSON "auto" (default) = m_l g / 1 mm.
  double cable_stiffness = 0.0;
  /// c_c (N s/m); JSON "auto" (default) = 2 * 0.5 * sqrt(k_c m_l).
  double cable_damping = 0.0;
};

/// Ground contact (MODEL.md §1.3). JSON key `plant.ground`.
struct GroundParams {
  bool enabled = true;
  double stiffness_per_kg = 2.0e4;  ///< k_g per kg of body (N/m/kg)
  double friction_per_kg = 5.0;     ///< c_t per kg (N s/m/kg); c_g = 2 sqrt(k_g m)
};

/// Wind and linear drag (MODEL.md §1.3; off when all zero). JSON `plant.air`.
struct AirParams {
  Vec3 wind = Vec3::Zero();            ///< constant wind velocity (m/s)
  Vec3 gust_amplitude = Vec3::Zero();  ///< A per axis (m/s)
  double gust_frequency = 0.0;         ///< f (Hz)
  double drag_uav = 0.0;               ///< c_d for each UAV (N s/m)
  double drag_load = 0.0;              ///< c_d for the load (N s/m)
};

/// The integrated "truth" (MODEL.md §1). JSON key `plant`.
struct PlantParams {
  QuadrotorParams uav;          ///< the same airframe for every UAV
  double inertia_scale = 1.0;   ///< multiplies Ix, Iy, Iz of the plant only
  double mass_scale = 1.0;      ///< multiplies m_q of the plant only
  bool saturation = true;       ///< rotor-speed clamping (§1.1)
  LoadParams load;
  GroundParams ground;
  AirParams air;
};

/// The controller's own copy of the parameters (MODEL.md §4.4). JSON key
/// `nominal`. Defaults are the AR.Drone values, never the plant's: changing
/// a plant value never changes the nominal one.
struct NominalParams {
  QuadrotorParams uav;
  double load_mass = 0.2;  ///< m_l as the controller believes it (kg)
};

enum class ReferenceKind { min_jerk, step_filtered, waypoints, circle };

/// The virtual leader, node 0 (MODEL.md §2). JSON key `reference`.
struct ReferenceParams {
  ReferenceKind kind = ReferenceKind::min_jerk;  ///< JSON "min_jerk" | ...
  Vec3 start = Vec3::Zero();                     ///< m
  Vec3 goal = Vec3(15, 15, 15);                  ///< m
  double duration = 20.0;                        ///< min_jerk move time T (s)
  double omega = 0.3;                            ///< step_filtered ω (rad/s)
  std::vector<Vec3> waypoints;                   ///< begins with the start (m)
  std::vector<double> segment_durations;         ///< one per segment (s)
  Eigen::Vector2d circle_center = Eigen::Vector2d::Zero();  ///< JSON `circle.center` (m)
  double circle_radius = 2.0;                    ///< JSON `circle.radius` (m)
  double circle_period = 20.0;                   ///< JSON `circle.period` (s)
  double circle_height = 2.0;                    ///< JSON `circle.height` (m)
  double yaw = 0.0;                              ///< ψ_r (rad); JSON `yaw_deg` in degrees
};

/// Communication graph (MODEL.md §3). JSON key `graph`; null entries mean
/// the default (N = 2: a_21 = 1, b_1 = 1; N > 2: chain 1 ← 2 ← … ← N).
struct GraphParams {
  Eigen::MatrixXd adjacency;  ///< A, N×N, a_ij ≥ 0: i receives j (JSON rows)
  Eigen::VectorXd pinning;    ///< b, N, b_i ≥ 0
};

/// Formation offsets Δ_i (MODEL.md §3). JSON `formation.offsets` (N×3), null
/// = the default line (N = 2) or regular polygon of side 1 m.
struct FormationParams {
  std::vector<Vec3> offsets;  ///< resolved to n_uav entries (m)
};

/// NNGDAC gains (MODEL.md §4.1, paper eqs. 13–14). JSON `control.nngdac`.
struct NngdacParams {
  double k = 8.0;        ///< s^-1
  double rho = 1.0;      ///< ρ, s^-1
  double delta = 0.01;   ///< σ-modification gain δ
  double eta_w = 10.0;   ///< learning rate η_w
};

/// RBF network (MODEL.md §4.1). JSON `control.rbf`.
struct RbfParams {
  int neurons = 25;          ///< m Gaussian neurons (Halton centres)
  bool bias = true;          ///< adds the constant neuron φ_0 = 1
  double width = 0.5;        ///< σ
  double scale_error = 1.0;  ///< s_e (m)
  double scale_velocity = 2.0;  ///< s_v (m/s)
};

/// Acceleration → thrust and attitude (MODEL.md §4.2). JSON `control.thrust`.
struct ThrustParams {
  bool load_feedforward = true;  ///< m_ff = m_q + m_l/N
  double tilt_max = 35.0 * 3.14159265358979323846 / 180.0;  ///< rad; JSON `tilt_max_deg`
  double min_vertical_fraction = 0.2;  ///< u_z + g ≥ this · g
};

/// AFBL attitude loop (MODEL.md §4.3). JSON `control.afbl`.
struct AfblParams {
  double filter_omega = 40.0;  ///< ω_f (rad/s)
  double filter_zeta = 1.0;    ///< ζ_f
  double lambda = 8.0;         ///< λ_a (s^-1)
  double k = 10.0;             ///< k_a (s^-1)
  double nu = 0.5;             ///< ν
  double chi_max = 50.0;       ///< χ_max (rad/s^2)
};

enum class ApfShare { sum, own };

/// Artificial potential field with virtual force (MODEL.md §5). JSON `control.apf`.
struct ApfParams {
  double k_rep = 2.0;          ///< K_e; JSON `K_e`
  double k_vir = 0.5;          ///< K_vir; JSON `K_vir`
  double rho_obs = 3.0;        ///< influence radius (m)
  double rho_min = 0.05;       ///< floor on ρ inside the field (m)
  ApfShare share = ApfShare::sum;  ///< JSON "sum" | "own"
};

struct ControlParams {
  NngdacParams nngdac;
  RbfParams rbf;
  ThrustParams thrust;
  AfblParams afbl;
  ApfParams apf;
};

/// A sphere (MODEL.md §5); radius 0 is the paper's point obstacle.
struct Obstacle {
  Vec3 center = Vec3(8.2, 7.4, 9.0);  ///< m
  double radius = 0.0;                ///< m
};

/// rk4 fixed step; dopri5 adaptive explicit 5(4); ark4 adaptive
/// implicit–explicit (the cables and ground implicit); bs3 adaptive explicit
/// 3(2), the default (MODEL.md §7).
enum class StepperKind { rk4, dopri5, ark4, bs3 };

/// MODEL.md §7: the tolerance `abs_tol` = `rel_tol` = "auto" stands for:
/// 4e-6 for bs3, 1e-6 for dopri5 and ark4 (and for rk4, which ignores it).
double default_tolerance(StepperKind stepper);

/// MODEL.md §7. JSON key `integration`.
/// Observer samples per run (t_end / dt_out) at most, and rk4 steps per
/// sample (dt_out / dt): a run's time and memory stay bounded
/// (docs/DECISIONS.md "Scenario").
constexpr double kMaxSamplesPerRun = 1e7;
constexpr double kMaxRk4StepsPerSample = 1e9;
struct IntegrationParams;
/// Throws InputError (at integration.dt_out or .dt) past those limits.
void check_integration_limits(const IntegrationParams& ip);
/// ip with its "auto" (NaN) tolerances replaced by default_tolerance.
IntegrationParams with_default_tolerances(IntegrationParams ip);

struct IntegrationParams {
  StepperKind stepper = StepperKind::bs3;  ///< JSON "rk4" | "dopri5" | "ark4" | "bs3"
  double dt = 1e-3;                ///< rk4 step (s)
  /// bs3, dopri5, ark4; NaN ("auto"): default_tolerance(stepper), resolved
  /// (with_default_tolerances) by scenario_from_json and by simulate.
  double abs_tol = std::numeric_limits<double>::quiet_NaN();
  double rel_tol = std::numeric_limits<double>::quiet_NaN();
  /// bs3, dopri5: both tolerances × this for the attitude rates ξ̇ and ẋ_c alone
  /// (MODEL.md §7): they bind most steps while carrying more error than the
  /// accuracy checks need (bench/README.md "Which states bind dopri5's error control").
  double rate_tol_scale = 10.0;
  double dt_out = 0.01;            ///< observer period (s)
  double t_end = 40.0;             ///< horizon (s)
  double divergence_radius = 1e3;  ///< m from the reference
  double max_wall_seconds = 120.0; ///< per-run wall budget (s); 0 = none
};

/// MODEL.md §5 (clearance) and §8 (windows). JSON key `metrics`.
struct MetricsParams {
  double settle_fraction = 0.25;
  double uav_radius = 0.25;    ///< m
  double load_radius = 0.1;    ///< m
  double cable_radius = 0.0;   ///< m
  bool stop_on_collision = true;
  /// m: an ok run's tracking_settled_max above this did not deliver the
  /// load (status not_delivered, MODEL.md §8).
  double delivery_error_max = 1.0;
};

/// UUB inputs (MODEL.md §9). JSON key `uub`; each of Ds_Z, H_Z, M_Z is
/// "auto" (measured; std::nullopt here) or a number.
struct UubParams {
  std::optional<double> ds_z;  ///< JSON `Ds_Z` (m/s^2)
  double eps_z = 0.1;          ///< JSON `eps_Z` (m/s^2)
  std::optional<double> h_z;   ///< JSON `H_Z` (m/s^2)
  std::optional<double> m_z;   ///< JSON `M_Z`
};

/// One fully resolved, validated run. Vectors sized by n_uav are filled.
struct Scenario {
  int n_uav = 2;
  PlantParams plant;
  NominalParams nominal;
  ReferenceParams reference;
  GraphParams graph;
  FormationParams formation;
  ControlParams control;
  std::vector<Obstacle> obstacles;  ///< default: none (paper Figs. 5–9)
  IntegrationParams integration;
  MetricsParams metrics;
  UubParams uub;
};

/// Member-wise equality over every registry key (exact doubles).
bool operator==(const Scenario& a, const Scenario& b);
inline bool operator!=(const Scenario& a, const Scenario& b) { return !(a == b); }

/// The one validation of a resolved scenario, for one parsed from JSON
/// (scenario_from_json calls it) and one built in code (simulate() calls
/// it): sizes per UAV, the values the dynamics need (n_uav ≥ 1, a cable
/// stiffness > 0, RBF width > 0, 0 ≤ ω_min ≤ ω_max, positive integration
/// steps and tolerances — "auto" ones as default_tolerance gives them), and
/// the rules between keys (a graph that reaches every UAV from a pinned one,
/// quasi_static for n_uav ≤ 2, cables that reach the load, ρ_obs above the
/// formation distance, the run's size limits). Throws InputError naming the
/// JSON path.
void validate_scenario(const Scenario& s);

/// Parse a user scenario (any subset of keys) into a resolved, validated
/// Scenario. Throws InputError naming the JSON path: unknown keys (with the
/// nearest known key), wrong types, out-of-range values, an unreachable
/// graph node (naming the UAVs), ρ_obs not above the formation distance.
Scenario scenario_from_json(const nlohmann::json& user);

/// The fully resolved scenario as JSON (every default filled in, "auto"
/// resolved to numbers where a number is determined by the scenario).
/// `scenario_from_json(scenario_to_json(s))` reproduces `s` exactly.
nlohmann::json scenario_to_json(const Scenario& s);

/// True if `path` is a scenario key that resolution stores as given and
/// neither derives another value from nor checks against another key, so
/// two resolved scenarios that differ there differ only there (the derived
/// values: MODEL.md §1.2, §3). `slung tune` builds its rows' /params from
/// that (docs/DECISIONS.md "Tuning").
bool resolves_independently(const std::string& path);

/// Read a scenario file; errors name the file.
Scenario load_scenario_file(const std::string& path);

}  // namespace slung
