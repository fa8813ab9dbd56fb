// The `tune` block of a sweep spec (include/slung/tune/spec.hpp): parsed here,
// on what the sweep layer parsed of the rest (sweep::SpecContext).
#include <slung/tune/spec.hpp>
#include <slung/tune/source.hpp>

#include <slung/json_input.hpp>
#include <slung/number_text.hpp>
#include <slung/scenario_schema.hpp>
#include <slung/sweep/spec_keys.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace slung::tune {

const std::vector<std::string>& tune_algorithm_names() {
  static const std::vector<std::string> names{"cobyla", "bobyqa", "sbplx", "isres", "crs2"};
  return names;
}

std::optional<TuneLimit> nlopt_limit_broken(const std::string& algorithm, std::size_t n_variables,
                                            const TuneSettings& s) {
  if (algorithm == "bobyqa" && n_variables < 2)
    return TuneLimit{"algorithm", "bobyqa needs at least 2 decision variables; use cobyla or sbplx for one"};
  // NLopt's BOBYQA: "insufficient space between the bounds" when a range is below twice the first step.
  if (algorithm == "bobyqa" && s.initial_step > 0.5)
    return TuneLimit{"initial_step", "bobyqa takes a first step of at most 0.5 (half of each variable's range, "
                                     "so a step each way fits inside the bounds; NLopt refuses more), got " +
                                         format_number(s.initial_step)};
  // NLopt's CRS2 starts from a simplex of the population: at least n + 1 points.
  if (algorithm == "crs2" && s.population > 0 && s.population < n_variables + 1)
    return TuneLimit{"population", "crs2 needs a population of at least the number of decision variables + 1 = " +
                                       std::to_string(n_variables + 1) + " (NLopt refuses fewer), got " +
                                       std::to_string(s.population)};
  return std::nullopt;
}

