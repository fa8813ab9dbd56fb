// The `boundary` block of a sweep spec (include/slung/boundary/boundary.hpp),
// parsed on what the sweep layer parsed of the rest (sweep::SpecContext), and
// the search itself on ok/failed answers (Search).
#include <slung/boundary/boundary.hpp>

#include <slung/json_input.hpp>
#include <slung/number_text.hpp>
#include <slung/scenario_schema.hpp>
#include <slung/sweep/spec_keys.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace slung::boundary {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Scan values: at most this many per point (a finer scan is a grid, not a search).
constexpr std::size_t kMaxScan = 10000;

std::string quote(const std::string& s) { return "`" + shorten(s) + "`"; }
std::string json_short(const nlohmann::json& v) { return shorten(v.dump(), 60); }

FailCondition parse_fails(const nlohmann::json& f, const sweep::SpecContext& plan) {
  FailCondition c;
  if (f.is_string()) {
    if (f != "status") plan.fail("boundary.fails", "expected \"status\" or {metric, above | below}, got " + json_short(f));
    return c;
  }
  if (!f.is_object()) plan.fail("boundary.fails", "expected \"status\" or {metric, above | below}, got " + json_short(f));
  plan.check_keys(f, "boundary.fails", "boundary.fails");
  c.metric = plan.metric(f, "boundary.fails");
  if (c.metric == "failure_rate")
    plan.fail("boundary.fails.metric", "a run fails or not: failure_rate is a share of runs, not a run's metric");
  for (const char* side : {"above", "below"}) {
    if (!f.contains(side)) continue;
    const double v = stats::number_at(f, side, "boundary.fails", plan.source());
    (std::string(side) == "above" ? c.above : c.below) = v;
    (std::string(side) == "above" ? c.has_above : c.has_below) = true;
  }
  if (!c.has_above && !c.has_below)
    plan.fail("boundary.fails", "give `above` (the run fails when the metric is above it) or `below`");
  if (c.has_above && c.has_below && !(c.below < c.above))
    plan.fail("boundary.fails", "`below` " + format_number(c.below) + " must be less than `above` " + format_number(c.above) +
                                    " (else every run fails)");
  return c;
}

std::shared_ptr<const sweep::SpecExtension> parse_boundary(const nlohmann::json& b, const sweep::SpecContext& plan) {
  if (!b.is_object()) plan.fail("boundary", std::string("expected an object {axis, range, tolerance, ...}, got ") + b.type_name());
  plan.check_keys(b, "boundary", "boundary");
  auto parsed = std::make_shared<BoundarySpec>();
  BoundarySpec& s = *parsed;
  if (!b.contains("axis")) plan.fail("boundary.axis", "missing: the scenario path to search along, e.g. \"plant.load.mass\"");
  if (!b["axis"].is_string()) plan.fail("boundary.axis", "expected a scenario path (a string), got " + json_short(b["axis"]));
  const std::string axis = b["axis"].get<std::string>();
  s.axis = plan.key(axis, "boundary.axis");
  const ParamType type = s.axis.info->type;
  if (type != ParamType::number && type != ParamType::null_or_number && type != ParamType::auto_or_number)
    plan.fail("boundary.axis", quote(axis) + " is " + s.axis.info->type_text() + ": the axis is a real number");
  if (const std::string u = plan.varied_overlapping(axis); !u.empty())
    plan.fail("boundary.axis", quote(axis) + " is also varied by the other designs (as " + quote(u) +
                                   "): they give the points the search runs at, the axis is searched at each");

  if (!b.contains("range")) plan.fail("boundary.range", "missing: [low, high] of the axis");
  const auto& r = b["range"];
  if (!r.is_array() || r.size() != 2 || !r[0].is_number() || !r[1].is_number() || !std::isfinite(r[0].get<double>()) ||
      !std::isfinite(r[1].get<double>()))
    plan.fail("boundary.range", "expected [low, high], two finite numbers, got " + json_short(r));
  s.lo = r[0].get<double>();
  s.hi = r[1].get<double>();
  if (!(s.lo < s.hi)) plan.fail("boundary.range", "low must be below high, got " + json_short(r));

  if (!b.contains("tolerance")) plan.fail("boundary.tolerance", "missing: the widest bracket the answer may have, in the axis' units");
  s.tolerance = stats::number_at(b, "tolerance", "boundary", plan.source());
  if (!(s.tolerance > 0) || !(s.tolerance < s.hi - s.lo))
    plan.fail("boundary.tolerance", "must be > 0 and below the range's width " + format_number(s.hi - s.lo) + ", got " +
                                        json_short(b["tolerance"]));
  // Default scan: 21 values, or as many as the tolerance allows if fewer.
  const double intervals = std::floor((s.hi - s.lo) / s.tolerance);
  s.scan = std::min<std::size_t>(21, static_cast<std::size_t>(intervals) + 1);
  if (b.contains("scan")) s.scan = plan.whole_number(b["scan"], "boundary.scan", 2, kMaxScan);
  if (b.contains("fails")) s.fails = parse_fails(b["fails"], plan);

  // Both ends must make valid scenarios, so no run of the search is refused at run time.
  for (const double end : {s.lo, s.hi}) {
    nlohmann::json trial = plan.base();
    plan.set(trial, s.axis, end);
    try {
      (void)scenario_from_json(trial);
    } catch (const InputError& e) {
      plan.fail("boundary.range", "the scenario with " + axis + " = " + format_number(end) + " is invalid: " + e.what());
    }
  }
  // The runs are chosen to straddle failures: a share of failed runs among them says nothing.
  if (plan.fail_on_failed_runs())
    plan.fail("fail_on_failed_runs", "a boundary search's runs are chosen to straddle the failures: their failed runs "
                                     "are its answer, not a verdict");
  for (const sweep::Expectation& e : plan.expectations())
    if (e.is_failure_rate())
      plan.fail(e.spec_path, "a boundary search's runs are chosen to straddle the failures: a failure rate over them "
                             "means nothing (run the design without `boundary` to bound it)");
  const double most = double(plan.size()) * (double(s.scan) + double(s.scan - 1) * double(s.bisection_steps()));
  if (most > double(sweep::kMaxRunsWithoutForce))
    plan.fail("boundary.scan", "the search could take " + format_number(most) + " runs (points x (scan + (scan - 1) x " +
                                   std::to_string(s.bisection_steps()) + " bisection steps)), more than " +
                                   std::to_string(sweep::kMaxRunsWithoutForce));
  return parsed;
}

