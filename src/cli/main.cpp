// slung: batch parameter sweeps of multi-UAV slung-load teams (README.md).
#include "cli.hpp"
#include <slung/dynamics/vmath.hpp>
#include <slung/io/results.hpp>
#include <slung/json_input.hpp>
#include <slung/scenario.hpp>
#include <slung/version.hpp>

#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>

int main(int argc, char** argv) {
  // The library leaves an unknown SLUNG_SIMD uncapped; the tool says so and stops (a typo meant
  // to force the portable kernels, the one level with other bits, would otherwise pass unseen).
  slung::SimdLevel named;
  if (const char* cap = std::getenv("SLUNG_SIMD"); cap && *cap && !slung::simd_level_from_name(cap, named)) {
    std::cerr << "slung: error: environment variable SLUNG_SIMD=\"" << cap
              << "\": must be portable, avx2 or avx512 (or empty or unset)\n";
    return 2;
  }
  CLI::App app{"slung: parameter sweeps and Monte Carlo runs of quadrotor teams carrying a slung load"};
  // The vector kernels too: results are the same at avx2 and avx512, not always at portable.
  app.set_version_flag("--version", std::string(slung::kVersion) + " (" + slung::kGitSha + "), kernels " +
                                        slung::to_string(slung::simd_level()));
  app.require_subcommand(1);
  app.footer("Exit codes: 0 success, 1 error, 2 bad input (nothing ran), 3 expectations or tolerances not met\n"
             "(run, check, compare), or no feasible candidate (tune), 4 the tuned best breaks a constraint out of\n"
             "sample (tune), 130 interrupted.");
  slung::cli::Action action;
  slung::cli::register_sim(app, action);
  slung::cli::register_results(app, action);
  slung::cli::register_spec(app, action);
  slung::cli::register_report(app, action);
  slung::cli::register_gate(app, action);
  slung::cli::register_tune(app, action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // Usage errors are bad input too: exit 2 (CLI11's --help/--version exit 0).
    std::ostringstream err;
    const int rc = app.exit(e, std::cout, err);
    std::cerr << slung::shorten_long_words(err.str());  // a 5,000-character path is not echoed whole
    return rc == 0 ? 0 : 2;
  }
  int rc = 0;
  try {
    rc = action ? action() : 0;
  } catch (const slung::InputError& e) {
    std::cerr << "slung: error: " << slung::shorten_long_words(e.what()) << '\n';
    rc = 2;
  } catch (const std::exception& e) {
    std::cerr << "slung: error: " << slung::shorten_long_words(e.what()) << '\n';
    rc = 1;
  }
  if (slung::io::hdf5_file_abandoned()) {
    std::cout.flush();
    std::cerr.flush();
    std::_Exit(rc);  // no HDF5 shutdown: it would crash on the abandoned file (results.hpp)
  }
  return rc;
}
