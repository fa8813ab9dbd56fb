// Scenario JSON: defaults, round trip, every class of bad input.
#include <slung/graph.hpp>
#include <slung/json_input.hpp>
#include <slung/scenario.hpp>
#include <slung/scenario_schema.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <regex>
#include <set>

using namespace slung;
using json = nlohmann::json;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// The InputError of a user scenario ("<no error>" if it parses).
InputError error_of(const json& j) {
  try {
    scenario_from_json(j);
  } catch (const InputError& e) {
    return e;
  }
  return InputError("", "<no error>");
}

#define EXPECT_MSG(j, ...)                                                            \
  do {                                                                                \
    const InputError e_ = error_of(j);                                                \
    for (const std::string& part_ : std::vector<std::string>{__VA_ARGS__})            \
      EXPECT_NE(std::string(e_.what()).find(part_), std::string::npos)                \
          << "message: " << e_.what() << "\nmissing: " << part_ << "\ninput: " << j; \
  } while (0)

/// Leaves of a JSON object, flattened with '.' (arrays are leaves).
void flatten(const json& j, const std::string& prefix, std::map<std::string, json>& out) {
  if (!j.is_object()) { out[prefix] = j; return; }
  for (const auto& [k, v] : j.items()) flatten(v, prefix.empty() ? k : prefix + "." + k, out);
}

}  // namespace

TEST(ScenarioJson, EmptyObjectIsThePaperScenario) {
  const Scenario s = scenario_from_json(json::object());
  EXPECT_EQ(s.n_uav, 2);
  // AR.Drone (MODEL.md §1.4), plant and nominal alike.
  for (const QuadrotorParams* q : {&s.plant.uav, &s.nominal.uav}) {
    EXPECT_EQ(q->mass, 0.429);
    EXPECT_EQ(q->arm_length, 0.1785);
    EXPECT_EQ(q->inertia, Vec3(2.237568e-3, 2.985236e-3, 4.80374e-3));
    EXPECT_EQ(q->rotor_inertia, 2.0e-5);
    EXPECT_EQ(q->thrust_factor, 8.048e-6);
    EXPECT_EQ(q->drag_factor, 2.423e-7);
    EXPECT_EQ(q->omega_min, 0.0);
    EXPECT_EQ(q->omega_max, 500.0);
  }
  EXPECT_EQ(s.nominal.load_mass, 0.2);
  EXPECT_EQ(s.plant.load.model, LoadModel::dynamic);
  EXPECT_EQ(s.plant.load.mass, 0.2);
  EXPECT_EQ(s.plant.load.cable_length, (std::vector<double>{1.0, 1.0}));
  EXPECT_FALSE(s.plant.load.cable_angle_deg.has_value());
  EXPECT_DOUBLE_EQ(s.plant.load.cable_stiffness, 1962.0);                  // 0.2 * 9.81 / 1 mm
  EXPECT_DOUBLE_EQ(s.plant.load.cable_damping, std::sqrt(1962.0 * 0.2));  // ζ = 0.5
  EXPECT_EQ(s.reference.kind, ReferenceKind::min_jerk);
  EXPECT_EQ(s.reference.start, Vec3(0, 0, 0));
  EXPECT_EQ(s.reference.goal, Vec3(15, 15, 15));
  EXPECT_EQ(s.reference.duration, 20.0);
  EXPECT_EQ(s.integration.t_end, 40.0);
  EXPECT_EQ(s.integration.stepper, StepperKind::bs3);
  EXPECT_EQ(s.integration.abs_tol, 4e-6);  // "auto": bs3's default, resolved
  EXPECT_EQ(s.integration.rel_tol, 4e-6);
  Eigen::MatrixXd A(2, 2);
  A << 0, 0, 1, 0;
  EXPECT_EQ(s.graph.adjacency, A);
  EXPECT_EQ(s.graph.pinning, Eigen::Vector2d(1, 0));
  ASSERT_EQ(s.formation.offsets.size(), 2u);
  EXPECT_EQ(s.formation.offsets[0], Vec3(0, 0, 0));
  EXPECT_EQ(s.formation.offsets[1], Vec3(1, 0, 0));
  EXPECT_EQ(s.control.nngdac.k, 8.0);
  EXPECT_EQ(s.control.nngdac.rho, 1.0);
  EXPECT_EQ(s.control.nngdac.delta, 0.01);
  EXPECT_EQ(s.control.nngdac.eta_w, 10.0);
  EXPECT_EQ(s.control.rbf.neurons, 25);
  EXPECT_TRUE(s.control.rbf.bias);
  EXPECT_EQ(s.control.apf.k_rep, 2.0);
  EXPECT_EQ(s.control.apf.k_vir, 0.5);
  EXPECT_EQ(s.control.apf.rho_obs, 3.0);
  EXPECT_NEAR(s.control.thrust.tilt_max, 35.0 * kPi / 180.0, 1e-15);
  EXPECT_TRUE(s.obstacles.empty());
  EXPECT_FALSE(s.uub.ds_z || s.uub.h_z || s.uub.m_z);
  EXPECT_EQ(s.uub.eps_z, 0.1);

  // ... and equals the struct initializers of scenario.hpp plus the resolved values.
  Scenario d;
  d.graph = default_graph(2);
  d.formation.offsets = default_formation(2);
  d.plant.load.cable_length = {1.0, 1.0};
  d.plant.load.cable_stiffness = 0.2 * 9.81 / 1e-3;
  d.plant.load.cable_damping = 2 * 0.5 * std::sqrt(d.plant.load.cable_stiffness * 0.2);
  EXPECT_TRUE(s == d);
  d.control.afbl.nu = 0.6;
  EXPECT_FALSE(s == d);  // operator== sees a change
}

