// Sync model, two memory spaces: Stone's two-processor assignment as a minimum s-t cut with the
// hyperedge gadget of partitioning.md §6.1, solved with Boost.Graph's Boykov-Kolmogorov max-flow.
// GCC 12 reports a false "maybe uninitialized" inside Boost.Graph's edge iterator (an empty
// boost::optional) when boykov_kolmogorov_max_flow is instantiated; the warning is in Boost.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/boykov_kolmogorov_max_flow.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <queue>

#include <fmt/format.h>

#include "harness/util/error.hpp"
#include "partitioner/solve/solver.hpp"

namespace adequa::partition {

namespace {

using Traits = boost::adjacency_list_traits<boost::vecS, boost::vecS, boost::directedS>;
using FlowGraph = boost::adjacency_list<
    boost::vecS, boost::vecS, boost::directedS,
    boost::property<boost::vertex_index_t, long,
                    boost::property<boost::vertex_color_t, boost::default_color_type,
                                    boost::property<boost::vertex_distance_t, long,
                                                    boost::property<boost::vertex_predecessor_t, Traits::edge_descriptor>>>>,
    boost::property<boost::edge_capacity_t, std::int64_t,
                    boost::property<boost::edge_residual_capacity_t, std::int64_t, boost::property<boost::edge_reverse_t, Traits::edge_descriptor>>>>;

}  // namespace

Summary solve_mincut(const Problem& p, const Options& o) {
  int B = p.num_blocks(), U = p.num_units();
  double idle_sum = 0;
  for (const auto& u : p.units) idle_sum += u.power_idle_w;
  // Cost of block i on unit u in the objective. Sync latency is the sum of activation-weighted
  // block and copy times; sync energy is linear too: alpha w (P_a - P_i + sum P_idle) per block,
  // sum P_idle per ms of copy (the frame's idle power), so the same cut applies.
  auto block_cost = [&](int i, int u) {
    double c = p.activation[i] * p.w[i][u];
    if (o.objective == Objective::Energy) c *= p.units[u].power_active_w - p.units[u].power_idle_w + idle_sum;
    return c;
  };
  double copy_weight = o.objective == Objective::Energy ? idle_sum : 1.0;
  int S = p.num_spaces();
  // Within a space the sync model runs a block on its cheapest unit there: the choice per space
  // is independent of every other block.
  std::vector<std::array<int, 2>> best(B, {-1, -1});
  std::vector<std::array<double, 2>> cost(B, {kInf, kInf});
  for (int i = 0; i < B; ++i)
    for (int u = 0; u < U; ++u) {
      if (!p.allowed(i, u)) continue;
      int s = p.space_of(u);
      double c = block_cost(i, u);
      if (c < cost[i][s] || (c == cost[i][s] && u < best[i][s])) cost[i][s] = c, best[i][s] = u;
    }
  Summary sum;
  sum.termination = Termination::Optimal;
  if (S == 1) {
    double total = 0;
    for (int i = 0; i < B; ++i) sum.assignment.push_back(best[i][0]), total += cost[i][0];
    sum.lower_bound = total;  // no copies: the sum of the cheapest costs is the optimum
    sum.optimal = true;
    sum.nodes = 0;
    sum.message = "one memory space: every block on its cheapest unit (no copies to cut)";
    return sum;
  }
  // Integer capacities in picoseconds (or picojoule-scale units) so the cut is exact (§6.1).
  const double scale = 1e9;
  auto cap_of = [&](double x) { return std::int64_t(std::llround(x * scale)); };
  std::int64_t finite_sum = 0;
  std::vector<std::array<double, 2>> tau(p.buffers.size());  // [0]: space0 -> space1, [1]: 1 -> 0
  for (int b = 0; b < int(p.buffers.size()); ++b) {
    int pr = p.buffers[b].producer;
    tau[b][0] = copy_weight * p.activation[pr] * p.xfer_ms(b, 0, 1);
    tau[b][1] = copy_weight * p.activation[pr] * p.xfer_ms(b, 1, 0);
    finite_sum += cap_of(tau[b][0]) + cap_of(tau[b][1]);
  }
  for (int i = 0; i < B; ++i)
    for (int s = 0; s < 2; ++s)
      if (cost[i][s] < kInf) finite_sum += cap_of(cost[i][s]);
  const std::int64_t INF = finite_sum + 1;

  int nb = int(p.buffers.size());
  // Nodes: s, t, blocks, then per buffer h_b (space0 -> space1 copy) and d_b (1 -> 0 copy).
  long nodes = 2 + B + 2L * nb;
  // Arcs are collected first and inserted in one pass: with vecS out-edge lists an edge
  // descriptor points into its vertex's edge vector, so descriptors taken while edges are still
  // being added would dangle. Each arc remembers its position in its tail's out-edge list.
  struct Arc {
    long from, to;
    std::int64_t cap;
    std::size_t pos = 0;
  };
  std::vector<Arc> arcs;
  arcs.reserve(4 * (std::size_t(B) + 4 * std::size_t(nb)));
  auto add = [&](long from, long to, std::int64_t c) {
    arcs.push_back({from, to, c});
    arcs.push_back({to, from, 0});
  };
  const long src = 0, snk = 1;
  auto blk = [](int i) { return long(2 + i); };
  // s side = space 0, t side = space 1. s->i pays i's space-1 cost, i->t its space-0 cost.
  for (int i = 0; i < B; ++i) {
    add(src, blk(i), cost[i][1] < kInf ? cap_of(cost[i][1]) : INF);
    add(blk(i), snk, cost[i][0] < kInf ? cap_of(cost[i][0]) : INF);
  }
  for (int b = 0; b < nb; ++b) {
    const auto& pb = p.buffers[b];
    std::vector<int> cons = pb.consumers;
    cons.insert(cons.end(), pb.delayed_consumers.begin(), pb.delayed_consumers.end());
    cons.erase(std::remove(cons.begin(), cons.end(), pb.producer), cons.end());
    if (cons.empty()) continue;
    long h = 2 + B + 2L * b, d = h + 1;
    // One copy to the other space serves all its consumers there (the hyperedge gadget).
    add(blk(pb.producer), h, cap_of(tau[b][0]));
    add(d, blk(pb.producer), cap_of(tau[b][1]));
    for (int j : cons) {
      add(h, blk(j), INF);
      add(blk(j), d, INF);
    }
  }
  FlowGraph g(nodes);
  std::vector<std::size_t> out_count(nodes, 0);
  for (auto& a : arcs) {
    a.pos = out_count[a.from]++;
    boost::add_edge(a.from, a.to, g);
  }
  auto cap = boost::get(boost::edge_capacity, g);
  auto rev = boost::get(boost::edge_reverse, g);
  auto res = boost::get(boost::edge_residual_capacity, g);
  auto desc = [&](const Arc& a) { return *(boost::out_edges(a.from, g).first + std::ptrdiff_t(a.pos)); };
  for (std::size_t k = 0; k < arcs.size(); k += 2) {
    auto e1 = desc(arcs[k]), e2 = desc(arcs[k + 1]);
    cap[e1] = arcs[k].cap;
    cap[e2] = 0;
    rev[e1] = e2;
    rev[e2] = e1;
  }
  std::int64_t flow = boost::boykov_kolmogorov_max_flow(g, long(src), long(snk));
  // The s side of the minimum cut: vertices reachable from s in the residual graph.
  std::vector<char> seen(nodes, 0);
  std::queue<long> q;
  q.push(src);
  seen[src] = 1;
  while (!q.empty()) {
    long v = q.front();
    q.pop();
    for (auto [it, end] = boost::out_edges(v, g); it != end; ++it) {
      long t = long(boost::target(*it, g));
      if (!seen[t] && res[*it] > 0) seen[t] = 1, q.push(t);
    }
  }
  for (int i = 0; i < B; ++i) sum.assignment.push_back(best[i][seen[blk(i)] ? 0 : 1]);
  sum.optimal = true;
  sum.nodes = nodes;
  sum.lower_bound = double(flow) / scale;
  sum.message = fmt::format("minimum s-t cut, {} nodes, {} arcs; cut value {:.9g}", nodes, boost::num_edges(g) / 2, double(flow) / scale);
  return sum;
}

}  // namespace adequa::partition
