// Simulated annealing over assignments, any model and objective. Deterministic: a seeded
// std::mt19937_64 and an iteration count fixed by the problem size (never by wall time), so the
// same inputs give the same mapping.
#include <algorithm>
#include <cmath>
#include <random>

#include <fmt/format.h>

#include "harness/util/signal.hpp"
#include "partitioner/solve/solver.hpp"

namespace adequa::partition {

namespace {

struct Score {
  double value, worst;
};

Score score(const Problem& p, const Options& o, const Assignment& a) {
  if (o.model == Model::Sync) {
    double lat = sync_latency(p, a, true), worst = sync_latency(p, a, false);
    double v = o.objective == Objective::Energy ? frame_energy(p, a, lat) : lat;
    return {v, worst};
  }
  if (o.objective == Objective::Period && !o.deadline_ms) return {async_period(p, a), 0};
  Schedule s = async_schedule_ranked(p, a);
  Evaluation e = evaluate(p, a, o.model, o.objective, s);
  return {e.objective, e.worst_latency_ms};
}

}  // namespace

Summary solve_anneal(const Problem& p, const Options& o) {
  int B = p.num_blocks(), U = p.num_units();
  long long iters = o.anneal_iterations;
  if (iters <= 0) {
    std::size_t edges = 0;
    for (const auto& b : p.buffers) edges += b.consumers.size();
    iters = std::clamp<long long>(4'000'000 / (long long)(B + edges + 1), 200, 20000);
  }
  // Start from the better of HEFT and PEFT (their mapping scored in this model).
  Assignment cur;
  Score cs{kInf, kInf};
  auto penalised = [&](const Score& s) {
    double v = s.value;
    if (o.deadline_ms && s.worst > *o.deadline_ms) v += (s.worst - *o.deadline_ms) * 1e3 + std::abs(s.value) + 1;
    return v;
  };
  for (auto* f : {&solve_heft, &solve_peft}) {
    Summary h = f(p, o);
    Score s = score(p, o, h.assignment);
    if (cur.empty() || penalised(s) < penalised(cs)) cur = h.assignment, cs = s;
  }
  std::vector<std::vector<int>> allowed(B);
  for (int i = 0; i < B; ++i)
    for (int u = 0; u < U; ++u)
      if (p.allowed(i, u)) allowed[i].push_back(u);
  std::vector<int> movable;
  for (int i = 0; i < B; ++i)
    if (allowed[i].size() > 1) movable.push_back(i);
  Assignment best = cur;
  double best_v = penalised(cs), cur_v = best_v;
  std::mt19937_64 rng(o.seed);
  double T0 = std::max(1e-9, 0.05 * std::abs(cur_v)), T1 = T0 * 1e-4;
  long long done = 0;
  if (!movable.empty()) {
    for (long long k = 0; k < iters; ++k, ++done) {
      if ((k & 255) == 0 && interrupt_requested()) break;
      double T = T0 * std::pow(T1 / T0, double(k) / double(iters));
      int i = movable[std::uniform_int_distribution<std::size_t>(0, movable.size() - 1)(rng)];
      int old = cur[i];
      // Uniform over the allowed units other than the current one.
      std::size_t r = std::uniform_int_distribution<std::size_t>(0, allowed[i].size() - 2)(rng);
      std::size_t pos_old = std::size_t(std::find(allowed[i].begin(), allowed[i].end(), old) - allowed[i].begin());
      if (r >= pos_old) ++r;
      int u = allowed[i][r];
      cur[i] = u;
      double v = penalised(score(p, o, cur));
      double accept = std::uniform_real_distribution<double>(0, 1)(rng);
      if (v <= cur_v || accept < std::exp((cur_v - v) / T)) {
        cur_v = v;
        if (v < best_v) best_v = v, best = cur;
      } else {
        cur[i] = old;
      }
    }
  }
  Summary s;
  s.assignment = best;
  s.nodes = done;
  // Stopped by SIGINT/SIGTERM: the best assignment so far is still valid, but say so, so that
  // the caller marks its output interrupted rather than passing it off as the full search.
  bool interrupted = !movable.empty() && done < iters;
  s.termination = interrupted ? Termination::Interrupted : Termination::Heuristic;
  s.message = fmt::format("simulated annealing, {} moves{} from the better of HEFT/PEFT (seed {})", done,
                          interrupted ? fmt::format(" of {} (interrupted)", iters) : "", o.seed);
  return s;
}

}  // namespace adequa::partition
