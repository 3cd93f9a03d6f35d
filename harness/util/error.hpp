#pragma once
// Errors that carry their context. InputError is bad input or bad usage: the CLI turns it into
// exit code 2 and prints what() as one line; everything else is an internal failure (exit 1).
#include <stdexcept>
#include <string>

namespace adequa {

class InputError : public std::runtime_error {
 public:
  // where: a file, optionally with ":line" or a JSON key path ("graph.json: blocks[2].id").
  // found / expected: what was read and what should have been there.
  InputError(const std::string& where, const std::string& found, const std::string& expected);
  explicit InputError(const std::string& message);
};

// Thrown when the user interrupts (SIGINT/SIGTERM) a long operation; callers finish what they
// can keep (completed runs) and exit with 130.
class Interrupted : public std::runtime_error {
 public:
  Interrupted() : std::runtime_error("interrupted") {}
};

// Thrown when a command did its work but its results fail their own checks (a study's accuracy
// gate, a step that failed): everything was written and is marked; the CLI prints what() and
// exits 1 ("failed", not "internal error").
class ResultFailure : public std::runtime_error {
 public:
  explicit ResultFailure(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace adequa
