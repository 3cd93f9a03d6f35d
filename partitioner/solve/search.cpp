// Exact enumeration: exhaustive (the reference for tests) and branch and bound (§6.4).
//
// Sync model (and async period without a deadline): the objective depends on the assignment
// only, so the search enumerates assignments block by block with incremental costs.
//
// Async latency/energy (or any objective under a deadline): the search enumerates schedules.
// Each step places one ready block on one unit at max(inputs arrived, unit free). Every
// schedule is dominated by one built this way from its start-time order, so the search is exact
// over all assignments and all orders. Two neighbours placed on different units, the first not
// an input of the second, give the same schedule in either order, so only the order with
// increasing (start, block) is kept. B&B adds the lower bounds (b)-(d) of §6.4, the HEFT/PEFT
// incumbent, and treats identical units as one until used (symmetry).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <unordered_map>

#include <fmt/format.h>

#include "harness/util/signal.hpp"
#include "partitioner/solve/solver.hpp"

namespace adequa::partition {

namespace {

struct Limits {
  long long max_nodes;
  double time_limit_s;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  Termination stop = Termination::Optimal;
  long long check_mask = 1023;  // the clock and the signal flag every check_mask + 1 nodes
  bool check(long long nodes) {
    if (stop != Termination::Optimal) return false;
    if (nodes >= max_nodes) {
      stop = Termination::NodeLimit;
      return false;
    }
    if ((nodes & check_mask) == 0) {
      if (interrupt_requested()) {
        stop = Termination::Interrupted;
        return false;
      }
      if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > time_limit_s) {
        stop = Termination::TimeLimit;
        return false;
      }
    }
    return true;
  }
};

// Pruning: a node is cut when its bound reaches the incumbent (within kBoundTolerance, solver.hpp).
bool reaches(double bound, double best) { return bound_reaches(bound, best); }

struct Config {
  bool strong = false;    // B&B bounds and symmetry
  double incumbent = kInf;
  Assignment incumbent_a;
  Schedule incumbent_s;
};

struct Result {
  double best = kInf;
  Assignment a;
  Schedule s;
  long long nodes = 0;
  double root_bound = 0;
};

double sum_idle(const Problem& p) {
  double s = 0;
  for (const auto& u : p.units) s += u.power_idle_w;
  return s;
}

// ---------- assignment enumeration (objective = f(assignment)) ----------
class AssignmentSearch {
 public:
  AssignmentSearch(const Problem& p, const Options& o, const Config& c, Limits& lim) : p_(p), o_(o), c_(c), lim_(lim) {
    B_ = p.num_blocks();
    S_ = p.num_spaces();
    idle_ = sum_idle(p);
    order_ = p.topo;
    a_.assign(B_, -1);
    cnt_.assign(p.buffers.size(), std::vector<int>(S_, 0));
    load_.assign(p.num_units(), 0);
    groups_ = p.symmetry_groups();
    used_.assign(p.num_units(), 0);
    // Per-block cost of each unit in the linear objectives, and the remaining minimum.
    cost_.assign(B_, std::vector<double>(p.num_units(), kInf));
    for (int i = 0; i < B_; ++i)
      for (int u = 0; u < p.num_units(); ++u)
        if (p.allowed(i, u)) cost_[i][u] = lin_cost(i, u);
    rest_min_.assign(B_ + 1, 0);
    rest_worst_.assign(B_ + 1, 0);
    rest_load_.assign(B_ + 1, 0);
    for (int k = B_ - 1; k >= 0; --k) {
      int i = order_[k];
      double m = kInf, mw = kInf, ml = kInf;
      for (int u = 0; u < p.num_units(); ++u)
        if (p.allowed(i, u)) m = std::min(m, cost_[i][u]), mw = std::min(mw, p.w[i][u]), ml = std::min(ml, p.activation[i] * p.w[i][u]);
      rest_min_[k] = rest_min_[k + 1] + m;
      rest_worst_[k] = rest_worst_[k + 1] + mw;
      rest_load_[k] = rest_load_[k + 1] + ml;
    }
    res_.best = c.incumbent;
    res_.a = c.incumbent_a;
  }

  Result run() {
    res_.root_bound = bound(0);
    if (!reaches(res_.root_bound, res_.best)) dfs(0, 0.0, 0.0);
    res_.nodes = nodes_;
    return res_;
  }

 private:
  bool period_mode() const { return o_.model == Model::Async; }
  double lin_cost(int i, int u) const {
    double c = p_.activation[i] * p_.w[i][u];
    if (o_.objective == Objective::Energy) c *= p_.units[u].power_active_w - p_.units[u].power_idle_w + idle_;
    return c;
  }
  double copy_weight() const { return o_.objective == Objective::Energy ? idle_ : 1.0; }
  double bound(int k) const {
    if (period_mode()) {
      double mx = 0, tot = rest_load_[k];
      for (double l : load_) mx = std::max(mx, l), tot += l;
      return std::max(mx, tot / p_.num_units());
    }
    return partial_ + rest_min_[k];
  }

  // Copy costs added by assigning block i to space sp, for both objective and worst-case views.
  void copy_delta(int i, int sp, double& dobj, double& dworst, int sign) {
    // As a consumer: buffers whose producer is placed and not yet shipped to sp.
    auto consumer = [&](int b) {
      int pr = p_.buffers[b].producer;
      if (a_[pr] < 0 || pr == i) return;
      int from = p_.space_of(a_[pr]);
      if (from == sp) return;
      int& c = cnt_[b][sp];
      if (sign > 0 ? c == 0 : c == 1) {
        double t = p_.xfer_ms(b, from, sp);
        dobj += sign * copy_weight() * p_.activation[pr] * t;
        dworst += sign * t;
      }
    };
    for (int b : p_.in_buffers[i]) consumer(b);
    for (int b : delayed_in_[i]) consumer(b);
    // As a producer: spaces that consumers placed earlier already need.
    if (sign > 0)
      for (int b : p_.out_buffers[i])
        for (int s = 0; s < S_; ++s)
          if (s != sp && cnt_[b][s] > 0) {
            double t = p_.xfer_ms(b, sp, s);
            dobj += copy_weight() * p_.activation[i] * t;
            dworst += t;
          }
  }
  void count(int i, int sp, int d) {
    for (int b : p_.in_buffers[i]) cnt_[b][sp] += d;
    for (int b : delayed_in_[i]) cnt_[b][sp] += d;
  }

