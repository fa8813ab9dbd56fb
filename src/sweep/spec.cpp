// Sweep spec: parse, validate, expand (include/slung/sweep/spec.hpp).
//
// Choices (docs/DECISIONS.md "Sweep spec"): paths of grid, zip and
// random.vary are taken in sorted order (nlohmann::json sorts object keys),
// so the run order is the same however the spec was read; the run index is
// i = ((g·Z + z)·S + s)·R + r; run seeds are SplitMix64(spec seed) outputs.
#include <slung/json_input.hpp>
#include <slung/scenario_schema.hpp>
#include <slung/sweep/design.hpp>
#include <slung/sweep/spec.hpp>
#include <slung/sweep/spec_keys.hpp>

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string_view>

namespace slung::sweep {

namespace {

// Beyond this even --force refuses: indices and the LHS table must fit.
constexpr std::size_t kMaxRunsHard = std::size_t(1) << 40;

std::string quote(const std::string& s) { return "`" + shorten(s) + "`"; }

// An InputError whose message starts with the file name.
[[noreturn]] void fail(const std::string& source, const std::string& path, const std::string& msg) {
  throw InputError::in(source, path, msg, 80);  // as quote() shows a path
}

std::vector<std::string> split_path(const std::string& p) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : p) {
    if (c == '.') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

bool is_digits(const std::string& t) {
  return !t.empty() && std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool is_index(const std::string& t) { return t.size() < 10 && is_digits(t); }

// The valid scenario paths for "did you mean" (`*` shown as 0).
const std::vector<std::string>& scenario_path_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& p : scenario_parameters()) {
      if (p.path.empty()) continue;
      std::string s = p.path;
      for (std::size_t k; (k = s.find('*')) != std::string::npos;) s.replace(k, 1, "0");
      v.push_back(s);
    }
    return v;
  }();
  return names;
}

std::string nearest_scenario_path(const std::string& path) {
  // A suffix match first: `load.cable_angle_deg` → `plant.load.cable_angle_deg`.
  for (const auto& c : scenario_path_names())
    if (c.size() > path.size() && c.compare(c.size() - path.size(), path.size(), path) == 0 &&
        c[c.size() - path.size() - 1] == '.')
      return c;
  std::string generic = path;
  auto toks = split_path(path);
  for (auto& t : toks)
    if (is_index(t)) t = "0";
  generic.clear();
  for (std::size_t i = 0; i < toks.size(); ++i) generic += (i ? "." : "") + toks[i];
  return nearest_key(generic, scenario_path_names());
}

std::string json_short(const nlohmann::json& v) { return shorten(v.dump(), 60); }

// Walks a resolved scenario JSON along a dotted path; nullptr when absent.
const nlohmann::json* walk(const nlohmann::json& j, const std::vector<std::string>& toks, std::size_t n) {
  const nlohmann::json* cur = &j;
  for (std::size_t i = 0; i < n; ++i) {
    if (cur->is_object()) {
      auto it = cur->find(toks[i]);
      if (it == cur->end()) return nullptr;
      cur = &*it;
    } else if (cur->is_array() && is_index(toks[i])) {
      const std::size_t k = std::stoul(toks[i]);
      if (k >= cur->size()) return nullptr;
      cur = &(*cur)[k];
    } else {
      return nullptr;
    }
  }
  return cur;
}

const nlohmann::json* at(const nlohmann::json& j, const std::string& dotted) {
  const auto toks = split_path(dotted);
  return walk(j, toks, toks.size());
}

std::string join(const std::vector<std::string>& toks, std::size_t n) {
  std::string s;
  for (std::size_t i = 0; i < n; ++i) s += (i ? "." : "") + toks[i];
  return s;
}

// Whether one dotted path is the other or inside it (`a` and `a.b`).
bool nested(const std::string& u, const std::string& path) {
  const auto& a = u.size() < path.size() ? u : path;
  const auto& b = u.size() < path.size() ? path : u;
  return a == b || (b.compare(0, a.size(), a) == 0 && b[a.size()] == '.');
}

}  // namespace

bool TrajectorySelection::keeps(std::size_t run, bool failed) const {
  switch (kind) {
    case Kind::none: return false;
    case Kind::failed: return failed;
    case Kind::all: return true;
    case Kind::first: return run < first;
    case Kind::list: return std::binary_search(list.begin(), list.end(), run);
  }
  return false;
}

/// A varied scenario path and how to set it.
struct Param {
  std::string path;
  const ParamInfo* info = nullptr;
};

struct Axis {  // grid or zip column
  Param param;
  std::vector<nlohmann::json> values;
};

struct RandomParam {
  Param param;
  sweep::Distribution dist;
  std::size_t offset = 0;  ///< first design dimension
};

struct SweepPlan::Impl {
  std::string source;
  std::string name, description;
  nlohmann::json base;           ///< user-level base scenario (base_file inlined)
  nlohmann::json resolved_base;  ///< scenario_to_json(scenario_from_json(base))
  std::uint64_t seed = 0;
  std::vector<Axis> grid;
  std::vector<Axis> zip;
  std::size_t zip_rows = 1;
  std::vector<RandomParam> random;
  std::optional<sweep::UnitDesign> design;
  std::size_t replicates = 1;
  OutputOptions output;
  bool fail_on_failed = false;
  std::vector<Expectation> expect;
  std::map<std::string, std::shared_ptr<const SpecExtension>> extensions;  ///< by block key
  std::set<std::string> varied;    ///< the paths of grid, zip and random.vary (claim())
  nlohmann::json canonical_json;
  int n_uav = 0;  ///< of the base scenario (metric columns depend on it)
  std::size_t grid_size = 1;
  std::size_t size = 1;
  std::string canonical, hash;

