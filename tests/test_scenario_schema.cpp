// Parameter registry: path lookup, the JSON Schema, nearest keys.
#include <slung/scenario.hpp>
#include <slung/scenario_schema.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <functional>
#include <set>

using namespace slung;
using json = nlohmann::json;

TEST(ScenarioSchema, FindParameterResolvesIndices) {
  const ParamInfo* m = find_parameter("plant.load.mass");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->type, ParamType::number);
  EXPECT_EQ(m->unit, "kg");
  EXPECT_EQ(m->range_text(), "> 0");
  EXPECT_EQ(m->default_value, 0.2);

  struct Case { const char* query; const char* path; ParamType type; bool element; };
  for (const Case& c : {Case{"obstacles.0.center", "obstacles.*.center", ParamType::vec3, false},
                        Case{"obstacles.1.radius", "obstacles.*.radius", ParamType::number, false},
                        Case{"obstacles.12", "obstacles.*", ParamType::object, false},
                        Case{"obstacles.0.center.2", "obstacles.*.center.*", ParamType::number, true},
                        Case{"plant.load.cable_length.1", "plant.load.cable_length.*", ParamType::number, true},
                        Case{"formation.offsets.1", "formation.offsets.*", ParamType::vec3, true},
                        Case{"formation.offsets.1.2", "formation.offsets.*.*", ParamType::number, true},
                        Case{"reference.goal.2", "reference.goal.*", ParamType::number, true},
                        Case{"graph.adjacency.0.1", "graph.adjacency.*.*", ParamType::number, true},
                        Case{"graph.pinning.1", "graph.pinning.*", ParamType::number, true},
                        Case{"reference.waypoints.3", "reference.waypoints.*", ParamType::vec3, true},
                        Case{"control.apf.K_e", "control.apf.K_e", ParamType::number, false},
                        Case{"uub.Ds_Z", "uub.Ds_Z", ParamType::auto_or_number, false},
                        Case{"control.rbf.neurons", "control.rbf.neurons", ParamType::integer, false},
                        Case{"plant.load", "plant.load", ParamType::object, false}}) {
    const ParamInfo* p = find_parameter(c.query);
    ASSERT_NE(p, nullptr) << c.query;
    EXPECT_EQ(p->path, c.path) << c.query;
    EXPECT_EQ(p->type, c.type) << c.query;
    EXPECT_EQ(p->element, c.element) << c.query;
  }
  // elements keep the parent's unit and range
  EXPECT_EQ(find_parameter("plant.load.cable_length.0")->unit, "m");
  EXPECT_FALSE(find_parameter("plant.load.cable_length.0")->in_range(0.0));
  EXPECT_TRUE(find_parameter("plant.uav.inertia.2")->min_exclusive);

  for (const char* bad : {"", "control.nngdac.rh0", "reference.goal.3", "reference.circle.center.2", "n_uav.0",
                          "obstacles.x", "obstacles.-1.center", "plant..load", "plant.load.mass.0",
                          "obstacles.0.centre", "Plant"})
    EXPECT_EQ(find_parameter(bad), nullptr) << bad;
}

TEST(ScenarioSchema, RegistryIsComplete) {
  std::set<std::string> paths;
  for (const ParamInfo& p : scenario_parameters()) {
    EXPECT_TRUE(paths.insert(p.path).second) << "duplicate " << p.path;
    EXPECT_FALSE(p.description.empty()) << p.path;
    EXPECT_FALSE(p.element) << p.path;
    EXPECT_EQ(find_parameter(p.path.empty() ? "-" : p.path), p.path.empty() ? nullptr : find_parameter(p.path));
    if (p.type == ParamType::enumeration) {
      EXPECT_GE(p.choices.size(), 2u) << p.path;
    }
    // a default passes its own range
    if (p.type == ParamType::number || p.type == ParamType::integer) {
      EXPECT_TRUE(p.in_range(p.default_value.get<double>())) << p.path;
    }
  }
  // a user scenario that spells out every registry default resolves like {}
  json all = json::object();
  for (const ParamInfo& p : scenario_parameters())
    if (!p.path.empty() && p.type != ParamType::object && p.path.find('*') == std::string::npos) {
      std::string ptr = "/" + p.path;
      for (char& ch : ptr) if (ch == '.') ch = '/';
      all[json::json_pointer(ptr)] = p.default_value;
    }
  EXPECT_TRUE(scenario_from_json(all) == scenario_from_json(json::object()));
  // and the resolved JSON has exactly the registry's leaves
  std::set<std::string> leaves;
  std::function<void(const json&, const std::string&)> walk = [&](const json& j, const std::string& pre) {
    if (!j.is_object()) { leaves.insert(pre); return; }
    for (const auto& [k, v] : j.items()) walk(v, pre.empty() ? k : pre + "." + k);
  };
  walk(scenario_to_json(scenario_from_json(json::object())), "");
  for (const ParamInfo& p : scenario_parameters()) {
    if (!p.path.empty() && p.type != ParamType::object && p.path.find('*') == std::string::npos) {
      EXPECT_EQ(leaves.erase(p.path), 1u) << p.path;
    }
  }
  EXPECT_TRUE(leaves.empty()) << *leaves.begin();
  // A member added to Scenario without a registry entry breaks the round trip
  // silently; this size check makes the author look here (x86-64, gcc).
  EXPECT_EQ(sizeof(Scenario), 992u) << "Scenario changed: update src/scenario/registry.cpp";
}

