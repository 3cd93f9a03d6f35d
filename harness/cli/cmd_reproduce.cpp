// adequa reproduce — the paper's study from one command (harness/report/reproduce.hpp).
//   adequa reproduce [--scenario S] [--quick] [--runs N --frames N] [--out DIR] [--resume] [--json]
//   adequa reproduce --paper [--out DIR] [--json]
// Every invocation into OUT is logged in OUT/reproduce_log.json (report.md lists them all).
#include <cstdio>
#include <filesystem>

#include "harness/cli/command.hpp"
#include "harness/report/reproduce.hpp"
#include "harness/util/error.hpp"

namespace adequa::cli {
namespace {

struct ReproduceArgs {
  std::string scenario = "local", out, plan, valgrind, data;
  int runs = 0;
  std::int64_t frames = 0, warmup = -1;
  std::vector<std::string> only, datasets;
  bool quick = false, paper = false, json = false, resume = false, no_profile = false, no_validate = false, quiet = false;
};

std::string command_line(const ReproduceArgs& a) {
  std::string c = "adequa reproduce";
  if (a.paper) c += " --paper";
  else c += " --scenario " + a.scenario;
  if (a.quick) c += " --quick";
  if (a.runs) c += " --runs " + std::to_string(a.runs);
  if (a.frames) c += " --frames " + std::to_string(a.frames);
  if (a.warmup >= 0) c += " --warmup " + std::to_string(a.warmup);
  for (const auto& s : a.only) c += " --only " + s;
  for (const auto& d : a.datasets) c += " --dataset " + d;
  if (a.no_profile) c += " --no-profile";
  if (a.no_validate) c += " --no-validate";
  if (!a.plan.empty()) c += " --plan " + a.plan;
  if (!a.out.empty()) c += " --out " + a.out;
  if (!a.data.empty()) c += " --data " + a.data;
  if (a.resume) c += " --resume";
  return c;
}

void run(const ReproduceArgs& a) {
  if (a.paper) {
    auto r = report::reproduce_paper(a.plan, a.out);
    if (a.json) print_json(r.summary);
    else std::printf("report: %s\n", r.report.c_str());
    return;
  }
  report::ReproduceOptions o;
  o.plan_file = a.plan;
  o.scenario = a.scenario;
  o.out = a.out;
  o.data = a.data;
  o.quick = a.quick;
  if (a.runs) o.runs = a.runs;
  if (a.frames) o.frames = a.frames;
  if (a.warmup >= 0) o.warmup = a.warmup;
  o.resume = a.resume;
  o.only = a.only;
  for (const auto& d : a.datasets) {
    auto eq = d.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == d.size()) throw InputError("--dataset " + d, "\"" + d + "\"", "STUDY=DIR (e.g. ratslam=data/pano)");
    o.datasets[d.substr(0, eq)] = d.substr(eq + 1);
  }
  o.profile = !a.no_profile;
  o.validate = !a.no_validate;
  o.valgrind = a.valgrind;
  o.progress = !a.quiet;
  o.command_line = command_line(a);
  report::ReproduceResult r;
  try {
    r = report::reproduce(o);
  } catch (const Interrupted&) {
    std::fprintf(stderr, "adequa reproduce: interrupted; completed runs kept, report written from them; continue with the same command and --resume\n");
    throw;
  }
  if (a.json) print_json(r.summary);
  else std::printf("report: %s\n", r.report.c_str());
  if (!r.invalid.empty() || !r.failed.empty()) {
    std::string why;
    for (const auto& i : r.invalid) why += (why.empty() ? "" : "; ") + ("INVALID " + i);
    for (const auto& f : r.failed) why += (why.empty() ? "" : "; ") + ("FAILED " + f);
    throw ResultFailure("the report is written, but it holds results that are not results: " + why);
  }
}

void register_reproduce(CLI::App& app) {
  auto a = std::make_shared<ReproduceArgs>();
  CLI::App* c = app.add_subcommand("reproduce", "Redo the paper's study: Table I, Tables IV-VII, predicted vs measured, Fig. 7, growth, CPU load, power");
  c->add_option("--scenario", a->scenario, "Platform: local (calibrated here), a name in scenarios/, or a platform file")->capture_default_str();
  c->add_flag("--quick", a->quick, "The plan's quick protocol (2 runs x 100 frames) for demos and CI");
  c->add_option("--runs", a->runs, "Runs per mapping (default: the plan's, 20)");
  c->add_option("--frames", a->frames, "Measured frames per run (default: the plan's, 1000)");
  c->add_option("--warmup", a->warmup, "Warm-up frames per run (default: the plan's)");
  c->add_option("--out", a->out, "Output folder (default results/<scenario>)");
  c->add_option("--data", a->data, "Where rendered datasets go (default OUT/data); reused when they match");
  c->add_option("--plan", a->plan, "Reproduction plan (default scenarios/reproduce.json)");
  c->add_option("--only", a->only, "Run only this study (repeatable): e.g. ratslam, hoofr");
  c->add_option("--dataset", a->datasets, "STUDY=DIR: use this dataset instead of the rendered default (repeatable)");
  c->add_flag("--no-profile", a->no_profile, "Skip the callgrind profiles (Table I says not run)");
  c->add_flag("--no-validate", a->no_validate, "Skip the out-of-sample validation of the studies that declare one (the report says not run)");
  c->add_option("--valgrind", a->valgrind, "The valgrind program (default: valgrind on PATH)");
  c->add_flag("--resume", a->resume, "Keep complete results in --out and continue interrupted runs");
  c->add_flag("--paper", a->paper, "Only the paper's own tables (recomputed) and the partitioner on its platforms");
  c->add_flag("--quiet", a->quiet, "No progress line (on a terminal it shows the step, run k/n and the time left overall)");
  c->add_flag("--json", a->json, "Print the reproduction summary as JSON");
  c->callback([a, c] {
    // 0 meant "the plan's" (issue 23: --runs 0 ran 20 x 1000): a flag that is given must be in range.
    if (c->count("--runs") && a->runs < 1) throw InputError("--runs", std::to_string(a->runs), "at least 1 run (leave --runs out for the plan's)");
    if (c->count("--frames") && a->frames < 1) throw InputError("--frames", std::to_string(a->frames), "at least 1 frame (leave --frames out for the plan's)");
    if (c->count("--warmup") && a->warmup < 0) throw InputError("--warmup", std::to_string(a->warmup), "0 or more frames (leave --warmup out for the plan's)");
    run(*a);
  });
}

}  // namespace
ADEQUA_COMMANDS(register_reproduce);
}  // namespace adequa::cli