TEST(ScenarioJson, NominalIsNeverCopiedFromThePlant) {
  const Scenario s = scenario_from_json(
      {{"plant", {{"uav", {{"mass", 0.6}, {"inertia", {1e-2, 1e-2, 2e-2}}}}, {"load", {{"mass", 0.5}}}}}});
  EXPECT_EQ(s.plant.uav.mass, 0.6);
  EXPECT_EQ(s.nominal.uav.mass, 0.429);
  EXPECT_EQ(s.nominal.uav.inertia, Vec3(2.237568e-3, 2.985236e-3, 4.80374e-3));
  EXPECT_EQ(s.nominal.load_mass, 0.2);
  // auto cable values use the PLANT's load mass
  EXPECT_DOUBLE_EQ(s.plant.load.cable_stiffness, 0.5 * 9.81 / 1e-3);
  EXPECT_DOUBLE_EQ(s.plant.load.cable_damping, std::sqrt(0.5 * 9.81 / 1e-3 * 0.5));
}

TEST(ScenarioJson, RoundTripIsExact) {
  const std::vector<json> users = {
      json::object(),
      {{"n_uav", 3}, {"control", {{"thrust", {{"tilt_max_deg", 20.3}}}, {"apf", {{"share", "own"}}}}},
       {"reference", {{"yaw_deg", 33.3}, {"kind", "circle"}, {"circle", {{"center", {1, 2}}}}}},
       {"plant", {{"load", {{"cable_length", {1.1, 1.2, 1.3}}, {"cable_stiffness", 1234.5}}}}},
       {"obstacles", {{{"center", {1, 2, 3}}, {"radius", 0.5}}, json::object()}},
       {"uub", {{"Ds_Z", 22.5}, {"M_Z", "auto"}}}},
      {{"plant", {{"load", {{"cable_angle_deg", 37.0}, {"model", "quasi_static"}}}}},
       {"reference", {{"kind", "waypoints"}, {"waypoints", {{0, 0, 0}, {1, 2, 3}, {4, 4, 4}}},
                      {"segment_durations", {5, 6.5}}}},
       {"integration", {{"stepper", "rk4"}, {"dt", 2e-3}}}},
      {{"n_uav", 5}, {"control", {{"rbf", {{"neurons", 0}, {"bias", false}}}}},
       {"formation", {{"offsets", {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 1, 0.5}, {1, 1, 0.1}}}}},
       {"graph", {{"adjacency", {{0, 0, 0, 0, 0}, {1, 0, 0, 0, 0}, {0, 0.5, 0, 0, 0}, {1, 0, 0, 0, 1}, {0, 0, 1, 0, 0}}},
                  {"pinning", {2, 0, 0, 0, 0}}}},
       {"plant", {{"load", {{"cable_length", 2.0}}}}}},
  };
  for (const json& u : users) {
    const Scenario s = scenario_from_json(u);
    const json j = scenario_to_json(s);
    const Scenario s2 = scenario_from_json(j);
    EXPECT_TRUE(s2 == s) << u;
    EXPECT_EQ(scenario_to_json(s2), j) << u;
    EXPECT_TRUE(scenario_from_json(json::parse(j.dump())) == s) << u;  // through text
    EXPECT_EQ(s2.control.thrust.tilt_max, s.control.thrust.tilt_max);  // bitwise, via degrees
    EXPECT_EQ(s2.reference.yaw, s.reference.yaw);
  }
  // The resolved form: explicit arrays, auto cables as numbers, uub auto kept.
  const json j = scenario_to_json(scenario_from_json(users[2]));
  EXPECT_TRUE(j["plant"]["load"]["cable_angle_deg"].is_null());
  EXPECT_EQ(j["plant"]["load"]["cable_length"].size(), 2u);
  EXPECT_TRUE(j["plant"]["load"]["cable_stiffness"].is_number_float());
  EXPECT_EQ(j["uub"]["Ds_Z"], "auto");
  EXPECT_EQ(j["graph"]["adjacency"], json::parse("[[0.0,0.0],[1.0,0.0]]"));
  EXPECT_EQ(j["formation"]["offsets"], json::parse("[[0.0,0.0,0.0],[1.0,0.0,0.0]]"));
  EXPECT_EQ(scenario_to_json(scenario_from_json(users[1]))["reference"]["yaw_deg"], 33.3);
  EXPECT_EQ(scenario_to_json(scenario_from_json(json::object()))["control"]["thrust"]["tilt_max_deg"], 35.0);
}

