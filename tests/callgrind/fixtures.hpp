#pragma once
// Real callgrind fixtures made at test time: small purpose-built C++ programs are compiled with
// the system compiler and run under valgrind in a temporary folder (shared by all tests of one
// run of the binary, so each program is compiled and profiled once).
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace adequa::callgrind::testing {

// A folder under the system temp dir, removed at exit.
const std::filesystem::path& work_dir();
bool have_tools();  // c++, valgrind and callgrind_annotate all runnable

// Writes sources (name -> text) into work_dir()/<name>/, compiles them with `flags`, and returns
// the executable. Cached by name.
std::filesystem::path build_program(const std::string& name, const std::map<std::string, std::string>& sources, const std::string& flags = "-O1 -g");

// Runs exe under `valgrind --tool=callgrind <options>`; returns the output file base path.
// Cached by (exe, options, tag).
std::filesystem::path profile_program(const std::filesystem::path& exe, const std::string& options, const std::string& tag, const std::string& args = "");

// Runs a shell command; returns its exit code (stdout/stderr go to `log` when given).
int run(const std::string& cmd, std::string* out = nullptr);

// callgrind_annotate's exclusive cost of every function, keyed by "name [object]" and summed
// over the file:function entries it prints for the same function (it splits fi= code into
// separate entries). Event order: as printed in its header.
struct AnnotateResult {
  std::vector<std::string> events;
  std::map<std::string, std::vector<unsigned long long>> functions;
  std::vector<unsigned long long> totals;
};
AnnotateResult annotate(const std::filesystem::path& file);

}  // namespace adequa::callgrind::testing
