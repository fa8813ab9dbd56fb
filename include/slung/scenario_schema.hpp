#pragma once
/// \file scenario_schema.hpp
/// The scenario parameter registry: one table (src/scenario/registry.cpp)
/// that names every scenario key with its JSON type, default, unit, range and
/// description. The parser, the JSON writer, the JSON Schema and the sweep's
/// path lookup all walk this table (every key documented
/// with its unit; unknown keys name the nearest known one).
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace slung {

/// JSON type of a key. Lists whose length is `n_uav` say so in ParamInfo::length.
enum class ParamType {
  object,          ///< a group of keys, e.g. `plant.load`
  number,          ///< finite double
  integer,         ///< whole number (25 and 25.0 both accepted)
  boolean,
  enumeration,     ///< one string of ParamInfo::choices
  vec2,            ///< [x, y]
  vec3,            ///< [x, y, z]
  number_list,     ///< [a, b, ...]; a scalar broadcasts when ParamInfo::broadcast
  vec3_list,       ///< [[x, y, z], ...]
  matrix,          ///< list of rows, length × length
  auto_or_number,  ///< "auto" or a number
  null_or_number,  ///< null or a number
  object_list,     ///< list of objects, element keys under `<path>.*`
};

/// One key. `path` is dotted; `*` stands for an array index
/// (`obstacles.*.center`). Ranges apply to every number in the value
/// (each element of a vector, list or matrix).
struct ParamInfo {
  static constexpr int kNUav = -1;  ///< `length` value: the list has n_uav entries

  std::string path;
  ParamType type = ParamType::number;
  nlohmann::json default_value;     ///< user-level default (null = derived from n_uav)
  std::string unit;                 ///< SI unit text, "" when dimensionless
  std::string description;
  std::optional<double> min, max;   ///< range; open ends when *_exclusive
  bool min_exclusive = false, max_exclusive = false;
  std::vector<std::string> choices; ///< enumeration values, in enum order
  int length = 0;                   ///< list length: 0 any, kNUav, or fixed (vec2/vec3)
  bool broadcast = false;           ///< number_list: a scalar means "all entries"
  bool nullable = false;            ///< null accepted (meaning: the derived default)
  bool element = false;             ///< synthesized entry for an element (`x.*`)

  bool in_range(double v) const;
  std::string range_text() const;   ///< e.g. "> 0", "in (0, 1)", "" when unbounded
  /// e.g. "a number", "[x, y, z] (3 numbers)"; n_uav > 0 puts the number in
  /// for lists of n_uav entries.
  std::string type_text(int n_uav = 0) const;
};

/// Every key of a scenario, groups included, parents before children, in the
/// order of scenario.hpp. Element entries (`x.*`) are not listed here.
const std::vector<ParamInfo>& scenario_parameters();

/// Look a dotted path up. Array indices are numbers: `obstacles.0.center`,
/// `plant.load.cable_length.1`, `formation.offsets.1`, `formation.offsets.1.2`,
/// `reference.goal.2` (an element: a synthesized entry with element = true,
/// path `reference.goal.*`). nullptr when the path names no key (or a vec3
/// index ≥ 3). List lengths that depend on n_uav are not checked here.
const ParamInfo* find_parameter(std::string_view dotted);

/// JSON Schema (draft 2020-12) of a scenario: every key with "description"
/// (unit included) and "default", objects with additionalProperties false.
nlohmann::json scenario_json_schema();

/// The candidate nearest to `unknown` in Levenshtein distance (case-insensitive,
/// ties to the case-sensitive distance, then the first); "" if no candidates.
std::string nearest_key(std::string_view unknown, const std::vector<std::string>& candidates);

}  // namespace slung
