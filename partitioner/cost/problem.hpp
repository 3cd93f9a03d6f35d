#pragma once
// The partitioner's cost model: Graph + Profile + Platform -> Problem, the one table every solver
// reads (blocks x units execution times, output buffers with their consumers, transfer times by
// memory space, pins, forbidden placements, activation rates). partitioning.md §1, §5, §9.
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "harness/graph/graph.hpp"
#include "harness/model/platform.hpp"
#include "harness/model/profile.hpp"

namespace adequa::partition {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

struct PUnit {
  std::string id, kind, memory;
  int space = 0;  // index into Problem::spaces
  double power_active_w = 0, power_idle_w = 0;
};

// One output buffer: (producing block, port). A copy to a memory space serves every consumer in
// that space (partitioning.md §1.1), so transfers are charged per (buffer, destination space).
struct PBuffer {
  int producer = 0;
  std::string port;
  std::uint64_t bytes = 0;
  std::vector<int> consumers;          // same-frame consumers (precedence + transfer)
  std::vector<int> delayed_consumers;  // inter-frame consumers (transfer only, charged in their frame)
  std::string name;                    // "FB1.out"
};

// Split of a data-parallel block between a host unit and an accelerator (partitioning.md §6.5).
struct SplitChoice {
  int host_unit = -1, accel_unit = -1;
  double fraction = 0;        // share given to the accelerator
  double time_ms = 0;         // t(f) of the split block
  double whole_host_ms = 0;   // c
};

struct Problem {
  std::string name;
  std::vector<std::string> blocks;       // graph order
  std::vector<std::string> groups;
  std::vector<PUnit> units;
  std::vector<std::string> spaces;
  std::vector<std::vector<double>> w;    // [block][unit] ms per invocation; kInf when not allowed
  std::vector<std::vector<bool>> estimated;  // [block][unit] time derived from callgrind events
  std::vector<std::vector<SplitChoice>> split;  // [block][unit]; host_unit < 0 when w is the unsplit time
  std::vector<double> activation;        // alpha_i in (0, 1]
  std::vector<PBuffer> buffers;
  std::vector<std::vector<int>> in_buffers;   // [block] same-frame buffers it consumes
  std::vector<std::vector<int>> out_buffers;  // [block]
  std::vector<std::vector<int>> preds, succs; // same-frame, unique, sorted
  std::vector<int> topo;                      // a topological order
  // Delayed edges as (from block, to block, delay, buffer) for recurrence bounds (§6.3).
  struct Recurrence { int from, to, delay, buffer; };
  std::vector<Recurrence> recurrences;
  std::vector<std::vector<double>> latency_ms;   // [from space][to space]
  std::vector<std::vector<double>> ms_per_byte;  // [from space][to space]
  std::vector<std::string> notes;                // assumptions and estimates, printed with results

  int num_blocks() const { return int(blocks.size()); }
  int num_units() const { return int(units.size()); }
  int num_spaces() const { return int(spaces.size()); }
  bool allowed(int b, int u) const { return w[b][u] < kInf; }
  int space_of(int u) const { return units[u].space; }
  // Transfer time of buffer b from one space to another: 0 inside a space, else L + bytes / B.
  double xfer_ms(int b, int from_space, int to_space) const {
    if (from_space == to_space) return 0.0;
    return latency_ms[from_space][to_space] + double(buffers[b].bytes) * ms_per_byte[from_space][to_space];
  }
  double min_w(int b) const;
  int unit_index(const std::string& id) const;   // -1 when absent
  int block_index(const std::string& id) const;  // -1 when absent
  // Units that are interchangeable: same kind, space, power and time column (pins and forbids
  // change the column, so they break the symmetry). group[u] = smallest such unit index.
  std::vector<int> symmetry_groups() const;
};

struct BuildOptions {
  std::vector<std::pair<std::string, std::string>> pins;     // block, unit
  std::vector<std::pair<std::string, std::string>> forbids;  // block, unit
  bool estimate_from_events = true;  // host kinds without a time: Ir x fitted ms-per-instruction (§9.6)
  bool split = true;                 // optimise split fractions of splittable blocks (§6.5)
  // Where the inputs came from, for messages.
  std::string graph_where = "graph", profile_where = "profile", platform_where = "platform";
};

// Builds and validates the Problem. InputError names the block, unit or key: a graph block absent
// from the profile (or the reverse), a block no unit can run, a unit whose memory space has no
// link to another, a negative or missing time, a bad pin or forbid.
Problem build_problem(const Graph& g, const Profile& prof, const Platform& plat, const BuildOptions& opt = {});

// Per-kind ms-per-instruction factors fitted on blocks that have both a time and an Ir count
// (least squares through the origin: a = sum t*Ir / sum Ir^2, §9.6).
std::map<std::string, double> fit_ms_per_instruction(const Profile& prof);

// The split time of §6.5: t(f) = max((1 - f) c, L + f (g + tau)), minimised over f in [0, 1] with
// NLopt (bounded, derivative-free). Returns {f, t(f)}.
std::pair<double, double> optimise_split(double c, double g, double L, double tau);

// STG (Standard Task Graph Set) import: "n" then n + 2 lines "id cost npred pred...", with
// dummy entry 0 and exit n + 1; '#' starts a comment. Produces a graph of blocks "T<id>" on
// `cores` identical cpu units in one memory space, with the costs as a profile.
struct StgInstance {
  Graph graph;
  Profile profile;
  Platform platform;
};
StgInstance load_stg(const std::string& path, int cores);
StgInstance parse_stg(const std::string& text, const std::string& where, int cores);

}  // namespace adequa::partition