  [[noreturn]] void fail(const std::string& path, const std::string& msg) const {
    sweep::fail(source, path, msg);
  }
  Param lookup(const std::string& path, const std::string& spec_path) const;
  void set(nlohmann::json& scenario, const Param& p, const nlohmann::json& value) const;
  void check_value(const Param& p, const nlohmann::json& v, const std::string& spec_path) const;
  Expectation parse_expectation(const nlohmann::json& e, const std::string& spec_path) const;
  std::string parse_metric(const nlohmann::json& e, const std::string& spec_path) const;
  stats::Statistic parse_statistic(const nlohmann::json& e, const std::string& spec_path, bool failure_rate) const;
  void claim(const std::string& path, const std::string& spec_path);
  void parse_names(const nlohmann::json& spec);
  void parse_base(const nlohmann::json& spec, const std::string& base_dir);
  Axis parse_axis(const std::string& block, const std::string& path, const nlohmann::json& values,
                  const char* empty_list, const Axis* same_length_as);
  void parse_grid(const nlohmann::json& g);
  void parse_zip(const nlohmann::json& z);
  void parse_random(const nlohmann::json& r, bool have_seed);
  void parse_output(const nlohmann::json& o);
  void make_canonical(const nlohmann::json& spec);
  void check_list_indices(const nlohmann::json& spec) const;
  std::size_t design_rows() const { return design ? design->rows() : 1; }
};

namespace {

std::string hex_fnv1a64(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  std::ostringstream os;
  os << std::hex;
  os.width(16);
  os.fill('0');
  os << h;
  return os.str();
}

// Components of a varied parameter, from its registry type and the resolved base.
std::size_t components_of(const ParamInfo& info, const nlohmann::json* resolved, bool& vector) {
  vector = false;
  switch (info.type) {
    case ParamType::vec2: vector = true; return 2;
    case ParamType::vec3: vector = true; return 3;
    case ParamType::number_list:
      vector = true;
      if (info.length > 0) return static_cast<std::size_t>(info.length);
      return resolved && resolved->is_array() ? resolved->size() : 0;
    default: return 1;
  }
}

bool numeric_scalar(ParamType t) {
  return t == ParamType::number || t == ParamType::integer || t == ParamType::auto_or_number ||
         t == ParamType::null_or_number;
}

// `block` names the object's entry in the key table (spec_keys.hpp), which the schema is built from.
void check_keys(const nlohmann::json& j, const std::string& prefix, std::string_view block,
                const std::string& source) {
  const std::vector<std::string> keys = sweep_spec_block(block).names();
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(keys.begin(), keys.end(), it.key()) != keys.end()) continue;
    const std::string near = nearest_key(it.key(), keys);
    fail(source, prefix.empty() ? it.key() : prefix + "." + it.key(),
         "unknown key" + (near.empty() ? std::string() : "; did you mean " + quote(near) + "?"));
  }
}

// A whole number in [min_value, max_value]; max_value 0: no limit of the key's own.
std::uint64_t get_uint(const nlohmann::json& j, const std::string& path, const std::string& source,
                       std::uint64_t min_value, std::uint64_t max_value = 0) {
  const auto at_most = [&] {
    fail(source, path, "at most " + std::to_string(max_value) + ", got " + j.dump());
  };
  if (j.is_number_unsigned()) {
    const auto v = j.get<std::uint64_t>();
    if (v < min_value) fail(source, path, "must be ≥ " + std::to_string(min_value) + ", got " + j.dump());
    if (max_value && v > max_value) at_most();
    return v;
  }
  if (j.is_number_integer() || (j.is_number_float() && std::floor(j.get<double>()) == j.get<double>())) {
    if (j.get<double>() < static_cast<double>(min_value))
      fail(source, path, "must be ≥ " + std::to_string(min_value) + ", got " + j.dump());
    if (max_value && j.get<double>() > static_cast<double>(max_value)) at_most();
    if (j.is_number_float() && j.get<double>() > 9.0e15) fail(source, path, "too large: " + j.dump());
    return static_cast<std::uint64_t>(j.get<double>());
  }
  fail(source, path, "expected a whole number ≥ " + std::to_string(min_value) + ", got " + j.type_name() +
                         (j.is_primitive() ? " " + json_short(j) : ""));
}

// A NUL would cut the name where the system reads it (the output and its
// checkpoint could become one file).
std::string file_name(const nlohmann::json& j, const std::string& path, const std::string& source) {
  if (!j.is_string() || j.get<std::string>().empty()) fail(source, path, "expected a file name (string)");
  const std::string& s = j.get_ref<const std::string&>();
  if (s.find('\0') != std::string::npos) fail(source, path, "a file name must not contain NUL (\\u0000)");
  return s;
}

std::size_t checked_mul(std::size_t a, std::size_t b, const std::string& source) {
  if (a != 0 && b > kMaxRunsHard / a)
    fail(source, "", "the sweep expands to more than " + std::to_string(kMaxRunsHard) + " runs");
  return a * b;
}

// An expectation's or objective's default name: "quantile(q=0.9) of tracking_rms (ok runs)".
template <class X>
std::string label(const X& x) {
  return SpecContext::label(x.metric, x.statistic, x.is_failure_rate(), x.ok_runs_only);
}

std::string label(const Expectation& x) {
  std::string s = label<Expectation>(x);
  if (x.confidence > 0.0) {
    std::ostringstream o;
    o << " (upper " << 100.0 * x.confidence << "% limit)";
    s += o.str();
  }
  return s;
}

}  // namespace

Param SweepPlan::Impl::lookup(const std::string& path, const std::string& spec_path) const {
  const ParamInfo* info = find_parameter(path);
  if (!info || info->path.empty()) {
    const std::string near = nearest_scenario_path(path);
    fail(spec_path, quote(path) + " names no scenario key" +
                        (near.empty() ? std::string() : "; did you mean " + quote(near) + "?"));
  }
  Param p{path, info};
  // A trial set finds indices past the end of a list now, with the spec path.
  try {
    nlohmann::json trial = base;
    set(trial, p, nullptr);
  } catch (const InputError& e) {
    fail(spec_path, std::string(e.what()).substr(source.size() + 2));
  }
  return p;
}

