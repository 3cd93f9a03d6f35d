#pragma once
// The callgrind toggle: an Observer that switches callgrind's collection on when a block begins
// and off when it ends, on the thread that runs the block (the collection state is per thread,
// callgrind-format.md §9), then dumps a part named "block:<id>" so that every part of the output
// holds exactly one block invocation (§10). Run the program under
// `valgrind --tool=callgrind --collect-atstart=no --combine-dumps=yes`; harness code between
// blocks is then never collected. Outside valgrind the client requests are a few no-op
// instructions; without <valgrind/callgrind.h> at build time the observer does nothing.
#include <memory>
#include <filesystem>
#include <string>
#include <vector>

#include "harness/exec/observer.hpp"

namespace adequa {

// True when this build has valgrind's client requests and runs under valgrind now.
bool callgrind_available();

// The observer attached by `adequa run --callgrind`. Warm-up frames are not collected.
std::unique_ptr<Observer> make_callgrind_observer();

}  // namespace adequa

// ---- Running a program under callgrind (used by `adequa profile`) -----------------------------

namespace adequa {

// The valgrind executable: `given` when not empty (it must exist), else the first `valgrind` on
// PATH. InputError saying how to install it or name it (--valgrind PATH) when there is none.
std::string find_valgrind(const std::string& given);
// First line of `valgrind --version` ("valgrind-3.19.0"), "" when it cannot be run.
std::string valgrind_version(const std::string& valgrind);

struct CallgrindLaunch {
  std::string valgrind;                  // from find_valgrind
  std::vector<std::string> options;      // tool options beyond the fixed ones below
  std::vector<std::string> program;      // program and its arguments
  std::filesystem::path out_file;        // --callgrind-out-file (all parts combined)
  std::filesystem::path log_file;        // --log-file (valgrind's own messages)
  std::filesystem::path stdout_file;     // the program's standard output ("" = inherited)
};

struct CallgrindRunResult {
  int exit_code = 0;                     // the program's exit status (128 + signal when killed)
  std::vector<std::string> argv;         // the full command that ran
};

// Runs `valgrind --tool=callgrind --cache-sim=yes --collect-atstart=no --combine-dumps=yes
// --callgrind-out-file=F --log-file=L <options> <program...>` and waits for it. stderr is
// inherited (the program's progress bar stays visible); stdout too unless stdout_file is set.
CallgrindRunResult run_under_callgrind(const CallgrindLaunch& launch);

}  // namespace adequa
