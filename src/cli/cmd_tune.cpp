// slung tune (include/slung/tune/tune.hpp).
#include "cli.hpp"
#include <slung/sweep/runner.hpp>
#include <slung/subset/spec.hpp>
#include <slung/tune/tune.hpp>
#ifdef SLUNG_HAVE_MPI
#include <slung/sweep/mpi.hpp>
#endif

#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>

namespace slung::cli {

namespace {

struct TuneOpts {
  std::string spec, output;
  int threads = 0;
  bool resume = false, overwrite = false, quiet = false;
};

struct PreparedTune {
  sweep::SweepPlan plan;
  tune::TuneOptions to;
  std::ostringstream quiet_log;
};

// Every rank reads and checks the spec (so all fail alike under MPI).
std::unique_ptr<PreparedTune> prepare_tune(const TuneOpts& o) {
  sweep::check_threads(o.threads);
  sweep::SweepPlan plan = sweep::SweepPlan::from_file(o.spec);
  if (!tune::tune_spec(plan))
    throw InputError("tune", o.spec + ": the spec has no `tune` block: nothing to tune (`slung run` runs its design)",
                     InputError::Verbatim{});
  if (subset::subset_spec(plan))
    throw InputError("subset", o.spec + ": a spec has a `tune` block or a `subset` block, not both",
                     InputError::Verbatim{});
  plan.validate_all(false);
  auto p = std::make_unique<PreparedTune>(PreparedTune{std::move(plan), {}, {}});
  tune::TuneOptions& to = p->to;
  to.output = sweep::output_file(o.output.empty() ? p->plan.output().file : o.output, p->plan.name() + ".h5");
  to.threads = o.threads;
  to.resume = o.resume;
  to.overwrite = o.overwrite;
  if (o.quiet) to.log = &p->quiet_log;
  std::ostringstream hint;
  hint << "slung tune " << o.spec << " --resume";
  if (!o.output.empty()) hint << " -o " << o.output;
  to.resume_hint = hint.str();
  return p;
}

int lead_tune(const TuneOpts& o, PreparedTune& p, sweep::Executor* executor) {
  p.to.executor = executor;
  const tune::TuneSummary s = tune::run_tune(p.plan, p.to);
  if (s.interrupted) return 130;
  if (s.already_complete) return 0;
  if (!o.quiet) tune::print_summary(std::cerr, p.plan, s);
  if (!s.best_feasible || !std::isfinite(s.in_sample.objective)) return 3;
  return s.breaks_out_of_sample() ? 4 : 0;
}

int cmd_tune(const TuneOpts& o) {
#ifdef SLUNG_HAVE_MPI
  // Rank 0 searches and writes; every rank runs each candidate's inner runs.
  if (sweep::mpi::launched()) {
    std::unique_ptr<PreparedTune> p;
    return run_over_mpi(
        [&](bool) {
          p = prepare_tune(o);
          return true;
        },
        [&](sweep::Executor* executor) { return lead_tune(o, *p, executor); },
        [&](const sweep::mpi::Session& mpi) {
          tune::CandidateSources sources(p->plan);
          return sweep::mpi::serve(
              mpi, [&sources](const std::string& key) -> const sweep::SweepSource& { return sources(key); }, {},
              o.threads);
        });
  }
#else
  refuse_parallel_launch("this slung was built without MPI: each task would run the whole search into the same "
                         "file; rebuild with libopenmpi-dev installed, or run one task with -j");
#endif
  const std::unique_ptr<PreparedTune> p = prepare_tune(o);
  return lead_tune(o, *p, nullptr);
}

}  // namespace

void register_tune(CLI::App& app, Action& action) {
  auto o = std::make_shared<TuneOpts>();
  CLI::App* c = app.add_subcommand(
      "tune", "Tune decision variables (the spec's `tune` block) by constrained optimisation over the spec's\n"
              "inner runs (NLopt); every candidate's runs and a /tune group into one HDF5 file (checkpointed).\n"
              "Under mpirun/srun rank 0 searches and writes, every rank runs each candidate's inner runs.");
  c->add_option("SPEC", o->spec, "sweep spec JSON file with a `tune` block (see sweeps/tune_robust.json)")
      ->required();
  c->add_option("-o,--output", o->output, "output HDF5 file (default: the spec's output.file)");
  c->add_option("-j,--threads", o->threads,
                "worker threads for each candidate's inner runs, per MPI rank under mpirun/srun (default: all "
                "cores)");
  auto* resume = c->add_flag("--resume", o->resume,
                             "finish an interrupted tuning from OUTPUT.ckpt: the search is replayed with the "
                             "finished runs, only the missing ones run");
  c->add_flag("--overwrite", o->overwrite, "replace an existing output (and checkpoint)")->excludes(resume);
  c->add_flag("-q,--quiet", o->quiet, "no line per candidate and no summary");
  c->footer("Exit codes: 0 done with a feasible best candidate, 1 error, 2 bad input (nothing ran), 3 no\n"
            "candidate met the constraints (the file is written), 4 the best candidate met them on the runs\n"
            "searched but breaks one on the out-of-sample check (the file is written), 130 interrupted (finish\n"
            "with --resume).");
  c->callback([o, &action] { action = [o] { return cmd_tune(*o); }; });
}

}  // namespace slung::cli
