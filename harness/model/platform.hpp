#pragma once
// The Platform noun: processing units, the memory space each one reads, links between memory
// spaces (per direction), power figures. JSON: "format": "adequa.platform/1".
//   units: [{"id": "cpu0", "kind": "cpu", "memory": "host", "threads": 1,
//            "power_w": {"active": 15, "idle": 3}, "device": {"platform": 0, "device": "pthread"}}]
//   links: [{"from": "host", "to": "gpu", "latency_us": 10, "bandwidth_gbps": 6.0}]
// bandwidth_gbps is in gigabytes (1e9 bytes) per second.
#include <optional>
#include <string>
#include <vector>

#include "harness/util/json.hpp"

namespace adequa {

// Bounds of a platform's numbers (issue 23): a bandwidth of 1e-320 passed "> 0" and made every
// transfer time inf; threads of 4294967297 wrapped to 1.
inline constexpr int kMaxThreads = 4096;
inline constexpr double kMinBandwidthGbps = 1e-9;  // 1 byte/s
inline constexpr double kMaxBandwidthGbps = 1e9;
inline constexpr double kMaxLatencyUs = 1e9;       // 1000 s

struct UnitSpec {
  std::string id, kind, memory;
  int threads = 1;                 // worker threads (cpu_pool)
  double power_active_w = 0, power_idle_w = 0;
  json device = json::object();    // device selection for accelerator units (opencl: platform/device name or index)
};

struct LinkSpec {
  std::string from, to;  // memory spaces
  double latency_us = 0, bandwidth_gbps = 0;
};

class Platform {
 public:
  std::string name;
  std::vector<UnitSpec> units;
  std::vector<LinkSpec> links;
  json extra = json::object();  // calibration data and notes, kept as read

  const UnitSpec* find_unit(const std::string& id) const;
  const UnitSpec& unit(const std::string& id) const;  // InputError when absent
  const LinkSpec* link(const std::string& from_space, const std::string& to_space) const;
  std::vector<std::string> memory_spaces() const;
  // 0 inside one space; latency + bytes / bandwidth across spaces. Throws when no link exists.
  double transfer_ms(const std::string& from_space, const std::string& to_space, std::uint64_t bytes) const;
  // First unit of a kind, if any.
  const UnitSpec* first_of_kind(const std::string& kind) const;

  // Duplicate ids, unknown kinds are allowed (future units); a memory space with no link to the
  // others, negative figures, zero bandwidth are errors.
  void validate(const std::string& where = "platform") const;

  json to_json() const;
  static Platform from_json(const json& j, const std::string& where);
  static Platform load(const std::string& path);
  void save(const std::string& path) const;

  // This machine as the executor sees it without a platform file: one host thread "cpu0", a pool
  // "pool0" of hardware_concurrency threads, and, when an OpenCL device is present, "ocl0".
  static Platform local_default(bool with_opencl);
};

}  // namespace adequa
