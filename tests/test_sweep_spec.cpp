// Sweep spec parsing, expansion and bad input (include/slung/sweep/spec.hpp).
#include <slung/scenario.hpp>
#include <slung/sweep/design.hpp>
#include <slung/sweep/spec.hpp>
#include <slung/sweep/spec_keys.hpp>
#include <slung/tune/spec.hpp>
#include <slung/boundary/boundary.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

using nlohmann::json;
using slung::InputError;
using slung::sweep::PlannedRun;
using slung::sweep::SweepPlan;

namespace {

// The key table holds the blocks of `tune` and `boundary` too, which their
// layers read (tune/spec.hpp, boundary/boundary.hpp): a call into each links
// its parser in for every block's check.
struct LinkTuneParser : testing::Environment {
  void SetUp() override {
    const SweepPlan plan = SweepPlan::from_json(json::object(), "link");
    EXPECT_EQ(slung::tune::tune_spec(plan), nullptr);
    EXPECT_EQ(slung::boundary::boundary_spec(plan), nullptr);
  }
};
[[maybe_unused]] testing::Environment* const kLinkTune = testing::AddGlobalTestEnvironment(new LinkTuneParser);

SweepPlan plan_of(const std::string& text) { return SweepPlan::from_json(json::parse(text), "test.json"); }

const json* varied(const PlannedRun& r, const std::string& path) {
  for (const auto& [p, v] : r.varied)
    if (p == path) return &v;
  return nullptr;
}

// The message of the InputError `f` throws ("" and a test failure if none).
template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return "";
}

std::string spec_error(const std::string& text, bool validate = false) {
  return error_of([&] {
    auto p = plan_of(text);
    if (validate) p.validate_all(false);
  });
}

#define EXPECT_HAS(hay, needle) EXPECT_NE((hay).find(needle), std::string::npos) << (hay)

std::filesystem::path temp_dir() {
  auto d = std::filesystem::temp_directory_path() / ("slung_spec_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d / "scenarios");
  return d;
}

void write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

}  // namespace

TEST(SpecExpansion, CountsOfEachDesignAndCombinations) {
  EXPECT_EQ(plan_of("{}").size(), 1u);
  EXPECT_EQ(plan_of(R"({"grid": {"plant.load.mass": [0.1, 0.2, 0.3], "control.nngdac.k": [6, 8]}})").size(), 6u);
  EXPECT_EQ(plan_of(R"({"zip": {"plant.load.mass": [0.1, 0.2, 0.3], "control.nngdac.k": [6, 8, 9]}})").size(), 3u);
  EXPECT_EQ(plan_of(R"({"random": {"samples": 7, "vary": {"plant.inertia_scale": {"uniform": [0.8, 1.2]}}}})").size(), 7u);
  EXPECT_EQ(plan_of(R"({"replicates": 4})").size(), 4u);
  auto all = plan_of(R"({"grid": {"plant.load.mass": [0.1, 0.2, 0.3], "control.nngdac.k": [6, 8]},
                         "zip": {"control.nngdac.rho": [1, 2], "control.nngdac.delta": [0.1, 0.2]},
                         "random": {"samples": 5, "method": "halton",
                                    "vary": {"plant.inertia_scale": {"uniform": [0.8, 1.2]}}},
                         "replicates": 3})");
  EXPECT_EQ(all.size(), 6u * 2 * 5 * 3);
  EXPECT_EQ(all.grid_size(), 6u);
  EXPECT_EQ(all.zip_size(), 2u);
  EXPECT_EQ(all.design_rows(), 5u);
  EXPECT_EQ(all.replicates(), 3u);
  // Saltelli: N(d+2); a 3-vector counts as 3 dimensions.
  auto sal = plan_of(R"({"random": {"samples": 8, "method": "saltelli",
      "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}, "obstacles.0.center": {"uniform": [[7,7,8],[9,8,10]]}}}})");
  EXPECT_EQ(sal.design_dims(), 4u);
  EXPECT_EQ(sal.size(), 8u * (4 + 2));
  EXPECT_EQ(plan_of(R"({"grid": {"plant.load.mass": [0.1, 0.2]}, "random": {"samples": 4, "method": "saltelli",
      "vary": {"control.nngdac.k": {"uniform": [4, 12]}}}, "replicates": 2})").size(), 2u * 4 * 3 * 2);
}

TEST(SpecExpansion, IndexOrderGridOutermostReplicatesInnermost) {
  // Reference expansion written as nested loops, independent of the decoder.
  auto plan = plan_of(R"({"grid": {"plant.load.mass": [0.1, 0.2, 0.3], "control.nngdac.k": [6, 8]},
                          "zip": {"control.nngdac.rho": [1, 2], "control.nngdac.delta": [0.1, 0.2]},
                          "replicates": 2})");
  const std::vector<double> k = {6, 8}, mass = {0.1, 0.2, 0.3}, rho = {1, 2}, delta = {0.1, 0.2};
  std::size_t i = 0;
  for (double kk : k)  // sorted paths: control.nngdac.k before plant.load.mass
    for (double mm : mass)
      for (std::size_t z = 0; z < 2; ++z)
        for (int r = 0; r < 2; ++r, ++i) {
          const PlannedRun run = plan.run(i);
          EXPECT_EQ(run.index, i);
          EXPECT_EQ(run.scenario["control"]["nngdac"]["k"].get<double>(), kk) << i;
          EXPECT_EQ(run.scenario["plant"]["load"]["mass"].get<double>(), mm) << i;
          EXPECT_EQ(run.scenario["control"]["nngdac"]["rho"].get<double>(), rho[z]) << i;
          EXPECT_EQ(run.scenario["control"]["nngdac"]["delta"].get<double>(), delta[z]) << i;
          EXPECT_EQ(*varied(run, "plant.load.mass"), mm);
        }
  EXPECT_EQ(i, plan.size());
  EXPECT_EQ(plan.varied_paths(),
            (std::vector<std::string>{"control.nngdac.k", "plant.load.mass", "control.nngdac.delta", "control.nngdac.rho"}));
  EXPECT_THROW(plan.run(plan.size()), std::out_of_range);
}

