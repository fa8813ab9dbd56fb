#include "h5util.hpp"

#include <slung/sim/run.hpp>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>
#include <cstdio>
#include <stdexcept>

namespace slung::io::h5 {

H5::EnumType status_enum() {
  H5::EnumType t(H5::IntType(H5::PredType::STD_I8LE));
  for (RunStatus s : all_statuses()) {
    std::int8_t v = static_cast<std::int8_t>(s);
    t.insert(to_string(s), &v);
  }
  return t;
}

H5::Group make_group(const H5::Group& parent, const std::string& name) {
  const hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
  H5Pset_obj_track_times(gcpl, false);
  const hid_t g = H5Gcreate2(parent.getId(), name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT);
  H5Pclose(gcpl);
  if (g < 0) throw std::runtime_error("HDF5: cannot create group " + name);
  H5Gclose(g);
  return parent.openGroup(name);
}

H5::DSetCreatPropList dataset_props(const std::vector<hsize_t>& dims, hsize_t chunk_rows, bool extendible,
                                    bool variable_length) {
  H5::DSetCreatPropList p;
  H5Pset_obj_track_times(p.getId(), false);
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total == 0 && !extendible) return p;  // empty: contiguous (chunks must be non-empty)
  std::vector<hsize_t> chunk = dims;
  hsize_t inner = 1;
  for (std::size_t i = 1; i < dims.size(); ++i) inner *= std::max<hsize_t>(dims[i], 1);
  for (std::size_t i = 1; i < chunk.size(); ++i) chunk[i] = std::max<hsize_t>(chunk[i], 1);
  // Keep a chunk near or below 64k elements so a row block stays cheap.
  const hsize_t rows = std::max<hsize_t>(1, std::min<hsize_t>(chunk_rows, 65536 / inner));
  chunk[0] = extendible ? rows : std::min(dims[0], rows);
  p.setChunk(static_cast<int>(chunk.size()), chunk.data());
  p.setShuffle();
  p.setDeflate(4);
  if (!variable_length) p.setFletcher32();  // last: the checksum covers the stored (compressed) bytes
  return p;
}

H5::FileAccPropList file_access_props() {
  H5::FileAccPropList p;
  // No raw-data chunk cache: every chunk is written once, whole, so caching
  // it (1 MiB per dataset by default) would only hold the last 1 MiB of each
  // of hundreds of columns in memory. Metadata in 64 KiB blocks (2 KiB by
  // default): with thousands of columns, the blocks freed as the `run`
  // scale's list of attached datasets grows are reused inside them, where
  // 2 KiB blocks left them as holes (docs/FILE_FORMAT.md "Size").
  if (H5Pset_libver_bounds(p.getId(), H5F_LIBVER_V110, H5F_LIBVER_LATEST) < 0 ||
      H5Pset_fclose_degree(p.getId(), H5F_CLOSE_STRONG) < 0 || H5Pset_cache(p.getId(), 0, 0, 0, 0.75) < 0 ||
      H5Pset_meta_block_size(p.getId(), 64 * 1024) < 0)
    throw std::runtime_error("HDF5: cannot set file access properties");
  return p;
}

std::vector<std::string> child_names(const H5::Group& g) {
  std::vector<std::string> names;
  hsize_t index = 0;
  auto add = [](hid_t, const char* name, const H5L_info_t*, void* out) -> herr_t {
    static_cast<std::vector<std::string>*>(out)->emplace_back(name);
    return 0;
  };
  if (H5Literate(g.getId(), H5_INDEX_NAME, H5_ITER_INC, &index, add, &names) < 0)
    throw std::runtime_error("HDF5: cannot list the group's members");
  return names;
}

