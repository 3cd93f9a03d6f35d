#pragma once
// RatSLAM as harness blocks (issue 4): FB1–FB5 of the paper, the optional VO source, plus a Source
// (pinned to the cpu: it reads the dataset) and a Sink (pinned to the cpu: it keeps the run's
// outputs). One frame, in the reference's single-thread order (ratslam.md §1):
//
//   Source ─image─► [VO] ─odom─┐ (or Source ─odom─►)
//     │                        ├──────────────────────────────┐
//     └─image─► FB1 ─match─► FB2 ─inject─► FB3 ─action─► FB5  │
//                             ▲            │  ▲ odom           ▲ acc
//                             └─centre(d=1)┘  └────────── FB4 ─┘◄─odom
//                                                  ▲ state, map (d=1) from FB5
//
// The experience map is shared by FB4 (odometry integration, path to goal, waypoint) and FB5
// (create node / edge, set node, relaxation). To keep the dataflow honest the map lives in FB5
// alone. FB4 owns the odometry accumulator and the goals; at frame f it first applies the
// accumulator reset of frame f−1's SET and reads frame f−1's map snapshot (delay-1 edges
// FB5 → FB4), then integrates frame f's odometry and hands the accumulated motion to FB5 on a
// same-frame edge. That is exactly the reference's order "EM.on_odo (integrate, plan) →
// EM.apply(action) → relax": planning at frame f sees the map as it was after frame f−1.
// Likewise FB2 creates a view-cell record at the packet centre *before* this frame's odometry
// step, which is FB3's output of frame f−1 (delay-1 edge FB3 → FB2).
#include <memory>

#include "algorithms/ratslam/experience_map.hpp"
#include "algorithms/ratslam/local_view.hpp"
#include "algorithms/ratslam/messages.hpp"
#include "algorithms/ratslam/params.hpp"
#include "algorithms/ratslam/pose_cells.hpp"
#include "algorithms/ratslam/visual_odometry.hpp"
#include "harness/data/dataset.hpp"
#include "harness/exec/block.hpp"
#include "harness/graph/graph.hpp"

namespace adequa::ratslam {

// What the Sink keeps of a run (the algorithm writes it out in end_run).
struct FrameRecord {
  std::int64_t frame = 0;
  double time = 0;
  std::uint32_t experience = 0, action = 0, templates = 0;
  bool has_experience = false;
  double ex = 0, ey = 0, eth = 0;  // pose of the current experience at this frame
  PoseMsg odometry;                 // dead reckoning
  TruthMsg truth;
};
struct RunRecord {
  std::vector<FrameRecord> frames;
  std::vector<Experience> nodes;  // the final map
  std::vector<Link> links;
  MapStateMsg last_state;
  NavMsg nav;
  std::uint32_t templates = 0;
  std::vector<std::pair<std::int64_t, std::uint32_t>> closures;  // (frame, dst) of CREATE_EDGEs that added a link
};

// The graph for a configuration and an image size (bytes per frame follow from both).
Graph build_graph(const Config& c, int width, int height);

// A fresh implementation of block `id` for unit kind `kind` ("cpu" or "cpu_pool").
std::unique_ptr<BlockImpl> make_ratslam_block(const std::string& id, const std::string& kind, const Config& c,
                                              std::shared_ptr<const Dataset> dataset, std::shared_ptr<RunRecord> record);

}  // namespace adequa::ratslam