TEST(SpecExpansion, RandomAccessEqualsSequentialExpansion) {
  auto plan = plan_of(R"({"seed": 5, "grid": {"plant.load.mass": [0.1, 0.2]},
      "random": {"samples": 20, "method": "lhs",
                 "vary": {"plant.inertia_scale": {"uniform": [0.8, 1.2]},
                          "obstacles.0.center": {"normal": {"mean": [8.2, 7.4, 9], "std": 0.5}},
                          "control.rbf.neurons": {"choice": [9, 25, 49]}}},
      "replicates": 2})");
  std::vector<PlannedRun> seq;
  for (std::size_t i = 0; i < plan.size(); ++i) seq.push_back(plan.run(i));
  std::vector<std::size_t> order(plan.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937(1));
  for (std::size_t i : order) {
    const PlannedRun r = plan.run(i);
    EXPECT_EQ(r.seed, seq[i].seed);
    EXPECT_EQ(r.scenario, seq[i].scenario) << i;
    EXPECT_EQ(r.varied, seq[i].varied) << i;
  }
  // A copy of the plan (as another thread or a resumed process would hold) agrees.
  auto again = plan_of(plan.canonical_text());
  for (std::size_t i = 0; i < plan.size(); i += 7) EXPECT_EQ(again.run(i).scenario, seq[i].scenario);
}

TEST(SpecSeeds, RunSeedDependsOnSpecSeedAndIndexOnly) {
  auto a = plan_of(R"({"seed": 99, "grid": {"plant.load.mass": [0.1, 0.2, 0.3]}})");
  auto b = plan_of(R"({"seed": 99, "random": {"samples": 5, "vary": {"plant.inertia_scale": {"uniform": [0.8, 1.2]}}}})");
  auto c = plan_of(R"({"seed": 100, "grid": {"plant.load.mass": [0.1, 0.2, 0.3]}})");
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a.run(i).seed, slung::sweep::run_seed(99, i));
    EXPECT_EQ(a.run(i).seed, b.run(i).seed);
    EXPECT_NE(a.run(i).seed, c.run(i).seed);
  }
  std::set<std::uint64_t> seeds;
  for (std::size_t i = 0; i < 3; ++i) seeds.insert(a.run(i).seed);
  EXPECT_EQ(seeds.size(), 3u);
  // random.seed is the same seed; giving both differently is an error.
  EXPECT_EQ(plan_of(R"({"random": {"samples": 2, "seed": 99, "vary": {"plant.inertia_scale": {"uniform": [0.8, 1.2]}}}})").seed(), 99u);
  EXPECT_HAS(spec_error(R"({"seed": 1, "random": {"samples": 2, "seed": 2, "vary": {"plant.inertia_scale": {"uniform": [0.8, 1.2]}}}})"),
             "random.seed");
}

TEST(SpecSeeds, MonteCarloDrawsComeFromTheRunStream) {
  // With uniform [0, 1) the value is the stream's first uniform itself.
  auto plan = plan_of(R"({"seed": 3, "grid": {"plant.load.mass": [0.1, 0.2]},
      "random": {"samples": 6, "vary": {"metrics.settle_fraction": {"uniform": [0, 1]}}}, "replicates": 2})");
  for (std::size_t i = 0; i < plan.size(); ++i) {
    slung::sweep::RunStream rng(slung::sweep::run_seed(3, i));
    EXPECT_DOUBLE_EQ(varied(plan.run(i), "metrics.settle_fraction")->get<double>(), rng.uniform()) << i;
  }
}

TEST(SpecSeeds, LhsStrataSharedAcrossGridCellsJitterPerRun) {
  const std::size_t n = 16;
  auto plan = plan_of(R"({"grid": {"plant.load.mass": [0.1, 0.2]},
      "random": {"samples": 16, "method": "lhs", "vary": {"plant.inertia_scale": {"uniform": [0, 1]}}}})");
  std::set<int> strata0, strata1;
  for (std::size_t s = 0; s < n; ++s) {
    const double u0 = varied(plan.run(s), "plant.inertia_scale")->get<double>();
    const double u1 = varied(plan.run(n + s), "plant.inertia_scale")->get<double>();
    EXPECT_EQ(int(u0 * n), int(u1 * n));  // same stratum in both grid cells
    EXPECT_NE(u0, u1);                    // different jitter (own run stream)
    strata0.insert(int(u0 * n));
    strata1.insert(int(u1 * n));
  }
  EXPECT_EQ(strata0.size(), n);
  EXPECT_EQ(strata1.size(), n);
}

TEST(SpecValues, IntegersStayIntegersAndVectorsSetByElementOrWhole) {
  auto plan = plan_of(R"({"random": {"samples": 50, "method": "sobol", "vary": {
      "control.rbf.neurons": {"uniform": [4, 49]},
      "plant.load.cable_length.1": {"uniform": [0.8, 1.2]},
      "reference.goal": {"uniform": [[10, 10, 10], [20, 20, 20]]}}}})");
  std::set<int> neurons;
  for (std::size_t i = 0; i < plan.size(); ++i) {
    const PlannedRun r = plan.run(i);
    const json& m = r.scenario["control"]["rbf"]["neurons"];
    ASSERT_TRUE(m.is_number_integer()) << m;
    EXPECT_GE(m.get<int>(), 4);
    EXPECT_LE(m.get<int>(), 49);
    neurons.insert(m.get<int>());
    const json& cl = r.scenario["plant"]["load"]["cable_length"];
    ASSERT_TRUE(cl.is_array());
    ASSERT_EQ(cl.size(), 2u);
    EXPECT_EQ(cl[0].get<double>(), 1.0);  // from the resolved base
    EXPECT_GE(cl[1].get<double>(), 0.8);
    EXPECT_LT(cl[1].get<double>(), 1.2);
    const slung::Scenario sc = plan.scenario(i);
    EXPECT_EQ(sc.control.rbf.neurons, m.get<int>());
    EXPECT_EQ(sc.plant.load.cable_length[1], cl[1].get<double>());
    EXPECT_EQ(sc.reference.goal.y(), r.scenario["reference"]["goal"][1].get<double>());
    EXPECT_GE(sc.reference.goal.z(), 10.0);
  }
  EXPECT_GT(neurons.size(), 20u);
}

TEST(SpecValues, ObstacleElementCreatedFromDefaults) {
  auto plan = plan_of(R"({"grid": {"obstacles.0.center": [[1, 2, 3], [4, 5, 6]]}})");
  const slung::Scenario s = plan.scenario(1);
  ASSERT_EQ(s.obstacles.size(), 1u);
  EXPECT_EQ(s.obstacles[0].center, slung::Vec3(4, 5, 6));
  EXPECT_EQ(s.obstacles[0].radius, 0.0);  // the default
  // With a base obstacle, only the varied key changes.
  auto p2 = plan_of(R"({"base": {"obstacles": [{"center": [8.2, 7.4, 9], "radius": 0.3}]},
                        "grid": {"obstacles.0.center.2": [5, 6]}})");
  const slung::Scenario s2 = p2.scenario(1);
  EXPECT_EQ(s2.obstacles[0].center, slung::Vec3(8.2, 7.4, 6));
  EXPECT_EQ(s2.obstacles[0].radius, 0.3);
}

