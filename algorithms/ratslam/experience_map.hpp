#pragma once
// FB4 and FB5, the experience map (ratslam.md §4).
//   OdometryAccumulator (FB4): integrates every odometry step into the motion since the current
//     experience (Δx, Δy, φ, τ) and keeps a plain dead-reckoned pose (§4.1).
//   ExperienceMap (FB5): the graph of experiences and links — create node, create edge, set node
//     — and its relaxation (§4.2, §4.3). It owns the map; FB4 sees it only through a snapshot.
//   GoalPlanner (FB4): goals, Dijkstra over the map (Boost.Graph), the next waypoint (§4.5).
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include "algorithms/ratslam/params.hpp"
#include "algorithms/ratslam/pose_cells.hpp"

namespace adequa::ratslam {

// The motion since the current experience, as FB5 needs it to place a node or a link.
struct Accumulated {
  double dx = 0, dy = 0, phi = 0, tau = 0;
};

// What a SET does to the accumulator (FB5 → FB4, applied before the next odometry step).
struct AccumulatorReset {
  bool reset = false;
  double phi = 0;
  bool reset_time = false;
};

class OdometryAccumulator {
 public:
  OdometryAccumulator(const ExperienceMapParams& p, Behaviour b);
  void apply(const AccumulatorReset& r);
  // §4.1: v [m/s], ω [rad/s] over dt [s].
  void integrate(double v, double omega, double dt);
  const Accumulated& accumulated() const { return acc_; }
  // Dead reckoning from the start (same initial heading), for the odometry trajectory.
  double x() const { return x_; }
  double y() const { return y_; }
  double th() const { return th_; }
  double time() const { return time_; }  // seconds since the first odometry step

 private:
  Accumulated acc_;
  double x_ = 0, y_ = 0, th_ = 0, time_ = 0;
};

struct Experience {
  double x = 0, y = 0, th = 0;
  std::uint32_t vt = 0;
  std::int64_t frame = 0;  // frame on which it was created
};

struct Link {
  std::uint32_t from = 0, to = 0;
  double d = 0, h = 0, f = 0, t = 0;  // distance, heading to 'to', heading change, time (§4.2)
};

class ExperienceMap {
 public:
  ExperienceMap(const ExperienceMapParams& p, Behaviour b);
  // Applies an action (§4.2) with the motion accumulated so far; returns what the accumulator
  // must do. Relaxation runs afterwards (on action frames only with --compat openratslam).
  AccumulatorReset apply(const ActionResult& a, const Accumulated& acc, std::int64_t frame);
  // §4.3: exp_loops Gauss–Seidel passes over the links in creation order per experience.
  void relax();
  void relax_pass();  // one pass of relax()
  // The iterative form of the default behaviour's relaxation (settle() below computes its end
  // point directly and falls back to this): the same passes, at most exp_loops of them, but only
  // while the map still moves — it stops after a pass at whose end no node coordinate has moved
  // by more than kRelaxTolerance (metres or radians) from where it was at the pass's start, and a
  // later call does nothing until a link is added whose own correction would exceed it. So the
  // work follows what changed: nothing on a settled map, passes after a loop closure. Returns the
  // passes run.
  static constexpr double kRelaxTolerance = 1e-6;
  int relax_while_moving(double tolerance = kRelaxTolerance);
  bool settled() const { return settled_; }

  // The point relax_pass() converges to, computed directly (the default behaviour's relaxation).
  // With c < 1 the passes converge, for a loop whose odometry disagrees, to a cycle: each pass
  // moves the nodes and brings them back (with c = 0.5 the last link of a loop in pass order ends
  // each pass satisfied, the others not). Its start point x and the per-pass link multipliers z solve
  //   (I/c + L)·z + A·x = b,   Aᵀ·z = 0,
  // with A the link–node incidence (−1 at 'from', +1 at 'to'), L the strictly lower triangle of
  // A·Aᵀ in pass order (the Gauss–Seidel coupling) and b the links' targets: f for the headings,
  // d·(cos, sin)(θ_from + h) for the positions, θ_from as the pass sees it when it reaches the
  // link. This is not the least-squares solution (that is L = 0, the fixed point of Jacobi or of
  // c → 0). One sparse LU per call, three right-hand sides; every component keeps its centroid,
  // as the passes do. Returns false (poses untouched) when it does not apply or does not check
  // out: c = 1 (the passes do not converge on an inconsistent loop), a heading residual that
  // keeps changing branch at ±π, or a verification pass that moves a node by more than
  // `tolerance`.
  bool relax_to_fixed_point(double tolerance = kRelaxTolerance);
  // The default behaviour's relaxation (§8.21 fixed: every frame): nothing while the map is
  // settled and the links added since fit within the tolerance (as relax_while_moving decides),
  // else relax_to_fixed_point(), else (it failed) relax_while_moving(). exp_loops = 0 turns the
  // relaxation off as in compat. Returns 1 when it solved, 0 otherwise.
  int settle(double tolerance = kRelaxTolerance);
  struct RelaxStats {
    std::uint64_t solves = 0;           // relax_to_fixed_point() calls that succeeded
    std::uint64_t branch_rounds = 0;    // extra heading solves after a residual changed branch
    std::uint64_t fallbacks = 0;        // settle() calls that fell back to the passes
    std::uint64_t fallback_passes = 0;  // passes those ran
  };
  const RelaxStats& relax_stats() const { return stats_; }

