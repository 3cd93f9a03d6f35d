#include "algorithms/ratslam/alignment.hpp"

#include "harness/eval/metrics.hpp"

#include <cmath>
#include <stdexcept>

namespace adequa::ratslam {

Eigen::Vector2d Similarity2D::apply(const Eigen::Vector2d& p) const {
  const double c = std::cos(rotation), s = std::sin(rotation);
  return scale * Eigen::Vector2d(c * p.x() - s * p.y(), s * p.x() + c * p.y()) + translation;
}

Similarity2D fit_similarity(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst) {
  if (src.size() != dst.size() || src.size() < 2) throw std::invalid_argument("fit_similarity: needs two point sets of equal size >= 2");
  Eigen::Vector2d ma = Eigen::Vector2d::Zero(), mb = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) {
    ma += src[i];
    mb += dst[i];
  }
  ma /= double(src.size());
  mb /= double(dst.size());
  double spread = 0;
  for (const auto& a : src) spread += (a - ma).squaredNorm();
  Similarity2D s;
  if (spread == 0) {  // a degenerate source (all points equal) has no scale: a translation only
    s.translation = mb - ma;
    return s;
  }
  // The planar similarity of harness/eval (Umeyama restricted to rotations about z).
  std::vector<Eigen::Vector3d> model, data;
  for (std::size_t i = 0; i < src.size(); ++i) {
    model.emplace_back(src[i].x(), src[i].y(), 0.0);
    data.emplace_back(dst[i].x(), dst[i].y(), 0.0);
  }
  const eval::Alignment a = eval::align_points(model, data, eval::AlignMode::Sim2);
  s.scale = a.s;
  s.rotation = std::atan2(a.R(1, 0), a.R(0, 0));
  s.translation = a.t.head<2>();
  return s;
}

double aligned_rmse(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst, Similarity2D* fit) {
  const Similarity2D s = fit_similarity(src, dst);
  double ss = 0;
  for (std::size_t i = 0; i < src.size(); ++i) ss += (s.apply(src[i]) - dst[i]).squaredNorm();
  if (fit) *fit = s;
  return std::sqrt(ss / double(src.size()));
}

}  // namespace adequa::ratslam
