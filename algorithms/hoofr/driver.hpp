#pragma once
// A minimal in-process runner of an Algorithm's graph: every block on one unit of the given kind,
// blocks in topological order, delayed edges carried to later frames. It exists so that the HOOFR
// tests and benchmark can run the whole graph without the executor; `adequa run` uses the real
// executor.
#include <cstdint>
#include <functional>
#include <string>

#include "harness/exec/algorithm.hpp"

namespace adequa::hoofr {

struct DriverOptions {
  std::string kind = "cpu";  // "cpu" or "cpu_pool"
  int threads = 2;           // for cpu_pool
  std::int64_t frames = -1;  // -1: all
  // Called after every frame with the frame index (benchmarks time whole frames with it).
  std::function<void(std::int64_t)> on_frame;
};

void run_graph_inline(Algorithm& alg, const DriverOptions& opts, int run = 0);

}  // namespace adequa::hoofr
