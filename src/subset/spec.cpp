// The `subset` block of a sweep spec (include/slung/subset/spec.hpp).
#include <slung/subset/spec.hpp>
#include <slung/subset/subset.hpp>

#include <slung/json_input.hpp>
#include <slung/sweep/spec_keys.hpp>

#include <boost/math/distributions/normal.hpp>

#include <cmath>
#include <limits>
#include <memory>

namespace slung::subset {

namespace {

std::string json_short(const nlohmann::json& v) { return shorten(v.dump(), 60); }

std::shared_ptr<const sweep::SpecExtension> parse_subset(const nlohmann::json& b, const sweep::SpecContext& plan) {
  if (!b.is_object()) plan.fail("subset", std::string("expected an object {fails, p0, max_levels}, got ") + b.type_name());
  plan.check_keys(b, "subset", "subset");
  auto parsed = std::make_shared<SubsetSpec>();
  SubsetSpec& s = *parsed;
  // The design: continuous distributions of `random.vary`, and nothing else varied.
  if (plan.design_samples() == 0)
    plan.fail("subset", "needs a `random` design: its `vary` distributions are what the simulation samples, its "
                        "`samples` the samples per level");
  if (plan.design_method() != "monte_carlo")
    plan.fail("random.method", "a subset simulation draws its own points (Markov chains): the method must be "
                               "monte_carlo (the default), got " + plan.design_method());
  if (plan.size() != plan.design_samples())
    plan.fail("subset", "a subset simulation estimates one failure probability: no `grid`, `zip` or `replicates` "
                        "beside it (one spec per condition)");
  for (const auto& [path, d] : plan.random_vary()) {
    if (d->kind == sweep::Distribution::Kind::choice || d->integer)
      plan.fail("random.vary." + path, std::string("a subset simulation needs continuous parameters (its Markov "
                                                   "chains move by small steps), got ") +
                                           (d->integer ? "an integer parameter" : "a choice"));
    s.dims += d->dims();
  }
  if (plan.has_expectations())
    plan.fail("expect", "the rows of a subset simulation are not i.i.d. samples: statistics over them mean "
                        "nothing; the result is the failure probability (/subset)");
  if (plan.fail_on_failed_runs())
    plan.fail("fail_on_failed_runs", "a subset simulation looks for failed runs: they cannot fail the command");

  if (!b.contains("fails")) plan.fail("subset.fails", "missing: {metric, above} or {metric, below}");
  const auto& f = b["fails"];
  if (!f.is_object()) plan.fail("subset.fails", "expected an object {metric, above} or {metric, below}, got " + json_short(f));
  plan.check_keys(f, "subset.fails", "subset.fails");
  s.metric = plan.metric(f, "subset.fails");
  if (s.metric == "failure_rate")
    plan.fail("subset.fails.metric", "a margin is a metric of each run (failure_rate is a share of runs; a failed "
                                     "run counts as failing anyway)");
  // The words of a boundary's `fails`: the side on which the run fails (a margin needs one side).
  if (f.contains("above") == f.contains("below"))
    plan.fail("subset.fails", "give exactly one of `above` (fails at metric >= above) or `below` (fails at metric <= below)");
  s.upper = f.contains("above");
  s.bound = stats::number_at(f, s.upper ? "above" : "below", "subset.fails", plan.source());
  if (!std::isfinite(s.bound)) plan.fail(std::string("subset.fails.") + (s.upper ? "above" : "below"), "must be finite");

  s.settings.samples_per_level = plan.design_samples();
  s.settings.seed = plan.seed();
  if (b.contains("p0")) {
    s.settings.p0 = stats::number_at(b, "p0", "subset", plan.source());
    if (!(s.settings.p0 > 0.0 && s.settings.p0 <= 0.5))
      plan.fail("subset.p0", "must be in (0, 0.5], got " + json_short(b["p0"]));
  }
  const double nc = s.settings.p0 * double(s.settings.samples_per_level);
  if (std::fabs(nc - std::round(nc)) > 1e-9 * std::max(1.0, nc) || std::llround(nc) < 1)
    plan.fail("subset.p0", "p0 x random.samples (" + json_short(s.settings.p0) + " x " +
                               std::to_string(s.settings.samples_per_level) +
                               ", the seeds of each level) must be a whole number >= 1");
  if (b.contains("max_levels")) s.settings.max_levels = plan.whole_number(b["max_levels"], "subset.max_levels", 1, 50);
  if (b.contains("proposal_std")) {
    s.settings.proposal_std = stats::number_at(b, "proposal_std", "subset", plan.source());
    if (!(s.settings.proposal_std > 0.0 && s.settings.proposal_std <= 10.0))
      plan.fail("subset.proposal_std", "must be in (0, 10], got " + json_short(b["proposal_std"]));
  }
  if (max_runs(s.settings) > sweep::kMaxRunsWithoutForce)
    plan.fail("subset", "the simulation could take " + std::to_string(max_runs(s.settings)) + " runs, more than " +
                            std::to_string(sweep::kMaxRunsWithoutForce));
  const std::string why = check(s.settings, s.dims);
  if (!why.empty()) plan.fail("subset", why);
  return parsed;
}

void add_table(sweep::SpecTable& t) {
  using nlohmann::json;
  json metric = t.key("expect.*", "metric").schema;
  t.add("subset.fails",
        {{"description", "when a run fails: its metric at or beyond the bound (margin g = above - metric, or "
                         "metric - below; failure g <= 0), or its status not ok"}},
        {{"metric", metric},
         {"above", {{"type", "number"}, {"description", "fails at metric >= above"}}},
         {"below", {{"type", "number"}, {"description", "fails at metric <= below"}}}});
  t.add("subset",
        {{"description",
          "Subset simulation (Au & Beck 2001) of a rare failure probability over `random.vary` (monte_carlo, "
          "continuous distributions; random.samples runs per level, the spec's seed); no grid, zip, replicates "
          "or expect beside it."},
         {"required", json::array({"fails"})}},
        {{"fails", t.block("subset.fails").object_schema()},
         {"p0", {{"type", "number"}, {"exclusiveMinimum", 0}, {"maximum", 0.5}, {"default", 0.1},
                 {"description", "conditional probability of each intermediate level; p0 x random.samples whole"}}},
         {"max_levels", {{"type", "integer"}, {"minimum", 1}, {"maximum", 50}, {"default", 10},
                         {"description", "levels at most, the first (plain Monte Carlo) included"}}},
         {"proposal_std", {{"type", "number"}, {"exclusiveMinimum", 0}, {"maximum", 10}, {"default", 1},
                           {"description", "standard deviation of the modified Metropolis proposal, per "
                                           "standard-normal coordinate"}}}});
}

// The `subset` block and the rows of subset files are this layer's: registered
// before main() runs. Every reader of the block calls subset_spec(), so the
// linker keeps this file.
const bool registered = [] {
  sweep::register_spec_block("subset", parse_subset);
  sweep::register_spec_table("subset", add_table);
  sweep::register_file_source(subset_file_source);
  return true;
}();

}  // namespace

const SubsetSpec* subset_spec(const sweep::SweepPlan& plan) {
  (void)registered;
  return dynamic_cast<const SubsetSpec*>(plan.extension("subset"));
}

std::string SubsetSpec::fails_text() const {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", bound);
  return metric + (upper ? " >= " : " <= ") + buf + " or a run not ok";
}

double margin(const SubsetSpec& s, const io::ResultRow& row, const io::Columns& cols) {
  if (row.status != RunStatus::ok) return -std::numeric_limits<double>::infinity();
  const bool uub = s.metric.rfind("uub.", 0) == 0;
  const std::string name = uub ? s.metric.substr(4) : s.metric;
  const auto& list = uub ? cols.uub : cols.metrics;
  const auto& values = uub ? row.uub : row.metrics;
  for (std::size_t k = 0; k < list.size() && k < values.size(); ++k)
    if (list[k].name == name) return s.upper ? s.bound - values[k] : values[k] - s.bound;
  return std::numeric_limits<double>::quiet_NaN();
}

std::vector<double> unit_point(const std::vector<double>& u) {
  static const boost::math::normal_distribution<double> phi;
  std::vector<double> out(u.size());
  for (std::size_t k = 0; k < u.size(); ++k) out[k] = boost::math::cdf(phi, u[k]);  // the quantile clamps 0 and 1
  return out;
}

}  // namespace slung::subset
