#pragma once
// Predicted schedules: from a Problem and an assignment (block -> unit), the timeline of one frame
// in the sync or async model, its objective values (latency, period, energy), the checker every
// solver's schedule passes, and the Chrome-trace / Gantt output. partitioning.md §1-§6.
#include <string>
#include <vector>

#include "harness/util/json.hpp"
#include "partitioner/cost/problem.hpp"

namespace adequa::partition {

enum class Model { Sync, Async };
enum class Objective { Latency, Period, Energy };
std::string to_string(Model m);
std::string to_string(Objective o);
Model parse_model(const std::string& s);          // InputError for anything but sync/async
Objective parse_objective(const std::string& s);  // latency, period, energy

using Assignment = std::vector<int>;  // block index -> unit index

struct Task {
  int block = 0, unit = 0;
  double start = 0, end = 0;
};
struct Transfer {
  int buffer = 0, from_space = 0, to_space = 0;
  double start = 0, end = 0;
};
struct Schedule {
  std::vector<Task> tasks;  // one per block
  std::vector<Transfer> transfers;
  double makespan = 0;
};

// A unit's busy intervals, sorted and disjoint, with the insertion rule of §2 step 3.
struct Timeline {
  std::vector<std::pair<double, double>> busy;
  // Earliest t >= ready with [t, t + dur) idle: the first fitting gap, or after the last interval.
  double earliest(double ready, double dur, bool insertion) const;
  void insert(double start, double end);
};

// Sync model: one host thread runs blocks in topological order; each buffer is copied to a memory
// space once, just before its first consumer there (inter-frame consumers included).
Schedule sync_schedule(const Problem& p, const Assignment& a);
// Async model: blocks in the given priority order (a topological order), each on its assigned unit
// at the earliest time its inputs have arrived; insertion into idle gaps when `insertion`, else
// after the unit's last block. Copies start when the producer ends and overlap freely (§6.2).
Schedule async_schedule(const Problem& p, const Assignment& a, const std::vector<int>& order, bool insertion);
// async_schedule in decreasing upward-rank order with insertion (HEFT's list for this assignment).
Schedule async_schedule_ranked(const Problem& p, const Assignment& a);

// Expected sync latency (activation-weighted, §1.4) or the worst-case frame (every block active).
double sync_latency(const Problem& p, const Assignment& a, bool expected);
// Pipelined period (§6.3): max of unit loads, link loads per direction, recurrence bounds.
double async_period(const Problem& p, const Assignment& a);
// Energy of one frame in mJ: sum of alpha w (P_active - P_idle) + frame_ms * sum of P_idle.
double frame_energy(const Problem& p, const Assignment& a, double frame_ms);

struct Evaluation {
  double latency_ms = 0;        // sync: expected; async: makespan
  double worst_latency_ms = 0;  // every block active: the figure a deadline applies to
  double period_ms = 0;
  double energy_mj = 0;
  double objective = 0;
};
Evaluation evaluate(const Problem& p, const Assignment& a, Model m, Objective o, const Schedule& s);

// Empty when the schedule is valid: every block once on its assigned unit for its time,
// precedence with transfer delays, unit exclusivity, and in the sync model one thread.
std::vector<std::string> check_schedule(const Problem& p, const Assignment& a, Model m, const Schedule& s);

// Ranking (§1.3, §2): mean execution time over allowed units, mean communication cost of a buffer
// over cross-space unit pairs (the paper's c-bar; same-space pairs excluded) or all pairs.
struct RankOptions {
  bool mean_over_kinds = false;      // w-bar over unit kinds instead of units
  bool comm_over_all_pairs = false;  // c-bar over all ordered unit pairs (same-space pairs count 0)
};
std::vector<double> mean_w(const Problem& p, const RankOptions& o = {});
std::vector<double> mean_comm(const Problem& p, const RankOptions& o = {});  // per buffer
std::vector<double> upward_rank(const Problem& p, const RankOptions& o = {});
std::vector<double> downward_rank(const Problem& p, const RankOptions& o = {});
// Blocks by decreasing upward rank; ties topologically, then larger downward rank, then id (§2).
std::vector<int> rank_order(const Problem& p, const RankOptions& o = {});

// JSON of a schedule: [{"block", "unit", "start_ms", "end_ms"}] and transfers.
json schedule_json(const Problem& p, const Schedule& s);
json transfers_json(const Problem& p, const Schedule& s);
// Chrome trace (Perfetto): one track per unit and one per link direction, times in microseconds.
json chrome_trace(const Problem& p, const Schedule& s, const std::string& title);
// Data for scripts/plots/gantt.py.
json gantt_data(const Problem& p, const Schedule& s, const std::string& title);

}  // namespace adequa::partition
