// slung validate / expand / schema: look at a sweep spec without running it.
#include "cli.hpp"
#include <slung/sweep/spec.hpp>
#include <slung/subset/subset.hpp>
#include <slung/tune/spec.hpp>
#include <slung/boundary/boundary.hpp>

#include <algorithm>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace slung::cli {
namespace {

struct SpecArgs {
  std::string spec;
  bool force = false;
  std::size_t head = 0;  // 0 = all
  bool head_set = false;
  std::string format = "table";
  bool with_scenario = false;
  std::string out;
};

std::string cell(const nlohmann::json& v, bool exact) {
  if (v.is_string()) return v.get<std::string>();
  if (exact || v.is_number_integer() || v.is_number_unsigned()) {
    if (!v.is_array()) return v.dump();
  }
  if (v.is_number_float()) {
    std::ostringstream os;
    os << std::setprecision(6) << v.get<double>();
    return os.str();
  }
  if (v.is_array()) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + cell(v[i], exact);
    return s + "]";
  }
  return v.dump();
}

std::string trajectories_text(const sweep::TrajectorySelection& t) {
  std::string s;
  switch (t.kind) {
    case sweep::TrajectorySelection::Kind::none: s = "none"; break;
    case sweep::TrajectorySelection::Kind::failed: s = "failed runs"; break;
    case sweep::TrajectorySelection::Kind::all: s = "all runs"; break;
    case sweep::TrajectorySelection::Kind::first: s = "first " + std::to_string(t.first) + " runs"; break;
    case sweep::TrajectorySelection::Kind::list: s = std::to_string(t.list.size()) + " listed runs"; break;
  }
  if (t.kind != sweep::TrajectorySelection::Kind::none && t.every > 1) s += ", every " + std::to_string(t.every) + "th sample";
  return s;
}

int do_validate(const SpecArgs& a) {
  const sweep::SweepPlan plan = sweep::SweepPlan::from_file(a.spec);
  plan.validate_all(a.force);
  std::cout << a.spec << ": valid\n"
            << "  name:        " << plan.name() << '\n';
  if (!plan.description().empty()) std::cout << "  description: " << plan.description() << '\n';
  std::cout << "  runs:        " << plan.size() << " = grid " << plan.grid_size() << " x zip " << plan.zip_size()
            << " x design " << plan.design_rows() << " x replicates " << plan.replicates() << '\n';
  if (!plan.design_method().empty())
    std::cout << "  design:      " << plan.design_method() << ", " << plan.design_dims() << " dimension"
              << (plan.design_dims() == 1 ? "" : "s") << '\n';
  std::cout << "  seed:        " << plan.seed() << '\n';
  const auto paths = plan.varied_paths();
  std::cout << "  varied:      ";
  if (paths.empty()) std::cout << "(none)";
  for (std::size_t i = 0; i < paths.size(); ++i) std::cout << (i ? ", " : "") << paths[i];
  std::cout << '\n'
            << "  output:      " << plan.output().file << " (trajectories: " << trajectories_text(plan.output().trajectories)
            << ")\n"
            << "  spec hash:   " << plan.hash() << '\n';
  for (const sweep::Expectation& x : plan.expectations())
    std::cout << "  expect:      " << x.name << ": must be " << x.bound.text() << '\n';
  if (subset::subset_spec(plan)) std::cout << "  subset:      " << subset::describe(plan) << '\n';
  if (const tune::TuneSpec* t = tune::tune_spec(plan)) {  // slung tune: what it searches, and how much it may cost
    std::cout << "  tune:        " << (t->objective.maximize ? "maximize " : "minimize ") << t->objective.name << " by "
              << t->algorithm << ", at most " << t->settings.max_evaluations << " evaluations x " << plan.size()
              << " inner runs";
    if (t->out_of_sample_samples) std::cout << " (+ " << t->out_of_sample_samples << " design rows out of sample)";
    std::cout << '\n';
    for (const tune::TuneVariable& v : t->vary)
      std::cout << "    vary       " << v.path << " in [" << v.lower << ", " << v.upper << "]"
                << (v.log_scale ? " log" : "") << (v.integer ? " integer" : "") << ", from " << v.start << '\n';
    for (const sweep::Expectation& c : t->constraints)
      std::cout << "    subject to " << c.name << " " << c.bound.text() << '\n';
  }
  if (const boundary::BoundarySpec* b = boundary::boundary_spec(plan))  // slung run: a search, at most this many runs
    std::cout << "  boundary:    " << b->axis.path << " in [" << b->lo << ", " << b->hi << "] to " << b->tolerance
              << " at each of the " << plan.size() << " runs above (the points): a scan of " << b->scan
              << " values, then up to " << b->bisection_steps() << " bisection steps per change; at most "
              << boundary::max_runs(plan) << " runs\n"
              << "    fails      " << b->fails.text() << '\n';
  return 0;
}