  void leaf() {
    double val;
    if (period_mode()) {
      val = async_period(p_, a_);
      if (o_.objective != Objective::Period) val = kInf;  // not used: async latency goes to ScheduleSearch
    } else {
      val = partial_;
      if (o_.deadline_ms && worst_ > *o_.deadline_ms * (1 + 1e-9)) return;
    }
    if (!reaches(val, res_.best)) {
      res_.best = val;
      res_.a = a_;
      // Nothing can beat the bound of the root: stop there.
      if (reaches(res_.root_bound, val)) done_ = true;
    }
  }

  void dfs(int k, double, double) {
    if (done_ || !lim_.check(++nodes_)) return;
    if (k == B_) {
      leaf();
      return;
    }
    if (reaches(bound(k), res_.best)) return;
    if (!period_mode() && o_.deadline_ms && worst_ + rest_worst_[k] > *o_.deadline_ms * (1 + 1e-9)) return;
    int i = order_[k];
    for (int u = 0; u < p_.num_units(); ++u) {
      if (!p_.allowed(i, u)) continue;
      if (c_.strong && !used_[u] && groups_[u] != u) {
        bool earlier_free = false;
        for (int v = 0; v < u; ++v) earlier_free = earlier_free || (groups_[v] == groups_[u] && !used_[v]);
        if (earlier_free) continue;
      }
      int sp = p_.space_of(u);
      double dobj = 0, dworst = 0;
      if (!period_mode()) copy_delta(i, sp, dobj, dworst, +1);
      count(i, sp, +1);
      a_[i] = u;
      ++used_[u];
      double dl = p_.activation[i] * p_.w[i][u];
      load_[u] += dl;
      partial_ += cost_[i][u] + dobj;
      worst_ += p_.w[i][u] + dworst;
      dfs(k + 1, 0, 0);
      partial_ -= cost_[i][u] + dobj;
      worst_ -= p_.w[i][u] + dworst;
      load_[u] -= dl;
      --used_[u];
      a_[i] = -1;
      count(i, sp, -1);
      if (done_ || lim_.stop != Termination::Optimal) return;
    }
  }

 public:
  void init_delayed() {
    delayed_in_.assign(B_, {});
    for (int b = 0; b < int(p_.buffers.size()); ++b)
      for (int c : p_.buffers[b].delayed_consumers) delayed_in_[c].push_back(b);
  }

 private:
  const Problem& p_;
  const Options& o_;
  const Config& c_;
  Limits& lim_;
  int B_ = 0, S_ = 0;
  double idle_ = 0;
  std::vector<int> order_;
  Assignment a_;
  std::vector<std::vector<int>> cnt_;
  std::vector<std::vector<int>> delayed_in_;
  std::vector<double> load_;
  std::vector<int> groups_, used_;
  std::vector<std::vector<double>> cost_;
  std::vector<double> rest_min_, rest_worst_, rest_load_;
  double partial_ = 0, worst_ = 0;
  bool done_ = false;
  long long nodes_ = 0;
  Result res_;
};

// ---------- schedule enumeration (async latency, energy, or under a deadline) ----------
class ScheduleSearch {
 public:
  ScheduleSearch(const Problem& p, const Options& o, const Config& c, Limits& lim) : p_(p), o_(o), c_(c), lim_(lim) {
    B_ = p.num_blocks();
    U_ = p.num_units();
    idle_ = sum_idle(p);
    a_.assign(B_, -1);
    start_.assign(B_, 0);
    finish_.assign(B_, 0);
    free_.assign(U_, 0);
    used_.assign(U_, 0);
    load_.assign(U_, 0);
    waiting_.resize(B_);
    for (int i = 0; i < B_; ++i) waiting_[i] = int(p.preds[i].size());
    groups_ = p.symmetry_groups();
    wmin_.resize(B_);
    emin_.resize(B_);
    for (int i = 0; i < B_; ++i) {
      wmin_[i] = p.min_w(i);
      double e = kInf;
      for (int u = 0; u < U_; ++u)
        if (p.allowed(i, u)) e = std::min(e, p.activation[i] * p.w[i][u] * (p.units[u].power_active_w - p.units[u].power_idle_w));
      emin_[i] = e;
    }
    // Bottom levels with minimum costs and no copies (§6.4 b).
    bl_.assign(B_, 0);
    for (auto it = p.topo.rbegin(); it != p.topo.rend(); ++it) {
      int i = *it;
      double m = 0;
      for (int s : p.succs[i]) m = std::max(m, bl_[s]);
      bl_[i] = wmin_[i] + m;
    }
    is_pred_.assign(B_, std::vector<char>(B_, 0));
    for (int i = 0; i < B_; ++i)
      for (int pr : p.preds[i]) is_pred_[pr][i] = 1;
    // Branch on ready blocks by decreasing upward rank (B&B), else by index.
    prio_.resize(B_);
    if (c.strong) {
      auto ru = upward_rank(p, o.rank);
      std::vector<int> idx(B_);
      std::iota(idx.begin(), idx.end(), 0);
      std::stable_sort(idx.begin(), idx.end(), [&](int x, int y) { return ru[x] > ru[y]; });
      for (int k = 0; k < B_; ++k) prio_[idx[k]] = k;
    } else {
      std::iota(prio_.begin(), prio_.end(), 0);
    }
    tl_.assign(B_, 0);
    integral_ = integral_times(p);
    // B&B computes every child's bound (quadratic in the blocks) at each node: look at the clock
    // every 16 nodes so that the limits hold on large graphs too.
    if (c.strong) lim_.check_mask = 15;
    init_load_classes();
    init_memo();
    res_.best = c.incumbent;
    res_.a = c.incumbent_a;
    res_.s = c.incumbent_s;
  }

  double root_bound() { return makespan_bound(); }
  Result run() {
    res_.root_bound = value_bound();
    if (!reaches(res_.root_bound, res_.best)) dfs(0, -1);
    res_.nodes = nodes_;
    return res_;
  }

