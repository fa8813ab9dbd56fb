// Writes the results file of docs/FILE_FORMAT.md in one pass, in run order.
#include <slung/io/results.hpp>

#include "h5util.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <map>
#include <stdexcept>

namespace slung::io {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kParamBlock = 1024;  // rows of /params flattened at a time

void flatten_into(const nlohmann::json& j, const std::string& prefix,
                  std::vector<std::pair<std::string, nlohmann::json>>& out) {
  auto join = [&](const std::string& k) { return prefix.empty() ? k : prefix + "." + k; };
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) flatten_into(it.value(), join(it.key()), out);
    return;
  }
  if (j.is_array()) {
    if (j.empty()) return;
    const bool nested = std::any_of(j.begin(), j.end(),
                                    [](const nlohmann::json& e) { return e.is_object() || e.is_array(); });
    if (nested) {
      for (std::size_t i = 0; i < j.size(); ++i) flatten_into(j[i], join(std::to_string(i)), out);
      return;
    }
  }
  out.emplace_back(prefix, j);
}

// What one /params column holds, decided from every row (the union).
struct ParamColumn {
  enum Kind { f64, i64, u8, str } kind = f64;
  std::size_t width = 0;  // 0: scalar, k: (n, k)
  std::size_t present = 0;
  bool saw_f64 = false, saw_i64 = false, saw_bool = false, saw_str = false, saw_vec = false,
       saw_other = false;
  H5::DataSet ds;
  std::vector<double> f;
  std::vector<std::int64_t> i;
  std::vector<std::uint8_t> u;
  std::vector<std::string> s;
};

bool numeric_array(const nlohmann::json& v) {
  return v.is_array() && std::all_of(v.begin(), v.end(), [](const nlohmann::json& e) {
           return e.is_number() || e.is_boolean() || e.is_null();
         });
}

void observe(ParamColumn& c, const nlohmann::json& v) {
  if (v.is_null()) return;  // missing
  ++c.present;
  if (v.is_boolean()) c.saw_bool = true;
  else if (v.is_number_integer()) c.saw_i64 = true;
  else if (v.is_number()) c.saw_f64 = true;
  else if (v.is_string()) c.saw_str = true;
  else if (numeric_array(v)) { c.saw_vec = true; c.width = std::max(c.width, v.size()); }
  else c.saw_other = true;
}

void decide(ParamColumn& c, std::size_t n_rows) {
  if (c.saw_str || c.saw_other) { c.kind = ParamColumn::str; c.width = 0; return; }
  if (c.saw_vec) { c.kind = ParamColumn::f64; c.width = std::max<std::size_t>(c.width, 1); return; }
  c.width = 0;
  const int kinds = int(c.saw_f64) + int(c.saw_i64) + int(c.saw_bool);
  if (c.saw_f64 || kinds > 1 || c.present < n_rows) c.kind = ParamColumn::f64;
  else if (c.saw_i64) c.kind = ParamColumn::i64;
  else c.kind = ParamColumn::u8;
}

double as_double(const nlohmann::json& v) {
  if (v.is_boolean()) return v.get<bool>() ? 1.0 : 0.0;
  if (v.is_number()) return v.get<double>();
  return kNaN;
}

void put(ParamColumn& c, std::size_t r, const nlohmann::json* v) {
  switch (c.kind) {
    case ParamColumn::str:
      c.s[r] = (!v || v->is_null()) ? std::string() : v->is_string() ? v->get<std::string>() : v->dump();
      break;
    case ParamColumn::i64: c.i[r] = v->get<std::int64_t>(); break;
    case ParamColumn::u8: c.u[r] = v->get<bool>() ? 1 : 0; break;
    case ParamColumn::f64:
      if (c.width == 0) {
        c.f[r] = v ? as_double(*v) : kNaN;
      } else {
        double* row = &c.f[r * c.width];
        std::fill(row, row + c.width, kNaN);
        if (!v) break;
        if (v->is_array()) {
          for (std::size_t k = 0; k < v->size() && k < c.width; ++k) row[k] = as_double((*v)[k]);
        } else {
          row[0] = as_double(*v);
        }
      }
      break;
  }
}

H5::DataSet make_dataset(const H5::Group& g, const std::string& name, const H5::DataType& type,
                         const std::vector<hsize_t>& dims) {
  H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
  return g.createDataSet(name, type, space, h5::dataset_props(dims));
}

void write_rows_block(H5::DataSet& ds, const H5::PredType& mem, const void* data,
                      std::vector<hsize_t> dims, hsize_t offset, hsize_t count) {
  if (count == 0) return;
  H5::DataSpace file_space = ds.getSpace();
  std::vector<hsize_t> start(dims.size(), 0);
  start[0] = offset;
  dims[0] = count;
  file_space.selectHyperslab(H5S_SELECT_SET, dims.data(), start.data());
  H5::DataSpace mem_space(static_cast<int>(dims.size()), dims.data());
  ds.write(data, mem, mem_space, file_space);
}

