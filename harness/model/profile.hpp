#pragma once
// The Profile noun: measured costs of each block. JSON: "format": "adequa.profile/1".
//   blocks: {"FB1": {"group": "Local view",
//                    "time_ms": {"cpu": {"mean": 1.2, "std": 0.1, "n": 100, ...}, "opencl": 0.4},
//                    "events": {"Ir": 123, "Dr": 45, ...},
//                    "functions": {"name": {"Ir": ..}}, "calls": 10, "activation": 1.0}}
//   meta: {command, valgrind, dataset, frames, machine, ...}
// A bare number under time_ms is the mean. Extra keys under a block are kept as read.
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "harness/util/json.hpp"
#include "harness/util/stats.hpp"

namespace adequa {

// The longest block time a profile may give (about 11.6 days a frame): times of 1.7e308 passed and
// summed to inf in the partitioner's model (issue 23).
inline constexpr double kMaxTimeMs = 1e9;

struct TimeEstimate {
  double mean = 0, std = 0;
  std::size_t n = 0;
  json detail = json::object();  // median, p95, min, max... when known
  bool estimated = false;        // derived (e.g. from instruction counts), not measured
};

struct BlockProfile {
  std::string group;
  std::map<std::string, TimeEstimate> time_ms;  // unit kind -> time
  std::map<std::string, std::uint64_t> events;  // callgrind events
  std::map<std::string, std::map<std::string, std::uint64_t>> functions;  // sub-function -> events
  std::uint64_t calls = 0;
  double activation = 1.0;
  bool io = false;  // harness I/O block (BlockSpec::io): outside Table I's shares
  json extra = json::object();
};

struct Profile {
  std::map<std::string, BlockProfile> blocks;
  std::vector<std::string> events;  // event names in order (callgrind)
  json meta = json::object();

  json to_json() const;
  static Profile from_json(const json& j, const std::string& where);
  static Profile load(const std::string& path);
  void save(const std::string& path) const;
};

}  // namespace adequa
