#pragma once
// The trajectory metrics a HOOFR-SLAM run reports (hoofr.md §5): KITTI segment errors (§5.1) and
// ATE after SE(3) Horn/Umeyama alignment (§5.2), both from harness/eval, plus the end-point drift
// and per-frame translation error used on short sequences.
#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "harness/util/json.hpp"

namespace adequa::hoofr {

struct TrajectoryMetrics {
  std::size_t poses = 0;
  double path_length = 0;       // metres, from the ground truth
  double ate_rmse = 0;          // metres after alignment
  double ate_percent = 0;       // 100 * ate_rmse / path_length
  double final_error = 0;       // |t_est(N-1) - t_gt(N-1)| without alignment (same origin)
  double translation_percent = 0;  // 100 * mean over frames of |t_est - t_gt| / path length so far
  double kitti_t_err = -1;      // % (KITTI devkit, -1 when no 100 m segment exists)
  double kitti_r_err = -1;      // deg / 100 m
  std::size_t kitti_segments = 0;
  json to_json() const;
};

// gt and est: camera-to-world poses of the same frames, frame 0 of both at the origin.
TrajectoryMetrics evaluate_trajectory(const std::vector<Eigen::Isometry3d>& gt, const std::vector<Eigen::Isometry3d>& est);

// Loop closures against ground-truth revisits (a rendered dataset's meta.json lists, for every
// frame that comes back to an earlier place, the frame of its first visit).
struct LoopEvaluation {
  int detections = 0;       // accepted loop closures
  int true_positives = 0;   // measured relative pose agrees with the ground truth (see below)
  int false_positives = 0;
  int events = 0;           // revisit events: maximal runs of consecutive revisit frames
  int events_detected = 0;  // events with at least one true loop closure whose query lies in them
  double precision = 1;     // true_positives / detections (1 when nothing was accepted)
  double recall = 1;        // events_detected / events (1 when there is no revisit)
  json to_json() const;
};
struct LoopPair {
  std::int64_t query_frame = -1, match_frame = -1;
  Eigen::Isometry3d relative = Eigen::Isometry3d::Identity();  // measured T_match^-1 T_query
};
// gt: ground-truth camera-to-world pose per frame index; revisit_frames: the frames that revisit
// an earlier place, ascending. A closure is true when its measured relative pose is within
// max_translation metres and max_rotation_deg of the ground truth's T_match^-1 T_query: what
// matters to the pose graph is the edge, and two views 10 m apart along one street with a
// correct edge are a valid closure, while a wrong edge is false however close the places are.
LoopEvaluation evaluate_loops(const std::vector<LoopPair>& loops, const std::vector<Eigen::Isometry3d>& gt,
                              const std::vector<std::int64_t>& revisit_frames, double max_translation = 1.0,
                              double max_rotation_deg = 3.0);

}  // namespace adequa::hoofr
