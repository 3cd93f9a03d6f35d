#include "harness/util/plot.hpp"

#include <cstdio>
#include <cstdlib>

#include "harness/util/fs.hpp"

namespace adequa {
namespace fs = std::filesystem;

fs::path source_dir() {
  if (const char* h = std::getenv("ADEQUA_HOME"); h && *h) return h;
  return ADEQUA_SOURCE_DIR;
}

static std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "'\\''";
    else out += c;
  }
  return out + "'";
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
  std::string cmd = shell_quote(python) + " " + shell_quote(py.string()) + " " + shell_quote(data_path.string()) + " " + shell_quote(tmp.string());
  int rc = std::system(cmd.c_str());
  std::error_code ec;
  fs::remove(data_path, ec);
  if (rc != 0 || !fs::exists(tmp)) {
    fs::remove(tmp, ec);
    std::fprintf(stderr, "adequa: plot %s failed (python3 with matplotlib needed); %s not drawn\n", script.c_str(), png.c_str());
    return false;
  }
  fs::rename(tmp, png, ec);
  return !ec;
}

}  // namespace adequa
