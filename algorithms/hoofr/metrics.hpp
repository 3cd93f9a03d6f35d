#pragma once
// The trajectory metrics a HOOFR-SLAM run reports (hoofr.md §5): KITTI segment errors (§5.1) and
// ATE after SE(3) Horn/Umeyama alignment (§5.2), both from harness/eval, plus the end-point drift
// and per-frame translation error used on short sequences.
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

}  // namespace adequa::hoofr
