#pragma once
// Flags shared by the commands that run an algorithm (run, profile, reproduce): which algorithm
// or graph, its preset and dataset, and the platform.
#include <memory>
#include <string>

#include "harness/cli/command.hpp"
#include "harness/exec/algorithm.hpp"
#include "harness/model/platform.hpp"

namespace adequa::cli {

struct AlgorithmArgs {
  std::string algorithm, graph, preset, dataset, compat, extractor;
  void add_to(CLI::App* app);
  // The algorithm named by --algorithm, or the synthetic workload of --graph FILE.
  std::unique_ptr<Algorithm> create() const;
  std::string name() const;  // algorithm name or graph file
  json provenance() const;
};

// --platform FILE, or this machine's default (cpu0, pool0 and, when the build has it, ocl0).
Platform load_platform(const std::string& path);

}  // namespace adequa::cli