// Every number key is wired to its own member: changing it changes exactly
// that key of the resolved JSON (and the documented dependents).
TEST(ScenarioJson, EveryKeyReachesItsOwnMember) {
  const json base = scenario_to_json(scenario_from_json(json::object()));
  std::map<std::string, json> base_flat;
  flatten(base, "", base_flat);
  const std::map<std::string, std::set<std::string>> dependents = {
      {"plant.load.mass", {"plant.load.cable_stiffness", "plant.load.cable_damping"}},
      {"plant.load.cable_stiffness", {"plant.load.cable_damping"}},
      {"integration.stepper", {"integration.abs_tol", "integration.rel_tol"}}};  // "auto" tolerances
  int tested = 0;
  for (const ParamInfo& p : scenario_parameters()) {
    if (p.path.find('*') != std::string::npos || p.path == "n_uav") continue;
    json v;
    auto bump = [&](double d) { return p.type == ParamType::integer ? d + 1 : d + 0.5; };
    switch (p.type) {
      case ParamType::number: case ParamType::integer: v = bump(p.default_value.get<double>()); break;
      case ParamType::auto_or_number: v = 7.25; break;
      case ParamType::vec2: case ParamType::vec3:
        v = p.default_value;
        for (auto& x : v) x = bump(x.get<double>());
        break;
      case ParamType::number_list: if (p.broadcast) { v = 1.5; break; } continue;
      case ParamType::boolean: v = !p.default_value.get<bool>(); break;
      case ParamType::enumeration:
        for (const std::string& c : p.choices)
          if (c != p.default_value && c != "waypoints") { v = c; break; }
        break;
      default: continue;
    }
    json user = json::object();
    user[json::json_pointer("/" + std::regex_replace(p.path, std::regex("\\."), "/"))] = v;
    const json out = scenario_to_json(scenario_from_json(user));
    std::map<std::string, json> flat;
    flatten(out, "", flat);
    for (const auto& [k, bv] : base_flat) {
      const bool own = k == p.path;
      const bool dep = dependents.count(p.path) && dependents.at(p.path).count(k);
      if (own) {
        if (p.broadcast) EXPECT_EQ(flat[k], json({1.5, 1.5})) << k;
        else EXPECT_EQ(flat[k], v) << k;
      } else if (!dep) {
        EXPECT_EQ(flat[k], bv) << "changing " << p.path << " changed " << k;
      }
    }
    ++tested;
  }
  EXPECT_GT(tested, 70);
}

TEST(ScenarioJson, UnknownKeyNamesTheNearestSibling) {
  const InputError e = error_of({{"control", {{"nngdac", {{"rh0", 1}}}}}});
  EXPECT_STREQ(e.what(), "unknown key `control.nngdac.rh0`; did you mean `rho`?");
  EXPECT_EQ(e.path(), "control.nngdac.rh0");
  EXPECT_MSG(json({{"plantt", json::object()}}), "unknown key `plantt`", "did you mean `plant`?");
  EXPECT_MSG(json({{"control", {{"apf", {{"k_e", 1}}}}}}), "did you mean `K_e`?");
  EXPECT_MSG(json({{"obstacles", {{{"centre", {1, 2, 3}}}}}}), "unknown key `obstacles.0.centre`",
             "did you mean `center`?");
  EXPECT_MSG(json({{"reference", {{"circle", {{"radious", 1}}}}}}), "did you mean `radius`?");
  // nothing close: list the keys instead of a silly guess
  EXPECT_MSG(json({{"zzzzzzzzzz", 1}}), "unknown key `zzzzzzzzzz`", "known keys here:", "plant", "integration");
}

