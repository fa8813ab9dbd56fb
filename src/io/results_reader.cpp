// Reads the results file of docs/FILE_FORMAT.md (replay, info, merge, tests).
#include <slung/io/results.hpp>
#include <slung/scenario.hpp>

#include "h5util.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace slung::io {

struct ResultsReader::Impl {
  explicit Impl(const std::string& p) : path(p), file(p, H5F_ACC_RDONLY) {}
  std::string path;
  H5::H5File file;
  FileInfo info;
  Columns columns;
};

namespace {

std::vector<ColumnInfo> read_column_infos(const H5::Group& g) {
  std::vector<std::string> names;
  const std::string order = h5::read_attr_str(g, "columns", "");
  if (!order.empty()) {
    names = nlohmann::json::parse(order).get<std::vector<std::string>>();
  } else {
    names = h5::child_names(g);
  }
  std::vector<ColumnInfo> out;
  for (const std::string& n : names) {
    H5::DataSet ds = g.openDataSet(n);
    out.push_back({n, h5::read_attr_str(ds, "units"), h5::read_attr_str(ds, "description")});
  }
  return out;
}

std::vector<double> read_doubles(const H5::DataSet& ds) {
  hsize_t n = 1;
  for (hsize_t d : h5::dims_of(ds)) n *= d;
  std::vector<double> v(n);
  if (n == 0) return v;
  if (ds.getTypeClass() == H5T_ENUM) {
    std::vector<std::int8_t> raw(n);
    ds.read(raw.data(), ds.getEnumType());
    std::copy(raw.begin(), raw.end(), v.begin());
  } else {
    ds.read(v.data(), H5::PredType::NATIVE_DOUBLE);
  }
  return v;
}

template <class T>
std::vector<T> read_typed(const H5::DataSet& ds, const H5::PredType& mem) {
  hsize_t n = 1;
  for (hsize_t d : h5::dims_of(ds)) n *= d;
  std::vector<T> v(n);
  if (n) ds.read(v.data(), mem);
  return v;
}

// Before HDF5 parses it: HDF5 can crash on damaged metadata.
void require_intact(const std::string& path) {
  if (const std::string problem = h5::file_checksum_problem(path); !problem.empty())
    throw InputError("", path + " is damaged: " + problem);
}

}  // namespace

ResultsReader::ResultsReader(const std::string& path) {
  h5::capture_errors();
  h5::reset_error_cause();
  bool is_h5 = false;
  try {
    is_h5 = H5::H5File::isHdf5(path);
  } catch (const H5::Exception&) {
    throw InputError("", path + ": cannot open (missing or unreadable)");
  }
  if (!is_h5) throw InputError("", path + ": not an HDF5 file");
  require_intact(path);
  try {
    impl_ = std::make_unique<Impl>(path);
    H5::Group root = impl_->file.openGroup("/");
    if (!root.attrExists("format_version") || !impl_->file.nameExists("run") ||
        !impl_->file.nameExists("metrics"))
      throw InputError("", path + ": not a slung results file (no format_version, /run or /metrics)");
    FileInfo& fi = impl_->info;
    fi.tool_version = h5::read_attr_str(root, "tool_version");
    fi.git_sha = h5::read_attr_str(root, "git_sha");
    fi.spec = h5::read_attr_str(root, "spec");
    fi.spec_hash = h5::read_attr_str(root, "spec_hash");
    fi.spec_name = h5::read_attr_str(root, "spec_name");
    fi.created = h5::read_attr_str(root, "created");
    fi.threads = h5::read_attr_i64(root, "threads", 0);
    fi.ranks = h5::read_attr_i64(root, "ranks", 1);
    fi.n_runs = static_cast<std::uint64_t>(h5::read_attr_i64(root, "n_runs", 0));
    fi.n_runs_total = static_cast<std::uint64_t>(h5::read_attr_i64(root, "n_runs_total", static_cast<std::int64_t>(fi.n_runs)));
    fi.n_ok = static_cast<std::uint64_t>(h5::read_attr_i64(root, "n_ok", 0));
    fi.n_failed = static_cast<std::uint64_t>(h5::read_attr_i64(root, "n_failed", 0));
    fi.n_uav = h5::read_attr_i64(root, "n_uav", 0);
    const std::string varied = h5::read_attr_str(root, "varied_params", "[]");
    fi.varied_params = nlohmann::json::parse(varied.empty() ? "[]" : varied).get<std::vector<std::string>>();
    fi.shard = h5::read_attr_str(root, "shard", "1/1");
    fi.replay_of = h5::read_attr_str(root, "replay_of");
    fi.replay_run = static_cast<std::uint64_t>(h5::read_attr_i64(root, "replay_run", 0));
    impl_->columns.metrics = read_column_infos(impl_->file.openGroup("metrics"));
    if (impl_->file.nameExists("uub")) impl_->columns.uub = read_column_infos(impl_->file.openGroup("uub"));
  } catch (const H5::Exception&) {
    throw InputError("", path + ": cannot read results file: " + h5::error_cause() + " (is the file damaged?)");
  } catch (const nlohmann::json::exception& e) {
    throw InputError("", path + ": malformed attribute: " + e.what());
  }
}

