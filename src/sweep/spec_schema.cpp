// The sweep spec's key table (include/slung/sweep/spec_keys.hpp) and the
// JSON Schema built from it; scenario paths come from the scenario registry,
// so neither can drift from the parser.
#include <slung/scenario_schema.hpp>
#include <slung/sweep/spec.hpp>
#include <slung/sweep/spec_keys.hpp>

#include <stdexcept>

namespace slung::sweep {

namespace {

using nlohmann::json;

std::string regex_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '.') out += "\\.";
    else if (c == '*') out += "[0-9]+";
    else out += c;
  }
  return out;
}

bool has_elements(ParamType t) {
  return t == ParamType::vec2 || t == ParamType::vec3 || t == ParamType::number_list ||
         t == ParamType::vec3_list || t == ParamType::matrix;
}

json parameter_path_schema() {
  std::string alternatives;
  json names = json::array();
  for (const auto& p : scenario_parameters()) {
    if (p.path.empty()) continue;
    std::string alt = regex_escape(p.path);
    if (has_elements(p.type)) alt += "(\\.[0-9]+){0,2}";
    alternatives += (alternatives.empty() ? "" : "|") + alt;
    std::string concrete = p.path;
    for (std::size_t k; (k = concrete.find('*')) != std::string::npos;) concrete.replace(k, 1, "0");
    if (p.type != ParamType::object && p.type != ParamType::object_list) names.push_back(concrete);
  }
  return {{"description",
           "Dotted path of a scenario key (see $defs.scenario), array elements by index: "
           "`plant.load.mass`, `obstacles.0.center`, `plant.load.cable_length.1`."},
          {"type", "string"},
          {"anyOf", json::array({{{"enum", names}}, {{"pattern", "^(" + alternatives + ")$"}}})}};
}

json number_or_vector(const std::string& what) {
  return {{"description", what + ": a number (every component) or a list (one per component)"},
          {"oneOf", json::array({{{"type", "number"}},
                                 {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 1}}})}};
}

json low_high(const std::string& what) {
  return {{"description", what},
          {"type", "array"},
          {"prefixItems", json::array({number_or_vector("low"), number_or_vector("high")})},
          {"minItems", 2},
          {"maxItems", 2}};
}

json one_key(const std::string& key, const json& value) {
  return {{"type", "object"},
          {"properties", {{key, value}}},
          {"required", json::array({key})},
          {"additionalProperties", false}};
}

json distribution_schema() {
  const json normal = sweep_spec_block("random.vary.*.normal").object_schema();
  const json lognormal = sweep_spec_block("random.vary.*.lognormal").object_schema();
  return {{"description",
           "A distribution, mapped from the design's unit coordinate by its inverse CDF. Vector parameters "
           "take scalar or per-component bounds; each component is one design dimension. Integer parameters "
           "take `uniform` (integers low..high inclusive) or `choice`."},
          {"oneOf", json::array({one_key("uniform", low_high("uniform on [low, high), low < high")),
                                 one_key("normal", normal), one_key("lognormal", lognormal),
                                 one_key("loguniform", low_high("log-uniform on [low, high], 0 < low < high")),
                                 one_key("choice", {{"description", "one of these values, equally likely"},
                                                    {"type", "array"},
                                                    {"minItems", 1}})})}};
}

json path_ref() { return SpecTable::path_ref(); }
using Table = SpecTable;

std::vector<std::pair<std::string, std::function<void(SpecTable&)>>>& layer_tables() {
  static std::vector<std::pair<std::string, std::function<void(SpecTable&)>>> tables;
  return tables;
}

void add_output(Table& t) {
  t.add("output.trajectories", {{"description", "Which runs keep their trajectory in /trajectories/<run>/"}},
        {{"runs", {{"description", "\"none\", \"failed\", \"all\", \"first:K\" (runs 0..K-1) or a list of run indices"},
                   {"default", "none"},
                   {"oneOf", json::array({{{"enum", json::array({"none", "failed", "all"})}},
                                          {{"type", "string"}, {"pattern", "^first:[0-9]+$"}},
                                          {{"type", "array"}, {"items", {{"type", "integer"}, {"minimum", 0}}}}})}}},
         {"every", {{"type", "integer"}, {"minimum", 1}, {"default", 1},
                    {"description", "keep every k-th observer sample (dt_out · every apart)"}}}});
  t.add("output", json::object(),
        {{"file", {{"type", "string"}, {"minLength", 1}, {"description", "HDF5 results file (default results/<name>.h5)"}}},
         {"trajectories", t.block("output.trajectories").object_schema()}});
}

