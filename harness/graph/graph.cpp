#include "harness/graph/graph.hpp"

#include <algorithm>
#include <functional>
#include <limits>
#include <queue>
#include <set>

#include <fmt/format.h>

#include "harness/util/error.hpp"
#include "harness/util/fs.hpp"

namespace adequa {

bool BlockSpec::has_kind(const std::string& k) const { return std::find(kinds.begin(), kinds.end(), k) != kinds.end(); }

std::string EdgeSpec::label() const { return from + "." + port + "->" + to + "." + to_port; }

BlockSpec& Graph::add_block(BlockSpec b) {
  if (b.group.empty()) b.group = b.id;
  blocks.push_back(std::move(b));
  return blocks.back();
}

EdgeSpec& Graph::connect(const std::string& from, const std::string& port, const std::string& to,
                         const std::string& to_port, std::uint64_t bytes, int delay) {
  EdgeSpec e;
  e.from = from;
  e.port = port;
  e.to = to;
  e.to_port = to_port.empty() ? port : to_port;
  e.bytes = bytes;
  e.delay = delay;
  edges.push_back(e);
  return edges.back();
}

const BlockSpec* Graph::find(const std::string& id) const {
  for (const auto& b : blocks)
    if (b.id == id) return &b;
  return nullptr;
}

const BlockSpec& Graph::block(const std::string& id) const { return blocks[index_of(id)]; }

std::size_t Graph::index_of(const std::string& id) const {
  for (std::size_t i = 0; i < blocks.size(); ++i)
    if (blocks[i].id == id) return i;
  throw InputError(name.empty() ? "graph" : name, "no block \"" + id + "\"", "a block of the graph");
}

std::vector<std::size_t> Graph::predecessors(std::size_t i) const {
  std::vector<std::size_t> out;
  for (const auto& e : edges)
    if (e.delay == 0 && e.to == blocks[i].id) {
      std::size_t p = index_of(e.from);
      if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
    }
  return out;
}

std::vector<std::size_t> Graph::successors(std::size_t i) const {
  std::vector<std::size_t> out;
  for (const auto& e : edges)
    if (e.delay == 0 && e.from == blocks[i].id) {
      std::size_t s = index_of(e.to);
      if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
    }
  return out;
}

void check_name(const std::string& where, const std::string& what, const std::string& name) {
  for (unsigned char c : name)
    if (c == '"' || c == ',' || c == '\\' || c < 0x20 || c == 0x7f)
      throw InputError(where, what + " " + json(name).dump(-1, ' ', false, json::error_handler_t::replace) + " with a quote, comma, backslash or control character",
                       "a " + what + " without them (it names CSV columns, trace events and DOT nodes)");
}

void check_synth_params(const JsonView& params) {
  for (const char* key : {"flops", "stream_bytes"})
    if (params.has(key)) params.at(key).get_int_in(0, kMaxSynthCount, std::string("an integer count of ") + (key[0] == 'f' ? "flops" : "bytes") + " per frame");
  if (!params.has("spin_us")) return;
  JsonView s = params.at("spin_us");
  if (s.value().is_object()) {
    for (auto it = s.value().begin(); it != s.value().end(); ++it) s.at(it.key()).get_number_in(0, kMaxSpinUs, "a time in µs");
  } else {
    s.get_number_in(0, kMaxSpinUs, "a time in µs (or an object of times by unit kind)");
  }
}

void Graph::validate(const std::string& where) const {
  std::map<std::string, std::size_t> ids;
  for (std::size_t i = 0; i < blocks.size(); ++i) {
    const auto& b = blocks[i];
    std::string w = fmt::format("{}: blocks[{}]", where, i);
    if (b.id.empty()) throw InputError(w + ".id", "an empty id", "a non-empty block id");
    check_name(w + ".id", "block id", b.id);
    check_name(w + ".group", "group", b.group);
    for (const auto& [port, type] : b.inputs) check_name(w + ".inputs", "port name", port);
    for (const auto& [port, type] : b.outputs) check_name(w + ".outputs", "port name", port);
    if (!ids.emplace(b.id, i).second) throw InputError(w + ".id", "duplicate block id \"" + b.id + "\"", "unique block ids");
    if (b.kinds.empty()) throw InputError(w + ".kinds", "block \"" + b.id + "\" with no implementation", "at least one unit kind");
    if (b.activation <= 0 || b.activation > 1)
      throw InputError(w + ".activation", fmt::format("{}", b.activation), "a fraction in (0, 1]");
  }
  std::set<std::pair<std::string, std::string>> fed;
  for (std::size_t k = 0; k < edges.size(); ++k) {
    const auto& e = edges[k];
    std::string w = fmt::format("{}: edges[{}]", where, k);
    auto fi = ids.find(e.from);
    if (fi == ids.end()) throw InputError(w + ".from", "unknown block \"" + e.from + "\"", "a block of the graph");
    auto ti = ids.find(e.to);
    if (ti == ids.end()) throw InputError(w + ".to", "unknown block \"" + e.to + "\"", "a block of the graph");
    if (e.delay < 0 || e.delay > kMaxDelay) throw InputError(w + ".delay", std::to_string(e.delay), fmt::format("a delay in [0, {}] frames", kMaxDelay));
    if (e.bytes > std::uint64_t(kMaxEdgeBytes)) throw InputError(w + ".bytes", std::to_string(e.bytes), fmt::format("a byte count in [0, {}]", kMaxEdgeBytes));
    check_name(w + ".port", "port name", e.port);
    check_name(w + ".to_port", "port name", e.to_port);
    const auto& fb = blocks[fi->second];
    const auto& tb = blocks[ti->second];
    std::string out_type, in_type;
    if (fb.declares_ports()) {
      auto it = fb.outputs.find(e.port);
      if (it == fb.outputs.end())
        throw InputError(w + ".port", "block \"" + fb.id + "\" has no output port \"" + e.port + "\"", "a declared output port");
      out_type = it->second;
    }
    if (tb.declares_ports()) {
      auto it = tb.inputs.find(e.to_port);
      if (it == tb.inputs.end())
        throw InputError(w + ".to_port", "block \"" + tb.id + "\" has no input port \"" + e.to_port + "\"", "a declared input port");
      in_type = it->second;
    }
    if (!out_type.empty() && !in_type.empty() && out_type != in_type)
      throw InputError(w, "port types differ (" + e.from + "." + e.port + " is " + out_type + ", " + e.to + "." + e.to_port +
                              " is " + in_type + ")",
                       "an edge between ports of the same type");
    if (!fed.emplace(e.to, e.to_port).second)
      throw InputError(w, "input port " + e.to + "." + e.to_port + " fed by a second edge", "one edge per input port");
  }
  // Dangling inputs: a declared input port that no edge feeds.
  for (const auto& b : blocks)
    for (const auto& [port, type] : b.inputs)
      if (!fed.count({b.id, port}))
        throw InputError(where + ": block " + b.id, "input port \"" + port + "\" (" + type + ") fed by no edge", "every declared input connected");
  // Cycle detection (same-frame edges), naming the cycle.
  std::size_t n = blocks.size();
  std::vector<std::vector<std::size_t>> adj(n);
  for (const auto& e : edges)
    if (e.delay == 0) adj[ids[e.from]].push_back(ids[e.to]);
  // Iterative depth-first search (a recursive one overflowed the stack on a 50 000-block chain):
  // each stack entry is a block and the index of its next successor to visit.
  std::vector<int> color(n, 0);
  std::vector<std::pair<std::size_t, std::size_t>> stack;
  for (std::size_t root = 0; root < n; ++root) {
    if (color[root] != 0) continue;
    color[root] = 1;
    stack.emplace_back(root, 0);
    while (!stack.empty()) {
      auto& [u, next] = stack.back();
      if (next == adj[u].size()) {
        color[u] = 2;
        stack.pop_back();
        continue;
      }
      const std::size_t v = adj[u][next++];
      if (color[v] == 1) {
        std::string cyc;
        auto it = std::find_if(stack.begin(), stack.end(), [&](const auto& s) { return s.first == v; });
        for (; it != stack.end(); ++it) cyc += blocks[it->first].id + " -> ";
        cyc += blocks[v].id;
        if (cyc.size() > 400) cyc = cyc.substr(0, 200) + " ... " + cyc.substr(cyc.size() - 200);
        throw InputError(where, "a cycle " + cyc, "an acyclic graph (state carried between frames needs \"delay\": 1)");
      }
      if (color[v] == 0) {
        color[v] = 1;
        stack.emplace_back(v, 0);
      }
    }
  }
}

std::vector<std::size_t> Graph::topological_order() const {
  std::size_t n = blocks.size();
  std::map<std::string, std::size_t> ids;
  for (std::size_t i = 0; i < n; ++i) ids[blocks[i].id] = i;
  std::vector<int> indeg(n, 0);
  std::vector<std::vector<std::size_t>> adj(n);
  for (const auto& e : edges)
    if (e.delay == 0) {
      adj[ids.at(e.from)].push_back(ids.at(e.to));
      indeg[ids.at(e.to)]++;
    }
  std::priority_queue<std::size_t, std::vector<std::size_t>, std::greater<>> ready;
  for (std::size_t i = 0; i < n; ++i)
    if (indeg[i] == 0) ready.push(i);
  std::vector<std::size_t> order;
  while (!ready.empty()) {
    std::size_t u = ready.top();
    ready.pop();
    order.push_back(u);
    for (std::size_t v : adj[u])
      if (--indeg[v] == 0) ready.push(v);
  }
  if (order.size() != n) throw InputError(name.empty() ? "graph" : name, "a cycle", "an acyclic graph");
  return order;
}

json Graph::to_json() const {
  json j;
  j["format"] = "adequa.graph/1";
  if (!name.empty()) j["name"] = name;
  j["blocks"] = json::array();
  for (const auto& b : blocks) {
    json jb{{"id", b.id}, {"group", b.group}, {"kinds", b.kinds}};
    if (!b.inputs.empty()) jb["inputs"] = b.inputs;
    if (!b.outputs.empty()) jb["outputs"] = b.outputs;
    if (!b.functions.empty()) jb["functions"] = b.functions;
    if (b.splittable) jb["splittable"] = true;
    if (b.activation != 1.0) jb["activation"] = b.activation;
    if (b.io) jb["io"] = true;
    if (!b.params.empty()) jb["params"] = b.params;
    j["blocks"].push_back(jb);
  }
  j["edges"] = json::array();
  for (const auto& e : edges) {
    json je{{"from", e.from}, {"port", e.port}, {"to", e.to}, {"bytes", e.bytes}};
    if (e.to_port != e.port) je["to_port"] = e.to_port;
    if (e.delay) je["delay"] = e.delay;
    j["edges"].push_back(je);
  }
  return j;
}

static std::map<std::string, std::string> port_map(const JsonView& v) {
  std::map<std::string, std::string> out;
  v.require_object();
  for (auto it = v.value().begin(); it != v.value().end(); ++it) out[it.key()] = v.at(it.key()).get_string();
  return out;
}

Graph Graph::from_json(const json& j, const std::string& where) {
  JsonView root(j, where);
  root.require_format("adequa.graph/1");
  root.allow_only({"format", "name", "blocks", "edges", "comment"});
  Graph g;
  g.name = root.string_or("name", "");
  JsonView bl = root.at("blocks");
  bl.require_array();
  for (std::size_t i = 0; i < bl.size(); ++i) {
    JsonView b = bl.at(i);
    b.allow_only({"id", "group", "kinds", "inputs", "outputs", "functions", "splittable", "activation", "io", "params", "comment"});
    BlockSpec s;
    s.id = b.at("id").get_string();
    s.group = b.string_or("group", s.id);
    JsonView k = b.at("kinds");
    k.require_array();
    for (std::size_t q = 0; q < k.size(); ++q) s.kinds.push_back(k.at(q).get_string());
    if (b.has("inputs")) s.inputs = port_map(b.at("inputs"));
    if (b.has("outputs")) s.outputs = port_map(b.at("outputs"));
    if (b.has("functions")) {
      JsonView f = b.at("functions");
      f.require_array();
      for (std::size_t q = 0; q < f.size(); ++q) s.functions.push_back(f.at(q).get_string());
    }
    s.splittable = b.bool_or("splittable", false);
    s.activation = b.number_or("activation", 1.0);
    s.io = b.bool_or("io", false);
    if (b.has("params")) {
      b.at("params").require_object();
      check_synth_params(b.at("params"));
      s.params = b.at("params").value();
    }
    g.blocks.push_back(std::move(s));
  }
  JsonView el = root.at("edges");
  el.require_array();
  for (std::size_t i = 0; i < el.size(); ++i) {
    JsonView e = el.at(i);
    e.allow_only({"from", "port", "to", "to_port", "bytes", "delay", "comment"});
    EdgeSpec s;
    s.from = e.at("from").get_string();
    s.to = e.at("to").get_string();
    s.port = e.string_or("port", "out");
    s.to_port = e.string_or("to_port", s.port);
    long long bytes = e.at("bytes").get_int();
    if (bytes < 0) e.at("bytes").fail("a byte count >= 0");
    if (bytes > kMaxEdgeBytes) e.at("bytes").fail(fmt::format("a byte count in [0, {}]", kMaxEdgeBytes));
    s.bytes = std::uint64_t(bytes);
    long long d = e.int_or("delay", 0);
    if (d < 0) e.at("delay").fail("a delay >= 0");
    if (d > kMaxDelay) e.at("delay").fail(fmt::format("a delay in [0, {}] frames", kMaxDelay));
    s.delay = int(d);
    g.edges.push_back(std::move(s));
  }
  g.validate(where);
  return g;
}

Graph Graph::load(const std::string& path) { return from_json(load_json_file(path), path); }

void Graph::save(const std::string& path) const { write_file_atomic(path, dump_pretty(to_json())); }

static std::string human_bytes(std::uint64_t b) {
  if (b >= (1ULL << 20)) return fmt::format("{:.1f} MiB", double(b) / double(1ULL << 20));
  if (b >= 1024) return fmt::format("{:.1f} KiB", double(b) / 1024.0);
  return fmt::format("{} B", b);
}

std::string to_dot(const Graph& g, const DotOptions& opts) {
  static const char* palette[] = {"#8dd3c7", "#ffffb3", "#bebada", "#fb8072", "#80b1d3", "#fdb462", "#b3de69", "#fccde5"};
  std::map<std::string, int> unit_color;
  for (const auto& [blk, unit] : opts.assignment)
    if (!unit_color.count(unit)) unit_color.emplace(unit, int(unit_color.size()));
  std::string out = "digraph \"" + (g.name.empty() ? std::string("adequa") : g.name) + "\" {\n  rankdir=LR;\n  node [shape=box, style=\"rounded,filled\", fillcolor=\"#eeeeee\"];\n";
  std::map<std::string, std::vector<const BlockSpec*>> groups;
  for (const auto& b : g.blocks) groups[b.group].push_back(&b);
  int gi = 0;
  for (const auto& [group, bs] : groups) {
    bool cluster = bs.size() > 1;
    if (cluster) out += fmt::format("  subgraph cluster_{} {{\n    label=\"{}\";\n", gi++, group);
    for (const BlockSpec* b : bs) {
      std::string label = b->id;
      std::string fill = "#eeeeee";
      auto it = opts.assignment.find(b->id);
      if (it != opts.assignment.end()) {
        label += "\\n@" + it->second;
        fill = palette[unit_color[it->second] % 8];
      }
      out += fmt::format("  {}\"{}\" [label=\"{}\", fillcolor=\"{}\"];\n", cluster ? "  " : "", b->id, label, fill);
    }
    if (cluster) out += "  }\n";
  }
  for (const auto& e : g.edges) {
    std::string attrs = fmt::format("label=\"{}\"", e.port);
    auto fu = opts.assignment.find(e.from), tu = opts.assignment.find(e.to);
    if (fu != opts.assignment.end() && tu != opts.assignment.end()) {
      auto fm = opts.unit_memory.find(fu->second), tm = opts.unit_memory.find(tu->second);
      std::string fms = fm == opts.unit_memory.end() ? fu->second : fm->second;
      std::string tms = tm == opts.unit_memory.end() ? tu->second : tm->second;
      if (fms != tms) attrs = fmt::format("label=\"{}\\n{} {}->{}\", color=red, fontcolor=red, penwidth=2", e.port, human_bytes(e.bytes), fms, tms);
    }
    if (e.delay) attrs += ", style=dashed";
    out += fmt::format("  \"{}\" -> \"{}\" [{}];\n", e.from, e.to, attrs);
  }
  out += "}\n";
  return out;
}

}  // namespace adequa
