#pragma once
// The Graph noun: an algorithm as a dataflow graph of functional blocks. Blocks have typed ports
// and the unit kinds they have implementations for; edges carry a declared number of bytes per
// frame from an output port to an input port. JSON: "format": "adequa.graph/1".
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "harness/util/json.hpp"

namespace adequa {

// Bounds of a graph's numbers (issue 23: no silent wrap, no std::bad_alloc later). A delay is kept
// as that many frames of state; bytes and synthetic counts stay exact as JSON numbers (2^53).
inline constexpr int kMaxDelay = 1000;
inline constexpr long long kMaxEdgeBytes = 1LL << 53;
inline constexpr long long kMaxSynthCount = 1LL << 53;
inline constexpr double kMaxSpinUs = 1e9;

// Refuses a name (block id, port, unit id) with a quote, comma, backslash or control character,
// which would corrupt records.csv, trace.json and DOT output; where names the key.
void check_name(const std::string& where, const std::string& what, const std::string& name);

// The synthetic workload's block params when present: "flops" and "stream_bytes" integers in
// [0, 2^53], "spin_us" a finite time in [0, 1e9] µs or an object of them by unit kind.
void check_synth_params(const JsonView& params);

struct BlockSpec {
  std::string id;
  std::string group;                          // e.g. "Local view"; defaults to id
  std::vector<std::string> kinds;             // unit kinds with an implementation: "cpu", "cpu_pool", "opencl"
  std::map<std::string, std::string> inputs;  // port name -> type name
  std::map<std::string, std::string> outputs; // port name -> type name
  std::vector<std::string> functions;         // sub-function names (callgrind attribution)
  bool splittable = false;                    // data-parallel: may be split between units
  double activation = 1.0;                    // fraction of frames on which the block does work
  // Harness I/O: the block reads the dataset or collects the outputs; it is not part of the
  // algorithm, so Table I leaves it out of the shares (the paper's FBs add to 100 % alone).
  bool io = false;
  json params = json::object();               // block parameters for generic blocks (synthetic workload)

  bool declares_ports() const { return !inputs.empty() || !outputs.empty(); }
  bool has_kind(const std::string& k) const;
};

struct EdgeSpec {
  std::string from, port;  // producing block and its output port
  std::string to, to_port; // consuming block and its input port (defaults to port)
  std::uint64_t bytes = 0; // declared bytes per frame
  int delay = 0;           // 0: same frame; >= 1: state carried to frame f + delay

  std::string label() const;  // "from.port->to.to_port"
};

class Graph {
 public:
  std::string name;
  std::vector<BlockSpec> blocks;
  std::vector<EdgeSpec> edges;

  // Builders with short verbs.
  BlockSpec& add_block(BlockSpec b);
  EdgeSpec& connect(const std::string& from, const std::string& port, const std::string& to,
                    const std::string& to_port, std::uint64_t bytes, int delay = 0);

  const BlockSpec* find(const std::string& id) const;
  const BlockSpec& block(const std::string& id) const;  // throws InputError when absent
  std::size_t index_of(const std::string& id) const;    // throws InputError when absent

  // Throws InputError naming the problem: duplicate block, unknown block in an edge, a port a
  // block does not declare, port types that differ, an input fed twice, a block with no
  // implementation, a cycle among same-frame edges (the message lists the cycle).
  void validate(const std::string& where = "graph") const;

  // Blocks in a topological order of the same-frame edges (ties by declaration order).
  std::vector<std::size_t> topological_order() const;
  std::vector<std::size_t> predecessors(std::size_t i) const;  // same-frame edges only
  std::vector<std::size_t> successors(std::size_t i) const;

  json to_json() const;
  static Graph from_json(const json& j, const std::string& where);
  static Graph load(const std::string& path);
  void save(const std::string& path) const;
};

// DOT export. With an assignment (block -> unit id) and the unit -> memory space and unit -> kind
// of a platform, blocks are coloured by unit and edges that cross memory spaces are labelled with
// their bytes.
struct DotOptions {
  std::map<std::string, std::string> assignment;  // block -> unit
  std::map<std::string, std::string> unit_memory; // unit -> memory space
};
std::string to_dot(const Graph& g, const DotOptions& opts = {});

}  // namespace adequa
