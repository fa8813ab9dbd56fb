// _slung: the compiled half of the Python package slung (python/slung/__init__.py).
// Bad input raises ValueError with the CLI's message; the GIL is released
// while runs integrate.
#include <slung/json_input.hpp>
#include <slung/scenario.hpp>
#include <slung/sim/run.hpp>
#include <slung/sweep/runner.hpp>
#include <slung/sweep/spec.hpp>
#include <slung/tune/spec.hpp>
#include <slung/boundary/boundary.hpp>
#include <slung/subset/subset.hpp>

#include <sstream>
#include <slung/version.hpp>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <limits>
#include <string>

namespace py = pybind11;

namespace {

py::dict columns_dict(const std::vector<slung::ColumnInfo>& columns, const std::vector<double>& values) {
  py::dict d;
  for (std::size_t k = 0; k < columns.size() && k < values.size(); ++k) d[columns[k].name.c_str()] = values[k];
  return d;
}

py::array_t<double> series_array(std::size_t samples, const std::vector<std::size_t>& inner,
                                 const std::vector<double>& data) {
  std::vector<py::ssize_t> shape{static_cast<py::ssize_t>(samples)};
  shape.insert(shape.end(), inner.begin(), inner.end());
  py::array_t<double> a(shape);
  std::copy(data.begin(), data.end(), a.mutable_data());
  return a;
}

// The fields of the Python Result (status, message, t_fail, metrics, uub, trajectory).
py::dict result_dict(const slung::RunResult& r, int n_uav, bool keep_trajectory) {
  py::dict d;
  d["status"] = slung::to_string(r.status);
  d["message"] = r.message;
  d["t_fail"] = r.t_fail < 0 ? py::cast(std::numeric_limits<double>::quiet_NaN()) : py::cast(r.t_fail);
  d["metrics"] = columns_dict(slung::metric_columns(n_uav), r.metrics);
  d["uub"] = columns_dict(slung::uub_columns(), r.uub);
  py::dict trajectory;
  if (keep_trajectory && !r.trajectory.empty()) {
    const slung::Trajectory& tr = r.trajectory;
    trajectory["t"] = series_array(tr.t.size(), {}, tr.t);
    for (const slung::Series& s : tr.series) trajectory[s.name.c_str()] = series_array(tr.t.size(), s.inner_shape, s.data);
  }
  d["trajectory"] = trajectory;
  return d;
}

py::dict run_scenario(const slung::Scenario& scenario, bool keep_trajectory, int every) {
  if (every < 1) throw slung::InputError("every", "must be >= 1");
  slung::RunResult r;
  {
    py::gil_scoped_release release;
    r = slung::simulate(scenario, slung::RunOptions{keep_trajectory, every, {}});
  }
  return result_dict(r, scenario.n_uav, keep_trajectory);
}

// As `slung sim` runs a file: errors from building the run name the file.
py::dict simulate_file(const std::string& path, bool keep_trajectory, int every) {
  const slung::Scenario scenario = slung::load_scenario_file(path);
  try {
    return run_scenario(scenario, keep_trajectory, every);
  } catch (const slung::InputError& e) {
    throw slung::InputError(e.path(), path + ": " + e.what(), slung::InputError::Verbatim{});
  }
}

py::dict simulate_json(const std::string& text, bool keep_trajectory, int every) {
  return run_scenario(slung::scenario_from_json(slung::parse_json_text(text, "the scenario")), keep_trajectory, every);
}

// slung.scenario: the resolved scenario (JSON text) of a scenario file (`is_path`) or JSON text with
// `overrides` {dotted path: value} set, resolved as `slung run` resolves the one run of the spec
// {"base_file" or "base": it, "grid": {path: [value], ...}}: the same defaults, the same derived
// values and the same errors (an override's are named `overrides.<path>`, not `grid.<path>`).
std::string resolve_scenario(const std::string& source, bool is_path, const std::string& overrides_text,
                             const std::string& base_dir) {
  nlohmann::json spec = {{"name", "scenario"}};
  // The scenario alone first: its errors as `slung sim` (a file) or simulate() (a dict) says them.
  if (is_path) {
    (void)slung::load_scenario_file(source);
    spec["base_file"] = source;
  } else {
    spec["base"] = slung::parse_json_text(source, "the scenario");
    (void)slung::scenario_from_json(spec["base"]);
  }
  const nlohmann::json overrides = slung::parse_json_text(overrides_text, "overrides");
  if (!overrides.is_object()) throw slung::InputError("overrides", "must be a dict {\"dotted.path\": value}");
  if (!overrides.empty()) {
    nlohmann::json grid = nlohmann::json::object();
    for (const auto& [path, value] : overrides.items()) grid[path] = nlohmann::json::array({value});
    spec["grid"] = grid;
  }
  const std::string name = is_path ? source : "the scenario";
  nlohmann::json user;
  try {  // unknown keys and wrong types, of the base and of the overrides
    user = slung::sweep::SweepPlan::from_json(spec, name, base_dir).run(0).scenario;
  } catch (const slung::InputError& e) {
    std::string what = e.what(), path = e.path();
    for (const auto& [p, v] : overrides.items()) {  // a grid's one value is `grid.<path>.0`
      const std::string from = "`grid." + p + ".0`", to = "`overrides." + p + "`";
      for (std::size_t at = 0; (at = what.find(from, at)) != std::string::npos; at += to.size()) what.replace(at, from.size(), to);
    }
    for (std::size_t at = 0; (at = what.find("`grid.", at)) != std::string::npos; at += 11) what.replace(at, 6, "`overrides.");
    if (path.rfind("grid.", 0) == 0) path.replace(0, 5, "overrides.");
    throw slung::InputError(path, what, slung::InputError::Verbatim{});
  }
  try {  // out-of-range values and what resolution refuses, as `slung sim` says them
    return slung::scenario_to_json(slung::scenario_from_json(user)).dump();
  } catch (const slung::InputError& e) {
    throw slung::InputError(e.path(), name + ": " + e.what(), slung::InputError::Verbatim{});
  }
}

// As `slung run` runs a spec, without progress output; returns the file written.
std::string run_plan(const slung::sweep::SweepPlan& plan, const std::string& output, int threads, bool overwrite,
                     bool resume) {
  plan.validate_all(false);
  const slung::sweep::SweepSource source = slung::sweep::source_from_plan(plan);
  slung::sweep::RunnerOptions options;
  options.output = slung::sweep::output_file(output.empty() ? plan.output().file : output, plan.name() + ".h5");
  options.threads = threads;
  options.overwrite = overwrite;
  options.resume = resume;
  options.progress = slung::sweep::ProgressMode::none;
  bool interrupted = false;
  if (slung::boundary::boundary_spec(plan)) {  // the search, as `slung run` runs it
    std::ostringstream quiet;
    options.log = &quiet;
    py::gil_scoped_release release;
    interrupted = slung::boundary::run_boundary(plan, options).interrupted;
  } else if (slung::subset::subset_spec(plan)) {  // the simulation, as `slung run` runs it
    std::ostringstream quiet;
    options.log = &quiet;
    py::gil_scoped_release release;
    interrupted = slung::subset::run_subset(plan, options).interrupted;
  } else {
    py::gil_scoped_release release;
    interrupted = slung::sweep::run_sweep(source, options).interrupted;
  }
  if (interrupted) {
    PyErr_SetString(PyExc_KeyboardInterrupt, ("interrupted; the finished runs are kept: run again with resume=True to "
                                              "finish " + options.output).c_str());
    throw py::error_already_set();
  }
  return options.output;
}

}  // namespace