 private:
  double ready_on(int i, int u) const {
    double r = 0;
    int sp = p_.space_of(u);
    for (int b : p_.in_buffers[i]) {
      int pr = p_.buffers[b].producer;
      r = std::max(r, finish_[pr] + p_.xfer_ms(b, p_.space_of(a_[pr]), sp));
    }
    return r;
  }
  // Units with the same time column for every block form a class (the symmetry groups, and any
  // other units that differ only in space or power). For each class c the load bound sees two
  // pools: c, and every other unit with the block's least cost among the other classes.
  void init_load_classes() {
    cls_.assign(U_, -1);
    K_ = 0;
    for (int u = 0; u < U_; ++u) {
      for (int v = 0; v < u && cls_[u] < 0; ++v) {
        bool same = true;
        for (int i = 0; i < B_ && same; ++i) same = p_.w[i][u] == p_.w[i][v];
        if (same) cls_[u] = cls_[v];
      }
      if (cls_[u] < 0) cls_[u] = K_++;
    }
    pool_a_.assign(K_, std::vector<double>(B_, kInf));
    pool_b_.assign(K_, std::vector<double>(B_, kInf));
    ratio_order_.assign(K_, {});
    for (int c = 0; c < K_ && K_ > 1; ++c) {
      for (int i = 0; i < B_; ++i)
        for (int u = 0; u < U_; ++u) {
          auto& x = cls_[u] == c ? pool_a_[c][i] : pool_b_[c][i];
          x = std::min(x, p_.w[i][u]);
        }
      // Blocks by increasing b/a: only-on-b first, only-on-a last (zero-cost blocks are left out).
      auto ratio = [&](int i) { return pool_a_[c][i] == kInf ? -1.0 : pool_b_[c][i] == kInf ? kInf : pool_b_[c][i] / pool_a_[c][i]; };
      for (int i = 0; i < B_; ++i)
        if (wmin_[i] > 0) ratio_order_[c].push_back(i);
      std::stable_sort(ratio_order_[c].begin(), ratio_order_[c].end(), [&](int x, int y) { return ratio(x) < ratio(y); });
    }
    tail_order_.resize(B_);
    std::iota(tail_order_.begin(), tail_order_.end(), 0);
    std::stable_sort(tail_order_.begin(), tail_order_.end(), [&](int x, int y) { return bl_[x] - wmin_[x] > bl_[y] - wmin_[y]; });
    in_set_.assign(B_, 0);
    ustart_.assign(U_, 0);
    uweight_.assign(U_, 0);
  }
  // The least T with sum_u y_u * max(0, T - s_u) >= work (units with y_u = 0 give nothing):
  // -inf when there is no work.
  // fill_order_: the units by increasing ustart_ (load_bound() sorts them once per call).
  double weighted_fill(double work) const {
    if (work <= 0) return -kInf;
    double ys = 0, y = 0;
    int last = -1;
    for (int u : fill_order_) {
      if (uweight_[u] <= 0) continue;
      if (last >= 0) {
        double t = (work + ys) / y;
        if (t <= ustart_[u]) return t;
      }
      y += uweight_[u];
      ys += uweight_[u] * ustart_[u];
      last = u;
    }
    return last >= 0 ? (work + ys) / y : kInf;  // kInf: no unit can take the work
  }
  // Fractional R||Cmax relaxation of the blocks marked in in_set_ on units free from
  // max(r, free_u): the least T by which their work can be spread, in fractions, over the units,
  // each busy until at most T (every unit of the set runs between its start and its finish, so
  // every completion ends at least there). Per class c against the rest (a relaxation: the other
  // classes merged into one pool that runs each block at its least cost there), through the dual:
  // for weights y_a, y_b >= 0, y_a cap_a(T) + y_b cap_b(T) >= sum_i min(y_a a_i, y_b b_i), with
  // cap(T) = sum_u max(0, T - s_u); every (y_a, y_b) gives a valid bound, and the ratios
  // y_a / y_b = b_k / a_k and the two extremes include the LP's optimum.
  double load_bound(double r) {
    for (int u = 0; u < U_; ++u) ustart_[u] = std::max(r, std::max(free_[u], now_));
    fill_order_.resize(U_);
    std::iota(fill_order_.begin(), fill_order_.end(), 0);
    std::sort(fill_order_.begin(), fill_order_.end(), [&](int x, int y) { return ustart_[x] < ustart_[y]; });
    if (K_ == 1) {
      double work = 0;
      for (int i = 0; i < B_; ++i)
        if (in_set_[i]) work += wmin_[i];
      std::fill(uweight_.begin(), uweight_.end(), 1.0);
      return weighted_fill(work);
    }
    double lb = -kInf;
    for (int c = 0; c < (K_ == 2 ? 1 : K_); ++c) {  // two classes: the second is the first's mirror
      const auto &A = pool_a_[c], &Bc = pool_b_[c];
      double sa = 0, fa = 0, fb = 0;  // finite a work; work only a can do; work only b can do
      for (int i : ratio_order_[c]) {
        if (!in_set_[i]) continue;
        if (A[i] < kInf) sa += A[i];
        if (Bc[i] == kInf) fa += A[i];
        if (A[i] == kInf) fb += Bc[i];
      }
      auto weights = [&](double ya, double yb) {
        for (int u = 0; u < U_; ++u) uweight_[u] = cls_[u] == c ? ya : yb;
      };
      weights(1, 0);
      lb = std::max(lb, weighted_fill(fa));
      weights(0, 1);
      lb = std::max(lb, weighted_fill(fb));
      double pa = 0, pb = 0;  // over the blocks before k in the ratio order
      for (int k : ratio_order_[c]) {
        if (!in_set_[k]) continue;
        if (A[k] < kInf && Bc[k] < kInf) {
          // y_a = b_k, y_b = a_k: blocks before k cost a_k b_i, k and those after b_k a_i.
          weights(Bc[k], A[k]);
          lb = std::max(lb, weighted_fill(A[k] * pb + Bc[k] * (sa - pa)));
        }
        if (A[k] < kInf) pa += A[k];
        if (Bc[k] < kInf) pb += Bc[k];
      }
    }
    return lb;
  }
  // Lower bound on the makespan of every completion of the current partial schedule. Every later
  // block starts at or after now_ (the start of the block placed last: see dfs()).
  double makespan_bound() {
    if (!c_.strong) return mk_;
    double lb = mk_;
    for (int i : p_.topo) {
      if (a_[i] >= 0) continue;
      double t = now_;
      if (waiting_[i] == 0) {
        // Ready: the earliest start over its allowed units, transfers included.
        double e = kInf;
        for (int u = 0; u < U_; ++u)
          if (p_.allowed(i, u)) e = std::min(e, std::max(ready_on(i, u), free_[u]));
        t = std::max(t, e);
      } else {
        for (int pr : p_.preds[i]) t = std::max(t, a_[pr] >= 0 ? finish_[pr] : tl_[pr] + wmin_[pr]);
        // It goes after the current end of one of its allowed units.
        double mf = kInf;
        for (int u = 0; u < U_; ++u)
          if (p_.allowed(i, u)) mf = std::min(mf, free_[u]);
        t = std::max(t, mf);
      }
      tl_[i] = t;
      lb = std::max(lb, tl_[i] + bl_[i]);
    }
    // Load by tail: the unplaced blocks whose tail (longest path after them, least costs) is at
    // least b run on the units after the least of their heads, and the last of them is followed
    // by at least b. With b = 0 (all of them) this is the plain load bound.
    std::fill(in_set_.begin(), in_set_.end(), 0);
    double rmin = kInf;
    for (int k = 0; k < B_; ++k) {
      int i = tail_order_[k];
      if (a_[i] >= 0) continue;
      in_set_[i] = 1;
      rmin = std::min(rmin, tl_[i]);
      double tail = bl_[i] - wmin_[i];
      if (k + 1 < B_) {
        int nx = tail_order_[k + 1];
        if (bl_[nx] - wmin_[nx] == tail) continue;  // the largest set with this tail counts
      }
      lb = std::max(lb, load_bound(rmin) + tail);
    }
    return integral_ ? std::ceil(lb - 1e-9) : lb;  // integral times: so is every makespan
  }
  double value_bound() {
    double mk = makespan_bound();
    last_mk_bound_ = mk;
    if (o_.objective == Objective::Latency) return mk;
    if (o_.objective == Objective::Energy) {
      double e = energy_;
      for (int i = 0; i < B_; ++i)
        if (a_[i] < 0) e += emin_[i];
      return e + mk * idle_;
    }
    double mx = 0;
    for (double l : load_) mx = std::max(mx, l);
    return mx;
  }
  void leaf() {
    double val = o_.objective == Objective::Latency  ? mk_
                 : o_.objective == Objective::Energy ? energy_ + mk_ * idle_
                                                     : async_period(p_, a_);
    if (o_.deadline_ms && mk_ > *o_.deadline_ms * (1 + 1e-9)) return;
    if (!reaches(val, res_.best)) {
      if (reaches(res_.root_bound, val)) done_ = true;  // the root's bound is met: nothing can beat it
      res_.best = val;
      res_.a = a_;
      res_.s.tasks.clear();
      for (int i = 0; i < B_; ++i) res_.s.tasks.push_back({i, a_[i], start_[i], finish_[i]});
      res_.s.makespan = mk_;
      res_.s.transfers.clear();
      int S = p_.num_spaces();
      for (int b = 0; b < int(p_.buffers.size()); ++b) {
        int pr = p_.buffers[b].producer, from = p_.space_of(a_[pr]);
        std::vector<char> need(S, 0);
        for (int c : p_.buffers[b].consumers) need[p_.space_of(a_[c])] = 1;
        for (int sp = 0; sp < S; ++sp)
          if (need[sp] && sp != from) res_.s.transfers.push_back({b, from, sp, finish_[pr], finish_[pr] + p_.xfer_ms(b, from, sp)});
      }
    }
  }