// The distributions whose parameters are an object (design.cpp parses them).
void add_distributions(Table& t) {
  t.add("random.vary.*.normal",
        {{"description", "Normal: mean and standard deviation (> 0), optionally truncated to [low, high]"},
         {"required", json::array({"mean", "std"})}},
        {{"mean", number_or_vector("mean (unit of the parameter)")},
         {"std", number_or_vector("standard deviation, > 0 (unit of the parameter)")},
         {"truncate", low_high("truncation bounds [low, high], low < high")}});
  t.add("random.vary.*.lognormal",
        {{"description", "Lognormal: log(x) is normal with mean mu (or mu = log(median)) and standard deviation sigma > 0"},
         {"required", json::array({"sigma"})},
         {"oneOf", json::array({{{"required", json::array({"mu"})}}, {{"required", json::array({"median"})}}})}},
        {{"mu", number_or_vector("mean of log(x)")},
         {"median", number_or_vector("median of x = exp(mu), > 0")},
         {"sigma", number_or_vector("standard deviation of log(x), > 0")}});
}

void add_random(Table& t) {
  const json morris = {{"properties", {{"method", {{"const", "morris"}}}}}, {"required", json::array({"method"})}};
  const json morris_keys = json::array({json{{"required", json::array({"trajectories"})}},
                                        json{{"required", json::array({"levels"})}},
                                        json{{"required", json::array({"groups"})}}});
  json not_samples, other;
  not_samples["not"] = json{{"required", json::array({"samples"})}};
  other["required"] = json::array({"samples"});
  other["not"] = json{{"anyOf", morris_keys}};
  t.add("random",
        {{"description", "A random or quasi-random design of `samples` points over `vary` "
                         "(morris: `trajectories` of k+1 points)."},
         {"required", json::array({"vary"})},
         {"if", morris},
         {"then", not_samples},
         {"else", other}},
        {{"samples", {{"type", "integer"}, {"minimum", 1},
                      {"description", "number of design points N (saltelli: N base samples, N(d+2) runs; "
                                      "not with morris)"}}},
         {"method", {{"enum", json::array({"monte_carlo", "lhs", "sobol", "halton", "saltelli", "morris"})},
                     {"default", "monte_carlo"},
                     {"description",
                      "monte_carlo: each run's own stream; lhs: Latin hypercube; sobol: Boost's Sobol sequence; "
                      "halton: Halton sequence; saltelli: A, B, AB_i blocks from a 2d Sobol sequence "
                      "(Saltelli 2010) for Sobol indices; morris: one-factor-at-a-time trajectories "
                      "(Morris 1991; groups: Campolongo, Cariboni & Saltelli 2007) for elementary effects"}}},
         {"trajectories", {{"type", "integer"}, {"minimum", 1}, {"default", 10},
                           {"description", "morris: trajectories r; the design runs r(k+1) rows, k = factors "
                                           "or groups"}}},
         {"levels", {{"type", "integer"}, {"minimum", 2}, {"maximum", 1000}, {"multipleOf", 2}, {"default", 4},
                     {"description", "morris: levels p (even) of each unit coordinate, 0, 1/(p-1), ..., 1; "
                                     "step Δ = p/(2(p-1))"}}},
         {"groups", {{"type", "object"},
                     {"minProperties", 1},
                     {"additionalProperties", {{"type", "array"}, {"minItems", 1}, {"items", path_ref()}}},
                     {"description", "morris: group name → random.vary paths moved together (Campolongo "
                                     "2007); a path in no group is a factor of its own"}}},
         {"seed", {{"type", "integer"}, {"minimum", 0}, {"description", "the spec seed (same as top-level `seed`; give one)"}}},
         {"vary", {{"type", "object"},
                   {"minProperties", 1},
                   {"propertyNames", path_ref()},
                   {"additionalProperties", {{"$ref", "#/$defs/distribution"}}},
                   {"description", "path → distribution"}}}});
}

