// The async MILP of partitioning.md §6.2 (latency, energy) and §6.3 (period), generalised from
// "k cores + one GPU" to any set of units: x_iu assignment binaries, start times S_i, per-edge copy
// indicators z, one order binary per unordered pair not already ordered by a path, big-M
// disjunctions per shared unit. Solved with GLPK's branch and cut, seeded with the better of the
// HEFT and PEFT schedules (a cutoff row and a heuristic solution).
#include <glpk.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <numeric>

#include <fmt/format.h>

#include "harness/util/signal.hpp"
#include "partitioner/solve/solver.hpp"

namespace adequa::partition {

namespace {

// Thrown while the model is built when the time limit passes or SIGINT/SIGTERM arrives.
struct BuildStopped {
  Termination why;
  long long added;  // rows and columns made so far
};

struct Lp {
  glp_prob* lp = glp_create_prob();
  ~Lp() { glp_delete_prob(lp); }
  std::vector<double> seed;  // heuristic solution, 1-based; empty when none
  std::chrono::steady_clock::time_point end;  // the time limit
  long long added = 0;
  // Polled every 256 rows or columns, so that a large model stops within milliseconds.
  void poll() {
    if ((++added & 255) != 0) return;
    check();
  }
  void check() const {
    if (interrupt_requested()) throw BuildStopped{Termination::Interrupted, added};
    if (std::chrono::steady_clock::now() >= end) throw BuildStopped{Termination::TimeLimit, added};
  }
  int col(const std::string& name, int kind, double lb, double ub, double obj = 0) {
    poll();
    int c = glp_add_cols(lp, 1);
    glp_set_col_name(lp, c, name.c_str());
    glp_set_col_kind(lp, c, kind);
    if (kind == GLP_BV) glp_set_col_bnds(lp, c, ub <= 0 ? GLP_FX : GLP_DB, 0, ub <= 0 ? 0 : 1);
    else glp_set_col_bnds(lp, c, lb == ub ? GLP_FX : GLP_DB, lb, ub);
    glp_set_obj_coef(lp, c, obj);
    return c;
  }
  // sum coef * col >= lb
  void geq(const std::vector<std::pair<int, double>>& terms, double lb) {
    std::vector<int> idx{0};
    std::vector<double> val{0};
    // Merge duplicate columns (GLPK rejects them).
    std::vector<std::pair<int, double>> t = terms;
    std::sort(t.begin(), t.end());
    for (const auto& [c, v] : t) {
      if (idx.size() > 1 && idx.back() == c) val.back() += v;
      else idx.push_back(c), val.push_back(v);
    }
    poll();
    int r = glp_add_rows(lp, 1);
    glp_set_row_bnds(lp, r, GLP_LO, lb, 0);
    glp_set_mat_row(lp, r, int(idx.size()) - 1, idx.data(), val.data());
  }
};

struct CallbackData {
  Lp* lp;
  bool seeded = false;
  bool integral = false;     // the objective of every integer solution is an integer
  double root_bound = -kInf;  // combinatorial bound on the objective
  double bound = -kInf;       // best bound proven so far (GLPK's open nodes, the root bound)
  Termination stop = Termination::Optimal;  // why the callback ended the search, if it did
  bool proven = false;                      // it ended it because the bound met the incumbent
  long long nodes = 0;
};

// GLPK calls this at every stage of every node: it seeds the incumbent, stops on SIGINT/SIGTERM
// or the time limit (glp_ios_terminate), and stops as soon as the least bound of the open nodes
// reaches the incumbent (with integral objectives, once its ceiling does).
void callback(glp_tree* tree, void* info) {
  auto* d = static_cast<CallbackData*>(info);
  int t_cnt = 0;
  glp_ios_tree_size(tree, nullptr, nullptr, &t_cnt);
  d->nodes = std::max<long long>(d->nodes, t_cnt);
  if (interrupt_requested()) {
    d->stop = Termination::Interrupted;
    glp_ios_terminate(tree);
    return;
  }
  if (std::chrono::steady_clock::now() >= d->lp->end) {
    d->stop = Termination::TimeLimit;
    glp_ios_terminate(tree);
    return;
  }
  if (glp_ios_reason(tree) == GLP_IHEUR && !d->seeded && !d->lp->seed.empty()) {
    d->seeded = true;
    glp_ios_heur_sol(tree, d->lp->seed.data());
  }
  // At GLP_ISELECT every open node is in the active list: the least local bound is global.
  if (int best = glp_ios_reason(tree) == GLP_ISELECT ? glp_ios_best_node(tree) : 0; best > 0) {
    double b = std::max(glp_ios_node_bound(tree, best), d->root_bound);
    if (d->integral) b = std::ceil(b - 1e-6);
    d->bound = std::max(d->bound, b);
    glp_prob* P = glp_ios_get_prob(tree);
    int st = glp_mip_status(P);
    if (st == GLP_FEAS || st == GLP_OPT) {
      double inc = glp_mip_obj_val(P);
      if (d->bound >= inc - 1e-9 * std::max(1.0, std::abs(inc))) {
        d->proven = true;
        d->bound = inc;
        glp_ios_terminate(tree);
      }
    }
  }
}

// Tests force a GLPK failure with ADEQUA_MILP_FAULT=simplex:CODE or intopt:CODE: the call is made
// and its return code replaced, so that the failure path is the one a real failure takes.
int fault(const char* stage, int ret) {
  const char* f = std::getenv("ADEQUA_MILP_FAULT");
  if (!f) return ret;
  std::string s = f, want = std::string(stage) + ":";
  if (s.rfind(want, 0) != 0) return ret;
  return std::atoi(s.c_str() + want.size());
}

}  // namespace

Summary solve_milp(const Problem& p, const Options& o) {
  int B = p.num_blocks(), U = p.num_units(), S = p.num_spaces();
  glp_term_out(GLP_OFF);
  bool sched = o.objective != Objective::Period || o.deadline_ms.has_value();
  bool period = o.objective == Objective::Period;
  double idle = 0;
  for (const auto& u : p.units) idle += u.power_idle_w;

  auto t_start = std::chrono::steady_clock::now();
  auto end = t_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(o.time_limit_s));
  // Incumbent from HEFT/PEFT.
  Summary inc;
  std::string seed_name = "no heuristic (none met the deadline)";
  for (auto* f : {&solve_heft, &solve_peft}) {
    Summary h = f(p, o);
    h.solver = "seed";
    finish_summary(p, o, h);
    if (h.feasible && (inc.assignment.empty() || h.objective_value < inc.objective_value)) {
      inc = h;
      seed_name = f == &solve_heft ? "heft" : "peft";
    }
  }
  // What the solver hands back when it stops early: the seed, said to be one.
  auto from_seed = [&](Termination why, const std::string& message) {
    Summary r;
    if (!inc.assignment.empty()) {
      r.assignment = inc.assignment;
      r.schedule = inc.schedule;
    }
    r.termination = why;
    r.message = message + "; best schedule so far from " + seed_name;
    return r;
  };
  if (interrupt_requested()) return from_seed(Termination::Interrupted, "milp: interrupted before the model was built");
  // Makespan lower bound (critical path, ceil(work / units), bnb's tail bound): a cut on C_max,
  // and for latency a proof without any model when the seed already meets it.
  double mk_lb = sched ? makespan_lower_bound(p, o) : 0.0;
  bool latency = sched && o.objective == Objective::Latency;
  bool integral = latency && integral_times(p);
  if (latency && !inc.assignment.empty() && bound_reaches(mk_lb, inc.objective_value)) {
    Summary r = from_seed(Termination::Optimal, "");
    r.optimal = true;
    r.lower_bound = inc.objective_value;
    r.message = fmt::format("milp: the {} schedule meets the makespan lower bound {:.6g}: optimal, no model needed", seed_name, mk_lb);
    return r;
  }
  try {

  double M = 1;
  for (int i = 0; i < B; ++i) {
    double mx = 0;
    for (int u = 0; u < U; ++u)
      if (p.allowed(i, u)) mx = std::max(mx, p.w[i][u]);
    M += mx;
  }
  for (int b = 0; b < int(p.buffers.size()); ++b) {
    double mx = 0;
    for (int s = 0; s < S; ++s)
      for (int t = 0; t < S; ++t) mx = std::max(mx, p.xfer_ms(b, s, t));
    M += mx * double(p.buffers[b].consumers.size() + p.buffers[b].delayed_consumers.size());
  }

  Lp L;
  L.end = end;
  glp_set_obj_dir(L.lp, GLP_MIN);
  // Assignment binaries with core symmetry broken (§6.2 practical notes): within a group of
  // identical units, the block at topological position k may use only the first k + 1.
  std::vector<int> topo_pos(B);
  for (int k = 0; k < B; ++k) topo_pos[p.topo[k]] = k;
  auto groups = p.symmetry_groups();
  std::vector<int> rank_in_group(U, 0);
  for (int u = 0; u < U; ++u)
    for (int v = 0; v < u; ++v)
      if (groups[v] == groups[u]) ++rank_in_group[u];
  std::vector<std::vector<int>> x(B, std::vector<int>(U, 0));
  for (int i = 0; i < B; ++i) {
    std::vector<std::pair<int, double>> one;
    for (int u = 0; u < U; ++u) {
      if (!p.allowed(i, u)) continue;
      double obj = o.objective == Objective::Energy
                       ? p.activation[i] * p.w[i][u] * (p.units[u].power_active_w - p.units[u].power_idle_w)
                       : 0;
      bool off = rank_in_group[u] > topo_pos[i];
      x[i][u] = L.col(fmt::format("x_{}_{}", i, u), GLP_BV, 0, off ? 0 : 1, obj);
      one.push_back({x[i][u], 1});
    }
    L.geq(one, 1);
    std::vector<std::pair<int, double>> neg;
    for (auto [c, v] : one) neg.push_back({c, -v});
    L.geq(neg, -1);
  }
  // Identical units are used in order (the seed is relabelled to match below): a block goes on the
  // k-th unit of a group only if a block before it in topological order is on the (k-1)-th.
  for (int u = 0; u < U; ++u) {
    int prev = -1;
    for (int v = u - 1; v >= 0 && prev < 0; --v)
      if (groups[v] == groups[u]) prev = v;
    if (prev < 0) continue;
    std::vector<std::pair<int, double>> before;
    for (int k = 0; k < B; ++k) {
      int i = p.topo[k];
      if (x[i][u] && rank_in_group[u] <= k) {
        std::vector<std::pair<int, double>> r = before;
        r.push_back({x[i][u], -1});
        L.geq(r, 0);
      }
      if (x[i][prev]) before.push_back({x[i][prev], 1});
    }
  }
  auto proc = [&](int i, double sign, std::vector<std::pair<int, double>>& t) {
    for (int u = 0; u < U; ++u)
      if (x[i][u]) t.push_back({x[i][u], sign * p.w[i][u]});
  };
  auto space_terms = [&](int i, int s, double coef, std::vector<std::pair<int, double>>& t) {
    for (int u = 0; u < U; ++u)
      if (x[i][u] && p.space_of(u) == s) t.push_back({x[i][u], coef});
  };
  auto can_be_in = [&](int i, int s) {
    for (int u = 0; u < U; ++u)
      if (x[i][u] && p.space_of(u) == s) return true;
    return false;
  };
  // Copy indicators per (buffer, consumer, from space, to space): z >= y_i,s + y_j,s' - 1.
  struct Z {
    int col;
    double tau;
  };
  std::map<std::pair<int, int>, std::vector<Z>> zs;  // (buffer, consumer) -> copies
  auto edge_z = [&](int b, int j) -> const std::vector<Z>& {
    auto key = std::make_pair(b, j);
    auto it = zs.find(key);
    if (it != zs.end()) return it->second;
    std::vector<Z> v;
    int i = p.buffers[b].producer;
    for (int s = 0; s < S; ++s)
      for (int t = 0; t < S; ++t) {
        if (s == t || !can_be_in(i, s) || !can_be_in(j, t)) continue;
        double tau = p.xfer_ms(b, s, t);
        if (tau <= 0) continue;
        int c = L.col(fmt::format("z_{}_{}_{}_{}", b, j, s, t), GLP_CV, 0, 1);
        std::vector<std::pair<int, double>> r{{c, 1}};
        space_terms(i, s, -1, r);
        space_terms(j, t, -1, r);
        L.geq(r, -1);
        v.push_back({c, tau});
      }
    return zs[key] = v;
  };

  double cutoff = inc.assignment.empty() ? kInf : inc.objective_value;
  int Ccol = 0, Tcol = 0;
  std::vector<int> Scol(B, 0);
  std::vector<std::vector<char>> reach(B, std::vector<char>(B, 0));
  for (auto it = p.topo.rbegin(); it != p.topo.rend(); ++it) {
    int i = *it;
    L.check();
    for (int s : p.succs[i]) {
      reach[i][s] = 1;
      for (int k = 0; k < B; ++k)
        if (reach[s][k]) reach[i][k] = 1;
    }
  }
  std::map<std::pair<int, int>, int> ocol;
  double H = M;
  if (sched) {
    double cmax = M;
    if (o.deadline_ms) cmax = std::min(cmax, *o.deadline_ms);
    if (!period && o.objective == Objective::Latency && cutoff < kInf) cmax = std::min(cmax, cutoff * (1 + 1e-9) + 1e-9);
    // Horizon H: the serial bound M, tightened by the deadline and, for latency, by the
    // incumbent (an optimum is never later than the HEFT/PEFT makespan).
    H = cmax;
    if (integral) {
      // GLPK refuses an integer column with fractional bounds (glp_intopt: GLP_EBOUND).
      cmax = std::floor(cmax + 1e-6);
      mk_lb = std::ceil(mk_lb - 1e-9);
    }
    if (mk_lb > cmax) {
      // Only a deadline below the bound can do this (the seed's makespan is at least the bound).
      if (o.deadline_ms && *o.deadline_ms < mk_lb * (1 - 1e-9)) {
        Summary r;
        r.termination = Termination::Infeasible;
        r.lower_bound = mk_lb;
        r.message = fmt::format("milp: every schedule takes at least {:.6g} ms, over the deadline", mk_lb);
        return r;
      }
      mk_lb = cmax;
    }
    // C_max >= the makespan lower bound (a cut the LP relaxation does not find by itself); an
    // integer when every time is one, so that GLPK rounds its bounds up.
    Ccol = L.col("Cmax", integral ? GLP_IV : GLP_CV, mk_lb, cmax,
                 o.objective == Objective::Latency ? 1.0 : o.objective == Objective::Energy ? idle : 0.0);
    for (int i = 0; i < B; ++i) Scol[i] = L.col(fmt::format("S_{}", i), GLP_CV, 0, H);
    // Valid inequalities that tighten the LP relaxation: C_max is at least each unit's load,
    // and at least the end of block i plus the minimum-cost path that must follow it.
    for (int u = 0; u < U; ++u) {
      std::vector<std::pair<int, double>> r{{Ccol, 1}};
      for (int i = 0; i < B; ++i)
        if (x[i][u]) r.push_back({x[i][u], -p.w[i][u]});
      L.geq(r, 0);
    }
    std::vector<double> tail(B, 0);  // longest min-cost path strictly after i
    for (auto it = p.topo.rbegin(); it != p.topo.rend(); ++it)
      for (int s : p.succs[*it]) tail[*it] = std::max(tail[*it], p.min_w(s) + tail[s]);
    for (int j = 0; j < B; ++j)
      for (int b : p.in_buffers[j]) {
        int i = p.buffers[b].producer;
        std::vector<std::pair<int, double>> r{{Scol[j], 1}, {Scol[i], -1}};
        proc(i, -1, r);
        for (const auto& z : edge_z(b, j)) r.push_back({z.col, -z.tau});
        L.geq(r, 0);
      }
    for (int i = 0; i < B; ++i) {
      std::vector<std::pair<int, double>> r{{Ccol, 1}, {Scol[i], -1}};
      proc(i, -1, r);
      L.geq(r, tail[i]);
    }
    // Disjunctions for pairs that may share a unit and are not ordered by a path.
    for (int i = 0; i < B; ++i)
      for (int j = i + 1; j < B; ++j) {
        if (reach[i][j] || reach[j][i]) continue;
        for (int u = 0; u < U; ++u) {
          if (!x[i][u] || !x[j][u]) continue;
          auto key = std::make_pair(i, j);
          if (!ocol.count(key)) ocol[key] = L.col(fmt::format("o_{}_{}", i, j), GLP_BV, 0, 1);
          int oc = ocol[key];
          // Start times lie in [0, H], so M_i = H + w_iu makes a relaxed row harmless
          // (S_i + w_iu - M_i <= 0 <= S_j) and is the tightest such constant.
          const double Mi = H + p.w[i][u], Mj = H + p.w[j][u];
          // o = 1: i before j. S_j >= S_i + w_iu - Mi((1 - o) + (1 - x_iu) + (1 - x_ju))
          L.geq({{Scol[j], 1}, {Scol[i], -1}, {oc, -Mi}, {x[i][u], -Mi}, {x[j][u], -Mi}}, p.w[i][u] - 3 * Mi);
          // o = 0: j before i. S_i >= S_j + w_ju - Mj(o + (1 - x_iu) + (1 - x_ju))
          L.geq({{Scol[i], 1}, {Scol[j], -1}, {oc, Mj}, {x[i][u], -Mj}, {x[j][u], -Mj}}, p.w[j][u] - 2 * Mj);
        }
      }
  }
  if (period) {
    Tcol = L.col("T", GLP_CV, 0, M * double(std::max(1, B)), 1.0);
    for (int u = 0; u < U; ++u) {
      std::vector<std::pair<int, double>> r{{Tcol, 1}};
      for (int i = 0; i < B; ++i)
        if (x[i][u]) r.push_back({x[i][u], -p.activation[i] * p.w[i][u]});
      L.geq(r, 0);
    }
    // Link loads per direction: ship_b,s,t >= y_producer,s + y_consumer,t - 1 for each consumer.
    std::vector<std::vector<std::vector<std::pair<int, double>>>> link(S, std::vector<std::vector<std::pair<int, double>>>(S));
    for (int b = 0; b < int(p.buffers.size()); ++b) {
      const auto& pb = p.buffers[b];
      std::vector<int> cons = pb.consumers;
      cons.insert(cons.end(), pb.delayed_consumers.begin(), pb.delayed_consumers.end());
      for (int s = 0; s < S; ++s)
        for (int t = 0; t < S; ++t) {
          if (s == t || !can_be_in(pb.producer, s)) continue;
          double tau = p.xfer_ms(b, s, t);
          if (tau <= 0) continue;
          int c = 0;
          for (int j : cons) {
            if (!can_be_in(j, t)) continue;
            if (!c) c = L.col(fmt::format("ship_{}_{}_{}", b, s, t), GLP_CV, 0, 1);
            std::vector<std::pair<int, double>> r{{c, 1}};
            space_terms(pb.producer, s, -1, r);
            space_terms(j, t, -1, r);
            L.geq(r, -1);
          }
          if (c) link[s][t].push_back({c, -p.activation[pb.producer] * tau});
        }
    }
    for (int s = 0; s < S; ++s)
      for (int t = 0; t < S; ++t)
        if (!link[s][t].empty()) {
          auto r = link[s][t];
          r.push_back({Tcol, 1});
          L.geq(r, 0);
        }
    // Recurrence bounds (§6.3) with path potentials a_k on the blocks between the two ends.
    for (std::size_t ri = 0; ri < p.recurrences.size(); ++ri) {
      const auto& rc = p.recurrences[ri];
      std::vector<int> pot(B, 0);
      for (int k = 0; k < B; ++k) {
        bool from_to = k == rc.to || reach[rc.to][k];
        bool to_from = k == rc.from || reach[k][rc.from];
        if (from_to && to_from) pot[k] = L.col(fmt::format("a_{}_{}", ri, k), GLP_CV, 0, M * B);
      }
      if (!pot[rc.from]) continue;
      for (int k = 0; k < B; ++k) {
        if (!pot[k]) continue;
        for (int b : p.in_buffers[k]) {
          int m = p.buffers[b].producer;
          if (!pot[m]) continue;
          std::vector<std::pair<int, double>> r{{pot[k], 1}, {pot[m], -1}};
          proc(m, -1, r);
          for (const auto& z : edge_z(b, k)) r.push_back({z.col, -z.tau});
          L.geq(r, 0);
        }
      }
      std::vector<std::pair<int, double>> r{{Tcol, double(rc.delay)}, {pot[rc.from], -1}};
      proc(rc.from, -1, r);
      for (const auto& z : edge_z(rc.buffer, rc.to)) r.push_back({z.col, -z.tau});
      L.geq(r, 0);
    }
  }
  if (cutoff < kInf && o.objective == Objective::Energy) {
    // Objective cutoff row: energy <= incumbent.
    std::vector<std::pair<int, double>> r;
    for (int i = 0; i < B; ++i)
      for (int u = 0; u < U; ++u)
        if (x[i][u]) r.push_back({x[i][u], -p.activation[i] * p.w[i][u] * (p.units[u].power_active_w - p.units[u].power_idle_w)});
    r.push_back({Ccol, -idle});
    L.geq(r, -(cutoff * (1 + 1e-9) + 1e-9));
  }

  // Heuristic solution from the incumbent schedule (latency and energy models).
  if (!inc.assignment.empty() && sched && !period) {
    int n = glp_get_num_cols(L.lp);
    L.seed.assign(n + 1, 0);
    // Relabel identical units by first use in topological order, so that the seed obeys the
    // symmetry restriction on x.
    Assignment a = inc.assignment;
    {
      std::vector<int> relabel(U, -1), next_rank(U, 0);
      std::vector<std::vector<int>> members(U);
      for (int u = 0; u < U; ++u) members[groups[u]].push_back(u);
      for (int i : p.topo) {
        int u = a[i];
        if (relabel[u] < 0) relabel[u] = members[groups[u]][next_rank[groups[u]]++];
      }
      for (int i = 0; i < B; ++i) a[i] = relabel[a[i]];
    }
    for (int i = 0; i < B; ++i) {
      L.seed[x[i][a[i]]] = 1;
      L.seed[Scol[i]] = inc.schedule.tasks[i].start;
    }
    L.seed[Ccol] = inc.schedule.makespan;
    for (const auto& [key, v] : zs) {
      auto [b, j] = key;
      int i = p.buffers[b].producer;
      for (int s = 0, k = 0; s < S; ++s)
        for (int t = 0; t < S; ++t) {
          if (s == t || !can_be_in(i, s) || !can_be_in(j, t) || p.xfer_ms(b, s, t) <= 0) continue;
          L.seed[v[k++].col] = (p.space_of(a[i]) == s && p.space_of(a[j]) == t) ? 1 : 0;
        }
    }
    for (const auto& [key, c] : ocol) L.seed[c] = inc.schedule.tasks[key.first].start <= inc.schedule.tasks[key.second].start ? 1 : 0;
  }

  // Root LP in slices of at most 250 ms (glp_simplex has no callback): between slices the time
  // limit and SIGINT/SIGTERM are checked, and the next slice goes on from the same basis.
  glp_smcp sm;
  glp_init_smcp(&sm);
  sm.msg_lev = GLP_MSG_OFF;
  auto left_ms = [&] { return std::chrono::duration<double, std::milli>(end - std::chrono::steady_clock::now()).count(); };
  std::string glpk = fmt::format("GLPK {} ({} columns, {} rows)", glp_version(), glp_get_num_cols(L.lp), glp_get_num_rows(L.lp));
  int lp_ret = 0;
  for (;;) {
    if (interrupt_requested()) return from_seed(Termination::Interrupted, "milp: interrupted in the root LP, " + glpk);
    if (left_ms() <= 0) return from_seed(Termination::TimeLimit, "milp: time limit in the root LP, " + glpk);
    sm.tm_lim = int(std::clamp(left_ms(), 1.0, 250.0));
    lp_ret = glp_simplex(L.lp, &sm);
    if (lp_ret != GLP_ETMLIM) break;
  }
  lp_ret = fault("simplex", lp_ret);
  if (lp_ret != 0)
    return from_seed(Termination::Failed, fmt::format("milp: GLPK's simplex failed (code {}) at the root, {}", lp_ret, glpk));
  Summary sum;
  CallbackData cb{&L};
  cb.integral = integral;
  cb.root_bound = latency ? mk_lb : -kInf;
  int ret = -1, status = GLP_UNDEF;
  if (glp_get_status(L.lp) == GLP_OPT) {
    glp_iocp io;
    glp_init_iocp(&io);
    io.msg_lev = GLP_MSG_OFF;
    io.presolve = GLP_OFF;  // the heuristic solution is given in the original columns
    io.tm_lim = int(std::clamp(left_ms(), 1.0, 2.0e9));
    io.mir_cuts = GLP_ON;
    io.cb_func = callback;
    io.cb_info = &cb;
    ret = fault("intopt", glp_intopt(L.lp, &io));
    status = glp_mip_status(L.lp);
  } else if (glp_get_status(L.lp) == GLP_NOFEAS) {
    ret = 0;
    status = GLP_NOFEAS;
  } else {
    return from_seed(Termination::Failed, fmt::format("milp: GLPK's simplex ended at the root with status {} (neither optimal nor "
                                                      "infeasible), {}", glp_get_status(L.lp), glpk));
  }
  sum.nodes = cb.nodes;
  bool stopped = ret == GLP_ESTOP || ret == GLP_ETMLIM || ret == GLP_EMIPGAP;
  if (ret != 0 && !stopped) {
    Summary r = from_seed(Termination::Failed, fmt::format("milp: GLPK's branch and cut failed (glp_intopt code {}), {}", ret, glpk));
    r.nodes = cb.nodes;
    return r;
  }
  bool proven = (ret == 0 && status == GLP_OPT) || (ret == GLP_ESTOP && cb.proven);
  Termination why = proven                                ? Termination::Optimal
                    : ret == GLP_ESTOP && cb.stop != Termination::Optimal ? cb.stop
                    : ret == GLP_ESTOP                    ? Termination::Interrupted
                                                          : Termination::TimeLimit;
  bool have = status == GLP_OPT || status == GLP_FEAS;
  if (have) {
    sum.assignment.assign(B, -1);
    for (int i = 0; i < B; ++i)
      for (int u = 0; u < U; ++u)
        if (x[i][u] && glp_mip_col_val(L.lp, x[i][u]) > 0.5) sum.assignment[i] = u;
    if (sched) {
      std::vector<int> order(p.topo);
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
        double sa = glp_mip_col_val(L.lp, Scol[a]), sb = glp_mip_col_val(L.lp, Scol[b]);
        if (std::abs(sa - sb) > 1e-9 * std::max(1.0, std::abs(sa))) return sa < sb;
        return topo_pos[a] < topo_pos[b];
      });
      sum.schedule = async_schedule(p, sum.assignment, order, false);
    }
    sum.optimal = proven;
    sum.termination = why;
    sum.message = "milp: " + glpk + (proven ? (ret == 0 ? ": optimum proven" : ": stopped when the bound met the incumbent, optimum proven")
                                            : ": stopped before proving optimality (" + to_string(why) + ")");
    if (proven) sum.lower_bound = glp_mip_obj_val(L.lp);
    else if (cb.bound > -kInf) sum.lower_bound = cb.bound;
    else if (latency) sum.lower_bound = mk_lb;
  } else if (status == GLP_NOFEAS && ret == 0) {
    // The cutoff (<= incumbent) may have excluded everything only through round-off: keep the
    // incumbent, which is then optimal; with no incumbent the deadline is infeasible.
    if (!inc.assignment.empty()) {
      sum.assignment = inc.assignment;
      sum.schedule = inc.schedule;
      sum.optimal = true;
      sum.lower_bound = inc.objective_value;
      sum.termination = Termination::Optimal;
      sum.message = "milp: " + glpk + ": nothing better than the " + seed_name + " seed exists";
    } else {
      sum.termination = Termination::Infeasible;
      sum.message = "milp: " + glpk + ": no mapping meets the deadline";
    }
  } else {
    Summary r = from_seed(why, fmt::format("milp: {}: no integer solution before it stopped ({})", glpk, to_string(why)));
    r.nodes = cb.nodes;
    if (latency) r.lower_bound = std::max(mk_lb, cb.bound);
    return r;
  }
  return sum;
  } catch (const BuildStopped& e) {
    return from_seed(e.why,
                     fmt::format("milp: stopped ({}) while building the model ({} rows and columns so far)", to_string(e.why), e.added));
  }
}

}  // namespace adequa::partition
