#pragma once
/// \file cli.hpp
/// Subcommand registration. Each command lives in its own src/cli/cmd_*.cpp
/// and registers itself on the CLI11 app; main() maps errors to exit codes:
/// InputError (bad input, before anything runs) → 2, other failures → 1;
/// an expectation or tolerance not met is 3 (`run`, `check`, `compare`).
#include <slung/sweep/spec.hpp>

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace slung::cli {

/// A registered subcommand sets `action`; main() runs it after parsing.
/// The action returns the process exit code.
using Action = std::function<int()>;

void register_sim(CLI::App& app, Action& action);       ///< slung sim (cmd_sim.cpp)
void register_results(CLI::App& app, Action& action);   ///< run, replay, info, merge (cmd_results.cpp)
void register_spec(CLI::App& app, Action& action);      ///< validate, expand, schema (cmd_spec.cpp)
void register_report(CLI::App& app, Action& action);    ///< report (cmd_report.cpp)
void register_gate(CLI::App& app, Action& action);      ///< check, compare (cmd_gate.cpp)
void register_tune(CLI::App& app, Action& action);      ///< tune (cmd_tune.cpp)

/// Throws InputError when this process is one of several tasks of mpirun or
/// srun (their environment says so), saying `why` that cannot work.
void refuse_parallel_launch(const std::string& why);

/// The first of $SLUNG_PYTHON, python3 on PATH, /usr/bin/python3 that has
/// all of `modules` (e.g. {"numpy", "h5py"}), or "" (cmd_report.cpp).
std::string find_python(const std::vector<std::string>& modules);

/// Evaluates `expectations` on the finished `file`, prints their table and
/// writes `junit` (when not empty). Returns 0 when all are met, else 3.
int gate_expectations(const std::vector<Expectation>& expectations, const std::string& file,
                      const std::string& spec_name, const std::string& junit);

}  // namespace slung::cli
