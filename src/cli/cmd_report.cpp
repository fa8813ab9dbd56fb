// slung report / slung plot: run the Python in analysis/ (report.py,
// plot_run.py) with an interpreter that has numpy, h5py and matplotlib.
#include "cli.hpp"
#include <slung/scenario.hpp>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

extern char** environ;

namespace slung::cli {
namespace {

namespace fs = std::filesystem;

/// Run argv[0] (searched on PATH) with argv; returns its exit code, or -1 if it
/// could not start or died from a signal. `quiet` sends its output to /dev/null.
int spawn_wait(const std::vector<std::string>& args, bool quiet) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (quiet) {
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  }
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Locates the modules without importing them (pandas alone takes seconds to import).
bool has_modules(const std::string& python, const std::vector<std::string>& modules) {
  std::vector<std::string> args{
      python, "-c", "import importlib.util, sys; sys.exit(any(importlib.util.find_spec(m) is None for m in sys.argv[1:]))"};
  args.insert(args.end(), modules.begin(), modules.end());
  return spawn_wait(args, true) == 0;
}

/// $SLUNG_PYTHON, python3 on PATH, then /usr/bin/python3 (the system's, when
/// PATH has another first).
std::vector<std::string> python_candidates() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("SLUNG_PYTHON"); env && *env) candidates.emplace_back(env);
  candidates.emplace_back("python3");
  candidates.emplace_back("/usr/bin/python3");
  return candidates;
}

/// analysis/ with `script` in it: $SLUNG_ANALYSIS_DIR, the directory named in
/// slung-analysis-dir next to the binary (the build tree's), then
/// <exe dir>/SLUNG_ANALYSIS_FROM_BIN (the install layout, share/slung/analysis).
fs::path find_analysis_dir(const std::string& script) {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("SLUNG_ANALYSIS_DIR"); env && *env) candidates.emplace_back(env);
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    std::ifstream marker(exe.parent_path() / "slung-analysis-dir");
    std::string dir;
    if (std::getline(marker, dir) && !dir.empty()) candidates.emplace_back(dir);
    candidates.push_back((exe.parent_path() / SLUNG_ANALYSIS_FROM_BIN).lexically_normal());
  }
  std::string list;
  for (const auto& c : candidates) {
    if (fs::is_regular_file(c / script, ec)) return c;
    list += (list.empty() ? "" : ", ") + c.string();
  }
  throw std::runtime_error("cannot find analysis/" + script + " (looked in " + list +
                           "); set SLUNG_ANALYSIS_DIR to the analysis/ folder of the slung sources");
}

int run_script(const std::string& script, std::vector<std::string> args) {
  const fs::path dir = find_analysis_dir(script);
  const std::string python = find_python({"numpy", "h5py", "matplotlib"});
  if (python.empty()) {
    std::string tried;
    for (const auto& c : python_candidates()) tried += (tried.empty() ? "" : ", ") + c;
    throw std::runtime_error(
        "no Python interpreter with numpy, h5py and matplotlib (tried " + tried +
        "); install them (Debian: apt-get install python3-numpy python3-h5py python3-matplotlib) "
        "or set SLUNG_PYTHON to an interpreter that has them");
  }
  args.insert(args.begin(), {python, (dir / script).string()});
  const int rc = spawn_wait(args, false);
  if (rc < 0) throw std::runtime_error("could not run " + python + " " + (dir / script).string());
  return rc;  // the script's own code: 0, 2 for bad input (it printed why), 1 otherwise
}

void require_file(const std::string& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw InputError("", "no such results file: " + file);
}

// A command on one run of a results file (plot, animate): FILE, --run, -o.
struct OneRunOpts {
  std::string file, out;
  std::optional<int> run;
};

void add_one_run_options(CLI::App* c, OneRunOpts& o, const char* out_help) {
  c->add_option("FILE", o.file, "results file (.h5) from `slung sim`, `slung replay` or `slung run`")->required();
  c->add_option("--run", o.run,
                "run index as the sweep numbers it (a replay of run I holds run I; default: the one run of a "
                "sim or replay file, else 0); in a sweep file it must have kept its trajectory")
      ->check(CLI::NonNegativeNumber);
  c->add_option("-o,--out", o.out, out_help)->required();
}

// The script's arguments FILE -o OUT [--run I], once FILE is known to be there.
std::vector<std::string> one_run_args(const OneRunOpts& o) {
  require_file(o.file);
  std::vector<std::string> args{o.file, "-o", o.out};
  if (o.run) args.insert(args.end(), {"--run", std::to_string(*o.run)});
  return args;
}

}  // namespace

