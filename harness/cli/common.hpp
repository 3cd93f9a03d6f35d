#pragma once
// Flags shared by the commands that run an algorithm (run, profile, reproduce): which algorithm
// or graph, its preset and dataset, and the platform.
#include <cstdint>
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
  // graph_only: the caller needs only its graph (`graph show`), which some algorithms can give
  // without a dataset.
  std::unique_ptr<Algorithm> create(bool graph_only = false) const;
  std::string name() const;  // algorithm name or graph file
  json provenance() const;
};

// A seed flag read as text: CLI11 turns "-1" into the unsigned 2^64 - 1 without a word (issue 23).
// InputError naming the flag for anything but a decimal integer in [0, 2^64 - 1].
std::uint64_t parse_seed(const std::string& flag, const std::string& text);

// --platform FILE, or this machine's default (cpu0, pool0 and, when the build has it, ocl0).
Platform load_platform(const std::string& path);

}  // namespace adequa::cli
