// Sweep runner: determinism across threads, shards + merge, interrupt +
// resume, refusals, the journal's torn tail, replay with the real simulator.
#include <slung/io/results.hpp>
#include <slung/sweep/checkpoint.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using namespace slung;

fs::path tmpdir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("slung_runner_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

nlohmann::json small_spec(double k_high = 10.0) {
  return {{"name", "runner_test"},
          {"base", {{"integration", {{"t_end", 2.0}}}}},
          {"grid", {{"plant.load.mass", {0.1, 0.2, 0.3}}}},
          {"random",
           {{"samples", 5}, {"method", "monte_carlo"}, {"seed", 5},
            {"vary", {{"control.nngdac.k", {{"uniform", {6.0, k_high}}}}}}}},
          {"output", {{"trajectories", {{"runs", "failed"}, {"every", 2}}}}}};
}

// A stand-in for simulate(): a deterministic function of the scenario, with
// a wall-time column that differs on every call (it must be ignored).
std::atomic<int> g_calls{0};
RunResult fake_run(const Scenario& s, const RunOptions& o) {
  ++g_calls;
  RunResult r;
  const double m = s.plant.load.mass, k = s.control.nngdac.k;
  r.status = k > 9.0 ? RunStatus::diverged : RunStatus::ok;
  r.t_fail = r.status == RunStatus::ok ? -1.0 : 1.0 / k;
  r.message = r.status == RunStatus::ok ? "" : "diverged (fake)";
  for (const ColumnInfo& c : metric_columns(s.n_uav))
    r.metrics.push_back(c.name == "wall_seconds"
                            ? double(std::chrono::steady_clock::now().time_since_epoch().count() % 1000003)
                            : m * double(r.metrics.size()) + k / 3.0);
  for (std::size_t j = 0; j < uub_columns().size(); ++j) r.uub.push_back(k * double(j) - m);
  if (o.keep_trajectory) {
    for (int t = 0; t < 5; t += o.trajectory_every) r.trajectory.t.push_back(0.01 * t);
    Series p{"p_load", "m", "load position", {3}, {}};
    for (std::size_t t = 0; t < r.trajectory.t.size() * 3; ++t) p.data.push_back(m + k * double(t));
    r.trajectory.series.push_back(p);
  }
  return r;
}

sweep::RunnerOptions options(const fs::path& out, int threads) {
  sweep::RunnerOptions o;
  o.output = out.string();
  o.threads = threads;
  o.progress = sweep::ProgressMode::none;
  o.run = fake_run;
  static std::ostringstream sink;
  o.log = &sink;
  return o;
}

// fake_run that raises `sig` on its n-th call, as a signal mid-sweep would.
sweep::RunFunction signal_at(int n, int sig, std::shared_ptr<std::atomic<int>> calls = std::make_shared<std::atomic<int>>(0)) {
  return [n, sig, calls](const Scenario& s, const RunOptions& ro) {
    if (++*calls == n) std::raise(sig);
    return fake_run(s, ro);
  };
}

sweep::SweepSource source(double k_high = 10.0) {
  return sweep::source_from_plan(sweep::SweepPlan::from_json(small_spec(k_high), "test"));
}

TEST(SweepRunner, OneAndTwoThreadsGiveIdenticalDatasets) {
  const fs::path d = tmpdir("threads");
  const auto src = source();
  ASSERT_EQ(src.size, 15u);
  const auto s1 = sweep::run_sweep(src, options(d / "j1.h5", 1));
  const auto s2 = sweep::run_sweep(src, options(d / "j2.h5", 2));
  EXPECT_EQ(s1.done, 15u);
  EXPECT_EQ(s2.done, 15u);
  EXPECT_FALSE(fs::exists(d / "j1.h5.ckpt"));
  const auto a = io::dataset_contents((d / "j1.h5").string());
  const auto b = io::dataset_contents((d / "j2.h5").string());
  EXPECT_EQ(a, b);
  EXPECT_EQ(io::attribute_contents((d / "j1.h5").string()), io::attribute_contents((d / "j2.h5").string()));
  EXPECT_EQ(a.count("/metrics/wall_seconds"), 0u);  // nondeterministic: not compared
  EXPECT_GT(a.count("/params/control.nngdac.k"), 0u);
  const io::ResultsReader rd((d / "j2.h5").string());
  EXPECT_EQ(rd.info().threads, 2);
  // trajectories "failed": exactly the failed runs kept one
  std::vector<std::uint64_t> failed;
  for (const auto& r : rd.rows())
    if (r.status != RunStatus::ok) failed.push_back(r.run);
  EXPECT_FALSE(failed.empty());
  EXPECT_EQ(rd.trajectory_runs(), failed);
  EXPECT_EQ(rd.trajectory(failed[0]).t.size(), 3u);  // every = 2 of 5 samples
}

TEST(SweepRunner, ShardsMergedEqualOneMachine) {
  const fs::path d = tmpdir("shards");
  const auto src = source();
  sweep::run_sweep(src, options(d / "all.h5", 2));
  std::vector<std::string> parts;
  for (std::size_t k = 0; k < 3; ++k) {
    auto o = options(d / ("part" + std::to_string(k) + ".h5"), 1);
    o.shard = sweep::Shard{k, 3};
    const auto s = sweep::run_sweep(src, o);
    EXPECT_EQ(s.total, 5u);
    parts.push_back(o.output);
  }
  EXPECT_EQ(io::ResultsReader(parts[1]).info().shard, "2/3");
  EXPECT_THROW(sweep::merge_files({parts[0], parts[1]}, (d / "m.h5").string(), false), InputError);  // missing
  EXPECT_THROW(sweep::merge_files({parts[0], parts[0], parts[1], parts[2]}, (d / "m.h5").string(), false),
               InputError);  // overlap
  sweep::merge_files(parts, (d / "merged.h5").string(), false);
  EXPECT_EQ(io::dataset_contents((d / "all.h5").string()), io::dataset_contents((d / "merged.h5").string()));
  EXPECT_EQ(io::attribute_contents((d / "all.h5").string()), io::attribute_contents((d / "merged.h5").string()));
  EXPECT_THROW(sweep::merge_files(parts, (d / "merged.h5").string(), false), InputError);  // exists

  // a shard of another spec is refused
  auto o = options(d / "other.h5", 1);
  o.shard = sweep::Shard{0, 3};
  sweep::run_sweep(source(11.0), o);
  EXPECT_THROW(sweep::merge_files({o.output, parts[1], parts[2]}, (d / "m2.h5").string(), false), InputError);
}

// Units and descriptions too: run and merge once described the Saltelli
// bookkeeping columns differently, unseen by comparisons of datasets alone.
TEST(SweepRunner, MergedSaltelliShardsHaveTheAttributesOfOneMachine) {
  const fs::path d = tmpdir("saltelli_attrs");
  nlohmann::json spec = small_spec();
  spec.erase("grid");
  spec["random"] = {{"samples", 2}, {"method", "saltelli"}, {"seed", 5},
                    {"vary", {{"control.nngdac.k", {{"uniform", {6.0, 10.0}}}},
                              {"plant.load.mass", {{"uniform", {0.1, 0.3}}}}}}};
  const auto src = sweep::source_from_plan(sweep::SweepPlan::from_json(spec, "test"));
  sweep::run_sweep(src, options(d / "all.h5", 2));
  std::vector<std::string> parts;
  for (std::size_t k = 0; k < 2; ++k) {
    auto o = options(d / ("part" + std::to_string(k) + ".h5"), 1);
    o.shard = sweep::Shard{k, 2};
    sweep::run_sweep(src, o);
    parts.push_back(o.output);
  }
  sweep::merge_files(parts, (d / "merged.h5").string(), false);
  const auto a = io::attribute_contents((d / "all.h5").string());
  EXPECT_GT(a.count("/params/_saltelli.sample@description"), 0u);
  EXPECT_EQ(a.count("/@created"), 0u);  // listed as nondeterministic
  EXPECT_GT(a.count("/@spec_hash"), 0u);
  EXPECT_EQ(a, io::attribute_contents((d / "merged.h5").string()));
  EXPECT_EQ(io::dataset_contents((d / "all.h5").string()), io::dataset_contents((d / "merged.h5").string()));
}

// Merge reads its shards through RowStream: block by block it must give
// exactly the rows of a whole read, across block edges and with texts.
TEST(SweepRunner, RowStreamGivesTheRowsOfAWholeReadInAnyBlockSize) {
  const fs::path d = tmpdir("rowstream");
  sweep::run_sweep(source(), options(d / "all.h5", 1));
  const io::ResultsReader reader((d / "all.h5").string());
  const std::vector<io::ResultRow> whole = reader.rows();
  ASSERT_EQ(whole.size(), 15u);
  const bool has_text = std::any_of(whole.begin(), whole.end(), [](const io::ResultRow& r) { return !r.message.empty(); });
  EXPECT_TRUE(has_text);  // the fake runs fail some: status texts are streamed too
  auto bits = [](const std::vector<double>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
  };
  for (std::size_t block : {1, 4, 7, 15, 1024}) {
    io::ResultsReader::RowStream stream(reader, block);
    io::ResultRow row;
    std::size_t k = 0;
    while (stream.next(row)) {
      ASSERT_LT(k, whole.size());
      const io::ResultRow& want = whole[k++];
      EXPECT_EQ(row.run, want.run);
      EXPECT_EQ(row.seed, want.seed);
      EXPECT_EQ(row.status, want.status);
      EXPECT_EQ(row.message, want.message);
      EXPECT_EQ(bits({row.t_fail}), bits({want.t_fail}));
      EXPECT_EQ(bits(row.metrics), bits(want.metrics));
      EXPECT_EQ(bits(row.uub), bits(want.uub));
    }
    EXPECT_EQ(k, whole.size()) << "block " << block;
  }
}

TEST(SweepRunner, InterruptKeepsJournalAndResumeCompletesIdentically) {
  const fs::path d = tmpdir("interrupt");
  const auto src = source();
  sweep::run_sweep(src, options(d / "ref.h5", 1));

  auto o = options(d / "out.h5", 2);
  std::atomic<int> n{0};
  o.run = [&n](const Scenario& s, const RunOptions& ro) {
    if (++n == 6) std::raise(SIGINT);  // as Ctrl-C would, mid-sweep
    return fake_run(s, ro);
  };
  const auto s = sweep::run_sweep(src, o);
  EXPECT_TRUE(s.interrupted);
  EXPECT_LT(s.done, 15u);
  EXPECT_GE(s.done, 3u);  // 6 calls: failed runs are run twice (trajectory "failed")
  EXPECT_FALSE(fs::exists(d / "out.h5"));
  ASSERT_TRUE(fs::exists(d / "out.h5.ckpt"));
  EXPECT_EQ(sweep::read_checkpoint((d / "out.h5.ckpt").string()).rows.size(), s.done);

  // without --resume the journal is not silently discarded
  EXPECT_THROW(sweep::run_sweep(src, options(d / "out.h5", 2)), InputError);
  // another spec may not resume it
  auto other = options(d / "out.h5", 2);
  other.resume = true;
  EXPECT_THROW(sweep::run_sweep(source(11.0), other), InputError);

  auto r = options(d / "out.h5", 2);
  r.resume = true;
  g_calls = 0;
  const auto s2 = sweep::run_sweep(src, r);
  EXPECT_FALSE(s2.interrupted);
  EXPECT_EQ(s2.resumed, s.done);
  EXPECT_EQ(s2.done, 15u);
  EXPECT_GE(g_calls.load(), static_cast<int>(15 - s.done));
  EXPECT_FALSE(fs::exists(d / "out.h5.ckpt"));
  EXPECT_EQ(io::dataset_contents((d / "ref.h5").string()), io::dataset_contents((d / "out.h5").string()));
  EXPECT_EQ(io::attribute_contents((d / "ref.h5").string()), io::attribute_contents((d / "out.h5").string()));

  // resuming a finished file is a no-op; of another spec, a refusal
  EXPECT_TRUE(sweep::run_sweep(src, r).already_complete);
  EXPECT_THROW(sweep::run_sweep(source(11.0), other), InputError);
}

TEST(SweepRunner, RefusesExistingOutputAndUnwritablePathBeforeAnyRun) {
  const fs::path d = tmpdir("refuse");
  const auto src = source();
  std::ofstream(d / "exists.h5") << "precious";
  g_calls = 0;
  EXPECT_THROW(sweep::run_sweep(src, options(d / "exists.h5", 1)), InputError);
  EXPECT_THROW(sweep::run_sweep(src, options("/proc/slung_cannot/out.h5", 1)), InputError);
  EXPECT_THROW(sweep::run_sweep(src, options(d, 1)), InputError);  // a directory
  EXPECT_EQ(g_calls.load(), 0);
  std::ifstream in(d / "exists.h5");
  std::string text;
  in >> text;
  EXPECT_EQ(text, "precious");
  auto o = options(d / "exists.h5", 1);
  o.overwrite = true;
  EXPECT_EQ(sweep::run_sweep(src, o).done, 15u);
  EXPECT_EQ(io::ResultsReader((d / "exists.h5").string()).info().n_runs, 15u);
}

TEST(SweepRunner, JournalDropsATornTailAndAppendsAfterIt) {
  const fs::path d = tmpdir("journal");
  const std::string p = (d / "j.ckpt").string();
  sweep::CheckpointHeader h;
  h.spec_hash = "h";
  h.n_runs_total = 3;
  {
    auto w = sweep::CheckpointWriter::create(p, h);
    io::ResultRow r;
    r.run = 0;
    r.metrics = {1.0, -0.0};
    w.write_row(r, false);
    r.run = 1;
    Trajectory tr;
    tr.t = {0.0, 0.5};
    w.write_trajectory(1, tr);
    w.write_row(r, true);
    w.close();
  }
  const auto size = fs::file_size(p);
  fs::resize_file(p, size - 3);  // a kill in the middle of the last record
  auto c = sweep::read_checkpoint(p);
  EXPECT_TRUE(c.torn_tail);
  ASSERT_EQ(c.rows.size(), 1u);
  EXPECT_EQ(c.trajectory_offsets.count(1), 0u);  // its row was lost: the run will be redone
  {
    auto w = sweep::CheckpointWriter::append(p, c.valid_end);
    io::ResultRow r;
    r.run = 2;
    w.write_row(r, false);
    w.close();
  }
  c = sweep::read_checkpoint(p);
  EXPECT_FALSE(c.torn_tail);
  ASSERT_EQ(c.rows.size(), 2u);
  EXPECT_EQ(c.rows[1].run, 2u);
  EXPECT_EQ(std::signbit(c.rows[0].metrics[1]), true);  // bits kept
  // a flipped byte is caught by the CRC
  {
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(c.valid_end - 2));
    f.put('\x7f');
  }
  EXPECT_EQ(sweep::read_checkpoint(p).rows.size(), 1u);
}

