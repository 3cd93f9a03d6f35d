#pragma once
// Shared by the synthetic workload's CPU and OpenCL implementations.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "harness/exec/block.hpp"

namespace adequa::synth {

inline std::uint64_t mix64(std::uint64_t h, std::uint64_t v) {
  h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
  return h;
}
inline std::uint64_t digest_seed(std::uint64_t seed, std::int64_t frame) { return mix64(seed, std::uint64_t(frame)); }

#ifdef ADEQUA_HAVE_OPENCL
// checksum: where exit blocks (no outputs) fold their digest, XOR of mix64(digest, frame).
std::unique_ptr<BlockImpl> make_opencl_block(const BlockSpec& spec, std::uint64_t seed,
                                             std::vector<std::pair<std::string, std::uint64_t>> outs,
                                             std::atomic<std::uint64_t>* checksum);
#endif

}  // namespace adequa::synth