TEST(ScenarioJson, WrongTypeNamesPathExpectedAndFound) {
  EXPECT_MSG(json({{"plant", {{"load", {{"mass", "heavy"}}}}}}), "`plant.load.mass`", "expected a number",
             "the string \"heavy\"");
  EXPECT_MSG(json({{"plant", {{"saturation", 1}}}}), "`plant.saturation`", "expected true or false",
             "the number 1");
  EXPECT_MSG(json({{"plant", 5}}), "`plant`", "expected an object");
  EXPECT_MSG(json({{"integration", {{"stepper", "euler"}}}}), "`integration.stepper`",
             "one of \"rk4\", \"dopri5\"", "the string \"euler\"");
  EXPECT_MSG(json({{"reference", {{"goal", {1, 2}}}}}), "`reference.goal`", "[x, y, z]", "a list of 2");
  EXPECT_MSG(json({{"reference", {{"goal", {1, "x", 2}}}}}), "`reference.goal.1`", "expected a number");
  EXPECT_MSG(json({{"control", {{"rbf", {{"neurons", 2.5}}}}}}), "`control.rbf.neurons`", "expected an integer");
  EXPECT_EQ(scenario_from_json({{"control", {{"rbf", {{"neurons", 9.0}}}}}}).control.rbf.neurons, 9);
  EXPECT_MSG(json({{"n_uav", "2"}}), "`n_uav`", "expected an integer");
  EXPECT_MSG(json({{"plant", {{"load", {{"cable_stiffness", "automatic"}}}}}}), "`plant.load.cable_stiffness`",
             "\"auto\" or a number");
  EXPECT_MSG(json({{"obstacles", {{"center", {1, 2, 3}}}}}), "`obstacles`", "a list of objects");
  EXPECT_MSG(json({{"obstacles", {{1, 2, 3}}}}), "`obstacles.0`", "expected an object");
  EXPECT_MSG(json::array(), "scenario", "expected a scenario object");
}

TEST(ScenarioJson, OutOfRangeNamesTheRange) {
  EXPECT_STREQ(error_of({{"plant", {{"load", {{"mass", -1}}}}}}).what(),
               "`plant.load.mass`: must be > 0 (got -1)");
  EXPECT_MSG(json({{"plant", {{"load", {{"mass", 0}}}}}}), "must be > 0 (got 0)");
  EXPECT_MSG(json({{"plant", {{"uav", {{"mass", 0.0}}}}}}), "`plant.uav.mass`", "> 0");
  EXPECT_MSG(json({{"nominal", {{"uav", {{"mass", -0.1}}}}}}), "`nominal.uav.mass`", "> 0");
  EXPECT_MSG(json({{"plant", {{"uav", {{"inertia", {1e-3, -1, 1e-3}}}}}}}), "`plant.uav.inertia.1`", "> 0");
  EXPECT_MSG(json({{"plant", {{"load", {{"cable_length", 0}}}}}}), "`plant.load.cable_length`", "> 0 (got 0)");
  EXPECT_MSG(json({{"plant", {{"load", {{"cable_length", {1, -2}}}}}}}), "`plant.load.cable_length.1`", "> 0");
  EXPECT_MSG(json({{"plant", {{"load", {{"cable_length", {1, 1, 1}}}}}}}), "`plant.load.cable_length`",
             "n_uav = 2", "a list of 3");
  EXPECT_MSG(json({{"plant", {{"load", {{"cable_stiffness", 0}}}}}}), "`plant.load.cable_stiffness`", "> 0");
  EXPECT_MSG(json({{"integration", {{"t_end", 0}}}}), "`integration.t_end`", "> 0");
  EXPECT_MSG(json({{"integration", {{"dt", -1e-3}}}}), "`integration.dt`", "> 0");
  EXPECT_MSG(json({{"integration", {{"dt_out", 0}}}}), "`integration.dt_out`", "> 0");
  EXPECT_MSG(json({{"integration", {{"abs_tol", 0}}}}), "`integration.abs_tol`", "> 0");
  EXPECT_MSG(json({{"integration", {{"rel_tol", -1e-6}}}}), "`integration.rel_tol`", "> 0");
  EXPECT_MSG(json({{"metrics", {{"settle_fraction", 1}}}}), "`metrics.settle_fraction`", "in (0, 1) (got 1)");
  EXPECT_MSG(json({{"metrics", {{"settle_fraction", 0}}}}), "in (0, 1)");
  EXPECT_MSG(json({{"control", {{"rbf", {{"neurons", -1}}}}}}), "`control.rbf.neurons`", "in [0, 10000]");
  EXPECT_MSG(json({{"control", {{"thrust", {{"tilt_max_deg", 90}}}}}}), "in (0, 90)");
  EXPECT_MSG(json({{"n_uav", 0}}), "`n_uav`", "in [1, 64]");
  EXPECT_MSG(json({{"n_uav", 65}}), "in [1, 64]");
  EXPECT_MSG(json({{"plant", {{"uav", {{"omega_min", 600}}}}}}), "`plant.uav.omega_min`",
             "must be <= omega_max = 500 (got 600)");
  EXPECT_MSG(json({{"nominal", {{"uav", {{"omega_max", 10}, {"omega_min", 20}}}}}}), "`nominal.uav.omega_min`");
  EXPECT_MSG(json({{"obstacles", {{{"radius", -1}}}}}), "`obstacles.0.radius`", ">= 0");
  EXPECT_MSG(json({{"integration", {{"dt_out", 50}}}}), "`integration.dt_out`", "<= t_end = 40");
  EXPECT_MSG(json({{"integration", {{"stepper", "rk4"}, {"dt", 0.1}}}}), "`integration.dt`", "<= dt_out");
  EXPECT_MSG(json({{"control", {{"apf", {{"rho_min", 3}}}}}}), "`control.apf.rho_min`", "< rho_obs = 3");

  json nan;
  nan["plant"]["load"]["mass"] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_MSG(nan, "`plant.load.mass`", "finite");
  json inf;
  inf["reference"]["goal"] = {1.0, std::numeric_limits<double>::infinity(), 1.0};
  EXPECT_MSG(inf, "`reference.goal.1`", "finite");

  // allowed edge values
  EXPECT_NO_THROW(scenario_from_json({{"control", {{"rbf", {{"neurons", 0}, {"bias", false}}}}}}));
  EXPECT_NO_THROW(scenario_from_json({{"nominal", {{"load_mass", 0}}}}));
  EXPECT_NO_THROW(scenario_from_json({{"plant", {{"uav", {{"omega_min", 500}}}}}}));
}