void add_expectation(Table& t) {
  json metrics = json::array({"failure_rate"});
  for (const ColumnInfo& c : metric_columns(2)) metrics.push_back(c.name);
  for (const ColumnInfo& c : uub_columns()) metrics.push_back("uub." + c.name);
  const json bound = {{"type", "number"}};
  t.add("expect.*.where.*",
        {{"description", "inclusive range of the run's value of this parameter"}, {"minProperties", 1}},
        {{"min", bound}, {"max", bound}});
  auto needs = [](const char* statistic, const char* key) {
    return json{{"if", {{"properties", {{"statistic", {{"const", statistic}}}}}, {"required", json::array({"statistic"})}}},
                {"then", {{"required", json::array({key})}}},
                {"else", {{"not", {{"required", json::array({key})}}}}}};
  };
  t.add("expect.*",
        {{"description",
          "A bound on a statistic of a metric over the runs, checked on the finished file (`slung run` exits 3 "
          "when one is not met; `slung check` evaluates them again). A failed run's NaN makes the statistic NaN, "
          "which fails, unless `runs` is \"ok\"."},
         {"required", json::array({"metric"})},
         {"anyOf", json::array({{{"required", json::array({"min"})}}, {{"required", json::array({"max"})}}})},
         {"allOf", json::array({needs("quantile", "q"), needs("cvar", "alpha"),
                                {{"if", {{"properties", {{"metric", {{"const", "failure_rate"}}}}}}},
                                 {"then", {{"not", {{"required", json::array({"statistic"})}}}}},
                                 {"else", {{"required", json::array({"statistic"})}}}},
                                {{"if", {{"required", json::array({"confidence"})}}},
                                 {"then", {{"properties", {{"metric", {{"const", "failure_rate"}}}}},
                                           {"not", {{"required", json::array({"min"})}}}}}}})}},
        {{"name", {{"type", "string"}, {"description", "label in the table and the JUnit report"}}},
         {"note", {{"type", "string"}, {"description", "free text: why this bound"}}},
         {"metric", {{"anyOf", json::array({{{"enum", metrics}},
                                             {{"type", "string"}, {"pattern", "^[a-z_]+(_uav[0-9]+|_[0-9]+)$"}}})},
                     {"description",
                      "a /metrics column (a 2-UAV team's listed; per-UAV `_uavK` and pair `_IJ` columns follow n_uav), "
                      "`uub.<column>` for /uub, or failure_rate: the share of the selected runs whose status is not ok"}}},
         {"statistic", {{"enum", json::array({"mean", "max", "min", "quantile", "cvar"})},
                        {"description",
                         "over the selected runs; quantile: type 7 (numpy's default) with q; cvar: mean of the "
                         "worst (largest) 1 - alpha share. Not for failure_rate."}}},
         {"q", {{"type", "number"}, {"minimum", 0}, {"maximum", 1}, {"description", "quantile level"}}},
         {"alpha", {{"type", "number"}, {"minimum", 0}, {"exclusiveMaximum", 1}, {"description", "cvar level"}}},
         {"confidence", {{"type", "number"}, {"exclusiveMinimum", 0}, {"exclusiveMaximum", 1},
                         {"description",
                          "failure_rate only, with max only: the one-sided Clopper-Pearson upper confidence limit "
                          "at this level must be <= max (0.95: 95% sure the rate is at most max)"}}},
         {"min", {{"type", "number"}, {"description", "the statistic must be >= min"}}},
         {"max", {{"type", "number"}, {"description", "the statistic must be <= max"}}},
         {"where", {{"type", "object"},
                    {"minProperties", 1},
                    {"propertyNames", path_ref()},
                    {"additionalProperties", t.block("expect.*.where.*").object_schema()},
                    {"description", "only runs whose parameters are in these ranges (all of them)"}}},
         {"runs", {{"enum", json::array({"all", "ok"})},
                   {"default", "all"},
                   {"description", "ok: only runs with status ok (failures are then failure_rate's business)"}}}});
}

