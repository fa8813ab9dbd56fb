// A finished file as a CI gate (include/slung/sweep/gate.hpp) on small
// files written with known values: which runs an expectation selects, and
// what `compare` reports for each metric.
#include <slung/io/results.hpp>
#include <slung/scenario.hpp>
#include <slung/sweep/gate.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using slung::RunStatus;
using slung::io::ResultRow;
using slung::sweep::compare_files;

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

fs::path tmpdir() {
  fs::path p = fs::temp_directory_path() / ("slung_gate_" + std::to_string(::getpid()));
  fs::create_directories(p);
  return p;
}

std::size_t metric_index(const std::string& name) {
  const auto& mc = slung::metric_columns(2);
  for (std::size_t k = 0; k < mc.size(); ++k)
    if (mc[k].name == name) return k;
  ADD_FAILURE() << name;
  return 0;
}

// Runs 0..n-1 with load mass masses[r]; tracking_rms = rms[r]; statuses given.
struct FileSpec {
  std::string hash = "h1";
  std::vector<double> masses, rms;
  std::vector<RunStatus> status;
};

std::string write_file(const std::string& name, const FileSpec& s) {
  const auto& mc = slung::metric_columns(2);
  std::vector<ResultRow> rows;
  std::vector<nlohmann::json> params;
  for (std::size_t r = 0; r < s.masses.size(); ++r) {
    ResultRow row;
    row.run = r;
    row.status = s.status.empty() ? RunStatus::ok : s.status[r];
    row.t_fail = kNaN;
    row.metrics.assign(mc.size(), 1.0);
    row.metrics[metric_index("tracking_rms")] = s.rms[r];
    row.metrics[metric_index("wall_seconds")] = double(r) + (s.hash == "h1" ? 0.0 : 0.5);  // always differs
    row.uub.assign(slung::uub_columns().size(), 2.0);
    rows.push_back(row);
    params.push_back(slung::scenario_to_json(
        slung::scenario_from_json(nlohmann::json{{"plant", {{"load", {{"mass", s.masses[r]}}}}}})));
  }
  slung::io::WriteInput in;
  in.info.spec = "{}";
  in.info.spec_hash = s.hash;
  in.info.spec_name = "gate";
  in.info.created = "2026-01-01T00:00:00Z";
  in.info.n_uav = 2;
  in.info.n_runs_total = rows.size();
  in.info.varied_params = {"plant.load.mass"};
  in.columns = {mc, slung::uub_columns()};
  in.rows = &rows;
  in.params = [&params](std::size_t i) { return params.at(i); };
  const std::string path = (tmpdir() / name).string();
  slung::io::write_results_file(path, in);
  return path;
}

slung::sweep::Expectation expectation(const std::string& metric, slung::stats::Statistic::Kind kind, double param = 0) {
  slung::sweep::Expectation x;
  x.spec_path = "expect.0";
  x.metric = metric;
  x.statistic.kind = kind;
  x.statistic.param = param;
  return x;
}

const FileSpec kBase{"h1", {0.1, 0.2, 0.3, 0.4}, {1.0, 2.0, 0.0, 4.0}, {}};

}  // namespace

TEST(Gate, ExpectationsSelectRunsByParameterRangeAndStatus) {
  FileSpec s = kBase;
  s.status = {RunStatus::ok, RunStatus::ok, RunStatus::collided, RunStatus::ok};
  s.rms[2] = kNaN;
  const slung::io::ResultsReader rd(write_file("sel.h5", s));
  using K = slung::stats::Statistic::Kind;
  auto light = expectation("tracking_rms", K::max);
  light.where = {{"plant.load.mass", {0.15, 0.35}}};  // runs 1 and 2
  auto light_ok = light;
  light_ok.ok_runs_only = true;  // run 1 only
  auto fr = expectation("failure_rate", K::mean);
  auto q = expectation("tracking_rms", K::quantile, 0.5);
  q.ok_runs_only = true;  // {1, 2, 4}
  q.bound.max = 2.0;
  const auto res = slung::sweep::evaluate_expectations(rd, {light, light_ok, fr, q});
  ASSERT_EQ(res.size(), 4u);
  EXPECT_EQ(res[0].runs, 2u);
  EXPECT_EQ(res[0].nan_runs, 1u);
  EXPECT_TRUE(std::isnan(res[0].value));
  EXPECT_FALSE(res[0].passed);  // NaN never passes, even with no bound
  EXPECT_EQ(res[1].runs, 1u);
  EXPECT_EQ(res[1].value, 2.0);
  EXPECT_TRUE(res[1].passed);
  EXPECT_EQ(res[2].value, 0.25);
  EXPECT_EQ(res[3].value, 2.0);
  EXPECT_TRUE(res[3].passed);  // bounds are inclusive
  auto unknown = expectation("tracking_rms", K::max);
  unknown.where = {{"plant.load.masss", {0, 1}}};
  EXPECT_THROW(slung::sweep::evaluate_expectations(rd, {unknown}), slung::InputError);
}

TEST(Gate, CompareOfAFileWithItselfIsIdentical) {
  const std::string a = write_file("a.h5", kBase);
  const slung::io::ResultsReader ra(a), rb(a);
  const auto c = compare_files(ra, rb, {});
  EXPECT_EQ(c.matched_by, "spec hash");
  EXPECT_TRUE(c.within());
  EXPECT_TRUE(c.status_changes.empty());
  for (const auto& m : c.metrics) {
    EXPECT_NE(m.metric, "wall_seconds");
    EXPECT_EQ(m.max_abs, 0.0) << m.metric;
  }
  EXPECT_EQ(c.metrics.size(), slung::metric_columns(2).size() - 1 + slung::uub_columns().size());
}