namespace {

// Any failure to read a file that passed the open checks is damage (a
// checksum, a truncated or flipped chunk): bad input naming the file.
template <class F>
auto guarded(const std::string& path, const std::string& what, F&& body) -> decltype(body()) {
  h5::reset_error_cause();
  try {
    return body();
  } catch (const h5::DamagedData& e) {
    throw InputError("", path + " is damaged: " + e.what());
  } catch (const H5::Exception&) {
    throw InputError("", path + ": cannot read " + what + ": " + h5::error_cause() + " (is the file damaged?)");
  } catch (const nlohmann::json::exception& e) {
    throw InputError("", path + ": cannot read " + what + ": malformed JSON text: " + e.what());
  } catch (const std::out_of_range&) {
    throw InputError("", path + ": cannot read " + what + ": datasets of unequal length (is the file damaged?)");
  }
}

}  // namespace

ResultsReader::~ResultsReader() = default;
ResultsReader::ResultsReader(ResultsReader&&) noexcept = default;
ResultsReader& ResultsReader::operator=(ResultsReader&&) noexcept = default;

const std::string& ResultsReader::path() const { return impl_->path; }
const FileInfo& ResultsReader::info() const { return impl_->info; }
const Columns& ResultsReader::columns() const { return impl_->columns; }

std::vector<ResultRow> ResultsReader::rows() const {
  std::vector<ResultRow> out;
  RowStream stream(*this, std::size_t{1} << 16);
  for (ResultRow row; stream.next(row);) out.push_back(std::move(row));
  return out;
}

std::vector<std::uint64_t> ResultsReader::runs() const {
  return guarded(impl_->path, "/run", [&] {
    const auto run = read_typed<std::int64_t>(impl_->file.openDataSet("run"), H5::PredType::NATIVE_INT64);
    return std::vector<std::uint64_t>(run.begin(), run.end());
  });
}

namespace {

// Elements [first, first + count) of a 1-D dataset.
void read_slice(const H5::DataSet& ds, const H5::DataType& mem, void* out, hsize_t first, hsize_t count) {
  H5::DataSpace file_space = ds.getSpace();
  file_space.selectHyperslab(H5S_SELECT_SET, &count, &first);
  const H5::DataSpace mem_space(1, &count);
  ds.read(out, mem, mem_space, file_space);
}

}  // namespace

ResultsReader::RowStream::RowStream(const ResultsReader& reader, std::size_t block_rows)
    : reader_(&reader), block_rows_(std::max<std::size_t>(block_rows, 1)) {
  n_rows_ = guarded(reader.path(), "/run", [&] { return static_cast<std::size_t>(h5::dims_of(reader.impl_->file.openDataSet("run")).at(0)); });
}

