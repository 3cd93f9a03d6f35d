// HEFT (partitioning.md §2) and PEFT (§4): insertion-based list scheduling with memory-space
// communication costs.
#include <algorithm>
#include <queue>

#include <fmt/format.h>

#include "partitioner/solve/solver.hpp"

namespace adequa::partition {

namespace {

// Shared unit-selection state: timelines, finish times, and the ready time of a block on a unit.
struct ListState {
  const Problem& p;
  std::vector<Timeline> tl;
  std::vector<double> finish;
  Assignment a;
  Schedule s;
  explicit ListState(const Problem& pr) : p(pr), tl(pr.num_units()), finish(pr.num_blocks(), 0), a(pr.num_blocks(), -1) {
    s.tasks.resize(pr.num_blocks());
  }
  double ready(int i, int u) const {
    double r = 0;
    int sp = p.space_of(u);
    for (int b : p.in_buffers[i]) {
      int pr = p.buffers[b].producer;
      r = std::max(r, finish[pr] + p.xfer_ms(b, p.space_of(a[pr]), sp));
    }
    return r;
  }
  void place(int i, int u, double st) {
    double en = st + p.w[i][u];
    tl[u].insert(st, en);
    finish[i] = en;
    a[i] = u;
    s.tasks[i] = {i, u, st, en};
    s.makespan = std::max(s.makespan, en);
  }
  void add_transfers() {
    int S = p.num_spaces();
    for (int b = 0; b < int(p.buffers.size()); ++b) {
      int pr = p.buffers[b].producer, from = p.space_of(a[pr]);
      std::vector<char> need(S, 0);
      for (int c : p.buffers[b].consumers) need[p.space_of(a[c])] = 1;
      for (int sp = 0; sp < S; ++sp)
        if (need[sp] && sp != from) s.transfers.push_back({b, from, sp, finish[pr], finish[pr] + p.xfer_ms(b, from, sp)});
    }
  }
};

// Ties: smaller score, then the faster unit for this block, then the lower unit index (§2 step 3).
bool better(double score, double w, int u, double best_score, double best_w, int best_u) {
  double tol = 1e-12 * std::max(1.0, std::abs(best_score));
  if (score < best_score - tol) return true;
  if (score > best_score + tol) return false;
  if (w != best_w) return w < best_w;
  return u < best_u;
}

}  // namespace

Summary solve_heft(const Problem& p, const Options& o) {
  ListState st(p);
  for (int i : rank_order(p, o.rank)) {
    int best_u = -1;
    double best_eft = kInf, best_st = 0;
    for (int u = 0; u < p.num_units(); ++u) {
      if (!p.allowed(i, u)) continue;
      double est = st.tl[u].earliest(st.ready(i, u), p.w[i][u], true);
      double eft = est + p.w[i][u];
      if (best_u < 0 || better(eft, p.w[i][u], u, best_eft, p.w[i][best_u], best_u)) best_u = u, best_eft = eft, best_st = est;
    }
    st.place(i, best_u, best_st);
  }
  st.add_transfers();
  Summary s;
  s.assignment = st.a;
  s.schedule = std::move(st.s);
  s.nodes = p.num_blocks();
  s.termination = Termination::Heuristic;
  s.message = "HEFT: upward-rank list, insertion-based earliest finish time";
  return s;
}

// OCT(i, p_k) of §4 with [space(p_w) != space(p_k)] in place of [p_w != p_k]. Units of one kind
// and space with identical costs share a row, so the table is computed per distinct column.
static std::vector<std::vector<double>> optimistic_cost_table(const Problem& p, const RankOptions& ro) {
  int B = p.num_blocks(), U = p.num_units();
  auto cb = mean_comm(p, ro);
  std::vector<std::vector<double>> oct(B, std::vector<double>(U, 0));
  auto groups = p.symmetry_groups();
  for (auto it = p.topo.rbegin(); it != p.topo.rend(); ++it) {
    int i = *it;
    for (int k = 0; k < U; ++k) {
      if (groups[k] != k) {
        oct[i][k] = oct[i][groups[k]];
        continue;
      }
      double mx = 0;
      for (int b : p.out_buffers[i])
        for (int j : p.buffers[b].consumers) {
          double mn = kInf;
          for (int wu = 0; wu < U; ++wu) {
            if (!p.allowed(j, wu)) continue;
            double c = p.space_of(wu) != p.space_of(k) ? cb[b] : 0.0;
            mn = std::min(mn, oct[j][wu] + p.w[j][wu] + c);
          }
          mx = std::max(mx, mn);
        }
      oct[i][k] = mx;
    }
  }
  return oct;
}

Summary solve_peft(const Problem& p, const Options& o) {
  int B = p.num_blocks(), U = p.num_units();
  auto oct = optimistic_cost_table(p, o.rank);
  std::vector<double> rank(B, 0);
  for (int i = 0; i < B; ++i) {
    double s = 0;
    for (int k = 0; k < U; ++k) s += oct[i][k];
    rank[i] = s / U;
  }
  std::vector<int> topo_pos(B);
  for (int k = 0; k < B; ++k) topo_pos[p.topo[k]] = k;
  // Ready list, largest rank_oct first; ties topologically, then by index (deterministic).
  auto cmp = [&](int x, int y) {
    if (rank[x] != rank[y]) return rank[x] < rank[y];
    if (topo_pos[x] != topo_pos[y]) return topo_pos[x] > topo_pos[y];
    return x > y;
  };
  std::priority_queue<int, std::vector<int>, decltype(cmp)> ready(cmp);
  std::vector<int> waiting(B);
  for (int i = 0; i < B; ++i) {
    waiting[i] = int(p.preds[i].size());
    if (!waiting[i]) ready.push(i);
  }
  ListState st(p);
  while (!ready.empty()) {
    int i = ready.top();
    ready.pop();
    int best_u = -1;
    double best = kInf, best_st = 0;
    for (int u = 0; u < U; ++u) {
      if (!p.allowed(i, u)) continue;
      double est = st.tl[u].earliest(st.ready(i, u), p.w[i][u], true);
      double oeft = est + p.w[i][u] + oct[i][u];
      if (best_u < 0 || better(oeft, p.w[i][u], u, best, p.w[i][best_u], best_u)) best_u = u, best = oeft, best_st = est;
    }
    st.place(i, best_u, best_st);
    for (int j : p.succs[i])
      if (--waiting[j] == 0) ready.push(j);
  }
  st.add_transfers();
  Summary s;
  s.assignment = st.a;
  s.schedule = std::move(st.s);
  s.nodes = B;
  s.termination = Termination::Heuristic;
  s.message = "PEFT: optimistic cost table ranks, insertion-based earliest finish + OCT";
  return s;
}

}  // namespace adequa::partition
