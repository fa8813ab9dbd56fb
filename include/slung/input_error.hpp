#pragma once
/// \file input_error.hpp
/// The one exception type for bad input (spec, scenario, options, files).
#include <stdexcept>
#include <string>

namespace slung {

/// Bad input: `path` is the JSON path (dotted, e.g. `plant.load.mass`), the
/// message says what was expected. The CLI maps it to exit code 2.
class InputError : public std::runtime_error {
 public:
  InputError(std::string path, const std::string& message)
      : std::runtime_error(path.empty() ? message : "`" + path + "`: " + message),
        path_(std::move(path)) {}
  /// The message is used as is (it already names the path in its own words).
  struct Verbatim {};
  InputError(std::string path, const std::string& message, Verbatim)
      : std::runtime_error(message), path_(std::move(path)) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace slung