void SweepPlan::Impl::check_value(const Param& p, const nlohmann::json& v, const std::string& spec_path) const {
  // Type checks only; ranges and cross-key rules are the scenario parser's
  // (validate_all runs it on every run).
  const ParamInfo& info = *p.info;
  auto bad = [&]() { fail(spec_path, "expected " + info.type_text() + " for " + quote(p.path) + ", got " + json_short(v)); };
  switch (info.type) {
    case ParamType::number:
      if (!v.is_number() && !(info.nullable && v.is_null())) bad();
      break;
    case ParamType::integer:
      if (!v.is_number() || std::floor(v.get<double>()) != v.get<double>()) bad();
      break;
    case ParamType::boolean:
      if (!v.is_boolean()) bad();
      break;
    case ParamType::enumeration:
      if (!v.is_string() || std::find(info.choices.begin(), info.choices.end(), v.get<std::string>()) == info.choices.end())
        bad();
      break;
    case ParamType::null_or_number:
      if (!v.is_null() && !v.is_number()) bad();
      break;
    case ParamType::auto_or_number:
      if (!v.is_number() && v != "auto") bad();
      break;
    default:
      break;
  }
}

std::string SweepPlan::Impl::parse_metric(const nlohmann::json& e, const std::string& sp) const {
  if (!e.contains("metric")) fail(sp + ".metric", "missing: a metric column, `uub.<column>` or `failure_rate`");
  if (!e["metric"].is_string()) fail(sp + ".metric", "expected a string, got " + json_short(e["metric"]));
  const std::string metric = e["metric"].get<std::string>();
  std::vector<std::string> names{"failure_rate"};
  for (const ColumnInfo& c : metric_columns(n_uav)) names.push_back(c.name);
  for (const ColumnInfo& c : uub_columns()) names.push_back("uub." + c.name);
  if (std::find(names.begin(), names.end(), metric) == names.end()) {
    const std::string near = nearest_key(metric, names);
    fail(sp + ".metric", "unknown metric " + quote(metric) + " (a /metrics column, `uub.<column>` or `failure_rate`)" +
                             (near.empty() ? std::string() : "; did you mean " + quote(near) + "?"));
  }
  return metric;
}

// `failure_rate` is a share of runs: it takes no statistic.
stats::Statistic SweepPlan::Impl::parse_statistic(const nlohmann::json& e, const std::string& sp,
                                                  bool failure_rate) const {
  if (!failure_rate) return stats::parse_statistic(e, sp, source);
  for (const char* k : {"statistic", "q", "alpha"})
    if (e.contains(k)) fail(sp + "." + k, "`failure_rate` is a share of runs already: it takes no statistic");
  return {};
}

Expectation SweepPlan::Impl::parse_expectation(const nlohmann::json& e, const std::string& sp) const {
  if (!e.is_object())
    fail(sp, std::string("expected an object {metric, statistic, max/min}, got ") + e.type_name());
  check_keys(e, sp, "expect.*", source);
  Expectation x;
  x.spec_path = sp;
  x.metric = parse_metric(e, sp);
  x.statistic = parse_statistic(e, sp, x.is_failure_rate());
  x.bound = stats::parse_bound(e, sp, source);
  if (e.contains("confidence")) {
    const std::string cp = sp + ".confidence";
    if (!x.is_failure_rate())
      fail(cp, "only `failure_rate` takes a confidence (a bound on its upper confidence limit); the metric is " +
                   quote(x.metric));
    x.confidence = stats::number_at(e, "confidence", sp, source);
    if (!(x.confidence > 0.0 && x.confidence < 1.0))
      fail(cp, "must be in (0, 1), e.g. 0.95, got " + json_short(e["confidence"]));
    if (e.contains("min"))
      fail(sp + ".min", "a confidence bounds the upper confidence limit of the failure rate: give `max` only");
  }
  for (const char* k : {"name", "note"}) {
    if (!e.contains(k)) continue;
    if (!e[k].is_string()) fail(sp + "." + k, "expected a string, got " + json_short(e[k]));
    (std::string(k) == "name" ? x.name : x.note) = e[k].get<std::string>();
  }
  if (e.contains("runs")) {
    if (e["runs"] != "all" && e["runs"] != "ok")
      fail(sp + ".runs", "expected \"all\" (default: a failed run's NaN fails the expectation) or \"ok\", got " +
                             json_short(e["runs"]));
    x.ok_runs_only = e["runs"] == "ok";
  }
  std::string where_text;
  if (e.contains("where")) {
    const auto& w = e["where"];
    if (!w.is_object() || w.empty())
      fail(sp + ".where", "expected a non-empty object {parameter path: {min, max}}");
    for (auto it = w.begin(); it != w.end(); ++it) {
      const std::string wp = sp + ".where." + it.key();
      const Param p = lookup(it.key(), wp);
      if (!numeric_scalar(p.info->type) && p.info->type != ParamType::boolean)
        fail(wp, quote(it.key()) + " is " + p.info->type_text() + ": only a number (or a vector's element) selects runs");
      // A null leaf has no /params column unless the design sets it.
      const nlohmann::json* v = at(resolved_base, it.key());
      if ((!v || v->is_null()) && !varied.count(it.key()))
        fail(wp, quote(it.key()) + " is null in the base scenario and not varied: no run has a value to select by");
      if (!it.value().is_object()) fail(wp, "expected an object {min, max}, got " + json_short(it.value()));
      check_keys(it.value(), wp, "expect.*.where.*", source);
      x.where.push_back({it.key(), stats::parse_bound(it.value(), wp, source)});
      where_text += (where_text.empty() ? " where " : ", ") + it.key() + " " + x.where.back().range.text();
    }
  }
  if (x.name.empty()) x.name = label(x) + where_text;
  return x;
}

namespace {

std::map<std::string, SpecBlockParser>& block_parsers() {
  static std::map<std::string, SpecBlockParser> parsers;
  return parsers;
}

}  // namespace

void register_spec_block(const std::string& key, SpecBlockParser parser) { block_parsers()[key] = std::move(parser); }

