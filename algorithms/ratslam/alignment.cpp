#include "algorithms/ratslam/alignment.hpp"

#include <cmath>
#include <stdexcept>

namespace adequa::ratslam {

Eigen::Vector2d Similarity2D::apply(const Eigen::Vector2d& p) const {
  const double c = std::cos(rotation), s = std::sin(rotation);
  return scale * Eigen::Vector2d(c * p.x() - s * p.y(), s * p.x() + c * p.y()) + translation;
}

Similarity2D fit_similarity(const std::vector<Eigen::Vector2d>& src, const std::vector<Eigen::Vector2d>& dst) {
  if (src.size() != dst.size() || src.size() < 2) throw std::invalid_argument("fit_similarity: needs two point sets of equal size >= 2");
  // Least squares in the complex plane: with centred points a_i, b_i, the best s·e^{iθ} is
  // Σ conj(a_i)·b_i / Σ |a_i|² (the 2-D case of Umeyama's closed form).
  Eigen::Vector2d ma = Eigen::Vector2d::Zero(), mb = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) {
    ma += src[i];
    mb += dst[i];
  }
  ma /= double(src.size());
  mb /= double(dst.size());
  double re = 0, im = 0, norm = 0;
  for (std::size_t i = 0; i < src.size(); ++i) {
    const Eigen::Vector2d a = src[i] - ma, b = dst[i] - mb;
    re += a.x() * b.x() + a.y() * b.y();
    im += a.x() * b.y() - a.y() * b.x();
    norm += a.squaredNorm();
  }
  Similarity2D s;
  if (norm == 0) {  // a degenerate source (all points equal) has no scale: a translation only
    s.translation = mb - ma;
    return s;
  }
  s.scale = std::hypot(re, im) / norm;
  s.rotation = std::atan2(im, re);
  s.translation = Eigen::Vector2d::Zero();
  s.translation = mb - s.apply(ma);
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
