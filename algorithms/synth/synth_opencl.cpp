// The synthetic workload's OpenCL implementation: the same digest arithmetic as the CPU blocks
// (so every mapping gives the same bytes), the flops burnt and the bytes streamed on the device.
#ifdef ADEQUA_HAVE_OPENCL
#include <functional>

#include "algorithms/synth/synth_internal.hpp"
#include "harness/units/opencl.hpp"

namespace adequa::synth {
namespace {

const char* kSource = R"CLC(
ulong mix64(ulong h, ulong v) { h ^= v + 0x9e3779b97f4a7c15UL + (h << 6) + (h >> 2); return h; }

// One work-item: folds an input buffer's size and first and last words into the digest.
__kernel void fold(__global ulong* state, __global const ulong* in, ulong words, ulong bytes) {
  ulong h = mix64(state[0], bytes);
  if (words > 0) h = mix64(mix64(h, in[0]), in[words - 1]);
  state[0] = h;
}

__kernel void fill(__global ulong* out, __global const ulong* state, ulong words, ulong port_hash) {
  size_t i = get_global_id(0);
  if (i >= words) return;
  ulong v = mix64(state[0], port_hash);
  out[i] = (i == words - 1) ? mix64(v, 1UL) : v;
}

__kernel void burn(__global float* sink, ulong iters) {
  size_t i = get_global_id(0);
  float a0 = 1.0f + 0.001f * (float)i, a1 = a0 + 0.1f, a2 = a0 + 0.2f, a3 = a0 + 0.3f;
  for (ulong k = 0; k < iters; ++k) {
    a0 = a0 * 0.999999f + 1e-7f; a1 = a1 * 0.999999f + 1e-7f;
    a2 = a2 * 0.999999f + 1e-7f; a3 = a3 * 0.999999f + 1e-7f;
  }
  sink[i] = a0 + a1 + a2 + a3;
}

__kernel void stream(__global const ulong* data, __global ulong* partial, ulong words) {
  size_t i = get_global_id(0), n = get_global_size(0);
  ulong acc = 0;
  for (ulong k = i; k < words; k += n) acc += data[k];
  partial[i] = acc;
}
)CLC";

constexpr std::size_t kItems = 256;

class SynthOpenClBlock final : public BlockImpl {
 public:
  SynthOpenClBlock(const BlockSpec& spec, std::uint64_t seed, std::vector<std::pair<std::string, std::uint64_t>> outs,
                   std::atomic<std::uint64_t>* checksum)
      : outputs_(std::move(outs)), seed_(seed), checksum_(checksum) {
    flops_ = spec.params.value("flops", std::uint64_t(0));
    stream_ = spec.params.value("stream_bytes", std::uint64_t(0));
  }
  void prepare(BlockContext& ctx) override {
    auto& u = dynamic_cast<ocl::OpenClUnit&>(ctx.unit());
    u.program("synth", kSource);
    auto& memspace = ctx.unit().memory();
    memspace.allocate(state_, 8);
    memspace.allocate(dummy_, 8);
    memspace.allocate(sink_, kItems * sizeof(float));
    memspace.allocate(partial_, kItems * 8);
    // The streamed data lives on the device, filled like the CPU block's memory.
    Buffer host;
    host.host.assign(std::size_t(stream_ + 8), std::byte(seed_ & 0xff));
    host.bytes = host.host.size();
    memspace.copy_from_host(host, data_);
  }
  void process(BlockContext& ctx) override {
    auto& u = dynamic_cast<ocl::OpenClUnit&>(ctx.unit());
    std::uint64_t h = digest_seed(seed_, ctx.frame());
    ocl::check(clEnqueueWriteBuffer(u.queue(), ocl::mem(state_), CL_FALSE, 0, 8, &h, 0, nullptr, nullptr), "clEnqueueWriteBuffer");
    cl_kernel fold = u.kernel("synth", "fold");
    cl_mem st = ocl::mem(state_);
    for (const auto& in : ctx.inputs()) {
      const Buffer& b = *in.buffer;
      cl_mem m = b.bytes ? ocl::mem(b) : ocl::mem(dummy_);
      cl_ulong words = b.bytes / 8, bytes = b.bytes;
      ocl::set_args(fold, st, m, words, bytes);
      u.enqueue(fold, 1, 1);
    }
    if (flops_) {
      cl_kernel burn = u.kernel("synth", "burn");
      cl_mem s = ocl::mem(sink_);
      cl_ulong iters = flops_ / (8 * kItems);
      ocl::set_args(burn, s, iters);
      u.enqueue(burn, kItems);
    }
    if (stream_) {
      cl_kernel str = u.kernel("synth", "stream");
      cl_mem d = ocl::mem(data_), p = ocl::mem(partial_);
      cl_ulong words = stream_ / 8;
      ocl::set_args(str, d, p, words);
      u.enqueue(str, kItems);
    }
    cl_kernel fill = u.kernel("synth", "fill");
    for (const auto& [port, bytes] : outputs_) {
      Buffer& out = ctx.output(port, bytes);
      cl_ulong words = bytes / 8, ph = std::hash<std::string>{}(port);
      if (!words) continue;
      cl_mem o = ocl::mem(out);
      ocl::set_args(fill, o, st, words, ph);
      u.enqueue(fill, words);
    }
    if (outputs_.empty()) {
      std::uint64_t digest = 0;
      ocl::check(clEnqueueReadBuffer(u.queue(), st, CL_FALSE, 0, 8, &digest, 0, nullptr, nullptr), "clEnqueueReadBuffer");
      ctx.report_device_ns(u.finish_and_collect_ns());
      checksum_->fetch_xor(mix64(digest, std::uint64_t(ctx.frame())));
      return;
    }
    ctx.report_device_ns(u.finish_and_collect_ns());
  }

 private:
  std::vector<std::pair<std::string, std::uint64_t>> outputs_;
  std::uint64_t seed_, flops_ = 0, stream_ = 0;
  std::atomic<std::uint64_t>* checksum_;
  Buffer state_, dummy_, sink_, partial_, data_;
};

}  // namespace

std::unique_ptr<BlockImpl> make_opencl_block(const BlockSpec& spec, std::uint64_t seed,
                                             std::vector<std::pair<std::string, std::uint64_t>> outs,
                                             std::atomic<std::uint64_t>* checksum) {
  return std::make_unique<SynthOpenClBlock>(spec, seed, std::move(outs), checksum);
}

}  // namespace adequa::synth
#endif
