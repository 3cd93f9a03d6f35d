#include "harness/exec/callgrind_toggle.hpp"

#include <fcntl.h>
#include <sys/prctl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "harness/util/error.hpp"
#include "harness/util/signal.hpp"

#include <string>

#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define ADEQUA_CALLGRIND_REQUESTS 1
#else
#define ADEQUA_CALLGRIND_REQUESTS 0
#endif

namespace adequa {

namespace {

// CALLGRIND_TOGGLE_COLLECT flips the calling thread's state, so each thread remembers whether it
// switched collection on (a block that throws between begin and end must not invert the state).
thread_local bool collecting = false;

class CallgrindToggle final : public Observer {
 public:
  void on_block_begin(const BlockEvent& ev) override {
    if (ev.warmup || collecting) return;
#if ADEQUA_CALLGRIND_REQUESTS
    // Collection must be off here (--collect-atstart=no and every block switches it off again).
    CALLGRIND_TOGGLE_COLLECT;
#endif
    collecting = true;
  }

  void on_block_end(const BlockEvent& ev) override {
    if (!collecting) return;
#if ADEQUA_CALLGRIND_REQUESTS
    CALLGRIND_TOGGLE_COLLECT;
    // The part's trigger reads "Client Request: block:<id>": the parser sums parts per block.
    const std::string label = "block:" + ev.block->id;
    CALLGRIND_DUMP_STATS_AT(label.c_str());
#else
    (void)ev;
#endif
    collecting = false;
  }
};

}  // namespace

bool callgrind_available() {
#if ADEQUA_CALLGRIND_REQUESTS
  return RUNNING_ON_VALGRIND != 0;
#else
  return false;
#endif
}

std::unique_ptr<Observer> make_callgrind_observer() { return std::make_unique<CallgrindToggle>(); }

}  // namespace adequa

// ---- Running a program under callgrind ---------------------------------------------------------


namespace adequa {

std::string find_valgrind(const std::string& given) {
  namespace fs = std::filesystem;
  if (!given.empty()) {
    if (::access(given.c_str(), X_OK) != 0)
      throw InputError("--valgrind " + given, "no executable file", "the path of the valgrind program");
    return given;
  }
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "";
  std::size_t start = 0;
  while (start <= p.size()) {
    std::size_t end = p.find(':', start);
    if (end == std::string::npos) end = p.size();
    fs::path cand = fs::path(end > start ? p.substr(start, end - start) : ".") / "valgrind";
    if (::access(cand.c_str(), X_OK) == 0) return cand.string();
    start = end + 1;
  }
  throw InputError("valgrind", "no valgrind on PATH", "valgrind 3.x installed (Debian: apt-get install valgrind) or --valgrind PATH");
}

std::string valgrind_version(const std::string& valgrind) {
  std::string cmd = "'" + valgrind + "' --version 2>/dev/null";
  std::FILE* f = ::popen(cmd.c_str(), "r");
  if (!f) return "";
  char buf[256] = {0};
  std::string out = std::fgets(buf, sizeof buf, f) ? buf : "";
  ::pclose(f);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

// Long enough for valgrind to stop between frames and write its partial dump, which a resumed
// profile reports (reliability_test: SigintDuringProfileMarksPartialAndResumeProfilesAgain).
constexpr auto kInterruptGrace = std::chrono::seconds(10);

CallgrindRunResult run_under_callgrind(const CallgrindLaunch& l) {
  CallgrindRunResult r;
  r.argv = {l.valgrind, "--tool=callgrind", "--cache-sim=yes", "--collect-atstart=no", "--combine-dumps=yes",
            "--callgrind-out-file=" + l.out_file.string()};
  if (!l.log_file.empty()) r.argv.push_back("--log-file=" + l.log_file.string());
  r.argv.insert(r.argv.end(), l.options.begin(), l.options.end());
  r.argv.insert(r.argv.end(), l.program.begin(), l.program.end());
  std::vector<char*> argv;
  for (auto& a : r.argv) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  // fork and exec rather than posix_spawn: the child gets its own process group (an interrupt
  // ends valgrind and everything it started) and is killed when adequa dies (PR_SET_PDEATHSIG:
  // a SIGKILLed `adequa profile` left valgrind running, issue 23). Between fork and exec only
  // async-signal-safe calls; an exec failure comes back through a close-on-exec pipe.
  const char* out_path = l.stdout_file.empty() ? nullptr : l.stdout_file.c_str();
  int err_pipe[2];
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe2: ") + std::strerror(errno));
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    ::close(err_pipe[0]);
    ::close(err_pipe[1]);
    throw std::runtime_error(std::string("fork: ") + std::strerror(e));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
    int e = 0;
    if (out_path) {
      const int fd = ::open(out_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd < 0 || ::dup2(fd, STDOUT_FILENO) < 0) e = errno;
      if (fd >= 0) ::close(fd);
    }
    if (e == 0) {
      ::execv(l.valgrind.c_str(), argv.data());
      e = errno;
    }
    ssize_t w = ::write(err_pipe[1], &e, sizeof e);
    (void)w;
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also here, so that kill(-pid) finds the group whichever runs first
  ::close(err_pipe[1]);
  int child_errno = 0;
  ssize_t n;
  while ((n = ::read(err_pipe[0], &child_errno, sizeof child_errno)) < 0 && errno == EINTR) {
  }
  ::close(err_pipe[0]);
  if (n > 0) {
    ::waitpid(pid, nullptr, 0);
    throw InputError(l.valgrind, std::string("a program that cannot be started (") + std::strerror(child_errno) + ")", "an executable valgrind");
  }
  // Poll rather than block, so that an interrupt sent to us alone (SIGTERM from a job manager,
  // SIGINT to our pid) is forwarded to the run under valgrind, which then stops between frames
  // and keeps what it completed.
  // A program that does not stop within kInterruptGrace of the forwarded SIGINT (one that hangs
  // under valgrind) is killed with its process group (issue 23: the profile never returned).
  int status = 0;
  bool forwarded = false, killed = false;
  std::chrono::steady_clock::time_point forwarded_at;
  while (true) {
    const pid_t w = ::waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
    if (interrupt_requested() && !forwarded) {
      ::kill(-pid, SIGINT);
      forwarded = true;
      forwarded_at = std::chrono::steady_clock::now();
    } else if (forwarded && !killed && std::chrono::steady_clock::now() - forwarded_at > kInterruptGrace) {
      ::kill(-pid, SIGKILL);
      killed = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  return r;
}

}  // namespace adequa
