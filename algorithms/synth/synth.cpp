#include "algorithms/synth/synth.hpp"

#include "algorithms/synth/synth_internal.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <random>

#include <unistd.h>

#include <fmt/format.h>

#include "harness/util/error.hpp"
#include "harness/util/signal.hpp"

namespace adequa::synth {

Graph make_synthetic_graph(const SynthOptions& o) {
  // Every option within the bounds a graph file may hold (issue 23: --max-mflop nan or 1e300 wrote
  // flops of 2^63 or 0).
  if (o.blocks < 1 || o.blocks > kMaxSynthBlocks) throw InputError("--blocks", std::to_string(o.blocks), fmt::format("a block count in [1, {}]", kMaxSynthBlocks));
  if (!(o.max_mflop > 0 && o.max_mflop <= kMaxSynthMflop))
    throw InputError("--max-mflop", fmt::format("{}", o.max_mflop), fmt::format("MFLOP per block in (0, {}]", kMaxSynthMflop));
  if (!(o.max_stream_mib >= 0 && o.max_stream_mib <= kMaxSynthStreamMib))
    throw InputError("--max-stream-mib", fmt::format("{}", o.max_stream_mib), fmt::format("MiB per block in [0, {}]", kMaxSynthStreamMib));
  if (o.max_edge_bytes > kMaxSynthEdgeBytes)
    throw InputError("--max-edge-bytes", std::to_string(o.max_edge_bytes), fmt::format("bytes per edge in [0, {}]", kMaxSynthEdgeBytes));
  if (o.max_fan_in < 1) throw InputError("max_fan_in", std::to_string(o.max_fan_in), "at least 1");
  std::mt19937_64 rng(o.seed);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  auto pick = [&](std::size_t n) { return std::size_t(std::uniform_int_distribution<std::size_t>(0, n - 1)(rng)); };
  Graph g;
  g.name = fmt::format("synth-{}-{}", o.blocks, o.seed);
  int layers = std::max(1, int(std::lround(std::sqrt(double(o.blocks)))));
  std::vector<int> layer_of(std::size_t(o.blocks));
  for (int i = 0; i < o.blocks; ++i) layer_of[std::size_t(i)] = std::min(layers - 1, i * layers / std::max(1, o.blocks));
  for (int i = 0; i < o.blocks; ++i) {
    if (i % 1024 == 0) check_interrupt();
    BlockSpec b;
    b.id = fmt::format("B{}", i);
    b.group = fmt::format("layer {}", layer_of[std::size_t(i)]);
    b.kinds = {"cpu", "cpu_pool", "opencl"};
    b.params = {{"flops", std::uint64_t(uni(0.05, o.max_mflop) * 1e6)},
                {"stream_bytes", std::uint64_t(uni(0.0, o.max_stream_mib) * double(1 << 20))}};
    g.add_block(b);
  }
  std::vector<std::uint64_t> out_bytes(std::size_t(o.blocks));
  for (auto& b : out_bytes) {
    b = 64 + std::uint64_t(uni(0, double(o.max_edge_bytes)));
    b -= b % 8;
  }
  for (int i = 0; i < o.blocks; ++i) {
    if (i % 64 == 0) check_interrupt();
    int li = layer_of[std::size_t(i)];
    if (li == 0) continue;
    std::vector<int> earlier;
    for (int j = 0; j < i; ++j)
      if (layer_of[std::size_t(j)] < li) earlier.push_back(j);
    int fan = 1 + int(pick(std::size_t(std::min<int>(o.max_fan_in, int(earlier.size())))));
    std::shuffle(earlier.begin(), earlier.end(), rng);
    // Keep the graph layered: the first producer comes from the layer just before.
    std::stable_partition(earlier.begin(), earlier.end(), [&](int j) { return layer_of[std::size_t(j)] == li - 1; });
    for (int k = 0; k < fan; ++k) {
      int j = earlier[std::size_t(k)];
      // One output buffer per block: every edge leaving it carries the same bytes.
      g.connect(g.blocks[std::size_t(j)].id, "out", g.blocks[std::size_t(i)].id, fmt::format("in{}", k), out_bytes[std::size_t(j)]);
    }
  }
  g.validate(g.name);
  return g;
}

double burn_flops(std::uint64_t flops, double seed) {
  // Eight independent accumulators so the loop runs at the FMA throughput, not its latency.
  double a[8];
  for (int k = 0; k < 8; ++k) a[k] = seed + 0.1 * k;
  const double m = 0.999999, c = 1e-7;
  std::uint64_t iters = flops / 16;  // 8 accumulators × 2 flops
  for (std::uint64_t i = 0; i < iters; ++i)
    for (int k = 0; k < 8; ++k) a[k] = a[k] * m + c;
  double s = 0;
  for (double x : a) s += x;
  return s;
}

std::uint64_t stream_bytes(const std::uint8_t* data, std::size_t bytes) {
  std::uint64_t acc = 0;
  std::size_t words = bytes / 8;
  const std::uint64_t* w = reinterpret_cast<const std::uint64_t*>(data);
  for (std::size_t i = 0; i < words; ++i) acc += w[i];
  return acc;
}

double spin_us(const json& params, const std::string& kind) {
  if (!params.contains("spin_us")) return 0;
  const json& s = params["spin_us"];
  if (s.is_number()) return s.get<double>();
  if (s.is_object()) return s.value(kind, 0.0);
  return 0;
}

namespace {

using synth::mix64;
std::uint64_t mix(std::uint64_t h, std::uint64_t v) { return mix64(h, v); }

class SynthBlock final : public BlockImpl {
 public:
  SynthBlock(const BlockSpec& spec, std::uint64_t seed, const std::vector<std::pair<std::string, std::uint64_t>>& outs,
             std::atomic<std::uint64_t>* checksum, const std::string& kind)
      : outputs_(outs), seed_(seed), checksum_(checksum) {
    flops_ = spec.params.value("flops", std::uint64_t(0));
    stream_ = spec.params.value("stream_bytes", std::uint64_t(0));
    spin_ns_ = std::int64_t(spin_us(spec.params, kind) * 1e3);
    memory_.assign(std::size_t(stream_ + 8), std::uint8_t(seed & 0xff));
  }
  void process(BlockContext& ctx) override {
    // A known cost: busy-wait until spin_us of wall time have passed since the block started
    // (the work below is done inside that time when it is shorter).
    const auto spin_until = std::chrono::steady_clock::now() + std::chrono::nanoseconds(spin_ns_);
    // Fold the inputs into a digest so outputs depend on data, not on where blocks ran.
    std::uint64_t h = digest_seed(seed_, ctx.frame());
    for (const auto& in : ctx.inputs()) {
      const Buffer& b = *in.buffer;
      auto words = b.view<std::uint64_t>();
      h = mix(h, b.bytes);
      if (!words.empty()) h = mix(mix(h, words.front()), words.back());
    }
    ThreadPool* pool = ctx.pool();
    if (pool && pool->size() > 1) {
      std::vector<std::uint64_t> part(std::size_t(pool->size()), 0);
      pool->parallel_for(std::size_t(pool->size()), [&](std::size_t b, std::size_t e, int) {
        for (std::size_t k = b; k < e; ++k) {
          std::size_t n = std::size_t(pool->size());
          std::size_t lo = stream_ / 8 * k / n * 8, hi = stream_ / 8 * (k + 1) / n * 8;
          double r = burn_flops(flops_ / n, 1.0);
          part[k] = stream_bytes(memory_.data() + lo, hi - lo) + (r > 1e300 ? 1 : 0);
        }
      });
      for (auto p : part) sink_ += p;
    } else {
      double r = burn_flops(flops_, 1.0);
      sink_ += stream_bytes(memory_.data(), std::size_t(stream_)) + (r > 1e300 ? 1 : 0);
    }
    while (spin_ns_ > 0 && std::chrono::steady_clock::now() < spin_until) {
    }
    if (outputs_.empty()) checksum_->fetch_xor(mix(h, std::uint64_t(ctx.frame())));
    for (const auto& [port, bytes] : outputs_) {
      Buffer& out = ctx.output(port, bytes);
      auto words = out.view_mut<std::uint64_t>();
      std::uint64_t v = mix(h, std::hash<std::string>{}(port));
      // Only the first and last words carry the digest; the rest is a cheap deterministic fill.
      if (!words.empty()) {
        std::fill(words.begin(), words.end(), v);
        words.back() = mix(v, 1);
      }
    }
  }