// A flipped bit in the middle of a journal: reading stops at that record, so
// every later one is dropped too; the resume says so (not "a torn record at
// the end"), reruns them, and the file is the uninterrupted one.
TEST(SweepRunner, ResumeAfterAFlippedBitMidJournalSaysEveryLaterRecordIsDropped) {
  const fs::path d = tmpdir("midflip");
  const auto src = source();
  sweep::run_sweep(src, options(d / "ref.h5", 1));
  auto o = options(d / "out.h5", 1);
  o.run = signal_at(12, SIGINT);
  ASSERT_TRUE(sweep::run_sweep(src, o).interrupted);
  const std::string ckpt = (d / "out.h5.ckpt").string();
  const sweep::CheckpointIndex before = sweep::scan_checkpoint(ckpt);
  ASSERT_GE(before.runs.size(), 6u);
  const std::uint64_t size = fs::file_size(ckpt);
  const std::uint64_t third = before.runs[2].row_offset;  // the third run's row record
  {
    std::fstream f(ckpt, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(third + 12));
    const char c = static_cast<char>(f.get());
    f.seekp(static_cast<std::streamoff>(third + 12));
    f.put(static_cast<char>(c ^ 0x10));
  }
  const sweep::CheckpointIndex after = sweep::scan_checkpoint(ckpt);
  EXPECT_TRUE(after.torn_tail);
  EXPECT_EQ(after.valid_end, third);
  EXPECT_EQ(after.runs.size(), 2u);
  auto r = options(d / "out.h5", 1);
  r.resume = true;
  std::ostringstream log;
  r.log = &log;
  const auto s = sweep::run_sweep(src, r);
  EXPECT_EQ(s.resumed, 2u);
  EXPECT_EQ(s.done, 15u);
  EXPECT_EQ(log.str().find("at the end"), std::string::npos) << log.str();
  EXPECT_NE(log.str().find("at byte " + std::to_string(third) + " of " + std::to_string(size)), std::string::npos)
      << log.str();
  EXPECT_NE(log.str().find("kept the 2 runs"), std::string::npos) << log.str();
  EXPECT_NE(log.str().find("every record after it"), std::string::npos) << log.str();
  EXPECT_EQ(io::dataset_contents((d / "ref.h5").string()), io::dataset_contents((d / "out.h5").string()));
}

