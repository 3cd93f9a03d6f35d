// adequa graph synth | validate | dot | show
#include <cstdio>
#include <iostream>

#include <fmt/format.h>

#include "algorithms/synth/synth.hpp"
#include "harness/cli/common.hpp"
#include "harness/graph/graph.hpp"
#include "harness/model/mapping.hpp"
#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"
#include "harness/util/outdir.hpp"

namespace adequa::cli {
namespace {

void print_graph_table(const Graph& g) {
  std::printf("graph %s: %zu blocks, %zu edges\n", g.name.c_str(), g.blocks.size(), g.edges.size());
  std::printf("%-12s %-22s %-24s %s\n", "block", "group", "kinds", "ports");
  for (std::size_t i : g.topological_order()) {
    const auto& b = g.blocks[i];
    std::string kinds, ports;
    for (const auto& k : b.kinds) kinds += (kinds.empty() ? "" : ",") + k;
    for (const auto& [p, t] : b.inputs) ports += (ports.empty() ? "" : " ") + ("in:" + p + "<" + t + ">");
    for (const auto& [p, t] : b.outputs) ports += (ports.empty() ? "" : " ") + ("out:" + p + "<" + t + ">");
    std::printf("%-12s %-22s %-24s %s\n", b.id.c_str(), b.group.c_str(), kinds.c_str(), ports.c_str());
  }
  std::printf("\n%-40s %12s %s\n", "edge", "bytes/frame", "delay");
  for (const auto& e : g.edges) std::printf("%-40s %12llu %d\n", e.label().c_str(), (unsigned long long)e.bytes, e.delay);
}

void register_graph(CLI::App& app) {
  CLI::App* graph = subcommand(app, "graph", "Dataflow graphs: make, check, draw, show");
  graph->require_subcommand(1);

  {
    auto* c = graph->add_subcommand("synth", "Make a random layered DAG of calibrated compute/memory blocks");
    auto o = std::make_shared<synth::SynthOptions>();
    auto out = std::make_shared<std::string>();
    auto seed = std::make_shared<std::string>("1");
    c->add_option("--blocks", o->blocks, "Number of blocks")->required()->check(CLI::Range(1, synth::kMaxSynthBlocks));
    c->add_option("--seed", *seed, "Random seed")->capture_default_str();
    c->add_option("--max-mflop", o->max_mflop, "Most MFLOP per block per frame")->check(CLI::PositiveNumber);
    c->add_option("--max-stream-mib", o->max_stream_mib, "Most MiB streamed per block per frame")->check(CLI::NonNegativeNumber);
    c->add_option("--max-edge-bytes", o->max_edge_bytes, "Largest edge, bytes per frame");
    c->add_option("--out", *out, "Write to FILE instead of standard output");
    c->callback([o, out, seed] {
      o->seed = parse_seed("--seed", *seed);
      const std::string dst = out->empty() ? std::string() : check_output_file(*out).string();
      Graph g = synth::make_synthetic_graph(*o);
      if (dst.empty())
        std::cout << dump_pretty(g.to_json());
      else
        g.save(dst);
    });
  }
  {
    auto* c = graph->add_subcommand("validate", "Check a graph file (adequa.graph/1)");
    auto file = std::make_shared<std::string>();
    auto js = std::make_shared<bool>(false);
    c->add_option("FILE", *file, "Graph file")->required();
    c->add_flag("--json", *js, "Machine-readable result");
    c->callback([file, js] {
      Graph g = Graph::load(*file);
      if (*js)
        print_json({{"file", *file}, {"valid", true}, {"blocks", g.blocks.size()}, {"edges", g.edges.size()}});
      else
        std::printf("%s: valid graph, %zu blocks, %zu edges\n", file->c_str(), g.blocks.size(), g.edges.size());
    });
  }
  {
    auto* c = graph->add_subcommand("dot", "Export a graph to Graphviz DOT (coloured by unit with --mapping)");
    auto file = std::make_shared<std::string>();
    auto mapping = std::make_shared<std::string>();
    auto platform = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    c->add_option("FILE", *file, "Graph file")->required();
    c->add_option("--mapping", *mapping, "Mapping file (adequa.mapping/1): colour blocks by unit");
    c->add_option("--platform", *platform, "Platform file: label edges that cross memory spaces (default: this machine)");
    c->add_option("--out", *out, "Write to FILE instead of standard output");
    c->callback([=] {
      const std::string dst = out->empty() ? std::string() : check_output_file(*out).string();
      Graph g = Graph::load(*file);
      DotOptions d;
      if (!mapping->empty()) {
        Mapping m = Mapping::load(*mapping);
        Platform p = load_platform(*platform);
        for (const auto& [blk, unit] : m.assignment)
          if (!g.find(blk)) throw InputError(*mapping + ": assignment." + blk, "unknown block \"" + blk + "\"", "a block of " + *file);
        d.assignment = m.assignment;
        for (const auto& u : p.units) d.unit_memory[u.id] = u.memory;
      }
      std::string dot = to_dot(g, d);
      if (dst.empty())
        std::cout << dot;
      else
        write_file_atomic(dst, dot);
    });
  }
  {
    auto* c = graph->add_subcommand("show", "Print the graph of a registered algorithm");
    auto args = std::make_shared<AlgorithmArgs>();
    auto js = std::make_shared<bool>(false);
    args->add_to(c);
    c->add_flag("--json", *js, "Print the graph as adequa.graph/1 JSON");
    c->callback([args, js] {
      if (args->algorithm.empty() && args->graph.empty()) {
        std::string names;
        for (const auto& n : AlgorithmRegistry::instance().names()) names += (names.empty() ? "" : ", ") + n;
        throw InputError("graph show", "no --algorithm", "--algorithm NAME (one of: " + names + ")");
      }
      auto algo = args->create(/*graph_only=*/true);
      if (*js)
        print_json(algo->graph().to_json());
      else
        print_graph_table(algo->graph());
    });
  }
}

}  // namespace
ADEQUA_COMMANDS(register_graph);
}  // namespace adequa::cli
