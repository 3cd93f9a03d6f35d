// adequa profile — callgrind profiles and Table I.
//   adequa profile --algorithm A [--preset P] [--dataset D] --frames N --out DIR [--valgrind PATH]
//   adequa profile import FILE [--blocks MAP.json] [--functions] [--json] [--out DIR]
//   adequa profile merge A.json B.json ... --out DIR [--json]
//   adequa profile table PROFILE.json [--json]
#include <sys/utsname.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include <fmt/format.h>

#include "harness/cli/common.hpp"
#include "harness/exec/callgrind_toggle.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/progress.hpp"
#include "partitioner/callgrind/blocks.hpp"
#include "partitioner/callgrind/writer.hpp"

namespace adequa::cli {
namespace {

namespace fs = std::filesystem;
namespace cg = adequa::callgrind;

json machine_info() {
  json m;
  struct utsname u {};
  if (::uname(&u) == 0) {
    m["system"] = std::string(u.sysname) + " " + u.release;
    m["arch"] = u.machine;
    m["host"] = u.nodename;
  }
  std::ifstream cpu("/proc/cpuinfo");
  for (std::string line; std::getline(cpu, line);)
    if (line.rfind("model name", 0) == 0) {
      auto k = line.find(':');
      if (k != std::string::npos) m["cpu"] = line.substr(k + 2);
      break;
    }
  m["cores"] = std::thread::hardware_concurrency();
  return m;
}

// Block id -> group from a graph.json written by the profiled run (empty when absent).
std::map<std::string, std::string> graph_groups(const fs::path& graph_file) {
  std::map<std::string, std::string> g;
  if (!fs::exists(graph_file)) return g;
  Graph graph = Graph::load(graph_file.string());
  for (const auto& b : graph.blocks) g[b.id] = b.group.empty() ? b.id : b.group;
  return g;
}

void write_outputs(const Profile& p, const fs::path& dir, const std::string& title) {
  ensure_writable_dir(dir);
  cg::Table1 t = cg::table1(p, (dir / "profile.json").string());
  p.save((dir / "profile.json").string());
  write_file_atomic(dir / "table1.md", cg::table1_markdown(t, title));
  write_file_atomic(dir / "table1.csv", cg::table1_csv(t));
}

void print_table(const Profile& p, const std::string& where, const std::string& title) {
  std::string s = cg::table1_markdown(cg::table1(p, where), title);
  std::fwrite(s.data(), 1, s.size(), stdout);
}

// ---- adequa profile (run) ---------------------------------------------------------------------

struct RunProfileArgs {
  AlgorithmArgs algo;
  std::string out, valgrind, platform, mode = "cpu";
  std::int64_t frames = 100, warmup = 0;
  bool json = false, separate_threads = false;
};

void run_profile(const RunProfileArgs& a) {
  if (a.out.empty()) throw InputError("adequa profile", "no --out", "--out DIR (e.g. profiles/<name>)");
  if (a.algo.algorithm.empty() == a.algo.graph.empty())
    throw InputError("adequa profile", a.algo.algorithm.empty() ? "neither --algorithm nor --graph" : "both --algorithm and --graph",
                     "exactly one of --algorithm NAME or --graph FILE (or a subcommand: import, merge, table)");
  if (a.frames <= 0) throw InputError("--frames", std::to_string(a.frames), "a positive frame count");
  const std::string valgrind = find_valgrind(a.valgrind);
  const fs::path out(a.out);
  ensure_writable_dir(out);
  const fs::path run_dir = out / "run";
  const fs::path partial = out / fmt::format(".callgrind.out.{}.partial", ::getpid());
  const fs::path raw = out / "callgrind.out";
  std::error_code ec;
  fs::remove(partial, ec);

  CallgrindLaunch l;
  l.valgrind = valgrind;
  l.out_file = partial;
  l.log_file = out / "valgrind.log";
  l.stdout_file = out / "run.log";  // the run's own report; ours goes to stdout
  if (a.separate_threads) l.options.push_back("--separate-threads=yes");
  l.program = {fs::read_symlink("/proc/self/exe").string(), "run"};
  auto add = [&](const char* flag, const std::string& v) {
    if (!v.empty()) {
      l.program.push_back(flag);
      l.program.push_back(v);
    }
  };
  add("--algorithm", a.algo.algorithm);
  add("--graph", a.algo.graph);
  add("--preset", a.algo.preset);
  add("--dataset", a.algo.dataset);
  add("--compat", a.algo.compat);
  add("--extractor", a.algo.extractor);
  add("--platform", a.platform);
  add("--mode", a.mode);
  add("--frames", std::to_string(a.frames));
  if (a.warmup) add("--warmup", std::to_string(a.warmup));
  l.program.insert(l.program.end(), {"--runs", "1", "--model", "sync", "--no-trace", "--callgrind", "--out", run_dir.string()});

  std::fprintf(stderr, "adequa profile: running %s for %lld frames under callgrind (about 50x slower than native); valgrind log: %s\n",
               a.algo.name().c_str(), (long long)a.frames, l.log_file.c_str());
  CallgrindRunResult r = run_under_callgrind(l);
  if (r.exit_code != 0) {
    for (const auto& f : cg::profile_files(partial)) fs::remove(f, ec);
    if (r.exit_code == 130) throw Interrupted();
    std::string msg = fmt::format("the profiled run exited with status {} (its message is above; valgrind's log: {})", r.exit_code, l.log_file.string());
    // Valgrind 3.19 stops at instructions it does not model (e.g. RDTSCP when the CPU does not
    // advertise it): say which function and library, it is not the run's fault.
    std::ifstream log(l.log_file);
    for (std::string line; std::getline(log, line);)
      if (line.find("Unrecognised instruction") != std::string::npos) {
        std::string at;
        std::getline(log, at);
        auto k = at.find(": ");
        throw std::runtime_error("valgrind cannot run " + l.program.front() + ": unrecognised instruction in " +
                                 (k == std::string::npos ? at : at.substr(k + 2)) + " (see " + l.log_file.string() + ")");
      }
    if (r.exit_code == 2) throw InputError("adequa profile", msg, "a run that `adequa run` accepts");
    throw std::runtime_error(msg);
  }
  // Callgrind wrote `partial` (and partial-NN per thread with --separate-threads): parse, then
  // rename into place, so a failed profile leaves no raw file behind.
  std::vector<fs::path> files = cg::profile_files(partial);
  Progress progress("parsing callgrind output", files.size(), "files");
  cg::Attribution att;
  try {
    att = cg::attribute_by_parts(files);
  } catch (...) {
    for (const auto& f : files) fs::remove(f, ec);
    throw;
  }
  progress.set(files.size());
  progress.finish();
  std::vector<std::string> raw_files;
  for (const auto& f : files) {
    std::string name = f.filename().string();
    fs::path dest = out / ("callgrind.out" + name.substr(partial.filename().string().size()));
    fs::rename(f, dest);
    raw_files.push_back(dest.string());
  }
  att.files = raw_files;
  // One-part files that callgrind_annotate and KCachegrind read whole: all blocks, and each block.
  std::string command0;
  for (const auto& s : r.argv) command0 += (command0.empty() ? "" : " ") + s;
  {
    cg::CostTable all;
    for (const auto& b : att.blocks) {
      all.merge(b.table);
      std::string safe;
      for (char ch : b.id) safe += (std::isalnum((unsigned char)ch) || ch == '-' || ch == '_') ? ch : '_';
      write_file_atomic(out / ("callgrind.block-" + safe + ".out"), cg::to_callgrind_text(b.table, command0, "block:" + b.id));
    }
    write_file_atomic(out / "callgrind.blocks.out", cg::to_callgrind_text(all, command0, "all blocks"));
  }

  json meta;
  std::string command;
  for (const auto& s : r.argv) command += (command.empty() ? "" : " ") + s;
  meta["command"] = command;
  meta["valgrind"] = valgrind_version(valgrind);
  meta["tool_options"] = {"--tool=callgrind", "--cache-sim=yes", "--collect-atstart=no", "--combine-dumps=yes"};
  meta["algorithm"] = a.algo.name();
  if (!a.algo.preset.empty()) meta["preset"] = a.algo.preset;
  meta["dataset"] = a.algo.dataset;
  meta["frames"] = a.frames;
  meta["mode"] = a.mode;
  meta["machine"] = machine_info();
  Profile p = cg::to_profile(att, graph_groups(run_dir / "graph.json"), meta);
  write_outputs(p, out, "Table I — " + a.algo.name() + " workload per block (callgrind)");
  if (a.json) print_json(p.to_json());
  else {
    print_table(p, (out / "profile.json").string(), "Table I — " + a.algo.name());
    std::printf("\nprofile: %s\nraw callgrind: %s (%zu part(s))\n", (out / "profile.json").c_str(), raw.c_str(), att.parts);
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
  cg::Attribution att = a.blocks.empty() ? cg::attribute_by_parts(files) : cg::attribute_by_map(cg::load_files(files), cg::load_block_map(a.blocks));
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
