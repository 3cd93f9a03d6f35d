#pragma once
// `adequa profile` as a library call (moved out of harness/cli/cmd_profile.cpp so that
// `adequa reproduce` profiles through the same code): runs `<this program> run ... --callgrind`
// under valgrind's callgrind, parses the output and writes profile.json, table1.md/csv and the
// raw callgrind files. Interruption-safe: SIGINT/SIGTERM is forwarded to the profiled run; the
// partial callgrind output is kept as callgrind.out.partial with status.json "partial", and no
// profile.json is written from it. --resume keeps a complete profile made with the same inputs.
#include <filesystem>
#include <string>

#include "harness/model/profile.hpp"

namespace adequa::report {

struct ProfileRequest {
  // What to run: exactly one of algorithm / graph (the flags of `adequa run`).
  std::string algorithm, graph, preset, dataset, compat, extractor, platform;
  std::string mode = "cpu";
  std::int64_t frames = 100, warmup = 0;
  std::filesystem::path out;
  std::string valgrind;              // "" = valgrind on PATH
  std::filesystem::path program;     // the adequa binary ("" = this process's executable)
  bool separate_threads = false;
  bool resume = false;               // keep a complete profile.json made with the same inputs
  std::string name() const { return algorithm.empty() ? graph : algorithm; }
};

struct ProfileResult {
  Profile profile;
  std::filesystem::path profile_file, raw_file;
  std::size_t parts = 0;
  bool reused = false;  // --resume found a complete profile
};

// Throws InputError for bad requests (no --out, no valgrind, ...), Interrupted after an
// interruption (status.json says "partial"), std::runtime_error when the profiled run fails.
ProfileResult profile_under_callgrind(const ProfileRequest& r);

// Table I files from a profile: profile.json, table1.md, table1.csv in dir.
void write_table1_outputs(const Profile& p, const std::filesystem::path& dir, const std::string& title);

}  // namespace adequa::report
