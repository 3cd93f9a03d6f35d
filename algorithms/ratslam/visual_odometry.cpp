#include "algorithms/ratslam/visual_odometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace adequa::ratslam {

VisualOdometry::VisualOdometry(const VisualOdometryParams& p, Behaviour b) : p_(p), b_(b) {}

void VisualOdometry::column_profile(const std::uint8_t* grey, std::size_t stride, int x0, int x1, int y0, int y1,
                                    std::vector<double>& out) {
  out.assign(std::size_t(x1 - x0), 0.0);
  for (int y = y0; y < y1; ++y) {
    const std::uint8_t* row = grey + std::size_t(y) * stride + x0;
    for (int x = 0; x < x1 - x0; ++x) out[std::size_t(x)] += row[x];
  }
  const double s = 1.0 / (255.0 * (y1 - y0));
  for (double& v : out) v *= s;
}

ProfileMatch VisualOdometry::best_shift(const std::vector<double>& cur, const std::vector<double>& prev, int search) {
  const int w = int(cur.size());
  ProfileMatch best;
  best.score = std::numeric_limits<double>::infinity();
  auto score = [&](int s) {
    // f(s) = 1/(w − |s|) Σ_k |I_t(k + max(s, 0)) − I_{t−1}(k + max(−s, 0))|   (eq. 1)
    const int n = w - std::abs(s), a = std::max(s, 0), b = std::max(-s, 0);
    double sum = 0;
    for (int k = 0; k < n; ++k) sum += std::fabs(cur[std::size_t(k + a)] - prev[std::size_t(k + b)]);
    return sum / n;
  };
  for (int s = 0; s > -search; --s) {
    const double f = score(s);
    if (f < best.score) best = {s, f};
  }
  for (int s = 0; s < search; ++s) {
    const double f = score(s);
    if (f < best.score) best = {s, f};
  }
  return best;
}

VisualOdometry::Output VisualOdometry::process(const std::uint8_t* grey, int width, int height, std::size_t stride) {
  Output o;
  auto hi = [](int mx, int size) { return mx < 0 ? size : mx; };
  const int S = VisualOdometryParams::kSearch;
  // Rotation from the rotation region.
  column_profile(grey, stride, p_.rot_x_min, hi(p_.rot_x_max, width), p_.rot_y_min, hi(p_.rot_y_max, height), cur_);
  if (primed_) {
    const ProfileMatch m = best_shift(cur_, prev_rot_, S);
    o.omega = m.shift * (p_.camera_fov_deg / width) * p_.camera_hz * std::numbers::pi / 180.0;
  }
  prev_rot_.swap(cur_);
  // Speed from the translation region.
  column_profile(grey, stride, p_.trans_x_min, hi(p_.trans_x_max, width), p_.trans_y_min, hi(p_.trans_y_max, height), cur_);
  if (primed_) {
    const ProfileMatch m = best_shift(cur_, prev_trans_, S);
    o.v = std::min(m.score * p_.trans_scaling, p_.trans_max);
  }
  prev_trans_.swap(cur_);
  // The reference compares the first image with zero profiles (garbage, §8.20); that output is
  // dropped anyway because the first odometry step only primes the time stamp (§1), so both
  // behaviours mark it invalid.
  o.valid = primed_;
  primed_ = true;
  return o;
}

}  // namespace adequa::ratslam
