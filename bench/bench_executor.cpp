// The executor's own overhead per block: empty blocks (a chain and a wide layer), sync and async,
// no observers and with the standard recorders. Target (issue 2): < 2 µs per block in sync,
// < 10 µs in async on a 2-core machine. Counter ns_per_block = wall time / (frames × blocks).
#include <benchmark/benchmark.h>

#include <chrono>

#include "harness/exec/executor.hpp"
#include "harness/exec/recorders.hpp"

using namespace adequa;

namespace {

struct Empty final : BlockImpl {
  void process(BlockContext& ctx) override {
    for (auto& o : ctx.outputs()) ctx.output(o.name, 8);
  }
};

Graph make_graph(int blocks, bool chain) {
  Graph g;
  g.name = chain ? "chain" : "fan";
  for (int i = 0; i < blocks; ++i) g.add_block({.id = "B" + std::to_string(i), .kinds = {"cpu", "cpu_pool"}});
  for (int i = 1; i < blocks; ++i) g.connect(chain ? "B" + std::to_string(i - 1) : "B0", "out", "B" + std::to_string(i), "in", 8);
  return g;
}

void run(benchmark::State& state, const std::string& model, bool chain, bool recorders, bool two_units) {
  const int blocks = int(state.range(0));
  const std::int64_t frames = 2000;
  Graph g = make_graph(blocks, chain);
  Platform p = Platform::local_default(false);
  Mapping m = mode_mapping("cpu", g, p);
  if (two_units)
    for (int i = 0; i < blocks; i += 2) m.assignment["B" + std::to_string(i)] = "pool0";
  Executor ex(g, p, m, [](const BlockSpec&, Unit&) { return std::make_unique<Empty>(); });
  StatsRecorder stats;
  TraceRecorder trace;
  if (recorders) {
    ex.add_observer(&stats);
    ex.add_observer(&trace);
  }
  ExecOptions o;
  o.model = model;
  o.frames = frames;
  o.depth = 4;
  o.progress = false;
  double ns = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    ex.execute(o);
    ns += std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
  }
  state.counters["ns_per_block"] = ns / (double(state.iterations()) * double(frames) * blocks);
}

}  // namespace

BENCHMARK_CAPTURE(run, sync_chain, std::string("sync"), true, false, false)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(run, sync_chain_recorders, std::string("sync"), true, true, false)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(run, sync_fan, std::string("sync"), false, false, false)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(run, async_chain_one_unit, std::string("async"), true, false, false)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(run, async_chain_two_units, std::string("async"), true, false, true)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(run, async_fan_two_units, std::string("async"), false, false, true)->Arg(10)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