void add_table(sweep::SpecTable& t) {
  using nlohmann::json;
  t.add("boundary.fails", {{"description", "the run fails when its status is not ok or the metric is beyond the threshold"}},
        {t.key("expect.*", "metric"),
         {"above", {{"type", "number"}, {"description", "the run fails when the metric is above this (or not a number)"}}},
         {"below", {{"type", "number"}, {"description", "the run fails when the metric is below this (or not a number)"}}}});
  json axis = sweep::SpecTable::path_ref();
  axis["description"] = "a real scenario key not varied by grid, zip or random";
  t.add("boundary",
        {{"description",
          "`slung run`: a failure-boundary search along one axis at every point of the other designs: a scan, then a "
          "bisection of every ok/failed change to the tolerance."},
         {"required", json::array({"axis", "range", "tolerance"})}},
        {{"axis", axis},
         {"range", {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2},
                    {"description", "[low, high] of the axis, low < high"}}},
         {"tolerance", {{"type", "number"}, {"exclusiveMinimum", 0},
                        {"description", "the widest final bracket, in the axis' units"}}},
         {"scan", {{"type", "integer"}, {"minimum", 2}, {"maximum", kMaxScan},
                   {"description", "evenly spaced scan values, both ends included (default 21, fewer when the "
                                   "tolerance is coarser); changes between scan values closer than this are not seen"}}},
         {"fails", {{"oneOf", json::array({{{"const", "status"}}, t.block("boundary.fails").object_schema()})},
                    {"default", "status"}}}});
}

const bool registered = [] {
  sweep::register_spec_block("boundary", parse_boundary);
  sweep::register_spec_table("boundary", add_table);
  return true;
}();

}  // namespace

std::string FailCondition::text() const {
  std::string s = "status not ok";
  if (has_above) s += " or " + metric + " > " + format_number(above);
  if (has_below) s += " or " + metric + " < " + format_number(below);
  if (!metric.empty()) s += " (or not a number)";
  return s;
}

bool FailCondition::fails(const io::ResultRow& row, const io::Columns& columns) const {
  if (row.status != RunStatus::ok) return true;
  if (metric.empty()) return false;
  const bool uub = metric.rfind("uub.", 0) == 0;
  const std::string name = uub ? metric.substr(4) : metric;
  const auto& list = uub ? columns.uub : columns.metrics;
  const auto& values = uub ? row.uub : row.metrics;
  for (std::size_t k = 0; k < list.size() && k < values.size(); ++k)
    if (list[k].name == name) {
      const double v = values[k];
      return std::isnan(v) || (has_above && v > above) || (has_below && v < below);
    }
  return true;  // the column is missing: no evidence the run held
}

