// adequa run — run an algorithm or a graph under a mapping or a mode; write results/<name>/.
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "harness/cli/common.hpp"
#include "harness/exec/session.hpp"
#include "harness/util/error.hpp"
#if __has_include("harness/exec/callgrind_toggle.hpp")
#include "harness/exec/callgrind_toggle.hpp"
#define ADEQUA_HAS_CALLGRIND_TOGGLE 1
#endif

namespace adequa::cli {
namespace {

struct RunArgs {
  AlgorithmArgs algo;
  std::string mapping, mode, platform, out, model = "sync";
  int runs = 1, depth = 2;
  std::int64_t frames = -1, warmup = 0;  // frames -1: the whole dataset, or 100 for a graph
  bool json = false, no_trace = false, callgrind = false, quiet = false, resume = false, force_resume = false, force = false;
};

void print_brief(const json& s) {
  std::printf("%s: %d/%d runs complete, %lld frames each (%s model, mode %s)\n", s["name"].get<std::string>().c_str(),
              s["runs_complete"].get<int>(), s["runs_requested"].get<int>(), (long long)s["frames"].get<std::int64_t>(),
              s["model"].get<std::string>().c_str(), s["mode"].get<std::string>().c_str());
  std::printf("%-14s %-8s %10s %10s %10s %10s %8s\n", "block", "unit", "mean ms", "std ms", "median", "p95", "n");
  for (auto it = s["stats"]["blocks"].begin(); it != s["stats"]["blocks"].end(); ++it) {
    const json& t = it.value()["time_ms"];
    std::printf("%-14s %-8s %10.4f %10.4f %10.4f %10.4f %8llu\n", it.key().c_str(), it.value()["unit"].get<std::string>().c_str(),
                t["mean"].get<double>(), t["std"].get<double>(), t["median"].get<double>(), t["p95"].get<double>(),
                (unsigned long long)t["n"].get<std::uint64_t>());
  }
  for (auto it = s["stats"]["transfers"].begin(); it != s["stats"]["transfers"].end(); ++it) {
    const json& t = it.value()["time_ms"];
    std::printf("%-40s %10.4f ms  %10.0f bytes\n", it.key().c_str(), t["mean"].get<double>(), it.value()["bytes"]["mean"].get<double>());
  }
  const json& f = s["stats"]["frame_ms"];
  std::printf("frame: mean %.4f ms, p95 %.4f ms (sum of block and transfer times); span mean %.4f ms\n", f["mean"].get<double>(),
              f["p95"].get<double>(), s["stats"]["frame_span_ms"]["mean"].get<double>());
}

void register_run(CLI::App& app) {
  auto a = std::make_shared<RunArgs>();
  CLI::App* c = app.add_subcommand("run", "Run an algorithm or graph under a mapping; record per-block latency");
  a->algo.add_to(c);
  c->add_option("--mapping", a->mapping, "Mapping file (adequa.mapping/1), e.g. from `adequa partition`");
  c->add_option("--mode", a->mode, "cpu | multicore | accel (instead of --mapping)")->check(CLI::IsMember({"cpu", "multicore", "accel"}));
  c->add_option("--platform", a->platform, "Platform file (default: this machine)");
  c->add_option("--model", a->model, "Execution model: sync (the paper's) or async")->check(CLI::IsMember({"sync", "async"}));
  c->add_option("--depth", a->depth, "async: frames in flight");
  c->add_option("--runs", a->runs, "Repeat runs (the paper: 20)");
  c->add_option("--frames", a->frames, "Measured frames per run (default: every frame of the dataset after --warmup; 100 for a graph)");
  c->add_option("--warmup", a->warmup, "Frames run before the measured ones in every run");
  c->add_option("--out", a->out, "Results folder (default results/<name>-<mode>)");
  c->add_flag("--json", a->json, "Print summary.json on standard output");
  c->add_flag("--no-trace", a->no_trace, "Do not write trace.json");
  c->add_flag("--quiet", a->quiet, "No progress bar");
  c->add_flag("--resume", a->resume,
              "Continue an interrupted run in --out: keep its committed runs, run the rest (refused when an input differs)");
  c->add_flag("--force-resume", a->force_resume,
              "--resume even when inputs differ from the kept runs' (the summary lists them under forced_resume)");
  c->add_flag("--force", a->force, "Write into a non-empty --out folder that holds no Adequa results");
  c->add_flag("--callgrind", a->callgrind, "Switch callgrind collection on inside blocks only (used by `adequa profile`)")->group("");
  c->callback([a, c] {
    if (a->mapping.empty() == a->mode.empty())
      throw InputError("adequa run", a->mapping.empty() ? "neither --mapping nor --mode" : "both --mapping and --mode",
                       "exactly one of --mapping FILE or --mode cpu|multicore|accel");
    auto algo = a->algo.create();
    Platform platform = load_platform(a->platform);
    Mapping mapping = a->mapping.empty() ? mapping_for_mode(a->mode, *algo, platform) : Mapping::load(a->mapping);
    mapping.validate(algo->graph(), platform, a->mapping.empty() ? "--mode " + a->mode : a->mapping);
    require_executable(mapping, a->mapping.empty() ? "--mode " + a->mode : a->mapping);
    // A dataset is measured whole unless --frames says otherwise, and a --frames the dataset cannot
    // give is refused (issue 23: 100 of 2751 frames were measured without a word, and --frames 100
    // on a 12-frame dataset became 12).
    const std::int64_t avail = algo->frames_available();
    std::int64_t frames = a->frames;
    const bool given = c->count("--frames") > 0;
    if (given && frames < 1) throw InputError("--frames", std::to_string(frames), "at least 1 frame");
    if (avail > 0 && a->warmup >= avail)
      throw InputError("--warmup", std::to_string(a->warmup) + " warm-up frames", "fewer than the " + std::to_string(avail) + " frames the dataset holds");
    if (!given) frames = avail > 0 ? avail - std::max<std::int64_t>(a->warmup, 0) : 100;
    else if (avail > 0 && frames + a->warmup > avail)
      throw InputError("--frames", std::to_string(frames) + (a->warmup ? " frames after " + std::to_string(a->warmup) + " warm-up frames" : " frames"),
                       "at most the " + std::to_string(avail - std::max<std::int64_t>(a->warmup, 0)) + " frames the dataset holds" +
                           (a->warmup ? " after the warm-up" : ""));
    SessionOptions so;
    so.exec.model = a->model;
    so.exec.runs = a->runs;
    so.exec.frames = frames;
    so.exec.warmup = a->warmup;
    so.exec.depth = a->depth;
    so.exec.progress = !a->quiet;
    so.exec.label = a->algo.name();
    so.exec.validate();
    so.name = a->algo.name();
    so.mode = a->mapping.empty() ? a->mode : a->mapping;
    so.trace = !a->no_trace;
    so.resume = a->resume || a->force_resume;
    so.force_resume = a->force_resume;
    so.force = a->force;
    so.inputs = a->algo.provenance();
    if (!a->algo.compat.empty()) so.options["compat"] = a->algo.compat;
    if (!a->algo.extractor.empty()) so.options["extractor"] = a->algo.extractor;
    if (!a->platform.empty()) so.inputs["platform"] = a->platform;
    if (!a->mapping.empty()) so.inputs["mapping"] = a->mapping;
    std::string stem = std::filesystem::path(a->algo.name()).stem().string();
    so.out = a->out.empty() ? std::filesystem::path("results") / (stem + "-" + (a->mode.empty() ? "mapping" : a->mode))
                            : std::filesystem::path(a->out);
    std::unique_ptr<Observer> cg;
    if (a->callgrind) {
#ifdef ADEQUA_HAS_CALLGRIND_TOGGLE
      cg = make_callgrind_observer();
      so.extra.push_back(cg.get());
#else
      throw InputError("--callgrind", "a build without the callgrind toggle", "a build with valgrind/callgrind.h");
#endif
    }
    json s;
    try {
      s = run_session(*algo, platform, mapping, so);
    } catch (const Interrupted&) {
      std::fprintf(stderr, "adequa run: interrupted; completed runs kept in %s (see summary.json)\n", so.out.c_str());
      throw;
    }
    if (a->json)
      print_json(s);
    else {
      if (!given && avail > 0)
        std::printf("measured every frame of the dataset: %lld frames a run (--frames N measures fewer)\n", (long long)frames);
      print_brief(s);
      std::printf("results: %s\n", so.out.c_str());
    }
  });
}

}  // namespace
ADEQUA_COMMANDS(register_run);
}  // namespace adequa::cli
