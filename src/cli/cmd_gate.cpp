// slung check / compare, and the expectations table of slung run: a finished
// results file as a CI gate (exit 3 when an expectation or tolerance is not
// met), with JUnit XML and Markdown reports.
#include "cli.hpp"
#include <slung/number_text.hpp>
#include <slung/io/results.hpp>
#include <slung/sweep/gate.hpp>
#include <slung/sweep/spec.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

namespace slung::cli {

namespace {

// ---------------------------------------------------------------- JUnit
struct TestCase {
  std::string name;
  std::string failure;  ///< "" = passed
  std::string details;  ///< body of <failure>, or of <system-out> when passed
};

std::string xml_escape(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        // XML 1.0 has no other control characters, not even escaped.
        out += (c < 0x20 && c != '\t' && c != '\n' && c != '\r') ? ' ' : static_cast<char>(c);
    }
  }
  return out;
}

// One <testsuite> per report (the JUnit shape GitLab, Jenkins and GitHub read).
void write_junit(const std::string& path, const std::string& suite, const std::string& classname,
                 const std::vector<TestCase>& cases) {
  std::size_t failures = 0;
  for (const TestCase& t : cases) failures += !t.failure.empty();
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<testsuites name=\"slung\" tests=\"" << cases.size() << "\" failures=\"" << failures
    << "\" errors=\"0\" time=\"0\">\n"
    << "  <testsuite name=\"" << xml_escape(suite) << "\" tests=\"" << cases.size() << "\" failures=\"" << failures
    << "\" errors=\"0\" skipped=\"0\" time=\"0\" timestamp=\"" << io::utc_now_iso8601() << "\">\n";
  for (const TestCase& t : cases) {
    x << "    <testcase name=\"" << xml_escape(t.name) << "\" classname=\"" << xml_escape(classname)
      << "\" time=\"0\">\n";
    if (!t.failure.empty())
      x << "      <failure message=\"" << xml_escape(t.failure) << "\" type=\"slung\">" << xml_escape(t.details)
        << "</failure>\n";
    else if (!t.details.empty())
      x << "      <system-out>" << xml_escape(t.details) << "</system-out>\n";
    x << "    </testcase>\n";
  }
  x << "  </testsuite>\n</testsuites>\n";
  std::ofstream f(path, std::ios::binary);
  if (!(f << x.str()))
    throw InputError("--junit", path + ": cannot write the JUnit report", InputError::Verbatim{});
}

void write_text_file(const std::string& path, const std::string& option, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  if (!(f << text)) throw InputError(option, path + ": cannot write it", InputError::Verbatim{});
}

// ------------------------------------------------------------ expectations
int report_expectations(const std::vector<sweep::ExpectationResult>& results, const std::string& file,
                        const std::string& spec_name, const std::string& junit) {
  std::size_t failed = 0;
  std::vector<TestCase> cases;
  std::printf("expectations on %s:\n  %-6s %12s  %-20s %6s  %s\n", file.c_str(), "result", "value", "bound", "runs",
              "expectation");
  for (const sweep::ExpectationResult& r : results) {
    const sweep::Expectation& x = r.expectation;
    failed += !r.passed;
    std::printf("  %-6s %12s  %-20s %6zu  %s\n", r.passed ? "pass" : "FAIL", format_number(r.value).c_str(),
                x.bound.text().c_str(), r.runs, x.name.c_str());
    // Every failure rate with its interval (two-sided 95% Clopper–Pearson).
    const std::string rate = x.is_failure_rate() && r.runs > 0
                                 ? std::to_string(r.failures) + " of " + std::to_string(r.runs) +
                                       " runs failed: rate, 95% interval " + stats::rate_text(r.failures, r.runs)
                                 : "";
    if (!rate.empty() && r.message.empty()) std::printf("  %-6s %s\n", "", rate.c_str());
    if (!r.message.empty()) std::printf("  %-6s %s\n", "", r.message.c_str());
    const std::string details = x.spec_path + ": " + x.name + " = " + format_number(r.value) + " over " +
                                std::to_string(r.runs) + " runs; bound " + x.bound.text() +
                                (rate.empty() ? "" : "; " + rate) + (x.note.empty() ? "" : "\n" + x.note);
    cases.push_back({x.name, r.passed ? "" : x.name + ": " + r.message, details});
  }
  if (failed == 0)
    std::printf("all %zu expectations met\n", results.size());
  else
    std::printf("%zu of %zu expectations NOT met: exit 3\n", failed, results.size());
  if (!junit.empty()) write_junit(junit, "expectations of " + spec_name, "slung.expect." + spec_name, cases);
  return failed == 0 ? 0 : 3;
}

