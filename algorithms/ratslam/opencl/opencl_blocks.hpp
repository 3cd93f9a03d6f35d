#pragma once
// RatSLAM's `opencl` block implementations (issue 8): FB1 ... FB5 on an OpenCL unit,
// over the engines of device_blocks.hpp. Kernels are built and every kernel is run once on dummy
// data in prepare(), before the first (timed) frame; device time from profiling events is
// reported per block beside the host wall time.
#include <memory>
#include <string>

#include "algorithms/ratslam/params.hpp"
#include "harness/exec/block.hpp"

namespace adequa::ratslam {

// The blocks that have an opencl implementation in this build (none without OpenCL).
bool has_opencl_block(const std::string& id);
// A fresh opencl implementation of block `id`; InputError for a block without one.
std::unique_ptr<BlockImpl> make_opencl_block(const std::string& id, const Config& c);

}  // namespace adequa::ratslam