bool ResultsReader::RowStream::next(ResultRow& row) {
  if (in_block_ == block_.size()) {
    if (next_row_ >= n_rows_) return false;
    read_block();
  }
  row = std::move(block_[in_block_++]);
  return true;
}

void ResultsReader::RowStream::read_block() {
  const Impl& impl = *reader_->impl_;
  const hsize_t first = next_row_, count = std::min(block_rows_, n_rows_ - next_row_);
  guarded(impl.path, "its rows", [&] {
    const H5::H5File& f = impl.file;
    std::vector<std::int64_t> run(count);
    std::vector<std::uint64_t> seed(count);
    std::vector<std::int8_t> status(count);
    std::vector<double> t_fail(count), column(count);
    read_slice(f.openDataSet("run"), H5::PredType::NATIVE_INT64, run.data(), first, count);
    read_slice(f.openDataSet("seed"), H5::PredType::NATIVE_UINT64, seed.data(), first, count);
    const H5::DataSet st = f.openDataSet("status");
    read_slice(st, st.getEnumType(), status.data(), first, count);
    read_slice(f.openDataSet("t_fail"), H5::PredType::NATIVE_DOUBLE, t_fail.data(), first, count);
    block_.assign(count, ResultRow{});
    {
      const H5::DataSet ds = f.openDataSet("status_message");
      const H5::StrType t = h5::vlen_str();
      std::vector<char*> text(count, nullptr);
      read_slice(ds, t, text.data(), first, count);
      for (hsize_t r = 0; r < count; ++r) block_[r].message = text[r] ? text[r] : "";
      const H5::DataSpace mem_space(1, &count);
      H5::DataSet::vlenReclaim(text.data(), t, mem_space);
      h5::StringChecksum sum(message_crc_);
      for (const ResultRow& r : block_) sum.add(r.message);
      message_crc_ = sum.value();
      if (first + count == n_rows_) {
        const std::string stored = h5::read_attr_str(ds, "checksum", "");
        if (!stored.empty() && sum.text() != stored)
          throw h5::DamagedData("/status_message: the text does not match its checksum (" + stored + ")");
      }
    }
    for (hsize_t r = 0; r < count; ++r) {
      ResultRow& row = block_[r];
      row.run = static_cast<std::uint64_t>(run[r]);
      row.seed = seed[r];
      row.status = static_cast<RunStatus>(status[r]);
      row.t_fail = t_fail[r];
      row.metrics.resize(impl.columns.metrics.size());
      row.uub.resize(impl.columns.uub.size());
    }
    auto fill = [&](const std::string& group, const std::vector<ColumnInfo>& cols, bool metrics) {
      for (std::size_t k = 0; k < cols.size(); ++k) {
        read_slice(f.openDataSet(group + "/" + cols[k].name), H5::PredType::NATIVE_DOUBLE, column.data(), first, count);
        for (hsize_t r = 0; r < count; ++r) (metrics ? block_[r].metrics : block_[r].uub)[k] = column[r];
      }
    };
    fill("metrics", impl.columns.metrics, true);
    fill("uub", impl.columns.uub, false);
  });
  next_row_ += count;
  in_block_ = 0;
}

std::vector<std::string> ResultsReader::param_names() const {
  return guarded(impl_->path, "/params", [&] {
    std::vector<std::string> out;
    if (!impl_->file.nameExists("params")) return out;
    const H5::Group g = impl_->file.openGroup("params");
    out = h5::child_names(g);
    return out;
  });
}

std::vector<double> ResultsReader::numeric_column(const std::string& dataset) const {
  return guarded(impl_->path, dataset + " as numbers", [&] { return read_doubles(impl_->file.openDataSet(dataset)); });
}

