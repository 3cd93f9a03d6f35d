#include "partitioner/schedule/schedule.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <fmt/format.h>

#include "harness/util/error.hpp"

namespace adequa::partition {

std::string to_string(Model m) { return m == Model::Sync ? "sync" : "async"; }
std::string to_string(Objective o) {
  switch (o) {
    case Objective::Latency: return "latency";
    case Objective::Period: return "period";
    case Objective::Energy: return "energy";
  }
  return "?";
}
Model parse_model(const std::string& s) {
  if (s == "sync") return Model::Sync;
  if (s == "async") return Model::Async;
  throw InputError("--model", "\"" + s + "\"", "sync or async");
}
Objective parse_objective(const std::string& s) {
  if (s == "latency") return Objective::Latency;
  if (s == "period") return Objective::Period;
  if (s == "energy") return Objective::Energy;
  throw InputError("--objective", "\"" + s + "\"", "latency, period or energy");
}

double Timeline::earliest(double ready, double dur, bool insertion) const {
  if (busy.empty()) return ready;
  if (!insertion) return std::max(ready, busy.back().second);
  // Intervals are disjoint and sorted, so their ends are sorted: skip every interval that ends
  // before `ready`, then walk the gaps (§2 step 3).
  auto it = std::upper_bound(busy.begin(), busy.end(), ready, [](double r, const auto& iv) { return r < iv.second; });
  double cand = ready;
  if (it != busy.begin()) cand = std::max(ready, std::prev(it)->second);
  for (; it != busy.end(); ++it) {
    if (cand + dur <= it->first) return cand;
    cand = std::max(cand, it->second);
  }
  return cand;
}

void Timeline::insert(double start, double end) {
  // By (start, end): a zero-length block at the start of another goes first, so that the ends
  // stay sorted too (earliest() searches them).
  auto it = std::upper_bound(busy.begin(), busy.end(), std::make_pair(start, end));
  busy.insert(it, {start, end});
}

Schedule sync_schedule(const Problem& p, const Assignment& a) {
  Schedule s;
  int S = p.num_spaces();
  std::vector<std::vector<char>> shipped(p.buffers.size(), std::vector<char>(S, 0));
  double t = 0;
  for (int i : p.topo) {
    int sp = p.space_of(a[i]);
    // Same-frame inputs are copied just before their first consumer in this space.
    for (int b : p.in_buffers[i]) {
      int from = p.space_of(a[p.buffers[b].producer]);
      if (from == sp || shipped[b][sp]) continue;
      shipped[b][sp] = 1;
      double d = p.xfer_ms(b, from, sp);
      s.transfers.push_back({b, from, sp, t, t + d});
      t += d;
    }
    s.tasks.push_back({i, a[i], t, t + p.w[i][a[i]]});
    t += p.w[i][a[i]];
    // A buffer that only inter-frame consumers need in some space is copied right after its
    // producer: one copy per frame either way (§1.1), so the cost is the same.
    for (int b : p.out_buffers[i]) {
      std::vector<char> same(S, 0);
      for (int c : p.buffers[b].consumers) same[p.space_of(a[c])] = 1;
      for (int c : p.buffers[b].delayed_consumers) {
        int to = p.space_of(a[c]);
        if (to == sp || same[to] || shipped[b][to]) continue;
        shipped[b][to] = 1;
        double d = p.xfer_ms(b, sp, to);
        s.transfers.push_back({b, sp, to, t, t + d});
        t += d;
      }
    }
  }
  std::sort(s.tasks.begin(), s.tasks.end(), [](const Task& x, const Task& y) { return x.block < y.block; });
  s.makespan = t;
  return s;
}

Schedule async_schedule(const Problem& p, const Assignment& a, const std::vector<int>& order, bool insertion) {
  Schedule s;
  int B = p.num_blocks();
  std::vector<Timeline> tl(p.num_units());
  std::vector<double> finish(B, 0);
  s.tasks.resize(B);
  for (int i : order) {
    int u = a[i], sp = p.space_of(u);
    double ready = 0;
    for (int b : p.in_buffers[i]) {
      int pr = p.buffers[b].producer;
      ready = std::max(ready, finish[pr] + p.xfer_ms(b, p.space_of(a[pr]), sp));
    }
    double d = p.w[i][u];
    double st = tl[u].earliest(ready, d, insertion);
    tl[u].insert(st, st + d);
    finish[i] = st + d;
    s.tasks[i] = {i, u, st, st + d};
    s.makespan = std::max(s.makespan, st + d);
  }
  // Copies start when the producer ends and overlap freely: one per (buffer, destination space).
  int S = p.num_spaces();
  for (int b = 0; b < int(p.buffers.size()); ++b) {
    int pr = p.buffers[b].producer, from = p.space_of(a[pr]);
    std::vector<char> need(S, 0);
    for (int c : p.buffers[b].consumers) need[p.space_of(a[c])] = 1;
    for (int sp = 0; sp < S; ++sp)
      if (need[sp] && sp != from) s.transfers.push_back({b, from, sp, finish[pr], finish[pr] + p.xfer_ms(b, from, sp)});
  }
  return s;
}

Schedule async_schedule_ranked(const Problem& p, const Assignment& a) { return async_schedule(p, a, rank_order(p), true); }

double sync_latency(const Problem& p, const Assignment& a, bool expected) {
  double t = 0;
  for (int i = 0; i < p.num_blocks(); ++i) t += (expected ? p.activation[i] : 1.0) * p.w[i][a[i]];
  int S = p.num_spaces();
  if (S > 1) {
    std::vector<char> need(S);
    for (int b = 0; b < int(p.buffers.size()); ++b) {
      const auto& pb = p.buffers[b];
      std::fill(need.begin(), need.end(), 0);
      for (int c : pb.consumers) need[p.space_of(a[c])] = 1;
      for (int c : pb.delayed_consumers) need[p.space_of(a[c])] = 1;
      int from = p.space_of(a[pb.producer]);
      double f = expected ? p.activation[pb.producer] : 1.0;
      for (int sp = 0; sp < S; ++sp)
        if (need[sp] && sp != from) t += f * p.xfer_ms(b, from, sp);
    }
  }
  return t;
}

double async_period(const Problem& p, const Assignment& a) {
  int U = p.num_units(), S = p.num_spaces(), B = p.num_blocks();
  std::vector<double> load(U, 0);
  for (int i = 0; i < B; ++i) load[a[i]] += p.activation[i] * p.w[i][a[i]];
  double T = *std::max_element(load.begin(), load.end());
  // Links: one copy engine per direction, so each direction is a serial resource (§6.3).
  std::vector<std::vector<double>> link(S, std::vector<double>(S, 0));
  std::vector<char> need(S);
  for (int b = 0; b < int(p.buffers.size()); ++b) {
    const auto& pb = p.buffers[b];
    std::fill(need.begin(), need.end(), 0);
    for (int c : pb.consumers) need[p.space_of(a[c])] = 1;
    for (int c : pb.delayed_consumers) need[p.space_of(a[c])] = 1;
    int from = p.space_of(a[pb.producer]);
    for (int sp = 0; sp < S; ++sp)
      if (need[sp] && sp != from) link[from][sp] += p.activation[pb.producer] * p.xfer_ms(b, from, sp);
  }
  for (const auto& row : link)
    for (double x : row) T = std::max(T, x);
  // Recurrence bound: a delayed edge i -> j closes a cycle with every same-frame path j ~> i;
  // T >= (longest such path + the delayed copy) / delay (the iteration bound).
  for (const auto& r : p.recurrences) {
    std::vector<double> dist(B, -kInf);
    dist[r.to] = 0;
    for (int i : p.topo) {
      if (dist[i] == -kInf) continue;
      double fin = dist[i] + p.w[i][a[i]];
      for (int b : p.out_buffers[i])
        for (int c : p.buffers[b].consumers)
          dist[c] = std::max(dist[c], fin + p.xfer_ms(b, p.space_of(a[i]), p.space_of(a[c])));
    }
    if (dist[r.from] == -kInf) continue;
    double cyc = dist[r.from] + p.w[r.from][a[r.from]] + p.xfer_ms(r.buffer, p.space_of(a[r.from]), p.space_of(a[r.to]));
    T = std::max(T, cyc / r.delay);
  }
  return T;
}

double frame_energy(const Problem& p, const Assignment& a, double frame_ms) {
  double e = 0, idle = 0;
  for (const auto& u : p.units) idle += u.power_idle_w;
  for (int i = 0; i < p.num_blocks(); ++i) {
    const auto& u = p.units[a[i]];
    e += p.activation[i] * p.w[i][a[i]] * (u.power_active_w - u.power_idle_w);
  }
  return e + frame_ms * idle;
}

Evaluation evaluate(const Problem& p, const Assignment& a, Model m, Objective o, const Schedule& s) {
  Evaluation ev;
  if (m == Model::Sync) {
    ev.latency_ms = sync_latency(p, a, true);
    ev.worst_latency_ms = sync_latency(p, a, false);
    ev.period_ms = ev.latency_ms;
  } else {
    ev.latency_ms = s.makespan;
    ev.worst_latency_ms = s.makespan;
    ev.period_ms = async_period(p, a);
  }
  ev.energy_mj = frame_energy(p, a, ev.latency_ms);
  ev.objective = o == Objective::Latency ? ev.latency_ms : o == Objective::Period ? ev.period_ms : ev.energy_mj;
  return ev;
}

std::vector<std::string> check_schedule(const Problem& p, const Assignment& a, Model m, const Schedule& s) {
  std::vector<std::string> err;
  const double eps = 1e-9;
  auto tol = [&](double x) { return eps * std::max(1.0, std::abs(x)); };
  int B = p.num_blocks();
  if (int(a.size()) != B) return {fmt::format("assignment has {} entries for {} blocks", a.size(), B)};
  std::vector<const Task*> of(B, nullptr);
  for (const auto& t : s.tasks) {
    if (t.block < 0 || t.block >= B) {
      err.push_back(fmt::format("task for unknown block index {}", t.block));
      continue;
    }
    if (of[t.block]) err.push_back("block " + p.blocks[t.block] + " scheduled twice");
    of[t.block] = &t;
  }
  for (int i = 0; i < B; ++i) {
    const Task* t = of[i];
    if (!t) {
      err.push_back("block " + p.blocks[i] + " not scheduled");
      continue;
    }
    if (a[i] < 0 || a[i] >= p.num_units() || !p.allowed(i, a[i])) {
      err.push_back("block " + p.blocks[i] + " on a unit that cannot run it");
      continue;
    }
    if (t->unit != a[i]) err.push_back("block " + p.blocks[i] + " scheduled on " + p.units[t->unit].id + ", mapped to " + p.units[a[i]].id);
    if (t->start < -eps) err.push_back("block " + p.blocks[i] + " starts before 0");
    if (std::abs((t->end - t->start) - p.w[i][a[i]]) > tol(t->end))
      err.push_back(fmt::format("block {} lasts {} ms, its cost is {} ms", p.blocks[i], t->end - t->start, p.w[i][a[i]]));
  }
  if (!err.empty()) return err;
  // Precedence with transfer delays (transfers indexed by buffer: checking stays O(E + T)).
  std::vector<std::vector<const Transfer*>> by_buffer(p.buffers.size());
  for (const auto& tr : s.transfers)
    if (tr.buffer >= 0 && tr.buffer < int(p.buffers.size())) by_buffer[tr.buffer].push_back(&tr);
  for (int j = 0; j < B; ++j)
    for (int b : p.in_buffers[j]) {
      int i = p.buffers[b].producer;
      int from = p.space_of(a[i]), to = p.space_of(a[j]);
      if (from == to) {
        if (of[j]->start < of[i]->end - tol(of[i]->end))
          err.push_back(fmt::format("{} starts at {} before its input from {} ends at {}", p.blocks[j], of[j]->start, p.blocks[i], of[i]->end));
        continue;
      }
      const Transfer* x = nullptr;
      for (const Transfer* tr : by_buffer[b])
        if (tr->from_space == from && tr->to_space == to) x = tr;
      if (!x) {
        err.push_back("no transfer of " + p.buffers[b].name + " to " + p.spaces[to] + " for " + p.blocks[j]);
        continue;
      }
      if (x->start < of[i]->end - tol(of[i]->end)) err.push_back("transfer of " + p.buffers[b].name + " starts before its producer ends");
      if (x->end - x->start < p.xfer_ms(b, from, to) - tol(x->end)) err.push_back("transfer of " + p.buffers[b].name + " shorter than its cost");
      if (of[j]->start < x->end - tol(x->end))
        err.push_back(fmt::format("{} starts at {} before its input {} arrives at {}", p.blocks[j], of[j]->start, p.buffers[b].name, x->end));
    }
  // Unit exclusivity.
  std::vector<std::vector<std::pair<double, double>>> per_unit(p.num_units());
  for (const auto& t : s.tasks) per_unit[t.unit].push_back({t.start, t.end});
  for (int u = 0; u < p.num_units(); ++u) {
    auto& v = per_unit[u];
    std::sort(v.begin(), v.end());
    for (std::size_t k = 1; k < v.size(); ++k)
      if (v[k].first < v[k - 1].second - tol(v[k - 1].second))
        err.push_back(fmt::format("unit {} runs two blocks at once ({}-{} and {}-{})", p.units[u].id, v[k - 1].first, v[k - 1].second, v[k].first, v[k].second));
  }
  // Sync: one host thread does everything, copies included.
  if (m == Model::Sync) {
    std::vector<std::pair<double, double>> all;
    for (const auto& t : s.tasks)
      if (t.end > t.start) all.push_back({t.start, t.end});
    for (const auto& t : s.transfers)
      if (t.end > t.start) all.push_back({t.start, t.end});
    std::sort(all.begin(), all.end());
    for (std::size_t k = 1; k < all.size(); ++k)
      if (all[k].first < all[k - 1].second - tol(all[k - 1].second)) {
        err.push_back("sync schedule overlaps two activities on the host thread");
        break;
      }
  }
  double mk = 0;
  for (const auto& t : s.tasks) mk = std::max(mk, t.end);
  if (std::abs(mk - s.makespan) > tol(mk) && m == Model::Async) err.push_back(fmt::format("makespan {} but the last block ends at {}", s.makespan, mk));
  return err;
}

std::vector<double> mean_w(const Problem& p, const RankOptions& o) {
  std::vector<double> out(p.num_blocks(), 0);
  for (int i = 0; i < p.num_blocks(); ++i) {
    if (o.mean_over_kinds) {
      std::map<std::string, double> by_kind;
      for (int u = 0; u < p.num_units(); ++u)
        if (p.allowed(i, u)) {
          auto it = by_kind.find(p.units[u].kind);
          by_kind[p.units[u].kind] = it == by_kind.end() ? p.w[i][u] : std::min(it->second, p.w[i][u]);
        }
      double s = 0;
      for (const auto& [k, x] : by_kind) s += x;
      out[i] = s / double(by_kind.size());
    } else {
      double s = 0;
      int n = 0;
      for (int u = 0; u < p.num_units(); ++u)
        if (p.allowed(i, u)) s += p.w[i][u], ++n;
      out[i] = s / n;
    }
  }
  return out;
}

std::vector<double> mean_comm(const Problem& p, const RankOptions& o) {
  std::vector<double> out(p.buffers.size(), 0);
  int U = p.num_units();
  for (int b = 0; b < int(p.buffers.size()); ++b) {
    double s = 0;
    long n = 0;
    for (int u = 0; u < U; ++u)
      for (int v = 0; v < U; ++v) {
        if (u == v) continue;
        int su = p.space_of(u), sv = p.space_of(v);
        if (su == sv) {
          if (o.comm_over_all_pairs) ++n;
          continue;
        }
        s += p.xfer_ms(b, su, sv);
        ++n;
      }
    out[b] = n ? s / double(n) : 0.0;
  }
  return out;
}

std::vector<double> upward_rank(const Problem& p, const RankOptions& o) {
  auto wb = mean_w(p, o);
  auto cb = mean_comm(p, o);
  std::vector<double> r(p.num_blocks(), 0);
  for (auto it = p.topo.rbegin(); it != p.topo.rend(); ++it) {
    int i = *it;
    double m = 0;
    for (int b : p.out_buffers[i])
      for (int c : p.buffers[b].consumers) m = std::max(m, cb[b] + r[c]);
    r[i] = wb[i] + m;
  }
  return r;
}

std::vector<double> downward_rank(const Problem& p, const RankOptions& o) {
  auto wb = mean_w(p, o);
  auto cb = mean_comm(p, o);
  std::vector<double> r(p.num_blocks(), 0);
  for (int i : p.topo)
    for (int b : p.in_buffers[i]) {
      int m = p.buffers[b].producer;
      r[i] = std::max(r[i], r[m] + wb[m] + cb[b]);
    }
  return r;
}

std::vector<int> rank_order(const Problem& p, const RankOptions& o) {
  auto ru = upward_rank(p, o);
  auto rd = downward_rank(p, o);
  std::vector<int> topo_pos(p.num_blocks());
  for (int k = 0; k < p.num_blocks(); ++k) topo_pos[p.topo[k]] = k;
  std::vector<int> order(p.topo);
  // Decreasing rank_u is topological when w-bar > 0; with zero-cost blocks a successor can tie
  // its predecessor, so ties go topologically first (§2 step 2). A relative tolerance keeps
  // equal ranks computed along different paths equal.
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
    double tolr = 1e-12 * std::max({1.0, std::abs(ru[x]), std::abs(ru[y])});
    if (std::abs(ru[x] - ru[y]) > tolr) return ru[x] > ru[y];
    if (topo_pos[x] != topo_pos[y]) return topo_pos[x] < topo_pos[y];
    if (rd[x] != rd[y]) return rd[x] > rd[y];
    return x < y;
  });
  // Guard: a predecessor must come first (possible only with zero or tied ranks).
  std::vector<int> pos(p.num_blocks());
  for (int k = 0; k < int(order.size()); ++k) pos[order[k]] = k;
  bool ok = true;
  for (int i = 0; i < p.num_blocks() && ok; ++i)
    for (int pr : p.preds[i]) ok = ok && pos[pr] < pos[i];
  if (!ok) return p.topo;
  return order;
}