std::size_t BoundarySpec::bisection_steps() const {
  std::size_t n = 0;
  for (double w = (hi - lo) / double(scan - 1); w > tolerance; w /= 2) ++n;
  return n;
}

double BoundarySpec::scan_value(std::size_t k) const {
  return k + 1 == scan ? hi : lo + double(k) * (hi - lo) / double(scan - 1);
}

const BoundarySpec* boundary_spec(const sweep::SweepPlan& plan) {
  (void)registered;
  return dynamic_cast<const BoundarySpec*>(plan.extension("boundary"));
}

std::size_t max_runs(const sweep::SweepPlan& plan) {
  const BoundarySpec* b = boundary_spec(plan);
  if (!b) return plan.size();
  return plan.size() * (b->scan + (b->scan - 1) * b->bisection_steps());
}

// ------------------------------------------------------------------ Search

Search::Search(std::size_t points, double lo, double hi, std::size_t scan, double tolerance)
    : points_(points), scan_(scan), lo_(lo), hi_(hi), tolerance_(tolerance), scanned_(points), open_(points),
      runs_(points, 0) {
  if (scan < 2 || !(lo < hi) || !(tolerance > 0)) throw std::invalid_argument("Search: scan >= 2, lo < hi, tolerance > 0");
}

std::vector<Probe> Search::next() {
  asked_.clear();
  if (round_ == 0) {
    for (std::size_t p = 0; p < points_; ++p)
      for (std::size_t k = 0; k < scan_; ++k)
        asked_.push_back({p, k + 1 == scan_ ? hi_ : lo_ + double(k) * (hi_ - lo_) / double(scan_ - 1), 0});
    return asked_;
  }
  for (std::size_t p = 0; p < points_; ++p)
    for (const Open& o : open_[p])
      if (std::fabs(o.failed - o.ok) > tolerance_) asked_.push_back({p, 0.5 * (o.ok + o.failed), 1});
  return asked_;
}

void Search::tell(const std::vector<bool>& failed) {
  if (failed.size() != asked_.size()) throw std::invalid_argument("Search::tell: one answer per probe");
  if (round_ == 0) {
    for (std::size_t i = 0; i < asked_.size(); ++i) {
      scanned_[asked_[i].point].emplace_back(asked_[i].value, failed[i]);
      ++runs_[asked_[i].point];
    }
    for (std::size_t p = 0; p < points_; ++p) {
      const auto& s = scanned_[p];
      for (std::size_t k = 0; k + 1 < s.size(); ++k)
        if (s[k].second != s[k + 1].second)
          open_[p].push_back(s[k].second ? Open{p, s[k + 1].first, s[k].first} : Open{p, s[k].first, s[k + 1].first});
    }
  } else {
    std::size_t i = 0;
    for (std::size_t p = 0; p < points_; ++p)
      for (Open& o : open_[p]) {
        if (!(std::fabs(o.failed - o.ok) > tolerance_)) continue;
        const double m = asked_.at(i).value;
        (failed[i] ? o.failed : o.ok) = m;
        scanned_[p].emplace_back(m, failed[i]);
        ++runs_[p];
        ++i;
      }
  }
  ++round_;
  asked_.clear();
}

bool Search::done() const {
  if (round_ == 0) return false;
  for (const auto& opens : open_)
    for (const Open& o : opens)
      if (std::fabs(o.failed - o.ok) > tolerance_) return false;
  return true;
}

std::vector<PointResult> Search::results() const {
  std::vector<PointResult> out(points_);
  for (std::size_t p = 0; p < points_; ++p) {
    PointResult& r = out[p];
    r.runs = runs_[p];
    r.changes = open_[p].size();
    for (const Open& o : open_[p])
      r.brackets.push_back(o.ok < o.failed ? Bracket{o.ok, o.failed, 1} : Bracket{o.failed, o.ok, -1});
    r.first_failed = kNaN;
    for (const auto& [v, f] : scanned_[p])
      if (f && !(v >= r.first_failed)) r.first_failed = v;
    r.last_ok = kNaN;
    for (const auto& [v, f] : scanned_[p])
      if (!f && (std::isnan(r.first_failed) || v < r.first_failed) && !(v <= r.last_ok)) r.last_ok = v;
  }
  return out;
}

}  // namespace slung::boundary