TEST(SpecValues, CableAngleSetsCableLengthsFromFormationSeparation) {
  auto plan = plan_of(R"({"grid": {"plant.load.cable_angle_deg": [30, 45, 60]}})");
  const double pi = 3.14159265358979323846;
  const double sep = 1.0;  // default N = 2 formation: 1 m apart
  for (std::size_t i = 0; i < 3; ++i) {
    const double beta = (30.0 + 15.0 * i) * pi / 180;
    const slung::Scenario s = plan.scenario(i);
    for (double l : s.plant.load.cable_length) EXPECT_NEAR(l, sep / (2 * std::sin(beta)), 1e-12) << i;
  }
}

TEST(SpecCanonical, BaseFileInlinedAndHashStable) {
  const auto dir = temp_dir();
  write(dir / "scenarios" / "b.json", R"({"plant": {"load": {"mass": 0.3}}})");
  write(dir / "s.json", R"({"name": "t", "base_file": "scenarios/b.json", "base": {"integration": {"t_end": 5}},
                           "grid": {"control.nngdac.k": [6, 8]}})");
  auto plan = SweepPlan::from_file((dir / "s.json").string());
  const json canon = json::parse(plan.canonical_text());
  EXPECT_EQ(canon["base"]["plant"]["load"]["mass"], 0.3);  // inlined
  EXPECT_EQ(canon["base"]["integration"]["t_end"], 5);     // merged over it
  EXPECT_FALSE(canon.contains("base_file"));
  EXPECT_EQ(canon["output"]["file"], "results/t.h5");
  EXPECT_EQ(plan.scenario(0).plant.load.mass, 0.3);
  // The canonical text alone reproduces the sweep (the HDF5 file stores it).
  auto again = SweepPlan::from_json(canon, "stored");
  EXPECT_EQ(again.hash(), plan.hash());
  EXPECT_EQ(again.canonical_text(), plan.canonical_text());
  EXPECT_EQ(again.run(1).scenario, plan.run(1).scenario);
  // Formatting, key order and spelled-out defaults do not change the hash; a value does.
  auto a = plan_of(R"({"name": "h", "grid": {"plant.load.mass": [0.1, 0.2], "control.nngdac.k": [6]}})");
  auto b = plan_of(R"({"grid": {"control.nngdac.k": [6],   "plant.load.mass": [0.1, 0.2]}, "seed": 0,
                       "replicates": 1, "name": "h", "output": {"file": "results/h.h5"}})");
  auto c = plan_of(R"({"name": "h", "grid": {"plant.load.mass": [0.1, 0.25], "control.nngdac.k": [6]}})");
  EXPECT_EQ(a.hash(), b.hash());
  EXPECT_NE(a.hash(), c.hash());
  EXPECT_EQ(a.hash().size(), 16u);
  std::filesystem::remove_all(dir);
}

TEST(SpecOutput, DefaultsAndTrajectorySelection) {
  auto p = plan_of(R"({"name": "abc"})");
  EXPECT_EQ(p.output().file, "results/abc.h5");
  EXPECT_FALSE(p.fail_on_failed_runs());
  EXPECT_FALSE(p.output().trajectories.keeps(0, true));
  auto q = plan_of(R"({"grid": {"plant.load.mass": [0.1,0.2,0.3,0.4]}, "fail_on_failed_runs": true,
                       "output": {"file": "x.h5", "trajectories": {"runs": [3, 1], "every": 5}}})");
  EXPECT_TRUE(q.fail_on_failed_runs());
  EXPECT_EQ(q.output().file, "x.h5");
  EXPECT_EQ(q.output().trajectories.every, 5);
  EXPECT_TRUE(q.output().trajectories.keeps(1, false));
  EXPECT_TRUE(q.output().trajectories.keeps(3, false));
  EXPECT_FALSE(q.output().trajectories.keeps(2, true));
  auto f = plan_of(R"({"output": {"trajectories": {"runs": "first:2"}}, "replicates": 5})").output().trajectories;
  EXPECT_TRUE(f.keeps(1, false));
  EXPECT_FALSE(f.keeps(2, false));
  auto fl = plan_of(R"({"output": {"trajectories": {"runs": "failed"}}})").output().trajectories;
  EXPECT_TRUE(fl.keeps(0, true));
  EXPECT_FALSE(fl.keeps(0, false));
}

TEST(SpecSaltelli, MetadataRebuildsTheMatrices) {
  auto plan = plan_of(R"({"random": {"samples": 8, "method": "saltelli", "vary": {
      "plant.load.mass": {"uniform": [0.1, 0.3]}, "control.nngdac.k": {"uniform": [4, 12]}}}})");
  const std::size_t d = 2;
  ASSERT_EQ(plan.size(), 8u * (d + 2));
  for (std::size_t j = 0; j < 8; ++j) {
    const PlannedRun A = plan.run(j * (d + 2)), B = plan.run(j * (d + 2) + 1);
    EXPECT_EQ(*varied(A, "_saltelli.sample"), j);
    EXPECT_EQ(*varied(A, "_saltelli.block"), 0);
    EXPECT_EQ(*varied(B, "_saltelli.block"), 1);
    const auto paths = plan.varied_paths();  // control.nngdac.k, plant.load.mass (sorted)
    ASSERT_EQ(paths.size(), d);
    EXPECT_NE(*varied(A, paths[0]), *varied(B, paths[0]));
    for (std::size_t i = 1; i <= d; ++i) {
      const PlannedRun AB = plan.run(j * (d + 2) + 1 + i);
      EXPECT_EQ(*varied(AB, "_saltelli.block"), 1 + i);
      for (std::size_t k = 0; k < d; ++k)
        EXPECT_EQ(*varied(AB, paths[k]), *varied(k == i - 1 ? B : A, paths[k])) << j << " " << i << " " << k;
    }
  }
}

// ------------------------------------------------------------------ bad input

