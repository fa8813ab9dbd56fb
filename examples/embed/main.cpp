// embed SCENARIO.json: one closed-loop run through the library; prints its
// status and two metrics in the layout of `slung sim`.
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>

#include <cstdio>
#include <exception>
#include <string>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: embed SCENARIO.json\n");
    return 2;
  }
  try {
    const slung::Scenario scenario = slung::load_scenario_file(argv[1]);
    const slung::RunResult result = slung::simulate(scenario);
    std::printf("status: %s\n", slung::to_string(result.status));
    const auto& columns = slung::metric_columns(scenario.n_uav);
    for (std::size_t k = 0; k < columns.size(); ++k)
      if (columns[k].name == "tracking_settled_max" || columns[k].name == "tension_max")
        std::printf("  %-24s %12.6g %s\n", columns[k].name.c_str(), result.metrics[k], columns[k].unit.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "embed: %s\n", e.what());
    return 1;
  }
  return 0;
}