namespace {

struct CauseWalk {
  std::string system;     // "error message = '...'" of a failed system call
  std::string innermost;  // the first (deepest) description
};

herr_t cause_cb(unsigned n, const H5E_error2_t* e, void* data) {
  auto* w = static_cast<CauseWalk*>(data);
  const std::string desc = e->desc ? e->desc : "";
  if (n == 0) w->innermost = desc;
  const std::string key = "error message = '";
  const auto k = desc.find(key);
  if (w->system.empty() && k != std::string::npos) {
    const auto end = desc.find('\'', k + key.size());
    w->system = desc.substr(k + key.size(), end == std::string::npos ? std::string::npos : end - k - key.size());
  }
  return 0;
}

// One slung thread calls HDF5 at a time (a thread-safe build still serialises every call).
std::string g_cause;

herr_t capture_cb(hid_t stack, void*) {
  if (!g_cause.empty()) return 0;
  CauseWalk w;
  H5Ewalk2(stack, H5E_WALK_UPWARD, cause_cb, &w);
  g_cause = !w.system.empty() ? w.system : w.innermost.empty() ? "unknown HDF5 error" : w.innermost;
  return 0;
}

}  // namespace

void capture_errors() { H5Eset_auto2(H5E_DEFAULT, capture_cb, nullptr); }
void reset_error_cause() { g_cause.clear(); }
std::string error_cause() { return g_cause.empty() ? "unknown HDF5 error" : g_cause; }

void StringChecksum::add(const std::string& s) {
  crc_ = static_cast<std::uint32_t>(crc32_z(crc_, reinterpret_cast<const Bytef*>(s.c_str()), s.size() + 1));
}

std::string StringChecksum::text() const {
  char buf[32];
  std::snprintf(buf, sizeof buf, "crc32:%08x", static_cast<unsigned>(crc_));
  return buf;
}

void extend_rows(H5::DataSet& ds, hsize_t rows) {
  std::vector<hsize_t> dims = dims_of(ds);
  dims[0] = rows;
  ds.extend(dims.data());
}

void attr_str(const H5::H5Object& obj, const std::string& name, const std::string& value) {
  const H5::StrType t = vlen_str();
  H5::Attribute a = obj.createAttribute(name, t, H5::DataSpace(H5S_SCALAR));
  a.write(t, H5std_string(value));
}

void attr_i64(const H5::H5Object& obj, const std::string& name, std::int64_t value) {
  H5::Attribute a = obj.createAttribute(name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_INT64, &value);
}

void attr_u64(const H5::H5Object& obj, const std::string& name, std::uint64_t value) {
  H5::Attribute a = obj.createAttribute(name, H5::PredType::STD_U64LE, H5::DataSpace(H5S_SCALAR));
  a.write(H5::PredType::NATIVE_UINT64, &value);
}

bool has_attr(const H5::H5Object& obj, const std::string& name) { return obj.attrExists(name); }

std::string read_attr_str(const H5::H5Object& obj, const std::string& name, const std::string& fallback) {
  if (!obj.attrExists(name)) return fallback;
  H5::Attribute a = obj.openAttribute(name);
  const H5::DataType ft = a.getDataType();
  if (ft.getClass() != H5T_STRING) return fallback;
  H5std_string out;
  a.read(a.getStrType(), out);
  return out;
}

std::int64_t read_attr_i64(const H5::H5Object& obj, const std::string& name, std::int64_t fallback) {
  if (!obj.attrExists(name)) return fallback;
  H5::Attribute a = obj.openAttribute(name);
  if (a.getDataType().getClass() != H5T_INTEGER) return fallback;
  std::int64_t v = 0;
  a.read(H5::PredType::NATIVE_INT64, &v);
  return v;
}

std::vector<hsize_t> dims_of(const H5::DataSet& ds) {
  const H5::DataSpace sp = ds.getSpace();
  std::vector<hsize_t> d(static_cast<std::size_t>(sp.getSimpleExtentNdims()));
  if (!d.empty()) sp.getSimpleExtentDims(d.data());
  return d;
}

std::vector<std::string> read_strings(const H5::DataSet& ds) {
  hsize_t n = 1;
  for (hsize_t d : dims_of(ds)) n *= d;
  std::vector<std::string> out(n);
  if (n == 0) return out;
  const H5::StrType t = vlen_str();
  std::vector<char*> buf(n, nullptr);
  const H5::DataSpace sp = ds.getSpace();
  ds.read(buf.data(), t, sp, sp);
  for (hsize_t i = 0; i < n; ++i) out[i] = buf[i] ? buf[i] : "";
  H5::DataSet::vlenReclaim(buf.data(), t, sp);
  const std::string stored = read_attr_str(ds, "checksum", "");
  if (!stored.empty()) {
    StringChecksum sum;
    for (const std::string& v : out) sum.add(v);
    if (sum.text() != stored)
      throw DamagedData(ds.getObjName() + ": the text does not match its checksum (" + stored + ")");
  }
  return out;
}

