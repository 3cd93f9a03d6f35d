// `adequa sweep submit --slurm`, `sweep status`, `sweep cancel` (sweep.hpp).
#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <map>
#include <set>

#include <fmt/format.h>

#include "harness/sweep/internal.hpp"
#include "harness/sweep/sweep.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

extern "C" char** environ;

namespace adequa::sweep {
namespace fs = std::filesystem;

bool on_path(const std::string& prog) {
  if (prog.find('/') != std::string::npos) return ::access(prog.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::string p = path;
  std::size_t a = 0;
  while (a <= p.size()) {
    std::size_t b = p.find(':', a);
    if (b == std::string::npos) b = p.size();
    std::string dir = p.substr(a, b - a);
    if (dir.empty()) dir = ".";
    fs::path f = fs::path(dir) / prog;
    struct stat st {};
    if (::stat(f.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(f.c_str(), X_OK) == 0) return true;
    a = b + 1;
  }
  return false;
}

namespace {

struct Captured {
  int rc = -1;
  std::string out;
};

// Runs argv (PATH lookup), stdout captured, stderr captured too when `merge`.
Captured capture(const std::vector<std::string>& args, bool merge = true) {
  Captured c;
  int fds[2];
  if (::pipe(fds) != 0) return c;
  std::vector<char*> argv;
  std::vector<std::string> a = args;
  for (auto& x : a) argv.push_back(x.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  if (merge) posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
  posix_spawn_file_actions_addclose(&fa, fds[0]);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  pid_t pid = 0;
  int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    return c;
  }
  char buf[4096];
  for (;;) {
    ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n > 0) c.out.append(buf, std::size_t(n));
    else if (n < 0 && errno == EINTR) continue;
    else break;
  }
  ::close(fds[0]);
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  c.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return c;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  std::size_t a = s.find_first_not_of(" \n");
  return a == std::string::npos ? "" : s.substr(a);
}

// Single-quoted for bash.
std::string sh(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

std::vector<json> submissions(const fs::path& out) {
  std::vector<json> v;
  std::error_code ec;
  const fs::path f = out / "slurm" / "submissions.jsonl";
  if (!fs::is_regular_file(f, ec)) return v;
  for (const auto& l : read_lines(f)) {
    try {
      v.push_back(json::parse(l));
    } catch (const std::exception&) {
    }
  }
  return v;
}

}  // namespace

std::string sbatch_script(const Sweep& s, const fs::path& list, std::size_t tasks, int cpus, const SlurmOptions& o,
                          const fs::path& program) {
  std::string t = "#!/bin/bash\n";
  t += "# adequa sweep " + s.name + ": " + std::to_string(tasks) + " jobs without a complete result, one per array task.\n";
  t += "# Task i runs job i of " + list.filename().string() + " (the list frozen at submission).\n";
  t += "#SBATCH --job-name=" + ("adequa-" + s.name).substr(0, 64) + "\n";
  t += fmt::format("#SBATCH --array=0-{}{}\n", tasks == 0 ? 0 : tasks - 1, o.max_parallel > 0 ? fmt::format("%{}", o.max_parallel) : "");
  t += "#SBATCH --ntasks=1\n";
  t += fmt::format("#SBATCH --cpus-per-task={}\n", cpus);
  t += "#SBATCH --output=" + (s.out / "logs" / "slurm-%A_%a.out").string() + "\n";
  t += "#SBATCH --chdir=" + fs::current_path().string() + "\n";
  if (!o.partition.empty()) t += "#SBATCH --partition=" + o.partition + "\n";
  if (!o.time.empty()) t += "#SBATCH --time=" + o.time + "\n";
  t += "set -euo pipefail\n";
  t += "exec " + sh(program.string()) + " sweep task " + sh(s.file.string()) + " --out " + sh(s.out.string()) + " --list " +
       sh(list.string()) + " --index \"$SLURM_ARRAY_TASK_ID\"\n";
  return t;
}

Submission submit_slurm(const Sweep& s, const PlanSummary& plan, const SlurmOptions& o) {
  Submission sub;
  if (!o.dry_run && !on_path(o.sbatch))
    throw InputError("adequa sweep submit --slurm", "no `" + o.sbatch + "` on the PATH",
                     "Slurm's client (sbatch) installed and on the PATH, or --dry-run to print the script");
  sub.tasks = plan.pending;
  if (plan.pending == 0) return sub;
  int need = 1;
  const Job* biggest = nullptr;
  for (auto i : plan.pending_index)
    if (s.jobs[i].cores > need || !biggest) need = std::max(need, s.jobs[i].cores), biggest = &s.jobs[i];
  int cpus = o.cpus_per_task > 0 ? o.cpus_per_task : need;
  if (cpus < need)
    throw InputError("--cpus-per-task " + std::to_string(cpus),
                     fmt::format("fewer cores than job {} ({} on {}, mapping {}) owns: {}", biggest->id, biggest->axes.value("algorithm", ""),
                                 biggest->axes.value("platform", ""), biggest->axes.value("mapping", ""), need),
                     fmt::format("at least {} (a timing job owns its cores and never shares them)", need));
  const fs::path program = o.program.empty() ? self_exe() : o.program;
  std::error_code ec;
  fs::create_directories(s.out / "slurm", ec);
  fs::create_directories(s.out / "logs", ec);
  int k = 0;
  while (fs::exists(s.out / "slurm" / fmt::format("submit-{:03d}.sh", k), ec)) ++k;
  const std::string stem = fmt::format("submit-{:03d}", k);
  sub.list = s.out / "slurm" / (stem + ".jobs");
  sub.script = s.out / "slurm" / (stem + ".sh");
  sub.script_text = sbatch_script(s, sub.list, plan.pending, cpus, o, program);
  if (o.dry_run) return sub;
  std::string ids;
  for (auto i : plan.pending_index) ids += s.jobs[i].id + "\n";
  write_file_atomic(sub.list, ids);
  write_file_atomic(sub.script, sub.script_text);
  ::chmod(sub.script.c_str(), 0755);
  Captured c = capture({o.sbatch, "--parsable", sub.script.string()});
  if (c.rc != 0) throw ResultFailure("sbatch refused " + sub.script.string() + ": " + trim(c.out));
  std::string id = trim(c.out);
  if (auto nl = id.rfind('\n'); nl != std::string::npos) id = id.substr(nl + 1);
  if (auto semi = id.find(';'); semi != std::string::npos) id.resize(semi);
  sub.slurm_job_id = id;
  json rec = {{"slurm_job_id", id}, {"script", sub.script.string()}, {"list", sub.list.string()}, {"tasks", plan.pending},
              {"cpus_per_task", cpus}, {"created", utc_now()}, {"host", host_name()}};
  std::string all;
  const fs::path f = s.out / "slurm" / "submissions.jsonl";
  if (fs::exists(f, ec)) all = read_text_file(f);
  all += rec.dump() + "\n";
  write_file_atomic(f, all);
  return sub;
}

json status(const Sweep& s) {
  json st = {{"sweep", s.name}, {"out", s.out.string()}, {"jobs", s.jobs.size()}};
  auto done = complete_ids(s.out);
  std::set<std::string> done_set(done.begin(), done.end());
  std::size_t complete = 0, failed = 0, running = 0;
  std::error_code ec;
  std::set<std::string> tmp_ids;
  for (const auto& e : fs::directory_iterator(s.out / "jobs", ec)) {
    std::string n = e.path().filename().string();
    if (n.size() > 1 && n[0] == '.' && n.find(".tmp.") != std::string::npos) tmp_ids.insert(n.substr(1, n.find(".tmp.") - 1));
  }
  json failed_list = json::array();
  for (const auto& j : s.jobs) {
    if (done_set.count(j.id)) {
      ++complete;
      continue;
    }
    if (tmp_ids.count(j.id)) ++running;
    const fs::path f = s.out / "failed" / (j.id + ".json");
    if (fs::exists(f, ec)) {
      ++failed;
      try {
        json x = load_json_file(f);
        failed_list.push_back({{"id", j.id}, {"reason", x.value("reason", "")}, {"log", x.value("log", "")}});
      } catch (const std::exception&) {
      }
    }
  }
  st["results"] = {{"complete", complete}, {"failed", failed}, {"in_progress", running},
                   {"missing", s.jobs.size() - complete - failed}, {"failed_jobs", failed_list}};
  json subs = json::array();
  std::vector<std::string> ids;
  for (const auto& x : submissions(s.out)) {
    subs.push_back(x);
    ids.push_back(x.value("slurm_job_id", ""));
  }
  st["submissions"] = subs;
  if (!ids.empty()) {
    std::string joined;
    for (const auto& i : ids) joined += (joined.empty() ? "" : ",") + i;
    if (on_path("squeue")) {
      Captured c = capture({"squeue", "-h", "-r", "-j", joined, "-o", "%i|%T"}, false);
      std::map<std::string, int> states;
      for (const auto& line : [&] {
             std::vector<std::string> v;
             std::size_t a = 0;
             while (a < c.out.size()) {
               std::size_t b = c.out.find('\n', a);
               if (b == std::string::npos) b = c.out.size();
               if (b > a) v.push_back(c.out.substr(a, b - a));
               a = b + 1;
             }
             return v;
           }())
        if (auto bar = line.find('|'); bar != std::string::npos) ++states[line.substr(bar + 1)];
      st["squeue"] = c.rc == 0 ? json(states) : json({{"error", trim(c.out)}});
    }
    if (on_path("sacct")) {
      Captured c = capture({"sacct", "-n", "-P", "-X", "-j", joined, "--format=JobID,State,ExitCode"});
      std::map<std::string, int> states;
      std::size_t a = 0;
      while (c.rc == 0 && a < c.out.size()) {
        std::size_t b = c.out.find('\n', a);
        if (b == std::string::npos) b = c.out.size();
        std::string line = c.out.substr(a, b - a);
        a = b + 1;
        auto p1 = line.find('|');
        if (p1 == std::string::npos) continue;
        auto p2 = line.find('|', p1 + 1);
        std::string state = line.substr(p1 + 1, p2 == std::string::npos ? std::string::npos : p2 - p1 - 1);
        if (auto sp = state.find(' '); sp != std::string::npos) state.resize(sp);  // "CANCELLED by 0"
        ++states[state];
      }
      st["sacct"] = c.rc == 0 ? json(states) : json({{"error", trim(c.out)}});
    }
  }
  return st;
}

std::string status_text(const json& st) {
  const json& r = st["results"];
  std::string t = fmt::format("sweep {}: {} jobs — {} complete, {} failed, {} missing ({} in progress on this filesystem)\n",
                              st.value("sweep", ""), st.value("jobs", 0), r.value("complete", 0), r.value("failed", 0),
                              r.value("missing", 0), r.value("in_progress", 0));
  for (const auto& f : r["failed_jobs"]) t += fmt::format("  failed {}: {} (log: {})\n", f.value("id", ""), f.value("reason", ""), f.value("log", ""));
  if (st.contains("submissions") && !st["submissions"].empty()) {
    t += fmt::format("Slurm submissions: {}\n", st["submissions"].size());
    for (const auto& x : st["submissions"])
      t += fmt::format("  job {}: {} tasks ({})\n", x.value("slurm_job_id", ""), x.value("tasks", 0), x.value("script", ""));
    for (const char* k : {"squeue", "sacct"}) {
      if (!st.contains(k)) {
        t += fmt::format("{}: not on the PATH\n", k);
        continue;
      }
      if (st[k].contains("error")) {
        t += fmt::format("{}: {}\n", k, st[k]["error"].get<std::string>());
        continue;
      }
      std::string parts;
      for (auto it = st[k].begin(); it != st[k].end(); ++it) parts += fmt::format("{}{} {}", parts.empty() ? "" : ", ", it.value().get<int>(), it.key());
      t += fmt::format("{}: {}\n", k, parts.empty() ? "no task listed" : parts);
    }
  }
  return t;
}

std::vector<std::string> cancel(const Sweep& s) {
  if (!on_path("scancel")) throw InputError("adequa sweep cancel", "no `scancel` on the PATH", "Slurm's client (scancel) installed and on the PATH");
  std::vector<std::string> done;
  for (const auto& x : submissions(s.out)) {
    std::string id = x.value("slurm_job_id", "");
    if (id.empty()) continue;
    Captured c = capture({"scancel", id});
    if (c.rc == 0) done.push_back(id);
    else std::fprintf(stderr, "[sweep] scancel %s: %s\n", id.c_str(), trim(c.out).c_str());
  }
  return done;
}

}  // namespace adequa::sweep