TEST(SpecBadInput, MalformedJsonNamesFileLineAndColumn) {
  const auto dir = temp_dir();
  write(dir / "bad.json", "{\n  \"grid\": {\"plant.load.mass\": [0.1, ]}\n}\n");
  const std::string e = error_of([&] { SweepPlan::from_file((dir / "bad.json").string()); });
  EXPECT_HAS(e, "bad.json:2:");
  EXPECT_HAS(e, "malformed JSON");
  write(dir / "dup.json", R"({"seed": 1, "seed": 2})");
  EXPECT_HAS(error_of([&] { SweepPlan::from_file((dir / "dup.json").string()); }), "duplicate key");
  EXPECT_HAS(error_of([&] { SweepPlan::from_file((dir / "missing.json").string()); }), "cannot read");
  write(dir / "s.json", R"({"base_file": "scenarios/nope.json"})");
  EXPECT_HAS(error_of([&] { SweepPlan::from_file((dir / "s.json").string()); }), "base_file");
  std::filesystem::remove_all(dir);
}

TEST(SpecBadInput, UnknownSpecKeyNamesNearest) {
  const auto e = spec_error(R"({"gird": {"plant.load.mass": [0.1]}})");
  EXPECT_HAS(e, "test.json");
  EXPECT_HAS(e, "`gird`");
  EXPECT_HAS(e, "did you mean `grid`");
  EXPECT_HAS(spec_error(R"({"random": {"sample": 3, "vary": {}}})"), "did you mean `samples`");
  EXPECT_HAS(spec_error(R"({"output": {"files": "x.h5"}})"), "did you mean `file`");
}

TEST(SpecBadInput, WrongTypes) {
  EXPECT_HAS(spec_error(R"({"name": 3})"), "`name`: expected a string");
  EXPECT_HAS(spec_error(R"({"grid": [1, 2]})"), "`grid`: expected an object");
  EXPECT_HAS(spec_error(R"({"grid": {"plant.load.mass": 0.1}})"), "expected a list of values");
  EXPECT_HAS(spec_error(R"({"grid": {"plant.load.mass": ["heavy"]}})"), "`grid.plant.load.mass.0`: expected a number");
  EXPECT_HAS(spec_error(R"({"grid": {"integration.stepper": ["euler"]}})"), "rk4");
  EXPECT_HAS(spec_error(R"({"seed": -1})"), "`seed`");
  EXPECT_HAS(spec_error(R"({"replicates": 0})"), "`replicates`");
  EXPECT_HAS(spec_error(R"({"base": []})"), "`base`: expected an object");
  EXPECT_HAS(spec_error(R"({"fail_on_failed_runs": "yes"})"), "fail_on_failed_runs");
  EXPECT_HAS(spec_error(R"({"output": {"trajectories": {"runs": "some"}}})"), "first:K");
  EXPECT_HAS(spec_error(R"({"output": {"trajectories": {"runs": [5]}}})"), "does not exist");
  EXPECT_HAS(spec_error(R"({"output": {"trajectories": {"every": 0}}})"), "every");
}

TEST(SpecBadInput, PathNamingNoScenarioKeyNamesNearest) {
  auto e = spec_error(R"({"grid": {"plant.load.mas": [0.1]}})");
  EXPECT_HAS(e, "`grid.plant.load.mas`");
  EXPECT_HAS(e, "names no scenario key");
  EXPECT_HAS(e, "did you mean `plant.load.mass`");
  EXPECT_HAS(spec_error(R"({"grid": {"load.cable_angle_deg": [30]}})"), "did you mean `plant.load.cable_angle_deg`");
  EXPECT_HAS(spec_error(R"({"random": {"samples": 3, "vary": {"control.nngdac.rh0": {"uniform": [0, 1]}}}})"),
             "control.nngdac.rho");
  EXPECT_HAS(spec_error(R"({"zip": {"reference.goal.3": [1]}})"), "names no scenario key");
  EXPECT_HAS(spec_error(R"({"grid": {"plant.load.cable_length.5": [1]}})"), "past the end");
  EXPECT_HAS(spec_error(R"({"grid": {"plant.air.wind": [[0,0,0]], "plant.air.wind.0": [1]}})"), "varied twice");
}

// ------------------------------------------------------------------ key table