void write_strings(H5::DataSet& ds, const std::vector<std::string>& values, std::size_t count, hsize_t offset,
                   StringChecksum* checksum) {
  count = std::min(count, values.size());
  if (count == 0) return;
  if (checksum)
    for (std::size_t i = 0; i < count; ++i) checksum->add(values[i]);
  std::vector<const char*> ptr(count);
  for (std::size_t i = 0; i < count; ++i) ptr[i] = values[i].c_str();
  H5::DataSpace file_space = ds.getSpace();
  const hsize_t n = count;
  file_space.selectHyperslab(H5S_SELECT_SET, &n, &offset);
  H5::DataSpace mem_space(1, &n);
  ds.write(ptr.data(), vlen_str(), mem_space, file_space);
}

}  // namespace slung::io::h5

namespace slung::io::h5 {

namespace {

constexpr char kChecksumMagic[] = "SLUNG-CHECKSUM 1\n";

// CRC-32 of bytes [from, end) of fd; false on a read error.
bool crc_from(int fd, std::uint64_t from, std::uint32_t& crc, std::uint64_t& bytes) {
  uLong sum = crc32_z(0, Z_NULL, 0);
  std::vector<char> buf(1 << 20);
  off_t at = static_cast<off_t>(from);
  bytes = 0;
  for (;;) {
    const ssize_t n = ::pread(fd, buf.data(), buf.size(), at);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (n == 0) break;
    sum = crc32_z(sum, reinterpret_cast<const Bytef*>(buf.data()), static_cast<std::size_t>(n));
    at += n;
    bytes += static_cast<std::uint64_t>(n);
  }
  crc = static_cast<std::uint32_t>(sum);
  return true;
}

}  // namespace

void stamp_file_checksum(int fd, const std::string& path) {
  std::uint32_t crc = 0;
  std::uint64_t bytes = 0;
  if (!crc_from(fd, kUserBlock, crc, bytes))
    throw std::runtime_error("cannot write " + path + ": reading it back: " + std::strerror(errno));
  char block[kUserBlock] = {};
  std::snprintf(block, sizeof block, "%scrc32 %08x\nbytes %llu\n", kChecksumMagic, static_cast<unsigned>(crc),
                static_cast<unsigned long long>(bytes));
  if (::pwrite(fd, block, sizeof block, 0) != static_cast<ssize_t>(sizeof block))
    throw std::runtime_error("cannot write " + path + ": its checksum: " + std::strerror(errno));
}

std::string file_checksum_problem(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "";  // HDF5's open reports it
  char block[kUserBlock] = {};
  const ssize_t got = ::pread(fd, block, sizeof block, 0);
  std::string problem;
  const std::size_t magic = sizeof kChecksumMagic - 1;
  if (got == static_cast<ssize_t>(sizeof block) && std::memcmp(block, kChecksumMagic, magic) == 0) {
    unsigned want_crc = 0;
    unsigned long long want_bytes = 0;
    std::uint32_t crc = 0;
    std::uint64_t bytes = 0;
    block[sizeof block - 1] = '\0';
    if (std::sscanf(block + magic, "crc32 %x\nbytes %llu", &want_crc, &want_bytes) != 2)
      problem = "its checksum block is damaged";
    else if (!crc_from(fd, kUserBlock, crc, bytes))
      problem = std::string("cannot read it: ") + std::strerror(errno);
    else if (bytes != want_bytes)
      problem = "it has " + std::to_string(bytes) + " bytes after its header, not " + std::to_string(want_bytes) +
                " (truncated or appended to)";
    else if (crc != want_crc)
      problem = "its contents do not match the checksum written with it (damaged, or changed since slung wrote it)";
  }
  ::close(fd);
  return problem;
}

}  // namespace slung::io::h5