  // ---- dominance between partial schedules of the same blocks (partitioner/solve/README.md) ----
  // The state of a node as far as its completions are concerned: makespan so far, the sum of the
  // starts placed (phi, the tie-breaker that makes the rule exact), the units' free times (sorted
  // within each symmetry group) and, for every placed block with an unplaced successor, its finish
  // and memory space.
  void init_memo() {
    memo_on_ = c_.strong && o_.objective == Objective::Latency && B_ <= 64;
    if (!memo_on_) return;
    group_units_.assign(U_, {});
    for (int u = 0; u < U_; ++u) group_units_[groups_[u]].push_back(u);
    rec_.reserve(2 + U_ + 2 * B_);
  }
  void memo_record() {
    rec_.clear();
    double phi = 0;
    for (int i = 0; i < B_; ++i)
      if (a_[i] >= 0) phi += start_[i];
    rec_.push_back(mk_);
    rec_.push_back(phi);
    for (int g = 0; g < U_; ++g) {
      if (group_units_[g].empty()) continue;
      std::size_t at = rec_.size();
      for (int u : group_units_[g]) rec_.push_back(free_[u]);
      std::sort(rec_.begin() + long(at), rec_.end());
    }
    frontier_.clear();
    for (int i = 0; i < B_; ++i) {
      if (a_[i] < 0) continue;
      bool open = false;
      for (int s : p_.succs[i]) open = open || a_[s] < 0;
      if (!open) continue;
      frontier_.push_back(i);
      rec_.push_back(finish_[i]);
      rec_.push_back(double(p_.space_of(a_[i])));
    }
  }
  // Stored state m is at least as good as the current one (rec_) for every completion, and its
  // placed starts sum to strictly less.
  bool memo_le(const double* m, const double* n) const {
    // phi strictly less, by more than any rounding of the two sums could hide.
    if (m[0] > n[0] || !(m[1] < n[1] - 1e-9 * std::max(1.0, std::abs(n[1])))) return false;
    for (int k = 2; k < 2 + U_; ++k)
      if (m[k] > n[k]) return false;
    const double *fm = m + 2 + U_, *fn = n + 2 + U_;
    for (std::size_t k = 0; k < frontier_.size(); ++k) {
      double f1 = fm[2 * k], f2 = fn[2 * k];
      int s1 = int(fm[2 * k + 1]), s2 = int(fn[2 * k + 1]);
      if (s1 == s2) {
        if (f1 > f2) return false;
        continue;
      }
      // Different spaces: every buffer to an unplaced consumer must arrive no later anywhere.
      int i = frontier_[k];
      for (int b : p_.out_buffers[i]) {
        bool open = false;
        for (int c : p_.buffers[b].consumers) open = open || a_[c] < 0;
        if (!open) continue;
        for (int sp = 0; sp < p_.num_spaces(); ++sp)
          if (f1 + p_.xfer_ms(b, s1, sp) > f2 + p_.xfer_ms(b, s2, sp)) return false;
      }
    }
    return true;
  }
  // True when a stored state of the same placed blocks dominates this node (which is then cut);
  // otherwise the node's state is stored (bounded: kMemoPerKey states per set of placed blocks,
  // kMemoDoubles doubles in all; when full, states are replaced in turn or no longer stored).
  bool memo_dominated() {
    memo_record();
    std::size_t L = rec_.size();
    auto it = memo_.find(mask_);
    if (it != memo_.end()) {
      auto& bk = it->second;
      int n = int(bk.recs.size() / L);
      int replace = -1;
      for (int k = 0; k < n; ++k) {
        const double* m = bk.recs.data() + std::size_t(k) * L;
        if (memo_le(m, rec_.data())) {
          ++memo_cuts_;
          return true;
        }
        if (replace < 0 && memo_le(rec_.data(), m)) replace = k;
      }
      if (replace < 0 && n < kMemoPerKey && memo_size_ + L <= kMemoDoubles) {
        bk.recs.insert(bk.recs.end(), rec_.begin(), rec_.end());
        memo_size_ += L;
        return false;
      }
      if (replace < 0) replace = bk.next++ % n;
      std::copy(rec_.begin(), rec_.end(), bk.recs.begin() + long(std::size_t(replace) * L));
      return false;
    }
    if (memo_size_ + L <= kMemoDoubles) {
      memo_[mask_].recs = rec_;
      memo_size_ += L;
    }
    return false;
  }