json schedule_json(const Problem& p, const Schedule& s) {
  std::vector<Task> t = s.tasks;
  std::sort(t.begin(), t.end(), [](const Task& a, const Task& b) { return a.start != b.start ? a.start < b.start : a.block < b.block; });
  json out = json::array();
  for (const auto& x : t)
    out.push_back({{"block", p.blocks[x.block]}, {"unit", p.units[x.unit].id}, {"start_ms", x.start}, {"end_ms", x.end}});
  return out;
}

json transfers_json(const Problem& p, const Schedule& s) {
  json out = json::array();
  for (const auto& x : s.transfers)
    out.push_back({{"buffer", p.buffers[x.buffer].name},
                   {"from", p.spaces[x.from_space]},
                   {"to", p.spaces[x.to_space]},
                   {"bytes", p.buffers[x.buffer].bytes},
                   {"start_ms", x.start},
                   {"end_ms", x.end}});
  return out;
}

json chrome_trace(const Problem& p, const Schedule& s, const std::string& title) {
  json ev = json::array();
  ev.push_back({{"name", "process_name"}, {"ph", "M"}, {"pid", 1}, {"args", {{"name", "predicted: " + title}}}});
  for (int u = 0; u < p.num_units(); ++u)
    ev.push_back({{"name", "thread_name"}, {"ph", "M"}, {"pid", 1}, {"tid", u}, {"args", {{"name", p.units[u].id}}}});
  int S = p.num_spaces();
  auto link_tid = [&](int a, int b) { return p.num_units() + a * S + b; };
  for (int a = 0; a < S; ++a)
    for (int b = 0; b < S; ++b)
      if (a != b)
        ev.push_back({{"name", "thread_name"}, {"ph", "M"}, {"pid", 1}, {"tid", link_tid(a, b)}, {"args", {{"name", "link " + p.spaces[a] + "->" + p.spaces[b]}}}});
  for (const auto& t : s.tasks)
    ev.push_back({{"name", p.blocks[t.block]}, {"cat", "block"}, {"ph", "X"}, {"pid", 1}, {"tid", t.unit},
                  {"ts", t.start * 1e3}, {"dur", (t.end - t.start) * 1e3}});
  for (const auto& x : s.transfers)
    ev.push_back({{"name", "xfer:" + p.buffers[x.buffer].name}, {"cat", "transfer"}, {"ph", "X"}, {"pid", 1},
                  {"tid", link_tid(x.from_space, x.to_space)}, {"ts", x.start * 1e3}, {"dur", (x.end - x.start) * 1e3},
                  {"args", {{"bytes", p.buffers[x.buffer].bytes}}}});
  return {{"traceEvents", ev}, {"displayTimeUnit", "ms"}};
}

json gantt_data(const Problem& p, const Schedule& s, const std::string& title) {
  json rows = json::array();
  for (const auto& u : p.units) rows.push_back(u.id);
  int S = p.num_spaces();
  for (int a = 0; a < S; ++a)
    for (int b = 0; b < S; ++b)
      if (a != b) rows.push_back("link " + p.spaces[a] + "->" + p.spaces[b]);
  json bars = json::array();
  for (const auto& t : s.tasks)
    bars.push_back({{"row", p.units[t.unit].id}, {"label", p.blocks[t.block]}, {"start_ms", t.start}, {"end_ms", t.end}, {"kind", "block"}});
  for (const auto& x : s.transfers)
    bars.push_back({{"row", "link " + p.spaces[x.from_space] + "->" + p.spaces[x.to_space]},
                    {"label", p.buffers[x.buffer].name},
                    {"start_ms", x.start},
                    {"end_ms", x.end},
                    {"kind", "transfer"}});
  return {{"title", title}, {"rows", rows}, {"bars", bars}, {"makespan_ms", s.makespan}};
}

}  // namespace adequa::partition
