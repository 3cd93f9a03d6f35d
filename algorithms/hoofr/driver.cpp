#include "algorithms/hoofr/driver.hpp"

#include <map>
#include <memory>

namespace adequa::hoofr {

void run_graph_inline(Algorithm& alg, const DriverOptions& o, int run) {
  const Graph& g = alg.graph();
  UnitSpec spec;
  spec.id = o.kind;
  spec.kind = o.kind;
  spec.memory = "host";
  spec.threads = o.threads;
  auto mem = std::make_shared<HostMemory>();
  std::unique_ptr<Unit> unit;
  if (o.kind == "cpu_pool")
    unit = std::make_unique<CpuPoolUnit>(spec, mem);
  else
    unit = std::make_unique<Unit>(spec, mem);
  alg.begin_run(run);
  const auto order = g.topological_order();
  std::vector<std::unique_ptr<BlockImpl>> impls(g.blocks.size());
  std::vector<std::unique_ptr<BlockContext>> ctx(g.blocks.size());
  // One buffer per output port; a delayed edge reads a copy taken at the end of the frame.
  std::map<std::pair<std::string, std::string>, Buffer> outputs;
  std::vector<Buffer> delayed(g.edges.size());
  for (std::size_t i : order) {
    const BlockSpec& b = g.blocks[i];
    impls[i] = alg.make_block(b, *unit);
    ctx[i] = std::make_unique<BlockContext>(&b, unit.get());
    for (const auto& [port, type] : b.outputs) ctx[i]->outputs().push_back({port, &outputs[{b.id, port}]});
  }
  for (std::size_t e = 0; e < g.edges.size(); ++e) {
    const EdgeSpec& ed = g.edges[e];
    const std::size_t to = g.index_of(ed.to);
    const std::string& tp = ed.to_port.empty() ? ed.port : ed.to_port;
    Buffer* src = ed.delay > 0 ? &delayed[e] : &outputs[{ed.from, ed.port}];
    ctx[to]->inputs().push_back({g.blocks[to].inputs.find(tp)->first, src});
  }
  for (std::size_t i : order) {
    ctx[i]->bind(run, 0);
    impls[i]->prepare(*ctx[i]);
  }
  const std::int64_t n = o.frames >= 0 ? std::min(o.frames, alg.frames_available()) : alg.frames_available();
  for (std::int64_t f = 0; f < n; ++f) {
    for (std::size_t i : order) {
      ctx[i]->bind(run, f);
      impls[i]->process(*ctx[i]);
    }
    for (std::size_t e = 0; e < g.edges.size(); ++e)
      if (g.edges[e].delay > 0) delayed[e] = outputs[{g.edges[e].from, g.edges[e].port}];
    if (o.on_frame) o.on_frame(f);
  }
}

}  // namespace adequa::hoofr
