#pragma once
// The synthetic workload: random layered DAGs whose blocks do calibrated work — a fixed number
// of floating-point operations and a fixed number of bytes streamed from memory — and emit their
// declared edge sizes. It is the executor's first client and the partitioner's test material.
#include <atomic>
#include <cstdint>
#include <memory>

#include "harness/exec/algorithm.hpp"

namespace adequa::synth {

// Bounds of the generator's options: about 50 s of generation at the most blocks, flops and bytes
// well within a graph file's 2^53.
inline constexpr int kMaxSynthBlocks = 100000;
inline constexpr double kMaxSynthMflop = 1e6;
inline constexpr double kMaxSynthStreamMib = 1 << 20;
inline constexpr std::uint64_t kMaxSynthEdgeBytes = std::uint64_t(1) << 40;

struct SynthOptions {
  int blocks = 8;
  std::uint64_t seed = 1;
  double max_mflop = 2.0;        // per block per frame, drawn in [0.05, max] × 1e6 flops
  double max_stream_mib = 4.0;   // bytes streamed per block per frame, drawn in [0, max] MiB
  std::uint64_t max_edge_bytes = 1 << 20;
  int max_fan_in = 3;
};

// A random layered DAG: about sqrt(N) layers, every block of layer k > 0 fed by 1..max_fan_in
// blocks of earlier layers. Block params: {"flops": n, "stream_bytes": n}; kinds cpu, cpu_pool, opencl.
// Deterministic for a seed.
Graph make_synthetic_graph(const SynthOptions& o);

// A block's known cost in µs of wall time on a unit kind: params "spin_us" as a number (every kind)
// or {"cpu": 2000, "cpu_pool": 500} (0 for a kind not named); the cpu and cpu_pool blocks busy-wait until that
// much time has passed since it started (tests of the partitioner's model, `adequa validate`).
double spin_us(const json& params, const std::string& kind);

// Runs any graph whose blocks carry "flops" / "stream_bytes" / "spin_us" params (missing = 0). Outputs are a
// deterministic function of the inputs, block id and frame, so every mapping gives the same
// bytes; summary()'s "output_checksum" folds (order-independently) the digests that reach the
// exit blocks over the last run, so runs under different mappings can be compared.
class SynthAlgorithm final : public Algorithm {
 public:
  // file: where the graph was read, for messages ("" = the graph's name).
  explicit SynthAlgorithm(Graph g, const std::string& file = "");
  const Graph& graph() const override { return graph_; }
  std::int64_t frames_available() const override { return -1; }
  void begin_run(int run) override;
  std::unique_ptr<BlockImpl> make_block(const BlockSpec& block, Unit& unit) override;
  json summary() const override;
  std::optional<Mapping> accel_mapping(const Platform& p) const override;

 private:
  Graph graph_;
  std::shared_ptr<std::atomic<std::uint64_t>> checksum_ = std::make_shared<std::atomic<std::uint64_t>>(0);
};

// Flat kernels, exposed for the benchmark: 2·n flops of fused multiply-add on a small register
// set, and a streaming read of `bytes` from a buffer of that size.
double burn_flops(std::uint64_t flops, double seed);
std::uint64_t stream_bytes(const std::uint8_t* data, std::size_t bytes);

}  // namespace adequa::synth
