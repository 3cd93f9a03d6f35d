// adequa — profile an algorithm, model the platform, search the mapping, run it, compare.
#include <algorithm>
#include <cstdio>

#include "harness/cli/command.hpp"
#include "harness/util/error.hpp"
#include "harness/util/signal.hpp"

namespace adequa::cli {

std::vector<std::pair<std::string, CommandFn>>& registered_commands() {
  static std::vector<std::pair<std::string, CommandFn>> cmds;
  return cmds;
}

CommandRegistrar::CommandRegistrar(const char* name, CommandFn fn) { registered_commands().emplace_back(name, fn); }

CLI::App* subcommand(CLI::App& app, const std::string& name, const std::string& description) {
  for (CLI::App* s : app.get_subcommands([](CLI::App*) { return true; }))
    if (s->get_name() == name) return s;
  CLI::App* s = app.add_subcommand(name, description);
  s->require_subcommand(0, 1);
  return s;
}

void print_json(const json& j) {
  std::string s = dump_pretty(j);
  std::fwrite(s.data(), 1, s.size(), stdout);
}

}  // namespace adequa::cli

int main(int argc, char** argv) {
  using namespace adequa;
  CLI::App app{"adequa — workload partitioning for heterogeneous embedded platforms.\n"
               "Profile an algorithm (callgrind), model the platform, search the mapping,\n"
               "run the mapping, compare prediction with measurement, print the tables."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "adequa 0.1.0");
  // Registration order must not depend on link order: sort by function name.
  auto cmds = cli::registered_commands();
  std::sort(cmds.begin(), cmds.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [name, fn] : cmds) fn(app);
  install_interrupt_handlers();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "adequa: error: %s\n", e.what());
    return 2;
  } catch (const Interrupted&) {
    std::fprintf(stderr, "adequa: interrupted; completed work was kept\n");
    return 130;
  } catch (const ResultFailure& e) {
    std::fprintf(stderr, "adequa: failed: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "adequa: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}
