// kill -9 mid-sweep, then resume: the file equals an uninterrupted run's.
// Its own executable: the child is forked before this process starts any
// OpenMP thread (libgomp is not fork-safe after it has).
#include <slung/io/results.hpp>
#include <slung/sweep/checkpoint.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <sstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using namespace slung;

RunResult slow_fake_run(const Scenario& s, const RunOptions& o) {
  std::this_thread::sleep_for(std::chrono::milliseconds(15));
  RunResult r;
  r.status = s.control.nngdac.k > 9.0 ? RunStatus::collided : RunStatus::ok;
  for (const ColumnInfo& c : metric_columns(s.n_uav))
    r.metrics.push_back(c.name == "wall_seconds" ? 0.015 : s.plant.load.mass * s.control.nngdac.k + double(r.metrics.size()));
  r.uub.assign(uub_columns().size(), s.control.nngdac.k);
  if (o.keep_trajectory) {
    r.trajectory.t = {0.0, 0.01, 0.02};
    r.trajectory.series.push_back(Series{"p_ref", "m", "reference", {3}, std::vector<double>(9, s.plant.load.mass)});
  }
  return r;
}

sweep::SweepSource source() {
  const nlohmann::json spec = {
      {"name", "kill_test"},
      {"base", {{"integration", {{"t_end", 2.0}}}}},
      {"grid", {{"plant.load.mass", {0.1, 0.2, 0.3, 0.4}}}},
      {"random", {{"samples", 20}, {"method", "lhs"}, {"seed", 9}, {"vary", {{"control.nngdac.k", {{"uniform", {6.0, 10.0}}}}}}}},
      {"output", {{"trajectories", {{"runs", "first:7"}}}}}};
  return sweep::source_from_plan(sweep::SweepPlan::from_json(spec, "kill_test"));
}

sweep::RunnerOptions options(const fs::path& out) {
  sweep::RunnerOptions o;
  o.output = out.string();
  o.threads = 2;
  o.progress = sweep::ProgressMode::none;
  o.run = slow_fake_run;
  static std::ostringstream sink;
  o.log = &sink;
  return o;
}

TEST(SweepRunnerKill, SigkillMidSweepThenResumeGivesTheSameFile) {
  const fs::path d = fs::temp_directory_path() / ("slung_kill_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  const fs::path out = d / "out.h5";
  const std::string ckpt = sweep::checkpoint_path(out.string());

  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    try {
      sweep::run_sweep(source(), options(out));
    } catch (...) {
      ::_exit(3);
    }
    ::_exit(0);
  }
  // Wait until the journal holds some rows, then kill -9.
  std::size_t rows_at_kill = 0;
  for (int i = 0; i < 2000 && rows_at_kill < 12; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (!fs::exists(ckpt)) continue;
    try {
      rows_at_kill = sweep::read_checkpoint(ckpt).rows.size();
    } catch (const InputError&) {  // header not yet written
    }
  }
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the child finished before the kill: the test proved nothing";
  ASSERT_EQ(WTERMSIG(status), SIGKILL);
  ASSERT_GE(rows_at_kill, 12u);
  EXPECT_FALSE(fs::exists(out));
  const auto c = sweep::read_checkpoint(ckpt);  // readable after the kill
  EXPECT_GE(c.rows.size(), rows_at_kill);
  EXPECT_LT(c.rows.size(), 80u);

  auto r = options(out);
  r.resume = true;
  const auto s = sweep::run_sweep(source(), r);
  EXPECT_EQ(s.resumed, c.rows.size());
  EXPECT_EQ(s.done, 80u);
  EXPECT_FALSE(fs::exists(ckpt));

  auto ref = options(d / "ref.h5");
  ref.threads = 1;
  sweep::run_sweep(source(), ref);
  EXPECT_EQ(io::dataset_contents(out.string()), io::dataset_contents((d / "ref.h5").string()));
  EXPECT_EQ(io::attribute_contents(out.string()), io::attribute_contents((d / "ref.h5").string()));
  EXPECT_EQ(io::ResultsReader(out.string()).trajectory_runs().size(), 7u);
  fs::remove_all(d);
}

}  // namespace
