#pragma once
// The 49-point overlapped retina pattern (hoofr.md §2.4): six rings of eight points plus the
// centre, and its lookup table of offsets and box sizes for 8 scales x 256 orientations.
#include <array>
#include <utility>
#include <vector>

namespace adequa::hoofr {

inline constexpr int kPoints = 49;
inline constexpr int kScales = 8;
inline constexpr int kOrientations = 256;
inline constexpr int kCandidatePairs = 1176;  // 49*48/2
inline constexpr int kPairs = 256;
inline constexpr double kPatternScale = 30.0;  // pixels per normalised unit at scale 0

struct PatternPoint {
  float dx, dy, sigma;  // pixels, relative to the keypoint
};

class RetinaPattern {
 public:
  explicit RetinaPattern(double scale_step = 1.2);
  // Normalised radius, sigma and angle of point p (hoofr.md §2.4 table).
  static double radius(int p);
  static double sigma(int p);
  static double angle(int p);
  const PatternPoint& at(int scale, int orientation, int p) const {
    return table_[(std::size_t(scale) * kOrientations + std::size_t(orientation)) * kPoints + std::size_t(p)];
  }
  // Half-size h_s = ceil(30 * 1.2^s) of the scaled pattern (with the 1e-9 guard of §2.4).
  int half_size(int scale) const { return half_[std::size_t(scale)]; }
  double scale_step() const { return step_; }

 private:
  double step_;
  std::vector<PatternPoint> table_;
  std::array<int, kScales> half_{};
};

// Candidate pair index(a, b) = a(a-1)/2 + b for a > b (hoofr.md §2.2), and its inverse.
inline int pair_index(int a, int b) { return a * (a - 1) / 2 + b; }
std::pair<int, int> pair_points(int index);

// The 40 orientation pairs (hoofr.md §2.5), as global point indices (a, b).
const std::array<std::pair<int, int>, 40>& orientation_pairs();

}  // namespace adequa::hoofr
