#pragma once
/// \file input_error.hpp
/// The one exception type for bad input (spec, scenario, options, files).
#include <cstddef>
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
  /// Bad input in a file: "SOURCE: `PATH`: MESSAGE" ("SOURCE: MESSAGE"
  /// without a path); with `max_path`, the path as the message shows it is
  /// shortened to that many characters (json_input.hpp shorten: a spec's
  /// keys are the user's, of any length). The one way a reader of a file
  /// (spec, scenario, results) words it.
  static InputError in(const std::string& source, std::string path, const std::string& message,
                       std::size_t max_path = 0);
  const std::string& path() const { return path_; }
  const std::string& source() const { return source_; }  ///< "" unless made by in()

 private:
  std::string path_, source_;
};

}  // namespace slung
