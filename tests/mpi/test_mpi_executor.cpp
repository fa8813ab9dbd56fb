// The MPI executor under `mpirun -n 3` (`-n 2 ... --instant`; tests/CMakeLists.txt): rank 0 runs
// the GoogleTest cases, the other ranks serve() them. The file equals the
// one-process file; a run that throws on a worker rank is recorded as
// invalid; SIGINT on rank 0 stops the workers and the sweep resumes.
#include <slung/io/results.hpp>
#include <slung/sweep/checkpoint.hpp>
#include <slung/sweep/mpi.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <sstream>
#include <thread>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using namespace slung;

sweep::mpi::Session* g_mpi = nullptr;
// --instant (every rank gets the same argv): 15,000 runs that cost nothing, so
// chunks and result batches grow past OpenMPI's eager limit.
bool g_instant = false;
sweep::mpi::MpiExecutor* g_executor = nullptr;

fs::path tmpdir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("slung_mpi_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

sweep::SweepSource source() {
  const nlohmann::json spec = {
      {"name", "mpi_test"},
      {"base", {{"integration", {{"t_end", 2.0}}}}},
      {"grid", {{"plant.load.mass", {0.1, 0.2, 0.3}}}},
      {"random",
       {{"samples", g_instant ? 5000 : 20}, {"method", "monte_carlo"}, {"seed", 5},
        {"vary", {{"control.nngdac.k", {{"uniform", {6.0, 12.0}}}}}}}},
      {"output", {{"trajectories", {{"runs", "failed"}, {"every", 2}}}}}};
  return sweep::source_from_plan(sweep::SweepPlan::from_json(spec, "mpi_test"));
}

// A stand-in for simulate(): deterministic in the scenario, 10x cost spread
// (2 or 20 ms; none with --instant), and it throws for k > 11 as a bad run would.
RunResult fake_run(const Scenario& s, const RunOptions& o) {
  const double m = s.plant.load.mass, k = s.control.nngdac.k;
  if (!g_instant) std::this_thread::sleep_for(std::chrono::milliseconds(k > 9.0 ? 20 : 2));
  if (k > 11.0) throw std::runtime_error("fake run failed at k = " + std::to_string(k));
  RunResult r;
  r.status = k > 10.0 ? RunStatus::diverged : RunStatus::ok;
  r.t_fail = r.status == RunStatus::ok ? -1.0 : 1.0 / k;
  for (const ColumnInfo& c : metric_columns(s.n_uav))
    r.metrics.push_back(c.name == "wall_seconds" ? double(::getpid()) : m * double(r.metrics.size()) + k / 3.0);
  for (std::size_t j = 0; j < uub_columns().size(); ++j) r.uub.push_back(k * double(j) - m);
  if (o.keep_trajectory) {
    for (int t = 0; t < 5; t += o.trajectory_every) r.trajectory.t.push_back(0.01 * t);
    Series p{"p_load", "m", "load position", {3}, {}};
    for (std::size_t t = 0; t < r.trajectory.t.size() * 3; ++t) p.data.push_back(m + k * double(t));
    r.trajectory.series.push_back(p);
  }
  return r;
}

sweep::RunnerOptions options(const fs::path& out, int threads, sweep::Executor* ex) {
  sweep::RunnerOptions o;
  o.output = out.string();
  o.threads = threads;
  o.progress = sweep::ProgressMode::none;
  o.run = fake_run;
  o.executor = ex;
  static std::ostringstream sink;
  o.log = &sink;
  return o;
}

std::size_t count(const sweep::SweepSummary& s, RunStatus st) { return s.by_status[static_cast<std::size_t>(st)]; }

TEST(MpiExecutor, WorkersOnlyFileEqualsOneProcessAndThrowsAreInvalid) {
  ASSERT_EQ(g_mpi->size(), 3) << "run under mpirun -n 3";
  const fs::path d = tmpdir("workers_only");
  const auto src = source();
  const auto ref = sweep::run_sweep(src, options(d / "ref.h5", 2, nullptr));
  sweep::mpi::MpiExecutor workers_only(*g_mpi, sweep::mpi::MpiOptions{0});
  const auto s = sweep::run_sweep(src, options(d / "mpi.h5", 1, &workers_only));
  EXPECT_EQ(s.done, 60u);
  EXPECT_EQ(s.ranks, 3);
  const auto& by_rank = workers_only.runs_by_rank();
  EXPECT_EQ(by_rank[0], 0u);  // every run, the throwing ones too, ran on ranks 1 and 2
  EXPECT_GT(by_rank[1], 10u);
  EXPECT_GT(by_rank[2], 10u);
  EXPECT_EQ(by_rank[1] + by_rank[2], 60u);
  EXPECT_GT(count(s, RunStatus::invalid), 0u);
  EXPECT_EQ(count(s, RunStatus::invalid), count(ref, RunStatus::invalid));
  EXPECT_EQ(io::dataset_contents((d / "ref.h5").string()), io::dataset_contents((d / "mpi.h5").string()));
  EXPECT_EQ(io::attribute_contents((d / "ref.h5").string()), io::attribute_contents((d / "mpi.h5").string()));
  const io::ResultsReader rd((d / "mpi.h5").string());
  EXPECT_EQ(rd.info().ranks, 3);
  bool seen = false;
  for (const auto& r : rd.rows())
    if (r.status == RunStatus::invalid) {
      EXPECT_NE(r.message.find("fake run failed"), std::string::npos) << r.message;
      seen = true;
    }
  EXPECT_TRUE(seen);
}

TEST(MpiExecutor, RankZeroComputesTooAndTheFileIsTheSame) {
  const fs::path d = tmpdir("root_computes");
  const auto src = source();
  sweep::run_sweep(src, options(d / "ref.h5", 1, nullptr));
  const auto s = sweep::run_sweep(src, options(d / "mpi.h5", 2, g_executor));
  EXPECT_EQ(s.done, 60u);
  const auto& by_rank = g_executor->runs_by_rank();
  EXPECT_GT(by_rank[0], 0u);
  EXPECT_GT(by_rank[1] + by_rank[2], 0u);
  EXPECT_EQ(io::dataset_contents((d / "ref.h5").string()), io::dataset_contents((d / "mpi.h5").string()));
  EXPECT_EQ(io::attribute_contents((d / "ref.h5").string()), io::attribute_contents((d / "mpi.h5").string()));
}

TEST(MpiExecutor, SigintOnRankZeroStopsTheWorkersAndResumeCompletes) {
  const fs::path d = tmpdir("sigint");
  const auto src = source();
  sweep::run_sweep(src, options(d / "ref.h5", 2, nullptr));
  // Ctrl-C once a run is journaled: the sweep's handler is in place by then. A
  // fixed 60 ms raced the preflight of a sanitized build (SIGINT before the
  // handler: the process died).
  const std::string ckpt = (d / "out.h5.ckpt").string();
  std::thread ctrl_c([ckpt] {
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(300)) {
      try {
        if (!sweep::scan_checkpoint(ckpt).runs.empty()) break;
      } catch (const std::exception&) {
        // not there yet, or its header not written yet
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ::kill(::getpid(), SIGINT);
  });
  const auto s = sweep::run_sweep(src, options(d / "out.h5", 1, g_executor));
  ctrl_c.join();
  ASSERT_TRUE(s.interrupted) << "the sweep ended before the signal: the test proved nothing";
  EXPECT_LT(s.done, 60u);
  EXPECT_TRUE(fs::exists(d / "out.h5.ckpt"));
  auto o = options(d / "out.h5", 1, g_executor);
  o.resume = true;
  const auto r = sweep::run_sweep(src, o);
  EXPECT_FALSE(r.interrupted);
  EXPECT_EQ(r.done, 60u);
  EXPECT_EQ(r.resumed, s.done);
  EXPECT_EQ(io::dataset_contents((d / "ref.h5").string()), io::dataset_contents((d / "out.h5").string()));
  EXPECT_EQ(io::attribute_contents((d / "ref.h5").string()), io::attribute_contents((d / "out.h5").string()));
}

TEST(MpiExecutor, RefusalBeforeAnyRunLeavesTheWorkersReady) {
  const fs::path d = tmpdir("refusal");
  const auto src = source();
  sweep::run_sweep(src, options(d / "out.h5", 1, g_executor));
  EXPECT_THROW(sweep::run_sweep(src, options(d / "out.h5", 1, g_executor)), InputError);  // exists
  auto o = options(d / "out.h5", 1, g_executor);
  o.overwrite = true;
  EXPECT_EQ(sweep::run_sweep(src, o).done, 60u);  // the workers still serve
}

// Rank 0 once deadlocked here: a blocking send of a big chunk to a worker
// blocked sending rank 0 a big batch of results.
TEST(MpiExecutorInstant, ManyRunsThatCostNothingFinishAndEqualOneProcess) {
  ASSERT_TRUE(g_instant) << "run with --instant";
  const fs::path d = tmpdir("instant");
  const auto src = source();
  ASSERT_EQ(src.size, 15000u);
  sweep::run_sweep(src, options(d / "ref.h5", 2, nullptr));
  const auto ref = io::dataset_contents((d / "ref.h5").string());
  sweep::mpi::MpiExecutor workers_only(*g_mpi, sweep::mpi::MpiOptions{0});
  for (int k = 0; k < 3; ++k) {  // with blocking sends, 2 ranks hung in about one sweep of three
    auto o = options(d / "mpi.h5", 1, &workers_only);
    o.overwrite = true;
    EXPECT_EQ(sweep::run_sweep(src, o).done, 15000u);
    EXPECT_EQ(ref, io::dataset_contents((d / "mpi.h5").string()));
  }
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) g_instant = g_instant || std::string(argv[i]) == "--instant";
  sweep::mpi::Session mpi;
  if (mpi.rank() != 0) return sweep::mpi::serve(mpi, source(), fake_run, 1);
  ::testing::InitGoogleTest(&argc, argv);
  sweep::mpi::MpiExecutor executor(mpi);
  g_mpi = &mpi;
  g_executor = &executor;
  const int rc = RUN_ALL_TESTS();
  executor.release(0);
  fs::remove_all(fs::temp_directory_path() / ("slung_mpi_" + std::to_string(::getpid())));
  return rc;
}