TEST(ScenarioJson, GraphShapeAndReachability) {
  EXPECT_MSG(json({{"n_uav", 3}, {"graph", {{"adjacency", {{0, 0}, {1, 0}}}}}}), "`graph.adjacency`",
             "3 x 3", "n_uav = 3");
  EXPECT_MSG(json({{"graph", {{"adjacency", {{0, 0}, {1}}}}}}), "`graph.adjacency.1`", "a list of 2 numbers");
  EXPECT_MSG(json({{"graph", {{"adjacency", {{0, 0}, {-1, 0}}}}}}), "`graph.adjacency.1.0`", ">= 0");
  EXPECT_MSG(json({{"graph", {{"adjacency", {{1, 0}, {1, 0}}}}}}), "`graph.adjacency.0.0`", "diagonal");
  EXPECT_MSG(json({{"graph", {{"pinning", {1, 0, 0}}}}}), "`graph.pinning`", "n_uav = 2");
  EXPECT_MSG(json({{"graph", {{"pinning", {1, -1}}}}}), "`graph.pinning.1`", ">= 0");

  const InputError e = error_of({{"n_uav", 3},
                                 {"graph", {{"adjacency", {{0, 0, 0}, {0, 0, 0}, {0, 1, 0}}}, {"pinning", {1, 0, 0}}}}});
  EXPECT_EQ(e.path(), "graph");
  EXPECT_NE(std::string(e.what()).find("UAV 2, 3 cannot be reached from a pinned UAV (L̃ is singular)"),
            std::string::npos)
      << e.what();
  EXPECT_MSG(json({{"graph", {{"pinning", {0, 0}}}}}), "UAV 1, 2 cannot be reached");
  EXPECT_MSG(json({{"graph", {{"pinning", {0, 1}}}}}), "UAV 1 cannot be reached");  // a_21 only
  // pinning the follower and letting the leader listen to it is fine
  EXPECT_NO_THROW(scenario_from_json({{"graph", {{"adjacency", {{0, 1}, {0, 0}}}, {"pinning", {0, 1}}}}}));
  // default graphs for any N are valid
  for (int n = 1; n <= 5; ++n) EXPECT_NO_THROW(scenario_from_json({{"n_uav", n}})) << n;
  for (int n = 6; n <= 64; n += 29)
    EXPECT_NO_THROW(scenario_from_json({{"n_uav", n},
                                        {"plant", {{"load", {{"cable_angle_deg", 40}}}}},
                                        {"control", {{"apf", {{"rho_obs", 25}}}}}}))
        << n;
}

