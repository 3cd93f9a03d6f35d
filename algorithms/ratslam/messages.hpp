#pragma once
// The values on RatSLAM's edges: flat, trivially copyable structs (one per port type), so a port
// is a byte buffer the executor can copy between memory spaces and a device kernel can read.
#include <cstdint>
#include <type_traits>

#include "algorithms/ratslam/experience_map.hpp"

namespace adequa::ratslam {

// Source → FB1, VO: a header followed by width·height grey bytes (row-major, no padding).
struct ImageHeader {
  std::int32_t width = 0, height = 0;
  std::int64_t frame = 0;
  double time = 0;
};

// Source or VO → FB3, FB4: velocities over the interval from the previous frame.
struct OdomMsg {
  double v = 0, omega = 0, dt = 0;
  std::int32_t valid = 0;  // 0 on the first frame: the step only primes the time stamp (§1)
  std::int32_t pad = 0;
};

// Source → Sink: the ground-truth planar pose, when the dataset has one.
struct TruthMsg {
  double x = 0, y = 0, yaw = 0, time = 0;
  std::int32_t valid = 0, pad = 0;
};

// FB1 → FB2, Sink: the local view's answer.
struct ViewMatchMsg {
  std::uint32_t vt = 0;
  std::uint32_t learnt = 0;
  std::uint32_t templates = 0;  // size of the store after this frame
  std::uint32_t pad = 0;
  double rel_rad = 0, error = 0;
};

// FB3 → FB2 (delay 1): the packet centre after the previous odometry step.
struct CentreMsg {
  double x = 0, y = 0, th = 0;
};

// FB2 → FB3: the view-template event and its injection.
struct InjectMsg {
  std::uint32_t vt = 0, prev_vt = 0, vt_count = 0;
  std::int32_t inject = 0;
  std::int32_t x = 0, y = 0, th = 0, pad = 0;
  double energy = 0, vt_delta_pc_th = 0;
};

// FB3 → FB5: the experience action (TopologicalAction in the reference).
struct ActionMsg {
  std::uint32_t action = 0, src = 0, dst = 0, vt = 0;
  double rel_rad = 0;
};

// FB4 → FB5: the motion accumulated since the current experience; FB4 → Sink: dead reckoning.
struct AccumulatedMsg {
  double dx = 0, dy = 0, phi = 0, tau = 0;
};
struct PoseMsg {
  double x = 0, y = 0, th = 0, time = 0;
};

// FB5 → FB4 (delay 1), Sink: the map's current node, the accumulator reset of a SET, counts.
struct MapStateMsg {
  std::uint32_t current = 0, experiences = 0, links = 0, action = 0;
  std::uint32_t src = 0, dst = 0;
  std::uint32_t reset = 0, reset_time = 0;
  std::uint32_t closure = 0;  // 1 when this frame's CREATE_EDGE added a link (a loop closure)
  std::uint32_t pad = 0;
  std::uint64_t loop_closures = 0;
  double reset_phi = 0;
  double x = 0, y = 0, th = 0;  // pose of the current experience
};

// FB4 → Sink: navigation to the active goal.
struct NavMsg {
  std::int64_t goal = -1, waypoint = -1;
  double subgoal_distance = 0, subgoal_bearing = 0;
  std::uint32_t goals_set = 0, reached = 0, timed_out = 0, unreachable = 0;
};

// FB5 → FB4 (delay 1), Sink: the map snapshot, as arrays of Experience and Link (experience_map.hpp).

static_assert(std::is_trivially_copyable_v<Experience> && std::is_trivially_copyable_v<Link>);

}  // namespace adequa::ratslam
