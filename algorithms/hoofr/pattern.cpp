#include "algorithms/hoofr/pattern.hpp"

#include <cmath>
#include <numbers>

namespace adequa::hoofr {

namespace {
// hoofr.md §2.4: bigR = 2/3, smallR = 1/12, u = (bigR - smallR)/15; ring radii bigR - {0,5,9,12,14}u
// and smallR.
constexpr double kRingRadius[6] = {2.0 / 3.0, 17.0 / 36.0, 19.0 / 60.0, 1.0 / 5.0, 11.0 / 90.0, 1.0 / 12.0};
}  // namespace

double RetinaPattern::radius(int p) { return p == 48 ? 0.0 : kRingRadius[p / 8]; }
double RetinaPattern::sigma(int p) { return p == 48 ? (1.0 / 12.0) / 2.0 : kRingRadius[p / 8] / 2.0; }
double RetinaPattern::angle(int p) {
  if (p == 48) return 0.0;
  const int ring = p / 8, k = p % 8;
  // Odd rings are staggered by 22.5 degrees (hoofr.md §2.4 "Geometry").
  return 2.0 * std::numbers::pi * k / 8.0 + (ring % 2) * std::numbers::pi / 8.0;
}

RetinaPattern::RetinaPattern(double scale_step) : step_(scale_step) {
  table_.resize(std::size_t(kScales) * kOrientations * kPoints);
  for (int s = 0; s < kScales; ++s) {
    const double scale = kPatternScale * std::pow(step_, s);
    // (r0 + sigma0) = 1, so h_s = ceil(30 * 1.2^s); the guard keeps s = 1 at 36 (hoofr.md §2.4).
    half_[std::size_t(s)] = int(std::ceil(scale - 1e-9));
    for (int o = 0; o < kOrientations; ++o) {
      const double theta = 2.0 * std::numbers::pi * o / kOrientations;
      for (int p = 0; p < kPoints; ++p) {
        const double r = radius(p) * scale, a = angle(p) + theta;
        PatternPoint& pt = table_[(std::size_t(s) * kOrientations + std::size_t(o)) * kPoints + std::size_t(p)];
        pt.dx = float(r * std::cos(a));
        pt.dy = float(r * std::sin(a));
        pt.sigma = float(sigma(p) * scale);
      }
    }
  }
}

std::pair<int, int> pair_points(int index) {
  int a = 1;
  while ((a + 1) * a / 2 <= index) ++a;
  return {a, index - a * (a - 1) / 2};
}

const std::array<std::pair<int, int>, 40>& orientation_pairs() {
  static const std::array<std::pair<int, int>, 40> pairs = [] {
    // hoofr.md §2.5: eight pairs spanning 135 degrees of arc in each of the five outer rings.
    constexpr int local[8][2] = {{0, 3}, {0, 5}, {1, 4}, {1, 6}, {2, 5}, {2, 7}, {3, 6}, {4, 7}};
    std::array<std::pair<int, int>, 40> out{};
    for (int ring = 0; ring < 5; ++ring)
      for (int m = 0; m < 8; ++m) out[std::size_t(ring * 8 + m)] = {8 * ring + local[m][0], 8 * ring + local[m][1]};
    return out;
  }();
  return pairs;
}

}  // namespace adequa::hoofr
