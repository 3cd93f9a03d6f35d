// The bad-input catalogue: every malformed file or folder of tests/bad_inputs/files, the command
// that reads it, the exit code and the message it must give — and no output file left behind,
// neither at the --out path nor next to the inputs.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;

namespace {
std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
  return s;
}

// Every path under dir with its size: a command that wrote beside its input changes this.
std::map<std::string, std::uintmax_t> tree(const fs::path& dir) {
  std::map<std::string, std::uintmax_t> t;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    t[e.path().string()] = e.is_regular_file() ? e.file_size() : 0;
  return t;
}
// The inputs of the cases with "make": too large, too deep or not a regular file to keep in git.
void make_input(const std::string& recipe, const fs::path& path) {
  std::istringstream in(recipe);
  std::string kind;
  long long n = 0;
  in >> kind >> n;
  fs::remove(path);
  if (kind == "fifo") {
    ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0) << path;
    return;
  }
  if (kind == "sparse") {
    { std::ofstream(path, std::ios::binary) << "{"; }
    fs::resize_file(path, std::uintmax_t(n));
    return;
  }
  std::ofstream out(path, std::ios::binary);
  if (kind == "chain-cycle") {
    out << R"({"format": "adequa.graph/1", "blocks": [)";
    for (long long i = 0; i < n; ++i) out << (i ? ", " : "") << R"({"id": "B)" << i << R"(", "kinds": ["cpu"]})";
    out << R"(], "edges": [)";
    for (long long i = 0; i < n; ++i)
      out << (i ? ", " : "") << R"({"from": "B)" << i << R"(", "to": "B)" << (i + 1) % n << R"(", "bytes": 8})";
    out << "]}\n";
  } else if (kind == "deep-graph" || kind == "deep-platform") {
    out << (kind == "deep-graph" ? R"({"format": "adequa.graph/1", "blocks": [{"id": "A", "kinds": ["cpu"], "params": {"x": )"
                                 : R"({"format": "adequa.platform/1", "units": [{"id": "cpu0", "kind": "cpu", "memory": "host", "device": )");
    out << std::string(std::size_t(n), '[') << std::string(std::size_t(n), ']');
    out << (kind == "deep-graph" ? R"(}}], "edges": []})" : R"(}], "links": []})") << "\n";
  } else {
    FAIL() << "unknown make recipe " << recipe;
  }
}
}  // namespace

TEST(BadInputs, EveryCatalogueEntryExitsWithItsCodeAndMessageAndWritesNothing) {
  fs::path here = fs::path(ADEQUA_SOURCE_DIR) / "tests" / "bad_inputs";
  fs::path files = here / "files";
  adequa::json cat = adequa::load_json_file(here / "catalogue.json");
  fs::path tmp = fs::temp_directory_path() / ("adequa_bad_" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  auto before = tree(files);
  int n = 0;
  std::set<std::string> formats;
  for (const auto& c : cat["cases"]) {
    fs::path file = files / c["file"].get<std::string>();
    if (c.contains("make")) {
      file = tmp / c["file"].get<std::string>();
      make_input(c["make"].get<std::string>(), file);
    }
    ASSERT_TRUE(fs::exists(fs::symlink_status(file))) << file;
    fs::path out = tmp / ("out" + std::to_string(n++));
    std::string args = c["args"].get<std::string>();
    for (const auto& [key, value] : std::vector<std::pair<std::string, fs::path>>{
             {"{file}", file}, {"{out}", out}, {"{files}", files}, {"{graph}", files / "ok_graph.json"},
             {"{platform}", files / "ok_platform.json"}, {"{profile}", files / "ok_profile.json"}})
      args = replace_all(args, key, value.string());
    fs::path err = tmp / "stderr.txt";
    std::string cmd = std::string(ADEQUA_BINARY) + " " + args + " >/dev/null 2>" + err.string();
    int rc = std::system(cmd.c_str());
    int code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    std::string msg = adequa::read_text_file(err);
    SCOPED_TRACE(c["file"].get<std::string>() + ": adequa " + c["args"].get<std::string>());
    EXPECT_EQ(code, c["exit"].get<int>()) << msg;
    EXPECT_NE(msg.find(c["message"].get<std::string>()), std::string::npos) << msg;
    EXPECT_EQ(std::count(msg.begin(), msg.end(), '\n'), c.value("lines", 1)) << "message lines: " << msg;
    EXPECT_FALSE(fs::exists(out)) << "output written for bad input";
    formats.insert(c["format"].get<std::string>());
  }
  EXPECT_GE(n, 40);
  // Every format the project reads has cases.
  for (const char* f : {"graph", "platform", "profile", "mapping", "callgrind", "kitti-calib", "kitti-times", "kitti-poses",
                        "odometry-csv", "stg", "preset", "cli"})
    EXPECT_TRUE(formats.count(f)) << "no case for " << f;
  EXPECT_EQ(tree(files), before) << "a command wrote into tests/bad_inputs/files";
  fs::remove_all(tmp);
}