// ---------------------------------------------------------------- check
struct CheckOpts {
  std::string file, spec, junit;
};

int cmd_check(const CheckOpts& o) {
  const io::ResultsReader rd(o.file);
  nlohmann::json stored;
  if (o.spec.empty()) {
    try {
      stored = nlohmann::json::parse(rd.info().spec);
    } catch (const nlohmann::json::exception&) {
      throw InputError("", o.file + ": its `spec` attribute is not JSON; give --spec SPEC", InputError::Verbatim{});
    }
  }
  const sweep::SweepPlan plan =
      o.spec.empty() ? sweep::SweepPlan::from_json(stored, o.file + " (stored spec)") : sweep::SweepPlan::from_file(o.spec);
  if (plan.expectations().empty() && !plan.fail_on_failed_runs())
    throw InputError("expect", (o.spec.empty() ? o.file + ": the stored spec" : o.spec) +
                                   " has no `expect` list and no fail_on_failed_runs: nothing to check (give --spec "
                                   "SPEC with one)",
                     InputError::Verbatim{});
  if (!o.spec.empty() && plan.hash() != rd.info().spec_hash)
    std::fprintf(stderr, "slung: note: %s was made from another spec (hash %s; %s has %s)\n", o.file.c_str(),
                 rd.info().spec_hash.c_str(), o.spec.c_str(), plan.hash().c_str());
  if (rd.info().shard != "1/1")
    std::fprintf(stderr, "slung: note: %s is shard %s: the expectations see only its runs\n", o.file.c_str(),
                 rd.info().shard.c_str());
  return file_verdict(plan, rd, o.junit, true);
}

// -------------------------------------------------------------- compare
struct CompareOpts {
  std::string now, baseline, junit, markdown;
  sweep::CompareOptions c;
  bool all = false;
};

// The metrics the report leads with (analysis/slung_analysis/columns.py, MAIN_METRICS: its clearance
// is the least of the three), shown first and always; the others only when beyond tolerance or --all.
const std::vector<std::string> kKeyMetrics{"tracking_settled_max", "swing_max_settled", "distance_min",
                                           "clearance_min_uav",    "clearance_min_load", "clearance_min_cable",
                                           "tension_max",          "effort"};

// Largest relative change first (a value that became or stopped being NaN, or moved off 0, is inf), then
// the largest absolute one; NaN last.
bool larger_change(const sweep::MetricComparison* a, const sweep::MetricComparison* b) {
  auto key = [](double x) { return std::isnan(x) ? -1.0 : x; };
  if (key(a->max_rel) != key(b->max_rel)) return key(a->max_rel) > key(b->max_rel);
  if (key(a->max_abs) != key(b->max_abs)) return key(a->max_abs) > key(b->max_abs);
  return a->metric < b->metric;
}

std::string runs_text(const std::vector<std::uint64_t>& runs, std::size_t shown = 8) {
  std::string s;
  for (std::size_t k = 0; k < runs.size() && k < shown; ++k) s += (k ? ", " : "") + std::to_string(runs[k]);
  return runs.size() > shown ? s + ", ..." : s;
}

std::string shift(double before, double after) { return format_number(before) + " -> " + format_number(after); }

