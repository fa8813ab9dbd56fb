// slung tune (include/slung/tune/tune.hpp).
#include "cli.hpp"
#include <slung/sweep/runner.hpp>
#include <slung/tune/tune.hpp>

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

int cmd_tune(const TuneOpts& o) {
  refuse_parallel_launch("slung tune runs in one process (each candidate's inner runs over its threads): every "
                         "task would run the whole search into the same file; run one task with -j");
  const SweepPlan plan = SweepPlan::from_file(o.spec);
  if (!plan.tune())
    throw InputError("tune", o.spec + ": the spec has no `tune` block: nothing to tune (`slung run` runs its design)",
                     InputError::Verbatim{});
  plan.validate_all(false);
  tune::TuneOptions to;
  to.output = sweep::output_file(o.output.empty() ? plan.output().file : o.output, plan.name() + ".h5");
  to.threads = o.threads;
  to.resume = o.resume;
  to.overwrite = o.overwrite;
  std::ostringstream quiet_log;
  if (o.quiet) to.log = &quiet_log;
  std::ostringstream hint;
  hint << "slung tune " << o.spec << " --resume";
  if (!o.output.empty()) hint << " -o " << o.output;
  to.resume_hint = hint.str();
  const tune::TuneSummary s = tune::run_tune(plan, to);
  if (s.interrupted) return 130;
  if (s.already_complete) return 0;
  if (!o.quiet) tune::print_summary(std::cerr, plan, s);
  return s.best_feasible ? 0 : 3;
}

}  // namespace

void register_tune(CLI::App& app, Action& action) {
  auto o = std::make_shared<TuneOpts>();
  CLI::App* c = app.add_subcommand(
      "tune", "Tune decision variables (the spec's `tune` block) by constrained optimisation over the spec's\n"
              "inner runs (NLopt); every candidate's runs and a /tune group into one HDF5 file (checkpointed).");
  c->add_option("SPEC", o->spec, "sweep spec JSON file with a `tune` block (see sweeps/tune_robust.json)")
      ->required();
  c->add_option("-o,--output", o->output, "output HDF5 file (default: the spec's output.file)");
  c->add_option("-j,--threads", o->threads, "worker threads for each candidate's inner runs (default: all cores)");
  auto* resume = c->add_flag("--resume", o->resume,
                             "finish an interrupted tuning from OUTPUT.ckpt: the search is replayed with the "
                             "finished runs, only the missing ones run");
  c->add_flag("--overwrite", o->overwrite, "replace an existing output (and checkpoint)")->excludes(resume);
  c->add_flag("-q,--quiet", o->quiet, "no line per candidate and no summary");
  c->footer("Exit codes: 0 done with a feasible best candidate, 1 error, 2 bad input (nothing ran), 3 no\n"
            "candidate met the constraints (the file is written), 130 interrupted (finish with --resume).");
  c->callback([o, &action] { action = [o] { return cmd_tune(*o); }; });
}

}  // namespace slung::cli
