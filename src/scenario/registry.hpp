#pragma once
// Internal to slung_scenario: the registry table with its bindings to the
// Scenario struct, shared by registry.cpp (table, lookup, schema) and
// scenario_json.cpp (parse, validate, write).
#include <slung/number_text.hpp>
#include <slung/scenario.hpp>
#include <slung/scenario_schema.hpp>

#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace slung::detail {

struct Entry;

/// Which struct a binding reads: the Scenario, or one Obstacle (`obstacles.*.x`).
enum class Root { none, scenario, obstacle };

/// Type-erased access to one struct member: get gives the member as resolved
/// JSON; set stores an already validated JSON value (n = n_uav, for
/// broadcasting a scalar; "auto" becomes NaN and is resolved later).
struct Binding {
  Root root = Root::none;
  std::function<nlohmann::json(const void*, const Entry&)> get;
  std::function<void(void*, const nlohmann::json&, const Entry&, int)> set;
};

struct Entry {
  ParamInfo info;
  Binding bind;
  double scale = 1.0;  ///< member = JSON value · scale (degrees → radians)
  std::string name;    ///< last path component
  std::vector<const Entry*> children;  ///< registry tree (`*` for list elements)
  const Entry* child(std::string_view key) const;
  std::vector<std::string> child_names() const;
};

/// The registry, parents before children; entry 0 is the root object (path "").
const std::vector<Entry>& entries();
const Entry& root();

/// Shortest decimal degrees that map back to `rad` exactly (so that
/// radians → JSON degrees → radians is the identity).
double rad_to_deg_exact(double rad);
double deg_to_rad(double deg);

/// Edit distance (insertions, deletions, substitutions).
std::size_t levenshtein(std::string_view a, std::string_view b);
std::string lower(std::string_view s);

/// Shortest round-trip text of a number (`1`, `0.5`, `1e-06`).

}  // namespace slung::detail