namespace {

std::string quote(const std::string& s) { return "`" + shorten(s) + "`"; }
std::string json_short(const nlohmann::json& v) { return shorten(v.dump(), 60); }


// The value at a dotted path of a resolved scenario (array elements by index), or nullptr.
const nlohmann::json* at(const nlohmann::json& j, const std::string& dotted) {
  std::string pointer = "/" + dotted;
  std::replace(pointer.begin(), pointer.end(), '.', '/');
  try {
    const nlohmann::json::json_pointer ptr(pointer);
    return j.contains(ptr) ? &j.at(ptr) : nullptr;
  } catch (const nlohmann::json::exception&) {
    return nullptr;
  }
}

std::shared_ptr<const sweep::SpecExtension> parse_tune(const nlohmann::json& t, const sweep::SpecContext& plan) {
  const std::string& source = plan.source();
  if (!t.is_object()) plan.fail("tune", std::string("expected an object {vary, objective, ...}, got ") + t.type_name());
  plan.check_keys(t, "tune", "tune");
  auto parsed = std::make_shared<TuneSpec>();
  TuneSpec& ts = *parsed;
  const auto number = [&](const nlohmann::json& obj, const char* key, const std::string& path) {
    return stats::number_at(obj, key, path, source);
  };
  if (!t.contains("vary")) plan.fail("tune.vary", "missing: {scenario path: {bounds: [low, high]}}");
  const auto& v = t["vary"];
  if (!v.is_object() || v.empty()) plan.fail("tune.vary", "expected a non-empty object {scenario path: {bounds: [low, high]}}");
  for (auto it = v.begin(); it != v.end(); ++it) {
    const std::string sp = "tune.vary." + it.key();
    const sweep::ScenarioKey p = plan.key(it.key(), sp);
    if (it.key() == "n_uav")
      plan.fail(sp, "n_uav cannot be a decision variable (the metric columns depend on it); tune one team size per spec");
    if (const std::string u = plan.varied_overlapping(it.key()); !u.empty())
      plan.fail(sp, quote(it.key()) + " is also varied by the inner design (as " + quote(u) +
                   "): a decision variable takes one value for all of a candidate's runs");
    const ParamInfo& info = *p.info;
    if (info.type != ParamType::number && info.type != ParamType::integer)
      plan.fail(sp, quote(it.key()) + " is " + info.type_text() + ": a decision variable is a number");
    const auto& d = it.value();
    if (!d.is_object()) plan.fail(sp, "expected an object {bounds, scale, integer, start}, got " + json_short(d));
    plan.check_keys(d, sp, "tune.vary.*");
    TuneVariable tv;
    tv.path = it.key();
    if (!d.contains("bounds")) plan.fail(sp + ".bounds", "missing: [low, high]");
    const auto& b = d["bounds"];
    if (!b.is_array() || b.size() != 2 || !b[0].is_number() || !b[1].is_number() ||
        !std::isfinite(b[0].get<double>()) || !std::isfinite(b[1].get<double>()))
      plan.fail(sp + ".bounds", "expected [low, high], two finite numbers, got " + json_short(b));
    tv.lower = b[0].get<double>();
    tv.upper = b[1].get<double>();
    if (!(tv.lower < tv.upper))
      plan.fail(sp + ".bounds", "low must be below high, got " + json_short(b) + (tv.lower > tv.upper ? " (reversed?)" : ""));
    if (d.contains("scale")) {
      if (d["scale"] != "linear" && d["scale"] != "log")
        plan.fail(sp + ".scale", "expected \"linear\" or \"log\", got " + json_short(d["scale"]));
      tv.log_scale = d["scale"] == "log";
      if (tv.log_scale && !(tv.lower > 0)) plan.fail(sp + ".bounds", "a log scale needs low > 0, got " + json_short(b));
    }
    tv.integer = info.type == ParamType::integer;
    if (d.contains("integer")) {
      if (!d["integer"].is_boolean()) plan.fail(sp + ".integer", "expected true or false, got " + json_short(d["integer"]));
      if (tv.integer && !d["integer"].get<bool>())
        plan.fail(sp + ".integer", quote(it.key()) + " is an integer scenario key: it cannot take fractions");
      tv.integer = d["integer"].get<bool>();
    }
    if (tv.integer && (std::floor(tv.lower) != tv.lower || std::floor(tv.upper) != tv.upper))
      plan.fail(sp + ".bounds", "an integer variable's bounds are whole numbers, got " + json_short(b));
    if (d.contains("start")) {
      tv.start = number(d, "start", sp);
    } else {
      const nlohmann::json* base_value = at(plan.resolved_base(), it.key());
      if (!base_value || !base_value->is_number())
        plan.fail(sp, "the base scenario has no number at " + quote(it.key()) + "; give `start`");
      tv.start = base_value->get<double>();
    }
    if (!(tv.start >= tv.lower && tv.start <= tv.upper))
      plan.fail(sp + (d.contains("start") ? ".start" : ".bounds"),
           "the start " + json_short(tv.start) + (d.contains("start") ? "" : " (the base scenario's value)") +
               " is outside the bounds " + json_short(b) + (d.contains("start") ? "" : "; give `start` or widen them"));
    if (tv.integer && std::floor(tv.start) != tv.start) plan.fail(sp + ".start", "an integer variable starts at a whole number");
    // Both ends must make valid scenarios, so no candidate is refused at run time.
    for (const double end : {tv.lower, tv.upper}) {
      nlohmann::json trial = plan.base();
      plan.set(trial, p, tv.integer ? nlohmann::json(static_cast<std::int64_t>(end)) : nlohmann::json(end));
      try {
        (void)scenario_from_json(trial);
      } catch (const InputError& e) {
        plan.fail(sp + ".bounds", "the scenario with " + it.key() + " = " + json_short(end) + " is invalid: " + e.what());
      }
    }
    ts.vary.push_back(tv);
    ts.keys.push_back(p);
  }

  if (!t.contains("objective")) plan.fail("tune.objective", "missing: {metric, statistic, sense}");
  const auto& o = t["objective"];
  if (!o.is_object()) plan.fail("tune.objective", "expected an object {metric, statistic, sense}, got " + json_short(o));
  plan.check_keys(o, "tune.objective", "tune.objective");
  TuneObjective& obj = ts.objective;
  obj.metric = plan.metric(o, "tune.objective");
  obj.statistic = plan.statistic(o, "tune.objective", obj.is_failure_rate());
  if (o.contains("sense")) {
    if (o["sense"] != "minimize" && o["sense"] != "maximize")
      plan.fail("tune.objective.sense", "expected \"minimize\" (default) or \"maximize\", got " + json_short(o["sense"]));
    obj.maximize = o["sense"] == "maximize";
  }
  if (o.contains("runs")) {
    if (o["runs"] != "all" && o["runs"] != "ok")
      plan.fail("tune.objective.runs", "expected \"all\" (default) or \"ok\", got " + json_short(o["runs"]));
    obj.ok_runs_only = o["runs"] == "ok";
  }
  obj.name = sweep::SpecContext::label(obj.metric, obj.statistic, obj.is_failure_rate(), obj.ok_runs_only);

  if (t.contains("constraints")) {
    const auto& c = t["constraints"];
    if (!c.is_array()) plan.fail("tune.constraints", std::string("expected a list of constraints, got ") + c.type_name());
    for (std::size_t k = 0; k < c.size(); ++k) {
      const std::string sp = "tune.constraints." + std::to_string(k);
      if (c[k].is_object() && c[k].contains("where"))
        plan.fail(sp + ".where", "a constraint bounds a statistic over all of a candidate's inner runs: no `where`");
      ts.constraints.push_back(plan.expectation(c[k], sp));
    }
  }

  if (t.contains("algorithm")) {
    const auto& names = tune_algorithm_names();
    const auto& a = t["algorithm"];
    if (!a.is_string() || std::find(names.begin(), names.end(), a.get<std::string>()) == names.end()) {
      const std::string near = a.is_string() ? nearest_key(a.get<std::string>(), names) : "";
      plan.fail("tune.algorithm", "expected one of cobyla, bobyqa, sbplx, isres, crs2, got " + json_short(a) +
                                 (near.empty() ? std::string() : "; did you mean " + quote(near) + "?"));
    }
    ts.algorithm = a.get<std::string>();
  }
  if (t.contains("max_evaluations")) {
    ts.settings.max_evaluations = plan.whole_number(t["max_evaluations"], "tune.max_evaluations", 1, 1000000);
  }
  if (t.contains("max_seconds")) {
    ts.settings.max_seconds = number(t, "max_seconds", "tune");
    if (!(ts.settings.max_seconds > 0)) plan.fail("tune.max_seconds", "must be > 0, got " + t["max_seconds"].dump());
  }
  if (t.contains("seed")) ts.settings.seed = plan.whole_number(t["seed"], "tune.seed", 0);
  const auto positive = [&](const char* key, double& out, bool zero_ok) {
    if (!t.contains(key)) return;
    out = number(t, key, "tune");
    if (zero_ok ? out < 0 : !(out > 0))
      plan.fail("tune." + std::string(key), std::string("must be ") + (zero_ok ? "≥ 0" : "> 0") + ", got " + t[key].dump());
  };
  positive("xtol", ts.settings.xtol, false);
  positive("initial_step", ts.settings.initial_step, false);
  positive("penalty", ts.settings.penalty, true);
  if (ts.settings.initial_step > 1) plan.fail("tune.initial_step", "a step in unit coordinates is at most 1, got " + t["initial_step"].dump());
  if (t.contains("refine")) {
    if (!t["refine"].is_boolean()) plan.fail("tune.refine", "expected true or false");
    ts.settings.refine = t["refine"].get<bool>();
  }
  if (t.contains("global_share")) {
    ts.settings.global_share = number(t, "global_share", "tune");
    if (!(ts.settings.global_share > 0 && ts.settings.global_share <= 1))
      plan.fail("tune.global_share", "must be in (0, 1], got " + t["global_share"].dump());
  }
  // NLopt keeps population × variables doubles; far above its default (20 (n + 1)) nothing is gained.
  if (t.contains("population"))
    ts.settings.population = plan.whole_number(t["population"], "tune.population", 1, 100000);
  if (const std::optional<TuneLimit> l = nlopt_limit_broken(ts.algorithm, ts.vary.size(), ts.settings))
    plan.fail("tune." + l->key, l->message);
  if (t.contains("out_of_sample")) {
    const auto& s = t["out_of_sample"];
    if (!s.is_object()) plan.fail("tune.out_of_sample", "expected an object {samples, seed}, got " + json_short(s));
    plan.check_keys(s, "tune.out_of_sample", "tune.out_of_sample");
    if (plan.design_samples() == 0) plan.fail("tune.out_of_sample", "needs a `random` design to draw fresh inner runs from");
    if (!s.contains("samples")) plan.fail("tune.out_of_sample.samples", "missing: how many fresh design rows");
    if (!s.contains("seed")) plan.fail("tune.out_of_sample.seed", "missing: the fresh sample's seed (not the spec's)");
    ts.out_of_sample_samples = plan.whole_number(s["samples"], "tune.out_of_sample.samples", 1, 1000000);
    // The check runs the whole design with the fresh sample: grid, zip and replicates multiply it.
    const double check_runs = double(plan.size()) / double(plan.design_samples()) * double(ts.out_of_sample_samples);
    if (check_runs > double(sweep::kMaxRunsWithoutForce))
      plan.fail("tune.out_of_sample.samples", "the check would run " + json_short(nlohmann::json(check_runs)) +
                                             " runs (the design's other factors x samples), more than " +
                                             std::to_string(sweep::kMaxRunsWithoutForce));
    ts.out_of_sample_seed = plan.whole_number(s["seed"], "tune.out_of_sample.seed", 0);
    if (ts.out_of_sample_seed == plan.seed())
      plan.fail("tune.out_of_sample.seed", "is the spec's seed: the check needs runs the search has not seen");
  }
  return parsed;
}

// The `tune` objects of the spec's key table (sweep/spec_keys.hpp): what the
// parser above accepts and `slung schema` writes.
void add_table(sweep::SpecTable& t) {
  using nlohmann::json;
  const json path_ref = sweep::SpecTable::path_ref();
  t.add("tune.vary.*", {{"required", json::array({"bounds"})}},
        {{"bounds", {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2},
                     {"description", "[low, high], low < high (whole numbers for an integer variable)"}}},
         {"scale", {{"enum", json::array({"linear", "log"})}, {"default", "linear"},
                    {"description", "how the optimiser's unit coordinate maps to the bounds (log: low > 0)"}}},
         {"integer", {{"type", "boolean"},
                      {"description", "round to whole numbers (default: whether the scenario key is an integer)"}}},
         {"start", {{"type", "number"}, {"description", "first candidate (default: the base scenario's value)"}}}});
  // The objective: an expectation's metric and statistic, a sense instead of a bound.
  json objective = t.block("expect.*").schema;
  objective["description"] = "What the search optimises: a statistic of a metric over a candidate's inner runs.";
  objective.erase("anyOf");
  const auto from_expect = [&](const char* k) { return t.key("expect.*", k); };
  t.add("tune.objective", objective,
        {from_expect("metric"), from_expect("statistic"), from_expect("q"), from_expect("alpha"),
         {"sense", {{"enum", json::array({"minimize", "maximize"})}, {"default", "minimize"}}}, from_expect("runs")});
  t.add("tune.out_of_sample",
        {{"required", json::array({"samples", "seed"})},
         {"description", "the best candidate re-run on fresh design rows (needs `random`)"}},
        {{"samples", {{"type", "integer"}, {"minimum", 1}, {"maximum", 1000000}}},
         {"seed", {{"type", "integer"}, {"minimum", 0}}}});
  t.add("tune",
        {{"description",
          "`slung tune`: decision variables searched by NLopt; every candidate runs the spec's whole design (the "
          "inner runs, same seeds for every candidate)."},
         {"required", json::array({"vary", "objective"})}},
        {{"vary", {{"type", "object"}, {"minProperties", 1}, {"propertyNames", path_ref},
                   {"additionalProperties", t.block("tune.vary.*").object_schema()},
                   {"description", "scenario path → decision variable (not also varied by grid, zip or random)"}}},
         {"objective", t.block("tune.objective").object_schema()},
         {"constraints", {{"type", "array"},
                          {"items", {{"allOf", json::array({{{"$ref", "#/$defs/expectation"}},
                                                            {{"not", {{"required", json::array({"where"})}}}}})}}},
                          {"description", "bounds every feasible candidate meets (expectations without `where`)"}}},
         {"algorithm", {{"enum", tune_algorithm_names()}, {"default", "cobyla"},
                        {"description", "cobyla: local, constraints; bobyqa, sbplx: local, constraints as a penalty; "
                                        "isres (constraints), crs2 (penalty): global, then COBYLA (refine)"}}},
         {"max_evaluations", {{"type", "integer"}, {"minimum", 1}, {"maximum", 1000000}, {"default", 100}}},
         {"max_seconds", {{"type", "number"}, {"exclusiveMinimum", 0},
                          {"description", "wall-time budget (the result then depends on the machine's speed)"}}},
         {"seed", {{"type", "integer"}, {"minimum", 0}, {"default", 1}, {"description", "the optimiser's seed"}}},
         {"xtol", {{"type", "number"}, {"exclusiveMinimum", 0}}},
         {"initial_step", {{"type", "number"}, {"exclusiveMinimum", 0}, {"maximum", 1}, {"default", 0.2},
                           {"description", "local methods' first step in unit coordinates; bobyqa: at most 0.5"}}},
         {"penalty", {{"type", "number"}, {"minimum", 0}, {"default", 1000}}},
         {"refine", {{"type", "boolean"}, {"default", true}}},
         {"global_share", {{"type", "number"}, {"exclusiveMinimum", 0}, {"maximum", 1}, {"default", 0.6}}},
         {"population", {{"type", "integer"}, {"minimum", 1}, {"maximum", 100000},
                         {"description", "global methods (default NLopt's); crs2: at least the variables + 1"}}},
         {"out_of_sample", t.block("tune.out_of_sample").object_schema()}});
}

