// adequa validate — the out-of-sample test of the partitioner (harness/report/validate.hpp).
//   adequa validate --algorithm ratslam|hoofr|synth [--graph FILE] [--dataset DIR] [--preset P]
//                   [--platform FILE | --scenario local] [--runs N] [--frames N] [--warmup N]
//                   [--max-mappings N] [--seed S] [--quick] [--out DIR] [--model sync|async]
//                   [--profile-from FILE] [--resume]
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "harness/cli/common.hpp"
#include "harness/data/synth/generate.hpp"
#include "harness/report/reproduce.hpp"
#include "harness/report/validate.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa::cli {
namespace {
namespace fs = std::filesystem;

struct ValidateArgs {
  AlgorithmArgs algo;
  std::string platform, scenario, out, model = "sync", profile_from;
  int runs = 0, max_mappings = 0;
  std::int64_t frames = 0, warmup = -1;
  std::uint64_t seed = 1;
  bool quick = false, resume = false, quiet = false, json = false;
};

std::string command_line(const ValidateArgs& a) {
  std::string c = "adequa validate";
  if (!a.algo.algorithm.empty()) c += " --algorithm " + a.algo.algorithm;
  if (!a.algo.graph.empty()) c += " --graph " + a.algo.graph;
  if (!a.algo.dataset.empty()) c += " --dataset " + a.algo.dataset;
  if (!a.algo.preset.empty()) c += " --preset " + a.algo.preset;
  if (!a.platform.empty()) c += " --platform " + a.platform;
  if (!a.scenario.empty()) c += " --scenario " + a.scenario;
  if (a.quick) c += " --quick";
  if (a.runs) c += fmt::format(" --runs {}", a.runs);
  if (a.frames) c += fmt::format(" --frames {}", a.frames);
  if (a.warmup >= 0) c += fmt::format(" --warmup {}", a.warmup);
  if (a.max_mappings) c += fmt::format(" --max-mappings {}", a.max_mappings);
  if (a.seed != 1) c += fmt::format(" --seed {}", a.seed);
  if (a.model != "sync") c += " --model " + a.model;
  if (!a.profile_from.empty()) c += " --profile-from " + a.profile_from;
  if (!a.out.empty()) c += " --out " + a.out;
  if (a.resume) c += " --resume";
  return c;
}

void run(ValidateArgs a, const std::vector<std::string>& given) {
  auto was_given = [&](const std::string& flag) { return std::find(given.begin(), given.end(), flag) != given.end(); };
  if (was_given("--runs") && a.runs < 1) throw InputError("--runs", std::to_string(a.runs), "at least 1");
  if (was_given("--frames") && a.frames < 1) throw InputError("--frames", std::to_string(a.frames), "at least 1");
  if (was_given("--max-mappings") && a.max_mappings < 1) throw InputError("--max-mappings", std::to_string(a.max_mappings), "at least 1");
  if (!a.platform.empty() && !a.scenario.empty()) throw InputError("--platform and --scenario", "both", "one of them");
  if (!a.profile_from.empty() && !fs::exists(a.profile_from))
    throw InputError("--profile-from " + a.profile_from, "no such file", "a profile file (adequa.profile/1)");
  report::ValidateOptions o;
  o.exec.model = a.model;
  o.exec.runs = a.runs ? a.runs : (a.quick ? 2 : 3);
  o.exec.frames = a.frames ? a.frames : (a.quick ? 30 : 100);
  o.exec.warmup = a.warmup >= 0 ? a.warmup : (a.quick ? 2 : 5);
  o.max_mappings = a.max_mappings ? a.max_mappings : (a.quick ? 16 : 48);
  o.seed = a.seed;
  o.resume = a.resume;
  o.progress = !a.quiet;
  o.profile_from = a.profile_from;
  std::string stem = a.algo.algorithm.empty() ? fs::path(a.algo.graph).stem().string() : a.algo.algorithm;
  o.out = a.out.empty() ? fs::path("results") / ("validate-" + stem) : fs::path(a.out);
  ensure_writable_dir(o.out);
  o.algorithm = a.algo.name();
  // Unknown algorithm names fail here, before anything runs.
  if (!a.algo.algorithm.empty()) AlgorithmRegistry::instance().get(a.algo.algorithm);
  // RatSLAM and HOOFR-SLAM without --dataset: a small rendered world (reused when it matches).
  if (a.algo.dataset.empty() && (a.algo.algorithm == "ratslam" || a.algo.algorithm == "hoofr")) {
    synthworld::SynthOptions so;
    so.kind = a.algo.algorithm == "ratslam" ? synthworld::RigKind::Panoramic : synthworld::RigKind::Stereo;
    so.frames = int(o.exec.warmup + o.exec.frames + 5);
    so.seed = a.algo.algorithm == "ratslam" ? 1 : 2;
    so.progress = false;
    so.force = true;
    fs::path ddir = o.out / "data" / a.algo.algorithm;
    json req = {{"kind", a.algo.algorithm == "ratslam" ? "panoramic" : "stereo"}, {"frames", so.frames}, {"seed", so.seed}};
    fs::path req_file = o.out / "data" / (a.algo.algorithm + ".request.json");
    if (!(fs::exists(ddir / "meta.json") && fs::exists(req_file) && load_json_file(req_file) == req)) {
      std::fprintf(stderr, "[validate] rendering a %s dataset of %d frames into %s\n", req["kind"].get<std::string>().c_str(), so.frames,
                   ddir.c_str());
      so.validate();
      synthworld::generate_dataset(so, ddir);
      write_file_atomic(req_file, dump_pretty(req));
    }
    a.algo.dataset = fs::absolute(ddir).string();
    // The preset `adequa reproduce` runs on this rendered world (scenarios/reproduce.json).
    if (a.algo.algorithm == "ratslam" && a.algo.preset.empty()) a.algo.preset = "new_college";
  }
  o.inputs = a.algo.provenance();
  if (!a.profile_from.empty()) o.inputs["profile_from"] = a.profile_from;
  if (!a.scenario.empty()) {
    o.platform = report::resolve_scenario(a.scenario, o.out / "platform.json", a.resume, &o.platform_source);
  } else {
    o.platform = load_platform(a.platform);
    o.platform_source = a.platform.empty() ? "this machine's default units (nominal links; --scenario local calibrates them)" : a.platform;
  }
  o.platform.save((o.out / "platform.json").string());
  o.inputs["platform"] = o.platform_source;
  const AlgorithmArgs algo_args = a.algo;
  o.make = [algo_args] { return algo_args.create(); };
  o.command_line = command_line(a);
  report::ValidateResult r;
  try {
    r = report::validate(o);
  } catch (const Interrupted&) {
    std::fprintf(stderr, "adequa validate: interrupted; the completed mappings are kept and reported in %s; continue with the same "
                         "command and --resume\n", o.out.c_str());
    throw;
  }
  if (a.json) print_json(r.summary);
  else std::printf("report: %s\n", r.report.c_str());
}

void register_validate(CLI::App& app) {
  auto a = std::make_shared<ValidateArgs>();
  CLI::App* c =
      app.add_subcommand("validate", "Test the partitioner out of sample: fit on single-kind runs, predict and measure every mapping");
  a->algo.add_to(c);
  c->add_option("--platform", a->platform, "Platform file (default: this machine's units)");
  c->add_option("--scenario", a->scenario, "local (calibrate this machine's links), a name in scenarios/ or a platform file");
  c->add_option("--runs", a->runs, "Runs per mapping (default 3; --quick 2)");
  c->add_option("--frames", a->frames, "Measured frames per run (default 100; --quick 30)");
  c->add_option("--warmup", a->warmup, "Warm-up frames per run (default 5; --quick 2)");
  c->add_option("--max-mappings", a->max_mappings, "Mappings measured at most, sampled evenly beyond (default 48; --quick 16)");
  c->add_option("--seed", a->seed, "Seed of the even sample of mappings");
  c->add_option("--model", a->model, "Model and execution: sync (the paper's) or async")->check(CLI::IsMember({"sync", "async"}));
  c->add_option("--profile-from", a->profile_from, "Fit on this profile (e.g. the callgrind estimate) instead of the single-kind runs");
  c->add_option("--out", a->out, "Output folder (default results/validate-<algorithm>)");
  c->add_flag("--quick", a->quick, "2 runs x 30 frames, 16 mappings");
  c->add_flag("--resume", a->resume, "Keep mapping folders in --out that completed with the same mapping and protocol");
  c->add_flag("--quiet", a->quiet, "No progress bar inside a mapping (the mapping k/n lines stay)");
  c->add_flag("--json", a->json, "Print validate.json on standard output");
  c->callback([a, c] {
    std::vector<std::string> given;
    for (const char* f : {"--runs", "--frames", "--max-mappings"})
      if (c->count(f)) given.push_back(f);
    run(*a, given);
  });
}

}  // namespace
ADEQUA_COMMANDS(register_validate);
}  // namespace adequa::cli