  // Frame entry point: apply, then relax when the behaviour says so (compat: relax() on action
  // frames; default: settle() every frame).
  AccumulatorReset process(const ActionResult& a, const Accumulated& acc, std::int64_t frame);

  const std::vector<Experience>& experiences() const { return ex_; }
  // For a relaxation done elsewhere (the OpenCL FB5 writes its relaxed poses back here); the
  // structure (ids, links) stays this class's.
  Experience& experience_pose_slot(std::uint32_t id) { return ex_.at(id); }
  const std::vector<Link>& links() const { return links_; }
  std::uint32_t current() const { return current_; }
  std::uint64_t loop_closures() const { return loop_closures_; }

  // Exposed for tests: add a node or a link directly.
  std::uint32_t add_experience(const Experience& e);
  void add_link(const Link& l);

 private:
  AccumulatorReset set_current(std::uint32_t id, double rel);
  Link make_link(std::uint32_t from, std::uint32_t to, const Accumulated& acc, double rel) const;

  ExperienceMapParams p_;
  Behaviour b_;
  // State: nodes, links (outgoing lists per node in creation order), the current node.
  std::vector<Experience> ex_;
  std::vector<Link> links_;
  std::vector<std::vector<std::uint32_t>> out_, in_;  // node → link indices
  std::uint32_t current_ = 0;
  std::uint64_t loop_closures_ = 0;
  // relax_while_moving: whether the last pass moved nothing beyond the tolerance, and how many
  // links existed then.
  bool settled_ = false;
  std::size_t settled_links_ = 0;
  std::vector<double> before_;  // scratch: node poses before a pass
  RelaxStats stats_;
  // Whether every link added since the map settled is satisfied within the tolerance (then a
  // pass would move nothing beyond it); marks the links as seen.
  bool new_links_fit(double tolerance);
};

// Node poses and link ends as FB4 receives them (a snapshot of the previous frame's map).
struct MapView {
  std::span<const Experience> nodes;
  std::span<const Link> links;
  std::uint32_t current = 0;
};

struct NavigationState {
  std::int64_t goal = -1;      // experience id of the active goal, −1 without one
  std::int64_t waypoint = -1;  // next experience towards it
  double subgoal_distance = 0, subgoal_bearing = 0;  // from the current experience
  std::uint32_t goals_set = 0, reached = 0, timed_out = 0, unreachable = 0, rejected = 0;
};

// The goal list of §4.5 and its bookkeeping, shared by GoalPlanner and the opencl FB4 (which
// finds the paths on the device). advance(): the first goal is dropped when `reached` or past
// its timeout; then, without a plan, plan(goal) gives the path cost to it (not finite, or the
// largest double: dropped as unreachable) and the timeout becomes now + cost. Returns the
// active goal, or −1.
struct GoalQueue {
  std::vector<std::uint32_t> goals;
  std::optional<double> timeout;
  template <class Plan>
  std::int64_t advance(bool reached, double now, NavigationState& nav, Plan&& plan) {
    if (goals.empty()) return -1;
    if (reached) {
      goals.erase(goals.begin());
      ++nav.reached;
      timeout.reset();
    } else if (timeout && now > *timeout) {
      goals.erase(goals.begin());
      ++nav.timed_out;
      timeout.reset();
    }
    if (goals.empty()) return -1;
    if (!timeout) {
      const double cost = plan(goals.front());
      if (!std::isfinite(cost) || cost == std::numeric_limits<double>::max()) {
        goals.erase(goals.begin());
        ++nav.unreachable;
        return -1;
      }
      timeout = now + cost;
    }
    return goals.front();
  }
};

class GoalPlanner {
 public:
  static constexpr double kGoalRadius = 0.1;      // m, hard-coded in the reference (iRat scale)
  static constexpr double kWaypointRadius = 0.2;  // m
  static constexpr std::size_t kMaxGoals = 10;
  // add_goal(x, y): the nearest experience within 0.1 m; false when none or the list is full.
  bool add_goal(const MapView& map, double x, double y);
  // Per odometry step (§4.5): pops reached / timed-out goals, plans when needed, sets the waypoint.
  void update(const MapView& map, double now);
  const NavigationState& state() const { return nav_; }
  std::size_t pending() const { return queue_.goals.size(); }
  // Dijkstra over the links as an undirected graph with cost t: distance and predecessor per node.
  static void shortest_paths(const MapView& map, std::uint32_t source, std::vector<double>& dist,
                             std::vector<std::int64_t>& pred);

 private:
  GoalQueue queue_;
  std::vector<std::int64_t> next_;  // predecessor towards the current node, per experience
  NavigationState nav_;
};

}  // namespace adequa::ratslam