int cmd_compare(const CompareOpts& o) {
  const io::ResultsReader now(o.now), base(o.baseline);
  const sweep::Comparison c = sweep::compare_files(now, base, o.c);
  std::size_t changed = 0, beyond = 0;
  for (const auto& m : c.metrics) {
    changed += m.max_abs > 0.0;
    beyond += !m.beyond.empty();
  }
  const std::string verdict = c.within() ? (changed == 0 && c.status_changed_runs.empty() ? "identical" : "within tolerance")
                                         : "BEYOND tolerance";
  std::printf("%s vs baseline %s: %zu runs (same %s), rtol %s, atol %s\n", o.now.c_str(), o.baseline.c_str(), c.runs,
              c.matched_by.c_str(), format_number(o.c.rtol).c_str(), format_number(o.c.atol).c_str());
  std::ostringstream md;
  md << "### slung compare: `" << o.now << "` vs baseline `" << o.baseline << "`\n\n"
     << c.runs << " runs (same " << c.matched_by << "), rtol " << format_number(o.c.rtol) << ", atol " << format_number(o.c.atol)
     << ": **" << verdict << "**; " << c.status_changed_runs.size() << " status change(s), " << changed << " of "
     << c.metrics.size() << " metrics changed, " << beyond << " beyond tolerance.\n\n";
  std::vector<TestCase> cases;
  std::string status_text;
  if (c.status_changes.empty()) {
    std::printf("status changes: none\n");
  } else {
    std::printf("status changes (%zu runs: %s):\n", c.status_changed_runs.size(), runs_text(c.status_changed_runs).c_str());
    md << "| status change | runs |\n|---|---:|\n";
    for (const auto& [k, n] : c.status_changes) {
      const std::string t = std::string(to_string(k.first)) + " -> " + to_string(k.second);
      std::printf("  %-36s %zu\n", t.c_str(), n);
      md << "| " << t << " | " << n << " |\n";
      status_text += (status_text.empty() ? "" : ", ") + t + ": " + std::to_string(n);
    }
    md << "\n";
  }
  cases.push_back({"status", c.status_changed_runs.empty() ? "" : "status changed in " +
                                 std::to_string(c.status_changed_runs.size()) + " runs: " + status_text,
                   c.status_changed_runs.empty() ? "" : "runs " + runs_text(c.status_changed_runs, 50)});
  for (const auto& m : c.metrics) {
    const std::string detail = "max |abs| " + format_number(m.max_abs) + " (run " + std::to_string(m.max_abs_run) +
                               "), max rel " + format_number(m.max_rel) + " (run " + std::to_string(m.max_rel_run) +
                               "); median " + shift(m.median_before, m.median_after) + ", p95 " +
                               shift(m.p95_before, m.p95_after);
    cases.push_back({m.metric,
                     m.beyond.empty() ? "" : std::to_string(m.beyond.size()) + " runs beyond tolerance: " + detail,
                     m.beyond.empty() ? detail : detail + "\nruns " + runs_text(m.beyond, 50)});
  }
  // What the tables show: the --metrics named, in their order; else the key metrics, then the others
  // by largest relative change (only those beyond tolerance, unless --all).
  std::vector<const sweep::MetricComparison*> key, rest;
  for (const std::string& k : o.c.metrics.empty() ? kKeyMetrics : std::vector<std::string>{})
    for (const auto& m : c.metrics)
      if (m.metric == k) key.push_back(&m);
  for (const auto& m : c.metrics)
    if (std::find(key.begin(), key.end(), &m) == key.end()) rest.push_back(&m);
  if (o.c.metrics.empty()) std::stable_sort(rest.begin(), rest.end(), larger_change);
  // Without --all: at most kOtherShown of the others beyond tolerance (the largest changes); the rest counted.
  constexpr std::size_t kOtherShown = 10;
  std::size_t hidden_beyond = 0, hidden_within = 0, hidden_same = 0;
  if (!o.all && o.c.metrics.empty()) {
    std::vector<const sweep::MetricComparison*> shown;
    for (const sweep::MetricComparison* m : rest)
      if (!m->beyond.empty() && shown.size() < kOtherShown)
        shown.push_back(m);
      else
        ++(!m->beyond.empty() ? hidden_beyond : m->max_abs > 0.0 ? hidden_within : hidden_same);
    rest = shown;
  }
  auto table = [&](const std::string& title, const std::vector<const sweep::MetricComparison*>& rows) {
    if (rows.empty()) return;
    std::printf("%-28s %11s %6s %11s %6s  %-25s %-25s %s\n", title.c_str(), "max |abs|", "run", "max rel", "run",
                "median before -> after", "p95 before -> after", "runs beyond");
    md << "| " << title << " | max abs change (run) | max rel change (run) | median before → after | p95 before → "
       << "after | runs beyond tolerance |\n|---|---:|---:|---:|---:|---:|\n";
    for (const sweep::MetricComparison* p : rows) {
      const sweep::MetricComparison& m = *p;
      std::printf("%-28s %11s %6llu %11s %6llu  %-25s %-25s %zu%s\n", m.metric.c_str(), format_number(m.max_abs).c_str(),
                  (unsigned long long)m.max_abs_run, format_number(m.max_rel).c_str(), (unsigned long long)m.max_rel_run,
                  shift(m.median_before, m.median_after).c_str(), shift(m.p95_before, m.p95_after).c_str(),
                  m.beyond.size(), m.beyond.empty() ? "" : (" (" + runs_text(m.beyond, 5) + ")").c_str());
      md << "| `" << m.metric << "` | " << format_number(m.max_abs) << " (" << m.max_abs_run << ") | " << format_number(m.max_rel)
         << " (" << m.max_rel_run << ") | " << shift(m.median_before, m.median_after) << " | "
         << shift(m.p95_before, m.p95_after) << " | " << m.beyond.size()
         << (m.beyond.empty() ? "" : " (" + runs_text(m.beyond, 5) + ")") << " |\n";
    }
    md << "\n";
  };
  if (!o.c.metrics.empty()) {
    table("metric", rest);
  } else {
    table("key metric", key);
    table(o.all ? "other metric (largest rel first)" : "other metric beyond tolerance (largest rel first)", rest);
    if (!o.all) {
      const std::string line = (hidden_beyond ? std::to_string(hidden_beyond) + " more beyond tolerance, " : "") +
                               std::to_string(hidden_within) + " other metric(s) changed within tolerance, " +
                               std::to_string(hidden_same) + " unchanged" +
                               (hidden_beyond + hidden_within ? " (--all lists every metric)" : "");
      std::printf("%s\n", line.c_str());
      md << line << "\n\n";
    }
  }
  std::printf("%zu of %zu metrics changed, %zu beyond tolerance: %s%s\n", changed, c.metrics.size(), beyond,
              verdict.c_str(), c.within() ? "" : " (exit 3)");
  if (!o.markdown.empty()) write_text_file(o.markdown, "--markdown", md.str());
  if (!o.junit.empty()) write_junit(o.junit, "compare against " + o.baseline, "slung.compare", cases);
  return c.within() ? 0 : 3;
}

}  // namespace