 private:
  std::vector<std::pair<std::string, std::uint64_t>> outputs_;
  std::uint64_t seed_, flops_ = 0, stream_ = 0, sink_ = 0;
  std::int64_t spin_ns_ = 0;
  std::atomic<std::uint64_t>* checksum_;
  std::vector<std::uint8_t> memory_;
};

}  // namespace

SynthAlgorithm::SynthAlgorithm(Graph g, const std::string& file) : graph_(std::move(g)) {
  const std::string where = !file.empty() ? file : graph_.name.empty() ? "graph" : graph_.name;
  graph_.validate(where);
  // The block params bound every count (a type error or a wrap would reach the blocks), and what
  // the blocks allocate must fit this machine: a stream_bytes of 1e15 or an edge of 2^62 bytes
  // ended in std::bad_alloc (issue 23).
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  const double memory = pages > 0 && page > 0 ? double(pages) * double(page) : 0;
  double need = 0, largest = -1;
  std::string largest_where;
  for (std::size_t i = 0; i < graph_.blocks.size(); ++i) {
    const std::string w = fmt::format("blocks[{}].params", i);
    check_synth_params(JsonView(graph_.blocks[i].params, where, w));
    const double b = double(graph_.blocks[i].params.value("stream_bytes", std::uint64_t(0)));
    need += b;
    if (b > largest) largest = b, largest_where = w + ".stream_bytes";
  }
  for (std::size_t k = 0; k < graph_.edges.size(); ++k) {
    // A buffer per frame in flight: count two.
    const double b = 2.0 * double(graph_.edges[k].bytes);
    need += b;
    if (b / 2 > largest) largest = b / 2, largest_where = fmt::format("edges[{}].bytes", k);
  }
  if (memory > 0 && need > memory)
    throw InputError(where + ": " + largest_where,
                     fmt::format("{:.0f} bytes (the graph's blocks and buffers need {:.3g} bytes in all)", largest, need),
                     fmt::format("what this machine's {:.3g} bytes of memory hold", memory));
}

std::unique_ptr<BlockImpl> SynthAlgorithm::make_block(const BlockSpec& block, Unit& unit) {
  std::vector<std::pair<std::string, std::uint64_t>> outs;
  for (const auto& e : graph_.edges)
    if (e.from == block.id) {
      bool seen = false;
      for (auto& [p, b] : outs)
        if (p == e.port) {
          b = std::max(b, e.bytes);
          seen = true;
        }
      if (!seen) outs.emplace_back(e.port, e.bytes);
    }
  std::uint64_t seed = std::hash<std::string>{}(block.id);
  if (unit.kind() == "cpu" || unit.kind() == "cpu_pool")
    return std::make_unique<SynthBlock>(block, seed, outs, checksum_.get(), unit.kind());
#ifdef ADEQUA_HAVE_OPENCL
  if (unit.kind() == "opencl") return make_opencl_block(block, seed, outs, checksum_.get());
#endif
  return nullptr;
}

void SynthAlgorithm::begin_run(int) { checksum_->store(0); }

std::optional<Mapping> SynthAlgorithm::accel_mapping(const Platform& p) const {
  // Entry blocks (camera-like sources) stay on the CPU; every other block that has an OpenCL
  // implementation goes to the first OpenCL unit.
  const UnitSpec* acc = p.first_of_kind("opencl");
  const UnitSpec* cpu = p.first_of_kind("cpu");
  if (!acc || !cpu) return std::nullopt;
  Mapping m;
  for (std::size_t i = 0; i < graph_.blocks.size(); ++i) {
    const auto& b = graph_.blocks[i];
    bool entry = graph_.predecessors(i).empty();
    m.assignment[b.id] = (!entry && b.has_kind("opencl")) ? acc->id : cpu->id;
  }
  return m;
}

json SynthAlgorithm::summary() const {
  std::uint64_t flops = 0, stream = 0;
  for (const auto& b : graph_.blocks) {
    flops += b.params.value("flops", std::uint64_t(0));
    stream += b.params.value("stream_bytes", std::uint64_t(0));
  }
  return {{"blocks", graph_.blocks.size()}, {"flops_per_frame", flops}, {"stream_bytes_per_frame", stream},
          {"output_checksum", fmt::format("{:016x}", checksum_->load())}};
}

}  // namespace adequa::synth
