#pragma once
/// \file spec_keys.hpp
/// The sweep spec's key table (src/sweep/spec_schema.cpp): every object of a
/// spec whose keys are checked, with its keys and each key's JSON Schema.
/// The parser's unknown-key check (spec.cpp) and sweep_spec_json_schema()
/// both read it, as the scenario registry serves the scenario parser and its
/// schema (scenario_schema.hpp), so a key cannot be accepted without being
/// in the schema (docs/DECISIONS.md "Sweep spec").
#include <nlohmann/json.hpp>

#include <functional>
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
  /// "" (the spec), "output.trajectories", "expect.*", "random.vary.*.normal".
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

/// The key table while it is built, children before parents (a parent's key
/// takes its child's object_schema()).
class SpecTable {
 public:
  void add(std::string path, nlohmann::json schema, std::vector<SpecKey> keys);
  /// std::logic_error when the table has no such block or key.
  const SpecBlock& block(std::string_view path) const;
  const SpecKey& key(std::string_view path, std::string_view name) const;
  /// The schema of a scenario path (a `$ref` to the spec schema's definition).
  static nlohmann::json path_ref();
  std::vector<SpecBlock> blocks;
};

/// Adds the objects of a block another layer owns (sweep::register_spec_block)
/// to the table, the block itself at path `key`, a top-level key of the spec
/// (the schema's `$defs.<key>`). Call before any spec is read.
void register_spec_table(const std::string& key, std::function<void(SpecTable&)> add_blocks);

/// Every checked object of a spec, children before parents.
const std::vector<SpecBlock>& sweep_spec_blocks();

/// The block at `path`; std::logic_error when the table has none.
const SpecBlock& sweep_spec_block(std::string_view path);

}  // namespace slung::sweep
