#pragma once
/// \file spec_keys.hpp
/// The sweep spec's key table (src/sweep/spec_schema.cpp): every object of a
/// spec whose keys are checked, with its keys and each key's JSON Schema.
/// The parser's unknown-key check (spec.cpp) and sweep_spec_json_schema()
/// both read it, as the scenario registry serves the scenario parser and its
/// schema (scenario_schema.hpp), so a key cannot be accepted without being
/// in the schema (docs/DECISIONS.md "Sweep spec").
#include <nlohmann/json.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace slung::sweep {

/// One key of a spec object and its schema (its entry under "properties").
struct SpecKey {
  std::string name;
  nlohmann::json schema;
};

/// One object of a spec whose keys the parser checks.
struct SpecBlock {
  /// Spec path of the object; `*` is any list index or map key:
  /// "" (the spec), "output.trajectories", "expect.*", "tune.vary.*".
  std::string path;
  /// The object's schema less "type", "properties" and "additionalProperties".
  nlohmann::json schema;
  /// In the parser's order: "did you mean" ties go to the first.
  std::vector<SpecKey> keys;

  std::vector<std::string> names() const;
  /// `schema` with "type": "object", "properties" from `keys` and
  /// "additionalProperties": false (the parser rejects every other key).
  nlohmann::json object_schema() const;
};

/// Every checked object of a spec, children before parents.
const std::vector<SpecBlock>& sweep_spec_blocks();

/// The block at `path`; std::logic_error when the table has none.
const SpecBlock& sweep_spec_block(std::string_view path);

}  // namespace slung::sweep