const std::string& SpecContext::source() const { return m_.source; }
void SpecContext::fail(const std::string& spec_path, const std::string& message) const { m_.fail(spec_path, message); }
void SpecContext::check_keys(const nlohmann::json& object, const std::string& spec_path, const std::string& table) const {
  sweep::check_keys(object, spec_path, table, m_.source);
}
std::uint64_t SpecContext::whole_number(const nlohmann::json& j, const std::string& spec_path, std::uint64_t min,
                                        std::uint64_t max) const {
  return get_uint(j, spec_path, m_.source, min, max);
}
ScenarioKey SpecContext::key(const std::string& path, const std::string& spec_path) const {
  const Param p = m_.lookup(path, spec_path);
  return ScenarioKey{p.path, p.info};
}
void SpecContext::set(nlohmann::json& scenario, const ScenarioKey& key, const nlohmann::json& value) const {
  m_.set(scenario, Param{key.path, key.info}, value);
}
const nlohmann::json& SpecContext::base() const { return m_.base; }
const nlohmann::json& SpecContext::resolved_base() const { return m_.resolved_base; }
std::vector<std::string> SpecContext::varied() const { return {m_.varied.begin(), m_.varied.end()}; }
std::string SpecContext::varied_overlapping(const std::string& path) const {
  for (const std::string& u : m_.varied) {
    const std::string& a = u.size() < path.size() ? u : path;
    const std::string& b = u.size() < path.size() ? path : u;
    if (a == b || (b.compare(0, a.size(), a) == 0 && b[a.size()] == '.')) return u;
  }
  return "";
}
Expectation SpecContext::expectation(const nlohmann::json& e, const std::string& spec_path) const {
  return m_.parse_expectation(e, spec_path);
}
std::string SpecContext::metric(const nlohmann::json& e, const std::string& spec_path) const {
  return m_.parse_metric(e, spec_path);
}
stats::Statistic SpecContext::statistic(const nlohmann::json& e, const std::string& spec_path, bool failure_rate) const {
  return m_.parse_statistic(e, spec_path, failure_rate);
}
std::string SpecContext::label(const std::string& metric, const stats::Statistic& statistic, bool failure_rate,
                               bool ok_runs_only) {
  return (failure_rate ? metric : statistic.text() + " of " + metric) + (ok_runs_only ? " (ok runs)" : "");
}
std::size_t SpecContext::size() const { return m_.size; }
std::uint64_t SpecContext::seed() const { return m_.seed; }
std::size_t SpecContext::design_samples() const { return m_.design ? m_.design->samples() : 0; }
const std::vector<Expectation>& SpecContext::expectations() const { return m_.expect; }
std::string SpecContext::design_method() const { return m_.design ? sweep::to_string(m_.design->method()) : ""; }
std::vector<std::pair<std::string, const Distribution*>> SpecContext::random_vary() const {
  std::vector<std::pair<std::string, const Distribution*>> out;
  for (const RandomParam& rp : m_.random) out.emplace_back(rp.param.path, &rp.dist);
  return out;
}
bool SpecContext::has_expectations() const { return !m_.expect.empty(); }
bool SpecContext::fail_on_failed_runs() const { return m_.fail_on_failed; }

// One spelling per path, and new entries of an object list (obstacles) take
// the next indices: `obstacles.K` with K past the base's entries needs K-1
// varied too, so no path makes a list longer than the paths name.
void SweepPlan::Impl::check_list_indices(const nlohmann::json& spec) const {
  std::map<std::string, std::map<std::size_t, std::string>> fresh;  // list → index past its end → spec path
  for (const std::string section : {"grid", "zip", "random.vary"}) {
    const nlohmann::json* paths = at(spec, section);
    if (!paths || !paths->is_object()) continue;
    for (auto p = paths->begin(); p != paths->end(); ++p) {
      const std::string sp = section + "." + p.key();
      const auto toks = split_path(p.key());
      for (std::size_t i = 0; i < toks.size(); ++i) {
        if (!is_digits(toks[i])) continue;
        if (toks[i].size() > 1 && toks[i][0] == '0')
          fail(sp, "index " + quote(toks[i]) + " has a leading zero; write it without (one spelling per path)");
        if (!is_index(toks[i])) fail(sp, "index " + quote(toks[i]) + " is too large");
        const ParamInfo* list = find_parameter(join(toks, i));
        if (!list || list->type != ParamType::object_list) continue;  // other lists: set() checks the end
        const std::size_t k = std::stoul(toks[i]);
        const nlohmann::json* have = walk(resolved_base, toks, i);
        if (k >= (have && have->is_array() ? have->size() : 0)) fresh[join(toks, i)].emplace(k, sp);
      }
    }
  }
  for (const auto& [list, indices] : fresh) {
    const nlohmann::json* have = at(resolved_base, list);
    const std::size_t n = have && have->is_array() ? have->size() : 0;
    std::size_t next = n;
    for (const auto& [k, sp] : indices) {
      if (k != next)
        fail(sp, "index " + std::to_string(k) + " is past the end of " + quote(list) + " (" + std::to_string(n) +
                     " entries in the base scenario" + (next > n ? ", " + std::to_string(next - n) + " added by other paths" : "") +
                     "); a new entry takes the next index, " + std::to_string(next));
      ++next;
    }
  }
}

void SweepPlan::Impl::set(nlohmann::json& scenario, const Param& p, const nlohmann::json& value) const {
  const auto toks = split_path(p.path);
  nlohmann::json* cur = &scenario;
  for (std::size_t i = 0; i < toks.size(); ++i) {
    const bool last = i + 1 == toks.size();
    if (is_index(toks[i])) {
      const std::size_t k = std::stoul(toks[i]);
      if (!cur->is_array()) {
        // Absent, or a scalar broadcast (`cable_length: 1`): start from the
        // resolved base's list so the other entries keep their values.
        const nlohmann::json* r = walk(resolved_base, toks, i);
        *cur = r && r->is_array() ? *r : nlohmann::json::array();
      }
      if (k >= cur->size()) {
        const ParamInfo* parent = find_parameter(join(toks, i));
        if (parent && parent->type == ParamType::object_list) {
          while (cur->size() <= k) cur->push_back(nlohmann::json::object());  // defaults
        } else {
          fail("", quote(p.path) + ": index " + toks[i] + " is past the end of " + quote(join(toks, i)) + " (" +
                       std::to_string(cur->size()) + " entries in the base scenario)");
        }
      }
      cur = &(*cur)[k];
    } else {
      if (!cur->is_object()) *cur = nlohmann::json::object();
      cur = &(*cur)[toks[i]];
    }
    if (last) *cur = value;
  }
}