// SIGHUP (a closed terminal or ssh session) stops a sweep as SIGINT and SIGTERM do.
TEST(SweepRunner, SighupStopsLikeSigtermAndResumes) {
  const fs::path d = tmpdir("sighup");
  const auto src = source();
  auto o = options(d / "out.h5", 2);
  o.run = signal_at(6, SIGHUP);
  const auto s = sweep::run_sweep(src, o);
  EXPECT_TRUE(s.interrupted);
  EXPECT_LT(s.done, 15u);
  auto r = options(d / "out.h5", 2);
  r.resume = true;
  EXPECT_EQ(sweep::run_sweep(src, r).done, 15u);
}

TEST(SweepRunner, ParseShard) {
  const auto s = sweep::parse_shard("2/8");
  EXPECT_EQ(s.index, 1u);
  EXPECT_EQ(s.count, 8u);
  EXPECT_TRUE(s.contains(9));
  EXPECT_EQ(s.text(), "2/8");
  for (const char* bad : {"0/2", "3/2", "1", "a/b", "1/0", "1/2x"}) EXPECT_THROW(sweep::parse_shard(bad), InputError) << bad;
}

// The real simulator: a replayed run's metrics equal the stored row bit for bit.
TEST(SweepRunner, ReplayWithSimulateReproducesTheRowExactly) {
  const fs::path d = tmpdir("replay");
  nlohmann::json spec = {{"name", "replay_test"},
                         {"base", {{"integration", {{"t_end", 3.0}}}}},
                         {"grid", {{"plant.load.mass", {0.15, 0.25}}}}};
  const auto src = sweep::source_from_plan(sweep::SweepPlan::from_json(spec, "test"));
  auto o = options(d / "sweep.h5", 2);
  o.run = {};  // simulate()
  sweep::run_sweep(src, o);
  const auto rep = sweep::replay_run((d / "sweep.h5").string(), 1);
  EXPECT_TRUE(rep.identical) << (rep.differences.empty() ? "" : rep.differences[0]);
  EXPECT_GT(rep.compared, 50u);
  EXPECT_TRUE(rep.run.has_trajectory);
  EXPECT_FALSE(rep.run.trajectory.empty());
  sweep::write_single_run((d / "one.h5").string(), rep.source, rep.run);
  const io::ResultsReader one((d / "one.h5").string());
  EXPECT_EQ(one.info().n_runs, 1u);
  EXPECT_EQ(one.trajectory_runs(), std::vector<std::uint64_t>{1});
  // and a replay that computes something else is reported, not hidden
  const auto bad = sweep::replay_run((d / "sweep.h5").string(), 0, 1, [](const Scenario& s, const RunOptions& ro) {
    RunResult r = simulate(s, ro);
    r.metrics[0] = std::nextafter(r.metrics[0], 1e300);
    return r;
  });
  EXPECT_FALSE(bad.identical);
  EXPECT_THROW(sweep::replay_run((d / "sweep.h5").string(), 7), InputError);
}

}  // namespace