namespace {

std::vector<std::string> tokens(const std::string& path) {
  std::vector<std::string> out;
  std::size_t from = 0;
  for (std::size_t k; !path.empty() && (k = path.find('.', from)) != std::string::npos; from = k + 1)
    out.push_back(path.substr(from, k - from));
  if (!path.empty()) out.push_back(path.substr(from));
  return out;
}

// The schema object that a spec path's object must satisfy, found the way a
// validator walks: `properties` by name (in one `oneOf` alternative when the
// object has none), `items` or `additionalProperties` for `*`, `$ref` followed.
const json& schema_at(const json& schema, const std::string& path) {
  const json* cur = &schema;
  auto deref = [&] {
    if (cur->contains("$ref")) cur = &schema.at(json::json_pointer(cur->at("$ref").get<std::string>().substr(1)));
  };
  for (const std::string& t : tokens(path)) {
    deref();
    if (t == "*") {
      cur = cur->contains("items") ? &cur->at("items") : &cur->at("additionalProperties");
      continue;
    }
    if (!cur->contains("properties"))
      for (const json& alt : cur->at("oneOf"))
        if (alt.contains("properties") && alt["properties"].contains(t)) cur = &alt;
    cur = &cur->at("properties").at(t);
  }
  deref();
  if (!cur->contains("properties") && cur->contains("oneOf"))  // a string or an object: the object
    for (const json& alt : cur->at("oneOf"))
      if (alt.contains("properties")) return alt;
  return *cur;
}

// A spec that reaches the object at each table block's path (`*` taken as the
// one index or key there) with everything before it valid.
const std::map<std::string, std::string>& block_fixtures() {
  static const std::string vary = R"("vary": {"control.nngdac.k": {"bounds": [2, 32]}})";
  static const std::string objective = R"("objective": {"metric": "failure_rate"})";
  static const std::map<std::string, std::string> f{
      {"", "{}"},
      {"random", R"({"random": {}})"},
      {"random.vary.*.normal", R"({"random": {"samples": 2, "vary": {"plant.load.mass": {"normal": {}}}}})"},
      {"random.vary.*.lognormal", R"({"random": {"samples": 2, "vary": {"plant.load.mass": {"lognormal": {}}}}})"},
      {"output", R"({"output": {}})"},
      {"output.trajectories", R"({"output": {"trajectories": {}}})"},
      {"expect.*", R"({"expect": [{}]})"},
      {"expect.*.where.*", R"({"expect": [{"metric": "failure_rate", "max": 1, "where": {"plant.load.mass": {}}}]})"},
      {"tune", R"({"tune": {}})"},
      {"tune.vary.*", R"({"tune": {"vary": {"control.nngdac.k": {}}}})"},
      {"tune.objective", R"({"tune": {)" + vary + R"(, "objective": {}}})"},
      {"tune.out_of_sample", R"({"tune": {)" + vary + ", " + objective + R"(, "out_of_sample": {}}})"},
      {"boundary", R"({"boundary": {}})"},
      {"boundary.fails",
       R"({"boundary": {"axis": "plant.load.mass", "range": [0.1, 0.5], "tolerance": 0.01, "fails": {}}})"}};
  return f;
}

// The object at a block's path in a spec (`*`: the one index or key there);
// `spelled` gets its path as messages spell it.
json& object_at(json& spec, const std::string& block, std::string* spelled = nullptr) {
  json* cur = &spec;
  std::string out;
  for (std::string t : tokens(block)) {
    if (t != "*") {
      cur = &cur->at(t);
    } else if (cur->is_array()) {
      t = "0";
      cur = &cur->at(0);
    } else {
      t = cur->begin().key();
      cur = &cur->begin().value();
    }
    out += (out.empty() ? "" : ".") + t;
  }
  if (spelled) *spelled = out;
  return *cur;
}

// The error (or "") of the fixture of `block` with `key: value` added to its object.
std::string error_with_key(const std::string& block, const std::string& key, const json& value) {
  json spec = json::parse(block_fixtures().at(block));
  object_at(spec, block)[key] = value;
  try {
    (void)SweepPlan::from_json(spec, "test.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// The parser's accepted keys and the schema's properties come from one table;
// this fails if either side stops following it.
TEST(SpecKeys, ParserAndEmittedSchemaAcceptTheSameKeysInEveryBlock) {
  const json schema = slung::sweep::sweep_spec_json_schema();
  ASSERT_EQ(slung::sweep::sweep_spec_blocks().size(), block_fixtures().size()) << "a table block without a fixture here";
  for (const slung::sweep::SpecBlock& b : slung::sweep::sweep_spec_blocks()) {
    SCOPED_TRACE("block `" + b.path + "`");
    ASSERT_TRUE(block_fixtures().count(b.path)) << "no fixture reaches this block";
    const json& s = schema_at(schema, b.path);
    EXPECT_EQ(s.at("additionalProperties"), false);
    std::set<std::string> in_schema, in_table;
    for (auto it = s.at("properties").begin(); it != s.at("properties").end(); ++it) in_schema.insert(it.key());
    for (const std::string& k : b.names()) EXPECT_TRUE(in_table.insert(k).second) << "listed twice: " << k;
    EXPECT_EQ(in_schema, in_table);
    std::string prefix;
    json fixture = json::parse(block_fixtures().at(b.path));
    object_at(fixture, b.path, &prefix);
    const std::string at = "`" + (prefix.empty() ? "" : prefix + ".");
    // The parser checks this block's keys: an unknown one is refused here ...
    EXPECT_HAS(error_with_key(b.path, "zz_unknown", 1), "test.json: " + at + "zz_unknown`: unknown key");
    for (const std::string& k : in_schema) {
      // ... every key of the emitted schema is one it knows (it suggests or lists it) ...
      const std::string e = error_with_key(b.path, k + "_", 1);
      EXPECT_HAS(e, at + k + "_`: unknown key; ");
      const bool suggested = e.find("did you mean `" + k + "`?") != std::string::npos;
      const bool listed = e.find("expected one of ") != std::string::npos && (e + ",").find(" " + k + ",") != std::string::npos;
      EXPECT_TRUE(suggested || listed) << e;
      // ... and accepts (whatever it then says of the value).
      EXPECT_EQ(error_with_key(b.path, k, nullptr).find("unknown key"), std::string::npos) << k;
    }
  }
}

TEST(SpecExpect, ParsedIntoTheCanonicalTextAndAbsentLeavesItAlone) {
  const std::string grid = R"("grid": {"plant.load.mass": [0.1, 0.2]})";
  auto plain = plan_of("{" + grid + "}");
  EXPECT_TRUE(plain.expectations().empty());
  EXPECT_FALSE(json::parse(plain.canonical_text()).contains("expect"));  // older specs keep their hash
  auto plan = plan_of("{" + grid + R"(, "expect": [
      {"metric": "failure_rate", "max": 0},
      {"metric": "tracking_settled_max", "statistic": "quantile", "q": 0.95, "max": 0.2, "runs": "ok",
       "where": {"plant.load.mass": {"max": 0.15}, "plant.air.wind.0": {"min": -1, "max": 1}}},
      {"metric": "uub.lambda_min_C", "statistic": "cvar", "alpha": 0.9, "min": -5, "name": "stability", "note": "why"},
      {"metric": "distance_min_12", "statistic": "min", "min": 0.3}]})");
  const auto& x = plan.expectations();
  ASSERT_EQ(x.size(), 4u);
  EXPECT_TRUE(x[0].is_failure_rate());
  EXPECT_EQ(x[0].name, "failure_rate");
  EXPECT_EQ(x[1].spec_path, "expect.1");
  EXPECT_EQ(x[1].statistic.kind, slung::stats::Statistic::Kind::quantile);
  EXPECT_EQ(x[1].statistic.param, 0.95);
  EXPECT_EQ(x[1].bound.max, 0.2);
  EXPECT_TRUE(x[1].ok_runs_only);
  ASSERT_EQ(x[1].where.size(), 2u);
  EXPECT_EQ(x[1].where[0].path, "plant.air.wind.0");  // sorted keys
  EXPECT_EQ(x[1].where[1].range.max, 0.15);
  EXPECT_EQ(x[1].name, "quantile(q=0.95) of tracking_settled_max (ok runs) where plant.air.wind.0 in [-1, 1], "
                       "plant.load.mass <= 0.15");
  EXPECT_EQ(x[2].name, "stability");
  EXPECT_EQ(x[2].note, "why");
  EXPECT_EQ(x[2].bound.min, -5.0);
  const json canon = json::parse(plan.canonical_text());
  EXPECT_EQ(canon["expect"].size(), 4u);
  EXPECT_EQ(SweepPlan::from_json(canon, "stored").expectations().size(), 4u);  // `slung check` reads it back
  EXPECT_NE(plan.hash(), plain.hash());
}

TEST(SpecExpect, BadExpectationsNameTheJsonPath) {
  auto expect = [](const std::string& entry) { return spec_error(R"({"expect": [)" + entry + "]}"); };
  auto e = expect(R"({"metric": "tracking_rmss", "statistic": "max", "max": 1})");
  EXPECT_HAS(e, "test.json: `expect.0.metric`: unknown metric `tracking_rmss`");
  EXPECT_HAS(e, "did you mean `tracking_rms`");
  EXPECT_HAS(expect(R"({"metric": "distance_min_13", "statistic": "max", "max": 1})"), "unknown metric");  // 2 UAVs
  EXPECT_HAS(expect(R"({"metric": "tracking_rms", "statistic": "quantile", "max": 1})"), "`expect.0.q`: missing");
  EXPECT_HAS(expect(R"({"metric": "tracking_rms", "statistic": "mean", "min": 1, "max": 0})"),
             "`expect.0.min`: min 1 is greater than max 0");
  e = expect(R"({"metric": "tracking_rms", "statistic": "mean", "max": 1, "where": {"plant.load.mas": {"max": 1}}})");
  EXPECT_HAS(e, "`expect.0.where.plant.load.mas`");
  EXPECT_HAS(e, "did you mean `plant.load.mass`");
  EXPECT_HAS(expect(R"({"metric": "tracking_rms", "statistic": "mean", "max": 1,
                       "where": {"integration.stepper": {"max": 1}}})"),
             "only a number");
  EXPECT_HAS(expect(R"({"metric": "tracking_rms", "statistic": "mean", "max": 1,
                       "where": {"plant.load.mass": {"below": 1}}})"),
             "`expect.0.where.plant.load.mass.below`: unknown key");
  EXPECT_HAS(expect(R"({"metric": "tracking_rms", "statistic": "mean", "max": 1,
                       "where": {"plant.load.mass": {"min": 2, "max": 1}}})"),
             "`expect.0.where.plant.load.mass.min`");
  EXPECT_HAS(expect(R"({"metric": "tracking_rms", "statistic": "mean", "max": 1,
                       "where": {"plant.load.cable_angle_deg": {"max": 40}}})"),
             "null in the base scenario and not varied");
  EXPECT_TRUE(plan_of(R"({"grid": {"plant.load.cable_angle_deg": [30, 45]}, "expect": [{"metric": "tracking_rms",
                "statistic": "mean", "max": 1, "where": {"plant.load.cable_angle_deg": {"max": 40}}}]})")
                  .expectations()
                  .size() == 1);
  EXPECT_HAS(expect(R"({"metric": "failure_rate", "statistic": "mean", "max": 0})"), "`expect.0.statistic`");
  EXPECT_HAS(expect(R"({"metric": "tracking_rms", "statistic": "mean", "max": 1, "runs": "good"})"), "`expect.0.runs`");
  EXPECT_HAS(expect(R"({"metric": "tracking_rms", "statistic": "mean", "max": 1, "maxx": 2})"),
             "`expect.0.maxx`: unknown key");
  EXPECT_HAS(expect(R"({"statistic": "mean", "max": 1})"), "`expect.0.metric`: missing");
  EXPECT_HAS(spec_error(R"({"expect": {"metric": "failure_rate"}})"), "`expect`: expected a list");
  for (const char* c : {"0", "1", "1.5", "-0.2", "\"high\""})
    EXPECT_HAS(expect(std::string(R"({"metric": "failure_rate", "max": 0.01, "confidence": )") + c + "}"),
               "test.json: `expect.0.confidence`");
  EXPECT_HAS(expect(R"({"metric": "failure_rate", "max": 0.01, "confidence": 1})"), "must be in (0, 1)");
  EXPECT_HAS(expect(R"({"metric": "tracking_rms", "statistic": "mean", "max": 1, "confidence": 0.95})"),
             "`expect.0.confidence`: only `failure_rate` takes a confidence");
  EXPECT_HAS(expect(R"({"metric": "failure_rate", "min": 0.1, "max": 0.5, "confidence": 0.95})"),
             "`expect.0.min`: a confidence bounds the upper confidence limit");
}

