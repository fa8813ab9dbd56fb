#pragma once
/// \file constants.hpp
/// Physical constants shared by the plant and the controllers.

namespace slung {

constexpr double kGravity = 9.81;  ///< g (m/s²), MODEL.md preamble

}  // namespace slung
