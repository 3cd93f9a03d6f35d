#pragma once
// 2-D similarity alignment (rotation, translation, scale) and the RMSE after it, used for
// map_error_m and odometry_error_m: a thin adapter over harness/eval's planar Umeyama fit.
#include <Eigen/Core>
#include <vector>

namespace adequa::ratslam {

struct Similarity2D {
  double scale = 1, rotation = 0;  // radians
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();
  Eigen::Vector2d apply(const Eigen::Vector2d& p) const;
};

// The similarity that maps src onto dst in the least-squares sense (needs >= 2 distinct points).
Similarity2D fit_similarity(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst);
// RMSE of |S(src_i) − dst_i| for the best S.
double aligned_rmse(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst, Similarity2D* fit = nullptr);

}  // namespace adequa::ratslam
