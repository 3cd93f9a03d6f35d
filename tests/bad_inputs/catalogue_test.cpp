// The bad-input catalogue: every malformed file of tests/bad_inputs/files, the command that reads
// it, the exit code and the message it must give — and no output file left behind.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>

#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace fs = std::filesystem;

namespace {
std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
  return s;
}
}  // namespace

TEST(BadInputs, EveryCatalogueEntryExitsWithItsCodeAndMessageAndWritesNothing) {
  fs::path here = fs::path(ADEQUA_SOURCE_DIR) / "tests" / "bad_inputs";
  adequa::json cat = adequa::load_json_file(here / "catalogue.json");
  fs::path tmp = fs::temp_directory_path() / ("adequa_bad_" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  int n = 0;
  for (const auto& c : cat["cases"]) {
    fs::path file = here / "files" / c["file"].get<std::string>();
    ASSERT_TRUE(fs::exists(file)) << file;
    fs::path out = tmp / ("out" + std::to_string(n++));
    std::string args = replace_all(c["args"].get<std::string>(), "{file}", file.string());
    args = replace_all(args, "{out}", out.string());
    args = replace_all(args, "{graph}", (here / "files" / "ok_graph.json").string());
    fs::path err = tmp / "stderr.txt";
    std::string cmd = std::string(ADEQUA_BINARY) + " " + args + " >/dev/null 2>" + err.string();
    int rc = std::system(cmd.c_str());
    int code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    std::string msg = adequa::read_text_file(err);
    SCOPED_TRACE(c["file"].get<std::string>() + ": adequa " + c["args"].get<std::string>());
    EXPECT_EQ(code, c["exit"].get<int>()) << msg;
    EXPECT_NE(msg.find(c["message"].get<std::string>()), std::string::npos) << msg;
    EXPECT_EQ(std::count(msg.begin(), msg.end(), '\n'), 1) << "one message line: " << msg;
    EXPECT_FALSE(fs::exists(out)) << "output written for bad input";
  }
  EXPECT_GE(n, 30);
  fs::remove_all(tmp);
}
