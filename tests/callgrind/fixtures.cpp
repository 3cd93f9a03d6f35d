#include "tests/callgrind/fixtures.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <regex>
#include <sstream>

namespace adequa::callgrind::testing {

namespace fs = std::filesystem;

namespace {
struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("adequa-callgrind-test-" + std::to_string(::getpid()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    if (!std::getenv("ADEQUA_KEEP_FIXTURES")) fs::remove_all(path, ec);
  }
};
std::mutex mu;
std::map<std::string, fs::path> cache;
}  // namespace

const fs::path& work_dir() {
  static TempDir d;
  return d.path;
}

int run(const std::string& cmd, std::string* out) {
  if (!out) return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0 ? 0 : 1;
  std::FILE* f = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!f) return -1;
  char buf[65536];
  std::size_t n;
  out->clear();
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out->append(buf, n);
  int st = ::pclose(f);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

bool have_tools() {
  static const bool ok = run("c++ --version") == 0 && run("valgrind --version") == 0 && run("command -v callgrind_annotate") == 0;
  return ok;
}

fs::path build_program(const std::string& name, const std::map<std::string, std::string>& sources, const std::string& flags) {
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find("build:" + name);
  if (it != cache.end()) return it->second;
  fs::path dir = work_dir() / name;
  fs::create_directories(dir);
  std::string cpp;
  for (const auto& [file, text] : sources) {
    std::ofstream(dir / file) << text;
    if (file.size() > 4 && file.substr(file.size() - 4) == ".cpp") cpp += " '" + (dir / file).string() + "'";
  }
  fs::path exe = dir / name;
  std::string log;
  std::string cmd = "c++ -std=c++17 " + flags + " -pthread -I'" + dir.string() + "'" + cpp + " -o '" + exe.string() + "'";
  if (run(cmd, &log) != 0) throw std::runtime_error("fixture build failed: " + cmd + "\n" + log);
  cache["build:" + name] = exe;
  return exe;
}

fs::path profile_program(const fs::path& exe, const std::string& options, const std::string& tag, const std::string& args) {
  std::lock_guard<std::mutex> lock(mu);
  std::string key = "profile:" + exe.string() + "|" + options + "|" + tag + "|" + args;
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  fs::path out = exe.parent_path() / ("cg." + tag + ".out");
  std::string log;
  std::string cmd = "cd '" + exe.parent_path().string() + "' && valgrind --tool=callgrind " + options + " --callgrind-out-file='" + out.string() + "' '" +
                    exe.string() + "' " + args;
  if (run(cmd, &log) != 0) throw std::runtime_error("valgrind failed: " + cmd + "\n" + log);
  cache[key] = out;
  return out;
}

AnnotateResult annotate(const fs::path& file) {
  std::string text;
  std::string cmd = "callgrind_annotate --threshold=100 --auto=no --show-percs=no --inclusive=no '" + file.string() + "'";
  if (run(cmd, &text) != 0) throw std::runtime_error("callgrind_annotate failed: " + cmd + "\n" + text);
  AnnotateResult r;
  std::istringstream in(text);
  std::string line;
  bool table = false;
  auto number = [](const std::string& tok, unsigned long long& v) {
    if (tok == ".") {
      v = 0;
      return true;
    }
    std::string d;
    for (char c : tok)
      if (c != ',') d += c;
    if (d.empty() || d.find_first_not_of("0123456789") != std::string::npos) return false;
    v = std::stoull(d);
    return true;
  };
  while (std::getline(in, line)) {
    if (line.rfind("Events shown:", 0) == 0) {
      std::istringstream ev(line.substr(13));
      for (std::string e; ev >> e;) r.events.push_back(e);
      continue;
    }
    if (line.find("file:function") != std::string::npos) {
      table = true;
      continue;
    }
    if (line.find("PROGRAM TOTALS") != std::string::npos) {
      std::istringstream ls(line);
      std::string tok;
      unsigned long long v;
      while (ls >> tok && number(tok, v)) r.totals.push_back(v);
      continue;
    }
    if (!table || line.empty() || line[0] == '-') continue;
    // "<n> <n> ... <n>  file:function [object]": as many numbers as events, then the name.
    std::size_t pos = 0;
    std::vector<unsigned long long> costs;
    for (std::size_t e = 0; e < r.events.size(); ++e) {
      while (pos < line.size() && line[pos] == ' ') ++pos;
      std::size_t end = line.find(' ', pos);
      unsigned long long v;
      if (end == std::string::npos || !number(line.substr(pos, end - pos), v)) break;
      costs.push_back(v);
      pos = end;
    }
    if (costs.size() != r.events.size()) continue;
    while (pos < line.size() && line[pos] == ' ') ++pos;
    std::string rest = line.substr(pos);
    std::string object;
    if (!rest.empty() && rest.back() == ']') {
      auto k = rest.rfind(" [");
      object = rest.substr(k + 2, rest.size() - k - 3);
      rest = rest.substr(0, k);
    }
    // file:function — the file never contains ':' followed by the function in our fixtures'
    // paths; split at the first ':'.
    auto c = rest.find(':');
    std::string fn = c == std::string::npos ? rest : rest.substr(c + 1);
    auto& acc = r.functions[fn + " [" + object + "]"];
    if (acc.empty()) acc.assign(costs.size(), 0);
    for (std::size_t i = 0; i < costs.size(); ++i) acc[i] += costs[i];
  }
  return r;
}

}  // namespace adequa::callgrind::testing
