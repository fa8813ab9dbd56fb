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

namespace slung::io {
class ResultsReader;
}

namespace slung::sweep {
class Executor;
namespace mpi {
class Session;
}
}  // namespace slung::sweep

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

#ifdef SLUNG_HAVE_MPI
/// A command under mpirun/srun (docs/DECISIONS.md "MPI and Slurm"): every
/// rank runs `prepare` (so all fail alike, and one that fails alone stops
/// the others; false: nothing to run, exit 0); then rank 0 runs `lead` with
/// the MPI executor (nullptr for one rank) and the others `serve` until rank
/// 0 releases them with its exit code. Returns this rank's exit code.
int run_over_mpi(const std::function<bool(bool root)>& prepare, const std::function<int(sweep::Executor*)>& lead,
                 const std::function<int(const sweep::mpi::Session&)>& serve);
#endif

/// The first of $SLUNG_PYTHON, python3 on PATH, /usr/bin/python3 that has
/// all of `modules` (e.g. {"numpy", "h5py"}), or "" (cmd_report.cpp).
std::string find_python(const std::vector<std::string>& modules);

/// The one verdict on a finished `file` under `plan`, the same from `run`
/// (fresh, resumed, or `--resume` on the finished file) and `check`: the
/// expectations' table (when `expectations`, and the plan has some or
/// `junit` is given; `junit` written then), then `fail_on_failed_runs`
/// against the file's count of failed runs. Returns 1 when that fails (it
/// wins over 3), 3 when an expectation is not met, else 0.
int file_verdict(const sweep::SweepPlan& plan, const io::ResultsReader& file, const std::string& junit,
                 bool expectations);

}  // namespace slung::cli