  struct Child {
    int i, u;
    double st, vb, mkb;
  };
  void apply(const Child& k) {
    int i = k.i, u = k.u;
    double en = k.st + p_.w[i][u];
    a_[i] = u;
    start_[i] = k.st;
    finish_[i] = en;
    saved_free_.push_back(free_[u]);
    saved_mk_.push_back(mk_);
    free_[u] = en;
    mk_ = std::max(mk_, en);
    ++used_[u];
    energy_ += p_.activation[i] * p_.w[i][u] * (p_.units[u].power_active_w - p_.units[u].power_idle_w);
    load_[u] += p_.activation[i] * p_.w[i][u];
    for (int s : p_.succs[i]) --waiting_[s];
    mask_ |= std::uint64_t(1) << (i & 63);
  }
  void undo(const Child& k) {
    int i = k.i, u = k.u;
    mask_ &= ~(std::uint64_t(1) << (i & 63));
    for (int s : p_.succs[i]) ++waiting_[s];
    load_[u] -= p_.activation[i] * p_.w[i][u];
    energy_ -= p_.activation[i] * p_.w[i][u] * (p_.units[u].power_active_w - p_.units[u].power_idle_w);
    --used_[u];
    mk_ = saved_mk_.back();
    free_[u] = saved_free_.back();
    saved_mk_.pop_back();
    saved_free_.pop_back();
    a_[i] = -1;
  }
  bool cut(double vb, double mkb) const {
    return reaches(vb, res_.best) || (o_.deadline_ms && mkb > *o_.deadline_ms * (1 + 1e-9));
  }

  // vb, mkb: the node's value and makespan bounds when the parent computed them (B&B), else NaN.
  void dfs(int placed, int prev, double vb = std::nan(""), double mkb = 0) {
    if (done_ || !lim_.check(++nodes_)) return;
    if (placed == B_) {
      leaf();
      return;
    }
    // The canonical order below makes starts non-decreasing along the list: a child either goes
    // on the previous block's unit or depends on it (so starts after it ends), or starts at or
    // after its start. Every later block of this subtree starts at or after now_.
    now_ = prev >= 0 ? start_[prev] : 0.0;
    if (std::isnan(vb)) {
      vb = value_bound();
      mkb = last_mk_bound_;
    }
    if (cut(vb, mkb)) return;
    if (memo_on_ && memo_dominated()) return;
    // Children: ready blocks x allowed units.
    std::vector<Child> kids;
    for (int i = 0; i < B_; ++i) {
      if (a_[i] >= 0 || waiting_[i]) continue;
      for (int u = 0; u < U_; ++u) {
        if (!p_.allowed(i, u)) continue;
        if (c_.strong && !used_[u] && groups_[u] != u) {
          bool earlier_free = false;
          for (int v = 0; v < u; ++v) earlier_free = earlier_free || (groups_[v] == groups_[u] && !used_[v]);
          if (earlier_free) continue;
        }
        double st = std::max(ready_on(i, u), free_[u]);
        if (prev >= 0 && a_[prev] != u && !is_pred_[prev][i]) {
          // Canonical order of independent neighbours: increasing (start, block).
          if (start_[prev] > st || (start_[prev] == st && prev > i)) continue;
        }
        kids.push_back({i, u, st, std::nan(""), 0});
      }
    }
    if (c_.strong) {
      // B&B: each child's bound now (a child that cannot beat the incumbent is not generated),
      // searched by increasing bound, then upward rank, then finish.
      std::size_t n = 0;
      for (auto& k : kids) {
        apply(k);
        now_ = k.st;
        k.vb = value_bound();
        k.mkb = last_mk_bound_;
        undo(k);
        if (!cut(k.vb, k.mkb)) kids[n++] = k;
      }
      kids.resize(n);
      std::sort(kids.begin(), kids.end(), [&](const Child& x, const Child& y) {
        if (x.vb != y.vb) return x.vb < y.vb;
        double fx = x.st + p_.w[x.i][x.u], fy = y.st + p_.w[y.i][y.u];
        if (prio_[x.i] != prio_[y.i]) return prio_[x.i] < prio_[y.i];
        return fx < fy;
      });
    }
    for (const auto& k : kids) {
      if (c_.strong && cut(k.vb, k.mkb)) continue;  // the incumbent improved since
      apply(k);
      dfs(placed + 1, k.i, k.vb, k.mkb);
      undo(k);
      if (done_ || lim_.stop != Termination::Optimal) return;
    }
  }