TEST(SpecExpect, AFailureRateWithConfidenceIsNamedByItsLimit) {
  const auto plan = plan_of(R"({"grid": {"plant.load.mass": [0.1]},
      "expect": [{"metric": "failure_rate", "max": 0.01, "confidence": 0.95}]})");
  ASSERT_EQ(plan.expectations().size(), 1u);
  EXPECT_EQ(plan.expectations()[0].confidence, 0.95);
  EXPECT_EQ(plan.expectations()[0].name, "failure_rate (upper 95% limit)");
  EXPECT_EQ(SweepPlan::from_json(json::parse(plan.canonical_text()), "stored").expectations()[0].confidence, 0.95);
}

TEST(SpecBadInput, EmptyGridAndUnequalZip) {
  EXPECT_HAS(spec_error(R"({"grid": {"plant.load.mass": []}})"), "empty list");
  const auto e = spec_error(R"({"zip": {"plant.load.mass": [0.1, 0.2], "control.nngdac.k": [6, 8, 10]}})");
  EXPECT_HAS(e, "equal lengths");
  EXPECT_HAS(spec_error(R"({"zip": {"plant.load.mass": []}})"), "empty");
}

TEST(SpecBadInput, DistributionBounds) {
  auto vary = [](const std::string& d) {
    return spec_error(R"({"random": {"samples": 3, "vary": {"plant.load.mass": )" + d + "}}}");
  };
  EXPECT_HAS(vary(R"({"uniform": [0.3, 0.3]})"), "`random.vary.plant.load.mass.uniform`: low must be < high");
  EXPECT_HAS(vary(R"({"normal": {"mean": 0.2, "std": -0.1}})"), "std`: must be > 0");
  EXPECT_HAS(vary(R"({"loguniform": [0, 1]})"), "positive");
  EXPECT_HAS(vary(R"({"lognormal": {"median": 0, "sigma": 1}})"), "positive");
  EXPECT_HAS(vary(R"({"choice": []})"), "must not be empty");
  EXPECT_HAS(vary(R"({"beta": [1, 2]})"), "unknown distribution");
  EXPECT_HAS(spec_error(R"({"random": {"samples": 3, "vary": {"integration.stepper": {"uniform": [0, 1]}}}})"),
             "only `choice`");
}

TEST(SpecBadInput, SamplesMustBePositive) {
  const std::string vary = R"("vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}})";
  EXPECT_HAS(spec_error(R"({"random": {"samples": 0, )" + vary + "}}"), "`random.samples`");
  EXPECT_HAS(spec_error(R"({"random": {"samples": -5, )" + vary + "}}"), "> 0");
  EXPECT_HAS(spec_error(R"({"random": {)" + vary + "}}"), "`random.samples`: missing");
  EXPECT_HAS(spec_error(R"({"random": {"samples": 2.5, )" + vary + "}}"), "whole number");
  EXPECT_HAS(spec_error(R"({"random": {"samples": 5}})"), "random.vary");
  EXPECT_HAS(spec_error(R"({"random": {"samples": 5, "method": "latin", )" + vary + "}}"), "unknown method");
}