TEST(ScenarioJson, FormationAndLoadModelRules) {
  EXPECT_MSG(json({{"n_uav", 3}, {"formation", {{"offsets", {{0, 0, 0}, {1, 0, 0}}}}}}), "`formation.offsets`",
             "n_uav = 3");
  EXPECT_MSG(json({{"formation", {{"offsets", {{0, 0, 0}, {1, 0}}}}}}), "`formation.offsets.1`", "[x, y, z]");
  EXPECT_MSG(json({{"n_uav", 3}, {"plant", {{"load", {{"model", "quasi_static"}}}}}}), "`plant.load.model`",
             "quasi_static needs n_uav <= 2");
  EXPECT_NO_THROW(scenario_from_json({{"n_uav", 1}, {"plant", {{"load", {{"model", "quasi_static"}}}}}}));
  // cables too short for the formation
  EXPECT_MSG(json({{"formation", {{"offsets", {{0, 0, 0}, {2.5, 0, 0}}}}}}), "`plant.load.cable_length`",
             "UAVs 1 and 2 are 2.5 m apart", "l_1 + l_2 = 2 m");
  // the default hexagon (diameter 2 m) with the default 1 m cables: the load cannot hang
  EXPECT_MSG(json({{"n_uav", 6}}), "`plant.load.cable_length`", "UAVs 1 and 4");
}

TEST(ScenarioJson, RhoObsMustExceedTheFormationDistance) {
  // rejected even without obstacles: the APF is configured anyway (MODEL.md §5)
  EXPECT_MSG(json({{"control", {{"apf", {{"rho_obs", 0.9}}}}}}), "`control.apf.rho_obs`",
             "must exceed the largest desired inter-agent distance 1 m", "(got 0.9)");
  EXPECT_MSG(json({{"control", {{"apf", {{"rho_obs", 1.0}}}}}}), "`control.apf.rho_obs`");
  EXPECT_NO_THROW(scenario_from_json({{"control", {{"apf", {{"rho_obs", 1.01}}}}}}));
  // square of side 1: the diagonal counts
  EXPECT_MSG(json({{"n_uav", 4}, {"control", {{"apf", {{"rho_obs", 1.4}}}}}}), "distance 1.414");
}

TEST(ScenarioJson, WaypointsNeedPointsAndDurations) {
  auto wp = [](json pts, json durs) {
    return json({{"reference", {{"kind", "waypoints"}, {"waypoints", pts}, {"segment_durations", durs}}}});
  };
  EXPECT_MSG(wp(json::array(), json::array()), "`reference.waypoints`", "at least 2 points");
  EXPECT_MSG(wp({{0, 0, 0}}, json::array()), "at least 2 points (got 1)");
  EXPECT_MSG(wp({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}, {5}), "`reference.segment_durations`", "2 for 3 waypoints");
  EXPECT_MSG(wp({{0, 0, 0}, {1, 1, 1}}, {0}), "`reference.segment_durations.0`", "> 0");
  const Scenario s = scenario_from_json(wp({{0, 0, 0}, {1, 1, 1}, {2, 2, 5}}, {5, 7}));
  EXPECT_EQ(s.reference.waypoints.size(), 3u);
  EXPECT_EQ(s.reference.waypoints[2], Vec3(2, 2, 5));
  EXPECT_EQ(s.reference.segment_durations, (std::vector<double>{5, 7}));
  // other kinds do not need them
  EXPECT_NO_THROW(scenario_from_json({{"reference", {{"kind", "circle"}}}}));
}