void describe(const H5::H5Object& obj, const std::string& unit, const std::string& description) {
  h5::attr_str(obj, "units", unit);
  h5::attr_str(obj, "description", description);
}

// A per-run (n_rows) dataset with the `run` dimension scale attached.
class PerRun {
 public:
  PerRun(const H5::DataSet& run, std::size_t n) : run_(run), n_(n) {}
  H5::DataSet make(const H5::Group& g, const std::string& name, const H5::DataType& type,
                   std::size_t width = 0) const {
    std::vector<hsize_t> dims{n_};
    if (width > 0) dims.push_back(width);
    H5::DataSet ds = make_dataset(g, name, type, dims);
    if (H5DSattach_scale(ds.getId(), run_.getId(), 0) < 0)
      throw std::runtime_error("HDF5: cannot attach the run scale to " + name);
    return ds;
  }
  std::size_t n() const { return n_; }

 private:
  H5::DataSet run_;
  hsize_t n_;
};

void write_doubles(const PerRun& pr, const H5::Group& g, const std::string& name,
                   const std::vector<double>& v, const std::string& unit, const std::string& desc) {
  H5::DataSet ds = pr.make(g, name, H5::PredType::IEEE_F64LE);
  if (!v.empty()) ds.write(v.data(), H5::PredType::NATIVE_DOUBLE);
  describe(ds, unit, desc);
}

void write_columns(const PerRun& pr, H5::Group g, const std::vector<ColumnInfo>& cols,
                   const std::vector<ResultRow>& rows, bool metrics) {
  nlohmann::json order = nlohmann::json::array();
  for (const ColumnInfo& c : cols) order.push_back(c.name);
  h5::attr_str(g, "columns", order.dump());
  std::vector<double> v(rows.size());
  for (std::size_t k = 0; k < cols.size(); ++k) {
    for (std::size_t r = 0; r < rows.size(); ++r) {
      const std::vector<double>& src = metrics ? rows[r].metrics : rows[r].uub;
      v[r] = k < src.size() ? src[k] : kNaN;
    }
    H5::DataSet ds = pr.make(g, cols[k].name, H5::PredType::IEEE_F64LE);
    if (!v.empty()) ds.write(v.data(), H5::PredType::NATIVE_DOUBLE);
    describe(ds, cols[k].unit, cols[k].description);
    if (is_nondeterministic_column(cols[k].name)) h5::attr_i64(ds, "nondeterministic", 1);
  }
}

void write_params(const PerRun& pr, const H5::Group& g, const WriteInput& in, std::size_t n) {
  std::map<std::string, ParamColumn> cols;
  for (std::size_t r = 0; r < n; ++r)
    for (const auto& [path, value] : flatten_params(in.params(r))) observe(cols[path], value);
  for (auto it = cols.begin(); it != cols.end();) {
    if (it->second.present == 0) it = cols.erase(it);  // null in every run: nothing to store
    else { decide(it->second, n); ++it; }
  }
  for (auto& [path, c] : cols) {
    switch (c.kind) {
      case ParamColumn::f64: c.ds = pr.make(g, path, H5::PredType::IEEE_F64LE, c.width); break;
      case ParamColumn::i64: c.ds = pr.make(g, path, H5::PredType::STD_I64LE); break;
      case ParamColumn::u8: c.ds = pr.make(g, path, H5::PredType::STD_U8LE); break;
      case ParamColumn::str: c.ds = pr.make(g, path, h5::vlen_str()); break;
    }
    std::pair<std::string, std::string> doc{"", ""};
    if (in.param_docs) doc = in.param_docs(path);
    if (doc.second.empty()) doc.second = "scenario key " + path + " (resolved)";
    describe(c.ds, doc.first, doc.second);
  }
  for (std::size_t r0 = 0; r0 < n; r0 += kParamBlock) {
    const std::size_t count = std::min(kParamBlock, n - r0);
    for (auto& [path, c] : cols) {
      const std::size_t w = std::max<std::size_t>(c.width, 1);
      if (c.kind == ParamColumn::f64) c.f.assign(count * w, kNaN);
      if (c.kind == ParamColumn::i64) c.i.assign(count, 0);
      if (c.kind == ParamColumn::u8) c.u.assign(count, 0);
      if (c.kind == ParamColumn::str) c.s.assign(count, std::string());
    }
    for (std::size_t r = 0; r < count; ++r) {
      std::map<std::string, nlohmann::json> leaves;
      for (auto& kv : flatten_params(in.params(r0 + r))) leaves.emplace(std::move(kv));
      for (auto& [path, c] : cols) {
        auto it = leaves.find(path);
        put(c, r, (it == leaves.end() || it->second.is_null()) ? nullptr : &it->second);
      }
    }
    for (auto& [path, c] : cols) {
      const std::vector<hsize_t> dims = h5::dims_of(c.ds);
      switch (c.kind) {
        case ParamColumn::f64: write_rows_block(c.ds, H5::PredType::NATIVE_DOUBLE, c.f.data(), dims, r0, count); break;
        case ParamColumn::i64: write_rows_block(c.ds, H5::PredType::NATIVE_INT64, c.i.data(), dims, r0, count); break;
        case ParamColumn::u8: write_rows_block(c.ds, H5::PredType::NATIVE_UINT8, c.u.data(), dims, r0, count); break;
        case ParamColumn::str: h5::write_strings(c.ds, c.s, r0); break;
      }
    }
  }
}

