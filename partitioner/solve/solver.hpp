#pragma once
// Mapping search, Ceres style: Options in, Summary out. Exact solvers (exhaustive, mincut, milp,
// bnb) and heuristics (heft, peft, anneal) over one Problem; every schedule a solver returns has
// passed check_schedule. partitioning.md §2-§6.
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "harness/model/mapping.hpp"
#include "harness/util/json.hpp"
#include "partitioner/cost/problem.hpp"
#include "partitioner/schedule/schedule.hpp"

namespace adequa::partition {

struct Options {
  std::string solver = "heft";  // exhaustive, mincut, milp, bnb, heft, peft, anneal
  Model model = Model::Async;
  Objective objective = Objective::Latency;
  std::optional<double> deadline_ms;  // worst-case frame latency (sync) or makespan (async) <= this
  double time_limit_s = 60;           // exact solvers stop here and say so (optimal = false)
  long long max_nodes = 200'000'000;  // exhaustive and bnb
  int max_exhaustive_blocks = 20;     // exhaustive refuses larger problems
  long long anneal_iterations = 0;    // 0: chosen from the problem size (deterministic)
  unsigned seed = 1;                  // anneal
  RankOptions rank;                   // averaging choices of the list schedulers (§1.3)
};

// The exact solvers (bnb, milp) cut a node, and stop, when a lower bound reaches the incumbent
// within this relative tolerance: a mapping better by less is not searched for. With integral
// times the bounds are rounded up first, which makes the test exact.
inline constexpr double kBoundTolerance = 1e-9;
inline bool bound_reaches(double bound, double value) { return bound >= value - kBoundTolerance * std::max(1.0, std::abs(value)); }

// Failed: the solver itself failed (GLPK returned an error); the schedule is the seed's, if any.
enum class Termination { Optimal, Heuristic, NodeLimit, TimeLimit, Interrupted, Infeasible, Failed };
std::string to_string(Termination t);

struct Summary {
  std::string solver;
  Model model = Model::Async;
  Objective objective = Objective::Latency;
  bool feasible = false;  // a mapping was found (and meets the deadline, if any)
  Assignment assignment;
  Schedule schedule;
  Evaluation eval;
  double objective_value = 0;
  bool optimal = false;  // optimality proven
  std::optional<double> lower_bound;
  long long nodes = 0;   // search nodes (exhaustive, bnb), branch-and-bound nodes (milp), iterations (anneal)
  double time_s = 0;
  Termination termination = Termination::Heuristic;
  std::string message;  // why it stopped

  std::string BriefReport() const;                     // one line
  std::string FullReport(const Problem& p) const;      // per-block table, transfers, figures
};

std::vector<std::string> solver_names();
// Empty when `solver` applies to this problem and options; otherwise why not.
std::string not_applicable(const std::string& solver, const Problem& p, const Options& o);
// The solver `--solver auto` (and `adequa reproduce`, and the report's predictions) use: the one
// policy, here only. Sync: mincut where it applies (exact, polynomial), else exhaustive up to
// max_exhaustive_blocks, else anneal. Async: bnb up to kAutoBnbBlocks (exact, proves 24 blocks on
// 3 units in a minute; issue 22), else peft (list scheduling, 10 000 blocks in well under 1 s).
inline constexpr int kAutoBnbBlocks = 24;
std::string auto_solver(const Problem& p, const Options& o);
// Throws InputError for an unknown solver, one that does not apply, or a deadline no mapping can
// meet (proven by a lower bound or by an exact solver).
Summary solve(const Problem& p, const Options& o);

// The individual solvers (solve() dispatches and finishes: schedule, evaluation, checker).
Summary solve_exhaustive(const Problem& p, const Options& o);
Summary solve_mincut(const Problem& p, const Options& o);
Summary solve_milp(const Problem& p, const Options& o);
Summary solve_bnb(const Problem& p, const Options& o);
Summary solve_heft(const Problem& p, const Options& o);
Summary solve_peft(const Problem& p, const Options& o);
Summary solve_anneal(const Problem& p, const Options& o);

// A lower bound on the worst-case frame latency of any mapping (for infeasible deadlines).
double latency_lower_bound(const Problem& p, Model m);
// The async makespan bound the exact solvers start from: for identical units in one memory space
// the critical path, ceil(total work / units) and the tail-energy bound of bnb's root
// (partitioner/solve/README.md); otherwise latency_lower_bound, rounded up for integral times.
double makespan_lower_bound(const Problem& p, const Options& o);
// Every unit interchangeable (one symmetry group) and in one memory space: P|prec|Cmax.
bool identical_units(const Problem& p);
// Every allowed execution time and every transfer time an integer: then so is every makespan.
bool integral_times(const Problem& p);
// Fills schedule (when empty) and evaluation, checks the schedule (std::logic_error when invalid),
// and applies the deadline. Every solver's result goes through it.
void finish_summary(const Problem& p, const Options& o, Summary& s);

// Mapping (adequa.mapping/1) with the fields of the issue: assignment, split, objective,
// objective_value, optimal, solver, schedule, transfers, inputs. Deterministic: no wall times.
json mapping_json(const Problem& p, const Summary& s, const Options& o, const json& inputs);
Mapping to_mapping(const Problem& p, const Summary& s);
// Reads an assignment from a Mapping (evaluate a given mapping); InputError naming the block.
Assignment assignment_from(const Problem& p, const Mapping& m, const std::string& where);

// One row per applicable solver on the same problem (`--solver all`).
std::string comparison_table(const Problem& p, const std::vector<std::pair<std::string, Summary>>& rows,
                             const std::vector<std::pair<std::string, std::string>>& skipped);

}  // namespace adequa::partition
