#pragma once
// Map processing (hoofr.md §3.7): pose-graph optimisation over SE(3) keyframe poses with Ceres
// (quaternion + translation per vertex, EigenQuaternionManifold, Levenberg–Marquardt), odometry
// and loop edges, a robust loss on loop edges, the first vertex fixed.
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace adequa::hoofr {

struct PoseGraphEdge {
  int i = 0, j = 0;
  Eigen::Isometry3d z = Eigen::Isometry3d::Identity();  // measured T_i^-1 T_j
  double weight = 1.0;                                   // information scale
  bool loop = false;
};

struct PoseGraphOptions {
  double huber = 1.0;  // robust loss scale on loop edges
  int max_iterations = 100;
};

struct PoseGraphSummary {
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
  bool converged = false;
  std::string message;
};

// Residual of one edge with the current poses: (translation error, 2 * vector part of the
// rotation error quaternion), the first-order form of Log(Z^-1 T_i^-1 T_j) (hoofr.md §3.7).
Eigen::Matrix<double, 6, 1> edge_residual(const Eigen::Isometry3d& ti, const Eigen::Isometry3d& tj, const Eigen::Isometry3d& z);

// Optimises poses in place (vertex 0 fixed). InputError when an edge names a missing vertex.
PoseGraphSummary optimise_pose_graph(std::vector<Eigen::Isometry3d>& poses, const std::vector<PoseGraphEdge>& edges,
                                     const PoseGraphOptions& opts = {});

// The Ceres solve alone, on its parameters (translation and unit quaternion per vertex, updated in
// place): optimise_pose_graph is pose -> (t, q), this, (t, q) -> pose. Units that do the two
// conversions themselves call it (the opencl Map processing block, which converts on its device).
PoseGraphSummary solve_pose_graph(std::vector<Eigen::Vector3d>& t, std::vector<Eigen::Quaterniond>& q, const std::vector<PoseGraphEdge>& edges,
                                  const PoseGraphOptions& opts = {});

}  // namespace adequa::hoofr