ResultsReader::GroupAttributes ResultsReader::group_attributes(const std::string& group) const {
  return guarded(impl_->path, group + "'s attributes", [&] {
    GroupAttributes out;
    if (!impl_->file.nameExists(group)) return out;
    out.exists = true;
    const H5::Group g = impl_->file.openGroup(group);
    for (int k = 0; k < g.getNumAttrs(); ++k) {
      const H5::Attribute a = g.openAttribute(static_cast<unsigned>(k));
      const H5T_class_t cls = a.getTypeClass();
      if (cls == H5T_STRING) {
        out.text[a.getName()] = h5::read_attr_str(g, a.getName());
      } else if ((cls == H5T_FLOAT || cls == H5T_INTEGER) && a.getSpace().getSimpleExtentNpoints() == 1) {
        double v = 0;
        a.read(H5::PredType::NATIVE_DOUBLE, &v);
        out.numbers[a.getName()] = v;
      }
    }
    return out;
  });
}

std::vector<std::size_t> ResultsReader::shape(const std::string& dataset) const {
  return guarded(impl_->path, dataset, [&] {
    const auto d = h5::dims_of(impl_->file.openDataSet(dataset));
    return std::vector<std::size_t>(d.begin(), d.end());
  });
}

std::vector<std::uint64_t> ResultsReader::trajectory_runs() const {
  return guarded(impl_->path, "/trajectories", [&] {
    std::vector<std::uint64_t> out;
    if (!impl_->file.nameExists("trajectories")) return out;
    const H5::Group g = impl_->file.openGroup("trajectories");
    for (const std::string& name : h5::child_names(g)) out.push_back(std::stoull(name));
    std::sort(out.begin(), out.end());
    return out;
  });
}

Trajectory ResultsReader::trajectory(std::uint64_t run) const {
  return guarded(impl_->path, "the trajectory of run " + std::to_string(run), [&] {
    const std::string name = "trajectories/" + std::to_string(run);
    if (!impl_->file.nameExists("trajectories") || !impl_->file.nameExists(name))
      throw InputError("", impl_->path + ": run " + std::to_string(run) + " has no trajectory");
    const H5::Group g = impl_->file.openGroup(name);
    std::vector<std::string> names;
    const std::string order = h5::read_attr_str(g, "series", "");
    if (!order.empty()) names = nlohmann::json::parse(order).get<std::vector<std::string>>();
    else
      names = h5::child_names(g);
    Trajectory tr;
    tr.t = read_doubles(g.openDataSet("t"));
    for (const std::string& n : names) {
      if (n == "t") continue;
      const H5::DataSet ds = g.openDataSet(n);
      Series s;
      s.name = n;
      s.unit = h5::read_attr_str(ds, "units");
      s.description = h5::read_attr_str(ds, "description");
      const auto dims = h5::dims_of(ds);
      for (std::size_t k = 1; k < dims.size(); ++k) s.inner_shape.push_back(dims[k]);
      s.data = read_doubles(ds);
      tr.series.push_back(std::move(s));
    }
    return tr;
  });
}

namespace {

struct VisitState {
  std::vector<std::string> datasets;
  std::vector<std::pair<std::string, bool>> objects;  // groups and datasets ("/" first), is a dataset
};

herr_t visit_cb(hid_t, const char* name, const H5O_info_t* info, void* data) {
  auto* st = static_cast<VisitState*>(data);
  const std::string path = std::string(name) == "." ? "/" : std::string("/") + name;
  if (info->type == H5O_TYPE_DATASET) st->datasets.push_back(path);
  if (info->type == H5O_TYPE_DATASET || info->type == H5O_TYPE_GROUP)
    st->objects.emplace_back(path, info->type == H5O_TYPE_DATASET);
  return 0;
}

// Every group and dataset of an open file.
VisitState list_objects(const H5::H5File& file, const std::string& path) {
  VisitState st;
  if (H5Ovisit(file.getId(), H5_INDEX_NAME, H5_ITER_INC, visit_cb, &st) < 0)
    throw std::runtime_error(path + ": cannot list its objects");
  return st;
}

// Does a type hold object references anywhere (the dimension-scale lists)?
bool holds_references(hid_t type) {
  switch (H5Tget_class(type)) {
    case H5T_REFERENCE: return true;
    case H5T_VLEN:
    case H5T_ARRAY: {
      const hid_t base = H5Tget_super(type);
      const bool r = holds_references(base);
      H5Tclose(base);
      return r;
    }
    case H5T_COMPOUND:
      for (int k = 0; k < H5Tget_nmembers(type); ++k) {
        const hid_t m = H5Tget_member_type(type, static_cast<unsigned>(k));
        const bool r = holds_references(m);
        H5Tclose(m);
        if (r) return true;
      }
      return false;
    default: return false;
  }
}

}  // namespace