  const Problem& p_;
  const Options& o_;
  const Config& c_;
  Limits& lim_;
  int B_ = 0, U_ = 0;
  double idle_ = 0;
  Assignment a_;
  std::vector<double> start_, finish_, free_, load_, wmin_, emin_, bl_, tl_;
  std::vector<int> used_, waiting_, groups_, prio_;
  // Load bound (load_bound()): unit classes, per class the two pools' costs and the ratio order.
  int K_ = 1;
  std::vector<int> cls_, tail_order_;
  std::vector<std::vector<double>> pool_a_, pool_b_;
  std::vector<std::vector<int>> ratio_order_;
  std::vector<char> in_set_;
  std::vector<double> ustart_, uweight_, saved_free_, saved_mk_;
  std::vector<int> fill_order_;
  double now_ = 0;
  // Dominance memo (memo_dominated()).
  static constexpr int kMemoPerKey = 64;
  static constexpr std::size_t kMemoDoubles = std::size_t(1) << 23;  // 64 MiB of states
  struct Bucket {
    std::vector<double> recs;
    unsigned next = 0;
  };
  bool memo_on_ = false;
  std::unordered_map<std::uint64_t, Bucket> memo_;
  std::size_t memo_size_ = 0;
  long long memo_cuts_ = 0;
  std::uint64_t mask_ = 0;
  std::vector<double> rec_;
  std::vector<int> frontier_;
  std::vector<std::vector<int>> group_units_;
  std::vector<std::vector<char>> is_pred_;
  double mk_ = 0, energy_ = 0, last_mk_bound_ = 0;
  bool done_ = false, integral_ = false;
  long long nodes_ = 0;
  Result res_;
};

// ---------- identical units in one memory space (P|prec|Cmax, the STG's problem) ----------
//
// With interchangeable units and no copies, a schedule is feasible exactly when at most U blocks
// run at any time, so the search branches on the order only, never on the unit. It generates
// each schedule from the list of its blocks sorted by (start, topological position), placing
// every block at the earliest time that is no earlier than the previous block's start and has a
// free unit; every active schedule, hence an optimal one, comes out of exactly one such list
// (see partitioner/solve/README.md for the argument and the dominance rules).
class IdenticalSearch {
 public:
  IdenticalSearch(const Problem& p, const Options& o, const Config& c, Limits& lim) : p_(p), o_(o), lim_(lim) {
    B_ = p.num_blocks();
    U_ = p.num_units();
    integral_ = integral_times(p);
    w_.resize(B_);
    for (int i = 0; i < B_; ++i) w_[i] = p.w[i][0];
    topo_pos_.resize(B_);
    for (int k = 0; k < B_; ++k) topo_pos_[p.topo[k]] = k;
    // Bottom level (w included) and tail q = bl - w, both with zero communication.
    bl_.assign(B_, 0);
    for (auto it = p.topo.rbegin(); it != p.topo.rend(); ++it) {
      double m = 0;
      for (int s : p.succs[*it]) m = std::max(m, bl_[s]);
      bl_[*it] = w_[*it] + m;
    }
    by_tail_.resize(B_);
    std::iota(by_tail_.begin(), by_tail_.end(), 0);
    std::stable_sort(by_tail_.begin(), by_tail_.end(), [&](int x, int y) { return bl_[x] - w_[x] > bl_[y] - w_[y]; });
    // Interchangeable blocks (same cost, same predecessors, same successors): only the one
    // earliest in topological order may be placed while the others wait.
    class_prev_.assign(B_, -1);
    for (int k = 0; k < B_; ++k) {
      int j = p.topo[k];
      for (int l = k - 1; l >= 0; --l) {
        int i = p.topo[l];
        if (w_[i] == w_[j] && p.preds[i] == p.preds[j] && p.succs[i] == p.succs[j]) {
          class_prev_[j] = i;
          break;
        }
      }
    }
    a_.assign(B_, -1);
    start_.assign(B_, 0);
    finish_.assign(B_, 0);
    head_.assign(B_, 0);
    ready_.assign(B_, 0);
    waiting_.resize(B_);
    for (int i = 0; i < B_; ++i) waiting_[i] = int(p.preds[i].size());
    free_.assign(U_, 0);
    kids_.resize(B_ + 1);
    pos_.assign(B_ + 1, 0);
    deadline_ = o.deadline_ms ? *o.deadline_ms * (1 + 1e-9) + 1e-12 : kInf;
    best_ = c.incumbent;
    res_.a = c.incumbent_a;
    res_.s = c.incumbent_s;
  }

  double root_bound() { return bound(); }
  Result run() {
    res_.root_bound = bound();
    res_.best = best_;
    // Restarts: runs of a growing node budget, each with the priorities of equal-bound children
    // perturbed differently (seeded, so deterministic), until one run ends by itself. Every run is
    // the whole tree in another order, so the last one is a complete search; the earlier ones
    // find good schedules where one long dive would stay stuck in one subtree.
    long long budget = 4096;
    for (int run = 0; !cut(res_.root_bound); ++run, budget += budget / 2) {
      noise_.assign(B_, 0.0);
      if (run > 0) {
        std::mt19937 rng{unsigned(run)};
        std::uniform_real_distribution<double> u01(0, 1);
        for (auto& x : noise_) x = u01(rng);
      }
      budget_ = budget;
      run_nodes_ = 0;
      budget_hit_ = false;
      dfs(0, 0.0, -1);
      ++restarts_;
      if (!budget_hit_ || proven_early_ || lim_.stop != Termination::Optimal) break;
    }
    res_.best = best_;
    res_.nodes = nodes_;
    return res_;
  }
  int restarts() const { return restarts_; }
  bool proven_early() const { return proven_early_; }
  // What is proven when a limit stopped the search: the least bound of the subtrees left open.
  double stop_bound() const { return stop_bound_; }

