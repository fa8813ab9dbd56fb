#pragma once
// Numbers in the run's status messages (run.cpp, extrema.cpp): four significant digits.
#include <sstream>
#include <string>

namespace slung {

inline std::string short_number(double v) {
  std::ostringstream o;
  o.precision(4);
  o << v;
  return o.str();
}

}  // namespace slung
