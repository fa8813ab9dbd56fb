// libFuzzer target over the spec and scenario readers, from text as
// `slung validate` and `slung sim` read them. Bad input must end in an
// InputError; any other exception, a crash, a leak, a hang or memory past
// the limit is a finding (tests/fuzz/README.md).
#include <slung/json_input.hpp>
#include <slung/scenario.hpp>
#include <slung/sweep/spec.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>

namespace {

void spec(const nlohmann::json& j) {
  // base_file resolves against the shipped sweeps (scenarios/paper.json).
  const slung::sweep::SweepPlan plan = slung::sweep::SweepPlan::from_json(j, "fuzz.json", SLUNG_SWEEPS_DIR);
  (void)plan.canonical_text();
  // The first runs and the last, not all: a valid spec may have 10^12.
  const std::size_t n = plan.size();
  for (std::size_t i = 0; i < std::min<std::size_t>(n, 3); ++i) (void)plan.scenario(i);
  if (n > 3) (void)plan.scenario(n - 1);
}

void scenario(const nlohmann::json& j) {
  const slung::Scenario s = slung::scenario_from_json(j);
  (void)slung::scenario_to_json(s).dump();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > slung::kMaxJsonFileBytes) return -1;  // the file reader refuses these
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlohmann::json j;
  try {
    j = slung::parse_json_text(text, "fuzz.json");
  } catch (const slung::InputError&) {
    return 0;
  }
  try {
    spec(j);
  } catch (const slung::InputError&) {
  }
  try {
    scenario(j);
  } catch (const slung::InputError&) {
  }
  return 0;
}