namespace {

// One run far slower than the rest: every later run waits behind it to go to
// the file in order, and the window that holds them stays bounded in memory.
TEST(SweepRunner, ReorderWindowStaysBoundedBehindOneSlowRun) {
  const fs::path d = tmpdir("window");
  const nlohmann::json spec = {{"name", "window_test"},
                               {"base", {{"integration", {{"t_end", 1.0}}}}},
                               {"random",
                                {{"samples", 3000}, {"method", "monte_carlo"}, {"seed", 2},
                                 {"vary", {{"plant.load.mass", {{"uniform", {0.1, 0.4}}}}}}}}};
  const sweep::SweepSource src = sweep::source_from_plan(sweep::SweepPlan::from_json(spec, "window_test"));
  const double first_mass = src.scenario(0).plant.load.mass;
  auto o = options(d / "slow.h5", 2);
  o.run = [first_mass](const Scenario& s, const RunOptions& ro) {
    if (s.plant.load.mass == first_mass)  // run 0: held until the others are all done
      std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    return fake_run(s, ro);
  };
  const auto slow = sweep::run_sweep(src, o);
  EXPECT_EQ(slow.done, 3000u);
  EXPECT_GT(slow.peak_window_rows, 100u) << "run 0 did not hold the others back: the test proved nothing";
  EXPECT_LE(slow.peak_window_rows, 1024u);
  auto ref = options(d / "ref.h5", 1);
  sweep::run_sweep(src, ref);
  EXPECT_EQ(io::dataset_contents((d / "slow.h5").string()), io::dataset_contents((d / "ref.h5").string()));
  EXPECT_EQ(io::attribute_contents((d / "slow.h5").string()), io::attribute_contents((d / "ref.h5").string()));
}

// The largest team the schema allows: thousands of columns, all attached to the run scale.
TEST(SweepRunner, WritesTheLargestTeamTheSchemaAllows) {
  const fs::path d = tmpdir("uav64");
  const nlohmann::json spec = {
      {"name", "uav64"},
      {"base",
       {{"n_uav", 64},
        {"plant", {{"load", {{"cable_angle_deg", 40}}}}},
        {"control", {{"apf", {{"rho_obs", 30}}}}},
        {"integration", {{"t_end", 0.1}}}}},
      {"grid", {{"plant.load.mass", {0.2, 0.3}}}}};
  const sweep::SweepSource src = sweep::source_from_plan(sweep::SweepPlan::from_json(spec, "uav64"));
  auto o = options(d / "out.h5", 2);
  sweep::run_sweep(src, o);
  io::ResultsReader r((d / "out.h5").string());
  EXPECT_EQ(r.info().n_uav, 64);
  EXPECT_EQ(r.columns().metrics.size(), metric_columns(64).size());
  const auto rows = r.rows();
  ASSERT_EQ(rows.size(), 2u);
  const std::vector<double> want = fake_run(src.scenario(1), RunOptions{}).metrics;
  const std::vector<ColumnInfo>& cols = r.columns().metrics;
  ASSERT_EQ(rows[1].metrics.size(), want.size());
  for (std::size_t k = 0; k < want.size(); ++k) {
    if (cols[k].name != "wall_seconds") {
      EXPECT_EQ(rows[1].metrics[k], want[k]) << cols[k].name;
    }
  }
}

}  // namespace
