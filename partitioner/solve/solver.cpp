#include "partitioner/solve/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "harness/util/error.hpp"

namespace adequa::partition {

std::string to_string(Termination t) {
  switch (t) {
    case Termination::Optimal: return "optimal";
    case Termination::Heuristic: return "heuristic";
    case Termination::NodeLimit: return "node_limit";
    case Termination::TimeLimit: return "time_limit";
    case Termination::Interrupted: return "interrupted";
    case Termination::Infeasible: return "infeasible";
    case Termination::Failed: return "solver_failed";
  }
  return "?";
}

std::vector<std::string> solver_names() { return {"exhaustive", "mincut", "milp", "bnb", "heft", "peft", "anneal"}; }

std::string not_applicable(const std::string& solver, const Problem& p, const Options& o) {
  if (solver == "exhaustive") {
    if (p.num_blocks() > o.max_exhaustive_blocks)
      return fmt::format("exhaustive enumeration is limited to {} blocks; this graph has {} (use bnb, milp or a heuristic)",
                         o.max_exhaustive_blocks, p.num_blocks());
    return "";
  }
  if (solver == "mincut") {
    if (o.model != Model::Sync) return "mincut is exact for the sync model only (--model sync)";
    if (p.num_spaces() > 2) return fmt::format("mincut needs at most two memory spaces; the platform has {}", p.num_spaces());
    if (o.deadline_ms) return "mincut takes no deadline (a cut has no side constraint); use exhaustive or anneal";
    return "";
  }
  if (solver == "milp" || solver == "bnb") {
    if (o.model != Model::Async) return solver + " solves the async model (for sync, mincut is exact and polynomial)";
    return "";
  }
  if (solver == "heft" || solver == "peft" || solver == "anneal") return "";
  std::string names;
  for (const auto& n : solver_names()) names += (names.empty() ? "" : ", ") + n;
  return "unknown solver \"" + solver + "\" (one of: " + names + ", all)";
}

std::string auto_solver(const Problem& p, const Options& o) {
  if (o.model == Model::Sync) {
    if (not_applicable("mincut", p, o).empty()) return "mincut";
    if (not_applicable("exhaustive", p, o).empty()) return "exhaustive";
    return "anneal";
  }
  return p.num_blocks() <= kAutoBnbBlocks ? "bnb" : "peft";
}

double latency_lower_bound(const Problem& p, Model m) {
  int B = p.num_blocks();
  double sum = 0;
  for (int i = 0; i < B; ++i) sum += p.min_w(i);
  if (m == Model::Sync) return sum;
  std::vector<double> fin(B, 0);
  double cp = 0;
  for (int i : p.topo) {
    double st = 0;
    for (int pr : p.preds[i]) st = std::max(st, fin[pr]);
    fin[i] = st + p.min_w(i);
    cp = std::max(cp, fin[i]);
  }
  return std::max(cp, sum / p.num_units());
}

bool identical_units(const Problem& p) {
  if (p.num_spaces() != 1 || p.num_units() < 1) return false;
  auto g = p.symmetry_groups();
  return std::all_of(g.begin(), g.end(), [](int x) { return x == 0; });
}

bool integral_times(const Problem& p) {
  auto integral = [](double x) { return x == kInf || (std::abs(x) < 1e12 && x == std::round(x)); };
  for (const auto& row : p.w)
    for (double x : row)
      if (!integral(x)) return false;
  for (int b = 0; b < int(p.buffers.size()); ++b)
    for (int s = 0; s < p.num_spaces(); ++s)
      for (int t = 0; t < p.num_spaces(); ++t)
        if (!integral(p.xfer_ms(b, s, t))) return false;
  return true;
}

void finish_summary(const Problem& p, const Options& o, Summary& s) {
  s.model = o.model;
  s.objective = o.objective;
  if (s.assignment.empty()) {
    s.feasible = false;
    return;
  }
  if (o.model == Model::Sync) s.schedule = sync_schedule(p, s.assignment);
  else if (s.schedule.tasks.empty()) s.schedule = async_schedule_ranked(p, s.assignment);
  auto errs = check_schedule(p, s.assignment, o.model, s.schedule);
  if (!errs.empty()) throw std::logic_error("solver " + s.solver + " produced an invalid schedule: " + errs.front());
  s.eval = evaluate(p, s.assignment, o.model, o.objective, s.schedule);
  s.objective_value = s.eval.objective;
  s.feasible = true;
  if (o.deadline_ms && s.eval.worst_latency_ms > *o.deadline_ms * (1 + 1e-9) + 1e-12) {
    s.feasible = false;
    s.optimal = false;
    s.message += fmt::format("; its frame takes {:.6g} ms, over the deadline of {:.6g} ms", s.eval.worst_latency_ms, *o.deadline_ms);
  }
}

Summary solve(const Problem& p, const Options& o) {
  if (auto why = not_applicable(o.solver, p, o); !why.empty()) throw InputError("--solver " + o.solver, why, "an applicable solver");
  if (o.deadline_ms) {
    if (!(*o.deadline_ms > 0)) throw InputError("--deadline-ms", fmt::format("{}", *o.deadline_ms), "a deadline > 0 ms");
    double lb = latency_lower_bound(p, o.model);
    if (lb > *o.deadline_ms * (1 + 1e-9))
      throw InputError("--deadline-ms", fmt::format("{:.6g} ms, which no mapping can meet", *o.deadline_ms),
                       fmt::format("at least {:.6g} ms, the shortest possible {} frame (every block on its fastest unit{})", lb,
                                   to_string(o.model), o.model == Model::Async ? ", along the critical path, no copies" : ", no copies"));
  }
  auto t0 = std::chrono::steady_clock::now();
  Summary s;
  if (o.solver == "exhaustive") s = solve_exhaustive(p, o);
  else if (o.solver == "mincut") s = solve_mincut(p, o);
  else if (o.solver == "milp") s = solve_milp(p, o);
  else if (o.solver == "bnb") s = solve_bnb(p, o);
  else if (o.solver == "heft") s = solve_heft(p, o);
  else if (o.solver == "peft") s = solve_peft(p, o);
  else s = solve_anneal(p, o);
  s.solver = o.solver;
  finish_summary(p, o, s);
  s.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (o.deadline_ms && s.termination == Termination::Infeasible)
    throw InputError("--deadline-ms", fmt::format("{:.6g} ms", *o.deadline_ms),
                     "a deadline some mapping meets (" + o.solver + " proved that none does: " + s.message + ")");
  return s;
}

std::string Summary::BriefReport() const {
  std::string state = !feasible ? "NO FEASIBLE MAPPING" : optimal ? "optimal (proven)" : "not proven optimal";
  return fmt::format("{}: {} ({}) = {:.6g}{}, {}, {} nodes, {:.3f} s: {}", solver, to_string(objective), to_string(model), objective_value,
                     objective == Objective::Energy ? " mJ" : " ms", state, nodes, time_s, message);
}

std::string Summary::FullReport(const Problem& p) const {
  std::string out = BriefReport() + "\n";
  if (assignment.empty()) return out;
  out += fmt::format("{:<22} {:<10} {:<10} {:>12} {:>12} {:>12}  {}\n", "block", "unit", "kind", "time_ms", "start_ms", "end_ms", "note");
  std::vector<Task> t = schedule.tasks;
  std::sort(t.begin(), t.end(), [](const Task& a, const Task& b) { return a.start != b.start ? a.start < b.start : a.block < b.block; });
  for (const auto& x : t) {
    std::string note;
    if (p.estimated[x.block][x.unit]) note += "estimated from callgrind events ";
    if (const auto& sp = p.split[x.block][x.unit]; sp.host_unit >= 0)
      note += fmt::format("split {:.1f} % to {} ", 100 * sp.fraction, p.units[sp.accel_unit].id);
    if (p.activation[x.block] < 1) note += fmt::format("active on {:.3g} of frames", p.activation[x.block]);
    out += fmt::format("{:<22} {:<10} {:<10} {:>12.4f} {:>12.4f} {:>12.4f}  {}\n", p.blocks[x.block], p.units[x.unit].id, p.units[x.unit].kind,
                       x.end - x.start, x.start, x.end, note);
  }
  for (const auto& x : schedule.transfers)
    out += fmt::format("  copy {:<28} {:>8} -> {:<8} {:>12} B {:>10.4f} ms  [{:.4f}, {:.4f}]\n", p.buffers[x.buffer].name, p.spaces[x.from_space],
                       p.spaces[x.to_space], p.buffers[x.buffer].bytes, x.end - x.start, x.start, x.end);
  out += fmt::format("predicted: latency {:.6g} ms ({}), worst-case frame {:.6g} ms, period {:.6g} ms, energy {:.6g} mJ per frame\n",
                     eval.latency_ms, model == Model::Sync ? "expected, activation-weighted" : "makespan of one frame", eval.worst_latency_ms,
                     eval.period_ms, eval.energy_mj);
  if (lower_bound) out += fmt::format("lower bound: {:.6g}\n", *lower_bound);
  out += "assumptions: transfers charged per (buffer, destination memory space), zero inside a space";
  out += model == Model::Async ? "; copies overlap with computation and each other (no link contention)\n" : "; one host thread serialises blocks and copies\n";
  for (const auto& n : p.notes) out += "  " + n + "\n";
  return out;
}

json mapping_json(const Problem& p, const Summary& s, const Options& o, const json& inputs) {
  json j;
  j["format"] = "adequa.mapping/1";
  j["assignment"] = json::object();
  j["split"] = json::object();
  json estimated = json::array();
  for (int i = 0; i < int(s.assignment.size()); ++i) {
    int u = s.assignment[i];
    j["assignment"][p.blocks[i]] = p.units[u].id;
    if (const auto& sp = p.split[i][u]; sp.host_unit >= 0)
      j["split"][p.blocks[i]] = {{p.units[sp.host_unit].id, 1 - sp.fraction}, {p.units[sp.accel_unit].id, sp.fraction}};
    if (p.estimated[i][u]) estimated.push_back({{"block", p.blocks[i]}, {"unit", p.units[u].id}, {"time_ms", p.w[i][u]}});
  }
  j["objective"] = to_string(o.objective);
  j["model"] = to_string(o.model);
  j["objective_value"] = s.objective_value;
  j["optimal"] = s.optimal;
  j["feasible"] = s.feasible;
  j["solver"] = s.solver;
  j["schedule"] = schedule_json(p, s.schedule);
  j["transfers"] = transfers_json(p, s.schedule);
  j["inputs"] = inputs;
  json pred = {{"latency_ms", s.eval.latency_ms},
               {"worst_case_latency_ms", s.eval.worst_latency_ms},
               {"period_ms", s.eval.period_ms},
               {"energy_mj", s.eval.energy_mj}};
  if (o.deadline_ms) pred["deadline_ms"] = *o.deadline_ms;
  j["predicted"] = pred;
  j["estimated"] = estimated;
  json notes = json::array();
  notes.push_back("transfers charged per (buffer, destination memory space); zero inside one space");
  notes.push_back(o.model == Model::Sync ? "sync: one host thread; latency = sum of activation-weighted block and copy times"
                                         : "async: one worker per unit; copies overlap freely (no link contention); latency = makespan of a frame with every block active");
  for (const auto& n : p.notes) notes.push_back(n);
  j["assumptions"] = notes;
  json search = {{"nodes", s.nodes}, {"termination", to_string(s.termination)}, {"message", s.message}};
  if (s.lower_bound) search["lower_bound"] = *s.lower_bound;
  j["search"] = search;
  return j;
}

Mapping to_mapping(const Problem& p, const Summary& s) {
  Mapping m;
  for (int i = 0; i < int(s.assignment.size()); ++i) {
    int u = s.assignment[i];
    m.assignment[p.blocks[i]] = p.units[u].id;
    if (const auto& sp = p.split[i][u]; sp.host_unit >= 0)
      m.split[p.blocks[i]] = {{p.units[sp.host_unit].id, 1 - sp.fraction}, {p.units[sp.accel_unit].id, sp.fraction}};
  }
  return m;
}

Assignment assignment_from(const Problem& p, const Mapping& m, const std::string& where) {
  Assignment a(p.num_blocks(), -1);
  for (int i = 0; i < p.num_blocks(); ++i) {
    auto it = m.assignment.find(p.blocks[i]);
    if (it == m.assignment.end()) throw InputError(where + ": assignment", "no unit for block \"" + p.blocks[i] + "\"", "every block mapped");
    int u = p.unit_index(it->second);
    if (u < 0) throw InputError(where + ": assignment." + p.blocks[i], "unknown unit \"" + it->second + "\"", "a unit of the platform");
    if (!p.allowed(i, u))
      throw InputError(where + ": assignment." + p.blocks[i], "unit \"" + it->second + "\", which cannot run the block (no time, no kind, or pinned elsewhere)",
                       "an allowed unit");
    a[i] = u;
  }
  return a;
}

std::string comparison_table(const Problem& p, const std::vector<std::pair<std::string, Summary>>& rows,
                             const std::vector<std::pair<std::string, std::string>>& skipped) {
  (void)p;
  std::string out = fmt::format("| {:<10} | {:>12} | {:>12} | {:>12} | {:>12} | {:>12} | {:<8} | {:>10} | {:>8} | {} |\n", "solver", "objective",
                                "latency_ms", "worst_ms", "period_ms", "energy_mJ", "optimal", "nodes", "time_s", "stop");
  out += "|------------|--------------|--------------|--------------|--------------|--------------|----------|------------|----------|------|\n";
  for (const auto& [name, s] : rows)
    out += fmt::format("| {:<10} | {:>12.6g} | {:>12.6g} | {:>12.6g} | {:>12.6g} | {:>12.6g} | {:<8} | {:>10} | {:>8.3f} | {} |\n", name,
                       s.objective_value, s.eval.latency_ms, s.eval.worst_latency_ms, s.eval.period_ms, s.eval.energy_mj,
                       !s.feasible ? "no map" : s.optimal ? "yes" : "no", s.nodes, s.time_s, to_string(s.termination));
  for (const auto& [name, why] : skipped) out += fmt::format("| {:<10} | skipped: {} |\n", name, why);
  return out;
}

}  // namespace adequa::partition
