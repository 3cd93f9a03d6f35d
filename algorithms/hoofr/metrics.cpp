#include "algorithms/hoofr/metrics.hpp"

#include <cmath>
#include <numbers>

#include <Eigen/SVD>

namespace adequa::hoofr {

json TrajectoryMetrics::to_json() const {
  return json{{"poses", poses},
              {"path_length_m", path_length},
              {"ate_rmse_m", ate_rmse},
              {"ate_percent_of_path", ate_percent},
              {"final_error_m", final_error},
              {"translation_error_percent", translation_percent},
              {"kitti_t_err_percent", kitti_t_err},
              {"kitti_r_err_deg_per_100m", kitti_r_err},
              {"kitti_segments", kitti_segments}};
}

TrajectoryMetrics evaluate_trajectory(const std::vector<Eigen::Isometry3d>& gt, const std::vector<Eigen::Isometry3d>& est) {
  TrajectoryMetrics m;
  const std::size_t n = std::min(gt.size(), est.size());
  m.poses = n;
  if (n == 0) return m;
  std::vector<double> dist(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) dist[i] = dist[i - 1] + (gt[i].translation() - gt[i - 1].translation()).norm();
  m.path_length = dist[n - 1];
  m.final_error = (est[n - 1].translation() - gt[n - 1].translation()).norm();
  double acc = 0;
  int cnt = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (dist[i] > 0) {
      acc += (est[i].translation() - gt[i].translation()).norm() / dist[i];
      ++cnt;
    }
  m.translation_percent = cnt ? 100.0 * acc / cnt : 0.0;
  // §5.2: Horn/Umeyama without scale.
  Eigen::Vector3d mm = Eigen::Vector3d::Zero(), dm = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mm += est[i].translation();
    dm += gt[i].translation();
  }
  mm /= double(n);
  dm /= double(n);
  Eigen::Matrix3d W = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) W += (est[i].translation() - mm) * (gt[i].translation() - dm).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(W.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d S = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1;
  const Eigen::Matrix3d R = svd.matrixU() * S * svd.matrixV().transpose();
  const Eigen::Vector3d t = dm - R * mm;
  double se = 0;
  for (std::size_t i = 0; i < n; ++i) se += (R * est[i].translation() + t - gt[i].translation()).squaredNorm();
  m.ate_rmse = std::sqrt(se / double(n));
  m.ate_percent = m.path_length > 0 ? 100.0 * m.ate_rmse / m.path_length : 0.0;
  // §5.1: KITTI segments from every 10th frame, lengths 100..800 m.
  double tsum = 0, rsum = 0;
  for (std::size_t f = 0; f < n; f += 10)
    for (int L = 100; L <= 800; L += 100) {
      std::size_t l = f;
      while (l < n && dist[l] <= dist[f] + L) ++l;
      if (l >= n) continue;
      const Eigen::Isometry3d dP = gt[f].inverse() * gt[l], dQ = est[f].inverse() * est[l];
      const Eigen::Isometry3d E = dQ.inverse() * dP;
      const double r = std::acos(std::clamp((E.linear().trace() - 1.0) / 2.0, -1.0, 1.0));
      tsum += E.translation().norm() / L;
      rsum += r / L;
      ++m.kitti_segments;
    }
  if (m.kitti_segments) {
    m.kitti_t_err = 100.0 * tsum / double(m.kitti_segments);
    m.kitti_r_err = rsum / double(m.kitti_segments) * 180.0 / std::numbers::pi * 100.0;
  }
  return m;
}

}  // namespace adequa::hoofr
