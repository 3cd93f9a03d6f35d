#pragma once
// Random small partitioning instances and an independent brute-force reference (all assignments
// x all topological orders), written from partitioning.md without the library's search code.
#include <algorithm>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "harness/graph/graph.hpp"
#include "harness/model/platform.hpp"
#include "harness/model/profile.hpp"
#include "partitioner/solve/solver.hpp"

namespace adequa::partition::test {

struct Instance {
  Graph g;
  Profile prof;
  Platform plat;
};

// Platform configurations: 0 cpu+gpu (two spaces), 1 two cpus+gpu, 2 unified memory (cpu and gpu
// in one space), 3 cpu+gpu+fpga (three spaces, three kinds), 4 cpu+cpu_pool+gpu.
inline Platform make_platform(int config, std::mt19937& rng) {
  std::uniform_real_distribution<double> pw(5, 30), idle(0.2, 3), lat(5, 300), bw(0.5, 4);
  Platform p;
  p.name = "random" + std::to_string(config);
  auto unit = [&](const std::string& id, const std::string& kind, const std::string& mem) {
    p.units.push_back({id, kind, mem, 1, pw(rng), idle(rng), json::object()});
  };
  switch (config) {
    case 0: unit("cpu0", "cpu", "host"); unit("gpu0", "gpu", "dev"); break;
    case 1: unit("cpu0", "cpu", "host"); unit("cpu1", "cpu", "host"); unit("gpu0", "gpu", "dev"); break;
    case 2: unit("cpu0", "cpu", "shared"); unit("gpu0", "gpu", "shared"); break;
    case 3: unit("cpu0", "cpu", "host"); unit("gpu0", "gpu", "dev"); unit("fpga0", "fpga", "fpga"); break;
    default: unit("cpu0", "cpu", "host"); unit("pool0", "cpu_pool", "host"); unit("gpu0", "gpu", "dev"); break;
  }
  if (config == 1) p.units[1].power_active_w = p.units[0].power_active_w, p.units[1].power_idle_w = p.units[0].power_idle_w;
  auto spaces = p.memory_spaces();
  for (const auto& a : spaces)
    for (const auto& b : spaces)
      if (a != b) p.links.push_back({a, b, lat(rng), bw(rng)});
  return p;
}

inline Instance random_instance(std::mt19937& rng, int n, int config, bool with_pins, bool with_delays, bool with_activation,
                                std::vector<std::pair<std::string, std::string>>* pins = nullptr) {
  Instance in;
  in.plat = make_platform(config, rng);
  in.g.name = "rand";
  std::uniform_real_distribution<double> t(0.5, 20), u01(0, 1);
  std::vector<std::string> kinds_all;
  for (const auto& u : in.plat.units)
    if (std::find(kinds_all.begin(), kinds_all.end(), u.kind) == kinds_all.end()) kinds_all.push_back(u.kind);
  std::vector<std::map<std::string, std::uint64_t>> port_bytes(n);
  for (int i = 0; i < n; ++i) {
    BlockSpec b;
    b.id = "B" + std::to_string(i);
    b.kinds = {"cpu"};
    for (const auto& k : kinds_all)
      if (k != "cpu" && u01(rng) < 0.8) b.kinds.push_back(k);
    if (with_activation && u01(rng) < 0.3) b.activation = 0.25 + 0.5 * u01(rng);
    in.g.add_block(b);
    BlockProfile bp;
    for (const auto& k : b.kinds) {
      if (k != "cpu" && u01(rng) < 0.1) continue;  // implemented but never timed: cannot host
      TimeEstimate te;
      te.mean = std::round(t(rng) * 2) / 2;
      bp.time_ms[k] = te;
    }
    in.prof.blocks[b.id] = bp;
    port_bytes[i]["a"] = std::uint64_t(u01(rng) * 4e6);
    port_bytes[i]["b"] = std::uint64_t(u01(rng) * 4e6);
  }
  for (int j = 1; j < n; ++j) {
    int np = std::uniform_int_distribution<int>(0, std::min(j, 2))(rng);
    std::vector<int> cand(j);
    for (int k = 0; k < j; ++k) cand[k] = k;
    std::shuffle(cand.begin(), cand.end(), rng);
    for (int k = 0; k < np; ++k) {
      int i = cand[k];
      std::string port = u01(rng) < 0.5 ? "a" : "b";
      in.g.connect("B" + std::to_string(i), port, "B" + std::to_string(j), "in" + std::to_string(i) + port, port_bytes[i][port]);
    }
  }
  if (with_delays && n >= 2 && u01(rng) < 0.7) {
    int j = std::uniform_int_distribution<int>(0, n - 1)(rng);
    int i = std::uniform_int_distribution<int>(j, n - 1)(rng);
    in.g.connect("B" + std::to_string(i), "a", "B" + std::to_string(j), "state" + std::to_string(i), port_bytes[i]["a"], 1);
  }
  if (with_pins && pins) {
    for (int i = 0; i < n; ++i)
      if (u01(rng) < 0.2) {
        const auto& bp = in.prof.blocks["B" + std::to_string(i)];
        std::vector<std::string> ok;
        for (const auto& u : in.plat.units)
          if (bp.time_ms.count(u.kind) && in.g.blocks[i].has_kind(u.kind)) ok.push_back(u.id);
        pins->push_back({"B" + std::to_string(i), ok[std::uniform_int_distribution<std::size_t>(0, ok.size() - 1)(rng)]});
      }
  }
  return in;
}

// ---------------- independent reference ----------------
struct Reference {
  double sync_latency = kInf;  // expected (activation-weighted)
  double sync_energy = kInf;
  double async_latency = kInf;
  double async_period = kInf;
  double async_energy = kInf;  // under the deadline, if any
};

inline Reference brute_force(const Instance& in, const std::vector<std::pair<std::string, std::string>>& pins, double deadline = kInf,
                             bool do_async = true) {
  const Graph& g = in.g;
  const Platform& P = in.plat;
  int n = int(g.blocks.size()), q = int(P.units.size());
  auto bidx = [&](const std::string& id) { return int(g.index_of(id)); };
  // Allowed units and times.
  std::vector<std::vector<double>> w(n, std::vector<double>(q, kInf));
  std::vector<double> alpha(n);
  for (int i = 0; i < n; ++i) {
    const auto& bp = in.prof.blocks.at(g.blocks[i].id);
    alpha[i] = g.blocks[i].activation;
    for (int u = 0; u < q; ++u)
      if (g.blocks[i].has_kind(P.units[u].kind) && bp.time_ms.count(P.units[u].kind)) w[i][u] = bp.time_ms.at(P.units[u].kind).mean;
  }
  for (const auto& [b, u] : pins)
    for (int v = 0; v < q; ++v)
      if (P.units[v].id != u) w[bidx(b)][v] = kInf;
  double idle = 0;
  for (const auto& u : P.units) idle += u.power_idle_w;
  // Buffers keyed by (from, port).
  struct Buf {
    int prod;
    std::uint64_t bytes;
    std::vector<int> cons, delayed;
  };
  std::map<std::pair<std::string, std::string>, Buf> bufs;
  for (const auto& e : g.edges) {
    auto& b = bufs[{e.from, e.port}];
    b.prod = bidx(e.from);
    b.bytes = e.bytes;
    (e.delay ? b.delayed : b.cons).push_back(bidx(e.to));
  }
  auto tau = [&](const Buf& b, int uf, int ut) {
    return P.units[uf].memory == P.units[ut].memory ? 0.0 : P.transfer_ms(P.units[uf].memory, P.units[ut].memory, b.bytes);
  };
  Reference r;
  std::vector<int> a(n);
  std::function<void(int)> assign = [&](int k) {
    if (k < n) {
      for (int u = 0; u < q; ++u)
        if (w[k][u] < kInf) a[k] = u, assign(k + 1);
      return;
    }
    // Sync: blocks + one copy per (buffer, destination space).
    double lat = 0, worst = 0, act = 0;
    for (int i = 0; i < n; ++i) {
      lat += alpha[i] * w[i][a[i]];
      worst += w[i][a[i]];
      act += alpha[i] * w[i][a[i]] * (P.units[a[i]].power_active_w - P.units[a[i]].power_idle_w);
    }
    std::map<std::string, std::map<std::string, double>> link;  // async period link loads
    for (const auto& [key, b] : bufs) {
      std::set<std::string> dest;
      std::map<std::string, int> rep;
      for (int c : b.cons) dest.insert(P.units[a[c]].memory), rep[P.units[a[c]].memory] = a[c];
      for (int c : b.delayed) dest.insert(P.units[a[c]].memory), rep[P.units[a[c]].memory] = a[c];
      for (const auto& m : dest) {
        double t = tau(b, a[b.prod], rep[m]);
        if (t > 0) {
          lat += alpha[b.prod] * t;
          worst += t;
          link[P.units[a[b.prod]].memory][m] += alpha[b.prod] * t;
        }
      }
    }
    if (worst <= deadline * (1 + 1e-9)) {
      r.sync_latency = std::min(r.sync_latency, lat);
      r.sync_energy = std::min(r.sync_energy, act + lat * idle);
    }
    if (!do_async) return;
    // Async: minimum makespan over all topological orders, ASAP on the assigned units.
    std::vector<int> waiting(n, 0);
    std::vector<std::vector<std::pair<int, double>>> ins(n);  // (producer, delay if copied)
    for (const auto& [key, b] : bufs)
      for (int c : b.cons) {
        ins[c].push_back({b.prod, tau(b, a[b.prod], a[c])});
        ++waiting[c];
      }
    std::vector<double> fin(n, 0), ufree(q, 0);
    std::vector<char> done(n, 0);
    double best_mk = kInf;
    std::function<void(int, double)> order = [&](int placed, double mk) {
      if (mk >= best_mk) return;
      if (placed == n) {
        best_mk = mk;
        return;
      }
      for (int i = 0; i < n; ++i) {
        if (done[i] || waiting[i]) continue;
        double st = ufree[a[i]];
        for (auto [pr, d] : ins[i]) st = std::max(st, fin[pr] + d);
        double old = ufree[a[i]];
        fin[i] = st + w[i][a[i]];
        ufree[a[i]] = fin[i];
        done[i] = 1;
        for (const auto& [key, b] : bufs)
          if (b.prod == i)
            for (int c : b.cons) --waiting[c];
        order(placed + 1, std::max(mk, fin[i]));
        for (const auto& [key, b] : bufs)
          if (b.prod == i)
            for (int c : b.cons) ++waiting[c];
        done[i] = 0;
        ufree[a[i]] = old;
      }
    };
    order(0, 0);
    r.async_latency = std::min(r.async_latency, best_mk);
    if (best_mk <= deadline * (1 + 1e-9)) r.async_energy = std::min(r.async_energy, act + best_mk * idle);
    // Period: unit loads, link loads, recurrences (longest same-frame path j ~> i plus the
    // delayed copy, over the delay).
    std::vector<double> load(q, 0);
    for (int i = 0; i < n; ++i) load[a[i]] += alpha[i] * w[i][a[i]];
    double T = *std::max_element(load.begin(), load.end());
    for (const auto& [f, row] : link)
      for (const auto& [t, x] : row) T = std::max(T, x);
    for (const auto& e : g.edges) {
      if (!e.delay) continue;
      int i = bidx(e.from), j = bidx(e.to);
      const Buf& b = bufs.at({e.from, e.port});
      std::vector<double> dist(n, -kInf);
      dist[j] = 0;
      for (std::size_t k : g.topological_order()) {
        int m = int(k);
        if (dist[m] == -kInf) continue;
        for (const auto& [key, bb] : bufs)
          if (bb.prod == m)
            for (int c : bb.cons) dist[c] = std::max(dist[c], dist[m] + w[m][a[m]] + tau(bb, a[m], a[c]));
      }
      if (dist[i] == -kInf) continue;
      T = std::max(T, (dist[i] + w[i][a[i]] + tau(b, a[i], a[j])) / e.delay);
    }
    r.async_period = std::min(r.async_period, T);
  };
  assign(0);
  return r;
}

inline Problem problem_of(const Instance& in, const std::vector<std::pair<std::string, std::string>>& pins = {}) {
  BuildOptions bo;
  bo.pins = pins;
  return build_problem(in.g, in.prof, in.plat, bo);
}

inline Options options(const std::string& solver, Model m, Objective o) {
  Options op;
  op.solver = solver;
  op.model = m;
  op.objective = o;
  op.time_limit_s = 30;
  return op;
}

}  // namespace adequa::partition::test