std::map<std::string, std::string> dataset_contents(const std::string& path, bool skip_nondeterministic) {
  h5::capture_errors();
  require_intact(path);
  return guarded(path, "its datasets", [&] {
    std::map<std::string, std::string> out;
    H5::H5File file(path, H5F_ACC_RDONLY);
    const VisitState st = list_objects(file, path);
    for (const std::string& name : st.datasets) {
      const H5::DataSet ds = file.openDataSet(name);
      if (skip_nondeterministic && h5::read_attr_i64(ds, "nondeterministic", 0) == 1) continue;
      const auto dims = h5::dims_of(ds);
      std::string blob = "shape";
      for (hsize_t d : dims) blob += " " + std::to_string(d);
      const H5::DataType ft = ds.getDataType();
      blob += " class " + std::to_string(static_cast<int>(ft.getClass())) + " size " + std::to_string(ft.getSize()) + "\n";
      if (ft.getClass() == H5T_STRING && ds.getStrType().isVariableStr()) {
        for (const std::string& s : h5::read_strings(ds)) blob += std::to_string(s.size()) + ":" + s;
      } else {
        hsize_t n = 1;
        for (hsize_t d : dims) n *= d;
        std::string raw(n * ft.getSize(), '\0');
        if (n) ds.read(raw.data(), ft);
        blob += raw;
      }
      out.emplace(name, std::move(blob));
    }
    return out;
  });
}

std::map<std::string, std::string> attribute_contents(const std::string& path) {
  h5::capture_errors();
  require_intact(path);
  return guarded(path, "its attributes", [&] {
    std::map<std::string, std::string> out;
    H5::H5File file(path, H5F_ACC_RDONLY);
    const VisitState st = list_objects(file, path);
    const std::string listed = h5::read_attr_str(file.openGroup("/"), "nondeterministic_attributes", "[]");
    const auto skip = nlohmann::json::parse(listed.empty() ? "[]" : listed).get<std::vector<std::string>>();
    auto add_attributes = [&](const std::string& name, const H5::H5Object& obj) {
      for (int k = 0; k < obj.getNumAttrs(); ++k) {
        const H5::Attribute a = obj.openAttribute(static_cast<unsigned>(k));
        const std::string attr = a.getName();
        if (name == "/" && std::find(skip.begin(), skip.end(), attr) != skip.end()) continue;
        const H5::DataType t = a.getDataType();
        if (holds_references(t.getId())) continue;  // file addresses, not content
        std::string blob = "class " + std::to_string(static_cast<int>(t.getClass())) + "\n";
        if (t.getClass() == H5T_STRING) {
          H5std_string text;
          a.read(a.getStrType(), text);
          blob += text;
        } else {
          std::string raw(a.getInMemDataSize(), '\0');
          a.read(t, raw.data());
          blob += raw;
        }
        out.emplace(name + "@" + attr, std::move(blob));
      }
    };
    for (const auto& [name, is_dataset] : st.objects) {
      if (is_dataset) add_attributes(name, file.openDataSet(name));
      else add_attributes(name, file.openGroup(name));
    }
    return out;
  });
}

}  // namespace slung::io
