#pragma once
// VO, the scanline visual odometry of the seed paper's equations 1–2 (ratslam.md §5): two image
// regions reduced to column-intensity profiles; the shift that best aligns the current profile
// with the previous one gives the rotation, the residual difference at that shift a speed proxy.
#include <cstdint>
#include <vector>

#include "algorithms/ratslam/params.hpp"

namespace adequa::ratslam {

struct ProfileMatch {
  int shift = 0;       // s*: current profile at k + max(s, 0) against previous at k + max(−s, 0)
  double score = 0;    // f(s*), mean absolute difference over the overlap (eq. 1)
};

class VisualOdometry {
 public:
  VisualOdometry(const VisualOdometryParams& p, Behaviour b);
  struct Output {
    bool valid = false;  // false on the first image (no previous profile)
    double v = 0, omega = 0;  // m/s, rad/s
  };
  Output process(const std::uint8_t* grey, int width, int height, std::size_t stride);

  // I(x) = mean over rows [y0, y1) of grey(x0 + x, y) / 255.
  static void column_profile(const std::uint8_t* grey, std::size_t stride, int x0, int x1, int y0, int y1, std::vector<double>& out);
  // Shifts 0, −1, …, −(S−1) then 0, 1, …, S−1; the first strict minimum wins (eq. 2).
  static ProfileMatch best_shift(const std::vector<double>& cur, const std::vector<double>& prev, int search);

 private:
  VisualOdometryParams p_;
  Behaviour b_;
  std::vector<double> prev_trans_, prev_rot_, cur_;  // state: the previous profiles
  bool primed_ = false;
};

}  // namespace adequa::ratslam