int file_verdict(const sweep::SweepPlan& plan, const io::ResultsReader& file, const std::string& junit,
                 bool expectations) {
  int verdict = 0;
  if (expectations && (!plan.expectations().empty() || !junit.empty()))
    verdict = report_expectations(sweep::evaluate_expectations(file, plan.expectations()), file.path(), plan.name(),
                                  junit);
  // From the file's own count (n_failed: every status but ok and not_run), whoever wrote it.
  if (plan.fail_on_failed_runs() && file.info().n_failed > 0) {
    std::fprintf(stderr, "slung: %llu runs of %s failed and the spec sets fail_on_failed_runs: exit 1\n",
                 static_cast<unsigned long long>(file.info().n_failed), file.path().c_str());
    return 1;
  }
  return verdict;
}

void register_gate(CLI::App& app, Action& action) {
  {
    auto o = std::make_shared<CheckOpts>();
    CLI::App* c = app.add_subcommand(
        "check", "Evaluate a spec's `expect` list on a finished results file, running nothing: the table and\n"
                 "exit code of `slung run` (0 all met, 1 a failed run with fail_on_failed_runs, 2 bad input, 3 an\n"
                 "expectation not met).");
    c->add_option("FILE", o->file, "results file (.h5)")->required()->check(CLI::ExistingFile);
    c->add_option("--spec", o->spec, "take the expectations from this spec (default: the file's stored spec)")
        ->check(CLI::ExistingFile);
    c->add_option("--junit", o->junit, "also write a JUnit XML report (one test case per expectation)");
    c->callback([o, &action] { action = [o] { return cmd_check(*o); }; });
  }
  {
    auto o = std::make_shared<CompareOpts>();
    CLI::App* c = app.add_subcommand(
        "compare", "Compare a results file with a baseline of the same runs (same spec hash, or the same varied\n"
                   "parameters row by row; refused with exit 2 otherwise): status changes, per metric the largest\n"
                   "change and its run, median and 95th percentile before/after, runs beyond the tolerance.\n"
                   "Exit 0 within tolerance, 3 beyond it (a status change is beyond it).");
    c->add_option("NEW", o->now, "results file to check")->required()->check(CLI::ExistingFile);
    c->add_option("BASELINE", o->baseline, "results file of the last good build")->required()->check(CLI::ExistingFile);
    c->add_option("--metrics", o->c.metrics,
                  "metric columns to compare, shown in this order: repeated or comma-separated (`a,b`); "
                  "`uub.<name>` for /uub (default: every column but wall time)")
        ->delimiter(',');
    c->add_flag("--all", o->all,
                "list every metric (default: the key metrics the report leads with, then only the others "
                "beyond tolerance, and a count of the rest); sorted by largest relative change");
    c->add_option("--rtol", o->c.rtol, "relative tolerance: |new - old| <= atol + rtol |old|")->capture_default_str();
    c->add_option("--atol", o->c.atol, "absolute tolerance")->capture_default_str();
    c->add_option("--markdown", o->markdown, "also write the tables as Markdown (for a pull-request comment)");
    c->add_option("--junit", o->junit, "also write a JUnit XML report (one test case per metric, and status)");
    c->callback([o, &action] { action = [o] { return cmd_compare(*o); }; });
  }
}

}  // namespace slung::cli
