#include "harness/util/plot.hpp"

#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "harness/util/fs.hpp"

namespace adequa {
namespace fs = std::filesystem;

fs::path source_dir() {
  if (const char* h = std::getenv("ADEQUA_HOME"); h && *h) return h;
  return ADEQUA_SOURCE_DIR;
}

extern "C" char** environ;

// Runs argv[0] (looked up on the PATH) and waits. Not std::system: it ignores SIGINT and SIGQUIT
// in the caller while the child runs, so a Ctrl-C during a plot was lost to the harness.
static int spawn_and_wait(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawnp(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;  // interrupted by our own handler: keep waiting for the child
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool run_plot(const std::string& script, const json& data, const fs::path& png) {
  fs::path py = source_dir() / "scripts" / "plots" / (script + ".py");
  if (!fs::exists(py)) {
    std::fprintf(stderr, "adequa: plot script %s not found; %s not drawn\n", py.c_str(), png.c_str());
    return false;
  }
  fs::path data_path = png;
  data_path += ".data.json";
  fs::path tmp = png;
  tmp += ".tmp.png";
  write_file_atomic(data_path, data.dump());
  // Debian's interpreter first: python3-matplotlib is installed for /usr/bin/python3, and a
  // python3 earlier on the PATH (pyenv, a virtualenv) may lack it. $ADEQUA_PYTHON overrides.
  std::string python = "python3";
  if (const char* e = std::getenv("ADEQUA_PYTHON"); e && *e)
    python = e;
  else if (fs::exists("/usr/bin/python3"))
    python = "/usr/bin/python3";
  int rc = spawn_and_wait({python, py.string(), data_path.string(), tmp.string()});
  std::error_code ec;
  fs::remove(data_path, ec);
  if (rc != 0 || !fs::exists(tmp)) {
    fs::remove(tmp, ec);
    std::fprintf(stderr, "adequa: plot %s failed (python3 with matplotlib needed); %s not drawn\n", script.c_str(), png.c_str());
    return false;
  }
  fs::rename(tmp, png, ec);
  if (ec) {
    std::fprintf(stderr, "adequa: plot %s could not be moved into place (%s); %s not drawn\n", script.c_str(), ec.message().c_str(), png.c_str());
    std::error_code ec2;
    fs::remove(tmp, ec2);
    return false;
  }
  return true;
}

}  // namespace adequa