std::string find_python(const std::vector<std::string>& modules) {
  for (const auto& c : python_candidates())
    if (has_modules(c, modules)) return c;
  return "";
}

void register_report(CLI::App& app, Action& action) {
  struct ReportOpts {
    std::string file, out, metric, axes;
    int top = 10;
    bool no_figures = false;
  };
  auto r = std::make_shared<ReportOpts>();
  auto* rep = app.add_subcommand(
      "report",
      "Report of a sweep file: status counts, failure rates, metric distributions, gain map, "
      "UUB bound vs measurement, best runs, and (when they apply) obstacle clearance, Spearman "
      "correlations and Sobol indices. Writes DIR/report.html (self-contained), report.md, "
      "*.png and summary.json. Runs analysis/report.py with a Python that has numpy, h5py and "
      "matplotlib (the first of $SLUNG_PYTHON, python3, /usr/bin/python3 that has them).");
  rep->add_option("FILE", r->file, "results file (.h5) from `slung run`")->required();
  rep->add_option("-o,--out", r->out, "output directory")->required();
  rep->add_option("--metric", r->metric,
                  "metric for the gain map and the best runs: a /metrics column or a role "
                  "(tracking_settled, swing_max, distance_min, clearance_min, tension_max, effort); "
                  "default tracking_settled");
  rep->add_option("--axes", r->axes, "swept parameters of the gain map, P1,P2[,P3]: P1 x P2 heatmaps, one panel per value of P3 "
                  "(default: the grid parameters, k, rho, delta first)");
  rep->add_option("--top", r->top, "rows in the best-runs table")->check(CLI::PositiveNumber);
  rep->add_flag("--no-figures", r->no_figures,
                "draw no figure: the same numbers (summary.json) and text, without images (fast)");
  rep->callback([r, &action] {
    action = [r] {
      require_file(r->file);
      std::vector<std::string> args{r->file, "-o", r->out, "--top", std::to_string(r->top)};
      if (!r->metric.empty()) args.insert(args.end(), {"--metric", r->metric});
      if (!r->axes.empty()) args.insert(args.end(), {"--axes", r->axes});
      if (r->no_figures) args.emplace_back("--no-figures");
      return run_script("report.py", args);
    };
  });

  auto p = std::make_shared<OneRunOpts>();
  auto* plot = app.add_subcommand(
      "plot",
      "The paper's figures of one run as PNGs, each title naming the paper's figure (3-D path with the "
      "obstacles, their influence radius and the formation, positions vs reference, attitude vs command, "
      "inter-agent distance, load angles), tensions, and clearance to the obstacles against time. Runs "
      "analysis/plot_run.py.");
  add_one_run_options(plot, *p, "output directory");
  plot->callback([p, &action] {
    action = [p] { return run_script("plot_run.py", one_run_args(*p)); };
  });

  struct AnimateOpts : OneRunOpts {
    double fps = 20, speed = 4;
    bool quiet = false;
  };
  auto a = std::make_shared<AnimateOpts>();
  auto* animate = app.add_subcommand(
      "animate",
      "An animation of one run (a kept trajectory) as MP4 (ffmpeg) or GIF (Pillow): the whole flight and a\n"
      "close-up that follows the team, the UAVs with their attitude, the cables solid while taut and dotted\n"
      "while slack, the load, the obstacles and their influence radius, a time stamp; progress on stderr.\n"
      "Runs analysis/animate_run.py.");
  add_one_run_options(animate, *a, "output file, .mp4 or .gif");
  animate->add_option("--fps", a->fps, "frames per second of the video")->check(CLI::PositiveNumber)->capture_default_str();
  animate->add_option("--speed", a->speed, "seconds of the run per second of video (a frame every speed/fps s)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  animate->add_flag("-q,--quiet", a->quiet, "no progress bar");
  animate->callback([a, &action] {
    action = [a] {
      std::vector<std::string> args = one_run_args(*a);
      const std::string ext = fs::path(a->out).extension().string();
      if (ext != ".mp4" && ext != ".gif")
        throw InputError("--out", a->out + ": the animation is written as .mp4 (ffmpeg) or .gif (Pillow)");
      args.insert(args.end(), {"--fps", std::to_string(a->fps), "--speed", std::to_string(a->speed)});
      if (a->quiet) args.push_back("--quiet");
      return run_script("animate_run.py", args);
    };
  });
}

}  // namespace slung::cli
