#pragma once
// `adequa calibrate`: measures this machine's links between memory spaces and writes a platform
// file for the partitioner. Host -> device and device -> host copies over sizes from 64 B to
// 64 MiB (median of repeats per size), fitted by least squares to t = latency + bytes / bandwidth
// per direction; the kernel launch overhead (an empty kernel, enqueue to finish).
#include <functional>
#include <string>

#include "harness/model/platform.hpp"

namespace adequa {

struct CalibrationOptions {
  json device = json::object();    // OpenCL selection {"platform", "device"}
  int repeats = 9;                 // per size
  std::size_t max_bytes = 64u << 20;
  std::function<void(const std::string&)> on_step;  // progress
};

// cpu0 (1 thread), pool0 (all hardware threads) and, when an OpenCL device is present, ocl0 with
// measured links; "calibration" holds the raw medians and the fit. Without OpenCL, a CPU-only
// platform (and the reason in "calibration.note").
Platform calibrate_local(const CalibrationOptions& o);

}  // namespace adequa
