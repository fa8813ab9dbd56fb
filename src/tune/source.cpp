// A tuning file's rows as a sweep source (include/slung/tune/source.hpp).
#include <slung/tune/source.hpp>
#include <slung/tune/spec.hpp>

#include <algorithm>

namespace slung::tune {

sweep::SweepSource tuning_source(const sweep::SweepPlan& plan, const std::vector<std::vector<double>>& xs,
                                 const std::vector<double>* oos_x) {
  std::shared_ptr<const ExpandedPlan> oos;
  if (oos_x) oos = std::make_shared<ExpandedPlan>(sweep::SweepPlan::from_json(out_of_sample_spec(plan), plan.source()));
  return tuning_source(std::make_shared<ExpandedPlan>(plan), xs, oos, oos_x);
}

ExpandedPlan::ExpandedPlan(const sweep::SweepPlan& p) : plan(p) {
  runs.reserve(plan.size());
  for (std::size_t i = 0; i < plan.size(); ++i) runs.push_back(plan.run(i));
}

sweep::SweepSource tuning_source(std::shared_ptr<const ExpandedPlan> inner, const std::vector<std::vector<double>>& xs,
                                 std::shared_ptr<const ExpandedPlan> oos, const std::vector<double>* oos_x) {
  sweep::SweepSource s = sweep::source_from_plan(inner->plan);
  const TuneSpec& inner_tune = *tune_spec(inner->plan);
  const std::size_t n_inner = inner->runs.size(), n_search = n_inner * xs.size();
  // Row i → (the plan it comes from, its run there, the decision values).
  struct Rows {
    std::shared_ptr<const ExpandedPlan> inner, oos;
    std::vector<std::vector<double>> xs;
    std::vector<double> oos_x;
    std::size_t n_inner, n_search;
    const TuneSpec* inner_tune;
    const TuneSpec* oos_tune;
    const sweep::PlannedRun& planned(std::size_t i) const {
      return i < n_search ? inner->runs[i % n_inner] : oos->runs.at(i - n_search);
    }
    sweep::PlannedRun run(std::size_t i) const {
      return i < n_search ? with_values(inner->plan, *inner_tune, planned(i), xs[i / n_inner])
                          : with_values(oos->plan, *oos_tune, planned(i), oos_x);
    }
  };
  if (!oos_x) oos = nullptr;
  auto rows = std::make_shared<Rows>(Rows{inner, oos, xs, oos_x ? *oos_x : std::vector<double>{}, n_inner, n_search,
                                          &inner_tune, oos ? tune_spec(oos->plan) : nullptr});
  s.size = n_search + (oos ? oos->runs.size() : 0);
  s.scenario = [rows](std::size_t i) { return scenario_from_json(rows->run(i).scenario); };
  s.seed = [rows](std::size_t i) { return rows->planned(i).seed; };
  s.extra_params = [rows](std::size_t i) { return rows->planned(i).varied_object(); };
  for (const TuneVariable& v : inner_tune.vary) s.varied.push_back(v.path);
  return s;
}

std::optional<sweep::SweepSource> tuning_file_source(const sweep::SweepPlan& plan, const io::ResultsReader& reader) {
  const TuneSpec* t = tune_spec(plan);
  if (!t) return std::nullopt;
  std::vector<std::vector<double>> columns;
  for (const TuneVariable& v : t->vary) columns.push_back(reader.numeric_column("/tune/x/" + v.path));
  std::vector<std::vector<double>> xs(columns.empty() ? 0 : columns[0].size());
  for (std::size_t c = 0; c < xs.size(); ++c)
    for (const auto& col : columns) xs[c].push_back(col[c]);
  const std::vector<double> sample = reader.numeric_column("/tune/sample");
  const std::vector<double> candidate = reader.numeric_column("/tune/candidate");
  const auto first_oos = std::find(sample.begin(), sample.end(), 1.0);
  if (first_oos == sample.end()) return tuning_source(plan, xs);
  const auto best = static_cast<std::size_t>(candidate.at(static_cast<std::size_t>(first_oos - sample.begin())));
  return tuning_source(plan, xs, &xs.at(best));
}

}  // namespace slung::tune