SweepPlan SweepPlan::from_file(const std::string& path) {
  const nlohmann::json spec = read_json_file(path, "the sweep spec");
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  return from_json(spec, path, dir.empty() ? "." : dir.string());
}

void SweepPlan::Impl::parse_names(const nlohmann::json& spec) {
  auto get_string = [&](const char* key, const std::string& fallback) {
    if (!spec.contains(key)) return fallback;
    const auto& v = spec[key];
    if (!v.is_string()) fail(key, std::string("expected a string, got ") + v.type_name());
    return v.get<std::string>();
  };
  name = get_string("name", std::filesystem::path(source == "<spec>" ? "sweep" : source).stem().string());
  if (name.empty()) fail("name", "must not be empty");
  if (name.find('\0') != std::string::npos) fail("name", "must not contain NUL (\\u0000): it names the output");
  description = get_string("description", "");
}

// base_file (relative to the spec), then base merged over it (RFC 7386).
void SweepPlan::Impl::parse_base(const nlohmann::json& spec, const std::string& base_dir) {
  base = nlohmann::json::object();
  if (spec.contains("base_file")) {
    std::string file = file_name(spec["base_file"], "base_file", source);
    if (file[0] != '/') file = base_dir + "/" + file;
    try {
      base = read_json_file(file, "the base scenario");
    } catch (const InputError& e) {
      fail("base_file", e.what());
    }
    if (!base.is_object()) fail("base_file", file + ": expected a JSON object (a scenario)");
  }
  if (spec.contains("base")) {
    const auto& b = spec["base"];
    if (!b.is_object()) fail("base", std::string("expected an object (scenario overrides), got ") + b.type_name());
    base.merge_patch(b);
  }
  try {
    const Scenario s = scenario_from_json(base);
    n_uav = s.n_uav;
    resolved_base = scenario_to_json(s);
  } catch (const InputError& e) {
    fail("", std::string("base scenario: ") + e.what());
  }
}

// Every varied path once, and no path inside another.
void SweepPlan::Impl::claim(const std::string& path, const std::string& spec_path) {
  for (const auto& u : varied)
    if (nested(u, path)) fail(spec_path, quote(path) + " is varied twice (also as " + quote(u) + ")");
  varied.insert(path);
}

// One list of grid or zip: `block.path: [values]`; a zip list has the length of
// the first (`same_length_as`).
Axis SweepPlan::Impl::parse_axis(const std::string& block, const std::string& path, const nlohmann::json& values,
                                 const char* empty_list, const Axis* same_length_as) {
  const std::string sp = block + "." + path;
  Axis ax{lookup(path, sp), {}};
  claim(path, sp);
  if (!values.is_array()) fail(sp, std::string("expected a list of values, got ") + values.type_name());
  if (values.empty()) fail(sp, std::string("empty list: ") + empty_list);
  if (same_length_as && values.size() != same_length_as->values.size())
    fail(sp, "zip lists must have equal lengths: " + std::to_string(values.size()) + " values here, " +
                 std::to_string(same_length_as->values.size()) + " in " +
                 quote(block + "." + same_length_as->param.path));
  for (std::size_t k = 0; k < values.size(); ++k) {
    check_value(ax.param, values[k], sp + "." + std::to_string(k));
    ax.values.push_back(values[k]);
  }
  return ax;
}

void SweepPlan::Impl::parse_grid(const nlohmann::json& g) {
  if (!g.is_object()) fail("grid", std::string("expected an object {path: [values]}, got ") + g.type_name());
  for (auto it = g.begin(); it != g.end(); ++it) {
    grid.push_back(parse_axis("grid", it.key(), it.value(), "a grid axis needs at least one value", nullptr));
    grid_size = checked_mul(grid_size, grid.back().values.size(), source);
  }
}

void SweepPlan::Impl::parse_zip(const nlohmann::json& z) {
  if (!z.is_object()) fail("zip", std::string("expected an object {path: [values]}, got ") + z.type_name());
  for (auto it = z.begin(); it != z.end(); ++it)
    zip.push_back(parse_axis("zip", it.key(), it.value(), "zip lists need at least one value",
                             zip.empty() ? nullptr : &zip.front()));
  if (zip.empty()) fail("zip", "empty: give at least one path");
  zip_rows = zip.front().values.size();
}