std::string csv_escape(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

int do_expand(const SpecArgs& a) {
  const sweep::SweepPlan plan = sweep::SweepPlan::from_file(a.spec);
  if (const boundary::BoundarySpec* b = boundary::boundary_spec(plan))
    std::cerr << "slung: a boundary search along " << b->axis.path << ": these " << plan.size()
              << " rows are its points, each searched along the axis; at most " << boundary::max_runs(plan)
              << " runs in all\n";
  if (subset::subset_spec(plan))  // on stderr: the listing itself stays what it is for every spec
    std::cerr << "slung: " << a.spec << " is a " << subset::describe(plan)
              << "; below: the design's rows (level 0 draws its own)\n";
  const std::size_t n = a.head_set ? std::min(a.head, plan.size()) : plan.size();
  if (a.format == "json") {
    std::cout << "[";
    for (std::size_t i = 0; i < n; ++i) {
      const sweep::PlannedRun r = plan.run(i);
      nlohmann::json row = nlohmann::json::object();
      row["run"] = r.index;
      row["seed"] = r.seed;
      row["varied"] = r.varied_object();
      if (a.with_scenario) row["scenario"] = r.scenario;
      std::cout << (i ? ",\n " : "\n ") << row.dump();
    }
    std::cout << (n ? "\n]\n" : "]\n");
    return 0;
  }
  // Header from run 0's varied list (fixed order for every run).
  std::vector<std::string> header = {"run", "seed"};
  if (plan.size() > 0)
    for (const auto& [p, v] : plan.run(0).varied) header.push_back(p);
  std::vector<std::vector<std::string>> rows;
  for (std::size_t i = 0; i < n; ++i) {
    const sweep::PlannedRun r = plan.run(i);
    std::vector<std::string> row = {std::to_string(r.index), std::to_string(r.seed)};
    for (const auto& [p, v] : r.varied) row.push_back(cell(v, a.format == "csv"));
    rows.push_back(std::move(row));
  }
  if (a.format == "csv") {
    for (std::size_t k = 0; k < header.size(); ++k) std::cout << (k ? "," : "") << csv_escape(header[k]);
    std::cout << '\n';
    for (const auto& row : rows) {
      for (std::size_t k = 0; k < row.size(); ++k) std::cout << (k ? "," : "") << csv_escape(row[k]);
      std::cout << '\n';
    }
    return 0;
  }
  std::vector<std::size_t> width(header.size());
  for (std::size_t k = 0; k < header.size(); ++k) width[k] = header[k].size();
  for (const auto& row : rows)
    for (std::size_t k = 0; k < row.size() && k < width.size(); ++k) width[k] = std::max(width[k], row[k].size());
  auto print = [&](const std::vector<std::string>& row) {
    for (std::size_t k = 0; k < row.size(); ++k) {
      if (k) std::cout << "  ";
      if (k + 1 == row.size()) std::cout << row[k];
      else std::cout << std::left << std::setw(static_cast<int>(width[k])) << row[k];
    }
    std::cout << '\n';
  };
  print(header);
  for (const auto& row : rows) print(row);
  if (n < plan.size()) std::cout << "... (" << plan.size() - n << " more of " << plan.size() << " runs)\n";
  return 0;
}

int do_schema(const SpecArgs& a) {
  const std::string text = sweep::sweep_spec_json_schema().dump(2) + "\n";
  if (a.out.empty() || a.out == "-") {
    std::cout << text;
    return 0;
  }
  std::ofstream f(a.out, std::ios::binary);
  if (!f) throw InputError("", a.out + ": cannot write the schema file", InputError::Verbatim{});
  f << text;
  f.close();
  if (!f) throw std::runtime_error(a.out + ": write failed");
  std::cerr << "wrote " << a.out << '\n';
  return 0;
}

}  // namespace

void register_spec(CLI::App& app, Action& action) {
  auto args = std::make_shared<SpecArgs>();

  auto* validate = app.add_subcommand(
      "validate",
      "Check a sweep spec without running it: parses it, expands every run and validates each run's "
      "scenario. Prints the run count, the varied paths and the output file. Exit 0 if valid, 2 if not.");
  validate->add_option("spec", args->spec, "sweep spec (JSON)")->required();
  validate->add_flag("--force", args->force, "accept a sweep of more than 1,000,000 runs");
  validate->callback([args, &action] { action = [args] { return do_validate(*args); }; });

  auto* expand = app.add_subcommand(
      "expand", "List the runs a sweep spec makes: run index, stream seed and every varied value, in run order.");
  expand->add_option("spec", args->spec, "sweep spec (JSON)")->required();
  expand->add_option("--head", args->head, "show only the first K runs")
      ->each([args](const std::string&) { args->head_set = true; });
  expand->add_option("--format", args->format, "table (default), csv, or json")
      ->check(CLI::IsMember({"table", "csv", "json"}));
  expand->add_flag("--scenario", args->with_scenario, "json format: include each run's scenario overrides");
  expand->callback([args, &action] { action = [args] { return do_expand(*args); }; });

  auto* schema = app.add_subcommand(
      "schema",
      "Write the JSON Schema (draft 2020-12) of sweep specs, scenarios included, with units and descriptions "
      "(sweeps/schema.json is its output). Point an editor's \"$schema\" at it to complete keys.");
  schema->add_option("-o,--output", args->out, "output file (default: standard output)");
  schema->callback([args, &action] { action = [args] { return do_schema(*args); }; });
}

}  // namespace slung::cli