 private:
  struct Child {
    int i;
    double st, bound;
  };
  bool cut(double b) const { return reaches(b, best_) || b > deadline_; }
  // The order of the list among blocks of equal start: zero-cost blocks first (a zero-cost block
  // needs a unit no block runs on at that instant, and one starting then would hold it), then
  // topological position.
  bool list_before(int i, int j) const {
    if ((w_[i] > 0) != (w_[j] > 0)) return w_[i] == 0;
    return topo_pos_[i] < topo_pos_[j];
  }
  // The least bound over what is still open, with the incumbent: children are sorted by bound, so
  // at each level on the path the next child not yet searched holds that level's least bound.
  // after: the child at level `depth` has just been searched; else the node entered at `depth`
  // (child pos_[depth - 1] of the level above, or the root) is still wholly open.
  double open_bound(int depth, bool after) const {
    if (depth == 0 && !after) return std::min(best_, res_.root_bound);
    int last = after ? depth : depth - 1;
    double lb = best_;
    for (int d = 0; d <= last; ++d) {
      int k = pos_[d] + (after || d < last ? 1 : 0);
      if (k < int(kids_[d].size())) lb = std::min(lb, kids_[d][k].bound);
    }
    return lb;
  }
  double up(double x) const { return integral_ ? std::ceil(x - 1e-9) : x; }
  int min_unit() const { return int(std::min_element(free_.begin(), free_.end()) - free_.begin()); }

  // Lower bound on the makespan of every completion: the critical path from the earliest starts
  // (heads), and for each tail threshold b the blocks whose tail is at least b, which must be done
  // on U units free from max(their earliest head, free_u), then followed by b (fill()).
  double bound() {
    double t0 = std::max(now_, *std::min_element(free_.begin(), free_.end()));
    double lb = mk_;
    for (int i : p_.topo) {
      if (a_[i] >= 0) continue;
      double h = t0;
      for (int pr : p_.preds[i]) h = std::max(h, a_[pr] >= 0 ? finish_[pr] : head_[pr] + w_[pr]);
      head_[i] = h;
      lb = std::max(lb, h + bl_[i]);
    }
    sorted_free_ = free_;
    std::sort(sorted_free_.begin(), sorted_free_.end());
    double work = 0, rmin = kInf;
    for (int k = 0; k < B_; ++k) {
      int i = by_tail_[k];
      if (a_[i] >= 0) continue;
      work += w_[i];
      rmin = std::min(rmin, head_[i]);
      // Ties in the tail: the bound of the largest set with this tail is the one that counts.
      if (k + 1 < B_) {
        int nx = by_tail_[k + 1];
        if (bl_[nx] - w_[nx] == bl_[i] - w_[i]) continue;
      }
      lb = std::max(lb, up(fill(rmin, work)) + (bl_[i] - w_[i]));
    }
    return up(lb);
  }
  // The earliest time by which `work` can be done on units free from max(r, free_u): the least f
  // with sum_u max(0, f - max(r, free_u)) >= work (a unit busy past f gives nothing).
  double fill(double r, double work) const {
    double pre = 0;
    for (int k = 0; k < U_; ++k) {
      double a = std::max(r, sorted_free_[k]);
      pre += a;
      double f = (work + pre) / (k + 1);
      if (k + 1 == U_ || f <= std::max(r, sorted_free_[k + 1])) return f;
    }
    return kInf;  // not reached: U_ >= 1
  }

  void place(int i, double st, int u) {
    a_[i] = u;
    start_[i] = st;
    finish_[i] = st + w_[i];
    free_[u] = finish_[i];
    for (int s : p_.succs[i]) --waiting_[s];
  }
  void unplace(int i) {
    for (int s : p_.succs[i]) ++waiting_[s];
    a_[i] = -1;
  }

  void leaf() {
    if (cut(mk_)) return;
    best_ = mk_;
    res_.a = a_;
    res_.s.tasks.clear();
    for (int i = 0; i < B_; ++i) res_.s.tasks.push_back({i, a_[i], start_[i], finish_[i]});
    res_.s.makespan = mk_;
    res_.s.transfers.clear();
  }

  void dfs(int placed, double prev_start, int prev) {
    if (!lim_.check(++nodes_)) {
      stop_bound_ = open_bound(placed, false);
      return;
    }
    if (++run_nodes_ > budget_) {
      budget_hit_ = true;
      return;
    }
    if (placed == B_) {
      leaf();
      return;
    }
    auto& kids = kids_[placed];
    kids.clear();
    int u = min_unit();
    double fmin = free_[u];
    // Active schedules: a ready block j that would fit whole, on some unit, before a child's start
    // (max(fmin, ready_j) + w_j <= start) would be left idle there by every completion of that
    // child, which is then not active: such children are not generated. The two smallest ends of
    // ready blocks of positive cost, so that a child is not compared with itself; zero-cost ready
    // blocks apart (one that can start at the child's start may also be listed before it).
    double e1 = kInf, e2 = kInf;
    int j1 = -1;
    zero_ready_.clear();
    for (int i = 0; i < B_; ++i) {
      if (a_[i] >= 0 || waiting_[i]) continue;
      double r = 0;
      for (int pr : p_.preds[i]) r = std::max(r, finish_[pr]);
      ready_[i] = r;
      double e = std::max(fmin, r) + w_[i];
      if (w_[i] == 0) zero_ready_.push_back(i);
      else if (e < e1) e2 = e1, e1 = e, j1 = i;
      else e2 = std::min(e2, e);
    }
    for (int i = 0; i < B_; ++i) {
      if (a_[i] >= 0 || waiting_[i] || (class_prev_[i] >= 0 && a_[class_prev_[i]] < 0)) continue;
      double r = ready_[i];
      double st = std::max({r, prev_start, fmin});
      // The list is sorted by (start, zero cost first, topological position): a tie in start must
      // come later in that order than the block placed just before.
      if (prev >= 0 && st == prev_start && list_before(i, prev)) continue;
      if ((i == j1 ? e2 : e1) <= st) continue;
      bool idle_zero = false;
      for (int j : zero_ready_) {
        double e = std::max(fmin, ready_[j]);
        idle_zero = idle_zero || (j != i && (e < st || (e == st && list_before(j, i))));
      }
      if (idle_zero) continue;
      double old_free = free_[u], old_mk = mk_, old_now = now_;
      place(i, st, u);
      mk_ = std::max(mk_, finish_[i]);
      now_ = st;
      double b = bound();
      unplace(i);
      free_[u] = old_free, mk_ = old_mk, now_ = old_now;
      if (!cut(b)) kids.push_back({i, st, b});
    }
    std::sort(kids.begin(), kids.end(), [&](const Child& x, const Child& y) {
      if (x.bound != y.bound) return x.bound < y.bound;
      double px = bl_[x.i] * (1 + 0.5 * noise_[x.i]), py = bl_[y.i] * (1 + 0.5 * noise_[y.i]);
      if (px != py) return px > py;
      return topo_pos_[x.i] < topo_pos_[y.i];
    });
    for (pos_[placed] = 0; pos_[placed] < int(kids.size()); ++pos_[placed]) {
      const Child k = kids[pos_[placed]];
      if (cut(k.bound)) continue;  // the incumbent improved since this child was generated
      double old_free = free_[u], old_mk = mk_, old_now = now_;
      place(k.i, k.st, u);
      mk_ = std::max(mk_, finish_[k.i]);
      now_ = k.st;
      double before = best_;
      dfs(placed + 1, k.st, k.i);
      unplace(k.i);
      free_[u] = old_free, mk_ = old_mk, now_ = old_now;
      if (lim_.stop != Termination::Optimal || proven_early_ || budget_hit_) return;
      // A better schedule: stop as soon as nothing left open can beat it.
      if (best_ < before && reaches(open_bound(placed, true), best_)) {
        proven_early_ = true;
        return;
      }
    }
    pos_[placed] = int(kids.size());
  }