TEST(Gate, CompareReportsLargestChangesTheirRunsAndTheShift) {
  FileSpec now = kBase;
  now.hash = "h2";  // another spec, the same varied parameters
  now.rms = {1.0, 2.5, 0.1, 3.0};  // changes: run 1 +0.5 (rel 0.25), run 2 +0.1 (rel inf), run 3 -1 (rel 0.25)
  now.status = {RunStatus::ok, RunStatus::collided, RunStatus::ok, RunStatus::collided};
  const slung::io::ResultsReader rn(write_file("now.h5", now)), rb(write_file("base.h5", kBase));
  slung::sweep::CompareOptions o;
  o.metrics = {"tracking_rms", "uub.k"};
  o.rtol = 0.3;
  const auto c = compare_files(rn, rb, o);
  EXPECT_EQ(c.matched_by, "varied parameters");
  ASSERT_EQ(c.metrics.size(), 2u);
  const auto& m = c.metrics[0];
  EXPECT_EQ(m.max_abs, 1.0);
  EXPECT_EQ(m.max_abs_run, 3u);
  EXPECT_EQ(m.max_rel, kInf);  // from 0
  EXPECT_EQ(m.max_rel_run, 2u);
  EXPECT_EQ(m.median_before, 1.5);
  EXPECT_EQ(m.median_after, 1.75);
  EXPECT_DOUBLE_EQ(m.p95_before, 2.0 + 0.85 * 2.0);
  EXPECT_EQ(m.beyond, std::vector<std::uint64_t>{2});  // 0.25 ≤ rtol, 0.1 > 0.3 · 0
  EXPECT_TRUE(c.metrics[1].beyond.empty());
  EXPECT_EQ(c.status_changes.at({RunStatus::ok, RunStatus::collided}), 2u);
  EXPECT_EQ(c.status_changed_runs, (std::vector<std::uint64_t>{1, 3}));
  EXPECT_FALSE(c.within());
  o.metrics = {"tracking_rmss"};
  EXPECT_THROW(compare_files(rn, rb, o), slung::InputError);
}

TEST(Gate, CompareRefusesOtherRuns) {
  FileSpec other = kBase;
  other.hash = "h3";
  other.masses[2] = 0.35;
  const slung::io::ResultsReader ro(write_file("other.h5", other)), rb(write_file("base2.h5", kBase));
  try {
    compare_files(ro, rb, {});
    ADD_FAILURE() << "no InputError";
  } catch (const slung::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("`plant.load.mass` differs at run 2 (0.35 vs 0.3)"), std::string::npos)
        << e.what();
  }
  FileSpec shorter = kBase;
  shorter.masses.pop_back();
  shorter.rms.pop_back();
  const slung::io::ResultsReader rs(write_file("short.h5", shorter));
  EXPECT_THROW(compare_files(rs, rb, {}), slung::InputError);
}

TEST(Gate, AConfidenceBoundsTheUpperLimitAndSaysHowManyRunsWouldDo) {
  using K = slung::stats::Statistic::Kind;
  auto runs = [](std::size_t n, std::size_t failed) {
    FileSpec s;
    for (std::size_t r = 0; r < n; ++r) {
      s.masses.push_back(0.1 + 0.001 * double(r));
      s.rms.push_back(1.0);
      s.status.push_back(r < failed ? RunStatus::collided : RunStatus::ok);
    }
    return s;
  };
  auto x = expectation("failure_rate", K::mean);
  x.bound.max = 0.01;
  x.confidence = 0.95;
  auto plain = expectation("failure_rate", K::mean);
  plain.bound.max = 0.01;
  // 300 ok runs: the upper 95% limit 1 − 0.05^(1/300) = 0.009936 ≤ 0.01.
  {
    const slung::io::ResultsReader rd(write_file("ci300.h5", runs(300, 0)));
    const auto res = slung::sweep::evaluate_expectations(rd, {x});
    EXPECT_TRUE(res[0].passed) << res[0].message;
    EXPECT_NEAR(res[0].value, 0.009936, 1e-6);
    EXPECT_EQ(res[0].rate, 0.0);
  }
  // 100 ok runs: the rate 0 meets the plain bound, not the limit 0.0295; 299 runs would.
  {
    const slung::io::ResultsReader rd(write_file("ci100.h5", runs(100, 0)));
    const auto res = slung::sweep::evaluate_expectations(rd, {x, plain});
    EXPECT_FALSE(res[0].passed);
    EXPECT_NEAR(res[0].value, 1.0 - std::pow(0.05, 0.01), 1e-12);
    EXPECT_NE(res[0].message.find("0 of 100 runs failed"), std::string::npos) << res[0].message;
    EXPECT_NE(res[0].message.find("it needs at least 299 runs"), std::string::npos) << res[0].message;
    EXPECT_TRUE(res[1].passed);
  }
  // 1 failure of 100 against 0.03: 216 runs at the observed rate; against 0.01 never.
  {
    const slung::io::ResultsReader rd(write_file("ci1.h5", runs(100, 1)));
    auto loose = x;
    loose.bound.max = 0.03;
    const auto res = slung::sweep::evaluate_expectations(rd, {loose, x});
    EXPECT_EQ(res[0].failures, 1u);
    EXPECT_FALSE(res[0].passed);
    EXPECT_NE(res[0].message.find("it needs at least 216 runs"), std::string::npos) << res[0].message;
    EXPECT_NE(res[1].message.find("more runs would not make it pass"), std::string::npos) << res[1].message;
  }
}