TEST(ScenarioJson, CableAngleSetsTheLengths) {
  for (double beta : {30.0, 45.0, 60.0, 15.5}) {
    const Scenario s = scenario_from_json({{"plant", {{"load", {{"cable_angle_deg", beta}}}}}});
    for (double l : s.plant.load.cable_length) EXPECT_NEAR(l, 1.0 / (2 * std::sin(beta * kPi / 180)), 1e-14);
    EXPECT_FALSE(s.plant.load.cable_angle_deg.has_value());
    EXPECT_TRUE(scenario_to_json(s)["plant"]["load"]["cable_angle_deg"].is_null());
  }
  EXPECT_NEAR(scenario_from_json({{"plant", {{"load", {{"cable_angle_deg", 30}}}}}}).plant.load.cable_length[1], 1.0,
              1e-15);
  // sep is the largest desired distance: a square's diagonal
  const Scenario sq = scenario_from_json({{"n_uav", 4}, {"plant", {{"load", {{"cable_angle_deg", 30}}}}}});
  ASSERT_EQ(sq.plant.load.cable_length.size(), 4u);
  EXPECT_NEAR(sq.plant.load.cable_length[3], std::sqrt(2.0), 1e-12);
  // it overrides cable_length
  EXPECT_NEAR(scenario_from_json({{"plant", {{"load", {{"cable_angle_deg", 30}, {"cable_length", 3}}}}}})
                  .plant.load.cable_length[0],
              1.0, 1e-12);
  EXPECT_MSG(json({{"n_uav", 1}, {"plant", {{"load", {{"cable_angle_deg", 30}}}}}}),
             "`plant.load.cable_angle_deg`", "n_uav >= 2");
  EXPECT_MSG(json({{"plant", {{"load", {{"cable_angle_deg", 0}}}}}}), "in (0, 90)");
  EXPECT_MSG(json({{"plant", {{"load", {{"cable_angle_deg", 90}}}}}}), "in (0, 90)");
  EXPECT_MSG(json({{"plant", {{"load", {{"cable_angle_deg", "30"}}}}}}), "null or a number");
}

TEST(ScenarioJson, AutoAndDegreeKeys) {
  const Scenario s = scenario_from_json({{"uub", {{"Ds_Z", 3}, {"H_Z", "auto"}, {"M_Z", 0.5}}},
                                         {"reference", {{"yaw_deg", 90}}},
                                         {"plant", {{"load", {{"cable_damping", 0}}}}}});
  EXPECT_EQ(s.uub.ds_z, 3.0);
  EXPECT_FALSE(s.uub.h_z.has_value());
  EXPECT_EQ(s.uub.m_z, 0.5);
  EXPECT_NEAR(s.reference.yaw, kPi / 2, 1e-15);
  EXPECT_EQ(s.plant.load.cable_damping, 0.0);
  EXPECT_DOUBLE_EQ(s.plant.load.cable_stiffness, 1962.0);
}

TEST(ScenarioJson, FileErrorsNameTheFile) {
  const std::string path = ::testing::TempDir() + "slung_bad_scenario.json";
  {
    std::ofstream f(path);
    f << "{\n  \"n_uav\": 2,\n  \"plant\": {,\n}\n";
  }
  try {
    load_scenario_file(path);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ":3:13: malformed JSON", 0), 0u) << e.what();
  }
  {
    std::ofstream f(path);
    f << "{\"plant\": {\"load\": {\"mass\": -1}}}";
  }
  try {
    load_scenario_file(path);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": `plant.load.mass`: must be > 0 (got -1)");
    EXPECT_EQ(e.path(), "plant.load.mass");
  }
  {
    std::ofstream f(path);
    f << "{\"obstacles\": [{}, {\"center\": [1, 2, 3], \"radius\": 1, \"radius\": 2}]}";
  }
  try {
    load_scenario_file(path);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": `obstacles.1.radius`: duplicate key", 0), 0u) << e.what();
  }
  {
    std::ofstream f(path);
    f << "{\"n_uav\": 3, \"obstacles\": [{\"radius\": 1}, {\"radius\": 2}], \"plant\": {\"uav\": {}}}\n";
  }
  EXPECT_EQ(load_scenario_file(path).n_uav, 3);
  std::remove(path.c_str());
  try {
    load_scenario_file(path);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
}

// ------------------------------------------------------------ hostile input

