// merge and replay (runner.hpp): both rebuild what the runner wrote from the
// spec text stored in a file, so their output equals a single-machine run.
#include <slung/sweep/runner.hpp>

#include <slung/json_input.hpp>
#include <slung/scenario_schema.hpp>
#include <slung/sweep/checkpoint.hpp>

#include <algorithm>
#include <optional>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

namespace slung::sweep {

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

io::WriteInput write_input(const SweepSource& src, const std::vector<io::ResultRow>& rows) {
  io::WriteInput in;
  in.info = base_file_info(src);
  in.columns = columns_for(src.n_uav);
  in.rows = &rows;
  in.params = [&src, &rows](std::size_t row) { return run_params(src, rows[row].run); };
  in.param_docs = param_doc;
  return in;
}

}  // namespace

namespace {
std::vector<FileSourceReader>& file_source_readers() {
  static std::vector<FileSourceReader> readers;
  return readers;
}
}  // namespace

void register_file_source(FileSourceReader reader) { file_source_readers().push_back(std::move(reader)); }

SweepSource source_from_file(const io::ResultsReader& reader) {
  const std::string& text = reader.info().spec;
  const std::string name = reader.path() + " (stored spec)";
  const SweepPlan plan = SweepPlan::from_json(parse_json_text(text, name), name);
  for (const FileSourceReader& r : file_source_readers())
    if (std::optional<SweepSource> s = r(plan, reader)) return std::move(*s);
  return source_from_plan(plan);
}

void write_single_run(const std::string& output, const SweepSource& src, const OneRun& run,
                      const std::string& replay_of) {
  std::vector<io::ResultRow> rows{run.row};
  io::WriteInput in = write_input(src, rows);
  in.info.threads = 1;
  in.info.shard = "1/1";
  in.info.replay_of = replay_of;
  in.info.replay_run = run.row.run;
  if (run.has_trajectory) {
    in.trajectory_runs = {run.row.run};
    in.load_trajectory = [&run](std::uint64_t) { return run.trajectory; };
  }
  io::write_results_file(output, in);
}

