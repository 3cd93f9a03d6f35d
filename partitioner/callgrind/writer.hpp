#pragma once
// Writes a cost table back as a one-part callgrind file (format version 1, uncompressed names,
// `positions: line` with every cost at line 0): the function-level sum of many parts, which
// callgrind_annotate and KCachegrind open directly (annotate reads one part per file).
#include <string>

#include "partitioner/callgrind/parser.hpp"

namespace adequa::callgrind {

// Self costs per function and one call line per edge (recursion self-edges are left out: their
// cost is already in the function's self cost, §8). totals: equals Σ self.
std::string to_callgrind_text(const CostTable& t, const std::string& cmd, const std::string& trigger);

}  // namespace adequa::callgrind