namespace {
std::string parse_error(const std::string& text) {
  try {
    parse_json_text(text, "x.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no error>";
}
std::string file_error(const std::string& path) {
  try {
    load_scenario_file(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no error>";
}
#define EXPECT_CONTAINS(hay, needle) EXPECT_NE((hay).find(needle), std::string::npos) << (hay)
}  // namespace

TEST(JsonInput, NestingIsBoundedWithThePath) {
  const auto nested = [](int levels) { return std::string(levels, '[') + std::string(levels, ']'); };
  EXPECT_NO_THROW(parse_json_text(nested(kMaxJsonDepth), "x.json"));
  const std::string e = parse_error("{\"a\": " + nested(100000) + "}");
  EXPECT_EQ(e.rfind("x.json: `a.0.0.", 0), 0u) << e;
  EXPECT_CONTAINS(e, "nested deeper than 64 levels, the limit");
  EXPECT_LT(e.size(), 300u);
}

TEST(JsonInput, NulInKeysAndStringsIsAnError) {
  EXPECT_CONTAINS(parse_error(R"({"a": {"b\u0000c": 1}})"), "x.json: `a.b");
  EXPECT_CONTAINS(parse_error(R"({"a": {"b\u0000c": 1}})"), "a key must not contain NUL");
  EXPECT_CONTAINS(parse_error(R"({"f": ["ok", "x\u0000y"]})"), "x.json: `f.1`: a string must not contain NUL");
}

TEST(JsonInput, NumberOverflowIsAnInputErrorWithItsPosition) {
  const std::string e = parse_error("{\n  \"a\": [1, 1e999]}");
  EXPECT_EQ(e.rfind("x.json:2:", 0), 0u) << e;
  EXPECT_CONTAINS(e, "number overflow parsing '1e999'");
  EXPECT_EQ(e.find("json.exception"), std::string::npos) << e;
}

TEST(JsonInput, OnlyRegularFilesOfAtMost16MiB) {
  EXPECT_CONTAINS(file_error(::testing::TempDir()), "cannot read the scenario file: it is a directory");
  EXPECT_CONTAINS(file_error("/dev/zero"), "/dev/zero: cannot read the scenario file: not a regular file");
  EXPECT_CONTAINS(file_error("/nonexistent/x.json"), "cannot read the scenario file");
  const std::string big = ::testing::TempDir() + "slung_big_scenario.json";
  {
    std::ofstream f(big);
    f << '{' << std::string(kMaxJsonFileBytes, ' ') << '}';
  }
  EXPECT_CONTAINS(file_error(big), "larger than 16777216 bytes; the limit for JSON input is 16 MiB");
  std::remove(big.c_str());
}

TEST(JsonInput, ShortenCutsAtACharacterBoundary) {
  EXPECT_EQ(shorten("abc", 80), "abc");
  EXPECT_EQ(shorten(std::string(100, 'a'), 80), std::string(80, 'a') + "…");
  EXPECT_EQ(shorten("aé", 2), "a…");  // é is 2 bytes: not cut inside it
  EXPECT_CONTAINS(std::string(error_of(json{{"plant", {{"load", {{"model", std::string(1 << 20, 'y')}}}}}}).what()),
                  std::string(60, 'y') + "…");
  EXPECT_LT(std::string(error_of(json{{"plant", {{std::string(1 << 20, 'k'), 1}}}}).what()).size(), 1000u);
}

TEST(JsonInput, ShortenLongWordsKeepsShortTextAndCutsLongRunsAtBothEnds) {
  EXPECT_EQ(shorten_long_words("cannot open a.json: no such file\n  hint"), "cannot open a.json: no such file\n  hint");
  const std::string path = "/" + std::string(2500, 'd') + "/" + std::string(2498, 'f') + ".json";
  ASSERT_EQ(path.size(), 5005u);
  const std::string m = shorten_long_words("cannot read " + path + ": No such file", 240);
  EXPECT_LT(m.size(), 400u);
  EXPECT_EQ(m.rfind("cannot read /ddd", 0), 0u) << m;
  EXPECT_CONTAINS(m, "…(5006 characters)…");  // the path and its colon
  EXPECT_CONTAINS(m, std::string(40, 'f') + ".json: No such file");
  std::string wide;  // 300 é, 2 bytes each: the cuts (11 and 5 bytes) fall inside one and go back to its start
  for (int k = 0; k < 300; ++k) wide += "é";
  EXPECT_EQ(shorten_long_words(wide, 22), "ééééé…(300 characters)…ééé");
  EXPECT_EQ(shorten_long_words(std::string(240, 'x'), 240), std::string(240, 'x'));  // at the limit: whole
}

TEST(ScenarioJson, SamplesAndStepsPerRunAreBounded) {
  EXPECT_MSG(json({{"integration", {{"dt_out", 1e-9}}}}), "`integration.dt_out`",
             "t_end / dt_out = 40000000000 observer samples, more than the limit of 1e7 per run");
  EXPECT_MSG(json({{"integration", {{"dt_out", 1e-320}}}}), "`integration.dt_out`", "inf observer samples");
  EXPECT_NO_THROW(scenario_from_json(json({{"integration", {{"dt_out", 1e-6}, {"t_end", 10}}}})));  // 1e7
  EXPECT_MSG(json({{"integration", {{"stepper", "rk4"}, {"dt", 1e-320}}}}), "`integration.dt`",
             "rk4 steps per observer sample, more than the limit of 1e9");
}