// The `tune` block and the rows of tuning files are this layer's: registered
// before main() runs. Every reader of a tune block calls tune_spec() (below),
// so the linker keeps this file.
const bool registered = [] {
  sweep::register_spec_block("tune", parse_tune);
  sweep::register_spec_table("tune", add_table);
  sweep::register_file_source(tuning_file_source);
  return true;
}();

}  // namespace

const TuneSpec* tune_spec(const sweep::SweepPlan& plan) {
  (void)registered;
  return dynamic_cast<const TuneSpec*>(plan.extension("tune"));
}

sweep::PlannedRun with_values(const sweep::SweepPlan& plan, const TuneSpec& t, sweep::PlannedRun r,
                              const std::vector<double>& values) {
  if (values.size() != t.vary.size()) throw std::logic_error("with_values: not one value per decision variable");
  std::vector<std::pair<sweep::ScenarioKey, nlohmann::json>> set;
  for (std::size_t k = 0; k < values.size(); ++k)
    set.emplace_back(t.keys[k], t.vary[k].integer ? nlohmann::json(std::llround(values[k])) : nlohmann::json(values[k]));
  return plan.with_values(std::move(r), set);
}

sweep::PlannedRun run_with(const sweep::SweepPlan& plan, std::size_t index, const std::vector<double>& values) {
  const TuneSpec* t = tune_spec(plan);
  if (!t) throw std::logic_error("run_with: the plan has no tune block");
  return with_values(plan, *t, plan.run(index), values);
}

nlohmann::json out_of_sample_spec(const sweep::SweepPlan& plan) {
  const TuneSpec* t = tune_spec(plan);
  if (!t || t->out_of_sample_samples == 0) throw std::logic_error("out_of_sample_spec: no out_of_sample");
  nlohmann::json c = plan.canonical_json();
  c["tune"].erase("out_of_sample");  // the rest decides how the best candidate's runs are set up
  c.erase("expect");
  c["seed"] = t->out_of_sample_seed;
  c["random"]["samples"] = t->out_of_sample_samples;
  c["name"] = plan.name() + "_out_of_sample";
  return c;
}


}  // namespace slung::tune