TEST(ScenarioSchema, JsonSchemaDocumentsEveryKey) {
  const json schema = scenario_json_schema();
  EXPECT_EQ(json::parse(schema.dump()), schema);
  EXPECT_EQ(schema["$schema"], "https://json-schema.org/draft/2020-12/schema");
  EXPECT_EQ(schema["type"], "object");
  EXPECT_EQ(schema["additionalProperties"], false);
  int checked = 0;
  for (const ParamInfo& p : scenario_parameters()) {
    if (p.path.empty()) continue;
    const json* node = &schema;
    std::size_t start = 0;
    while (start <= p.path.size()) {
      const auto dot = p.path.find('.', start);
      const std::string key = p.path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
      node = key == "*" ? &(*node)["items"] : &(*node)["properties"][key];
      ASSERT_TRUE(node->is_object()) << p.path;
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    ASSERT_TRUE((*node)["description"].is_string()) << p.path;
    const std::string d = (*node)["description"];
    EXPECT_NE(d.find(p.description), std::string::npos) << p.path;
    if (!p.unit.empty()) {
      EXPECT_NE(d.find("[" + p.unit + "]"), std::string::npos) << p.path;
    }
    EXPECT_TRUE(node->contains("default")) << p.path;
    EXPECT_EQ((*node)["default"], p.default_value) << p.path;
    if (p.type == ParamType::object) {
      EXPECT_EQ((*node)["additionalProperties"], false) << p.path;
    }
    ++checked;
  }
  EXPECT_GT(checked, 90);
  // spot checks of the translation
  const json& mass = schema["properties"]["plant"]["properties"]["load"]["properties"]["mass"];
  EXPECT_EQ(mass["type"], "number");
  EXPECT_EQ(mass["exclusiveMinimum"], 0.0);
  const json& fr = schema["properties"]["metrics"]["properties"]["settle_fraction"];
  EXPECT_EQ(fr["exclusiveMaximum"], 1.0);
  EXPECT_EQ(schema["properties"]["n_uav"]["type"], "integer");
  EXPECT_EQ(schema["properties"]["n_uav"]["maximum"], 64.0);
  EXPECT_EQ(schema["properties"]["integration"]["properties"]["stepper"]["enum"], json({"rk4", "dopri5", "ark4", "bs3"}));
}

TEST(ScenarioSchema, RangesAndTypeTexts) {
  EXPECT_EQ(find_parameter("metrics.settle_fraction")->range_text(), "in (0, 1)");
  EXPECT_EQ(find_parameter("n_uav")->range_text(), "in [1, 64]");
  EXPECT_EQ(find_parameter("control.thrust.min_vertical_fraction")->range_text(), "in (0, 1]");
  EXPECT_EQ(find_parameter("plant.uav.rotor_inertia")->range_text(), ">= 0");
  EXPECT_EQ(find_parameter("reference.start")->range_text(), "");
  const ParamInfo* sf = find_parameter("metrics.settle_fraction");
  EXPECT_FALSE(sf->in_range(0.0));
  EXPECT_FALSE(sf->in_range(1.0));
  EXPECT_TRUE(sf->in_range(0.999));
  EXPECT_EQ(find_parameter("plant.load.cable_length")->type_text(), "a number or a list of n_uav numbers");
  EXPECT_EQ(find_parameter("graph.adjacency")->type_text(3), "null or a 3 x 3 matrix (list of rows)");
}

TEST(ScenarioSchema, NearestKey) {
  EXPECT_EQ(nearest_key("rh0", {"k", "rho", "delta", "eta_w"}), "rho");
  EXPECT_EQ(nearest_key("k_e", {"K_vir", "K_e", "rho_obs"}), "K_e");
  EXPECT_EQ(nearest_key("neuron", {"bias", "neurons", "width"}), "neurons");
  EXPECT_EQ(nearest_key("intgration", {"integration", "metrics", "uub"}), "integration");
  EXPECT_EQ(nearest_key("x", {}), "");
}