void write_trajectory(const H5::Group& parent, std::uint64_t run, RunStatus status, const Trajectory& tr) {
  H5::Group g = h5::make_group(parent, std::to_string(run));
  h5::attr_i64(g, "run", static_cast<std::int64_t>(run));
  h5::attr_str(g, "status", to_string(status));
  nlohmann::json names = nlohmann::json::array({"t"});
  for (const Series& s : tr.series) names.push_back(s.name);
  h5::attr_str(g, "series", names.dump());
  const hsize_t T = tr.t.size();
  {
    H5::DataSet ds = make_dataset(g, "t", H5::PredType::IEEE_F64LE, {T});
    if (T) ds.write(tr.t.data(), H5::PredType::NATIVE_DOUBLE);
    describe(ds, "s", "observer sample time");
  }
  for (const Series& s : tr.series) {
    std::vector<hsize_t> dims{T};
    hsize_t inner = 1;
    for (std::size_t d : s.inner_shape) { dims.push_back(d); inner *= d; }
    if (s.data.size() != T * inner)
      throw std::runtime_error("trajectory series " + s.name + " of run " + std::to_string(run) +
                               " has " + std::to_string(s.data.size()) + " values, expected " +
                               std::to_string(T * inner));
    H5::DataSet ds = make_dataset(g, s.name, H5::PredType::IEEE_F64LE, dims);
    if (!s.data.empty()) ds.write(s.data.data(), H5::PredType::NATIVE_DOUBLE);
    describe(ds, s.unit, s.description);
  }
}

}  // namespace

bool is_nondeterministic_column(const std::string& name) { return name.find("wall") != std::string::npos; }

bool is_design_bookkeeping(const std::string& path) { return !path.empty() && path[0] == '_'; }

ResultRow make_row(std::uint64_t run, std::uint64_t seed, const RunResult& result) {
  ResultRow r;
  r.run = run;
  r.seed = seed;
  r.status = result.status;
  r.message = result.message;
  r.t_fail = result.t_fail < 0.0 ? kNaN : result.t_fail;
  r.metrics = result.metrics;
  r.uub = result.uub;
  return r;
}

std::vector<std::pair<std::string, nlohmann::json>> flatten_params(const nlohmann::json& resolved) {
  std::vector<std::pair<std::string, nlohmann::json>> out;
  flatten_into(resolved, "", out);
  return out;
}

std::string utc_now_iso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

