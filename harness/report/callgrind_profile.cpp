#include "harness/report/callgrind_profile.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstring>
#include <fstream>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "harness/exec/callgrind_toggle.hpp"
#include "harness/graph/graph.hpp"
#include "harness/util/machine.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/progress.hpp"
#include "harness/util/signal.hpp"
#include "partitioner/callgrind/blocks.hpp"
#include "partitioner/callgrind/writer.hpp"

extern char** environ;

namespace adequa::report {
namespace fs = std::filesystem;
namespace cg = adequa::callgrind;

void write_table1_outputs(const Profile& p, const fs::path& dir, const std::string& title) {
  ensure_writable_dir(dir);
  cg::Table1 t = cg::table1(p, (dir / "profile.json").string());
  p.save((dir / "profile.json").string());
  write_file_atomic(dir / "table1.md", cg::table1_markdown(t, title));
  write_file_atomic(dir / "table1.csv", cg::table1_csv(t));
}

namespace {

// Block id -> group, and the harness I/O blocks (kept out of Table I's shares), from the
// graph.json written by the profiled run (empty when absent).
struct GraphInfo {
  std::map<std::string, std::string> groups;
  std::set<std::string> io;
};
GraphInfo graph_info(const fs::path& graph_file) {
  GraphInfo g;
  if (!fs::exists(graph_file)) return g;
  Graph graph = Graph::load(graph_file.string());
  for (const auto& b : graph.blocks) {
    g.groups[b.id] = b.group.empty() ? b.id : b.group;
    if (b.io) g.io.insert(b.id);
  }
  return g;
}

void write_status(const fs::path& out, const std::string& status, const json& request, const std::string& note) {
  json j = {{"format", "adequa.profile-status/1"}, {"status", status}, {"request", request}};
  if (!note.empty()) j["note"] = note;
  write_file_atomic(out / "status.json", dump_pretty(j));
}

json request_json(const ProfileRequest& a) {
  return {{"algorithm", a.algorithm}, {"graph", a.graph},   {"preset", a.preset}, {"dataset", a.dataset}, {"compat", a.compat},
          {"extractor", a.extractor}, {"platform", a.platform}, {"mode", a.mode}, {"frames", a.frames}, {"warmup", a.warmup},
          {"separate_threads", a.separate_threads}};
}

}  // namespace

ProfileResult profile_under_callgrind(const ProfileRequest& a) {
  if (a.out.empty()) throw InputError("adequa profile", "no --out", "--out DIR (e.g. profiles/<name>)");
  if (a.algorithm.empty() == a.graph.empty())
    throw InputError("adequa profile", a.algorithm.empty() ? "neither --algorithm nor --graph" : "both --algorithm and --graph",
                     "exactly one of --algorithm NAME or --graph FILE (or a subcommand: import, merge, table)");
  if (a.frames <= 0) throw InputError("--frames", std::to_string(a.frames), "a positive frame count");
  const fs::path out(a.out);
  const json request = request_json(a);
  ProfileResult res;
  res.profile_file = out / "profile.json";
  res.raw_file = out / "callgrind.out";
  if (a.resume && fs::exists(out / "status.json") && fs::exists(res.profile_file)) {
    json st = load_json_file(out / "status.json");
    if (st.value("status", "") == "complete" && st.value("request", json()) == request) {
      res.profile = Profile::load(res.profile_file.string());
      res.reused = true;
      return res;
    }
  }
  const std::string valgrind = find_valgrind(a.valgrind);
  ensure_writable_dir(out);
  const fs::path run_dir = out / "run";
  const fs::path partial = out / fmt::format(".callgrind.out.{}.partial", ::getpid());
  std::error_code ec;
  fs::remove(partial, ec);
  fs::remove(out / "callgrind.out.partial", ec);
  write_status(out, "running", request, "");

  CallgrindLaunch l;
  l.valgrind = valgrind;
  l.out_file = partial;
  l.log_file = out / "valgrind.log";
  l.stdout_file = out / "run.log";  // the run's own report; ours goes to stdout
  if (a.separate_threads) l.options.push_back("--separate-threads=yes");
  l.program = {a.program.empty() ? fs::read_symlink("/proc/self/exe").string() : a.program.string(), "run"};
  auto add = [&](const char* flag, const std::string& v) {
    if (!v.empty()) {
      l.program.push_back(flag);
      l.program.push_back(v);
    }
  };
  add("--algorithm", a.algorithm);
  add("--graph", a.graph);
  add("--preset", a.preset);
  add("--dataset", a.dataset);
  add("--compat", a.compat);
  add("--extractor", a.extractor);
  add("--platform", a.platform);
  add("--mode", a.mode);
  add("--frames", std::to_string(a.frames));
  if (a.warmup) add("--warmup", std::to_string(a.warmup));
  l.program.insert(l.program.end(), {"--runs", "1", "--model", "sync", "--no-trace", "--callgrind", "--out", run_dir.string()});

  std::fprintf(stderr, "adequa profile: running %s for %lld frames under callgrind (about 50x slower than native); valgrind log: %s\n",
               a.name().c_str(), (long long)a.frames, l.log_file.c_str());
  CallgrindRunResult r = run_under_callgrind(l);
  if (r.exit_code != 0) {
    std::vector<fs::path> left = cg::profile_files(partial);
    if (r.exit_code == 130 || interrupt_requested()) {
      // Keep what callgrind collected (whole block invocations, one part each) for inspection,
      // marked partial; it never becomes a profile.json.
      for (const auto& f : left) {
        std::string suffix = f.filename().string().substr(partial.filename().string().size());
        fs::rename(f, out / ("callgrind.out.partial" + suffix), ec);
      }
      write_status(out, "partial", request, "interrupted: callgrind.out.partial holds the blocks run before the interruption; no profile.json");
      throw Interrupted();
    }
    for (const auto& f : left) fs::remove(f, ec);
    write_status(out, "failed", request, fmt::format("the profiled run exited with status {}", r.exit_code));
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
    write_status(out, "failed", request, "the callgrind output could not be read");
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
  std::string command;
  for (const auto& s : r.argv) command += (command.empty() ? "" : " ") + s;
  // One-part files that callgrind_annotate and KCachegrind read whole: all blocks, and each block.
  {
    cg::CostTable all;
    for (const auto& b : att.blocks) {
      all.merge(b.table);
      std::string safe;
      for (char ch : b.id) safe += (std::isalnum((unsigned char)ch) || ch == '-' || ch == '_') ? ch : '_';
      write_file_atomic(out / ("callgrind.block-" + safe + ".out"), cg::to_callgrind_text(b.table, command, "block:" + b.id));
    }
    write_file_atomic(out / "callgrind.blocks.out", cg::to_callgrind_text(all, command, "all blocks"));
  }

  json meta;
  meta["command"] = command;
  meta["valgrind"] = valgrind_version(valgrind);
  meta["tool_options"] = {"--tool=callgrind", "--cache-sim=yes", "--collect-atstart=no", "--combine-dumps=yes"};
  meta["algorithm"] = a.name();
  if (!a.preset.empty()) meta["preset"] = a.preset;
  meta["dataset"] = a.dataset;
  meta["frames"] = a.frames;
  meta["mode"] = a.mode;
  meta["machine"] = machine_context();
  GraphInfo gi = graph_info(run_dir / "graph.json");
  res.profile = cg::to_profile(att, gi.groups, meta, gi.io);
  res.parts = att.parts;
  write_table1_outputs(res.profile, out, "Table I — " + a.name() + " workload per block (callgrind)");
  write_status(out, "complete", request, "");
  return res;
}

}  // namespace adequa::report
