// Expectations on a finished file, and two files compared (include/slung/sweep/gate.hpp).
#include <slung/scenario_schema.hpp>
#include <slung/sweep/gate.hpp>
#include <slung/number_text.hpp>
#include <slung/sweep/statistics.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace slung::sweep {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

[[noreturn]] void fail(const std::string& file, const std::string& path, const std::string& msg) {
  throw InputError::in(file, path, msg);
}

// One column at a time, never all rows: a million-run file stays cheap to check.
std::vector<double> metric_values(const io::ResultsReader& file, const std::string& metric) {
  const bool uub = metric.rfind("uub.", 0) == 0;
  return file.numeric_column(uub ? "/uub/" + metric.substr(4) : "/metrics/" + metric);
}

std::vector<RunStatus> statuses(const io::ResultsReader& file) {
  std::vector<RunStatus> out;
  for (double v : file.numeric_column("/status")) out.push_back(static_cast<RunStatus>(static_cast<int>(v)));
  return out;
}

std::vector<std::uint64_t> run_indices(const io::ResultsReader& file) {
  std::vector<std::uint64_t> out;
  for (double v : file.numeric_column("/run")) out.push_back(static_cast<std::uint64_t>(v));
  return out;
}

std::vector<std::string> column_names(const io::Columns& cols) {
  std::vector<std::string> names;
  for (const auto& c : cols.metrics) names.push_back(c.name);
  for (const auto& c : cols.uub) names.push_back("uub." + c.name);
  return names;
}

bool has_column(const io::Columns& cols, const std::string& metric) {
  const std::vector<std::string> names = column_names(cols);
  return std::find(names.begin(), names.end(), metric) != names.end();
}

// Values of the runs with a finite value (the distribution shift ignores NaN).
std::vector<double> finite(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  return v;
}

// Why a bound on the upper confidence limit failed, and how many runs would
// pass it if failures went on at the observed rate.
std::string confidence_message(const ExpectationResult& res, const Expectation& x) {
  const std::string pct = format_number(100.0 * x.confidence) + "%";
  std::string m = std::to_string(res.failures) + " of " + std::to_string(res.runs) + " runs failed (rate " +
                  format_number(res.rate) + "): the upper " + pct + " confidence limit " + format_number(res.value) + " is not " +
                  x.bound.text();
  const double need = stats::runs_needed(res.failures, res.runs, x.bound.max, x.confidence);
  if (std::isinf(need))
    return m + "; the observed rate is not below " + format_number(x.bound.max) + ": more runs would not make it pass";
  char n[32];
  std::snprintf(n, sizeof n, "%.0f", need);
  return m + "; at the observed rate " + (res.failures == 0 ? "(no failure) " : "") + "it needs at least " + n +
         " runs" + (res.failures == 0 ? " (n >= ln(1 - confidence) / ln(1 - max))" : "");
}

}  // namespace

std::vector<double> param_values(const io::ResultsReader& file, const std::string& path, const std::string& what) {
  const std::vector<std::string> names = file.param_names();
  std::string dataset = path;
  std::size_t element = 0;
  bool is_element = false;
  if (!std::binary_search(names.begin(), names.end(), path)) {
    const auto dot = path.rfind('.');
    const bool index_tail = dot != std::string::npos && dot + 1 < path.size() &&
                            path.find_first_not_of("0123456789", dot + 1) == std::string::npos;
    if (!index_tail || !std::binary_search(names.begin(), names.end(), path.substr(0, dot)))
      fail(file.path(), what, "the file has no /params column `" + path + "`");
    dataset = path.substr(0, dot);
    element = std::stoul(path.substr(dot + 1));
    is_element = true;
  }
  const std::vector<std::size_t> shape = file.shape("/params/" + dataset);
  const std::size_t width = shape.size() > 1 ? shape[1] : 1;
  if ((width > 1) != is_element || element >= width)
    fail(file.path(), what, "/params/" + dataset + " has " + std::to_string(width) + " column(s): `" + path +
                                "` does not name one number per run");
  std::vector<double> all;
  try {
    all = file.numeric_column("/params/" + dataset);
  } catch (const std::exception&) {
    fail(file.path(), what, "/params/" + dataset + " is not numeric");
  }
  std::vector<double> out(shape.empty() ? 0 : shape[0]);
  for (std::size_t r = 0; r < out.size(); ++r) out[r] = all[r * width + element];
  return out;
}

std::vector<ExpectationResult> evaluate_expectations(const io::ResultsReader& file,
                                                     const std::vector<Expectation>& expectations) {
  const std::vector<RunStatus> status = statuses(file);
  std::vector<ExpectationResult> out;
  for (const Expectation& x : expectations) {
    ExpectationResult res;
    res.expectation = x;
    std::vector<bool> selected(status.size(), true);
    for (std::size_t r = 0; r < status.size(); ++r)
      if (x.ok_runs_only && status[r] != RunStatus::ok) selected[r] = false;
    for (const ParamRange& w : x.where) {
      const std::vector<double> v = param_values(file, w.path, x.spec_path + ".where." + w.path);
      for (std::size_t r = 0; r < status.size(); ++r)
        if (!w.range.holds(v[r])) selected[r] = false;
    }
    std::vector<double> column;
    if (!x.is_failure_rate()) {
      if (!has_column(file.columns(), x.metric))
        fail(file.path(), x.spec_path + ".metric", "the file has no metric column `" + x.metric + "`");
      column = metric_values(file, x.metric);
    }
    std::vector<double> values;
    std::vector<RunStatus> picked;
    for (std::size_t r = 0; r < status.size(); ++r) {
      if (!selected[r]) continue;
      ++res.runs;
      picked.push_back(status[r]);
      if (!column.empty()) {
        values.push_back(column[r]);
        res.nan_runs += std::isnan(column[r]);
      }
    }
    if (x.is_failure_rate()) {
      res.failures = stats::failures(picked);
      res.rate = stats::failure_rate(picked);
      const double done = double(stats::runs_done(picked));
      res.value = x.confidence > 0.0 ? stats::upper_limit(double(res.failures), done, x.confidence) : res.rate;
    } else {
      res.value = x.statistic(values);
    }
    res.passed = x.bound.holds(res.value);
    if (res.runs == 0)
      res.message = "no run is selected (where/runs): nothing to check, which is not a pass";
    else if (res.nan_runs > 0)
      res.message = std::to_string(res.nan_runs) + " of " + std::to_string(res.runs) +
                    " runs have no value (NaN: failed runs?); give \"runs\": \"ok\" to take only ok runs";
    else if (!res.passed && x.confidence > 0.0)
      res.message = confidence_message(res, x);
    else if (!res.passed)
      res.message = "value " + format_number(res.value) + " is not " + x.bound.text();
    out.push_back(std::move(res));
  }
  return out;
}