void write_results_file(const std::string& path, const WriteInput& in) {
  if (!in.rows) throw std::logic_error("write_results_file: no rows");
  const std::vector<ResultRow>& rows = *in.rows;
  for (std::size_t r = 1; r < rows.size(); ++r)
    if (rows[r].run <= rows[r - 1].run)
      throw std::logic_error("write_results_file: rows not sorted by run or duplicated");
  const std::string tmp = path + ".tmp";
  std::remove(tmp.c_str());
  H5::Exception::dontPrint();
  try {
    H5::FileCreatPropList fcpl;
    H5Pset_obj_track_times(fcpl.getId(), false);
    H5::H5File file(tmp, H5F_ACC_TRUNC, fcpl);
    H5::Group root = file.openGroup("/");

    FileInfo info = in.info;
    info.n_runs = rows.size();
    info.n_ok = static_cast<std::uint64_t>(
        std::count_if(rows.begin(), rows.end(), [](const ResultRow& r) { return r.status == RunStatus::ok; }));
    info.n_failed = static_cast<std::uint64_t>(std::count_if(rows.begin(), rows.end(), [](const ResultRow& r) {
      return r.status != RunStatus::ok && r.status != RunStatus::not_run;
    }));
    h5::attr_i64(root, "format_version", kFormatVersion);
    h5::attr_str(root, "tool_version", info.tool_version);
    h5::attr_str(root, "git_sha", info.git_sha);
    h5::attr_str(root, "spec", info.spec);
    h5::attr_str(root, "spec_hash", info.spec_hash);
    h5::attr_str(root, "spec_name", info.spec_name);
    h5::attr_str(root, "created", info.created.empty() ? utc_now_iso8601() : info.created);
    h5::attr_i64(root, "threads", info.threads);
    h5::attr_i64(root, "ranks", info.ranks);
    h5::attr_u64(root, "n_runs", info.n_runs);
    h5::attr_u64(root, "n_runs_total", info.n_runs_total);
    h5::attr_u64(root, "n_ok", info.n_ok);
    h5::attr_u64(root, "n_failed", info.n_failed);
    h5::attr_i64(root, "n_uav", info.n_uav);
    h5::attr_str(root, "varied_params", nlohmann::json(info.varied_params).dump());
    h5::attr_str(root, "shard", info.shard);
    h5::attr_str(root, "nondeterministic_attributes", R"(["created","threads","ranks"])");

    const std::size_t n = rows.size();
    H5::DataSet run = make_dataset(root, "run", H5::PredType::STD_I64LE, {n});
    {
      std::vector<std::int64_t> v(n);
      for (std::size_t r = 0; r < n; ++r) v[r] = static_cast<std::int64_t>(rows[r].run);
      if (n) run.write(v.data(), H5::PredType::NATIVE_INT64);
    }
    describe(run, "", "run index in the sweep (dimension scale)");
    if (H5DSset_scale(run.getId(), "run") < 0) throw std::runtime_error("HDF5: cannot make /run a scale");
    const PerRun pr(run, n);

    {
      const H5::EnumType et = h5::status_enum();
      H5::DataSet ds = pr.make(root, "status", et);
      std::vector<std::int8_t> v(n);
      for (std::size_t r = 0; r < n; ++r) v[r] = static_cast<std::int8_t>(rows[r].status);
      if (n) ds.write(v.data(), et);
      describe(ds, "", "run status (MODEL.md §8)");
    }
    {
      H5::DataSet ds = pr.make(root, "status_message", h5::vlen_str());
      std::vector<std::string> v(n);
      for (std::size_t r = 0; r < n; ++r) v[r] = rows[r].message;
      h5::write_strings(ds, v);
      describe(ds, "", "why the run failed, or warnings (empty if none)");
    }
    {
      std::vector<double> v(n);
      for (std::size_t r = 0; r < n; ++r) v[r] = rows[r].t_fail;
      write_doubles(pr, root, "t_fail", v, "s", "time of failure (NaN if the run did not fail)");
    }
    {
      H5::DataSet ds = pr.make(root, "seed", H5::PredType::STD_U64LE);
      std::vector<std::uint64_t> v(n);
      for (std::size_t r = 0; r < n; ++r) v[r] = rows[r].seed;
      if (n) ds.write(v.data(), H5::PredType::NATIVE_UINT64);
      describe(ds, "", "the run's random stream seed, from (spec seed, run index)");
    }
    write_columns(pr, h5::make_group(root, "metrics"), in.columns.metrics, rows, true);
    write_columns(pr, h5::make_group(root, "uub"), in.columns.uub, rows, false);
    if (in.params) {
      const H5::Group params = h5::make_group(root, "params");
      write_params(pr, params, in, n);
      // A one-run file (sim, replay) also keeps its resolved scenario as one JSON text: `slung sim` takes it
      // back, so without the design's bookkeeping columns (`_saltelli.*`), which are no scenario keys.
      if (n == 1) {
        nlohmann::json scenario = in.params(0);
        for (auto it = scenario.begin(); it != scenario.end();)
          it = is_design_bookkeeping(it.key()) ? scenario.erase(it) : std::next(it);
        h5::attr_str(params, "scenario", scenario.dump(2) + "\n");
      }
    } else {
      h5::make_group(root, "params");
    }

    H5::Group trajectories = h5::make_group(root, "trajectories");
    std::vector<std::uint64_t> truns = in.trajectory_runs;
    std::sort(truns.begin(), truns.end());
    truns.erase(std::unique(truns.begin(), truns.end()), truns.end());
    for (std::uint64_t tr : truns) {
      auto it = std::lower_bound(rows.begin(), rows.end(), tr,
                                 [](const ResultRow& r, std::uint64_t v) { return r.run < v; });
      const RunStatus st = (it != rows.end() && it->run == tr) ? it->status : RunStatus::not_run;
      write_trajectory(trajectories, tr, st, in.load_trajectory(tr));
    }
    file.close();
  } catch (const H5::Exception& e) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write " + path + ": HDF5: " + e.getDetailMsg());
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename " + tmp + " to " + path);
  }
}

}  // namespace slung::io
