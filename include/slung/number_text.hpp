#pragma once
/// \file number_text.hpp
/// Numbers in messages and summaries, one way everywhere: `format_number`
/// with a given count of significant digits (printf's %g: 6 by default,
/// 4 in a run's status messages), and `format_exact`, the shortest text that
/// reads back as the same double (input errors quote the value given).
#include <string>

namespace slung {

std::string format_number(double v, int significant = 6);
/// At least as many digits as the integer part has (500, not 5e+02).
std::string format_exact(double v);

}  // namespace slung
