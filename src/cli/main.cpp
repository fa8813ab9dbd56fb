// slung: batch parameter sweeps of multi-UAV slung-load teams (README.md).
#include <slung/cli.hpp>
#include <slung/scenario.hpp>
#include <slung/version.hpp>

#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"slung: parameter sweeps and Monte Carlo runs of quadrotor teams carrying a slung load"};
  app.set_version_flag("--version", std::string(slung::kVersion) + " (" + slung::kGitSha + ")");
  app.require_subcommand(1);
  app.footer("Exit codes: 0 success, 1 error, 2 bad input (nothing ran), 3 expectations or tolerances not met\n"
             "(run, check, compare), 130 interrupted.");
  slung::cli::Action action;
  slung::cli::register_sim(app, action);
  slung::cli::register_results(app, action);
  slung::cli::register_spec(app, action);
  slung::cli::register_report(app, action);
  slung::cli::register_gate(app, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Usage errors are bad input too: exit 2 (CLI11's --help/--version exit 0).
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  try {
    return action ? action() : 0;
  } catch (const slung::InputError& e) {
    std::cerr << "slung: error: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "slung: error: " << e.what() << '\n';
    return 1;
  }
}