void add_spec(Table& t) {
  const json values_map = {
      {"type", "object"},
      {"propertyNames", path_ref()},
      {"additionalProperties", {{"type", "array"}, {"minItems", 1}, {"description", "the values (non-empty)"}}}};
  json grid = values_map;
  grid["description"] =
      "Cartesian product: every combination of the listed values. Paths are taken in sorted order; the "
      "first is the slowest-varying in the run index.";
  json zip = values_map;
  zip["description"] = "Lists of equal length varied together: row k takes the k-th value of every list.";
  std::vector<SpecKey> keys{{"$schema", {{"type", "string"}, {"description", "this schema, for editors"}}},
         {"name", {{"type", "string"}, {"minLength", 1},
                   {"description", "sweep name (default: the spec file's stem); default output results/<name>.h5"}}},
         {"description", {{"type", "string"}, {"description", "free text"}}},
         {"base", {{"$ref", "#/$defs/scenario"},
                   {"description", "scenario overrides every run starts from (merged over base_file)"}}},
         {"base_file", {{"type", "string"},
                        {"description", "scenario file, relative to the spec file; inlined into the stored spec"}}},
         {"seed", {{"type", "integer"}, {"minimum", 0}, {"default", 0},
                   {"description", "spec seed: run i's stream seed is the (i+1)-th SplitMix64 output from it"}}},
         {"grid", grid},
         {"zip", zip},
         {"random", t.block("random").object_schema()},
         {"replicates", {{"type", "integer"}, {"minimum", 1}, {"default", 1},
                         {"description", "repeat every design point; each replicate has its own run seed"}}},
         {"output", t.block("output").object_schema()},
         {"fail_on_failed_runs", {{"type", "boolean"}, {"default", false},
                                  {"description", "exit 1 when any run fails (default: failed runs are rows, exit 0)"}}},
         {"expect", {{"type", "array"},
                     {"items", {{"$ref", "#/$defs/expectation"}}},
                     {"description", "CI gate: bounds the finished sweep must meet (exit 3 otherwise)"}}}};
  for (const auto& [key, add] : layer_tables()) keys.push_back({key, {{"$ref", "#/$defs/" + key}}});
  t.add("", json::object(), std::move(keys));
}

const Table& table() {
  static const Table t = [] {
    Table b;
    add_output(b);
    add_distributions(b);
    add_random(b);
    add_expectation(b);
    for (const auto& [key, add] : layer_tables()) add(b);
    add_spec(b);
    return b;
  }();
  return t;
}

}  // namespace

void SpecTable::add(std::string path, json schema, std::vector<SpecKey> keys) {
  blocks.push_back({std::move(path), std::move(schema), std::move(keys)});
}
const SpecBlock& SpecTable::block(std::string_view path) const {
  for (const SpecBlock& b : blocks)
    if (b.path == path) return b;
  throw std::logic_error("sweep spec table: no block `" + std::string(path) + "`");
}
const SpecKey& SpecTable::key(std::string_view path, std::string_view name) const {
  for (const SpecKey& k : block(path).keys)
    if (k.name == name) return k;
  throw std::logic_error("sweep spec table: no key `" + std::string(name) + "` in `" + std::string(path) + "`");
}
json SpecTable::path_ref() { return {{"$ref", "#/$defs/parameter_path"}}; }

void register_spec_table(const std::string& key, std::function<void(SpecTable&)> add_blocks) {
  layer_tables().emplace_back(key, std::move(add_blocks));
}

std::vector<std::string> SpecBlock::names() const {
  std::vector<std::string> out;
  for (const SpecKey& k : keys) out.push_back(k.name);
  return out;
}

nlohmann::json SpecBlock::object_schema() const {
  json s = schema;
  s["type"] = "object";
  json& props = s["properties"] = json::object();
  for (const SpecKey& k : keys) props[k.name] = k.schema;
  s["additionalProperties"] = false;
  return s;
}

const std::vector<SpecBlock>& sweep_spec_blocks() { return table().blocks; }
const SpecBlock& sweep_spec_block(std::string_view path) { return table().block(path); }

nlohmann::json sweep_spec_json_schema() {
  json scenario = scenario_json_schema();
  scenario.erase("$schema");
  json s = sweep_spec_block("").object_schema();
  s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  s["title"] = "slung sweep specification";
  s["description"] =
      "A base scenario plus a design over dotted scenario paths. Runs = grid product × zip rows × random "
      "design rows × replicates; run i = ((g·Z + z)·S + s)·R + r.";
  s["$defs"] = {{"scenario", scenario},
                {"distribution", distribution_schema()},
                {"expectation", sweep_spec_block("expect.*").object_schema()},
                {"parameter_path", parameter_path_schema()}};
  for (const auto& [key, add] : layer_tables()) s["$defs"][key] = sweep_spec_block(key).object_schema();
  return s;
}

}  // namespace slung::sweep
