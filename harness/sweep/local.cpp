// `adequa sweep run`: the pending jobs on this machine, each a child `adequa sweep task`, at most
// N at once and never more cores owned than the machine has (sweep.hpp).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <map>
#include <thread>

#include <fmt/format.h>

#include "harness/sweep/internal.hpp"
#include "harness/sweep/sweep.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/signal.hpp"

extern "C" char** environ;

namespace adequa::sweep {
namespace fs = std::filesystem;

namespace {

std::string eta_text(double s) {
  if (s < 90) return fmt::format("{:.0f} s", s);
  if (s < 5400) return fmt::format("{:.1f} min", s / 60);
  return fmt::format("{:.1f} h", s / 3600);
}

// Temporary result folders this host left behind whose process is gone (a SIGKILL).
void remove_stale_temporaries(const fs::path& out) {
  const std::string host = host_name();
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(out / "jobs", ec)) {
    const std::string n = e.path().filename().string();
    auto p = n.find(".tmp." + host + ".");
    if (n.empty() || n[0] != '.' || p == std::string::npos) continue;
    std::string pid = n.substr(p + 6 + host.size());
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (::kill(pid_t(std::stol(pid)), 0) != 0 && errno == ESRCH) stale.push_back(e.path());
  }
  for (const auto& p : stale) fs::remove_all(p, ec);
}

}  // namespace

LocalResult run_local(const Sweep& s, const PlanSummary& plan, const LocalOptions& o) {
  LocalResult r;
  r.skipped = plan.complete;
  const fs::path program = o.program.empty() ? self_exe() : o.program;
  const int total_cores = o.cores > 0 ? o.cores : int(std::max(1u, std::thread::hardware_concurrency()));
  const int parallel = std::max(1, o.parallel);
  remove_stale_temporaries(s.out);
  std::deque<std::size_t> pending(plan.pending_index.begin(), plan.pending_index.end());
  struct Running {
    std::size_t index;
    int cores;
    std::chrono::steady_clock::time_point t0;
  };
  std::map<pid_t, Running> running;
  int used = 0;
  std::vector<double> durations;
  const auto t_start = std::chrono::steady_clock::now();
  const std::size_t n = pending.size();
  auto say = [&](const std::string& l) {
    if (!o.quiet) std::fprintf(stderr, "[sweep] %s\n", l.c_str());
  };
  say(fmt::format("{} jobs to run ({} complete already), at most {} at once on {} cores", n, plan.complete, parallel, total_cores));
  bool stopping = false;
  while (!pending.empty() || !running.empty()) {
    if (interrupt_requested() && !stopping) {
      stopping = true;
      r.interrupted = true;
      say(fmt::format("interrupted: stopping the {} running jobs (their partial results are discarded)", running.size()));
      for (auto& [pid, run] : running) ::kill(pid, SIGTERM);
      pending.clear();
    }
    // Start what fits: a job owns its cores; one that needs more than the machine has runs alone.
    while (!stopping && !pending.empty() && int(running.size()) < parallel) {
      const Job& j = s.jobs[pending.front()];
      int c = std::min(j.cores, total_cores);
      if (!running.empty() && used + c > total_cores) break;
      std::vector<std::string> args = {program.string(), "sweep", "task", o.sweep_file, "--out", s.out.string(), "--job", j.id, "--quiet-console"};
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
      pid_t pid = 0;
      int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
      posix_spawn_file_actions_destroy(&fa);
      if (rc != 0) throw std::runtime_error("cannot start " + program.string() + ": " + std::strerror(rc));
      running[pid] = {j.index, c, std::chrono::steady_clock::now()};
      used += c;
      pending.pop_front();
    }
    if (running.empty()) break;
    int status = 0;
    pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    Running run = it->second;
    running.erase(it);
    used -= run.cores;
    const Job& j = s.jobs[run.index];
    double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - run.t0).count();
    bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0 && job_complete(s.out, j.id);
    if (ok) {
      ++r.done;
      durations.push_back(dt);
    } else if (!(stopping && WIFEXITED(status) && WEXITSTATUS(status) == 130)) {
      ++r.failed;
      std::error_code ec;
      const fs::path rec = s.out / "failed" / (j.id + ".json");
      if (!fs::exists(rec, ec)) {
        fs::create_directories(rec.parent_path(), ec);
        std::string why = WIFSIGNALED(status) ? fmt::format("killed by signal {}", WTERMSIG(status))
                                               : fmt::format("the task exited with {}", WIFEXITED(status) ? WEXITSTATUS(status) : -1);
        json f = {{"format", "adequa.sweep-failure/1"}, {"id", j.id}, {"index", j.index}, {"axes", j.axes}, {"reason", why},
                  {"log", (s.out / "logs" / (j.id + ".log")).string()}, {"host", host_name()}, {"time", utc_now()}};
        write_file_atomic(rec, dump_pretty(f));
      }
    }
    std::size_t left = pending.size() + running.size();
    std::string eta;
    if (!durations.empty() && left) {
      double mean = 0;
      for (double d : durations) mean += d;
      mean /= double(durations.size());
      // Jobs run `parallel` at once at best; the elapsed rate is the better guide once several finished.
      double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
      double by_rate = elapsed / double(r.done + r.failed) * double(left);
      double by_mean = mean * double(left) / double(std::min<std::size_t>(std::size_t(parallel), std::max<std::size_t>(1, left)));
      eta = ", about " + eta_text(r.done + r.failed >= 3 ? by_rate : by_mean) + " left";
    }
    say(fmt::format("{} {} ({}, {}, {}) in {:.1f} s — {} done, {} failed, {} left{}", ok ? "done" : "FAILED", j.id,
                    j.axes.value("algorithm", ""), j.axes.value("dataset", "").empty() ? "no dataset" : j.axes.value("dataset", ""),
                    j.axes.value("mapping", ""), dt, r.done, r.failed, left, eta));
    if (!ok && !stopping) say(fmt::format("  log: {}", (s.out / "logs" / (j.id + ".log")).string()));
  }
  return r;
}

}  // namespace adequa::sweep
