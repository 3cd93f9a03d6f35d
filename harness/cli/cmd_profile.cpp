// adequa profile — callgrind profiles and Table I.
//   adequa profile --algorithm A [--preset P] [--dataset D] --frames N --out DIR [--valgrind PATH]
//   adequa profile import FILE [--blocks MAP.json] [--functions] [--json] [--out DIR]
//   adequa profile merge A.json B.json ... --out DIR [--json]
//   adequa profile table PROFILE.json [--json]
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "harness/cli/common.hpp"
#include "harness/util/outdir.hpp"
#include "harness/report/callgrind_profile.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/progress.hpp"
#include "partitioner/callgrind/blocks.hpp"
#include "partitioner/callgrind/writer.hpp"

namespace adequa::cli {
namespace {

namespace fs = std::filesystem;
namespace cg = adequa::callgrind;

void write_outputs(const Profile& p, const fs::path& dir, const std::string& title) {
  FolderLock::with_lock(dir, [&](const fs::path& d) { report::write_table1_outputs(p, d, title); });
}

void print_table(const Profile& p, const std::string& where, const std::string& title) {
  std::string s = cg::table1_markdown(cg::table1(p, where), title);
  std::fwrite(s.data(), 1, s.size(), stdout);
}

// ---- adequa profile (run): harness/report/callgrind_profile.hpp does the work -------------------

struct RunProfileArgs {
  AlgorithmArgs algo;
  std::string out, valgrind, platform, mode = "cpu";
  std::int64_t frames = 100, warmup = 0;
  bool json = false, separate_threads = false, resume = false;
};

void run_profile(const RunProfileArgs& a) {
  report::ProfileRequest q;
  q.algorithm = a.algo.algorithm;
  q.graph = a.algo.graph;
  q.preset = a.algo.preset;
  q.dataset = a.algo.dataset;
  q.compat = a.algo.compat;
  q.extractor = a.algo.extractor;
  q.platform = a.platform;
  q.mode = a.mode;
  q.frames = a.frames;
  q.warmup = a.warmup;
  q.out = a.out;
  q.valgrind = a.valgrind;
  q.separate_threads = a.separate_threads;
  q.resume = a.resume;
  report::ProfileResult r;
  try {
    if (q.out.empty()) {
      r = report::profile_under_callgrind(q);
    } else {
      // One writer per output folder (issue 23); a bad input leaves no folder behind.
      FolderLock::with_lock(q.out, [&](const fs::path& dir) {
        q.out = dir;
        r = report::profile_under_callgrind(q);
      });
    }
  } catch (const Interrupted&) {
    std::fprintf(stderr, "adequa profile: interrupted; the partial callgrind output is %s/callgrind.out.partial (status.json: partial), no profile written\n",
                 a.out.c_str());
    throw;
  }
  if (r.reused) std::fprintf(stderr, "adequa profile: --resume: %s is complete for these inputs; kept\n", r.profile_file.c_str());
  if (a.json) print_json(r.profile.to_json());
  else {
    print_table(r.profile, r.profile_file.string(), "Table I — " + a.algo.name());
    std::printf("\nprofile: %s\nraw callgrind: %s (%zu part(s))\n", r.profile_file.c_str(), r.raw_file.c_str(), r.parts);
  }
}

// ---- adequa profile import --------------------------------------------------------------------

struct ImportArgs {
  std::string file, blocks, out;
  bool functions = false, json = false;
  std::size_t limit = 40;
};

void run_import(const ImportArgs& a) {
  std::vector<fs::path> files = cg::profile_files(a.file);
  if (a.functions) {
    cg::Loaded L = cg::load_files(files);
    if (a.json) print_json(cg::functions_json(L));
    else {
      std::string s = cg::functions_text(L, a.limit);
      std::fwrite(s.data(), 1, s.size(), stdout);
    }
    return;
  }
  // The block map is read before the profile, in two statements: the order in which a call's
  // arguments are evaluated is unspecified (gcc and clang differ), and which bad file a user is
  // told about must not depend on the compiler.
  cg::Attribution att = [&] {
    if (a.blocks.empty()) return cg::attribute_by_parts(files);
    const std::vector<cg::BlockPattern> map = cg::load_block_map(a.blocks);
    return cg::attribute_by_map(cg::load_files(files), map);
  }();
  json meta = {{"imported", a.file}};
  if (!a.blocks.empty()) meta["block_map"] = a.blocks;
  Profile p = cg::to_profile(att, {}, meta);
  if (!a.out.empty()) write_outputs(p, a.out, "Table I — " + a.file);
  if (a.json) print_json(p.to_json());
  else print_table(p, a.file, "Table I — " + a.file);
}

// ---- adequa profile merge / table --------------------------------------------------------------

void run_merge(const std::vector<std::string>& inputs, const std::string& out, bool as_json) {
  std::vector<Profile> ps;
  for (const auto& f : inputs) ps.push_back(Profile::load(f));
  Profile m = cg::merge_profiles(ps, inputs);
  for (const auto& [id, b] : m.blocks)
    if (b.events.empty()) throw InputError(inputs.front() + ": blocks." + id, "no callgrind events", "profiles written by `adequa profile`");
  write_outputs(m, out, "Table I — merged profile of " + std::to_string(inputs.size()) + " runs");
  if (as_json) print_json(m.to_json());
  else {
    print_table(m, (fs::path(out) / "profile.json").string(), "Table I — merged");
    std::printf("\nprofile: %s\n", (fs::path(out) / "profile.json").c_str());
  }
}

void register_profile(CLI::App& app) {
  CLI::App* c = subcommand(app, "profile", "Profile with callgrind: per-block workload (Table I); import, merge and print callgrind profiles");
  auto a = std::make_shared<RunProfileArgs>();
  a->algo.add_to(c);
  c->add_option("--frames", a->frames, "Frames to profile");
  c->add_option("--warmup", a->warmup, "Frames run first and not collected");
  c->add_option("--out", a->out, "Output folder (e.g. profiles/<name>): callgrind.out, profile.json, table1.md, table1.csv");
  c->add_option("--valgrind", a->valgrind, "The valgrind program (default: valgrind on PATH)");
  c->add_option("--platform", a->platform, "Platform file (default: this machine)");
  c->add_option("--mode", a->mode, "Mode of the profiled run (default cpu)")->check(CLI::IsMember({"cpu", "multicore", "accel"}));
  c->add_flag("--separate-threads", a->separate_threads, "One callgrind file per thread (--separate-threads=yes)");
  c->add_flag("--json", a->json, "Print profile.json on standard output");
  c->add_flag("--resume", a->resume, "Keep a complete profile made with the same inputs in --out instead of profiling again");
  c->callback([c, a] {
    if (!c->get_subcommands().empty()) return;  // import / merge / table ran
    run_profile(*a);
  });

  auto im = std::make_shared<ImportArgs>();
  CLI::App* i = c->add_subcommand("import", "Read any callgrind file (or per-thread/dump file set): Table I, or per-function costs");
  i->add_option("file", im->file, "A callgrind output file (its .N / -NN siblings are read too)")->required();
  i->add_option("--blocks", im->blocks, "Map functions to blocks by name pattern (adequa.callgrind-blocks/1)");
  i->add_flag("--functions", im->functions, "List every function's self and inclusive costs");
  i->add_option("--limit", im->limit, "--functions without --json: rows shown (0 = all)");
  i->add_option("--out", im->out, "Also write profile.json, table1.md and table1.csv here");
  i->add_flag("--json", im->json, "JSON on standard output (adequa.profile/1, or adequa.callgrind-functions/1 with --functions)");
  i->callback([im] { run_import(*im); });

  auto inputs = std::make_shared<std::vector<std::string>>();
  auto mout = std::make_shared<std::string>();
  auto mjson = std::make_shared<bool>(false);
  CLI::App* m = c->add_subcommand("merge", "Merge profiles (several runs or datasets): sums events, recomputes shares");
  m->add_option("profiles", *inputs, "profile.json files (adequa.profile/1)")->required()->expected(1, -1);
  m->add_option("--out", *mout, "Output folder: profile.json, table1.md, table1.csv")->required();
  m->add_flag("--json", *mjson, "Print the merged profile on standard output");
  m->callback([inputs, mout, mjson] { run_merge(*inputs, *mout, *mjson); });

  auto tfile = std::make_shared<std::string>();
  auto tjson = std::make_shared<bool>(false);
  CLI::App* t = c->add_subcommand("table", "Print Table I of a profile");
  t->add_option("profile", *tfile, "profile.json (adequa.profile/1)")->required();
  t->add_flag("--json", *tjson, "JSON (adequa.table1/1)");
  t->callback([tfile, tjson] {
    Profile p = Profile::load(*tfile);
    if (*tjson) print_json(cg::table1_json(cg::table1(p, *tfile)));
    else print_table(p, *tfile, "Table I — " + *tfile);
  });
}

}  // namespace
ADEQUA_COMMANDS(register_profile);
}  // namespace adequa::cli