PYBIND11_MODULE(_slung, m) {
  m.doc() = "slung's library: one closed-loop run, and sweeps into HDF5 files (use the package slung)";
  // The tune layer registers its spec block when its object is linked in: a spec with a `tune`
  // block then runs its design, as `slung run` does, instead of being refused as an unknown key.
  static void* volatile tune_layer = reinterpret_cast<void*>(&slung::tune::tune_spec);
  (void)tune_layer;
  m.attr("__version__") = slung::kVersion;
  m.attr("git_sha") = slung::kGitSha;
  py::register_exception<slung::InputError>(m, "InputError", PyExc_ValueError);

  m.def("simulate_file", &simulate_file, py::arg("path"), py::arg("trajectory"), py::arg("every"));
  m.def("simulate_json", &simulate_json, py::arg("text"), py::arg("trajectory"), py::arg("every"));
  m.def("resolve_scenario", &resolve_scenario, py::arg("source"), py::arg("is_path"), py::arg("overrides"),
        py::arg("base_dir"));
  m.def(
      "run_file",
      [](const std::string& path, const std::string& output, int threads, bool overwrite, bool resume) {
        return run_plan(slung::sweep::SweepPlan::from_file(path), output, threads, overwrite, resume);
      },
      py::arg("path"), py::arg("output"), py::arg("threads"), py::arg("overwrite"), py::arg("resume"));
  m.def(
      "run_json",
      [](const std::string& text, const std::string& base_dir, const std::string& output, int threads, bool overwrite,
         bool resume) {
        const auto spec = slung::parse_json_text(text, "<spec>");
        return run_plan(slung::sweep::SweepPlan::from_json(spec, "<spec>", base_dir), output, threads, overwrite, resume);
      },
      py::arg("text"), py::arg("base_dir"), py::arg("output"), py::arg("threads"), py::arg("overwrite"),
      py::arg("resume"));
}