MergeSummary merge_files(const std::vector<std::string>& shards, const std::string& output, bool overwrite) {
  if (shards.empty()) throw InputError("SHARDS", "no shard files given");
  std::error_code ec;
  if (!overwrite && std::filesystem::exists(output, ec))
    throw InputError("--output", output + " exists; use --overwrite to replace it");
  std::vector<io::ResultsReader> readers;
  for (const std::string& s : shards) readers.emplace_back(s);
  const io::FileInfo& first = readers.front().info();
  for (const io::ResultsReader& r : readers) {
    if (r.info().spec_hash != first.spec_hash)
      throw InputError("", "cannot merge: " + r.path() + " is of another spec (hash " + r.info().spec_hash + ") than " +
                               readers.front().path() + " (hash " + first.spec_hash + ")");
    if (std::filesystem::equivalent(r.path(), output, ec))
      throw InputError("--output", "the output " + output + " is one of the shards");
  }
  const SweepSource src = source_from_file(readers.front());
  // Which shard holds each run, from the /run columns alone (4 bytes a run):
  // every conflict is found before a row is written.
  std::vector<std::int32_t> owner(src.size, -1);
  std::map<std::uint64_t, std::size_t> traj_owner;
  for (std::size_t k = 0; k < readers.size(); ++k) {
    for (std::uint64_t run : readers[k].runs()) {
      if (run >= src.size)
        throw InputError("", "cannot merge: " + readers[k].path() + " has run " + std::to_string(run) +
                                 " but the spec has " + std::to_string(src.size) + " runs");
      if (owner[run] >= 0)
        throw InputError("", "cannot merge: run " + std::to_string(run) + " is in both " +
                                 readers[static_cast<std::size_t>(owner[run])].path() + " and " +
                                 readers[k].path() + " (overlapping shards)");
      owner[run] = static_cast<std::int32_t>(k);
    }
    for (std::uint64_t t : readers[k].trajectory_runs()) traj_owner[t] = k;
  }
  std::vector<std::size_t> missing;
  for (std::size_t i = 0; i < src.size; ++i)
    if (owner[i] < 0) missing.push_back(i);
  if (!missing.empty()) {
    std::string list;
    for (std::size_t k = 0; k < missing.size() && k < 10; ++k) list += (k ? ", " : "") + std::to_string(missing[k]);
    if (missing.size() > 10) list += ", ...";
    throw InputError("", "cannot merge: " + std::to_string(missing.size()) + " of " + std::to_string(src.size) +
                             " runs are in no shard (" + list + "); is a shard missing or unfinished?");
  }
  // Rows stream from the shards in run order (each shard's rows ascend), a
  // block per shard at a time, so memory does not grow with the sweep.
  const std::size_t block_rows = std::clamp<std::size_t>((std::size_t{16} << 10) / readers.size(), 64, 1024);
  std::vector<io::ResultsReader::RowStream> streams;
  for (const io::ResultsReader& r : readers) streams.emplace_back(r, block_rows);
  io::FileInfo info = base_file_info(src);
  std::int64_t threads = 1;
  for (const io::ResultsReader& r : readers) threads = std::max(threads, r.info().threads);
  info.threads = threads;
  info.shard = "1/1";
  io::ResultsFileWriter writer(output, columns_for(src.n_uav));
  std::vector<RunStatus> status(src.size);  // for the trajectories' attribute
  io::ResultRow row;
  for (std::size_t run = 0; run < src.size; ++run) {
    io::ResultsReader::RowStream& from = streams[static_cast<std::size_t>(owner[run])];
    if (!from.next(row) || row.run != run)  // the /run column promised this row
      throw InputError("", "cannot merge: " + readers[static_cast<std::size_t>(owner[run])].path() +
                               " lost its row of run " + std::to_string(run) + " (is the file damaged?)");
    status[run] = row.status;
    writer.append(row);
  }
  for (const auto& [run, k] : traj_owner)
    writer.append_trajectory(run, run < src.size ? status[run] : RunStatus::not_run, readers[k].trajectory(run));
  writer.finish(info, [&src](std::size_t r) { return run_params(src, r); }, param_doc);
  return MergeSummary{src.size, traj_owner.size()};
}

ReplayResult replay_run(const std::string& file, std::size_t run, int every, const RunFunction& fn) {
  io::ResultsReader reader(file);
  ReplayResult res;
  res.source = source_from_file(reader);
  if (run >= res.source.size)
    throw InputError("--run", "run " + std::to_string(run) + " is out of range: the sweep has " +
                                  std::to_string(res.source.size) + " runs (0.." +
                                  std::to_string(res.source.size ? res.source.size - 1 : 0) + ")");
  bool found = false;
  for (io::ResultRow& r : reader.rows())
    if (r.run == run) {
      res.stored = std::move(r);
      found = true;
    }
  if (!found)
    throw InputError("--run", file + " has no row for run " + std::to_string(run) + " (shard " + reader.info().shard +
                                  ")");
  res.run = run_one(res.source, run, fn, /*force_trajectory=*/true, every);
  const io::Columns& cols = reader.columns();
  const io::ResultRow& a = res.run.row;
  const io::ResultRow& b = res.stored;
  auto compare = [&](const std::vector<ColumnInfo>& names, const std::vector<double>& x, const std::vector<double>& y) {
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (io::is_nondeterministic_column(names[k].name)) continue;
      ++res.compared;
      if (k >= x.size() || k >= y.size() || !same_bits(x[k], y[k])) res.differences.push_back(names[k].name);
    }
  };
  compare(cols.metrics, a.metrics, b.metrics);
  compare(cols.uub, a.uub, b.uub);
  res.compared += 3;
  if (a.status != b.status) res.differences.push_back("status");
  if (!same_bits(a.t_fail, b.t_fail) && !(std::isnan(a.t_fail) && std::isnan(b.t_fail)))
    res.differences.push_back("t_fail");
  if (a.seed != b.seed) res.differences.push_back("seed");
  res.identical = res.differences.empty();
  return res;
}

}  // namespace slung::sweep