bool Comparison::within() const {
  if (!status_changed_runs.empty()) return false;
  return std::all_of(metrics.begin(), metrics.end(), [](const MetricComparison& m) { return m.beyond.empty(); });
}

Comparison compare_files(const io::ResultsReader& now, const io::ResultsReader& baseline,
                         const CompareOptions& o) {
  if (!(o.rtol >= 0.0)) throw InputError("--rtol", "must be >= 0");
  if (!(o.atol >= 0.0)) throw InputError("--atol", "must be >= 0");
  const io::FileInfo& a = now.info();
  const io::FileInfo& b = baseline.info();
  const std::string both = now.path() + " and " + baseline.path();
  auto refuse = [&](const std::string& why) {
    throw InputError("", "cannot compare " + both + ": " + why, InputError::Verbatim{});
  };
  const std::vector<std::uint64_t> ra = run_indices(now), rb = run_indices(baseline);
  Comparison c;
  c.runs = ra.size();
  if (ra.size() != rb.size())
    refuse("they hold different runs (" + std::to_string(ra.size()) + " vs " + std::to_string(rb.size()) + " rows)");
  for (std::size_t r = 0; r < ra.size(); ++r)
    if (ra[r] != rb[r])
      refuse("row " + std::to_string(r) + " is run " + std::to_string(ra[r]) + " in one, run " +
             std::to_string(rb[r]) + " in the other");
  if (a.spec_hash == b.spec_hash) {
    c.matched_by = "spec hash";
  } else {
    const std::string specs = "different specs (hash " + a.spec_hash + " vs " + b.spec_hash + ") and ";
    if (a.varied_params != b.varied_params)
      refuse(specs + "different varied parameters");
    for (const std::string& p : a.varied_params) {
      if (io::is_design_bookkeeping(p)) continue;
      const std::vector<double> x = param_values(now, p, "varied parameter " + p);
      const std::vector<double> y = param_values(baseline, p, "varied parameter " + p);
      for (std::size_t r = 0; r < x.size(); ++r)
        if (!(x[r] == y[r] || (std::isnan(x[r]) && std::isnan(y[r]))))
          refuse(specs + "`" + p + "` differs at run " + std::to_string(ra[r]) + " (" + format_number(x[r]) + " vs " +
                 format_number(y[r]) + ")");
    }
    c.matched_by = "varied parameters";
  }

  const std::vector<RunStatus> sa = statuses(now), sb = statuses(baseline);
  for (std::size_t r = 0; r < ra.size(); ++r)
    if (sa[r] != sb[r]) {
      ++c.status_changes[{sb[r], sa[r]}];
      c.status_changed_runs.push_back(ra[r]);
    }

  std::vector<std::string> metrics = o.metrics;
  const std::vector<std::string> in_a = column_names(now.columns()), in_b = column_names(baseline.columns());
  if (metrics.empty()) {
    for (const std::string& m : in_a)
      if (!io::is_nondeterministic_column(m) && std::find(in_b.begin(), in_b.end(), m) != in_b.end())
        metrics.push_back(m);
  }
  for (const std::string& m : metrics) {
    if (!has_column(now.columns(), m) || !has_column(baseline.columns(), m)) {
      const std::string near = nearest_key(m, in_a);
      throw InputError("--metrics", "`" + m + "` is not a metric column of both files" +
                                        (near.empty() ? std::string() : "; did you mean `" + near + "`?"));
    }
    MetricComparison mc;
    mc.metric = m;
    const std::vector<double> after = metric_values(now, m), before = metric_values(baseline, m);
    for (std::size_t r = 0; r < ra.size(); ++r) {
      const double x = after[r], y = before[r];
      if (x == y || (std::isnan(x) && std::isnan(y))) continue;
      const double abs = std::isnan(x) || std::isnan(y) ? kInf : std::fabs(x - y);
      const double rel = y == 0.0 ? kInf : abs / std::fabs(y);
      if (abs > mc.max_abs) {
        mc.max_abs = abs;
        mc.max_abs_run = ra[r];
      }
      if (rel > mc.max_rel) {
        mc.max_rel = rel;
        mc.max_rel_run = ra[r];
      }
      if (!(abs <= o.atol + o.rtol * std::fabs(y))) mc.beyond.push_back(ra[r]);
    }
    const std::vector<double> fb = finite(before), fa = finite(after);
    mc.median_before = stats::quantile(fb, 0.5);
    mc.median_after = stats::quantile(fa, 0.5);
    mc.p95_before = stats::quantile(fb, 0.95);
    mc.p95_after = stats::quantile(fa, 0.95);
    c.metrics.push_back(std::move(mc));
  }
  return c;
}

}  // namespace slung::sweep