void SweepPlan::Impl::parse_random(const nlohmann::json& r, bool have_seed) {
  if (!r.is_object()) fail("random", std::string("expected an object, got ") + r.type_name());
  check_keys(r, "random", "random", source);
  sweep::Method method = sweep::Method::monte_carlo;
  if (r.contains("method")) {
    if (!r["method"].is_string()) fail("random.method", "expected a string");
    try {
      method = sweep::method_from_string(r["method"].get<std::string>(), "random.method");
    } catch (const InputError& e) {
      fail("", e.what());
    }
  }
  const bool morris = method == sweep::Method::morris;
  for (const char* k : {"trajectories", "levels", "groups"})
    if (!morris && r.contains(k))
      fail(std::string("random.") + k, "only with \"method\": \"morris\"");
  std::size_t samples = 0;
  sweep::MorrisOptions mo;
  if (morris) {
    // Morris counts trajectories r; each is k+1 runs
    if (r.contains("samples"))
      fail("random.samples", "morris takes `trajectories` (r, default 10), not samples: it runs r·(k+1) rows");
    samples = r.contains("trajectories") ? get_uint(r["trajectories"], "random.trajectories", source, 1, kMaxRunsHard)
                                         : 10;
    if (r.contains("levels")) {
      mo.levels = get_uint(r["levels"], "random.levels", source, 2, 1000);
      if (mo.levels % 2 != 0)
        fail("random.levels", "must be even (Δ = p/(2(p−1)) moves half the levels: Morris 1991), got " +
                                  std::to_string(mo.levels));
    }
  } else {
    if (!r.contains("samples")) fail("random.samples", "missing: the number of samples (> 0)");
    const auto& s = r["samples"];
    if (!s.is_number() || std::floor(s.get<double>()) != s.get<double>() || s.get<double>() <= 0)
      fail("random.samples", "must be a whole number > 0, got " + json_short(s));
    if (s.get<double>() > static_cast<double>(kMaxRunsHard)) fail("random.samples", "too large");
    samples = static_cast<std::size_t>(s.get<double>());
  }
  if (r.contains("seed")) {
    const auto rs = get_uint(r["seed"], "random.seed", source, 0);
    if (have_seed && rs != seed)
      fail("random.seed", "differs from the top-level `seed` (" + std::to_string(seed) +
                              "); they are the same seed, give one");
    seed = rs;
  }
  if (!r.contains("vary")) fail("random.vary", "missing: {path: distribution}");
  const auto& v = r["vary"];
  if (!v.is_object() || v.empty()) fail("random.vary", "expected a non-empty object {path: distribution}");
  std::size_t dims = 0;
  for (auto it = v.begin(); it != v.end(); ++it) {
    const std::string sp = "random.vary." + it.key();
    RandomParam rp{lookup(it.key(), sp), {}, dims};
    claim(it.key(), sp);
    const ParamInfo& info = *rp.param.info;
    bool vector = false;
    const std::size_t comps = components_of(info, at(resolved_base, it.key()), vector);
    const bool is_choice = it.value().is_object() && it.value().size() == 1 && it.value().contains("choice");
    if (!is_choice && !numeric_scalar(info.type) && !vector)
      fail(sp, quote(it.key()) + " is " + info.type_text() + ": only `choice` can vary it");
    if (!is_choice && comps == 0) fail(sp, quote(it.key()) + " is an empty list in the base scenario; nothing to vary");
    try {
      rp.dist = sweep::parse_distribution(it.value(), sp, comps, vector, info.type == ParamType::integer);
    } catch (const InputError& e) {
      fail("", e.what());
    }
    if (morris) {
      // the levels reach u = 0 and 1: a distribution without both bounds has no value there
      using K = sweep::Distribution::Kind;
      bool unbounded = rp.dist.kind == K::lognormal;
      if (rp.dist.kind == K::normal)
        for (std::size_t c = 0; c < rp.dist.components; ++c)
          unbounded = unbounded || std::isinf(rp.dist.lo[c]) || std::isinf(rp.dist.hi[c]);
      if (unbounded)
        fail(sp, std::string("morris levels reach the 0 and 1 quantiles: ") + rp.dist.kind_name() +
                     " without both bounds has none; use uniform, loguniform, choice or normal with truncate [lo, hi]");
    }
    if (is_choice)
      for (std::size_t k = 0; k < rp.dist.choices.size(); ++k)
        check_value(rp.param, rp.dist.choices[k], sp + ".choice." + std::to_string(k));
    dims += rp.dist.dims();
    random.push_back(std::move(rp));
  }
  if (morris && r.contains("groups")) {
    // Campolongo, Cariboni & Saltelli (2007): factors moved together; a path in
    // no group is a factor of its own. Factors in order of their first dimension.
    const auto& g = r["groups"];
    if (!g.is_object() || g.empty()) fail("random.groups", "expected a non-empty object {name: [random.vary paths]}");
    std::map<std::string, std::string> group_of;  // vary path -> group
    for (auto it = g.begin(); it != g.end(); ++it) {
      const std::string gp = "random.groups." + it.key();
      if (!it.value().is_array() || it.value().empty()) fail(gp, "expected a non-empty list of random.vary paths");
      if (v.contains(it.key()) && !(it.value().size() == 1 && it.value()[0] == it.key()))
        fail(gp, "a group's name must not be another random.vary path");
      for (std::size_t k = 0; k < it.value().size(); ++k) {
        const auto& e = it.value()[k];
        const std::string ep = gp + "." + std::to_string(k);
        if (!e.is_string()) fail(ep, std::string("expected a random.vary path, got ") + e.type_name());
        const std::string path = e.get<std::string>();
        if (!v.contains(path)) fail(ep, quote(path) + " is not in random.vary");
        if (group_of.count(path)) fail(ep, quote(path) + " is already in group " + quote(group_of[path]));
        group_of[path] = it.key();
      }
    }
    std::map<std::string, std::size_t> index;  // factor name -> index
    for (const auto& rp : random) {
      const auto gi = group_of.find(rp.param.path);
      const std::string factor = gi == group_of.end() ? rp.param.path : gi->second;
      const auto [fi, fresh] = index.emplace(factor, index.size());
      (void)fresh;
      for (std::size_t c = 0; c < rp.dist.dims(); ++c) mo.factor_of_dim.push_back(fi->second);
    }
    mo.factors = index.size();
  }
  if (morris && samples > kMaxRunsHard / ((mo.factors ? mo.factors : dims) + 1))
    fail("random.trajectories", "r(k+1) = " + std::to_string(samples) + " x " +
                                    std::to_string((mo.factors ? mo.factors : dims) + 1) + " rows: more than " +
                                    std::to_string(kMaxRunsHard) + " runs");
  try {
    design.emplace(method, dims, samples, seed, mo);
  } catch (const InputError& e) {
    fail("", e.what());
  }
}