TEST(SpecBadInput, InvalidSampleScenarioNamesRunAndValues) {
  auto e = spec_error(R"({"grid": {"plant.load.mass": [0.1, -0.1]}})", true);
  EXPECT_HAS(e, "test.json: run 1 (plant.load.mass = -0.1): `plant.load.mass`: must be > 0");
  // A distribution that reaches invalid values: the first bad run is named.
  e = spec_error(R"({"random": {"samples": 50, "vary": {"plant.load.mass": {"normal": {"mean": 0.05, "std": 0.1}}}}})", true);
  EXPECT_HAS(e, "run ");
  EXPECT_HAS(e, "`plant.load.mass`");
  // The invalid base is reported before any run.
  EXPECT_HAS(spec_error(R"({"base": {"plant": {"load": {"mass": 0}}}})"), "base scenario");
  EXPECT_HAS(spec_error(R"({"base": {"plant": {"lod": {}}}})"), "did you mean");
}

TEST(SpecBadInput, TooManyRunsNeedForce) {
  json spec;
  std::vector<double> m, k;
  for (int i = 0; i < 1001; ++i) m.push_back(0.1 + 1e-4 * i);
  for (int i = 0; i < 1000; ++i) k.push_back(4 + 0.01 * i);
  spec["grid"] = {{"plant.load.mass", m}, {"control.nngdac.k", k}};
  auto plan = SweepPlan::from_json(spec, "big.json");
  EXPECT_EQ(plan.size(), 1001000u);
  const auto e = error_of([&] { plan.validate_all(false); });
  EXPECT_HAS(e, "1001000 runs");
  EXPECT_HAS(e, "--force");
  // A million exactly is allowed (only checked by count here: no expansion).
  EXPECT_HAS(spec_error(R"({"replicates": 1000001})", true), "--force");
}

TEST(SpecShipped, EveryShippedSpecValidates) {
  const std::filesystem::path dir = std::filesystem::path(SLUNG_SOURCE_DIR) / "sweeps";
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".json" || entry.path().filename() == "schema.json") continue;
    SCOPED_TRACE(entry.path().string());
    const SweepPlan plan = SweepPlan::from_file(entry.path().string());
    EXPECT_NO_THROW(plan.validate_all(false));
    EXPECT_EQ(plan.output().file, "results/" + plan.name() + ".h5");
    EXPECT_EQ(plan.name(), entry.path().stem().string());
    EXPECT_GE(plan.size(), 2u);
    ++n;
  }
  EXPECT_GE(n, 8);
  const SweepPlan sens = SweepPlan::from_file((dir / "sensitivity.json").string());
  EXPECT_EQ(sens.design_method(), "saltelli");
  EXPECT_EQ(sens.size(), 256u * (5 + 2));
  for (const char* f : {"paper.json", "paper_obstacle.json"})
    EXPECT_NO_THROW(slung::load_scenario_file((dir / "scenarios" / f).string())) << f;
  EXPECT_EQ(slung::load_scenario_file((dir / "scenarios" / "paper_obstacle.json").string()).obstacles.size(), 1u);
}

// ------------------------------------------------------------ hostile specs

TEST(SpecBadInput, ListIndexPastTheEndNamesTheListAndItsLength) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = spec_error(R"({"grid": {"obstacles.10000000.radius": [0.1]}})");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));  // nothing built up to the index
  EXPECT_HAS(e, "test.json: `grid.obstacles.10000000.radius`: index 10000000 is past the end of `obstacles` "
                "(0 entries in the base scenario); a new entry takes the next index, 0");
  EXPECT_HAS(spec_error(R"({"base": {"obstacles": [{"radius": 1}]},
                           "random": {"samples": 2, "vary": {"obstacles.2.radius": {"uniform": [0, 1]}}}})"),
             "`random.vary.obstacles.2.radius`: index 2 is past the end of `obstacles` (1 entries");
  EXPECT_HAS(spec_error(R"({"grid": {"obstacles.0.radius": [1], "obstacles.2.radius": [2]}})"),
             "(0 entries in the base scenario, 1 added by other paths); a new entry takes the next index, 1");
  EXPECT_HAS(spec_error(R"({"grid": {"plant.load.cable_length.2": [1]}})"), "past the end");
}

TEST(SpecValues, NewObstaclesTakeTheNextIndices) {
  auto plan = plan_of(R"({"grid": {"obstacles.0.radius": [0.1]}, "zip": {"obstacles.1.radius": [0.2]}})");
  const slung::Scenario s = plan.scenario(0);
  ASSERT_EQ(s.obstacles.size(), 2u);
  EXPECT_EQ(s.obstacles[0].radius, 0.1);
  EXPECT_EQ(s.obstacles[1].radius, 0.2);
}

TEST(SpecBadInput, AnIndexHasOneSpelling) {
  EXPECT_HAS(spec_error(R"({"grid": {"obstacles.0.radius": [0.1], "obstacles.00.radius": [0.2]}})"),
             "`grid.obstacles.00.radius`: index `00` has a leading zero");
  EXPECT_HAS(spec_error(R"({"grid": {"obstacles.01.radius": [0.1]}})"), "leading zero");
}

TEST(SpecBadInput, NulInFileNamesIsAnError) {
  const std::string nul("x.h5\0junk", 9);
  EXPECT_HAS(error_of([&] { SweepPlan::from_json(json{{"output", {{"file", nul}}}}, "t.json"); }),
             "t.json: `output.file`: a file name must not contain NUL");
  EXPECT_HAS(error_of([&] { SweepPlan::from_json(json{{"base_file", nul}}, "t.json"); }),
             "t.json: `base_file`: a file name must not contain NUL");
  EXPECT_HAS(error_of([&] { SweepPlan::from_json(json{{"name", nul}}, "t.json"); }), "`name`: must not contain NUL");
  const auto dir = temp_dir();
  write(dir / "nul.json", R"({"base_file": "paper.json\u0000junk"})");
  EXPECT_HAS(error_of([&] { SweepPlan::from_file((dir / "nul.json").string()); }),
             "nul.json: `base_file`: a string must not contain NUL");
  std::filesystem::remove_all(dir);
}