  const Problem& p_;
  const Options& o_;
  Limits& lim_;
  int B_ = 0, U_ = 0;
  bool integral_ = false;
  std::vector<double> w_, bl_, start_, finish_, head_, free_, sorted_free_, ready_, noise_;
  std::vector<int> topo_pos_, by_tail_, class_prev_, waiting_, pos_, zero_ready_;
  Assignment a_;
  std::vector<std::vector<Child>> kids_;
  double best_ = kInf, deadline_ = kInf, mk_ = 0, now_ = 0, stop_bound_ = 0;
  bool proven_early_ = false, budget_hit_ = false;
  long long nodes_ = 0, run_nodes_ = 0, budget_ = 0;
  int restarts_ = 0;
  Result res_;
};

bool assignment_only(const Options& o) {
  return o.model == Model::Sync || (o.objective == Objective::Period && !o.deadline_ms);
}

Summary run_search(const Problem& p, const Options& o, const Config& cfg, const std::string& what) {
  Limits lim{o.max_nodes, o.time_limit_s};
  Result r;
  bool proven_early = false;
  double open_bound = 0;  // what a stopped search proved
  bool identical = cfg.strong && !assignment_only(o) && o.objective == Objective::Latency && identical_units(p);
  if (assignment_only(o)) {
    AssignmentSearch s(p, o, cfg, lim);
    s.init_delayed();
    r = s.run();
    open_bound = r.root_bound;
  } else if (identical) {
    IdenticalSearch s(p, o, cfg, lim);
    r = s.run();
    proven_early = s.proven_early();
    open_bound = std::max(r.root_bound, s.stop_bound());
  } else {
    ScheduleSearch s(p, o, cfg, lim);
    r = s.run();
    open_bound = r.root_bound;
  }
  Summary sum;
  sum.nodes = r.nodes;
  bool complete = lim.stop == Termination::Optimal;
  // A limit that struck after the bound had already met the incumbent changes nothing.
  if (!complete && !r.a.empty() && reaches(open_bound, r.best)) complete = true;
  sum.lower_bound = complete && !r.a.empty() ? r.best : open_bound;
  std::string how = identical ? " (identical units: branching on the order only)" : "";
  if (!r.a.empty()) {
    sum.assignment = r.a;
    if (!assignment_only(o)) sum.schedule = r.s;
    sum.optimal = complete;
    sum.termination = complete ? Termination::Optimal : lim.stop;
    if (!complete)
      sum.message = fmt::format("{}{}: stopped ({}), best found kept; lower bound {:.6g}", what, how, to_string(lim.stop), open_bound);
    else if (r.nodes == 0)
      sum.message = fmt::format("{}{}: optimum proven at the root (lower bound {:.6g} = the seed's value)", what, how, r.root_bound);
    else
      sum.message = fmt::format("{}{}: {}, optimum proven", what, how,
                                proven_early ? "stopped when the bound met the incumbent" : "search complete");
  } else {
    sum.termination = complete ? Termination::Infeasible : lim.stop;
    sum.message = complete ? what + ": search complete, no mapping meets the deadline" : what + ": stopped (" + to_string(lim.stop) + ") before finding a mapping";
  }
  return sum;
}

}  // namespace

double makespan_lower_bound(const Problem& p, const Options& o) {
  if (identical_units(p)) {
    Config cfg;
    Limits lim{o.max_nodes, o.time_limit_s};
    return IdenticalSearch(p, o, cfg, lim).root_bound();
  }
  double lb = latency_lower_bound(p, Model::Async);
  // bnb's root bound on other platforms (heads and tails with least costs, the fractional load
  // bound by tail); its search state is quadratic in the blocks, so only for the sizes it solves.
  if (p.num_blocks() <= 1000) {
    Config cfg;
    cfg.strong = true;
    Options oo = o;
    oo.objective = Objective::Latency;
    oo.deadline_ms.reset();
    Limits lim{o.max_nodes, o.time_limit_s};
    lb = std::max(lb, ScheduleSearch(p, oo, cfg, lim).root_bound());
  }
  return integral_times(p) ? std::ceil(lb - 1e-9) : lb;
}

Summary solve_exhaustive(const Problem& p, const Options& o) {
  Config cfg;
  return run_search(p, o, cfg, assignment_only(o) ? "exhaustive over assignments" : "exhaustive over assignments and orders");
}

Summary solve_bnb(const Problem& p, const Options& o) {
  Config cfg;
  cfg.strong = true;
  // Incumbent: the better of HEFT and PEFT that meets the deadline (§6.4).
  for (auto* f : {&solve_heft, &solve_peft}) {
    Summary h = f(p, o);
    h.solver = "seed";
    Options oo = o;
    finish_summary(p, oo, h);
    if (h.feasible && h.objective_value < cfg.incumbent) {
      cfg.incumbent = h.objective_value;  // a node whose bound reaches it is cut (reaches())
      cfg.incumbent_a = h.assignment;
      cfg.incumbent_s = h.schedule;
    }
  }
  Summary s = run_search(p, o, cfg, "branch and bound (seeded by HEFT/PEFT)");
  return s;
}

}  // namespace adequa::partition
