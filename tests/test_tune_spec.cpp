// The `tune` block of a sweep spec (include/slung/tune/spec.hpp): parsed by
// the tune layer through the sweep spec's extension point.
#include <slung/sweep/spec.hpp>
#include <slung/tune/spec.hpp>

#include <gtest/gtest.h>

#include <string>

using nlohmann::json;
using slung::InputError;
using slung::sweep::PlannedRun;
using slung::sweep::SweepPlan;

namespace {

SweepPlan plan_of(const std::string& text) { return SweepPlan::from_json(json::parse(text), "test.json"); }

std::string spec_error(const std::string& text) {
  try {
    (void)plan_of(text);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for " << text;
  return "";
}

#define EXPECT_HAS(text, part) EXPECT_NE(std::string(text).find(part), std::string::npos) << (text)

}  // namespace

TEST(SpecTune, ParsedWithDefaultsAndRunWithSetsTheDecisionValues) {
  auto plan = plan_of(R"({"random": {"samples": 3, "seed": 4, "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}}},
    "tune": {"vary": {"control.nngdac.k": {"bounds": [2, 32], "scale": "log"},
                      "control.rbf.neurons": {"bounds": [4, 40], "start": 10}},
             "objective": {"metric": "tracking_settled_max", "statistic": "quantile", "q": 0.9},
             "constraints": [{"metric": "failure_rate", "max": 0}, {"metric": "uub.conditions_hold", "statistic": "min", "min": 1}],
             "max_evaluations": 20, "out_of_sample": {"samples": 12, "seed": 9}}})");
  const slung::tune::TuneSpec* t = slung::tune::tune_spec(plan);
  ASSERT_NE(t, nullptr);
  ASSERT_EQ(t->vary.size(), 2u);
  EXPECT_EQ(t->vary[0].path, "control.nngdac.k");  // sorted keys
  EXPECT_TRUE(t->vary[0].log_scale);
  EXPECT_FALSE(t->vary[0].integer);
  EXPECT_EQ(t->vary[0].start, 8.0);  // the base scenario's value
  EXPECT_TRUE(t->vary[1].integer);   // an integer scenario key
  EXPECT_EQ(t->vary[1].start, 10.0);
  EXPECT_EQ(t->objective.name, "quantile(q=0.9) of tracking_settled_max");
  EXPECT_FALSE(t->objective.maximize);
  ASSERT_EQ(t->constraints.size(), 2u);
  EXPECT_EQ(t->constraints[1].spec_path, "tune.constraints.1");
  EXPECT_EQ(t->constraints[1].bound.min, 1.0);
  EXPECT_EQ(t->algorithm, "cobyla");
  EXPECT_EQ(t->settings.max_evaluations, 20u);
  EXPECT_EQ(t->settings.seed, 1u);
  const PlannedRun r = slung::tune::run_with(plan, 2, {5.5, 17});
  EXPECT_EQ(r.scenario["control"]["nngdac"]["k"], 5.5);
  EXPECT_EQ(r.scenario["control"]["rbf"]["neurons"], 17);
  EXPECT_TRUE(r.scenario["control"]["rbf"]["neurons"].is_number_integer());
  EXPECT_EQ(r.seed, plan.run(2).seed);  // every candidate: the same inner runs
  EXPECT_EQ(r.scenario["plant"]["load"]["mass"], plan.run(2).scenario["plant"]["load"]["mass"]);
  const auto oos = SweepPlan::from_json(slung::tune::out_of_sample_spec(plan), "oos");
  EXPECT_EQ(oos.size(), 12u);
  EXPECT_EQ(oos.seed(), 9u);
  ASSERT_NE(slung::tune::tune_spec(oos), nullptr);
  EXPECT_EQ(slung::tune::tune_spec(oos)->out_of_sample_samples, 0u);
  EXPECT_NE(oos.run(0).scenario["plant"]["load"]["mass"], plan.run(0).scenario["plant"]["load"]["mass"]);
  EXPECT_TRUE(json::parse(plan.canonical_text()).contains("tune"));
  EXPECT_EQ(slung::tune::tune_algorithm_names().size(), 5u);
}

