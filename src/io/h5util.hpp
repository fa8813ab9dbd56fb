#pragma once
// Small helpers over the HDF5 C++ API shared by the writer and the reader
// (private to slung_io).
#include <H5Cpp.h>
#include <hdf5_hl.h>


#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace slung::io::h5 {

/// Variable-length UTF-8 string type.
inline H5::StrType vlen_str() {
  H5::StrType t(H5::PredType::C_S1, H5T_VARIABLE);
  t.setCset(H5T_CSET_UTF8);
  return t;
}

/// The /status enum: names of RunStatus over int8.
H5::EnumType status_enum();

/// A group with no object time tracking (equal inputs, equal bytes).
H5::Group make_group(const H5::Group& parent, const std::string& name);

/// Dataset creation properties: no time tracking; chunked (rows of at most
/// `chunk_rows`, whole inner dimensions), shuffle + deflate 4 + Fletcher-32
/// when non-empty or `extendible` (then the chunk is `chunk_rows` rows).
/// Variable-length strings get no Fletcher-32 (HDF5 refuses it for them;
/// their text has a `checksum` attribute instead, see write_strings).
H5::DSetCreatPropList dataset_props(const std::vector<hsize_t>& dims, hsize_t chunk_rows = 1024,
                                    bool extendible = false, bool variable_length = false);

/// File access properties of every file slung writes: the HDF5 1.10 format
/// (checksummed object headers and chunk indexes; attributes over 64 KiB,
/// such as a run scale attached to thousands of columns), a strong close
/// (H5Fclose closes what is open and reports a failed flush) and no raw-data
/// chunk cache.
H5::FileAccPropList file_access_props();

/// Replaces HDF5's printing of errors by recording the cause of the first
/// failure since reset_error_cause() (the C++ API's exceptions keep only the
/// outermost function's name, and cleanup calls clear the error stack).
void capture_errors();
void reset_error_cause();
/// That cause in words: the system's message when a read or write failed
/// ("No space left on device"), else the innermost HDF5 description.
std::string error_cause();

/// CRC-32 over strings in order (each with its terminating NUL), for the
/// `checksum` attribute of a vlen string dataset (the global heap that holds
/// the text has no checksum of its own).
class StringChecksum {
 public:
  StringChecksum() = default;
  explicit StringChecksum(std::uint32_t so_far) : crc_(so_far) {}  ///< continues a running value
  void add(const std::string& s);
  std::uint32_t value() const { return crc_; }
  std::string text() const;  ///< "crc32:xxxxxxxx"
 private:
  std::uint32_t crc_ = 0;  // zlib crc32 (the CRC-32 of zip and PNG)
};

void attr_str(const H5::H5Object& obj, const std::string& name, const std::string& value);
void attr_i64(const H5::H5Object& obj, const std::string& name, std::int64_t value);
void attr_u64(const H5::H5Object& obj, const std::string& name, std::uint64_t value);

bool has_attr(const H5::H5Object& obj, const std::string& name);
std::string read_attr_str(const H5::H5Object& obj, const std::string& name, const std::string& fallback = "");
std::int64_t read_attr_i64(const H5::H5Object& obj, const std::string& name, std::int64_t fallback = 0);

/// Every file slung writes starts with a user block of kUserBlock bytes,
/// which HDF5 skips: it holds a CRC-32 of everything after it, written once
/// the file is closed. So any flipped bit, in data or in HDF5's own
/// structures, is found before HDF5 parses the file (HDF5 can crash on
/// damaged metadata).
inline constexpr hsize_t kUserBlock = 512;
/// Writes the checksum into the user block of a closed file.
void stamp_file_checksum(int fd, const std::string& path);
/// Verifies it: "" when the file matches its checksum or has none (files of
/// format_version 1), else why not.
std::string file_checksum_problem(const std::string& path);

/// Stored data that fails its checksum.
struct DamagedData : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Reads a 1-D or N-D vlen string dataset, verifying its `checksum`
/// attribute when it has one (throws DamagedData).
std::vector<std::string> read_strings(const H5::DataSet& ds);
/// Writes the first `count` of `values` into a (rows) dataset at rows
/// [offset, offset+count), adding them to `checksum` when given.
void write_strings(H5::DataSet& ds, const std::vector<std::string>& values, std::size_t count, hsize_t offset,
                   StringChecksum* checksum = nullptr);
/// Grows dimension 0 of an extendible dataset to `rows`.
void extend_rows(H5::DataSet& ds, hsize_t rows);

std::vector<hsize_t> dims_of(const H5::DataSet& ds);
/// The names of a group's links in name order, in one pass (H5Literate):
/// access by index sorts the whole link table at every call, O(n² log n)
/// for the 10,000 /params columns of a scenario with 5,000 obstacles.
std::vector<std::string> child_names(const H5::Group& g);

}  // namespace slung::io::h5