TEST(SpecBadInput, BaseFileMustBeARegularFile) {
  EXPECT_HAS(spec_error(R"({"base_file": "/dev/zero"})"),
             "test.json: `base_file`: /dev/zero: cannot read the base scenario: not a regular file");
  EXPECT_HAS(spec_error(R"({"base_file": "/tmp"})"), "/tmp: cannot read the base scenario: it is a directory");
}

TEST(SpecBadInput, DeepNestingInAValueIsAnError) {
  const auto dir = temp_dir();
  write(dir / "deep.json", "{\"grid\": {\"plant.load.mass\": " + std::string(100000, '[') + std::string(100000, ']') +
                               "}}");
  EXPECT_HAS(error_of([&] { SweepPlan::from_file((dir / "deep.json").string()); }),
             "deep.json: `grid.plant.load.mass.0.0.0");
  std::string base = "{\"base\": ";
  for (int i = 0; i < 60000; ++i) base += "{\"a\": ";
  base += "1" + std::string(60000, '}') + "}";
  write(dir / "deep_base.json", base);
  EXPECT_HAS(error_of([&] { SweepPlan::from_file((dir / "deep_base.json").string()); }),
             "nested deeper than 64 levels, the limit");
  std::filesystem::remove_all(dir);
}

TEST(SpecBadInput, LhsTableIsBoundedBeforeItIsBuilt) {
  EXPECT_HAS(spec_error(R"({"random": {"samples": 4000000000, "method": "lhs",
                                       "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}}}})"),
             "lhs needs a table of samples x dimensions = 4000000000 x 1 entries, more than the limit of 2^24");
}

TEST(SpecBadInput, EchoedValuesAreShortened) {
  const std::string e = spec_error(R"({"grid": {")" + std::string(1 << 20, 'x') + R"(": [1]}})");
  EXPECT_HAS(e, "names no scenario key");
  EXPECT_LT(e.size(), 400u);
}


TEST(SpecMorris, RowsBookkeepingAndCanonicalSpec) {
  auto plan = plan_of(R"({"random": {"method": "morris", "trajectories": 3, "levels": 4, "seed": 2, "vary": {
      "plant.load.mass": {"uniform": [0.1, 0.3]}, "control.nngdac.k": {"uniform": [4, 12]},
      "control.nngdac.rho": {"uniform": [0.5, 2]}}}})");
  const std::size_t k = 3;
  ASSERT_EQ(plan.size(), 3u * (k + 1));
  EXPECT_EQ(plan.design_method(), "morris");
  const auto paths = plan.varied_paths();
  for (std::size_t row = 1; row < plan.size(); ++row) {
    const PlannedRun r = plan.run(row), q = plan.run(row - 1);
    EXPECT_EQ(*varied(r, "_morris.trajectory"), row / (k + 1));
    EXPECT_EQ(*varied(r, "_morris.step"), row % (k + 1));
    if (row % (k + 1) == 0) continue;
    const auto f = varied(r, "_morris.factor")->get<int>();
    ASSERT_GE(f, 0);
    // factors in random.vary's (sorted) order: exactly that path changed
    for (std::size_t i = 0; i < k; ++i)
      EXPECT_EQ(*varied(r, paths[i]) != *varied(q, paths[i]), int(i) == f) << row << " " << paths[i];
  }
  // the stored spec re-reads to the same design
  auto again = SweepPlan::from_json(json::parse(plan.canonical_text()), "canonical");
  EXPECT_EQ(again.hash(), plan.hash());
  EXPECT_EQ(again.run(7).varied, plan.run(7).varied);
}

TEST(SpecMorris, GroupsAreFactors) {
  auto plan = plan_of(R"({"random": {"method": "morris", "trajectories": 2, "vary": {
      "plant.load.mass": {"uniform": [0.1, 0.3]}, "control.nngdac.k": {"uniform": [4, 12]},
      "control.nngdac.rho": {"uniform": [0.5, 2]}},
      "groups": {"gains": ["control.nngdac.k", "control.nngdac.rho"]}}})");
  ASSERT_EQ(plan.size(), 2u * 3);  // k = 2: the group and the mass
  for (std::size_t row = 0; row < plan.size(); ++row) {
    const PlannedRun r = plan.run(row);
    if (row % 3 == 0) continue;
    const PlannedRun q = plan.run(row - 1);
    const bool k_moved = *varied(r, "control.nngdac.k") != *varied(q, "control.nngdac.k");
    EXPECT_EQ(k_moved, *varied(r, "control.nngdac.rho") != *varied(q, "control.nngdac.rho"));
    EXPECT_NE(k_moved, *varied(r, "plant.load.mass") != *varied(q, "plant.load.mass"));
  }
}

TEST(SpecMorris, BadInputNamesPathAndLimit) {
  const std::string vary = R"("vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}, "control.nngdac.k": {"uniform": [4, 12]}})";
  auto err = [&](const std::string& extra) { return spec_error(R"({"random": {"method": "morris", )" + extra + vary + "}}"); };
  EXPECT_HAS(err(R"("levels": 5, )"), "random.levels");
  EXPECT_HAS(err(R"("levels": 5, )"), "even");
  EXPECT_HAS(err(R"("levels": 2000, )"), "at most 1000");
  EXPECT_HAS(err(R"("trajectories": 0, )"), "random.trajectories");
  EXPECT_HAS(err(R"("trajectories": 1000000000000, )"), "random.trajectories");  // 3e12 rows > 2^40
  EXPECT_HAS(err(R"("trajectories": 1000000000000, )"), "more than");
  EXPECT_HAS(err(R"("samples": 4, )"), "random.samples");
  EXPECT_HAS(err(R"("groups": {"g": ["plant.bogus"]}, )"), "random.groups.g.0");
  EXPECT_HAS(err(R"("groups": {"g": ["plant.load.mass"], "h": ["plant.load.mass"]}, )"), "already in group");
  EXPECT_HAS(err(R"("groups": {"g": []}, )"), "random.groups.g");
  EXPECT_HAS(spec_error(R"({"random": {"method": "morris", "vary": {"plant.load.mass": {"normal": {"mean": 0.2, "std": 0.01}}}}})"),
             "random.vary.plant.load.mass");
  EXPECT_HAS(spec_error(R"({"random": {"samples": 4, "levels": 4, )" + vary + "}}"), "only with");
  // a truncated normal is bounded: accepted
  EXPECT_EQ(plan_of(R"({"random": {"method": "morris", "trajectories": 2, "vary": {"plant.load.mass":
      {"normal": {"mean": 0.2, "std": 0.01, "truncate": [0.15, 0.25]}}}}})").size(), 4u);
}