TEST(SpecTune, BadTuneBlocksNameTheJsonPath) {
  const std::string design = R"("random": {"samples": 3, "vary": {"plant.load.mass": {"uniform": [0.1, 0.3]}}})";
  const std::string objective = R"("objective": {"metric": "tracking_rms", "statistic": "mean"})";
  auto tune = [&](const std::string& body) { return spec_error("{" + design + R"(, "tune": {)" + body + "}}"); };
  const std::string k = R"("vary": {"control.nngdac.k": {"bounds": [2, 32]}})";
  EXPECT_HAS(tune(R"("vary": {"control.nngdac.k": {"bounds": [32, 2]}}, )" + objective),
             "test.json: `tune.vary.control.nngdac.k.bounds`: low must be below high, got [32,2] (reversed?)");
  EXPECT_HAS(tune(k + R"(, "objective": {"metric": "tracking_rmss", "statistic": "mean"})"),
             "`tune.objective.metric`: unknown metric `tracking_rmss`");
  EXPECT_HAS(tune(R"("vary": {"plant.load.mass": {"bounds": [0.1, 0.3]}}, )" + objective),
             "`tune.vary.plant.load.mass`: `plant.load.mass` is also varied by the inner design");
  EXPECT_HAS(tune(k + R"(, "objective": {"metric": "tracking_rms", "statistic": "quantile"})"),
             "`tune.objective.q`: missing");
  EXPECT_HAS(tune(k + ", " + objective + R"(, "constraints": [{"metric": "tension_max", "statistic": "cvar", "max": 3}])"),
             "`tune.constraints.0.alpha`: missing");
  EXPECT_HAS(tune(k + ", " + objective + R"(, "constraints": [{"metric": "tension_mx", "statistic": "max", "max": 3}])"),
             "`tune.constraints.0.metric`: unknown metric");
  EXPECT_HAS(tune(k + ", " + objective + R"(, "constraints": [{"metric": "tension_max", "statistic": "max",
      "max": 3, "where": {"plant.load.mass": {"max": 1}}}])"), "`tune.constraints.0.where`");
  EXPECT_HAS(tune(R"("vary": {"control.nngdac.k": {"bounds": [0, 32], "scale": "log"}}, )" + objective),
             "`tune.vary.control.nngdac.k.bounds`: a log scale needs low > 0");
  EXPECT_HAS(tune(R"("vary": {"control.nngdac.k": {"bounds": [10, 32]}}, )" + objective),
             "`tune.vary.control.nngdac.k.bounds`: the start 8.0 (the base scenario's value) is outside the bounds");
  EXPECT_HAS(tune(R"("vary": {"control.nngdac.k": {"bounds": [-4, 32]}}, )" + objective),
             "`tune.vary.control.nngdac.k.bounds`: the scenario with control.nngdac.k = -4.0 is invalid");
  EXPECT_HAS(tune(R"("vary": {"control.rbf.neurons": {"bounds": [4.5, 40]}}, )" + objective),
             "whole numbers");
  EXPECT_HAS(tune(R"("vary": {"integration.stepper": {"bounds": [1, 2]}}, )" + objective), "a decision variable is a number");
  EXPECT_HAS(tune(R"("vary": {"control.nngdac.kk": {"bounds": [1, 2]}}, )" + objective), "did you mean");
  EXPECT_HAS(tune(k + ", " + objective + R"(, "algorithm": "cobyl")"), "`tune.algorithm`: expected one of");
  EXPECT_HAS(tune(k + ", " + objective + R"(, "algorithm": "bobyqa")"), "bobyqa needs at least 2");
  EXPECT_HAS(tune(k + ", " + objective + R"(, "max_evaluations": 0)"), "`tune.max_evaluations`: must be ≥ 1");
  EXPECT_HAS(tune(k + ", " + objective + R"(, "out_of_sample": {"samples": 10, "seed": 0})"),
             "`tune.out_of_sample.seed`: is the spec's seed");
  EXPECT_HAS(tune(k + ", " + objective + R"(, "sense": "min")"), "`tune.sense`: unknown key");
  EXPECT_HAS(tune(k), "`tune.objective`: missing");
  EXPECT_HAS(spec_error(R"({"grid": {"plant.load.mass": [0.1]}, "tune": {)" + k + ", " + objective +
                        R"(, "out_of_sample": {"samples": 10, "seed": 3}}})"),
             "`tune.out_of_sample`: needs a `random` design");
}

// The schema (sweep/spec_schema.cpp) lists the algorithms by name; they are the parser's.
TEST(SpecTune, SchemaNamesTheAlgorithmsTheParserTakes) {
  const json schema = slung::sweep::sweep_spec_json_schema();
  const json names = schema.at("$defs").at("tune").at("properties").at("algorithm").at("enum");
  EXPECT_EQ(names, json(slung::tune::tune_algorithm_names()));
}