// After the size: listed runs must exist.
void SweepPlan::Impl::parse_output(const nlohmann::json& o) {
  if (!o.is_object()) fail("output", std::string("expected an object, got ") + o.type_name());
  check_keys(o, "output", "output", source);
  if (o.contains("file")) output.file = file_name(o["file"], "output.file", source);
  if (!o.contains("trajectories")) return;
  const auto& t = o["trajectories"];
  if (!t.is_object()) fail("output.trajectories", "expected an object {runs, every}");
  check_keys(t, "output.trajectories", "output.trajectories", source);
  auto& sel = output.trajectories;
  if (t.contains("runs")) {
    const auto& rr = t["runs"];
    const std::string sp = "output.trajectories.runs";
    if (rr.is_string()) {
      const std::string s = rr.get<std::string>();
      if (s == "none") sel.kind = TrajectorySelection::Kind::none;
      else if (s == "failed") sel.kind = TrajectorySelection::Kind::failed;
      else if (s == "all") sel.kind = TrajectorySelection::Kind::all;
      else if (s.rfind("first:", 0) == 0 && s.size() > 6 &&
               std::all_of(s.begin() + 6, s.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
               s.size() < 6 + 19) {
        sel.kind = TrajectorySelection::Kind::first;
        sel.first = std::stoull(s.substr(6));
      } else {
        fail(sp, "expected \"none\", \"failed\", \"all\", \"first:K\" or a list of run indices, got " + json_short(rr));
      }
    } else if (rr.is_array()) {
      sel.kind = TrajectorySelection::Kind::list;
      for (std::size_t k = 0; k < rr.size(); ++k) {
        const auto idx = get_uint(rr[k], sp + "." + std::to_string(k), source, 0);
        if (idx >= size)
          fail(sp + "." + std::to_string(k),
               "run " + std::to_string(idx) + " does not exist (the sweep has " + std::to_string(size) + " runs)");
        sel.list.push_back(idx);
      }
      std::sort(sel.list.begin(), sel.list.end());
      sel.list.erase(std::unique(sel.list.begin(), sel.list.end()), sel.list.end());
    } else {
      fail(sp, std::string("expected a string or a list of run indices, got ") + rr.type_name());
    }
  }
  if (t.contains("every")) {
    const auto e = get_uint(t["every"], "output.trajectories.every", source, 1);
    if (e > 1000000) fail("output.trajectories.every", "too large");
    sel.every = static_cast<int>(e);
  }
}

// Every default filled in, base inlined, keys sorted: the stored spec and its hash.
void SweepPlan::Impl::make_canonical(const nlohmann::json& spec) {
  nlohmann::json c;
  c["name"] = name;
  if (!description.empty()) c["description"] = description;
  c["base"] = base;
  c["seed"] = seed;
  if (spec.contains("grid")) c["grid"] = spec["grid"];
  if (spec.contains("zip")) c["zip"] = spec["zip"];
  if (design && design->method() == sweep::Method::morris) {
    c["random"] = {{"trajectories", design->samples()},
                   {"levels", design->morris_levels()},
                   {"method", "morris"},
                   {"vary", spec["random"]["vary"]}};
    if (spec["random"].contains("groups")) c["random"]["groups"] = spec["random"]["groups"];
  } else if (design) {
    c["random"] = {{"samples", design->samples()},
                   {"method", sweep::to_string(design->method())},
                   {"vary", spec["random"]["vary"]}};
  }
  c["replicates"] = replicates;
  nlohmann::json traj;
  switch (output.trajectories.kind) {
    case TrajectorySelection::Kind::none: traj["runs"] = "none"; break;
    case TrajectorySelection::Kind::failed: traj["runs"] = "failed"; break;
    case TrajectorySelection::Kind::all: traj["runs"] = "all"; break;
    case TrajectorySelection::Kind::first: traj["runs"] = "first:" + std::to_string(output.trajectories.first); break;
    case TrajectorySelection::Kind::list: traj["runs"] = output.trajectories.list; break;
  }
  traj["every"] = output.trajectories.every;
  c["output"] = {{"file", output.file}, {"trajectories", traj}};
  c["fail_on_failed_runs"] = fail_on_failed;
  if (spec.contains("expect")) c["expect"] = spec["expect"];  // absent: the text (and hash) of older specs
  for (const auto& [key, parsed] : extensions) c[key] = spec[key];  // verbatim: the block's parser reads it again
  canonical_json = c;
  canonical = c.dump(2);
  hash = hex_fnv1a64(canonical);
}

// The blocks in the order their checks depend on: base before paths, the
// design before the size, the size before listed runs, all before the
// blocks of other layers (register_spec_block).
SweepPlan SweepPlan::from_json(const nlohmann::json& spec, const std::string& source_name,
                               const std::string& base_dir) {
  auto impl = std::make_shared<Impl>();
  Impl& m = *impl;
  m.source = source_name.empty() ? "<spec>" : source_name;
  if (!spec.is_object()) m.fail("", std::string("expected a JSON object (the sweep spec), got ") + spec.type_name());
  check_keys(spec, "", "", m.source);
  m.parse_names(spec);
  m.parse_base(spec, base_dir);
  m.check_list_indices(spec);
  // The seed: top level, or random.seed (the same seed; both must agree).
  const bool have_seed = spec.contains("seed");
  if (have_seed) m.seed = get_uint(spec["seed"], "seed", m.source, 0);
  if (spec.contains("grid")) m.parse_grid(spec["grid"]);
  if (spec.contains("zip")) m.parse_zip(spec["zip"]);
  if (spec.contains("random")) m.parse_random(spec["random"], have_seed);
  if (spec.contains("replicates")) m.replicates = get_uint(spec["replicates"], "replicates", m.source, 1);
  m.size = checked_mul(checked_mul(checked_mul(m.grid_size, m.zip_rows, m.source), m.design_rows(), m.source),
                       m.replicates, m.source);
  m.output.file = "results/" + m.name + ".h5";
  if (spec.contains("output")) m.parse_output(spec["output"]);
  if (spec.contains("fail_on_failed_runs")) {
    if (!spec["fail_on_failed_runs"].is_boolean()) m.fail("fail_on_failed_runs", "expected true or false");
    m.fail_on_failed = spec["fail_on_failed_runs"].get<bool>();
  }
  if (spec.contains("expect")) {
    const auto& e = spec["expect"];
    if (!e.is_array()) m.fail("expect", std::string("expected a list of expectations, got ") + e.type_name());
    for (std::size_t k = 0; k < e.size(); ++k) m.expect.push_back(m.parse_expectation(e[k], "expect." + std::to_string(k)));
  }
  for (const auto& [key, parse] : block_parsers())
    if (spec.contains(key)) m.extensions[key] = parse(spec[key], SpecContext(m));
  m.make_canonical(spec);

  SweepPlan plan;
  plan.impl_ = std::move(impl);
  return plan;
}

std::size_t SweepPlan::size() const { return impl_->size; }

PlannedRun SweepPlan::run(std::size_t index) const {
  const Impl& m = *impl_;
  if (index >= m.size)
    throw std::out_of_range("run " + std::to_string(index) + " of a sweep of " + std::to_string(m.size));
  PlannedRun r;
  r.index = index;
  r.seed = sweep::run_seed(m.seed, index);
  r.scenario = m.base;
  // i = ((g·Z + z)·S + s)·R + r, and g row-major over the grid (the first
  // sorted path slowest): mixed-radix digits, innermost first.
  std::size_t rest = index;
  const auto digit = [&rest](std::size_t radix) {
    const std::size_t d = rest % radix;
    rest /= radix;
    return d;
  };
  (void)digit(m.replicates);  // r: only the seed differs
  const std::size_t s = digit(m.design_rows());
  const std::size_t z = digit(m.zip_rows);
  std::vector<std::size_t> gi(m.grid.size());
  for (std::size_t k = m.grid.size(); k-- > 0;) gi[k] = digit(m.grid[k].values.size());
  for (std::size_t k = 0; k < m.grid.size(); ++k) {
    const auto& v = m.grid[k].values[gi[k]];
    m.set(r.scenario, m.grid[k].param, v);
    r.varied.emplace_back(m.grid[k].param.path, v);
  }
  for (const auto& ax : m.zip) {
    m.set(r.scenario, ax.param, ax.values[z]);
    r.varied.emplace_back(ax.param.path, ax.values[z]);
  }
  if (m.design) {
    const std::vector<double> u = m.design->point(s, r.seed);
    for (const auto& rp : m.random) {
      const nlohmann::json v = rp.dist.value(u.data() + rp.offset);
      m.set(r.scenario, rp.param, v);
      r.varied.emplace_back(rp.param.path, v);
    }
    if (m.design->method() == sweep::Method::saltelli) {
      r.varied.emplace_back("_saltelli.sample", m.design->saltelli_sample(s));
      r.varied.emplace_back("_saltelli.block", m.design->saltelli_block(s));
    }
    if (m.design->method() == sweep::Method::morris) {
      r.varied.emplace_back("_morris.trajectory", static_cast<std::int64_t>(m.design->morris_trajectory(s)));
      r.varied.emplace_back("_morris.step", static_cast<std::int64_t>(m.design->morris_step(s)));
      r.varied.emplace_back("_morris.factor", m.design->morris_factor(s));
      r.varied.emplace_back("_morris.direction", m.design->morris_direction(s));
    }
  }
  return r;
}

namespace {
std::string describe_run(const PlannedRun& r) {
  std::string s = "run " + std::to_string(r.index);
  std::string vals;
  for (const auto& [path, v] : r.varied) {
    if (path.empty() || path[0] == '_') continue;
    vals += (vals.empty() ? "" : ", ") + path + " = " + json_short(v);
  }
  return vals.empty() ? s : s + " (" + vals + ")";
}
}  // namespace

Scenario SweepPlan::scenario(std::size_t index) const {
  PlannedRun r = run(index);
  try {
    return scenario_from_json(r.scenario);
  } catch (const InputError& e) {
    throw InputError(e.path(), impl_->source + ": " + describe_run(r) + ": " + e.what(), InputError::Verbatim{});
  }
}

std::vector<std::string> SweepPlan::varied_paths() const {
  std::vector<std::string> v;
  for (const auto& a : impl_->grid) v.push_back(a.param.path);
  for (const auto& a : impl_->zip) v.push_back(a.param.path);
  for (const auto& a : impl_->random) v.push_back(a.param.path);
  return v;
}

void SweepPlan::validate_all(bool force) const {
  const Impl& m = *impl_;
  if (m.size > kMaxRunsWithoutForce && !force)
    fail(m.source, "", "the sweep expands to " + std::to_string(m.size) + " runs, more than " +
                           std::to_string(kMaxRunsWithoutForce) + "; pass --force to run it anyway");
  for (std::size_t i = 0; i < m.size; ++i) (void)scenario(i);
}

const std::string& SweepPlan::name() const { return impl_->name; }
const std::string& SweepPlan::canonical_text() const { return impl_->canonical; }
const std::string& SweepPlan::hash() const { return impl_->hash; }
std::uint64_t SweepPlan::seed() const { return impl_->seed; }
const OutputOptions& SweepPlan::output() const { return impl_->output; }
const std::string& SweepPlan::source() const { return impl_->source; }
const std::string& SweepPlan::description() const { return impl_->description; }
bool SweepPlan::fail_on_failed_runs() const { return impl_->fail_on_failed; }
const std::vector<Expectation>& SweepPlan::expectations() const { return impl_->expect; }
const SpecExtension* SweepPlan::extension(const std::string& key) const {
  const auto it = impl_->extensions.find(key);
  return it == impl_->extensions.end() ? nullptr : it->second.get();
}
const nlohmann::json& SweepPlan::canonical_json() const { return impl_->canonical_json; }

PlannedRun SweepPlan::run_at(std::size_t index, const std::vector<double>& unit) const {
  const Impl& m = *impl_;
  if (unit.size() != design_dims()) throw std::invalid_argument("run_at: not one unit coordinate per design dimension");
  PlannedRun r = run(index);
  for (const auto& rp : m.random) {
    const nlohmann::json v = rp.dist.value(unit.data() + rp.offset);
    m.set(r.scenario, rp.param, v);
    for (auto& [path, value] : r.varied)
      if (path == rp.param.path) value = v;
  }
  return r;
}

PlannedRun SweepPlan::with_values(PlannedRun r, const std::vector<std::pair<ScenarioKey, nlohmann::json>>& values) const {
  for (const auto& [key, value] : values) impl_->set(r.scenario, Param{key.path, key.info}, value);
  return r;
}

std::size_t SweepPlan::grid_size() const { return impl_->grid_size; }
std::size_t SweepPlan::zip_size() const { return impl_->zip_rows; }
std::size_t SweepPlan::design_rows() const { return impl_->design_rows(); }
std::size_t SweepPlan::replicates() const { return impl_->replicates; }
std::size_t SweepPlan::design_dims() const { return impl_->design ? impl_->design->dims() : 0; }
std::string SweepPlan::design_method() const {
  return impl_->design ? sweep::to_string(impl_->design->method()) : "";
}

}  // namespace slung::sweep
