#pragma once
// The `adequa` command: each harness/cli/*.cpp file registers its own subcommands with
// ADEQUA_COMMANDS(function); main() builds the CLI11 app from every registered function, so a
// new subcommand never edits a shared file. The CLI parses flags and calls libraries, nothing more.
#include <CLI/CLI.hpp>
#include <functional>
#include <iostream>
#include <string>

#include "harness/util/json.hpp"

namespace adequa::cli {

using CommandFn = void (*)(CLI::App& app);

struct CommandRegistrar {
  CommandRegistrar(const char* name, CommandFn fn);
};
std::vector<std::pair<std::string, CommandFn>>& registered_commands();

// The subcommand `name` of app, created on first use (several files add to `graph`, `hoofr`...).
CLI::App* subcommand(CLI::App& app, const std::string& name, const std::string& description);

// Prints a JSON result on stdout (for --json).
void print_json(const json& j);

}  // namespace adequa::cli

#define ADEQUA_CLI_CAT2(a, b) a##b
#define ADEQUA_CLI_CAT(a, b) ADEQUA_CLI_CAT2(a, b)
#define ADEQUA_COMMANDS(fn) \
  static ::adequa::cli::CommandRegistrar ADEQUA_CLI_CAT(adequa_cmd_, __LINE__)(#fn, fn)
